"""The suite's tiers, enforced.

Every test is in exactly one tier, by its markers:
- ``unit`` (no marker needed): in this process only; ``scripts/test.sh --fast`` runs these;
- ``slow``: starts another process (a command line, a Dask cluster) or takes long in this one;
- ``ros``: starts real ROS 2 processes over DDS (the node graph), or opens an rclpy context here.

A test that starts a process (``subprocess``, ``multiprocessing``, ``os.fork``) or an rclpy context without the
marker of its tier fails, naming what it started and the marker to add: the fast tier stays fast and honest.
"""
from __future__ import annotations

import multiprocessing.process
import os
import signal
import subprocess

import pytest

PROCESS_MARKERS = ("slow", "ros")


def pytest_sessionstart(session):
    """A suite started in the background by a non-interactive shell (``(scripts/test.sh &)``, nohup in a script)
    inherits SIGINT ignored, and so would every process it starts: Python then installs no KeyboardInterrupt,
    and the tests that interrupt a study or a run as Ctrl-C does would see the interrupt ignored. The default
    is restored here, so the processes the tests start see SIGINT as a terminal's Ctrl-C delivers it.

    matplotlib lists the system's fonts with ``fc-list`` (a process) the first time it is imported on a
    machine, then caches them: done here, before any test's guard, so that on a fresh machine the first unit test
    that draws a figure does not fail as a test that starts a process."""
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib import font_manager  # noqa: F401  (its import builds the font cache)
    except Exception:  # noqa: BLE001 - no matplotlib, or its cache being written by another session: the test
        pass             # that draws first builds it then


def pytest_collection_modifyitems(items):
    for item in items:
        if not any(item.get_closest_marker(name) for name in PROCESS_MARKERS):
            item.add_marker(pytest.mark.unit)


class TierError(AssertionError):
    pass


@pytest.fixture(autouse=True)
def _tier_guard(request, monkeypatch):
    """Fail a unit test that starts a process or an rclpy context (see the module's docstring)."""
    if any(request.node.get_closest_marker(name) for name in PROCESS_MARKERS):
        yield
        return

    def refuse(what: str, marker: str = "slow"):
        raise TierError(f"{request.node.nodeid} {what} but is not marked: add @pytest.mark.{marker} "
                        f"(tests/conftest.py: unit tests start no process)")

    original_popen_init = subprocess.Popen.__init__
    original_start = multiprocessing.process.BaseProcess.start

    def popen_init(self, args, *rest, **options):
        refuse(f"starts a process ({args if isinstance(args, str) else ' '.join(map(str, args))[:120]})")
        return original_popen_init(self, args, *rest, **options)

    def process_start(self):
        refuse(f"starts a multiprocessing process ({self.name})")
        return original_start(self)

    def fork():
        refuse("forks")

    monkeypatch.setattr(subprocess.Popen, "__init__", popen_init)
    monkeypatch.setattr(multiprocessing.process.BaseProcess, "start", process_start)
    monkeypatch.setattr(os, "fork", fork)
    try:
        import rclpy
    except ImportError:  # a tree without ROS: nothing to guard
        rclpy = None
    if rclpy is not None:
        def init(*args, **kwargs):
            refuse("opens an rclpy context (DDS participants)", "ros")

        monkeypatch.setattr(rclpy, "init", init)
    yield
