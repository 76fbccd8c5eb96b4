"""Start a run: the five nodes as separate processes over DDS, supervised until the end, then a summary.

    scripts/run.sh [--controller pd|feedforward|computed_torque] [--case 1|2] [--duration S] [--omega W]
                   [--mode lockstep|realtime] [--fk dnn|newton|hybrid] [--fk-one-pass] [--seed N] [--out DIR] [--composed]
                   [--namespace /NS]

The trajectory is checked before anything starts. Each node's output goes to ``<out>/logs/<node>.log``;
the bag to ``<out>/bag``. If any node fails, the others are stopped and the exit code is non-zero; Ctrl-C
stops every node and the recorder finalises the bag. Each run gets its own ROS domain id (unless
ROS_DOMAIN_ID is set), so runs at the same time do not hear each other.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import yaml
from pm5dof_control.laws import CONTROLLERS, load_control
from pm5dof_fk.estimators import DEFAULT_METHOD, METHODS
from pm5dof_fk.model_file import ModelFileError
from pm5dof_graph.domains import reserve_domain
from pm5dof_graph.params import ConfigError, config_dir
from pm5dof_graph.supervisor import Supervisor, executable
from pm5dof_graph.topics import DEFAULT_NAMESPACE, check_namespace
from pm5dof_plant import Mechanism, WorkspaceError, load_plant
from pm5dof_plant.scenario import load_scenario
from pm5dof_trajectory import check_trajectory, load_signal

NODES = (  # (name, package, executable); the recorder first so it is subscribed before anything flows
    ("recorder", "pm5dof_bag", "recorder"),
    ("plant", "pm5dof_plant", "plant"),
    ("fk", "pm5dof_fk", "fk"),
    ("controller", "pm5dof_control", "controller"),
    ("trajectory", "pm5dof_trajectory", "trajectory"),
)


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
    parser.add_argument("--namespace", default=DEFAULT_NAMESPACE,
                        help="the graph's ROS namespace (default /pm5dof): a second graph in another namespace runs "
                             "beside it in the same ROS domain without cross-talk")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    args = parser.parse_args(argv)
    problem = check_namespace(args.namespace)
    if problem:
        parser.error(problem)
    if not (0 < args.duration <= 3600) or not math.isfinite(args.duration):
        parser.error(f"--duration must be in (0, 3600] s, got {args.duration}")
    if args.omega is not None and (not (args.omega >= 0) or not math.isfinite(args.omega)):
        parser.error(f"--omega must be a finite number >= 0, got {args.omega}")
    if args.seed < -1:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    args.scenario = args.scenario or f"case{args.case}"
    skip = {"--out", "--quiet"}  # where a run goes and how it talks, not what it computes
    args.arguments = [a for i, a in enumerate(argv) if a not in skip and not (i and argv[i - 1] == "--out")]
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


def node_parameters(args, out: Path, run_info: dict) -> dict[str, dict]:
    common = {"scenario": args.scenario}
    return {
        "recorder": {"output": str(out / "bag"), "run_info": json.dumps(run_info)},
        "plant": {**common, "mode": args.mode, "duration": args.duration, "seed": args.seed},
        "fk": {**common, "method": args.fk, "mode": args.mode, "mirror": not args.fk_one_pass},
        "controller": {**common, "controller": args.controller, "mode": args.mode},
        "trajectory": {**common, "duration": args.duration, "omega": args.omega},
    }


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
                "ros_domain_id": str(domain), "composed": str(args.composed).lower(), "namespace": args.namespace,
                "arguments": args.arguments}
    (out / "run.json").write_text(json.dumps(run_info, indent=2) + "\n")
    parameters = node_parameters(args, out, run_info)
    supervisor = Supervisor(out, environment, args.quiet)
    print(f"pm5dof run: {args.controller}, {args.scenario}, {args.duration:g} s, omega {args.omega:.4g} rad/s, "
          f"{args.mode}, fk {args.fk}{', composed' if args.composed else ''}; ROS domain {domain}"
          f"{'' if args.namespace == DEFAULT_NAMESPACE else ', namespace ' + args.namespace}; output {out}",
          file=sys.stderr)
    wall = time.monotonic()
    run_params = out / "params.yaml"  # this run's node parameters, one section per node (its full name)
    run_params.write_text(yaml.safe_dump({f"{args.namespace.rstrip('/')}/{name}": {"ros__parameters": values}
                                          for name, values in parameters.items()}, sort_keys=False))
    ros = ["--ros-args", "-r", f"__ns:={args.namespace}", "--params-file", str(run_params)]
    try:
        if args.composed:
            supervisor.start("graph", executable("pm5dof_bringup", "composed") + ros)
        else:
            for name, package, exe in NODES:
                supervisor.start(name, executable(package, exe) + ros, background=name in ("recorder", "trajectory"))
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
