#!/usr/bin/env python3
"""Where a sample's time goes in the lockstep loop: per node and per part, CPU and wall time, and the critical path.

    python benchmarks/loop_cost.py [--duration 5] [--controller computed_torque] [--composed] [--case 2]

Runs scripts/run.sh's launcher with the nodes' probes on (``PM5DOF_PROBE``, pm5dof_graph.probe), then a run of
the same configuration with them off, and prints:
- per node, per part (decode, compute, encode, publish per topic, the recorder's writes): calls per sample and
  the median wall and thread-CPU microseconds, and the process's CPU per sample, of which what no part covers is
  the executor, rclpy's take and DDS on the reading side;
- each hop's latency (the reader's start of decoding sample k minus the writer's start of publishing it);
- the critical path of a sample, command k received by the plant -> command k+1 received, split into its
  segments (their medians; the period's median is measured apart);
- the real-time factor with the probes off and on, so the probes' own cost is seen.
Samples before --skip are left out (the start). Medians over the run's samples; p90 beside the hops.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from graph_rate import plain_loop_seconds  # benchmarks/, this script's folder

from pm5dof_graph import probe
from pm5dof_loop.graph import GRAPH

SAMPLE, START, WALL, CPU = range(4)
# The loop's hops: (writer, topic, reader)
# (the recorder's writes carry no sample number: its hops are not measured)
HOPS = [("plant", "leg_state", "fk"), ("plant", "leg_state", "controller"), ("fk", "estimate", "controller"),
        ("controller", "command", "plant")]


def run(out: Path, args, probed: bool) -> float:
    environment = {**os.environ, probe.ENVIRONMENT: str(out / "probe")} if probed else None
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out / "run"), "--mode",
               "lockstep", "--duration", str(args.duration), "--controller", args.controller, "--case",
               str(args.case), *(["--composed"] if args.composed else [])]
    done = subprocess.run(command, capture_output=True, text=True, env=environment)
    summary = out / "run" / "summary.json"  # the launcher's account of the run (never a node's log)
    if done.returncode != 0 or not summary.exists():
        raise SystemExit(f"the run failed (exit {done.returncode}):\n{done.stderr[-2000:]}")
    return float(json.loads(summary.read_text())["real_time_factor"])


def by_sample(rows: np.ndarray, column: int, skip: int) -> dict[int, int]:
    return {int(sample): int(value) for sample, value in zip(rows[:, SAMPLE], rows[:, column], strict=True)
            if sample >= skip}


def median_us(values) -> float:
    return statistics.median(values) / 1e3 if len(values) else float("nan")


def composed_process(nodes: dict) -> dict:
    """Composed, every node's file holds the one process's CPU, counted from that node's first mark on: the
    earliest, the largest, is the loop's."""
    return max(nodes.values(), key=lambda parts: int(parts["loop_cpu_ns"]))


def part_table(nodes: dict, samples: int, skip: int, composed: bool) -> list[str]:
    lines = ["| node | part | calls per sample | wall (us) | CPU (us) | CPU per sample (us) |",
             "|---|---|---:|---:|---:|---:|"]
    marked = {}  # node -> CPU microseconds per sample in its marked parts
    for node, parts in nodes.items():
        marked[node] = 0.0
        for part in sorted(k for k in parts if not k.endswith("_cpu_ns")):
            rows = parts[part]
            steady = rows[(rows[:, SAMPLE] >= skip) | (rows[:, SAMPLE] < 0)]
            if not len(steady):
                continue
            per_sample = rows[:, CPU].sum() / 1e3 / samples
            marked[node] += per_sample
            subscribers = ""
            if part.startswith("publish "):
                readers = len(GRAPH.subscribed_by.get(part.split()[1], ())) + 1  # + the recorder
                subscribers = f" ({readers} reader{'s' if readers > 1 else ''})"
            lines.append(f"| {node} | {part}{subscribers} | {len(rows) / samples:.2f} | "
                         f"{median_us(steady[:, WALL]):.1f} | {median_us(steady[:, CPU]):.1f} | {per_sample:.1f} |")
    processes = {"graph (every node)": (composed_process(nodes), sum(marked.values()))} if composed else \
        {node: (parts, marked[node]) for node, parts in nodes.items()}
    for owner, (parts, covered) in processes.items():
        process = int(parts["loop_cpu_ns"]) / 1e3 / samples
        lines.append(f"| {owner} | **process CPU from sample 0 on** | | | | **{process:.0f}** |")
        lines.append(f"| {owner} | what no part covers: executor, take, DDS | | | | {process - covered:.0f} |")
    return lines


def hop_table(nodes: dict, skip: int) -> list[str]:
    lines = ["| hop | latency median (us) | p90 (us) | samples |", "|---|---:|---:|---:|"]
    for writer, topic, reader in HOPS:
        if writer not in nodes or reader not in nodes:
            continue
        published = nodes[writer].get(f"publish {topic}")
        received = nodes[reader].get(f"decode {topic}")
        if published is None or received is None:
            continue
        sent, got = by_sample(published, START, skip), by_sample(received, START, skip)
        delays = [got[k] - sent[k] for k in sent if k in got]
        if delays:
            lines.append(f"| {writer} -> {reader} ({topic}) | {median_us(delays):.0f} | "
                         f"{np.percentile(delays, 90) / 1e3:.0f} | {len(delays)} |")
    return lines


def critical_path(nodes: dict, skip: int, needs_estimate: bool) -> list[str]:
    """Command k at the plant -> command k+1 at the plant, in segments: each a difference of two marks' starts
    (sample numbers: the plant's leg_state k+1 answers command k)."""
    def starts(node, part):
        return by_sample(nodes[node][part], START, skip) if part in nodes.get(node, {}) else {}

    command_in = starts("plant", "decode command")
    marks = [("plant", "decode command", 0), ("plant", "publish leg_state", 1)]
    if needs_estimate:
        marks += [("fk", "decode leg_state", 1), ("fk", "publish estimate", 1), ("controller", "decode estimate", 1)]
    else:
        marks += [("controller", "decode leg_state", 1)]
    marks += [("controller", "compute law", 1), ("controller", "publish command", 1), ("plant", "decode command", 1)]
    names = {("plant", "publish leg_state"): "plant: command in -> leg_state out (decode, guard, physics, encode)",
             ("fk", "decode leg_state"): "hop plant -> fk (publish to 3 readers, wake-up, take)",
             ("fk", "publish estimate"): "fk: decode, estimate, encode",
             ("controller", "decode estimate"): "hop fk -> controller",
             ("controller", "decode leg_state"): "hop plant -> controller",
             ("controller", "compute law"): "controller: decode, wait for its other inputs",
             ("controller", "publish command"): "controller: law, encode",
             ("plant", "decode command"): "hop controller -> plant (publish to 2 readers, wake-up, take)"}
    series = [starts(node, part) for node, part, _ in marks]
    lines = ["| segment | median (us) | share |", "|---|---:|---:|"]
    ks = [k for k in command_in if all(k + offset in s for s, (_, _, offset) in zip(series, marks, strict=True))]
    if not ks:
        return lines + ["| (no complete sample) | | |"]
    periods = [series[-1][k + 1] - series[0][k] for k in ks]
    total = statistics.median(periods)
    for index in range(1, len(marks)):
        deltas = [series[index][k + marks[index][2]] - series[index - 1][k + marks[index - 1][2]] for k in ks]
        segment = statistics.median(deltas)
        lines.append(f"| {names[marks[index][:2]]} | {segment / 1e3:.0f} | {segment / total:.0%} |")
    lines.append(f"| **sample period** (median; the segments' medians need not add up to it) | "
                 f"**{total / 1e3:.0f}** | |")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--controller", default="computed_torque", choices=("pd", "feedforward", "computed_torque"))
    parser.add_argument("--case", type=int, default=2)
    parser.add_argument("--composed", action="store_true")
    parser.add_argument("--skip", type=int, default=200, help="samples of the start left out")
    args = parser.parse_args(argv)
    samples = int(round(args.duration * 1000))
    with tempfile.TemporaryDirectory() as folder:
        plain = run(Path(folder) / "off", args, probed=False)
        probed = run(Path(folder) / "on", args, probed=True)
        nodes = probe.load(Path(folder) / "on" / "probe")
    layout = "composed (one process)" if args.composed else "five processes"
    print(f"{layout}, lockstep, {args.controller}, case {args.case}, {args.duration:g} s ({samples} samples); "
          f"real-time factor {plain:.2f} with the probes off, {probed:.2f} on\n")
    print("\n".join(part_table(nodes, samples, args.skip, args.composed)) + "\n")
    print("\n".join(hop_table(nodes, args.skip)) + "\n")
    print("\n".join(critical_path(nodes, args.skip, args.controller == "computed_torque")) + "\n")
    print("\n".join(cpu_bound(nodes, samples, plain_loop_cpu(args), args.composed)))
    return 0


def plain_loop_cpu(args) -> float:
    """CPU microseconds per sample of the plain closed loop (pm5dof_loop.simulation), in a fresh interpreter."""
    _, seconds = plain_loop_seconds(args.case, args.controller, args.duration)
    return seconds * 1e6 / int(round(args.duration * 1000))


def cpu_bound(nodes: dict, samples: int, plain: float, composed: bool) -> list[str]:
    """What the CPU alone allows: the graph's CPU per sample spread over every core is a floor under its period."""
    import os

    cores = os.cpu_count() or 1
    processes = [composed_process(nodes)] if composed else nodes.values()
    graph = sum(int(parts["loop_cpu_ns"]) for parts in processes) / 1e3 / samples
    floor = graph / cores
    return [f"CPU per sample: the graph {graph:.0f} us, the plain loop {plain:.0f} us (the same computation without "
            f"messaging); spread over all {cores} cores the graph's period cannot fall below "
            f"{floor:.0f} us: at most {1e3 / floor:.2f}x real time, {plain / floor:.2f} of the plain loop's rate"]


if __name__ == "__main__":
    sys.exit(main())
