"""Start a run: the five nodes as separate processes over DDS, supervised until the end, then a summary.

    scripts/run.sh [--controller LAW] [--switch TIME:LAW ...]
                   [--case 1|2 | --scenario NAME] [--duration S] [--omega W] [--mode lockstep|realtime]
                   [--fk METHOD] [--fk-one-pass] [--seed N] [--params-file FILE ...]
                   [--namespace /NS] [--out DIR] [--composed] [--start-timeout S]
    scripts/run.sh --list-laws

LAW: a registered control law (the paper's pd, feedforward, computed_torque, or an installed plug-in's: see
--list-laws) or package.module:Class; METHOD likewise a forward-kinematics estimator (dnn, newton, hybrid, ...).

One configuration: the run's parameters are the params files of ``config/`` (``mechanism.yaml``, ``plant.yaml``,
``control.yaml``, ``fk.yaml``, the scenario's ``scenarios/<name>.yaml`` and its signal's ``signals/<name>.yaml``),
then each ``--params-file`` (later wins), then the options above (written to ``<out>/params.yaml``). They are
checked once, before anything starts (an unknown key, a wrong type, a value out of range, a trajectory the
mechanism cannot follow is refused naming the file, the node and the key), and every node gets the same files
with ``--params-file``. The effective parameters of every node go into ``<out>/run.json`` and the bag's metadata.
Each node's output goes to ``<out>/logs/<node>.log``; the bag to ``<out>/bag``. If any node fails, the others are
stopped and the exit code is non-zero; Ctrl-C stops every node and the recorder finalises the bag. Each run gets
its own ROS domain id (unless ROS_DOMAIN_ID is set), so runs at the same time do not hear each other.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from pm5dof_bag.recorder_parameters import recorded_parameters
from pm5dof_control.laws import LAWS, ControlSettings, parse_switches
from pm5dof_fk.estimators import ESTIMATORS
from pm5dof_fk.model_file import ModelFileError
from pm5dof_graph import plugins
from pm5dof_graph.domains import reserve_domain
from pm5dof_graph.nodes import BACKGROUND, LOOP
from pm5dof_graph.params import (
    DURATION,
    MODES,
    START_TIMEOUT,
    ConfigError,
    Param,
    config_dir,
    load_values,
    named,
)
from pm5dof_graph.scheduling import RT_PRIORITY, realtime_scheduling
from pm5dof_graph.topics import DEFAULT_NAMESPACE, check_namespace
from pm5dof_loop.choices import RunChoices, merge_values
from pm5dof_loop.graph import CONTROLLER, ESTIMATOR, GRAPH, PLANT, TRAJECTORY
from pm5dof_loop.run import RunConfig
from pm5dof_plant import WorkspaceError, hardware
from pm5dof_plant.parameters import PLANT_ONLY
from pm5dof_plant.physics import PLANTS
from pm5dof_plant.scenario import DEFAULT_SCENARIO, run_files, scenario_duration
from pm5dof_plant.step import PlantStep
from pm5dof_trajectory import check_trajectory
from pm5dof_trajectory.signals import SIGNALS, Signal, SinusoidalSignal
from pm5dof_trajectory.tool_path import ToolPathSignal
from pm5dof_view.bridge_parameters import PARAMETERS as BRIDGE_PARAMETERS

from .catalogue import catalogue_text
from .supervisor import COMPOSED, Supervisor, executable, terminate

BRIDGE = next(name for name in GRAPH.optional if GRAPH.row(name).optional == "view")  # the live view's node
OMEGA, SEED = named(SinusoidalSignal.parameters, "omega"), named(PLANT_ONLY, "disturbance.seed")
FEED = named(ToolPathSignal.parameters, "feed")
VIEW_PORT = named(BRIDGE_PARAMETERS, "port")


def option(param: Param, convert=float):
    """An argparse ``type``: the option's text converted and checked by the rules of the parameter it sets (one
    rule per value: the params files, rclpy and the command line say the same)."""
    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {'an integer' if convert is int else 'a number'}, got "
                                             f"{text!r}") from None
        try:
            return param.check(value)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{param.name}: ")) from None

    return parse


def plugin(kind: plugins.Kind, also=()):
    """An argparse ``type``: a plug-in's name (or ``package.module:Class``, or one of ``also``), refused with the
    registered ones."""
    def parse(text: str):
        if text in also:
            return text
        problem = kind.problem(text)
        if problem:
            raise argparse.ArgumentTypeError(problem)
        return text

    return parse


def glued(argv, options) -> list[str]:
    """``argv`` with the value after each of ``options`` glued to it (``--switch=-1:pd``), so that a value that
    starts with '-' reaches the option's own check and its message (argparse takes it for an option)."""
    argv, out, i = list(argv), [], 0
    while i < len(argv):
        if argv[i] in options and i + 1 < len(argv) and argv[i + 1].startswith("-") and argv[i + 1] != "--":
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="scripts/run.sh", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--controller", type=plugin(LAWS), metavar="LAW",
                        help="control law: a registered one (--list-laws) or package.module:Class (default: "
                             "config/control.yaml's, computed_torque)")
    parser.add_argument("--list-laws", action="store_true",
                        help="list the control laws, estimators and signal kinds installed, with their parameters, "
                             "and exit")
    parser.add_argument("--switch", action="append", default=[], metavar="TIME:LAW", dest="switches",
                        help="switch to LAW at TIME s of simulated time, on exactly that sample in lockstep "
                             "(repeatable: --switch 2:pd --switch 6:computed_torque)")
    parser.add_argument("--case", type=int, choices=(1, 2), default=int(DEFAULT_SCENARIO.removeprefix("case")),
                        help="1: friction; 2: friction and the cutting disturbance (section 5.3)")
    parser.add_argument("--scenario", help="a scenario of config/scenarios/ instead of --case")
    parser.add_argument("--duration", type=option(DURATION), default=None,
                        help=f"simulated seconds (default: the scenario's scenario.duration, else "
                             f"{DURATION.default:g}; at most {DURATION.maximum:g})")
    parser.add_argument("--signal", metavar="NAME|FILE",
                        help="the signal to play instead of the scenario's: a name of config/signals/ (pocket) or a "
                             "tool path itself (a CSV or YAML file of waypoints: ../paths/hexagon.csv, timed at --feed)"
                             " or a signal's params file of your own (my_path.yaml: signal.kind tool_path and its "
                             "signal.path, looked for beside it first)")
    parser.add_argument("--feed", type=option(FEED),
                        help=f"a tool path's feed along its waypoints without times, m/s (default: the signal file's; "
                             f"a path file's {FEED.default})")
    parser.add_argument("--omega", type=option(OMEGA), help="signal frequency in rad/s (default: the signal's, 2 pi "
                                                             "for section 5.3)")
    parser.add_argument("--mode", choices=MODES, default="lockstep")
    parser.add_argument("--fk", type=plugin(ESTIMATORS), metavar="METHOD",
                        help="forward-kinematics estimator (default: config/fk.yaml's, dnn: the paper's network, "
                             "Newton answering the samples it flags); newton and hybrid are the exact baselines; "
                             "or a plug-in's (--list-laws)")
    parser.add_argument("--plant", type=plugin(PLANTS, also=(EXTERNAL,)), metavar="PLANT",
                        help="the plant's physics: a registered one (--list-laws; default config/plant.yaml's, "
                             "lagrangian: the paper's model; mujoco: the same mechanism in MuJoCo, the friction and "
                             "disturbance applied as the paper's) or package.module:Class; external: every node but "
                             "the plant, which another process provides (a machine's driver; the run folder's "
                             "external_plant.sh starts this workbench's own)")
    parser.add_argument("--fk-one-pass", action="store_true",
                        help="dnn, hybrid: evaluate the network once, as the paper does (default: averaged over the "
                             "mechanism's mirror symmetry)")
    parser.add_argument("--seed", type=option(SEED, int), help="disturbance seed (default: config/plant.yaml's)")
    parser.add_argument("--params-file", type=Path, action="append", default=[], dest="params_files",
                        metavar="FILE", help="a ROS 2 params file applied after config/'s (repeatable, later wins)")
    parser.add_argument("-p", "--param", type=one_value, action="append", default=[], dest="values",
                        metavar="[NODE:]NAME:=VALUE",
                        help="one parameter's value without a file, as ROS's -p takes it (controller:kp:=15000.0, "
                             "mechanism.m3:=18.0 for every node; the value read as YAML), checked as a params file's "
                             "and applied after the files (repeatable, later wins)")
    parser.add_argument("--out", type=Path, help="output folder (default runs/<time>_<controller>_<scenario>)")
    parser.add_argument("--composed", action="store_true",
                        help="the graph's nodes in one process (faster; the default is one process per node; the live "
                             "view's bridge runs in its own)")
    parser.add_argument("--namespace", default=DEFAULT_NAMESPACE,
                        help="the graph's ROS namespace (default /pm5dof): a second graph in another namespace runs "
                             "beside it in the same ROS domain without cross-talk")
    parser.add_argument("--start-timeout", type=option(START_TIMEOUT), default=START_TIMEOUT.default, metavar="S",
                        help=f"seconds the nodes wait for each other at start before the run is ended naming the "
                             f"one missing (default {START_TIMEOUT.default:g})")
    parser.add_argument("--rt-priority", type=option(RT_PRIORITY, int), default=RT_PRIORITY.default, metavar="N",
                        help=f"realtime mode: the loop's processes (plant, fk, controller; composed: the graph) at "
                             f"SCHED_FIFO priority N where the system allows it (default {RT_PRIORITY.default}, as "
                             f"ros2_control's update loop; 0: normal scheduling)")
    parser.add_argument("--view", action="store_true",
                        help="watch the run live in Foxglove: a bridge node serves the graph's topics and the "
                             "controller's parameters over the Foxglove WebSocket protocol (layout: "
                             "config/foxglove/pm5dof.json)")
    parser.add_argument("--view-host", default=None, metavar="ADDRESS",
                        help="--view: the address to serve on (default config/view.yaml's, 127.0.0.1: this machine "
                             "only; 0.0.0.0: every interface)")
    parser.add_argument("--view-port", type=option(VIEW_PORT, int), default=None, metavar="PORT",
                        help="--view: the port (default config/view.yaml's, 8765)")
    parser.add_argument("--view-allow-set", action="store_true",
                        help="--view on an address other than 127.0.0.1: let its clients set the controller's "
                             "parameters too (without it the view is read-only there: anyone who reaches the port "
                             "could switch the law of the running machine)")
    parser.add_argument("--view-tls-cert", type=Path, default=None, metavar="FILE",
                        help="--view over TLS (wss://): the server's PEM certificate (with --view-tls-key)")
    parser.add_argument("--view-tls-key", type=Path, default=None, metavar="FILE",
                        help="--view over TLS: the certificate's PEM private key (PKCS#8, unencrypted)")
    parser.add_argument("--no-scene", action="store_true",
                        help="no scene node: the bag holds no 3D scene (pm5dof-analyze --scene draws one afterwards); "
                             "the loop does not share the machine with it")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    args = parser.parse_args(glued(argv, ("--switch", "--omega")))
    if (args.view_host is not None or args.view_port is not None or args.view_allow_set
            or args.view_tls_cert is not None or args.view_tls_key is not None) and not args.view:
        parser.error("--view-host, --view-port, --view-allow-set and --view-tls-cert/--view-tls-key go with --view")
    problem = check_namespace(args.namespace)
    if problem:
        parser.error(problem)
    args.scenario = args.scenario or f"case{args.case}"
    if args.duration is None:
        try:
            args.duration = scenario_duration(args.scenario) or DURATION.default
        except ConfigError:  # no such scenario: the pre-flight check says so, naming the scenarios there are
            args.duration = DURATION.default
    try:
        switches = parse_switches(",".join(args.switches))
    except ValueError as exc:
        parser.error(f"--switch: {exc}")
    late = [f"{time:g}" for time, _ in switches if time >= args.duration]
    if late:
        parser.error(f"--switch at {', '.join(late)} s: after the run's end ({args.duration:g} s); "
                     f"choose a time below --duration")
    args.params_files = [path.resolve() for path in args.params_files]
    if args.signal is not None and args.signal.endswith((".yaml", ".yml")):
        args.signal = str(Path(args.signal).expanduser().resolve())  # the nodes do not share the launcher's folder
    skip = {"--out", "--quiet"}  # where a run goes and how it talks, not what it computes
    args.arguments = [a for i, a in enumerate(argv)
                      if a not in skip and not a.startswith("--out=") and not (i and argv[i - 1] == "--out")]
    return args


def run_choices(args) -> dict:
    """The options of this run as a params file's sections (the last file every node gets)."""
    return RunChoices(controller=args.controller, signal=args.signal, switches=tuple(args.switches) or None, fk=args.fk,
                      mirror=False if args.fk_one_pass else None, seed=args.seed, omega=args.omega, feed=args.feed,
                      plant=None if args.plant == EXTERNAL else args.plant,
                      mode=args.mode,
                      duration=args.duration, start_timeout=args.start_timeout,
                      # preflight() checks the signal over the whole run before any node starts (or it is refused)
                      preflight_checked=True).sections(extra=launcher_sections(args))


def speed_refused(args, files) -> None:
    """--omega with a signal that is not a sinusoid, --feed with one that is not a tool path: a ConfigError saying
    what sets that signal's speed."""
    from pm5dof_trajectory.signals import SIGNAL, signal_class

    given = [(option, name, what) for option, name, what, value in (
        ("--omega", "omega", "a sinusoid's frequency", args.omega), ("--feed", "feed", "a tool path's feed",
                                                                     args.feed)) if value is not None]
    if not given:
        return
    kind = load_values([named(SIGNAL, "signal.kind")], files, node=TRAJECTORY)["signal.kind"]
    for option, name, what in given:
        if name not in {param.name for param in signal_class(kind).parameters}:
            raise ConfigError(f"{option} sets {what}; this run's signal is a {kind} (its speed is set by its own "
                              f"parameters: scripts/run.sh --list-laws)")


def one_value(text: str) -> tuple[str, str, object]:
    """An argparse ``type``: ``[NODE:]NAME:=VALUE`` as (node or "", name, value read as YAML), the node one of the
    graph's and the name one it declares (any node's without NODE), or a plug-in's (``laws.``, ``estimators.``,
    ``signal.``, ``physics.``: checked with the run's files)."""
    head, assign, raw = text.partition(":=")
    node, _, name = head.rpartition(":")
    if not assign or not name:
        raise argparse.ArgumentTypeError(f"{text!r}: write [NODE:]NAME:=VALUE, as controller:kp:=15000.0")
    if node and node not in GRAPH.names:
        raise argparse.ArgumentTypeError(f"{text!r}: no node {node!r} in the graph ({', '.join(GRAPH.names)})")
    tables = GRAPH.parameter_tables()
    known = {param.name for table in ([tables[node]] if node else tables.values()) for param in table}
    # a plug-in's own parameter (a law's, an estimator's, a signal's, a plant's) is declared by the plug-in the run
    # chooses, which is not known yet: the run's check of its files (as a params file's) says whether it is one
    chosen_later = name.startswith(tuple(kind.prefix for kind in (LAWS, ESTIMATORS, SIGNALS, PLANTS)))
    if name not in known and not chosen_later:
        from pm5dof_graph.params import did_you_mean

        raise argparse.ArgumentTypeError(f"{text!r}: {'node ' + repr(node) if node else 'no node'} declares no "
                                         f"parameter {name!r}{did_you_mean(name, known)}")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        value = raw
    return node, name, raw if value is None or isinstance(value, dict) else value


def nested(name: str, value) -> dict:
    """``mechanism.m3``, 18.0 as a params file nests it: {"mechanism": {"m3": 18.0}}."""
    for part in reversed(name.split(".")):
        value = {part: value}
    return value


def launcher_sections(args) -> dict:
    """The sections of the run's params that only the launcher's options write: the bridge's address (--view),
    a run without the scene node (--no-scene), one-off values (-p)."""
    sections = {}
    tls = (("tls_cert", args.view_tls_cert), ("tls_key", args.view_tls_key))
    chosen = {key: value for key, value in (("host", args.view_host), ("port", args.view_port),
                                            ("allow_set", True if args.view_allow_set else None),
                                            *((key, str(path.resolve()) if path else None) for key, path in tls))
              if value is not None}
    if chosen:
        sections["/**/bridge"] = {"ros__parameters": chosen}
    if args.no_scene:
        sections["/**"] = {"ros__parameters": {"with_scene": False}}
    for node, name, value in args.values:
        section = sections.setdefault(f"/**/{node}" if node else "/**", {"ros__parameters": {}})
        merge_values(section["ros__parameters"], nested(name, value))
    return sections


def port_problem(host: str, port: int) -> str | None:
    """None if ``host:port`` can be served on here, else why not (a port in use, an address not this machine's)."""
    import socket

    try:
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            probe.bind((host, port))
    except OSError as exc:
        return (f"--view: cannot serve on {host}:{port} ({exc.strerror or exc}); choose another --view-port"
                f"{'' if host in ('127.0.0.1', '0.0.0.0', 'localhost') else ' or --view-host'}")
    return None


def write_params(path: Path, sections: dict) -> Path:
    path.write_text("# written by scripts/run.sh for this run\n" + yaml.safe_dump(dict(sections), sort_keys=False))
    return path


def preflight(args, files) -> RunConfig:
    """Check every params file and the trajectory before any process starts; the run's configuration, read once.
    Raises ConfigError, WorkspaceError or ModelFileError with the reason."""
    config = RunConfig.load(files, args.namespace)
    signal, integrator = config.signal, config.integrator
    mechanism = config.mechanism(TRAJECTORY)  # the trajectory node checks the signal on its own model
    started = time.monotonic()
    check_trajectory(signal, mechanism, args.duration, integrator.sample_period, integrator.force_limit)
    print(f"pre-flight: {int(round(args.duration / integrator.sample_period)) + 1} samples of signal "
          f"'{signal.name}' checked in {time.monotonic() - started:.2f} s (force limit "
          f"{integrator.force_limit:g} N, sample period {integrator.sample_period:g} s)", file=sys.stderr)
    for line in signal.report():  # a planned feed: its cycle time and where a limit holds it below the feed
        print(f"pre-flight: {line}", file=sys.stderr)
    build_plugins(config)
    return config


def build_plugins(config: RunConfig) -> None:
    """Build the plant, the estimator and the laws the run names as their nodes will, each on its node's mechanism
    (a network must fit it, a plug-in's parameters must suit it), so that a plug-in that cannot start fails here,
    before any process."""
    plant = config.node(PLANT)["plant"]
    try:
        PlantStep.of(config.machine())  # the plant as its node steps it: held to its contract at its start
    except ConfigError:
        raise
    except Exception as exc:  # a plant's own constructor (MuJoCo's refuses a timestep that does not divide T)
        raise ConfigError(f"plant {plant!r} could not be built: {type(exc).__name__}: {exc}") from exc
    method = config.node(ESTIMATOR)["method"]
    try:
        config.estimator()
    except (ConfigError, ModelFileError):
        raise
    except Exception as exc:  # a plug-in's own constructor
        raise ConfigError(f"estimator {method!r} could not be built: {type(exc).__name__}: {exc}") from exc
    laws = config.laws()
    for law in config.control.laws:
        try:
            laws[law]
        except ConfigError:
            raise
        except Exception as exc:
            raise ConfigError(f"law {law!r} could not be built: {type(exc).__name__}: {exc}") from exc


def default_out(control: ControlSettings, scenario: str, now: datetime.datetime | None = None) -> Path:
    """``runs/<time>_<laws>_<scenario>``, the laws every law the run is scheduled to use in order (``pd+feedforward``
    for ``--controller pd --switch 5:feedforward``; a live switch is in run.json's parameters and the summary)."""
    stamp = (now or datetime.datetime.now()).strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{stamp}_{'+'.join(dict.fromkeys(control.law_names))}_{scenario}"


# A run's folder grows by about 600 bytes a sample (the bag's seven per-sample topics, zstd chunks of 768 KiB): 605 B
# measured between a 1 s and a 4 s default run (bag_0.mcap 620,177 and 2,435,136 B); the estimate adds a margin and what
# does not grow with the duration (the references 2 s ahead, schemas, summary, metadata, logs, summary.json).
BYTES_PER_SAMPLE = 700
FIXED_BYTES = 500_000


def bytes_needed(duration: float, sample_period: float) -> int:
    return int(round(duration / sample_period)) * BYTES_PER_SAMPLE + FIXED_BYTES


def space_problem(out: Path, duration: float, sample_period: float) -> str | None:
    """None if the run's folder can be written and its estimated size fits the free space, else what is wrong."""
    existing = out.resolve()
    while not existing.exists():
        existing = existing.parent
    if not os.access(existing, os.W_OK):
        return f"{existing} is not writable: choose another --out"
    free, needed = shutil.disk_usage(existing).free, bytes_needed(duration, sample_period)
    if free < needed:
        return (f"a {duration:g} s run needs about {needed / 1e6:.1f} MB for its bag, and {existing} has "
                f"{free / 1e6:.1f} MB free: choose another --out or a shorter --duration")
    return None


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


def start_param_daemon(out: Path, environment: dict) -> subprocess.Popen | None:
    """The run's parameter daemon (``pm5dof_bringup.param_daemon``): it keeps rclpy started and the graph
    discovered, so ``scripts/pm5dof-param`` answers in a fraction of a second. It sleeps between requests and runs
    at normal priority, so that a request is served at once even while a lockstep loop keeps the machine busy. A
    run goes on without it (the command then does the work itself)."""
    try:
        with open(out / "logs" / "param_daemon.log", "w") as log:
            return subprocess.Popen([sys.executable, "-m", "pm5dof_bringup.param_daemon", str(out)], stdout=log,
                                    stderr=subprocess.STDOUT, env=environment, start_new_session=True)
    except OSError as exc:
        print(f"warning: no parameter daemon ({exc}); scripts/pm5dof-param will be slower", file=sys.stderr)
        return None


def stop_param_daemon(daemon: subprocess.Popen | None) -> None:
    if daemon is not None and daemon.poll() is None:
        terminate(daemon, 5.0)


class Refused(Exception):
    """The run will not start: the message says why (printed as ``error: ...``, exit code 2)."""


@dataclass
class Plan:
    """What a run is, checked before anything starts: its params files (the options' file last), every node's
    effective values, the signal the pre-flight check built, and what the run header names."""
    files: list
    effective: dict
    signal: Signal
    control: ControlSettings
    controller: str
    fk: str
    omega: float | None
    out: Path
    view: tuple | None


def plan_run(args, scratch: Path) -> Plan:
    """The pre-flight check and every refusal before a run starts (Refused with the reason): its params files,
    the trajectory, an output folder in use, the disk, the live view's port."""
    options = scratch / "params.yaml"
    try:
        write_params(options, run_choices(args))
        files = run_files(args.scenario, [*args.params_files, options])  # the options last: they name the signal
        speed_refused(args, files)
        config = preflight(args, files)
    except (WorkspaceError, ConfigError, ModelFileError) as exc:  # the options' file is the command line's
        raise Refused(f"will not run: {str(exc).replace(str(options), 'the options (-p, --controller, ...)')}") \
            from None
    effective, signal, control = config.values, config.signal, config.control
    end = getattr(signal, "duration", None)  # a tool path's end: the run does not wait for it
    if isinstance(end, float) and end > args.duration + 1e-9:
        print(f"warning: {signal.title()} is longer than the run ({args.duration:g} s): the run ends before the "
              f"path does; --duration {math.ceil(end * 10) / 10:g} runs it to its end", file=sys.stderr)
    out = args.out or default_out(control, args.scenario)
    if out.exists() and any(out.iterdir()):
        raise Refused(f"{out} exists and is not empty; choose another --out")
    problem = space_problem(out, args.duration, config.sample_period)
    if problem:
        raise Refused(f"will not run: {problem}")
    view = None
    if args.view:
        view = effective[BRIDGE]["host"], effective[BRIDGE]["port"]
        problem = port_problem(*view)
        if problem:
            raise Refused(f"will not run: {problem}")
        from pm5dof_view.bridge_parameters import tls_problem

        problem = tls_problem(effective[BRIDGE]["tls_cert"], effective[BRIDGE]["tls_key"])
        if problem:
            raise Refused(f"will not run: --view: {problem}")
    return Plan(files, effective, signal, control, LAWS.name_of(control.controller),
                ESTIMATORS.name_of(effective[ESTIMATOR]["method"]), effective[TRAJECTORY].get("signal.omega"),
                out, view)


def loop_priority(args) -> tuple[int | None, str]:
    """(the loop's SCHED_FIFO priority or None, the scheduling in words): realtime only, where allowed."""
    # realtime only: a lockstep loop at SCHED_FIFO runs flat out and starves every other process of the machine
    # (the recorder, scripts/pm5dof-param: docs/results.md, "Loop rate")
    if args.mode == "realtime" and args.rt_priority:
        refused = realtime_scheduling(args.rt_priority)
        if refused:
            print(f"warning: realtime scheduling refused here: {refused}; the loop runs at normal priority",
                  file=sys.stderr)
            return None, f"normal (SCHED_FIFO refused here: {refused})"
        who = "the graph" if args.composed else "plant, fk, controller"
        return args.rt_priority, f"SCHED_FIFO {args.rt_priority} ({who})"
    return None, "normal"


def write_run_folder(args, plan: Plan, domain: int, scheduling: str) -> tuple[dict, Path]:
    """The run folder before any node starts: logs/, params.yaml (the options), run.json and recorder.yaml;
    (the run's record, recorder.yaml)."""
    out, effective = plan.out, plan.effective
    (out / "logs").mkdir(parents=True, exist_ok=True)
    plan.files[-1] = write_params(out / "params.yaml", run_choices(args))
    machine = hardware.describe(effective[PLANT])  # the legs' sensors and drives, in words
    run_info = {"scenario": args.scenario, "controller": plan.controller,
                "switches": ", ".join(f"{time:g} s: {law}" for time, law in plan.control.switches) or "none",
                "duration": str(args.duration),
                "omega": "" if plan.omega is None else str(plan.omega), "signal": plan.signal.title(),
                **machine, "mode": args.mode, "fk": plan.fk,
                "plant": EXTERNAL if args.plant == EXTERNAL else PLANTS.name_of(effective[PLANT]["plant"]),
                "seed": str(effective[PLANT]["disturbance.seed"]), "git_commit": git_commit(),
                "gains": json.dumps({"kp": effective[CONTROLLER]["kp"], "kv": effective[CONTROLLER]["kv"]}),
                "changed_parameters": json.dumps(changed_plugin_parameters(effective)),
                "scheduling": scheduling,
                "ros_domain_id": str(domain), "composed": str(args.composed).lower(), "namespace": args.namespace,
                "arguments": args.arguments, "params_files": [str(path) for path in plan.files],
                "parameters": recorded_parameters(effective)}
    # the launcher's process id: scripts/pm5dof-param tells a running run from one that ended (not in the bag)
    (out / "run.json").write_text(json.dumps({**run_info, "launcher_pid": os.getpid()}, indent=2) + "\n")
    recorder = write_params(out / "recorder.yaml", {"/**/recorder": {"ros__parameters": {
        "output": str((out / "bag").resolve()), "run_info": json.dumps(run_info)}}})
    return run_info, recorder


def changed_plugin_parameters(effective: dict) -> list[tuple[str, str, object]]:
    """(node, name, value) of each plug-in parameter of the run (a law's, an estimator's) whose value differs from
    its default: what makes this run's law or estimator other than the one its name says."""
    from pm5dof_graph.params import REQUIRED

    return [(row.name, param.name, effective[row.name][param.name])
            for row in GRAPH.rows if row.plugin_parameters is not None and row.name in effective
            for param in GRAPH.plugin_parameters(row.name, effective[row.name])
            if param.default is not REQUIRED and param.name in effective[row.name]
            and effective[row.name][param.name] != param.default]


def announce(args, plan: Plan, run_info: dict, priority: int | None, scheduling: str, domain: int) -> None:
    """The run's header: what runs, where, and the live view's address."""
    scheduled = "".join(f" -> {LAWS.name_of(law)} at {time:g} s" for time, law in plan.control.switches)
    played = f"omega {plan.omega:.4g} rad/s" if plan.omega is not None else plan.signal.title()
    control = plan.effective[CONTROLLER]
    gains = f" (kp {control['kp']:g}, kv {control['kv']:g})"
    physics = run_info["plant"]
    print(f"pm5dof run: {plan.controller}{gains}{scheduled}, {args.scenario}, {args.duration:g} s, {played}, "
          f"{args.mode}{' at ' + scheduling if priority else ''}, fk {plan.fk}"
          f"{'' if physics == 'lagrangian' else ', plant ' + physics}"
          f"{', composed' if args.composed else ''}; ROS domain {domain}"
          f"{'' if args.namespace == DEFAULT_NAMESPACE else ', namespace ' + args.namespace}; output {plan.out}",
          file=sys.stderr)
    changed = json.loads(run_info["changed_parameters"])  # the record's: computed once, for the bag and here
    if changed:
        print("plug-in parameters changed from their defaults: "
              + ", ".join(f"{node}:{name} = {value!r}" for node, name, value in changed), file=sys.stderr)
    if not (hardware.SensorParameters.from_values(plan.effective[PLANT]).ideal
            and hardware.ActuatorParameters.from_values(plan.effective[PLANT]).ideal):
        print(f"legs: sensors {run_info['sensors']}; actuators {run_info['actuators']}", file=sys.stderr)
    if plan.view is not None:
        from pm5dof_view.bridge_parameters import settable

        host, port = plan.view
        read_only = not settable(host, plan.effective[BRIDGE]["allow_set"])
        scheme = "wss" if plan.effective[BRIDGE]["tls_cert"] else "ws"
        print(f"view: open {scheme}://{host}:{port} in Foxglove (Open connection, Foxglove WebSocket), "
              f"layout config/foxglove/pm5dof.json"
              + ("; read-only on this address: any client that reaches it sees the run, none may set a parameter "
                 "(--view-allow-set lets them)" if read_only else ""), file=sys.stderr)


EXTERNAL = "external"  # --plant external: the plant is another process's (a machine's driver)


def external_plant(args, plan: Plan, domain: int, ros: list) -> str:
    """What a run with an external plant waits for, in words, and the run folder's ``external_plant.sh``: this
    workbench's own plant node on the run's ROS domain, namespace and params files (a machine's driver would take
    its place), in the set-up's environment, extra ROS arguments passed on (``--params-file mujoco.yaml`` after the
    run's own: it wins)."""
    import shlex

    from ament_index_python.packages import get_package_prefix

    script = plan.out / "external_plant.sh"
    command = [*executable("pm5dof_bringup", "node"), PLANT, *ros]
    environment = Path(get_package_prefix("pm5dof_bringup")).parent / ".pm5dof-env"  # the set-up's (setup.sh)
    enter = f"source {shlex.quote(str(environment))}\n" if environment.is_file() else ""
    script.write_text("#!/usr/bin/env bash\n# the plant of this run, as another process: pm5dof's own plant node; "
                      "add ROS arguments, e.g. --params-file mujoco.yaml (/**/plant: ros__parameters: plant: mujoco)\n"
                      f"{enter}ROS_DOMAIN_ID={domain} exec {shlex.join(command)} \"$@\"\n")
    script.chmod(0o755)
    start_timeout = plan.effective[PLANT]["start_timeout"]
    return (f"the nodes wait up to {start_timeout:g} s for a plant on ROS domain {domain}, namespace "
            f"{args.namespace}, that reads command and publishes {', '.join(GRAPH.row(PLANT).publishes)} (the "
            f"plant door's contract, docs/architecture.md); this workbench's own: {script} [--params-file "
            f"FILE.yaml]")


def orchestrate(args, supervisor: Supervisor, ros: list, priority: int | None, out: Path,
                environment: dict) -> tuple[int, str, float | None]:
    """Start the run's processes (the table's rows, or the composed process and the optional ones), watch them
    to the end and start the parameter daemon once sample 0 has come; (exit code, message, start-up seconds)."""
    daemon = []  # started once sample 0 has come: the nodes' start-up does not share the CPU with it
    try:
        chosen = {"view": args.view}  # the launcher's options that start an optional node
        running = GRAPH.present({"with_scene": not args.no_scene})
        if args.plant == EXTERNAL:  # another process is the plant: every node but it, waiting for it
            running = tuple(name for name in running if name != PLANT)
        if args.composed:
            without = [word for name in GRAPH.always if name not in running for word in ("--without", name)]
            supervisor.start(COMPOSED, executable("pm5dof_bringup", "composed") + without + ros, priority=priority)
        for row in GRAPH.rows:
            own_process = chosen[row.optional] if row.optional else row.name in running and not args.composed
            if not own_process:
                continue
            supervisor.start(row.name, executable("pm5dof_bringup", "node") + [row.name] + ros,
                             background=row.role == BACKGROUND, priority=priority if row.role == LOOP else None)
        code, message = supervisor.watch(on_started=lambda: daemon.append(start_param_daemon(out, environment)))
        return code, message, supervisor.startup_seconds()
    finally:
        supervisor.stop_all()
        for process in daemon:
            stop_param_daemon(process)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = parse_args(argv)
    if args.list_laws:
        print(catalogue_text())
        return 0
    scratch = tempfile.TemporaryDirectory()
    try:
        plan = plan_run(args, Path(scratch.name))
    except Refused as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    priority, scheduling = loop_priority(args)
    domain, lock = reserve_domain()
    environment = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    run_info, recorder = write_run_folder(args, plan, domain, scheduling)
    ros = ["--ros-args", "-r", f"__ns:={args.namespace}"]
    for path in [*plan.files, recorder]:
        ros += ["--params-file", str(path)]
    external = external_plant(args, plan, domain, ros) if args.plant == EXTERNAL else ""
    supervisor = Supervisor(plan.out, environment, args.quiet, args.start_timeout, external=external)
    announce(args, plan, run_info, priority, scheduling, domain)
    if external:
        print(f"plant: external: {external}", file=sys.stderr)
    wall = time.monotonic()
    try:
        code, message, startup = orchestrate(args, supervisor, ros, priority, plan.out, environment)
    finally:
        if lock is not None:
            lock.close()
        scratch.cleanup()
    wall = time.monotonic() - wall
    if code != 0:
        print(f"error: {message}", file=sys.stderr)
    result = summarise(plan.out, code, message.splitlines()[0] if message else "", startup)
    if result is None:
        return code or 1
    started = f"sample 0 after {startup:.2f} s" if startup is not None else "with start-up"
    print(f"wall time {wall:.1f} s, {started}; logs in {plan.out / 'logs'}")
    return code if code != 0 else (0 if not result["partial"] else 1)


def ended_line(state: str, result: dict, message: str, code: int, bag: Path) -> str:
    """How a run that exits non-zero ended, in one line that agrees with its exit code: the plant's status and
    reason from the bag, and, when the plant had finished every sample, what failed after it."""
    reason = result["ended"]["reason"]
    if state == "finished":  # every sample ran and was recorded; something failed after (a node killed, hung)
        failure = message.split("; stopped the others")[0] if message else "a node failed"
        return (f"run ended: every sample ran and was recorded ({result['samples']}), then {failure} (exit {code}); "
                f"the bag is complete: {bag}")
    return (f"run ended: {state}{': ' + reason if reason else ''} (exit {code}); the summary covers the "
            f"{result['samples']} samples recorded; the bag: {bag}")


def summarise(out: Path, code: int, message: str, startup: float | None = None) -> dict | None:
    """Every run that recorded a sample gets its summary.json and printed summary, finished or not, with how it
    ended (``ended``: the plant's status and reason from the bag, the launcher's exit code and message) and its
    start-up (``startup_seconds``: the nodes' start to sample 0). None, with the reason printed, when the bag holds
    nothing to summarise."""
    from pm5dof_bag.metrics import format_summary
    from pm5dof_bag.reader import BagError, bag_info
    from pm5dof_bag.streaming import summarise

    bag = out / "bag"
    if not (bag / "metadata.yaml").exists():
        print(f"no summary: the run recorded nothing ({bag} was not written)", file=sys.stderr)
        return None
    try:  # one streaming pass: the summary of a long run costs no memory that grows with it
        result = summarise(bag)
        run = bag_info(bag)
    except (BagError, KeyError, OSError, ValueError) as exc:
        print(f"no summary: {str(exc).strip(chr(39))}; the bag so far: {bag}", file=sys.stderr)
        return None
    # the recorder's last word on the run (the plant's final report, or its own interruption) before the last
    # diagnostics it recorded (10 Hz: a run stopped between two reports shows 'running' there)
    diagnostics = result.get("diagnostics", {})
    state = run.custom_data.get("status") or diagnostics.get("status", "unknown")
    reason = diagnostics.get("reason", "") if diagnostics.get("status") == state else ""
    result["ended"] = {"status": state, "reason": reason or run.custom_data.get("reason", ""),
                       "exit_code": code, "launcher": message or "finished"}
    if startup is not None:
        result["startup_seconds"] = round(startup, 3)
    try:
        (out / "summary.json").write_text(json.dumps(result, indent=2) + "\n")
    except OSError as exc:  # the disk that stopped the recorder
        (out / "summary.json").unlink(missing_ok=True)
        print(f"summary.json not written ({exc.strerror or exc}); pm5dof-analyze {out} gives it again",
              file=sys.stderr)
    print(format_summary(result))
    if code != 0:
        print(ended_line(state, result, message, code, bag))
    return result


if __name__ == "__main__":
    sys.exit(main())
