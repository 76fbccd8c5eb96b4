"""Mutation testing of the pure libraries with mutmut (pinned in requirements.txt): small changes are planted in
each module one at a time (an operator flipped, a constant changed, a line dropped) and the module's tests run
against each; a mutant the tests do not notice "survives". Not run by CI (it takes long): run it by hand.

    python benchmarks/mutation.py [--modules friction disturbance ...] [--out results/mutation.json]
    python benchmarks/mutation.py --modules NAME --survivors EARLIER.json --out LATER.json  # survivors, new tests

mutmut changes the files in place (and puts each back), so run it in a tree where nothing else runs: a worktree
(`git worktree add ../mut HEAD`, then `colcon build --symlink-install` there) keeps the working tree free. The
compiled model's generator (pm5dof_plant.symbolic, .compiled) is left out: each of its mutants would rebuild the
C library (25 s); its tests against reference values, MuJoCo and the numeric model stand for it. Strings are not
mutated (SKIPPED below says why). Prints each
module's mutants, killed (timeouts count as killed: the mutant hangs the tests) and survivors, and the kill rate;
with --out, writes them and each survivor's diff. A mutmut that makes no progress for ten minutes, or runs no test
for 30 s (its hang between two mutants), is killed and started again (it resumes from its cache), as is one that
ends with mutants untested, at most 20 times.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path.cwd()
# A mutant that makes the tests loop for ever (a loop's counter mutated) is ended by coreutils' timeout after
# HANG_SECONDS and counts as killed (it hangs the tests): mutmut's own timeout ends the shell, not the tests in it.
HANG_SECONDS = 120
# Each run first drops the repository's compiled bytecode: a mutant of the same length written within the same
# second as the original (``*`` -> ``/``, ``[-1]`` -> ``[-2]``) would otherwise run from the stale .pyc and "survive".
FAST = ("bash -c \"find build src -name __pycache__ -type d -prune -exec rm -rf {} + ; "
        f"timeout {HANG_SECONDS} python -m pytest -x -q -p no:cacheprovider ")
MODULES = {  # name: (file, the tests that cover it, fastest first[, their marker: 'not ros' unless given])
    "friction": ("src/pm5dof_plant/pm5dof_plant/friction.py",
                 "tests/plant/test_plant.py tests/control/test_control.py"),
    "disturbance": ("src/pm5dof_plant/pm5dof_plant/disturbance.py",
                    "tests/plant/test_plant.py tests/control/test_control.py"),
    "signals": ("src/pm5dof_trajectory/pm5dof_trajectory/signals.py",
                "tests/control/test_control.py tests/graph/test_config.py"),
    "validation": ("src/pm5dof_trajectory/pm5dof_trajectory/validation.py", "tests/control/test_control.py"),
    "plant": ("src/pm5dof_plant/pm5dof_plant/plant.py", "tests/plant/test_plant.py tests/control/test_control.py"),
    "laws": ("src/pm5dof_control/pm5dof_control/laws.py", "tests/control/test_control.py"),
    "paper_laws": ("src/pm5dof_control/pm5dof_control/paper_laws.py", "tests/control/test_control.py"),
    "metrics": ("src/pm5dof_bag/pm5dof_bag/metrics.py", "tests/bag/test_analysis.py"),
    "model": ("src/pm5dof_plant/pm5dof_plant/model.py",
              "tests/plant/test_model.py tests/plant/test_plant.py tests/control/test_control.py"),
    # the closed loop with each estimator, then the FK tests that use the estimators (the training tests train
    # networks and never run estimators.py: 80 s a mutant for nothing), the training margin's region among them
    "estimators": ("src/pm5dof_fk/pm5dof_fk/estimators.py",
                   "tests/control/test_control.py tests/fk/test_estimators.py tests/fk/test_dnn.py "
                   "tests/fk/test_training.py::"
                   "test_a_training_margin_widens_the_data_but_not_the_scaling_or_the_evaluation"),
    # the part programs, the feed planner and jobs
    "gcode": ("src/pm5dof_trajectory/pm5dof_trajectory/gcode.py", "tests/trajectory/test_gcode.py"),
    "path_geometry": ("src/pm5dof_trajectory/pm5dof_trajectory/path_geometry.py",
                      "tests/trajectory/test_path_geometry.py tests/trajectory/test_feed_planner.py"),
    "feed_planner": ("src/pm5dof_trajectory/pm5dof_trajectory/feed_planner.py",
                     "tests/trajectory/test_feed_planner.py tests/trajectory/test_jobs.py"),
    "jobs": ("src/pm5dof_trajectory/pm5dof_trajectory/jobs.py", "tests/trajectory/test_jobs.py"),
    # identification: the unit tier's tests of each module (the recorded runs' are slow, and cover data.py)
    "fourier": ("src/pm5dof_trajectory/pm5dof_trajectory/fourier.py", "tests/ident/test_excitation.py"),
    "ident_regressor": ("src/pm5dof_ident/pm5dof_ident/regressor.py",
                        "tests/ident/test_regressor.py tests/ident/test_estimate.py"),
    "ident_base": ("src/pm5dof_ident/pm5dof_ident/base.py", "tests/ident/test_regressor.py"),
    "ident_estimate": ("src/pm5dof_ident/pm5dof_ident/estimate.py", "tests/ident/test_estimate.py"),
    "ident_identify": ("src/pm5dof_ident/pm5dof_ident/identify.py", "tests/ident/test_estimate.py"),
    # the open box: plug-ins, tool paths, sensors and drives, the live view's pure parts, the parameter values
    "plugins": ("src/pm5dof_graph/pm5dof_graph/plugins.py", "tests/plugins/test_plugins.py"),
    "tool_path": ("src/pm5dof_trajectory/pm5dof_trajectory/tool_path.py",
                  "tests/trajectory/test_feed_planner.py tests/plugins/test_plugins.py tests/graph/test_config.py"),
    "hardware": ("src/pm5dof_plant/pm5dof_plant/hardware.py",
                 "tests/plant/test_hardware.py tests/graph/test_config.py::"
                 "test_a_default_the_config_files_state_is_the_declared_one"),
    "scene": ("src/pm5dof_view/pm5dof_view/scene.py", "tests/view/test_scene.py"),
    "frames": ("src/pm5dof_view/pm5dof_view/frames.py", "tests/view/test_scene.py"),
    "view_messages": ("src/pm5dof_view/pm5dof_view/messages.py", "tests/view/test_scene.py"),
    "bridge_parameters": ("src/pm5dof_view/pm5dof_view/bridge_parameters.py",
                          "tests/view/test_bridge_parameters.py tests/graph/test_config.py::"
                          "test_a_default_the_config_files_state_is_the_declared_one"),
    "parameter_client": ("src/pm5dof_graph/pm5dof_graph/parameter_client.py", "tests/graph/test_parameter_client.py",
                         "ros or not ros"),
    # pm5dof-param and its run's daemon, against stand-ins for a run's nodes over DDS in the test's process
    "param_command": ("src/pm5dof_bringup/pm5dof_bringup/param.py", "tests/system/test_param_command.py",
                      "ros or not ros"),
    "param_daemon": ("src/pm5dof_bringup/pm5dof_bringup/param_daemon.py", "tests/system/test_param_command.py",
                     "ros or not ros"),
    # a thin rclpy wrapper: its test opens a context in the test's process (no other process)
    "tap": ("src/pm5dof_graph/pm5dof_graph/tap.py", "tests/graph/test_tap.py", "ros"),
    # the plant door: its contract and the MuJoCo plant through it (the graph's runs on it are the ros tier's)
    "physics": ("src/pm5dof_plant/pm5dof_plant/physics.py", "tests/mujoco/test_plant_door.py"),
    "mujoco_plant": ("src/pm5dof_mujoco/pm5dof_mujoco/plant.py", "tests/mujoco/test_plant_door.py"),
    "window": ("src/pm5dof_bag/pm5dof_bag/window.py", "tests/bag/test_analysis.py"),
    "streaming": ("src/pm5dof_bag/pm5dof_bag/streaming.py", "tests/bag/test_columns.py tests/bag/test_analysis.py"),
}
KILLED = ("ok_killed", "bad_timeout")
# mutmut ends a mutant's tests after baseline x multiplier + base seconds and counts it killed (a mutant that
# hangs them). Its defaults (2x, 0 s) let a machine busy with other work pass for a hang: a mutant the tests would
# not notice then counts as killed. Wider here, and the timeouts are reported apart.
TIME_MULTIPLIER, TIME_BASE = 4.0, 10.0
# Text is left alone: mutmut wraps a string in "XX...XX", which changes a parameter's description or a message's
# first and last words; the tests check the messages a user sees by their content (substrings), which such a
# mutant keeps, so every string would survive without saying anything about the code's behaviour.
SKIPPED = "string,fstring"
# A mutant's tests take under a minute and its timeout is 4x that + 10 s; ten minutes without a new status is a hang,
# and so is mutmut alone for IDLE_SECONDS with no test process under it (its hang between two mutants)
STALL_SECONDS, IDLE_SECONDS, MAX_RESTARTS = 600, 30, 20


def module(name: str) -> tuple[str, str]:
    """The module's file, checked to be the committed one, and the shell command that runs its tests on a mutant.

    mutmut writes each mutant into the file itself: a run killed mid-mutant leaves that mutant there, and the next
    run's baseline fails on it (0 mutants). Start only from the committed file. "|| exit 1": mutmut counts only exit
    code 1 as failing tests, so a mutant that is not valid Python (pytest exits 2: collection error) would count as
    a survivor."""
    path, tests, *marker = MODULES[name]
    if subprocess.run(["git", "diff", "--quiet", "--", path], cwd=ROOT).returncode != 0:
        raise RuntimeError(f"{path} differs from the commit (a mutant left by a killed run?): git checkout {path}")
    return path, FAST + f"-m '{marker[0] if marker else 'not ros'}' " + tests + ' || exit 1"'


def run_module(name: str, resume: bool = False) -> dict:
    path, runner = module(name)
    tests = MODULES[name][1]
    cache = ROOT / ".mutmut-cache"
    if not resume:
        cache.unlink(missing_ok=True)
    started = time.monotonic()
    command = ["mutmut", "run", "--paths-to-mutate", path, "--runner", runner, "--no-progress",
               "--disable-mutation-types", SKIPPED, "--test-time-multiplier", str(TIME_MULTIPLIER),
               "--test-time-base", str(TIME_BASE)]
    restarts, before = 0, None
    while True:
        stalled, output = run_watched(command, cache)
        rows = mutant_statuses(cache)
        if not rows:  # mutmut stops before any mutant when the tests fail on the unmutated code
            raise RuntimeError(f"mutmut ran no mutant of {path}:\n{output[-3000:]}")
        untested = [mutant for mutant, status in rows if status == "untested"]
        if not stalled and not untested:
            break
        if not stalled and untested == before:
            # the same ones left again (seen: the last few, every time): mutmut runs one it is given by its id
            for mutant in untested:
                subprocess.run(["git", "checkout", "--", path], cwd=ROOT, check=True)
                run_watched([*command[:2], str(mutant), *command[2:]], cache)
            subprocess.run(["git", "checkout", "--", path], cwd=ROOT, check=True)
            rows = mutant_statuses(cache)
            if not any(status == "untested" for _, status in rows):
                break
        before = untested
        # mutmut 2.5.1 has been seen to hang between two mutants (no test running, for over ten minutes) and to end
        # with mutants untested: the race between its worker and its results loop of boxed/mutmut#183. Its cache
        # keeps every result so far: put the module back and start it again, and it goes on with the untested.
        restarts += 1
        subprocess.run(["git", "checkout", "--", path], cwd=ROOT, check=True)
        why = "made no progress" if stalled else f"ended with {len(untested)} mutants untested"
        print(f"{name}: mutmut {why}; restarted it ({restarts})", flush=True)
        if restarts > MAX_RESTARTS:
            raise RuntimeError(f"mutmut stopped short {restarts} times on {path}; its cache is {cache}")
    survivors = [mutant for mutant, status in rows if status not in KILLED]
    diffs = {str(mutant): subprocess.run(["mutmut", "show", str(mutant)], cwd=ROOT, capture_output=True,
                                         text=True).stdout for mutant in survivors}
    killed = sum(status in KILLED for _, status in rows)
    timeouts = sum(status == "bad_timeout" for _, status in rows)
    return {"file": path, "tests": tests, "mutants": len(rows), "killed": killed, "timeouts": timeouts,
            "kill_rate": killed / len(rows), "survivors": diffs,
            "minutes": (time.monotonic() - started) / 60, "restarts": restarts}


def rerun_survivors(name: str, earlier: dict) -> dict:
    """The survivors of an earlier run of ``name`` (its entry in that run's --out file) against the tests as they
    are now, the module unchanged since: each survivor's diff applied in turn, the module's tests run as
    mutmut ran them, the module put back. The entry comes back with the survivors the tests now kill counted
    killed, those whose lines changed since left out of the count (``gone_since``), and the commit of the tests."""
    path, runner = module(name)
    entry, still, gone = dict(earlier[name]), {}, []
    for number, (mutant, diff) in enumerate(entry["survivors"].items(), 1):
        if not apply_diff(ROOT / path, diff):
            gone.append(mutant)  # its lines changed since (e.g. a field that went): no longer a mutant of it
            outcome = "gone (its lines changed)"
        else:
            try:
                survived = subprocess.run(runner, shell=True, cwd=ROOT, capture_output=True).returncode == 0
            finally:
                subprocess.run(["git", "checkout", "--", path], cwd=ROOT, check=True)
            if survived:
                still[mutant] = diff
            outcome = "survives" if survived else "killed"
        print(f"{name}: survivor {number} of {len(entry['survivors'])} (mutant {mutant}): {outcome}", flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    mutants = entry["mutants"] - len(gone)
    killed = mutants - len(still)
    entry.update(mutants=mutants, killed=killed, survivors=still, kill_rate=killed / mutants,
                 survivors_rerun_at=commit, gone_since=gone)
    return entry


def apply_diff(path: Path, diff: str) -> bool:
    """Apply mutmut's one-hunk diff of ``path`` (as ``mutmut show`` prints it) by replacing its old lines with its
    new ones (patch refuses mutmut's diffs at a file's end); False where the old lines are not in the file."""
    lines = [line for line in diff.splitlines()[2:] if line[:1] in (" ", "-", "+")]  # after --- and +++
    old = "\n".join(line[1:] for line in lines if line[:1] != "+")
    new = "\n".join(line[1:] for line in lines if line[:1] != "-")
    removed = "\n".join(line[1:] for line in lines if line[:1] == "-")
    added = "\n".join(line[1:] for line in lines if line[:1] == "+")
    text = path.read_text()
    if old in text:  # with its context
        path.write_text(text.replace(old, new, 1))
    elif removed and text.count(removed) == 1:  # the context changed: the changed lines alone, where they are once
        path.write_text(text.replace(removed, added, 1))
    else:
        return False
    return True


def mutant_statuses(cache: Path) -> list:
    if not cache.exists():
        return []
    with sqlite3.connect(cache) as db:
        try:
            return db.execute("select id, status from Mutant").fetchall()
        except sqlite3.OperationalError:  # the table is not made yet
            return []


def run_watched(command: list, cache: Path) -> tuple:
    """Runs mutmut, watching its cache and its processes: returns (True, output) when no mutant's status changed
    for STALL_SECONDS or mutmut ran no test for IDLE_SECONDS (the process group is then killed), else
    (False, output) when it ended."""
    with tempfile.TemporaryFile(mode="w+") as log:
        process = subprocess.Popen(command, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        last, changed, busy, stalled = None, time.monotonic(), time.monotonic(), False
        while process.poll() is None:
            time.sleep(2)
            state = mutant_statuses(cache)
            now = time.monotonic()
            if state != last:
                last, changed = state, now
            table = processes()
            if tests_running(process.pid, table):
                busy = now
            end_orphans(table)
            if now - changed > STALL_SECONDS or now - busy > IDLE_SECONDS:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
                stalled = True
        end_orphans(processes())
        log.seek(0)
        return stalled, log.read()


def processes() -> dict[int, tuple[int, list[bytes]]]:
    """Every process here: pid -> (its parent's pid, its command line), from /proc."""
    table = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            table[int(entry.name)] = (parent, (entry / "cmdline").read_bytes().split(b"\0"))
        except (OSError, IndexError, ValueError):  # gone since listed
            continue
    return table


def end_orphans(table: dict) -> None:
    """End the tests of a mutant mutmut gave up on: its timeout kills the runner's shell, which had exec'd
    coreutils' timeout, and the tests under it run on, orphaned, beside the next mutants (with this tree's files
    changing under them). Such a timeout is a child of init, in a process group of its own, working here."""
    for pid, (parent, command) in table.items():
        if parent != 1 or command[:2] != [b"timeout", str(HANG_SECONDS).encode()] or b"pytest" not in command:
            continue
        try:
            if Path(os.readlink(f"/proc/{pid}/cwd")) == ROOT:
                os.killpg(pid, signal.SIGKILL)
        except OSError:  # gone since listed, or not ours
            pass


def tests_running(mutmut: int, table: dict) -> bool:
    """Whether a mutant's tests run under mutmut (pid ``mutmut``): a descendant of it other than multiprocessing's
    resource tracker (by parent, not by process group: coreutils' timeout takes a group of its own)."""
    for parent, command in table.values():
        if any(b"resource_tracker" in part for part in command):
            continue
        seen = set()
        while parent not in (0, 1) and parent not in seen:
            if parent == mutmut:
                return True
            seen.add(parent)
            parent = table.get(parent, (0, []))[0]
    return False


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--modules", nargs="+", choices=sorted(MODULES), default=list(MODULES))
    parser.add_argument("--out", type=Path)
    parser.add_argument("--survivors", type=Path, metavar="EARLIER",
                        help="run only the survivors in EARLIER (an earlier run's --out file, the module unchanged "
                             "since) against the tests as they are now")
    parser.add_argument("--resume", action="store_true",
                        help="keep mutmut's cache of the last run (one module, the same commit of it): its killed "
                             "mutants stay killed, the others run against the tests as they are now")
    args = parser.parse_args(argv)
    results = json.loads(args.out.read_text()) if args.out and args.out.exists() else {}
    earlier = json.loads(args.survivors.read_text()) if args.survivors else None
    for name in args.modules:
        results[name] = rerun_survivors(name, earlier) if earlier else run_module(name, args.resume)
        r = results[name]
        print(f"{name:<12} {r['mutants']:>4} mutants, {r['killed']:>4} killed ({r['timeouts']} by a timeout), "
              f"{len(r['survivors']):>3} survived: kill rate {r['kill_rate']:.1%} ({r['minutes']:.1f} min)",
              flush=True)
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(results, indent=1) + "\n")
    total = sum(r["mutants"] for r in results.values())
    killed = sum(r["killed"] for r in results.values())
    print(f"{'all':<12} {total:>4} mutants, {killed:>4} killed: kill rate {killed / max(total, 1):.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
