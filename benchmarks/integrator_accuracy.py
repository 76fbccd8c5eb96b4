#!/usr/bin/env python3
"""Accuracy of the plant integrator: 1 s of the section 5.3 trajectory under joint PD, each number of RK4
substeps per 1 ms sample against the same integrator at 1/16 of its step (max |dq| over the run).

    python benchmarks/integrator_accuracy.py [--substeps 1 2 4 8]
"""
import argparse

import numpy as np

from pm5dof_loop.simulation import simulate_scenario


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--substeps", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--duration", type=float, default=1.0)
    args = parser.parse_args()
    print("| case | RK4 substeps per sample | max |dx, dy, dz| (m) | max |dalpha, dbeta| (rad) |")
    print("|---|---:|---:|---:|")
    for case in ("case1", "case2"):
        for substeps in args.substeps:
            coarse = simulate_scenario(case, "pd", args.duration, substeps=substeps)
            fine = simulate_scenario(case, "pd", args.duration, substeps=16 * substeps)
            difference = np.abs(coarse.truth - fine.truth)
            print(f"| {case} | {substeps} | {difference[:, :3].max():.2e} | {difference[:, 3:].max():.2e} |")


if __name__ == "__main__":
    main()
