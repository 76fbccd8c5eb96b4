#!/usr/bin/env python3
"""Start-up cost of each node's process: the wall time of ``python -c "import MODULE"`` for each node module (a fresh
interpreter each time, the median of --repeat), and which heavy libraries the import brings in.

    python benchmarks/node_startup.py [--repeat 7]

Run it in two checkouts' shells to compare them (issue 19 measured the tree before and after the restructuring
this way: docs/architecture.md).
"""
import argparse
import statistics
import subprocess
import sys
import time

MODULES = ("pm5dof_plant.node", "pm5dof_fk.node", "pm5dof_control.node", "pm5dof_trajectory.node",
           "pm5dof_bag.recorder", "pm5dof_bag.analyze")
HEAVY = ("casadi", "torch", "rclpy", "matplotlib", "scipy")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    baseline = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        baseline.append(time.perf_counter() - start)
    print(f"python itself: {statistics.median(baseline) * 1e3:.0f} ms (median of {args.repeat})\n")
    print("| module | import (ms, median) | min-max | imports |")
    print("|---|---:|---:|---|")
    for module in MODULES:
        times = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            result = subprocess.run([sys.executable, "-c", f"import sys, {module}; print(*sorted(m for m in "
                                     f"{HEAVY!r} if m in sys.modules))"], capture_output=True, text=True)
            times.append(time.perf_counter() - start)
            if result.returncode != 0:
                print(f"| {module} | failed: {result.stderr.strip().splitlines()[-1]} | | |")
                break
        else:
            print(f"| {module} | {statistics.median(times) * 1e3:.0f} | {min(times) * 1e3:.0f}-{max(times) * 1e3:.0f} "
                  f"| {result.stdout.strip() or '-'} |")


if __name__ == "__main__":
    main()
