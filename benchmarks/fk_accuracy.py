#!/usr/bin/env python3
"""Forward-kinematics accuracy in the format of the paper's Table 3, on a fresh seeded set of poses.

    python benchmarks/fk_accuracy.py [--model FILE] [--samples 10000] [--seed 2023] [--mirrored] [--sets K]
                                     [--against-training]
10,000 poses uniform in the Table 2 region (a seed the training never used), legs by inverse kinematics;
max |error| and MSE per coordinate and of ||IK(q^) - L|| for ``dnn`` and ``hybrid``, next to the paper's dnn;
"dnn" is the default estimator (the network averaged over the mechanism's mirror symmetry), "one pass" the
network evaluated once (``mirror=False``, the paper's way). ``--sets K`` repeats the measure on K independent
sets (seeds seed, seed + 1, ...) and prints how each max and MSE spreads over them: a max over 10,000 poses of
heavy-tailed errors depends on the set drawn. ``--against-training`` sets the network's errors on its own
training split beside those on as many fresh poses: over- or underfitting, figure by figure.
"""
import argparse

import numpy as np

from pm5dof_fk import load_model, make_estimator
from pm5dof_fk.network import Dataset, make_dataset, region_part, training_data
from pm5dof_fk.symmetry import MIRROR_LEGS, MIRROR_SIGNS
from pm5dof_fk.table3 import OUTPUTS, TABLE3, accuracy
from pm5dof_plant import Mechanism


def poses(mechanism, samples, seed, mirrored=False) -> Dataset:
    data = make_dataset(mechanism, samples, seed)
    if mirrored:
        data = Dataset(data.lengths[:, list(MIRROR_LEGS)], data.poses * np.array(MIRROR_SIGNS))
    return data


def table3(mechanism, estimator, data) -> dict:
    """Table 3's columns: symbol -> (max |error|, MSE), for x, y, z, alpha, beta and ||IK(q^) - L|| (the
    figures of ``pm5dof_fk_training.training.accuracy``, which the model file records)."""
    return {name: (figures["max"], figures["mse"])
            for name, figures in accuracy(estimator.solve_batch, data, mechanism).items()}


def spread(mechanism, estimators, args) -> None:
    """Each max and MSE over ``args.sets`` independent sets: median (least-most), as ratios to the paper's."""
    seeds = range(args.seed, args.seed + args.sets)
    runs = {label: [table3(mechanism, estimators[label], poses(mechanism, args.samples, seed, args.mirrored))
                    for seed in seeds] for label in ("dnn", "one pass")}
    print(f"{args.sets} sets of {args.samples} fresh poses (seeds {seeds[0]}-{seeds[-1]})"
          f"{', mirrored' if args.mirrored else ''}: each figure divided by the paper's, median (least-most) over "
          "the sets\n")
    print("| symbol | dnn max | dnn MSE | one pass max | one pass MSE | dnn tail |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, paper in TABLE3.items():
        cells = []
        for label in ("dnn", "one pass"):
            for column in (0, 1):
                ratios = np.array([run[name][column] for run in runs[label]]) / paper[column]
                cells.append(f"{np.median(ratios):.2f} ({ratios.min():.2f}-{ratios.max():.2f})")
        # the errors' shape: max / RMS against the paper's max / RMS; at this shape the max meets Table 3's
        # only when the MSE is below Table 3's by the square of it
        tails = np.array([run[name][0] / paper[0] / np.sqrt(run[name][1] / paper[1]) for run in runs["dnn"]])
        cells.append(f"{np.median(tails):.2f}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("\n(dnn tail: max / RMS divided by the paper's max / RMS, median over the sets; with errors of that shape "
          "the max meets Table 3's only at an MSE of 1 / tail^2 times Table 3's)")
    for label in ("dnn", "one pass"):
        met = sum(all(run[name][column] <= TABLE3[name][column] for name in TABLE3 for column in (0, 1))
                  for run in runs[label])
        print(f"\n{label}: every max and MSE at or below the paper's in {met} of {args.sets} sets", end="")
    print()


def against_training(mechanism, estimators, args) -> None:
    """The network on its own training split (regenerated from the model file's recipe) against as many fresh
    poses: max, 99.99th percentile of |error| and MSE as ratios to the paper's max (MSE to its MSE); a fit whose
    fresh figures are well above its training figures is overfitting there, not underfitting."""
    network, info = load_model(args.model, mechanism)
    recipe = info.get("recipe", {})
    if not {"samples", "seed"} <= recipe.keys():
        raise SystemExit(f"{args.model or 'the shipped model'}: its recipe records no samples and seed; the training "
                         "split cannot be regenerated")
    train = region_part(mechanism, training_data(mechanism, recipe["samples"], recipe["seed"],
                                                 recipe.get("margin", 0.0))[0])
    fresh = poses(mechanism, len(train.poses), args.seed, args.mirrored)
    print(f"the training split ({len(train.poses)} poses of the recipe's {recipe['samples']}, seed {recipe['seed']}) "
          f"against {len(train.poses)} fresh poses (seed {args.seed}): max |error|, its 99.99th percentile and the "
          "MSE, divided by the paper's max and MSE\n")
    print("| symbol | estimator | train max | fresh max | train q99.99 | fresh q99.99 | train MSE | fresh MSE |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    names = OUTPUTS
    errors = {label: {which: np.abs(estimator.solve_batch(data.lengths) - data.poses)
                      for which, data in (("train", train), ("fresh", fresh))}
              for label, estimator in estimators.items()}
    for label, by_set in errors.items():
        for i, name in enumerate(names):
            paper_max, paper_mse = TABLE3[name]
            cells = [f"{by_set[w][:, i].max() / paper_max:.2f}" for w in ("train", "fresh")]
            cells += [f"{np.quantile(by_set[w][:, i], 0.9999) / paper_max:.2f}" for w in ("train", "fresh")]
            cells += [f"{np.mean(by_set[w][:, i] ** 2) / paper_mse:.2f}" for w in ("train", "fresh")]
            print(f"| {name} | {label} | " + " | ".join(cells) + " |")
    # where the worst fresh poses are: in the network's output scaling (the region as [-1, 1] each) and the
    # conditioning of W there
    centre, half_width = network.norm.output_offset, network.norm.output_scale
    scaled = (fresh.poses - centre) / half_width
    ratios = errors["one pass"]["fresh"] / [TABLE3[n][0] for n in names]
    condition = np.array([mechanism.condition_number(q) for q in fresh.poses])
    print("\nthe five fresh poses with the largest one-pass error (as a ratio to the paper's max), scaled to the "
          "region, and cond(W) there:")
    for i in np.argsort(-ratios.max(axis=1))[:5]:
        print(f"  ratio {ratios[i].max():6.2f} ({names[int(np.argmax(ratios[i]))]}) at "
              + " ".join(f"{v:+.2f}" for v in scaled[i]) + f", cond(W) {condition[i]:.0f}")
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 5)).reshape(5, -1).T
    at_corners = [mechanism.condition_number(centre + c * half_width) for c in corners]
    print(f"cond(W) over the fresh poses: median {np.median(condition):.1f}, 99.9th percentile "
          f"{np.quantile(condition, 0.999):.1f}, largest {condition.max():.0f}; at the region's worst corner "
          + " ".join(f"{v:+.0f}" for v in corners[int(np.argmax(at_corners))]) + f": {max(at_corners):.0f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model")
    parser.add_argument("--samples", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=2023)
    parser.add_argument("--mirrored", action="store_true",
                        help="the poses' mirror images instead (x and beta negated, legs 2/3 and 4/5 swapped): the "
                             "poses at which the mirror average evaluates the network the second time")
    parser.add_argument("--sets", type=int, default=1,
                        help="K independent sets of --samples poses (seeds seed .. seed + K - 1): the spread of "
                             "each max and MSE over them (dnn and one pass)")
    parser.add_argument("--against-training", action="store_true",
                        help="the model's own training split (from its recipe) against as many fresh poses of "
                             "--seed: where the fit generalises and where it does not (dnn and one pass)")
    args = parser.parse_args()
    if args.sets < 1 or args.samples < 1:
        parser.error(f"--sets and --samples must be positive, got {args.sets} and {args.samples}")
    mechanism = Mechanism.from_config()
    rows = (("dnn", "dnn", {}), ("one pass", "dnn", {"mirror": False}), ("hybrid", "hybrid", {}))
    estimators = {label: make_estimator(method, mechanism, model_path=args.model, **options)
                  for label, method, options in rows[:2 if args.sets > 1 or args.against_training else 3]}
    if args.against_training:  # like the spread, without hybrid (exact to rounding everywhere)
        against_training(mechanism, estimators, args)
        return
    if args.sets > 1:
        spread(mechanism, estimators, args)
        return
    data = poses(mechanism, args.samples, args.seed, args.mirrored)
    results = {label: table3(mechanism, estimator, data) for label, estimator in estimators.items()}
    print(f"{args.samples} fresh poses (seed {args.seed}){', mirrored' if args.mirrored else ''}; x, y, z, ||L|| in m, "
          "alpha, beta in rad\n")
    print("| symbol | paper dnn max | paper dnn MSE | dnn max | dnn MSE | one pass max | one pass MSE | hybrid max | "
          "hybrid MSE |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in TABLE3:
        cells = [f"{value:.2e}" for label in ("dnn", "one pass", "hybrid") for value in results[label][name]]
        print(f"| {name} | {TABLE3[name][0]:.2e} | {TABLE3[name][1]:.2e} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
