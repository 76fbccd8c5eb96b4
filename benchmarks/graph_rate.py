#!/usr/bin/env python3
"""Rate of the node graph: samples per second in lockstep, deadline misses in realtime.

Runs scripts/run.sh's launcher several times per configuration, interleaved in one session:
separate processes (the default) and composed (one process), lockstep and realtime.
    python benchmarks/graph_rate.py [--duration 10] [--repeat 3] [--case 2]
Prints a markdown table of medians (min-max): the plant's real-time factor (simulated time over wall time
from sample 0 to the end, 1.00 = 1000 samples/s) and, in realtime mode, the share of samples whose command
missed its 1 ms deadline.
"""
import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

# (layout, mode, controller, extra arguments). Realtime rows use joint PD: computed torque with Kp = 20000
# does not survive the commands that miss their deadline (stopped at an end stop: docs/results.md, "Loop rate").
CONFIGS = [("separate processes", "lockstep", "computed_torque", []),
           ("composed (one process)", "lockstep", "computed_torque", ["--composed"]),
           ("separate processes", "lockstep", "pd", []),
           ("separate processes", "realtime", "pd", []),
           ("composed (one process)", "realtime", "pd", ["--composed"])]


def one_run(out: Path, mode: str, controller: str, extra: list, args) -> dict:
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), "--mode", mode,
               "--duration", str(args.duration), "--controller", controller, "--case", str(args.case), *extra]
    process = subprocess.run(command, capture_output=True, text=True)
    log = (out / "logs" / ("graph.log" if extra else "plant.log")).read_text()
    match = re.search(r"plant: (\S+).* after (\d+) samples, wall [\d.]+ s, real-time factor ([\d.]+); late (\d+), "
                      r"missing (\d+), refused (\d+)", log)
    if not match:
        print(f"warning: run {out.name} ended without a plant summary (exit {process.returncode}):\n"
              f"{process.stderr[-800:]}", file=sys.stderr)
        return {"status": "failed", "samples": 0, "rtf": 0.0, "missing": 1.0, "exit": process.returncode}
    samples = int(match.group(2))
    return {"status": match.group(1), "samples": samples, "rtf": float(match.group(3)),
            "missing": int(match.group(5)) / max(samples, 1), "exit": process.returncode}


def spread(values, fmt):
    return f"{fmt.format(statistics.median(values))} ({fmt.format(min(values))}-{fmt.format(max(values))})"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--case", type=int, default=2)
    args = parser.parse_args()
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        for round_ in range(args.repeat):  # interleaved, so drift of the machine hits every configuration
            for index, (_layout, mode, controller, extra) in enumerate(CONFIGS):
                out = Path(folder) / f"{round_}_{index}"
                results.setdefault(index, []).append(one_run(out, mode, controller, extra, args))
    print(f"case {args.case}, {args.duration:g} s simulated, {args.repeat} runs each, median (min-max)\n")
    print("| layout | mode | controller | real-time factor | samples/s | missed deadlines | runs completed |")
    print("|---|---|---|---:|---:|---:|---:|")
    for index, (layout, mode, controller, _) in enumerate(CONFIGS):
        runs = results[index]
        rtf = [r["rtf"] for r in runs]
        missed = spread([100 * r["missing"] for r in runs], "{:.1f}") + " %" if mode == "realtime" else "-"
        completed = sum(r["status"] == "finished" for r in runs)
        print(f"| {layout} | {mode} | {controller} | {spread(rtf, '{:.2f}')} | {statistics.median(rtf) * 1000:.0f} | "
              f"{missed} | {completed}/{len(runs)} |")
    print("\n" + json.dumps({str(k): v for k, v in results.items()}))


if __name__ == "__main__":
    main()
