#!/usr/bin/env python3
"""The paper's plant against MuJoCo's through the plant door: the closed loop under each law on each plant (the
plain loop, the same reference and seed), their tracking and how far apart their motions are, and each plant's
cost per sample, measured side by side in one run.

    python benchmarks/plant_door.py [--case case2] [--duration 1.0] [--seed 3] [--repeat 3]

Prints a markdown table: per law, the RMS position error on each plant, the largest difference of the two
truths (m, rad), and the wall time per sample of each loop (median of --repeat: the whole ``simulate_scenario``
call over its samples, its set-up included: the configuration, the models, the law, the estimator where the law
needs one), with the ratio.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np


def run(case: str, law: str, duration: float, seed: int, plant: str):
    from pm5dof_loop.simulation import simulate_scenario

    started = time.perf_counter()
    result = simulate_scenario(case, law, duration=duration, seed=seed, plant=plant)
    return result, time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--case", default="case2")
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    samples = int(round(args.duration * 1000))
    for plant in ("lagrangian", "mujoco"):  # warm: the compiled model, MuJoCo's model
        run(args.case, "pd", 0.01, args.seed, plant)
    print(f"{args.case}, {args.duration:g} s, seed {args.seed}, the plain loop; wall time per sample: median of "
          f"{args.repeat}, interleaved\n")
    print("| law | RMS position error, lagrangian (m) | on mujoco (m) | max difference of the truths (m, rad) "
          "| us per sample, lagrangian | mujoco | ratio |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for law in ("pd", "feedforward", "computed_torque"):
        times = {"lagrangian": [], "mujoco": []}
        results = {}
        for _ in range(args.repeat):
            for plant in times:
                results[plant], seconds = run(args.case, law, args.duration, args.seed, plant)
                times[plant].append(seconds / samples * 1e6)
        rms = {plant: float(np.sqrt(np.mean(np.sum(r.position_error[:, :3] ** 2, axis=1))))
               for plant, r in results.items()}
        difference = float(np.max(np.abs(results["lagrangian"].truth - results["mujoco"].truth)))
        ours, theirs = (statistics.median(times[p]) for p in ("lagrangian", "mujoco"))
        print(f"| {law} | {rms['lagrangian']:.6e} | {rms['mujoco']:.6e} | {difference:.2e} | {ours:.0f} | "
              f"{theirs:.0f} | {theirs / ours:.1f}x |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
