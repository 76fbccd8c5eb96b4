"""The plant's run status: the constants of ``PlantDiagnostics.msg``, and their names for people."""
from __future__ import annotations

from pm5dof_msgs.msg import PlantDiagnostics as _Diagnostics

STARTING = _Diagnostics.STARTING
RUNNING = _Diagnostics.RUNNING
FINISHED = _Diagnostics.FINISHED
STOPPED = _Diagnostics.STOPPED          # the plant stopped the run: end stop, blow-up, command timeout (reason)
INTERRUPTED = _Diagnostics.INTERRUPTED  # SIGINT / SIGTERM before the end
NAMES = {STARTING: "starting", RUNNING: "running", FINISHED: "finished", STOPPED: "stopped",
         INTERRUPTED: "interrupted"}


def ended(status: int) -> bool:
    """True once the run is over, however it ended."""
    return status not in (STARTING, RUNNING)


def name(status: int) -> str:
    """``finished``, ``stopped``, ...; a value this version does not know named as such."""
    return NAMES.get(status, f"unknown status {status}")


def describe(status: int, reason: str = "") -> str:
    """``finished``, or ``stopped: end stop at t = ...``: the status name and its reason."""
    return f"{name(status)}: {reason}" if reason else name(status)
