"""pm5dof-param: list, get and set the parameters of a running graph, as ``ros2 param`` does, without ros2cli.

    scripts/pm5dof-param [--run RUN_FOLDER] list [NODE]
    scripts/pm5dof-param [--run RUN_FOLDER] get NODE NAME
    scripts/pm5dof-param [--run RUN_FOLDER] set NODE NAME VALUE
    scripts/pm5dof-param laws

``laws`` lists the control laws, estimators and signal kinds installed, with their parameters (as
``scripts/run.sh --list-laws``): ``set controller controller NAME`` takes any of those laws.

The run is addressed by its folder (``--run runs/<folder>``; default the newest folder of ``runs/`` with a
``run.json``), which holds its ROS domain and namespace: ``set controller controller feedforward`` switches the
law of that run from its next sample. NODE is a node's name (``controller``) or its full name
(``/pm5dof/controller``). VALUE is read as ``ros2 param set`` reads it (YAML: ``true``, ``2``, ``2.0``, a word),
then converted to the parameter's declared type where that loses nothing (``2`` for a double is 2.0).

The output is ``ros2 param``'s (``String value is: pd``, ``Set parameter successful``); the exit code is 0 on
success and 1 when a value is refused (the node's reason is printed), a parameter or node does not exist, or the
run is not running. ``list`` lists the nodes that answer and says why each other node of the run did not (on
stderr); it exits 1 when none answered.
"""
from __future__ import annotations

import argparse
import json
import signal
import socket
import sys
import threading
import time
from pathlib import Path

from pm5dof_graph.topics import DEFAULT_NAMESPACE


def graph_nodes() -> tuple[str, ...]:
    """The graph's nodes (the node table, imported only by the calls that need it: through the run's daemon the
    command imports little)."""
    return the_graph().names


def the_graph():
    from pm5dof_loop.graph import GRAPH

    return GRAPH


class ParamError(RuntimeError):
    """What went wrong, said for the user; the command exits 1 with it (``code``: 2 for a damaged file)."""

    def __init__(self, message: str, code: int = 1):
        super().__init__(message)
        self.code = code


# ----------------------------------------------------------------------------- the run
def newest_run(runs: Path) -> Path:
    folders = [path.parent for path in runs.glob("*/run.json")] if runs.is_dir() else []
    if not folders:
        raise ParamError(f"no run folder with a run.json in {runs}/: start a run (scripts/run.sh) or name one "
                         f"with --run")
    return max(folders, key=lambda folder: (folder / "run.json").stat().st_mtime)


def run_address(folder: Path) -> dict:
    """The run's ROS domain, namespace and launcher process, from its run.json."""
    from pm5dof_graph.text_files import read_text

    path = folder / "run.json"
    if not path.exists():
        raise ParamError(f"{folder} is not a run folder (no run.json): name one of runs/ with --run")
    damaged = "the run's record, written by scripts/run.sh (name another run with --run)"
    try:
        info = json.loads(read_text(path, damaged))
    except ValueError as exc:
        text = str(exc)
        raise ParamError(text if text.startswith(str(path)) else f"{path}: not JSON ({text}): {damaged}",
                         code=2) from None
    try:
        return {"folder": folder, "domain": int(info["ros_domain_id"]),
                "namespace": str(info.get("namespace", DEFAULT_NAMESPACE)), "pid": info.get("launcher_pid")}
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        what = f"no {exc}" if isinstance(exc, KeyError) else f"a ros_domain_id that is not a number ({exc})"
        raise ParamError(f"{path}: {what}: {damaged}", code=2) from None


def wait_for_run_file(folder: Path, timeout: float) -> None:
    """A run started in the background writes its run.json after its pre-flight check: wait for it a while."""
    deadline, said = time.monotonic() + timeout, False
    while not (folder / "run.json").exists() and time.monotonic() < deadline:
        if not said and time.monotonic() > deadline - timeout + 1.0:
            print(f"waiting for {folder / 'run.json'} (is the run starting?)", file=sys.stderr, flush=True)
            said = True
        time.sleep(0.1)


def launcher_alive(pid) -> bool | None:
    """True if the run's launcher process is there, False if not, None if the run folder does not say."""
    if not isinstance(pid, int):
        return None
    try:
        return b"pm5dof_bringup" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def not_running(address: dict) -> str:
    folder = address["folder"]
    ended = "it finished (summary.json)" if (folder / "summary.json").exists() else "its launcher has exited"
    return f"run {folder} is not running: {ended}; start one with scripts/run.sh"


# ----------------------------------------------------------------------------- values
def parse_value(text: str):
    """A value as ``ros2 param set`` reads it: YAML (true, 2, 2.0, [1.0, 2.0]), else the text as a string."""
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return text if value is None or isinstance(value, dict) else value


def to_parameter_value(value, declared_type: int):
    """``value`` as a ParameterValue of the declared type (``pm5dof_graph.parameter_client``), or ParamError saying
    what would be needed, as ``ros2 param set`` says it."""
    from pm5dof_graph import parameter_client

    try:
        return parameter_client.to_parameter_value(value, declared_type)
    except parameter_client.ValueTypeError as exc:
        raise ParamError(f"Set parameter failed: {exc}") from None


# ----------------------------------------------------------------------------- the services
class GraphParameters:
    """The parameters of the nodes of one run (its ROS domain, its namespace), through one
    ``pm5dof_graph.parameter_client.ParameterClient`` per node, each answer waited for ``timeout`` seconds."""

    def __init__(self, address: dict, timeout: float):
        import rclpy
        import rclpy.executors

        self.address, self.timeout = address, timeout
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=address["domain"])
        self.node = rclpy.create_node("pm5dof_param", context=self.context, enable_rosout=False,
                                      start_parameter_services=False)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clients = {}
        self.waited = False  # discovery has had its wait (has_node)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def full_name(self, node: str) -> str:
        """``/NS/node`` for ``node`` or ``/NS/node``; ParamError for a node the graph does not have."""
        namespace = self.address["namespace"].rstrip("/")
        full = node if node.startswith("/") else f"{namespace}/{node}"
        if full not in {f"{namespace}/{name}" for name in graph_nodes()}:
            raise ParamError(f"Node not found: {full}; the run's nodes are "
                             f"{', '.join(f'{namespace}/{name}' for name in graph_nodes())}")
        return full

    def call(self, node: str, ask):
        """The answer of ``ask(client)`` (a Future) from ``node``'s parameter client, or ParamError saying why none
        came (the node is not there, the run has ended, no answer in time)."""
        from pm5dof_graph.parameter_client import ParameterClient

        full = self.full_name(node)
        if full not in self.clients:
            self.clients[full] = ParameterClient(self.node, full)
        client = self.clients[full]
        if not client.wait_ready(self.timeout):
            if launcher_alive(self.address["pid"]) is False:
                raise ParamError(not_running(self.address))
            raise ParamError(f"Node not found: {full} (no parameter service within "
                             f"{self.timeout:g} s in ROS domain {self.address['domain']}: is the run still starting?"
                             f" try a longer --timeout)")
        future = ask(client)
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done():
            if launcher_alive(self.address["pid"]) is False:
                raise ParamError(not_running(self.address))
            raise ParamError(f"{full}: no answer within {self.timeout:g} s")
        return future.result()

    def has_node(self, node: str, wait: float = 0.5) -> bool:
        """Whether ``node`` is in the ROS graph: a node a run may not have (the live view's bridge; the scene with
        --no-scene) is listed only when it is there. Discovery gets ``wait`` seconds once per call of the command
        (a daemon's graph is discovered long before)."""
        namespace = self.address["namespace"].rstrip("/") or "/"
        deadline = time.monotonic() + (0.0 if self.waited else wait)
        self.waited = True
        while True:
            if (node, namespace) in self.node.get_node_names_and_namespaces():
                return True
            if time.monotonic() >= deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)

    def names(self, node: str) -> list[str]:
        return self.call(node, lambda client: client.list())

    def get(self, node: str, name: str):
        """The ParameterValue of ``name``, or None when the node does not declare it."""
        return self.call(node, lambda client: client.get([name])).get(name)

    def declared_type(self, node: str, name: str) -> int:
        return self.call(node, lambda client: client.describe(name))

    def set(self, node: str, name: str, value) -> tuple[bool, str]:
        return self.call(node, lambda client: client.set(name, value))


# ----------------------------------------------------------------------------- the run's daemon
SOCKET_NAME = "param.sock"


def socket_path(folder: Path) -> Path:
    return Path(folder) / SOCKET_NAME


def read_line(connection: socket.socket) -> bytes:
    """Bytes from ``connection`` up to and with a newline, or what came before it closed (the daemon's protocol:
    one JSON line each way)."""
    data = b""
    while not data.endswith(b"\n"):
        chunk = connection.recv(65536)
        if not chunk:
            break
        data += chunk
    return data


def ask(folder: Path, argv: list[str], timeout: float) -> dict | None:
    """The daemon's answer to ``argv`` (``{"stdout", "stderr", "code"}``), or None when no daemon answers there."""
    path = socket_path(folder)
    if not path.exists():
        return None
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as connection:
            connection.settimeout(timeout + 5.0)
            connection.connect(str(path))
            connection.sendall(json.dumps({"argv": argv}).encode() + b"\n")
            data = read_line(connection)
        return json.loads(data) if data else None
    except (OSError, ValueError):  # gone, refused, a stale socket file, a cut answer: do it directly
        return None


# ----------------------------------------------------------------------------- the command
def run_command(args, graph: GraphParameters | None) -> int:
    """The verb of ``args`` on the run's nodes through ``graph`` (``laws`` needs none), printed; its exit code."""
    from rcl_interfaces.msg import ParameterType

    from pm5dof_graph.parameter_client import format_value

    if args.verb == "laws":
        from .catalogue import catalogue_text

        print(catalogue_text())
        return 0
    if args.verb == "list":
        listed = False
        rows = the_graph().by_name
        for node in [args.node] if args.node else graph_nodes():
            if not args.node and (rows[node].optional or rows[node].switch) and not graph.has_node(node):
                continue  # a node a run may lack, not in this run
            try:
                names = graph.names(node)
            except ParamError as exc:
                if args.node:
                    raise
                print(exc, file=sys.stderr)  # a node that is not there (the recorder can be off): list the others
                continue
            print(f"{graph.full_name(node)}:")
            for name in names:
                print(f"  {name}")
            listed = True
        return 0 if listed else 1
    if args.verb == "get":
        value = graph.get(args.node, args.name)
        if value is None or value.type == ParameterType.PARAMETER_NOT_SET:
            raise ParamError(f"Parameter not set: {graph.full_name(args.node)} has no parameter '{args.name}' "
                             f"(list them: scripts/pm5dof-param list {args.node})")
        print(format_value(value))
        return 0
    declared = graph.declared_type(args.node, args.name)
    if declared == ParameterType.PARAMETER_NOT_SET:
        raise ParamError(f"Set parameter failed: {graph.full_name(args.node)} has no parameter '{args.name}' "
                         f"(list them: scripts/pm5dof-param list {args.node})")
    successful, reason = graph.set(args.node, args.name, to_parameter_value(parse_value(args.value), declared))
    if successful:
        print("Set parameter successful" + (f": {reason}" if reason else ""))
        return 0
    print("Set parameter failed" + (f": {reason}" if reason else ""), file=sys.stderr)
    return 1


TIMEOUT = 30.0  # s: the command's wait for a node's answer by default, and the daemon's


def parse_args(argv):
    def options(parser, defaults: bool):
        parser.add_argument("--run", type=Path, help="the run's folder (default: the newest of runs/)",
                            **({"default": None} if defaults else {}))
        parser.add_argument("--timeout", type=float, help="seconds to wait for a node of a starting run (default 30)",
                            **({"default": TIMEOUT} if defaults else {}))

    parser = argparse.ArgumentParser(prog="scripts/pm5dof-param", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    options(parser, defaults=True)
    common = argparse.ArgumentParser(add_help=False, argument_default=argparse.SUPPRESS)
    options(common, defaults=False)  # also taken after the verb, where they do not reset the ones before
    verbs = parser.add_subparsers(dest="verb", required=True)
    listing = verbs.add_parser("list", help="the parameters of every node, or of NODE", parents=[common])
    listing.add_argument("node", nargs="?")
    getting = verbs.add_parser("get", help="a parameter's value", parents=[common])
    getting.add_argument("node")
    getting.add_argument("name")
    setting = verbs.add_parser("set", help="set a parameter (refused values print the node's reason, exit 1)",
                               parents=[common])
    setting.add_argument("node")
    setting.add_argument("name")
    setting.add_argument("value")
    verbs.add_parser("laws", help="the laws, estimators and signal kinds installed, with their parameters")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # a closed pipe (| head) ends it quietly, as any Unix tool
    args = parse_args(argv)
    if args.verb == "laws":  # no run needed
        return run_command(args, None)
    graph = None
    try:
        if args.run is not None:
            wait_for_run_file(args.run, args.timeout)
        address = run_address(args.run or newest_run(Path("runs")))
        if launcher_alive(address["pid"]) is False:
            raise ParamError(not_running(address))
        # the run's daemon (pm5dof_bringup.param_daemon) has rclpy started and the graph discovered: it answers
        # in milliseconds; without one (a run of an earlier version, a daemon gone) the command does it itself
        answer = ask(address["folder"], argv, args.timeout)
        if answer is not None:
            sys.stdout.write(answer["stdout"])
            sys.stdout.flush()
            sys.stderr.write(answer["stderr"])
            return int(answer["code"])
        graph = GraphParameters(address, args.timeout)
        return run_command(args, graph)
    except ParamError as exc:
        print(str(exc), file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        return 130
    finally:
        if graph is not None:
            graph.close()


if __name__ == "__main__":
    sys.exit(main())
