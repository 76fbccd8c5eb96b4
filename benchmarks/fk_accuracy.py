#!/usr/bin/env python3
"""Forward-kinematics accuracy in the format of the paper's Table 3, on a fresh seeded set of poses.

    python benchmarks/fk_accuracy.py [--model FILE] [--samples 10000] [--seed 2023] [--mirrored]
10,000 poses uniform in the Table 2 region (a seed the training never used), legs by inverse kinematics;
max |error| and MSE per coordinate and of ||IK(q^) - L|| for ``dnn`` and ``hybrid``, next to the paper's dnn;
"dnn" is the default estimator (the network averaged over the mechanism's mirror symmetry), "one pass" the
network evaluated once (``mirror=False``, the paper's way).
"""
import argparse

import numpy as np

from pm5dof_fk import make_estimator
from pm5dof_fk.network import Dataset, make_dataset
from pm5dof_fk.symmetry import MIRROR_LEGS, MIRROR_SIGNS
from pm5dof_plant import Mechanism

PAPER = {"x": (3.04e-6, 3.84e-13), "y": (3.50e-6, 3.32e-13), "z": (4.82e-6, 7.05e-13), "alpha": (1.32e-5, 5.06e-12),
         "beta": (2.62e-5, 8.41e-12), "L": (6.98e-6, 3.33e-12)}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model")
    parser.add_argument("--samples", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=2023)
    parser.add_argument("--mirrored", action="store_true",
                        help="the poses' mirror images instead (x and beta negated, legs 2/3 and 4/5 swapped): the "
                             "poses at which the mirror average evaluates the network the second time")
    args = parser.parse_args()
    mechanism = Mechanism()
    data = make_dataset(mechanism, args.samples, args.seed)
    if args.mirrored:
        data = Dataset(data.lengths[:, list(MIRROR_LEGS)], data.poses * np.array(MIRROR_SIGNS))
    results = {}
    for label, method, options in (("dnn", "dnn", {}), ("one pass", "dnn", {"mirror": False}),
                                   ("hybrid", "hybrid", {})):
        estimator = make_estimator(method, mechanism, model_path=args.model, **options)
        estimate = estimator.solve_batch(data.lengths)
        error = estimate - data.poses
        residual = np.array([np.linalg.norm(mechanism.leg_lengths(q) - l) for q, l in zip(estimate, data.lengths)])
        columns = {name: (np.max(np.abs(error[:, i])), np.mean(error[:, i] ** 2))
                   for i, name in enumerate(("x", "y", "z", "alpha", "beta"))}
        columns["L"] = (residual.max(), np.mean(residual ** 2))
        results[label] = columns
    print(f"{args.samples} fresh poses (seed {args.seed}){', mirrored' if args.mirrored else ''}; x, y, z, ||L|| in m, "
          "alpha, beta in rad\n")
    print("| symbol | paper dnn max | paper dnn MSE | dnn max | dnn MSE | one pass max | one pass MSE | hybrid max | "
          "hybrid MSE |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in PAPER:
        cells = [f"{value:.2e}" for label in ("dnn", "one pass", "hybrid") for value in results[label][name]]
        print(f"| {name} | {PAPER[name][0]:.2e} | {PAPER[name][1]:.2e} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
