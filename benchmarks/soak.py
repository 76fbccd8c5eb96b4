#!/usr/bin/env python3
"""A long run and many runs at once: does the graph keep working and lose nothing? (issue 35, docs/robustness.md)

    python benchmarks/soak.py long [--duration 600] [--every 10]
    python benchmarks/soak.py crowd [--runs 4] [--duration 20] [--study-duration 1.0]

``long``: one lockstep run (computed torque, case 2) of ``--duration`` simulated seconds. Every ``--every`` wall
seconds it samples each node process's resident memory (``/proc/<pid>/status`` VmRSS) and the bag's size; at the
end it prints each node's memory at the start and the end and its growth per minute (a least-squares slope over
the run after its first minute), the bag's growth per simulated second and how far it is from a straight line,
and the recorder's count of every per-sample topic against the samples the plant says it ran (the last
``diagnostics`` of the bag).

``crowd``: ``--runs`` graph runs started at once beside a study of 12 plain-loop points on two Dask workers, on
this machine; then the same study alone. For each run: how it ended, its ROS domain, the bag's counts against the
plant's samples; that no two runs shared a domain; and that the study's numbers equal the study run alone.

Every figure comes from the runs' summary.json and bags (``pm5dof_bag.reader``), never from a log.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pm5dof_bag.reader import read_run
from pm5dof_graph.topics import PER_SAMPLE

ROOT = Path(__file__).resolve().parents[1]


def launcher(out: Path, *arguments: str) -> subprocess.Popen:
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), *arguments]
    environment = {key: value for key, value in os.environ.items() if key != "ROS_DOMAIN_ID"}  # a domain each
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=environment)


def node_processes(launcher_pid: int) -> dict[str, int]:
    """The launcher's node processes by name (``lib/pm5dof_bringup/node NAME``, or ``composed``)."""
    found = {}
    children = subprocess.run(["pgrep", "-P", str(launcher_pid)], capture_output=True, text=True).stdout.split()
    for pid in map(int, children):
        try:
            command = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
        except OSError:
            continue
        for i, part in enumerate(command):
            if "/lib/pm5dof_" in part:
                script = part.rsplit("/", 1)[-1]
                found[command[i + 1] if script == "node" and i + 1 < len(command) else script] = pid
    return found


def resident_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def bag_bytes(out: Path) -> int:
    return sum(path.stat().st_size for path in (out / "bag").glob("*.mcap")) if (out / "bag").is_dir() else 0


def counts(out: Path) -> dict:
    """The bag's message count of every per-sample topic, and the samples the plant says it ran."""
    run = read_run(out / "bag", fields={"diagnostics": ["samples"], **{name: [] for name in PER_SAMPLE}})
    diagnostics = run.by_name("diagnostics")
    plant_samples = int(diagnostics.fields["samples"][-1]) if len(diagnostics) else None
    per_topic = {name: len(run.by_name(name)) for name in PER_SAMPLE if run.has(name)}
    return {"plant_samples": plant_samples, "per_topic": per_topic,
            "lost": {name: plant_samples - n for name, n in per_topic.items() if plant_samples is not None
                     and n != plant_samples}}


def slope(times, values) -> float:
    return float(np.polyfit(np.asarray(times), np.asarray(values), 1)[0]) if len(times) > 1 else float("nan")


def long_run(args) -> int:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "long"
        process = launcher(out, "--duration", str(args.duration), "--controller", "computed_torque")
        began, samples = time.monotonic(), []  # (wall s, {node: MB}, bag bytes)
        while process.poll() is None:
            time.sleep(args.every)
            memory = {name: resident_mb(pid) for name, pid in node_processes(process.pid).items()}
            samples.append((time.monotonic() - began, memory, bag_bytes(out)))
        _, errors = process.communicate()
        summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
        print(f"long run: {args.duration:g} s simulated, lockstep computed torque, case 2; exit {process.returncode}; "
              f"wall {time.monotonic() - began:.0f} s; ended {summary.get('ended', {}).get('status', '?')}")
        if process.returncode != 0:
            print(errors[-2000:])
        nodes = sorted({name for _, memory, _ in samples for name in memory})
        print("\n| node | RSS after 1 min (MB) | RSS at the end (MB) | growth (MB/min, slope after 1 min) |")
        print("|---|---:|---:|---:|")
        for name in nodes:
            points = [(wall, memory[name]) for wall, memory, _ in samples
                      if memory.get(name) is not None and wall >= 60]
            if not points:
                continue
            walls, values = zip(*points, strict=True)
            print(f"| {name} | {values[0]:.1f} | {values[-1]:.1f} | {slope(walls, values) * 60:+.3f} |")
        grown = [(wall, size) for wall, _, size in samples if size > 0]
        tally = counts(out)
        if len(grown) > 2:
            walls, sizes = (np.asarray(v, dtype=float) for v in zip(*grown, strict=True))
            rate, offset = np.polyfit(walls, sizes, 1)
            worst = float(np.max(np.abs(sizes - (rate * walls + offset))))
            per_sample = bag_bytes(out) / max(tally["plant_samples"] or 1, 1)
            print(f"\nbag: {bag_bytes(out) / 1e6:.1f} MB at the end, {per_sample:.0f} B a sample; it grew "
                  f"{rate / 1e3:.1f} kB per wall second, at most {worst / 1e3:.0f} kB "
                  f"({100 * worst / bag_bytes(out):.2f} % of the bag) from that straight line over {len(grown)} points")
        print(f"recorder against plant: plant ran {tally['plant_samples']} samples; per topic {tally['per_topic']}; "
              f"lost: {tally['lost'] or 'none'}")
    return 0


STUDY = """study: {duration: %s, settle: 0.2}
grid: {controller: [pd, feedforward, computed_torque], seed: [1, 2, 3, 4]}
"""


def study_command(spec: Path, out: Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "pm5dof_study.cli", str(spec), "--out", str(out), "--workers", "2", "--quiet"]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def study_numbers(out: Path) -> dict:
    from pm5dof_study.results import read_points

    return {row["id"]: row.get("metrics", {}).get("rms") for row in read_points(out / "points.csv")}


def crowd(args) -> int:
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        spec = folder / "study.yaml"
        spec.write_text(STUDY % args.study_duration)
        began = time.monotonic()
        runs = {f"run{i}": launcher(folder / f"run{i}", "--duration", str(args.duration), "--seed", str(i))
                for i in range(args.runs)}
        study = study_command(spec, folder / "study_crowded")
        for process in [*runs.values(), study]:
            process.communicate()
        crowded = time.monotonic() - began
        print(f"crowd: {args.runs} graph runs of {args.duration:g} s and a study of 12 points on 2 workers at once: "
              f"{crowded:.0f} s wall\n")
        print("| run | exit | ended | ROS domain | plant samples | bag per topic equal to them |")
        print("|---|---:|---|---:|---:|---|")
        domains = []
        for name, process in runs.items():
            out = folder / name
            summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
            info = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
            domains.append(info.get("ros_domain_id"))
            ended = summary.get("ended", {})
            tally = counts(out) if (out / "bag" / "metadata.yaml").exists() else {"plant_samples": None, "lost": {}}
            equal = "yes" if tally["plant_samples"] and not tally["lost"] else f"no: {tally['lost']}"
            print(f"| {name} | {process.returncode} | {ended.get('status', '?')}"
                  f"{': ' + ended['reason'] if ended.get('reason') else ''} | {info.get('ros_domain_id')} | "
                  f"{tally['plant_samples']} | {equal} |")
        print(f"\ndomains: {len(set(domains))} distinct of {len(domains)}")
        alone_began = time.monotonic()
        alone = study_command(spec, folder / "study_alone")
        alone.communicate()
        together, apart = study_numbers(folder / "study_crowded"), study_numbers(folder / "study_alone")
        same = together == apart and len(together) == 12
        print(f"study: exit {study.returncode} beside the runs, {alone.returncode} alone "
              f"({time.monotonic() - alone_began:.0f} s); {len(together)} points; the same RMS errors bit for bit: "
              f"{'yes' if same else 'no'}")
        if not same:
            differing = sorted(key for key in set(together) | set(apart) if together.get(key) != apart.get(key))
            print(f"  differing points: {differing}")
        print(f"\nmedian exit of the runs: {statistics.median(p.returncode for p in runs.values())}")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    verbs = parser.add_subparsers(dest="verb", required=True)
    long_parser = verbs.add_parser("long")
    long_parser.add_argument("--duration", type=float, default=600.0)
    long_parser.add_argument("--every", type=float, default=10.0)
    crowd_parser = verbs.add_parser("crowd")
    crowd_parser.add_argument("--runs", type=int, default=4)
    crowd_parser.add_argument("--duration", type=float, default=20.0)
    crowd_parser.add_argument("--study-duration", type=float, default=1.0)
    args = parser.parse_args()
    return long_run(args) if args.verb == "long" else crowd(args)


if __name__ == "__main__":
    sys.exit(main())
