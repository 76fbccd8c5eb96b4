#!/usr/bin/env python3
"""Tracking errors of the three controllers, section 5.3 trajectory, both cases (the paper's Figs. 11-12).

Computed with the plain closed loop (pm5dof_loop.simulation), which the node graph reproduces bit for bit
in lockstep (tests/system/test_graph.py::test_graph_equals_the_plain_python_loop).
    python benchmarks/tracking.py [--duration 10] [--omega 6.283185307179586] [--fk newton dnn]

Computed torque (eq. 33) closes the loop through the forward-kinematics estimate: one row per ``--fk`` method
(newton: Newton's method to 1e-5 m, warm-started; dnn: the shipped network, mirror-averaged; hybrid). Joint PD
and feedforward use the legs only.
"""
import argparse
import math

import numpy as np

from pm5dof_bag.metrics import position_norm, position_rms
from pm5dof_loop.simulation import simulate_scenario


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--omega", type=float, default=2 * math.pi)
    parser.add_argument("--fk", nargs="+", default=["newton", "dnn"], choices=("newton", "dnn", "hybrid"),
                        help="forward-kinematics methods for computed torque (one row each)")
    args = parser.parse_args()
    print(f"section 5.3 trajectory, omega = {args.omega:.4g} rad/s, {args.duration:g} s at 1 kHz, whole run\n")
    print("| case | controller | FK | RMS position error (mm) | max position error (mm) | max angle error (mrad) | "
          "RMS position error after 1 s (mm) |")
    print("|---|---|---|---:|---:|---:|---:|")
    runs = [("pd", None), ("feedforward", None)] + [("computed_torque", method) for method in args.fk]
    for case in ("case1", "case2"):
        for controller, method in runs:
            result = simulate_scenario(case, controller, args.duration, omega=args.omega, fk_method=method or "newton")
            error = result.position_error
            norm = position_norm(error)
            settled = result.time >= 1.0
            print(f"| {case} | {controller} | {method or '-'} | {position_rms(error) * 1e3:.4f} | "
                  f"{norm.max() * 1e3:.4f} | {np.abs(error[:, 3:]).max() * 1e3:.4f} | "
                  f"{position_rms(error[settled]) * 1e3:.4f} |", flush=True)


if __name__ == "__main__":
    main()
