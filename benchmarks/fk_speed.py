#!/usr/bin/env python3
"""Forward kinematics along the Fig. 8 motion: Newton's iterations and the time per call of each estimator.

x = 0.14 sin wt, y = 0.14 cos wt, z = -0.65 + 0.12 cos wt, alpha = beta = 0, 10 s at 1 kHz, w = 2, 6, 10 pi.
Newton is warm-started from the previous sample with the paper's 1e-5 m tolerance; ``dnn`` (the network
averaged over the mechanism's mirror symmetry, two evaluations), "one pass" (the network once, ``mirror=False``)
and ``hybrid`` use the model file (default: the shipped one). All are timed in the same run, call by call:
each estimator goes along the motion ``--repeats`` times, the estimators taking turns (so that a busy spell of
the machine falls on all of them alike), each time from a fresh estimator; the table gives the median of the
passes' mean time per call, and a line below it each estimator's slowest pass against its fastest.
    python benchmarks/fk_speed.py [--model FILE] [--duration 10] [--repeats 5]
"""
import argparse
import math
import time

import numpy as np

from pm5dof_fk import make_estimator
from pm5dof_plant import Mechanism
from pm5dof_trajectory import load_signal


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", help="model file for dnn and hybrid (default: the shipped one)")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=5, help="passes along the motion per estimator (median)")
    args = parser.parse_args()
    if args.repeats < 1 or not args.duration > 0:
        parser.error("--repeats must be >= 1 and --duration > 0")
    mechanism = Mechanism.from_config()
    times = np.arange(int(round(args.duration * 1000))) * 1e-3
    print(f"Fig. 8 motion, {args.duration:g} s at 1 kHz; microseconds per single-sample solve() call (the median "
          f"over {args.repeats} passes of each pass's mean)\n")
    print("| omega | Newton mean iterations | Newton (us) | dnn (us) | dnn one pass (us) | hybrid (us) | "
          "hybrid mean iterations | max error dnn (m, rad) | max error hybrid |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    spread = {}
    for multiple in (2, 6, 10):
        signal = load_signal("fk_motion", omega=multiple * math.pi)
        poses, _, _ = signal.evaluate_many(times)
        lengths = np.array([mechanism.leg_lengths(q) for q in poses])
        configurations = (("newton", "newton", {"initial_guess": poses[0]}),
                          ("dnn", "dnn", {"model_path": args.model}),
                          ("one pass", "dnn", {"model_path": args.model, "mirror": False}),
                          ("hybrid", "hybrid", {"model_path": args.model}))
        passes, accuracy = {label: [] for label, _, _ in configurations}, {}
        for _ in range(args.repeats):
            for label, method, options in configurations:
                estimator = make_estimator(method, mechanism, **options)
                estimates, iterations = np.empty_like(poses), np.empty(len(poses))
                start = time.perf_counter()
                for k, sample in enumerate(lengths):
                    estimates[k] = estimator.solve(sample)
                    iterations[k] = estimator.iterations
                passes[label].append((time.perf_counter() - start) / len(lengths) * 1e6)
                # the same in every pass (a fresh estimator each time)
                accuracy[label] = (iterations.mean(), np.abs(estimates - poses).max())
        row = {label: (float(np.median(values)), *accuracy[label]) for label, values in passes.items()}
        for label, values in passes.items():
            spread[label] = max(spread.get(label, 1.0), max(values) / min(values))
        print(f"| {multiple} pi | {row['newton'][1]:.2f} | {row['newton'][0]:.1f} | {row['dnn'][0]:.1f} | "
              f"{row['one pass'][0]:.1f} | {row['hybrid'][0]:.1f} | {row['hybrid'][1]:.2f} | {row['dnn'][2]:.2e} | "
              f"{row['hybrid'][2]:.2e} |")
    print("\nslowest pass / fastest pass, the largest over the speeds: "
          + ", ".join(f"{label} {ratio:.2f}" for label, ratio in spread.items()))


if __name__ == "__main__":
    main()
