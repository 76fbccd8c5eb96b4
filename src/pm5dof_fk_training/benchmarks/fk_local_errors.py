#!/usr/bin/env python3
"""Where the network's largest errors on fresh poses lie, seen from its training poses: each training pose's
squared errors (one pass, normalised outputs) averaged over its K nearest training poses in normalised pose
space, as ``--tail-neighbours K`` weighs them, in units of each output's mean squared error; then the fresh
poses with the largest errors and the training poses' local mean at each of them. Large local means at the
fresh poses' worst errors say that the failing regions can be found from the training data, which single-pose
tail weights (``--tail-threshold`` alone) do not use.

    python src/pm5dof_fk_training/benchmarks/fk_local_errors.py [--model FILE] [--neighbours 64] [--fresh 80000]
                                                                [--seed 2023] [--top 8]

The training poses are the model file's own training split (its recipe's samples and seed); the fresh poses
are ``--fresh`` uniform poses of ``--seed`` (a set the network was not trained on).
"""
import argparse

import numpy as np

from pm5dof_fk.network import make_dataset
from pm5dof_fk.table3 import OUTPUTS
from pm5dof_fk_training.linearisation import local_mean_squares
from pm5dof_fk_training.training import Trainer
from pm5dof_plant import Mechanism


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", help="a model file (default: the shipped one)")
    parser.add_argument("--neighbours", type=int, default=64)
    parser.add_argument("--fresh", type=int, default=80000)
    parser.add_argument("--seed", type=int, default=2023)
    parser.add_argument("--top", type=int, default=8)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    if args.neighbours < 2 or args.fresh < args.top or args.top < 1:
        parser.error("--neighbours must be >= 2 and --fresh >= --top >= 1")
    trainer, _, _ = Trainer.from_model_file(args.model, Mechanism.from_config(), args.threads)
    torch = trainer.torch
    with torch.no_grad():
        errors = (trainer.net(trainer.x) - trainer.y).numpy()
    positions = trainer.y.numpy()
    mean_square = (errors ** 2).mean(axis=0)
    local = local_mean_squares(errors ** 2, positions, args.neighbours) / mean_square
    print(f"{len(positions)} training poses, K = {args.neighbours}: local mean squared error / the output's MSE\n")
    print("| output | median | q90 | q99 | q99.9 | max | share above 4 |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for j, name in enumerate(OUTPUTS):
        quantiles = np.quantile(local[:, j], [0.5, 0.9, 0.99, 0.999, 1.0])
        print(f"| {name} | " + " | ".join(f"{v:.2f}" for v in quantiles) + f" | {np.mean(local[:, j] > 4):.4f} |")

    fresh_x, fresh_y = trainer.scaled(make_dataset(trainer.mechanism, args.fresh, args.seed))
    with torch.no_grad():
        fresh_errors = (trainer.net(fresh_x) - fresh_y).numpy()
    # the training poses' local mean squared errors at the fresh poses
    fresh_local = local_mean_squares(errors ** 2, positions, args.neighbours, at=fresh_y.numpy()) / mean_square
    print(f"\n{args.fresh} fresh poses of seed {args.seed}: the {args.top} largest |error| / RMS in each output, and "
          "the training poses' local mean squared error / MSE at them (median over all fresh poses in brackets)\n")
    print("| output | largest errors / RMS | local mean at them |")
    print("|---|---|---|")
    for j, name in enumerate(OUTPUTS):
        worst = np.argsort(-np.abs(fresh_errors[:, j]))[:args.top]
        ratios = np.abs(fresh_errors[worst, j]) / np.sqrt(mean_square[j])
        print(f"| {name} | " + ", ".join(f"{v:.1f}" for v in ratios) + " | "
              + ", ".join(f"{v:.1f}" for v in fresh_local[worst, j]) + f" ({np.median(fresh_local[:, j]):.2f}) |")


if __name__ == "__main__":
    main()
