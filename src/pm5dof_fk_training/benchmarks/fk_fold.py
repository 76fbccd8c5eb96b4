#!/usr/bin/env python3
"""Why the network's largest errors sit where they do: a fold of the mechanism (det W = 0, W = dL/dq) just
outside the Table 2 region, and the one saturated unit the network grows towards it.

    python src/pm5dof_fk_training/benchmarks/fk_fold.py [--model FILE] [--fresh 80000] [--seed 2023] [--top 8]

1. The fresh poses (``--fresh`` uniform poses of ``--seed``, one pass of the network) binned by |det W|: each
   bin's RMS error per output in units of that output's RMS over all poses. Near the fold the forward
   kinematics L -> q has a square-root branch point (two assembly modes meet), so its derivatives grow
   without bound there, and a tanh network fits it worst.
2. For the ``--top`` poses with the largest error (in units of each output's RMS, any output): the pose in box
   units (+-1 = the region's faces), |det W|, cond(W), and how far the fold is along the ray from the region's
   centre through the pose (in box units: 1 is the region's face; the first sign change of det W, searched
   in steps of 0.01 up to 3, then bisected).
3. The hidden unit with the largest incoming weights (its row norm): its pre-activation's quantiles over the
   fresh poses and at the worst poses. A unit saturated everywhere but at the worst poses is a feature the
   training builds for the fold's corner by growing its weights, the slow part of a long fit.
4. What the fold accounts for: the ``dnn`` estimator's (mirror average, as ``make_estimator("dnn")``) and the
   one pass's MSE and max error over the fresh poses without the share of them nearest the fold (smallest
   |det W|), as ratios to Table 3's. The max ratios are over ``--fresh`` poses, Table 3's over 10,000.
"""
import argparse

import numpy as np

from pm5dof_fk.model_file import DEFAULT_MODEL, load_model
from pm5dof_fk.network import make_dataset
from pm5dof_fk.symmetry import MirrorAveraged
from pm5dof_fk.table3 import OUTPUTS, TABLE3_MAX, TABLE3_MSE
from pm5dof_fk_training.fold import fold_distance
from pm5dof_plant import Mechanism


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", help="a model file (default: the shipped one)")
    parser.add_argument("--fresh", type=int, default=80000)
    parser.add_argument("--seed", type=int, default=2023)
    parser.add_argument("--top", type=int, default=8)
    args = parser.parse_args()
    if args.fresh < 1000 or args.top < 1:
        parser.error("--fresh must be >= 1000 and --top >= 1")
    mechanism = Mechanism.from_config()
    network, _ = load_model(args.model, mechanism)
    fresh = make_dataset(mechanism, args.fresh, args.seed)
    errors = network(fresh.lengths) - fresh.poses
    rms = np.sqrt((errors ** 2).mean(axis=0))
    relative = np.abs(errors) / rms
    jacobians = np.array([mechanism.jacobian(q) for q in fresh.poses])
    determinant = np.abs(np.linalg.det(jacobians))
    singular = np.linalg.svd(jacobians, compute_uv=False)
    condition = singular[:, 0] / singular[:, -1]

    print(f"{args.fresh} fresh poses of seed {args.seed}, {args.model or DEFAULT_MODEL} (one pass)")
    print(f"|det W| over them: median {np.median(determinant):.3g}, min {determinant.min():.3g}; cond(W): median "
          f"{np.median(condition):.1f}, 99.9th percentile {np.quantile(condition, 0.999):.1f}, "
          f"max {condition.max():.1f}\n")
    print("1. RMS error in each |det W| bin, in units of the output's RMS over all poses\n")
    print("| |det W| quantiles | poses | " + " | ".join(OUTPUTS) + " |")
    print("|---|---:|" + "---:|" * len(OUTPUTS))
    edges = [0.0, 0.001, 0.01, 0.1, 0.5, 1.0]
    order = np.argsort(determinant)
    for low, high in zip(edges[:-1], edges[1:], strict=True):
        part = order[int(low * len(order)):int(high * len(order))]
        ratio = np.sqrt((errors[part] ** 2).mean(axis=0)) / rms
        print(f"| {low:g}-{high:g} | {len(part)} | " + " | ".join(f"{r:.2f}" for r in ratio) + " |")

    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    centre, half = (upper + lower) / 2, (upper - lower) / 2
    worst = np.argsort(-relative.max(axis=1))[:args.top]
    print(f"\n2. The {args.top} poses with the largest |error| / RMS (any output)\n")
    print("| largest / RMS (output) | pose in box units (x, y, z, alpha, beta) | |det W| | cond(W) "
          "| fold along the ray |")
    print("|---:|---|---:|---:|---:|")
    for i in worst:
        j = int(np.argmax(relative[i]))
        box = ", ".join(f"{v:+.2f}" for v in (fresh.poses[i] - centre) / half)
        print(f"| {relative[i, j]:.1f} ({OUTPUTS[j]}) | {box} | {determinant[i]:.4f} | {condition[i]:.0f} | "
              f"{fold_distance(mechanism, fresh.poses[i]):.3f} |")

    norm = network.norm
    activation = (fresh.lengths - np.asarray(norm.input_offset)) / np.asarray(norm.input_scale)
    largest = (0.0, None, None, None)
    for layer, (weight, bias) in enumerate(zip(network.weights[:-1], network.biases[:-1], strict=True)):
        pre = activation @ weight.T + bias
        rows = np.linalg.norm(weight, axis=1)
        if rows.max() > largest[0]:
            largest = (rows.max(), layer + 1, int(np.argmax(rows)), pre[:, int(np.argmax(rows))])
        activation = np.tanh(pre)
    norm_, layer, unit, pre = largest
    quantiles = np.quantile(pre, [0.0, 0.01, 0.5, 0.99, 0.999, 1.0])
    print(f"\n3. The unit with the largest incoming weights: hidden layer {layer}, unit {unit}, |w| {norm_:.1f}")
    print("   pre-activation over the fresh poses, quantiles 0, 0.01, 0.5, 0.99, 0.999, 1: "
          + ", ".join(f"{v:.2f}" for v in quantiles))
    print(f"   share of poses with |pre-activation| > 3 (tanh within 0.5 % of +-1): {np.mean(np.abs(pre) > 3):.4f}")
    print("   at the worst poses: " + ", ".join(f"{pre[i]:.2f}" for i in worst))

    print("\n4. Without the poses nearest the fold: MSE / Table 3's, max / Table 3's (x, y, z, alpha, beta)\n")
    print("| estimate | left out (smallest abs det W) | poses | MSE ratios | max ratios |")
    print("|---|---:|---:|---|---|")
    averaged = MirrorAveraged(network)(fresh.lengths) - fresh.poses  # what the dnn estimator computes
    for name, estimate_errors in (("dnn", averaged), ("one pass", errors)):
        for share in (0.0, 0.001, 0.01, 0.05):
            kept = order[int(share * len(order)):]
            mse = (estimate_errors[kept] ** 2).mean(axis=0) / TABLE3_MSE
            largest_error = np.abs(estimate_errors[kept]).max(axis=0) / TABLE3_MAX
            print(f"| {name} | {share:.1%} | {len(kept)} | " + ", ".join(f"{r:.2f}" for r in mse) + " | "
                  + ", ".join(f"{r:.2f}" for r in largest_error) + " |")


if __name__ == "__main__":
    main()
