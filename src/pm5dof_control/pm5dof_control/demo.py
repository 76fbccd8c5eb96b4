"""A short model demo without ROS: the section 5.3 trajectory under each controller, errors tabulated.

    python -m pm5dof_control.demo [--case 1|2] [--duration S] [--omega W]
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from .laws import CONTROLLERS
from .simulation import simulate_scenario


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--case", type=int, choices=(1, 2), default=2)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--omega", type=float, default=2 * math.pi)
    args = parser.parse_args(argv)
    print(f"section 5.3 trajectory, case {args.case}, omega = {args.omega:.4g} rad/s, {args.duration:g} s, 1 kHz")
    print("| controller | RMS position error (mm) | max |x|,|y|,|z| error (mm) | max |alpha|,|beta| error (mrad) "
          "| wall time (s) |")
    print("|---|---:|---:|---:|---:|")
    for controller in CONTROLLERS:
        start = time.perf_counter()
        result = simulate_scenario(f"case{args.case}", controller, args.duration, omega=args.omega)
        wall = time.perf_counter() - start
        error = result.position_error
        rms = math.sqrt(np.mean(np.sum(error[:, :3] ** 2, axis=1))) * 1e3
        position_max = np.abs(error[:, :3]).max(axis=0) * 1e3
        angle_max = np.abs(error[:, 3:]).max(axis=0) * 1e3
        print(f"| {controller} | {rms:.4f} | {', '.join(f'{v:.4f}' for v in position_max)} | "
              f"{', '.join(f'{v:.4f}' for v in angle_max)} | {wall:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
