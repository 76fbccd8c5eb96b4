"""The lines a node prints for its supervisor: each written and read here, nowhere else.

A node's process writes its log (``<out>/logs/<node>.log``); the supervisor (``pm5dof_bringup.supervisor``) reads
five kinds of line from it, and a user reads the same lines:

- ``NAME: ready``: every node, when its start gate opens (``handshake``); read for which node a start that hangs
  waits for;
- ``plant: sample 0 at wall clock T``: the node that starts the run, at sample 0; read for that the run has
  started, and its start-up;
- ``progress t=... s of ... s, real-time factor ...``: the same node, every ``progress_period``; the live line;
- ``error: ...``: a node that fails, in one line (the detail above it); the one-line reason the run names;
- ``NAMES: exit CODE, cpu S s``: ``spin.run_nodes``, last, before rclpy's teardown; the exit code of a node hung
  in its teardown.

Everything else of a run's outcome travels in messages (the latched ``diagnostics``, the bag) and in the
launcher's ``summary.json``: benchmarks read that, never a log.
"""
from __future__ import annotations

import re
import time


# ----------------------------------------------------------------------------- ready
def ready(name: str) -> str:
    return f"{name}: ready"


def said_ready(name: str, text: str) -> bool:
    """Whether a log's ``text`` holds node ``name``'s ready line."""
    return f"\n{ready(name)}\n" in f"\n{text}\n"


# ----------------------------------------------------------------------------- the run's start
_STARTED = "sample 0 at wall clock"
_STARTED_PATTERN = re.compile(r"^(\S+): " + re.escape(_STARTED) + r" ([\d.]+)$", re.MULTILINE)


def started(name: str, wall: float | None = None) -> str:
    """The starting node's line at sample 0, with the wall clock (epoch seconds): the supervisor measures the
    start-up with it whenever it reads the log."""
    return f"{name}: {_STARTED} {time.time() if wall is None else wall:.6f}"


def started_at(text: str) -> float | None:
    """The wall clock of the start line in a log's ``text``, or None if the run has not started there."""
    match = _STARTED_PATTERN.search(text)
    return float(match.group(2)) if match else None


# ----------------------------------------------------------------------------- progress
_PROGRESS = "progress "


def progress(time_s: float, duration: float, real_time_factor: float) -> str:
    return f"{_PROGRESS}t={time_s:.3f} s of {duration:g} s, real-time factor {real_time_factor:.2f}"


def last_progress(text: str) -> str | None:
    """The newest progress of a log's ``text`` (without its keyword), or None."""
    for line in reversed(text.splitlines()):
        if line.startswith(_PROGRESS):
            return line[len(_PROGRESS):]
    return None


def progress_count(text: str) -> int:
    """How many progress lines a log's ``text`` holds (one per ``progress_period`` of simulated time)."""
    return sum(1 for line in text.splitlines() if line.startswith(_PROGRESS))


# ----------------------------------------------------------------------------- errors
_ERROR = "error: "


def error(reason: str) -> str:
    return f"{_ERROR}{reason}"


def last_error(text: str) -> str:
    """The reason of the last error line in a log's ``text``, or ''."""
    for line in reversed(text.splitlines()):
        if line.startswith(_ERROR):
            return line[len(_ERROR):]
    return ""


# ----------------------------------------------------------------------------- exit
_EXIT_PATTERN = re.compile(r"^\S.*: exit (-?\d+), cpu \d")


def exit_line(names: str, code: int, cpu_seconds: float) -> str:
    return f"{names}: exit {code}, cpu {cpu_seconds:.2f} s"


def printed_exit(last_line: str) -> int | None:
    """The exit code a process printed as its last line, or None if ``last_line`` is not an exit line."""
    match = _EXIT_PATTERN.match(last_line)
    return int(match.group(1)) if match else None
