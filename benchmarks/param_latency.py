#!/usr/bin/env python3
"""How long scripts/pm5dof-param takes against a running graph, with the run's daemon and without it.

    python benchmarks/param_latency.py [--repeat 5] [--controller pd]

Starts a lockstep run of 60 s (which keeps both cores busy, as a user's run does), then times, as a user types
them, ``scripts/pm5dof-param get controller controller`` and ``set controller controller feedforward``: through
the run's daemon (``pm5dof_bringup.param_daemon``), then with its socket hidden (the command starts rclpy,
discovers the graph and waits for the service itself, as it did before the daemon), then ``--help`` (the
command's own start, no ROS). Prints the median (min-max) of each and the ratio of the two ways, measured side by
side in this run.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PARAM = str(ROOT / "scripts" / "pm5dof-param")


def timed(*arguments: str) -> float:
    started = time.perf_counter()
    done = subprocess.run([PARAM, *arguments], capture_output=True, text=True, timeout=120)
    took = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"pm5dof-param {' '.join(arguments)} failed: {done.stderr}")
    return took


def spread(values) -> str:
    return f"{statistics.median(values):.2f} ({min(values):.2f}-{max(values):.2f})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--controller", default="pd")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "run"
        environment = {key: value for key, value in os.environ.items() if key != "ROS_DOMAIN_ID"}
        run = subprocess.Popen([str(ROOT / "scripts" / "run.sh"), "--quiet", "--controller", args.controller,
                                "--duration", "60", "--out", str(out)], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, env=environment)
        try:
            deadline = time.monotonic() + 120
            while not (out / "param.sock").exists():  # the daemon listens once the nodes are started
                if run.poll() is not None or time.monotonic() > deadline:
                    raise SystemExit("the run did not start its parameter daemon")
                time.sleep(0.2)
            timed("get", "controller", "controller", "--run", str(out))  # the graph discovered
            rows = {}
            for way in ("daemon", "direct"):
                if way == "direct":
                    (out / "param.sock").rename(out / "hidden.sock")
                rows[way] = {
                    "get": [timed("get", "controller", "controller", "--run", str(out)) for _ in range(args.repeat)],
                    "set": [timed("set", "controller", "controller", "feedforward", "--run", str(out))
                            for _ in range(args.repeat)]}
            (out / "hidden.sock").rename(out / "param.sock")
            help_times = [timed("--help") for _ in range(args.repeat)]
        finally:
            run.terminate()
            run.wait(timeout=60)
    print(f"scripts/pm5dof-param against a running lockstep {args.controller} run, {args.repeat} calls each, "
          "seconds, median (min-max)\n")
    print("| call | through the run's daemon | without it | ratio |\n|---|---:|---:|---:|")
    for verb in ("get", "set"):
        daemon, direct = rows["daemon"][verb], rows["direct"][verb]
        print(f"| {verb} | {spread(daemon)} | {spread(direct)} | "
              f"{statistics.median(direct) / statistics.median(daemon):.1f}x |")
    print(f"| --help (no ROS) | {spread(help_times)} | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
