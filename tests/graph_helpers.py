"""Helpers for the tests that start the real node graph (separate processes over DDS)."""
from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

_DOMAINS = itertools.count(30 + os.getpid() % 40)


def free_domain() -> str:
    """A ROS domain id for one test run (pytest-local; the launcher takes ROS_DOMAIN_ID when set)."""
    return str(next(_DOMAINS) % 100 + 1)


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
