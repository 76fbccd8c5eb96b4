"""Helpers for the tests that start the real node graph (separate processes over DDS)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from pm5dof_graph import lines
from pm5dof_graph.domains import reserve_domain

ROOT = Path(__file__).resolve().parents[1]
_HELD = []  # the lock files of the domains this test process reserved, held until it exits


def free_domain() -> str:
    """A ROS domain id for one test run, reserved the launcher's way (domain_coordinator), so that test sessions,
    runs and benchmarks at the same time on this machine never share one; the launcher takes ROS_DOMAIN_ID as
    it is when set."""
    domain, handle = reserve_domain(use_environment=False)
    _HELD.append(handle)
    return str(domain)


def launch(out: Path, *arguments: str, domain: str | None = None, timeout: float = 240.0,
           env: dict | None = None, python: str | os.PathLike | None = None,
           cwd: str | os.PathLike | None = None) -> subprocess.CompletedProcess:
    """scripts/run.sh's launcher, as a subprocess (by ``python``: this one unless given; from ``cwd``); returns the
    finished process (output captured)."""
    environment = {**os.environ, "ROS_DOMAIN_ID": domain or free_domain(), **(env or {})}
    command = [str(python or sys.executable), "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), *arguments]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=environment,
                               cwd=cwd)
    output, errors = finish(process, timeout)
    return subprocess.CompletedProcess(command, process.returncode, output, errors)


def finish(process: subprocess.Popen, timeout: float, grace: float = 30.0):
    """``process.communicate(timeout)``, but a process still running at the timeout is stopped the way a user
    stops a run, by SIGTERM (the launcher then stops its nodes, which run in sessions of their own and would
    outlive a SIGKILLed launcher), and killed only if it has not exited ``grace`` seconds later; the timeout
    is raised either way, with the output so far."""
    try:
        return process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.terminate()
        try:
            output, errors = process.communicate(timeout=grace)
        except subprocess.TimeoutExpired:
            process.kill()
            output, errors = process.communicate()
        raise subprocess.TimeoutExpired(process.args, timeout, output=output, stderr=errors) from None


def start(out: Path, *arguments: str, domain: str, python: str | os.PathLike | None = None,
          cwd: str | os.PathLike | None = None) -> subprocess.Popen:
    environment = {**os.environ, "ROS_DOMAIN_ID": domain}
    command = [str(python or sys.executable), "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), *arguments]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=environment,
                            cwd=cwd)


def param_command(*arguments: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """scripts/pm5dof-param as a user types it."""
    return subprocess.run([str(ROOT / "scripts" / "pm5dof-param"), *arguments], capture_output=True, text=True,
                          timeout=timeout)


def progress_lines(out: Path, process: subprocess.Popen, at_least: int, timeout: float = 120.0,
                   log: str = "plant.log") -> int:
    """Wait until the plant's log (``graph.log`` for ``--composed``) holds ``at_least`` progress lines (one per
    simulated second); return how many it holds. Fails if the run ends or the wait times out first."""
    log = out / "logs" / log
    deadline = time.monotonic() + timeout
    while True:
        count = lines.progress_count(log.read_text()) if log.exists() else 0
        if count >= at_least:
            return count
        assert process.poll() is None, f"the run ended before {at_least} progress lines"
        assert time.monotonic() < deadline, f"no {at_least} progress lines within {timeout:g} s"
        time.sleep(0.1)


def child(process: subprocess.Popen, name: str) -> int:
    """The pid of the launcher's process of node ``name`` (``lib/pm5dof_bringup/node NAME``)."""
    for pid in subprocess.run(["pgrep", "-P", str(process.pid)], capture_output=True, text=True).stdout.split():
        try:
            command = open(f"/proc/{pid}/cmdline").read()
        except OSError:  # a short-lived child (the launcher's git calls) gone since pgrep listed it
            continue
        if f"lib/pm5dof_bringup/node\0{name}\0" in command:
            return int(pid)
    raise AssertionError(f"no {name} process under the launcher")


def node_command(node: str, *parameters: str, scenario: str = "case1", files=()) -> list[str]:
    """Node ``node``'s command line as the launcher builds it (``lib/pm5dof_bringup/node NAME``): the params files
    of a run of ``scenario`` (then ``files``), then each ``name:=value`` of ``parameters``."""
    from ament_index_python.packages import get_package_prefix

    from pm5dof_plant.scenario import run_files

    path = Path(get_package_prefix("pm5dof_bringup")) / "lib" / "pm5dof_bringup" / "node"
    command = [str(path), node, "--ros-args"]
    for file in run_files(scenario, files):
        command += ["--params-file", str(file)]
    for parameter in parameters:
        command += ["-p", parameter]
    return command
