"""Helpers for the tests that start the real node graph (separate processes over DDS)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from pm5dof_bringup.launch import reserve_domain

_HELD = []  # the lock files of the domains this test process reserved, held until it exits


def free_domain() -> str:
    """A ROS domain id for one test run, reserved the launcher's way (a lock file per id), so that test sessions,
    runs and benchmarks at the same time on this machine never share one; the launcher takes ROS_DOMAIN_ID as
    it is when set."""
    domain, handle = reserve_domain(use_environment=False)
    _HELD.append(handle)
    return str(domain)


def launch(out: Path, *arguments: str, domain: str | None = None, timeout: float = 240.0,
           env: dict | None = None) -> subprocess.CompletedProcess:
    """scripts/run.sh's launcher, as a subprocess; returns the finished process (output captured)."""
    environment = {**os.environ, "ROS_DOMAIN_ID": domain or free_domain(), **(env or {})}
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), *arguments]
    return subprocess.run(command, capture_output=True, text=True, env=environment, timeout=timeout)


def start(out: Path, *arguments: str, domain: str) -> subprocess.Popen:
    environment = {**os.environ, "ROS_DOMAIN_ID": domain}
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), *arguments]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=environment)
