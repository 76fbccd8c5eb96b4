"""Timings of a node's parts, sample by sample, for the loop's cost table (``benchmarks/loop_cost.py``).

Off unless the environment variable ``PM5DOF_PROBE`` names a folder. On, a node records each part it marks
(``decode leg_state``, ``compute``, ``encode command``, ``publish command``, ...): the sample, the wall time at
its start (``CLOCK_MONOTONIC``, one clock for every process of a machine, so a hop's latency is the reader's
start of ``decode X`` minus the writer's start of ``publish X``), and its wall and thread-CPU durations. At the
end it writes them to ``FOLDER/<node>.npz`` with the process's CPU time, in all and from its first mark on (the
loop's, without the start-up). Off, a mark costs two calls that return at once.
"""
from __future__ import annotations

import os
import resource
import time
from pathlib import Path

import numpy as np

ENVIRONMENT = "PM5DOF_PROBE"


class Probe:
    def __init__(self, node: str):
        folder = os.environ.get(ENVIRONMENT)
        self.node = node
        self.folder = Path(folder) if folder else None
        self.parts: dict[str, list] = {}
        self.first_cpu_ns = None

    def start(self):
        """A part's start, to hand to ``stop``; None when the probe is off."""
        if self.folder is None:
            return None
        return time.monotonic_ns(), time.thread_time_ns()

    def stop(self, action: str, what: str, sample: int, started):
        """Record the part ``action what`` (``publish command``) of ``sample`` begun at ``started``; return a start
        for the part that follows."""
        if started is None:
            return None
        wall, cpu = time.monotonic_ns(), time.thread_time_ns()
        if self.first_cpu_ns is None:  # the process's CPU so far is its start-up's, not the loop's
            self.first_cpu_ns = process_cpu_ns()
        self.parts.setdefault(f"{action} {what}", []).append((sample, started[0], wall - started[0],
                                                               cpu - started[1]))
        return wall, cpu

    def save(self) -> Path | None:
        if self.folder is None:
            return None
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"{self.node}.npz"
        arrays = {f"{part}": np.array(rows, dtype=np.int64).reshape(-1, 4) for part, rows in self.parts.items()}
        total = process_cpu_ns()
        np.savez(path, process_cpu_ns=np.int64(total), loop_cpu_ns=np.int64(total - (self.first_cpu_ns or total)),
                 **arrays)
        return path


def process_cpu_ns() -> int:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return int((usage.ru_utime + usage.ru_stime) * 1e9)


def load(folder: Path) -> dict[str, dict]:
    """Each node's parts as written by ``Probe.save``: {node: {part: array (n, 4) of sample, start_ns, wall_ns,
    cpu_ns}, "process_cpu_ns" and "loop_cpu_ns"}."""
    nodes = {}
    for path in sorted(Path(folder).glob("*.npz")):
        with np.load(path) as data:
            nodes[path.stem] = {key: data[key] for key in data.files}
    return nodes
