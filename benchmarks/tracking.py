#!/usr/bin/env python3
"""Tracking errors of the three controllers, section 5.3 trajectory, both cases (the paper's Figs. 11-12).

Computed with the plain closed loop (pm5dof_control.simulation), which the node graph reproduces bit for bit
in lockstep (tests/test_graph.py::test_graph_equals_the_plain_python_loop).
    python benchmarks/tracking.py [--duration 10] [--omega 6.283185307179586]
"""
import argparse
import math

import numpy as np

from pm5dof_control.simulation import simulate_scenario


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--omega", type=float, default=2 * math.pi)
    args = parser.parse_args()
    print(f"section 5.3 trajectory, omega = {args.omega:.4g} rad/s, {args.duration:g} s at 1 kHz, whole run\n")
    print("| case | controller | RMS position error (mm) | max position error (mm) | max angle error (mrad) | "
          "RMS position error after 1 s (mm) |")
    print("|---|---|---:|---:|---:|---:|")
    for case in ("case1", "case2"):
        for controller in ("pd", "feedforward", "computed_torque"):
            result = simulate_scenario(case, controller, args.duration, omega=args.omega)
            error = result.position_error
            norm = np.linalg.norm(error[:, :3], axis=1)
            settled = norm[result.time >= 1.0]
            print(f"| {case} | {controller} | {math.sqrt(np.mean(norm ** 2)) * 1e3:.4f} | {norm.max() * 1e3:.4f} | "
                  f"{np.abs(error[:, 3:]).max() * 1e3:.4f} | {math.sqrt(np.mean(settled ** 2)) * 1e3:.4f} |")


if __name__ == "__main__":
    main()
