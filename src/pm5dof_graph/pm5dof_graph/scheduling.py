"""How the graph's processes are scheduled: realtime priority for the realtime loop, and how a process says it.

The supervisor asks ``realtime_scheduling`` whether the system allows SCHED_FIFO, and gives the loop's processes
their priority in ``RT_PRIORITY_VARIABLE``; each such node calls ``enter_realtime`` when its start gate opens.
"""
from __future__ import annotations

import os

from .params import Param

REALTIME_PRIORITY = 50  # SCHED_FIFO priority of the realtime loop's processes (ros2_control's update thread: 50)
RT_PRIORITY = Param("rt_priority", kind=int, default=REALTIME_PRIORITY, minimum=0, maximum=99,
                    description="SCHED_FIFO priority of the realtime loop's processes (0: normal scheduling)")
RT_PRIORITY_VARIABLE = "PM5DOF_RT_PRIORITY"  # set by the supervisor for the realtime loop's processes


def realtime_scheduling(priority: int) -> str | None:
    """None if this system lets a process take SCHED_FIFO at ``priority`` (tried on the calling process, which
    then goes back to normal scheduling), else why not."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        return f"{exc.strerror or exc} (needs root or CAP_SYS_NICE, or an rtprio limit: ulimit -r)"
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return None


def enter_realtime() -> None:
    """SCHED_FIFO at the priority the supervisor gave this process (``RT_PRIORITY_VARIABLE``), if any: called by
    a node when its start gate opens, so that its imports and its start-up wait at normal priority and do not
    starve the graph's other processes while they start (checked beforehand by ``realtime_scheduling``)."""
    priority = int(os.environ.get(RT_PRIORITY_VARIABLE, "0") or 0)
    if priority and os.sched_getscheduler(0) != os.SCHED_FIFO:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))


def scheduling_text(pid: int = 0) -> str:
    """How a process is scheduled, as the nodes say it at start: 'SCHED_FIFO 50' or 'normal (nice 0)'."""
    policy = os.sched_getscheduler(pid)
    if policy in (os.SCHED_FIFO, os.SCHED_RR):
        name = "SCHED_FIFO" if policy == os.SCHED_FIFO else "SCHED_RR"
        return f"{name} {os.sched_getparam(pid).sched_priority}"
    return f"normal (nice {os.getpriority(os.PRIO_PROCESS, pid)})"
