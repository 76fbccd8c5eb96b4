"""ROS domain ids for runs, tests and benchmarks on one machine: each its own, so none hears another.

The reservation is ``domain_coordinator``'s (installed with the ROS wheels, used by ROS's own launch tests): a
domain id is held by a socket bound to port 32768 + id for as long as the holder keeps it, so two holders on the
machine never get the same id, across processes, and a holder that dies releases it. Ids are 1-100: the ROS 2
docs ("About Domain ID") advise 0-101 on Linux, since DDS's ports for higher ids (7400 + 250 id + a few per
participant) fall in the ephemeral range, where any outbound socket can hold one (seen with id 199: a run's
nodes never discovered each other); 0 is everyone's default.
"""
from __future__ import annotations

import contextlib
import os

DOMAIN_RANGE = range(1, 101)


def reserve_domain(use_environment: bool = True) -> tuple[int, contextlib.ExitStack | None]:
    """A ROS domain id nobody else on this machine holds, and the handle that holds it (``handle.close()``
    releases it; so does the process's end). ``ROS_DOMAIN_ID``, when set, is taken as it is (handle None)
    unless ``use_environment`` is False."""
    from domain_coordinator import domain_id

    if use_environment and os.environ.get("ROS_DOMAIN_ID"):
        return int(os.environ["ROS_DOMAIN_ID"]), None
    start = os.getpid() % len(DOMAIN_RANGE)
    tries = iter(range(len(DOMAIN_RANGE)))

    def selector() -> int:  # spread the processes' first tries over the range
        return DOMAIN_RANGE[(start + next(tries)) % len(DOMAIN_RANGE)]

    handle = contextlib.ExitStack()
    try:
        domain = handle.enter_context(domain_id(selector))
    except (RuntimeError, StopIteration) as exc:
        raise RuntimeError(f"no free ROS domain id in {DOMAIN_RANGE[0]}-{DOMAIN_RANGE[-1]}: too many runs at "
                           "once on this machine") from exc
    return domain, handle
