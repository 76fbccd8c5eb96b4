"""Start a run: the five nodes as separate processes over DDS, supervised until the end, then a summary.

    scripts/run.sh [--controller pd|feedforward|computed_torque] [--case 1|2] [--duration S] [--omega W]
                   [--mode lockstep|realtime] [--fk newton|dnn|hybrid] [--fk-one-pass] [--seed N] [--out DIR] [--composed]

The trajectory is checked before anything starts. Each node's output goes to ``<out>/logs/<node>.log``;
the bag to ``<out>/bag``. If any node fails, the others are stopped and the exit code is non-zero; Ctrl-C
stops every node and the recorder finalises the bag. Each run gets its own ROS domain id (unless
ROS_DOMAIN_ID is set), so runs at the same time do not hear each other.
"""
from __future__ import annotations

import argparse
import datetime
import fcntl
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from pm5dof_control.laws import CONTROLLERS, load_control
from pm5dof_fk.estimators import DEFAULT_METHOD, METHODS
from pm5dof_fk.model_file import ModelFileError
from pm5dof_plant import Mechanism, WorkspaceError, load_plant
from pm5dof_plant.config import ConfigError, config_dir
from pm5dof_plant.scenario import load_scenario
from pm5dof_trajectory import check_trajectory, load_signal

NODES = (  # (name, package, executable); the recorder first so it is subscribed before anything flows
    ("recorder", "pm5dof_bag", "recorder"),
    ("plant", "pm5dof_plant", "plant"),
    ("fk", "pm5dof_fk", "fk"),
    ("controller", "pm5dof_control", "controller"),
    ("trajectory", "pm5dof_trajectory", "trajectory"),
)
# The ROS 2 docs ("About Domain ID"): on Linux choose 0-101, since DDS's ports for higher ids (7400 + 250 id + a
# few per participant) fall in the ephemeral range (32768-60999), where any outbound socket on the machine can hold
# one. Seen with 199: a run's five nodes never discovered each other. 0 is everyone's default; so 1-101.
DOMAIN_RANGE = range(1, 102)


def background_priority() -> None:
    """The recorder and the trajectory are off the lockstep loop's critical path (plant -> fk -> controller ->
    plant): a lower priority (nice 10) lets the loop's nodes run first; the others catch up in the gaps
    (their queues are deep enough: see pm5dof_plant.graph.STREAM_QOS). SCHED_IDLE measured no faster and
    could starve the recorder for longer than its queue covers."""
    os.nice(10)
RECORDER_GRACE = 60.0  # seconds the recorder may take to close the bag after every other node has ended
TEARDOWN_GRACE = 15.0  # seconds a node that has said it is done ('NAME: exit 0, cpu ...') may take to exit
EXIT_LINE = re.compile(r"^\S.*: exit (-?\d+), cpu \d")  # run_nodes' last line, before rclpy's teardown


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="scripts/run.sh", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--controller", choices=CONTROLLERS, default="computed_torque")
    parser.add_argument("--case", type=int, choices=(1, 2), default=2,
                        help="1: friction; 2: friction and the cutting disturbance (section 5.3)")
    parser.add_argument("--scenario", help="a scenario of config/scenarios.yaml instead of --case")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--omega", type=float, help="signal frequency in rad/s (default: the signal's, 2 pi for section 5.3)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--fk", choices=METHODS, default=DEFAULT_METHOD,
                        help="forward-kinematics estimator: dnn (default, the paper's network, Newton answering the "
                             "samples it flags), newton or hybrid (the exact baselines)")
    parser.add_argument("--fk-one-pass", action="store_true",
                        help="dnn, hybrid: evaluate the network once, as the paper does (default: averaged over the "
                             "mechanism's mirror symmetry)")
    parser.add_argument("--seed", type=int, default=-1, help="disturbance seed (default: config/plant.yaml)")
    parser.add_argument("--out", type=Path, help="output folder (default runs/<time>_<controller>_case<k>)")
    parser.add_argument("--composed", action="store_true",
                        help="all five nodes in one process (faster; the default is one process per node)")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    args = parser.parse_args(argv)
    if not (0 < args.duration <= 3600) or not math.isfinite(args.duration):
        parser.error(f"--duration must be in (0, 3600] s, got {args.duration}")
    if args.omega is not None and (not (args.omega >= 0) or not math.isfinite(args.omega)):
        parser.error(f"--omega must be a finite number >= 0, got {args.omega}")
    if args.seed < -1:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    args.scenario = args.scenario or f"case{args.case}"
    return args


def preflight(args) -> None:
    """Refuse a run that cannot work before any process starts (bad scenario, trajectory out of range)."""
    scenario = load_scenario(args.scenario)
    signal_ = load_signal(scenario.signal, omega=args.omega)
    if args.omega is None:
        args.omega = signal_.omega
    _, _, integrator = load_plant()
    mechanism = Mechanism()
    check_trajectory(signal_, mechanism, args.duration, integrator.sample_period, integrator.force_limit)
    if args.fk in ("dnn", "hybrid"):
        from pm5dof_fk.model_file import load_model

        load_model(None, mechanism)  # the shipped network must be there and fit this mechanism


def git_commit() -> str:
    try:
        root = config_dir().parent
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return commit + ("-dirty" if dirty else "") if commit else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def reserve_domain(use_environment: bool = True):
    """A ROS domain id no other pm5dof run on this machine holds (a lock file per id, held while the returned
    handle is open); ROS_DOMAIN_ID, when set, is taken as it is (unless ``use_environment`` is False)."""
    if use_environment and os.environ.get("ROS_DOMAIN_ID"):
        return int(os.environ["ROS_DOMAIN_ID"]), None
    folder = Path(os.environ.get("TMPDIR", "/tmp")) / "pm5dof-domains"
    folder.mkdir(parents=True, exist_ok=True)
    start = os.getpid() % len(DOMAIN_RANGE)
    for offset in range(len(DOMAIN_RANGE)):
        domain = DOMAIN_RANGE[(start + offset) % len(DOMAIN_RANGE)]
        handle = open(folder / f"{domain}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, handle
        except OSError:
            handle.close()
    raise RuntimeError(f"no free ROS domain id in {DOMAIN_RANGE[0]}-{DOMAIN_RANGE[-1]}: too many runs at once")


def executable(package: str, name: str) -> list[str]:
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run scripts/setup.sh (colcon build) first")
    return [str(path)]


def node_parameters(args, out: Path, run_info: dict) -> dict[str, dict]:
    common = {"scenario": args.scenario}
    return {
        "recorder": {"output": str(out / "bag"), "run_info": json.dumps(run_info)},
        "plant": {**common, "mode": args.mode, "duration": args.duration, "seed": args.seed},
        "fk": {**common, "method": args.fk, "mode": args.mode, "mirror": not args.fk_one_pass},
        "controller": {**common, "controller": args.controller, "mode": args.mode},
        "trajectory": {**common, "duration": args.duration, "omega": args.omega},
    }


def ros_args(parameters: dict, node: str | None = None) -> list[str]:
    """``--ros-args -p key:=value ...``; with ``node``, each as ``node:key:=value`` (one node's parameter)."""
    result = ["--ros-args"]
    for key, value in parameters.items():
        if node:
            key = f"{node}:{key}"
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, float):
            value = repr(value)
        elif isinstance(value, str):
            value = json.dumps(value) if (value == "" or value.startswith("{")) else value
        result += ["-p", f"{key}:={value}"]
    return result


class Supervisor:
    def __init__(self, out: Path, environment: dict, quiet: bool):
        self.out, self.environment, self.quiet = out, environment, quiet
        self.processes: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self.said_done: dict[str, float] = {}  # when a still-running node's log first showed its exit line
        self.assumed: dict[str, int] = {}      # nodes stopped in their teardown: the exit code they had printed

    def start(self, name: str, command: list[str], background: bool = False) -> None:
        log = self.out / "logs" / f"{name}.log"
        self.logs[name] = log
        with open(log, "w") as handle:
            handle.write("$ " + " ".join(command) + "\n")
            handle.flush()
            self.processes[name] = subprocess.Popen(
                command, stdout=handle, stderr=subprocess.STDOUT, env=self.environment, start_new_session=True,
                preexec_fn=background_priority if background else None)

    def stop_all(self, grace: float = 10.0) -> None:
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        for name, process in self.processes.items():
            try:
                process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                process.terminate()
                try:
                    process.wait(timeout=3)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()

    def printed_exit(self, name: str) -> int | None:
        """The exit code a node printed when it had finished its work (``run_nodes``' last line, written before
        rclpy's teardown), or None if its log does not end with one."""
        try:
            with open(self.logs[name], "rb") as handle:
                handle.seek(0, os.SEEK_END)
                handle.seek(max(0, handle.tell() - 512))
                lines = handle.read().decode(errors="replace").splitlines()
        except OSError:
            return None
        match = EXIT_LINE.match(lines[-1]) if lines else None
        return int(match.group(1)) if match else None

    def exit_codes(self) -> dict[str, int | None]:
        """Each node's exit code, None while it runs. A node that printed its exit line but has not exited
        within ``TEARDOWN_GRACE`` s hangs in its DDS teardown (seen with Fast DDS: ``destroy_participant``
        spinning in ``set_listener``): its work is done and published, so it is killed and counted with the
        code it printed, and a warning says so."""
        codes = {}
        for name, process in self.processes.items():
            code = self.assumed.get(name, process.poll())
            if code is None:
                printed = self.printed_exit(name)
                if printed is not None:
                    since = self.said_done.setdefault(name, time.monotonic())
                    if time.monotonic() - since > TEARDOWN_GRACE:
                        process.kill()
                        process.wait()
                        self.assumed[name] = code = printed
                        print(f"warning: node '{name}' had finished (exit {printed}) but did not exit within "
                              f"{TEARDOWN_GRACE:g} s (hung in its DDS teardown); killed it, its work is kept",
                              file=sys.stderr, flush=True)
            codes[name] = code
        return codes

    def tail(self, name: str, lines: int = 8) -> str:
        try:
            return "\n".join(self.logs[name].read_text().splitlines()[-lines:])
        except OSError:
            return ""

    def progress(self) -> str:
        for line in reversed(self.tail("plant" if "plant" in self.logs else "graph", 5).splitlines()):
            if line.startswith("progress "):
                return line[len("progress "):]
        return "starting"

    def watch(self) -> tuple[int, str]:
        """Wait for the run; return (exit code, message)."""
        interrupted = {"flag": False}

        def on_signal(number, _frame):
            interrupted["flag"] = True

        previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        shown = ""
        others_ended = None  # when every node but the recorder had exited
        try:
            while True:
                if interrupted["flag"]:
                    self.stop_all()
                    return 130, "interrupted: every node stopped, the bag finalised (marked incomplete)"
                codes = self.exit_codes()
                # the loop's nodes first: when the plant stops, the recorder's failure is only a consequence
                failed = sorted((name for name, code in codes.items() if code not in (None, 0)),
                                key=lambda n: ("plant", "fk", "controller", "trajectory", "recorder", "graph").index(n))
                if failed:
                    name = failed[0]
                    self.stop_all()
                    return 1, (f"node '{name}' failed (exit {codes[name]}); stopped the others. "
                               f"Last lines of {self.logs[name]}:\n{self.tail(name)}")
                if all(code == 0 for code in codes.values()):
                    return 0, "finished"
                if codes.get("recorder") == 0 and all(code is not None for name, code in codes.items()
                                                      if name not in ("recorder", "trajectory")):
                    self.stop_all()  # the bag is closed and the loop is over; stragglers are told to stop
                    return 0, "finished"
                if "recorder" in codes and codes["recorder"] is None and \
                        all(code is not None for name, code in codes.items() if name != "recorder"):
                    others_ended = others_ended or time.monotonic()
                    if time.monotonic() - others_ended > RECORDER_GRACE:
                        self.stop_all()
                        return 1, (f"the recorder did not close the bag within {RECORDER_GRACE:g} s of the end of the "
                                   f"run; stopped it (the bag is marked incomplete)")
                if not self.quiet:
                    text = self.progress()
                    if text != shown and sys.stderr.isatty():
                        print(f"\r{text:<70}", end="", file=sys.stderr, flush=True)
                    shown = text
                time.sleep(0.1)
        finally:
            if not self.quiet and sys.stderr.isatty():
                print(file=sys.stderr)
            for number, handler in previous.items():
                signal.signal(number, handler)


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        preflight(args)
    except (WorkspaceError, ConfigError, ModelFileError) as exc:
        print(f"error: will not run: {exc}", file=sys.stderr)
        return 2
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = args.out or Path("runs") / f"{stamp}_{args.controller}_{args.scenario}"
    if out.exists() and any(out.iterdir()):
        print(f"error: {out} exists and is not empty; choose another --out", file=sys.stderr)
        return 2
    (out / "logs").mkdir(parents=True, exist_ok=True)
    domain, lock = reserve_domain()
    environment = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    control = load_control()
    run_info = {"scenario": args.scenario, "controller": args.controller, "duration": str(args.duration),
                "omega": str(args.omega), "mode": args.mode, "fk": args.fk, "seed": str(args.seed),
                "git_commit": git_commit(), "gains": json.dumps({"kp": control.kp, "kv": control.kv}),
                "ros_domain_id": str(domain), "composed": str(args.composed).lower()}
    (out / "run.json").write_text(json.dumps(run_info, indent=2) + "\n")
    parameters = node_parameters(args, out, run_info)
    supervisor = Supervisor(out, environment, args.quiet)
    print(f"pm5dof run: {args.controller}, {args.scenario}, {args.duration:g} s, omega {args.omega:.4g} rad/s, "
          f"{args.mode}, fk {args.fk}{', composed' if args.composed else ''}; ROS domain {domain}; output {out}",
          file=sys.stderr)
    wall = time.monotonic()
    try:
        if args.composed:
            command = executable("pm5dof_bringup", "composed") + ["--ros-args"]
            for name, _, _ in NODES:
                command += ros_args(parameters[name], node=name)[1:]
            supervisor.start("graph", command)
        else:
            for name, package, exe in NODES:
                supervisor.start(name, executable(package, exe) + ros_args(parameters[name]),
                                 background=name in ("recorder", "trajectory"))
        code, message = supervisor.watch()
    finally:
        supervisor.stop_all()
        if lock is not None:
            lock.close()
    wall = time.monotonic() - wall
    if code != 0:
        print(f"error: {message}", file=sys.stderr)
        if (out / "bag" / "metadata.yaml").exists():
            print(f"the bag so far: {out / 'bag'}", file=sys.stderr)
        return code
    from pm5dof_bag.metrics import format_summary, summary
    from pm5dof_bag.reader import read_run

    result = summary(read_run(out / "bag"))
    (out / "summary.json").write_text(json.dumps(result, indent=2) + "\n")
    print(format_summary(result))
    print(f"wall time {wall:.1f} s (with start-up); logs in {out / 'logs'}")
    return 0 if not result["partial"] else 1


if __name__ == "__main__":
    sys.exit(main())
