#!/usr/bin/env python3
"""Rate of the node graph: samples per second in lockstep, deadline misses in realtime, start-up.

Runs scripts/run.sh's launcher several times per configuration, interleaved in one session: separate processes
(the default) and composed (one process), lockstep and realtime; and the plain closed loop
(``pm5dof_loop.simulation``: the same computation in one process with no messaging, the limit for this code).
    python benchmarks/graph_rate.py [--duration 10] [--repeat 3] [--case 2]
Prints a markdown table of medians (min-max): the real-time factor (simulated time over wall time from sample 0
to the end as the bag's receive times give it, the launcher's summary.json; 1.00 = 1000 samples/s; the plain
loop's includes its set-up), in realtime mode the share of samples
whose command missed its 1 ms deadline, and the start-up (the nodes' start to sample 0, the launcher's
``startup_seconds``); then the ratios against their targets (five processes over composed, and over the plain
loop).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pm5dof_graph import lines

PLAIN = "plain loop (no messaging)"
FIFO = "separate processes, loop at SCHED_FIFO 50"
LOOP = tuple(f"lib/pm5dof_bringup/node\0{name}\0" for name in ("plant", "fk", "controller"))  # their processes

# (layout, mode, controller, extra arguments; None: the plain loop). The launcher runs a realtime loop at
# SCHED_FIFO 50, a lockstep one at normal priority; the FIFO row measures that lever in lockstep (not the
# launcher's way: a lockstep loop at SCHED_FIFO runs flat out and starves the machine's other processes).
# Realtime rows use joint PD: computed torque with Kp = 20000 does not survive the commands that miss their
# deadline (stopped at an end stop: docs/results.md, "Loop rate").
CONFIGS = [("separate processes", "lockstep", "computed_torque", []),
           ("separate processes, no scene node", "lockstep", "computed_torque", ["--no-scene"]),
           ("composed (one process)", "lockstep", "computed_torque", ["--composed"]),
           (PLAIN, "lockstep", "computed_torque", None),
           (FIFO, "lockstep", "computed_torque", [FIFO]),
           ("separate processes", "lockstep", "pd", []),
           ("separate processes", "realtime", "pd", []),
           ("composed (one process)", "realtime", "pd", ["--composed"])]


def plain_loop_seconds(case: int, controller: str, duration: float) -> tuple[float, float]:
    """(wall, CPU) seconds of the plain closed loop in a fresh interpreter (as a node's process would be), timed
    around the simulation (benchmarks/loop_cost.py uses the CPU)."""
    code = ("import time; from pm5dof_loop.simulation import simulate_scenario; "
            "t, c = time.perf_counter(), time.process_time(); "
            f"simulate_scenario('case{case}', {controller!r}, {duration}); "
            "print(time.perf_counter() - t, time.process_time() - c)")
    wall, cpu = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return float(wall), float(cpu)


def plain_run(controller: str, args) -> dict:
    wall, _ = plain_loop_seconds(args.case, controller, args.duration)
    return {"status": "finished", "samples": int(round(args.duration * 1000)), "rtf": args.duration / wall,
            "missing": 0.0, "exit": 0, "startup": None}


def one_run(out: Path, mode: str, controller: str, extra: list, args) -> dict:
    if extra is None:
        return plain_run(controller, args)
    fifo = FIFO in extra
    extra = [argument for argument in extra if argument != FIFO]
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), "--mode", mode,
               "--duration", str(args.duration), "--controller", controller, "--case", str(args.case), *extra]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if fifo:
        loop_at_fifo(process, out)
    _, errors = process.communicate()
    process.stderr = errors
    summary = out / "summary.json"  # the run's outcome as the launcher wrote it (never a node's log)
    if not summary.exists():
        print(f"warning: run {out.name} ended without a summary (exit {process.returncode}):\n"
              f"{process.stderr[-800:]}", file=sys.stderr)
        return {"status": "failed", "samples": 0, "rtf": 0.0, "missing": 1.0, "exit": process.returncode,
                "startup": None}
    result = json.loads(summary.read_text())
    samples = result["samples"]
    return {"status": result["ended"]["status"], "samples": samples, "rtf": result["real_time_factor"],
            "missing": result["diagnostics"].get("missing_commands", 0) / max(samples, 1),
            "exit": process.returncode, "startup": result.get("startup_seconds")}


def loop_at_fifo(process: subprocess.Popen, out: Path) -> None:
    """Put the run's plant, fk and controller at SCHED_FIFO 50 once its sample 0 is out (as realtime mode does)."""
    log = out / "logs" / "plant.log"
    while process.poll() is None and lines.started_at(log.read_text() if log.exists() else "") is None:
        time.sleep(0.01)
    children = subprocess.run(["pgrep", "-P", str(process.pid)], capture_output=True, text=True).stdout.split()
    for pid in map(int, children):
        command = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
        if any(name in command for name in LOOP):
            os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(50))  # its main thread, as enter_realtime


def spread(values, fmt):
    return f"{fmt.format(statistics.median(values))} ({fmt.format(min(values))}-{fmt.format(max(values))})"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--case", type=int, default=2)
    args = parser.parse_args()
    results = {}
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as folder:
        for round_ in range(args.repeat):  # interleaved, so drift of the machine hits every configuration
            for index, (_layout, mode, controller, extra) in enumerate(CONFIGS):
                out = Path(folder) / f"{round_}_{index}"
                results.setdefault(index, []).append(one_run(out, mode, controller, extra, args))
    print(f"case {args.case}, {args.duration:g} s simulated, {args.repeat} runs each, median (min-max); "
          f"{(time.monotonic() - started) / 60:.1f} min\n")
    print("| layout | mode | controller | real-time factor | samples/s | missed deadlines | start-up (s) | "
          "runs completed |")
    print("|---|---|---|---:|---:|---:|---:|---:|")
    for index, (layout, mode, controller, _) in enumerate(CONFIGS):
        runs = results[index]
        rtf = [r["rtf"] for r in runs]
        missed = spread([100 * r["missing"] for r in runs], "{:.1f}") + " %" if mode == "realtime" else "-"
        startups = [r["startup"] for r in runs if r["startup"] is not None]
        startup = spread(startups, "{:.2f}") if startups else "-"
        completed = sum(r["status"] == "finished" for r in runs)
        print(f"| {layout} | {mode} | {controller} | {spread(rtf, '{:.2f}')} | {statistics.median(rtf) * 1000:.0f} | "
              f"{missed} | {startup} | {completed}/{len(runs)} |")
    rate = {CONFIGS[index][0]: statistics.median(r["rtf"] for r in results[index]) for index in (0, 1, 2, 3)}
    five, composed, plain = rate["separate processes"], rate["composed (one process)"], rate[PLAIN]
    print("\n| computed torque, lockstep | ratio | target |\n|---|---:|---:|")
    print(f"| five processes / composed | {five / composed:.2f} | >= 0.7 |")
    print(f"| five processes / plain loop | {five / plain:.2f} | >= 0.5 |")
    print(f"| composed / plain loop | {composed / plain:.2f} | - |")
    print(f"| five processes with the scene node / without | "
          f"{five / rate['separate processes, no scene node']:.2f} | - |")
    startups = [r["startup"] for runs in results.values() for r in runs if r["startup"] is not None]
    if startups:
        print(f"| start-up, every run: the nodes' start to sample 0 | max {max(startups):.2f} s | <= 2 s |")
    print("\n" + json.dumps({str(k): v for k, v in results.items()}))


if __name__ == "__main__":
    main()
