"""``scripts/pm5dof-param`` and its run's daemon in the test's process (pm5dof_bringup.param, .param_daemon): the
command's verbs, its output and exit codes against stand-ins for a run's nodes with their own parameter services
over real DDS; the run's folder read and refused; the values read as ``ros2 param set`` reads them."""
from __future__ import annotations

import contextlib
import io
import json
import os
import threading

import pytest

from graph_helpers import free_domain
from pm5dof_bringup import param


@pytest.fixture(autouse=True)
def pipe_signal_kept():
    """The command takes SIGPIPE's default (a closed pipe ends it); in this process the test's handler is put back,
    or a write to a socket a client closed would end the tests."""
    import signal

    pipe = signal.getsignal(signal.SIGPIPE)
    yield
    signal.signal(signal.SIGPIPE, pipe)


def run_folder(tmp_path, domain, name="run", **info):
    folder = tmp_path / name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "run.json").write_text(json.dumps({"ros_domain_id": domain, "namespace": "/cell", **info}))
    return folder


@pytest.mark.parametrize("text, value", [("true", True), ("2", 2), ("2.0", 2.0), ("[1.0, 2.0]", [1.0, 2.0]),
                                         ("pd", "pd"), ("", ""), ("a: b", "a: b"), ("[1, 2", "[1, 2"),
                                         ("null", "null")])
def test_a_value_is_read_as_ros2_param_set_reads_it(text, value):
    assert param.parse_value(text) == value and type(param.parse_value(text)) is type(value)


def test_a_run_folder_is_read_and_a_damaged_one_refused_saying_what_to_do(tmp_path):
    folder = run_folder(tmp_path, 17, launcher_pid=4)
    assert param.run_address(folder) == {"folder": folder, "domain": 17, "namespace": "/cell", "pid": 4}
    (folder / "run.json").write_text(json.dumps({"ros_domain_id": "18"}))
    assert param.run_address(folder) == {"folder": folder, "domain": 18, "namespace": "/pm5dof", "pid": None}
    for text, message, code in (('{"namespace": "/x"}', "no 'ros_domain_id'", 2),
                                ('{"ros_domain_id": "many"}', "a ros_domain_id that is not a number", 2),
                                ("{", "not JSON", 2)):
        (folder / "run.json").write_text(text)
        with pytest.raises(param.ParamError, match=message) as error:
            param.run_address(folder)
        assert error.value.code == code and str(folder / "run.json") in str(error.value)
        assert str(error.value).endswith(": the run's record, written by scripts/run.sh (name another run with --run)")
    (folder / "run.json").write_bytes(b"\xff\xfe{")   # not UTF-8: the reader says what the file should be
    with pytest.raises(param.ParamError, match="the run's record, written by scripts/run.sh"):
        param.run_address(folder)
    with pytest.raises(param.ParamError, match="is not a run folder .no run.json.: name one of runs/ with --run"):
        param.run_address(tmp_path / "elsewhere")
    with pytest.raises(param.ParamError, match="no run folder with a run.json in") as error:
        param.newest_run(tmp_path / "runs")
    assert error.value.code == 1


@pytest.mark.parametrize("appears_after", [0.3, 1.6])
def test_a_run_starting_in_the_background_is_waited_for_and_a_long_wait_said_once(tmp_path, capsys, appears_after):
    """The command waits for a run's run.json (written after its pre-flight check) up to its timeout, and says
    what it waits for once it has waited a second, not before."""
    folder = tmp_path / "run"
    folder.mkdir()
    writer = threading.Timer(appears_after, run_folder, (tmp_path, 17))
    writer.start()
    try:
        param.wait_for_run_file(folder, 20.0)
        assert (folder / "run.json").exists()
    finally:
        writer.cancel()
    said = capsys.readouterr().err
    expected = [f"waiting for {folder / 'run.json'} (is the run starting?)"] if appears_after > 1 else []
    assert said.splitlines() == expected


def test_a_run_that_never_writes_its_record_is_waited_for_until_the_timeout(tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    param.wait_for_run_file(folder, 1.5)
    assert not (folder / "run.json").exists()
    assert capsys.readouterr().err.count("waiting for") == 1


def test_a_line_of_the_daemons_protocol_is_read_whole_however_it_comes_and_what_came_before_a_close():
    """One JSON line each way: an answer longer than a read (a list of many parameters) comes back whole, sent
    in pieces; a peer that closes before its newline gives what it sent."""
    import socket

    line = json.dumps({"stdout": "  name\n" * 40000, "stderr": "", "code": 0}).encode() + b"\n"
    assert len(line) > 3 * 65536
    ours, theirs = socket.socketpair()
    with ours, theirs:
        sending = threading.Thread(target=lambda: [theirs.sendall(line[i:i + 50000])
                                                   for i in range(0, len(line), 50000)])
        sending.start()
        assert param.read_line(ours) == line
        sending.join()
        theirs.sendall(b'{"cut')
        theirs.shutdown(socket.SHUT_WR)
        assert param.read_line(ours) == b'{"cut'


def test_the_newest_run_is_the_one_whose_record_was_written_last(tmp_path):
    runs = tmp_path / "runs"
    for name, when in (("b", 100), ("a", 300), ("c", 200)):
        (runs / name).mkdir(parents=True)
        (runs / name / "run.json").write_text("{}")
        os.utime(runs / name / "run.json", (when, when))
    (runs / "d").mkdir()  # no record: not a run
    assert param.newest_run(runs) == runs / "a"


def test_a_run_that_ended_is_said_not_running_and_why(tmp_path):
    folder = run_folder(tmp_path, 3)
    address = param.run_address(folder)
    assert param.not_running(address) == (f"run {folder} is not running: its launcher has exited; start one with "
                                          f"scripts/run.sh")
    (folder / "summary.json").write_text("{}")
    assert "it finished (summary.json)" in param.not_running(address)
    assert param.launcher_alive(None) is None and param.launcher_alive(2**22 + 12345) is False
    assert param.launcher_alive(os.getpid()) is False  # a process that is no run's launcher


def test_the_options_default_to_the_newest_run_and_30_s_and_a_verb_is_required(capsys):
    """The defaults are those the help states (the newest run, 30 s); the options are taken after the verb too,
    where they override the ones before; no verb is refused with argparse's exit code 2, saying a verb is needed."""
    args = param.parse_args(["list"])
    assert (args.run, args.timeout, args.node) == (None, 30.0, None)
    with pytest.raises(SystemExit) as shown:
        param.parse_args(["--help"])
    assert shown.value.code == 0 and "(default 30)" in " ".join(capsys.readouterr().out.split())
    args = param.parse_args(["--run", "runs/a", "--timeout", "2", "get", "--timeout", "5", "fk", "method"])
    assert (str(args.run), args.timeout, args.node, args.name) == ("runs/a", 5.0, "fk", "method")
    with pytest.raises(SystemExit) as refused:
        param.parse_args([])
    assert refused.value.code == 2 and "the following arguments are required: verb" in capsys.readouterr().err


def test_laws_prints_the_catalogue_from_the_command_line_and_from_a_thread(monkeypatch, capsys):
    """``laws`` prints what ``scripts/run.sh --list-laws`` prints, exit 0, its arguments read from the command
    line; called from a thread other than the main one (a daemon's, a user's script) it works as well."""
    from pm5dof_bringup.catalogue import catalogue_text

    monkeypatch.setattr("sys.argv", ["scripts/pm5dof-param", "laws"])
    assert param.main() == 0
    assert capsys.readouterr().out == catalogue_text() + "\n"
    codes = []
    threaded = threading.Thread(target=lambda: codes.append(param.main(["laws"])))
    threaded.start()
    threaded.join(timeout=60)
    assert codes == [0] and capsys.readouterr().out == catalogue_text() + "\n"


@pytest.mark.slow
def test_a_closed_pipe_ends_the_command_quietly_as_any_unix_tool():
    """``scripts/pm5dof-param laws | head -1``: the reader gone, the command ends by SIGPIPE, with no traceback."""
    import signal
    import subprocess
    import sys

    command = subprocess.Popen([sys.executable, "-m", "pm5dof_bringup.param", "laws"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE)
    command.stdout.close()  # before it writes: its first line meets a pipe with no reader
    _, err = command.communicate(timeout=120)
    assert (command.returncode, err) == (-signal.SIGPIPE, b"")


@contextlib.contextmanager
def daemon_stand_in(folder, reply):
    """A socket in the run's folder answering one request as the run's daemon does, with ``reply``; yields the
    requests it got."""
    import socket

    requests = []
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(param.socket_path(folder)))
    server.listen(1)
    server.settimeout(20)

    def serve():
        try:
            connection, _ = server.accept()
        except OSError:
            return
        with connection:
            requests.append(json.loads(param.read_line(connection)))
            connection.sendall(json.dumps(reply).encode() + b"\n")

    serving = threading.Thread(target=serve, daemon=True)
    serving.start()
    try:
        yield requests
    finally:
        server.close()
        serving.join(timeout=30)


def call_main(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = param.main(list(argv))
    return code, out.getvalue(), err.getvalue()


def test_the_runs_daemon_answers_for_the_command_even_with_a_short_timeout(tmp_path):
    """Where the run's daemon answers, the command prints its answer and exits with its code (a timeout shorter
    than the socket's margin included): the daemon is asked with the command's arguments as given."""
    folder = run_folder(tmp_path, 7)
    reply = {"stdout": "Double value is: 3.0\n", "stderr": "a warning\n", "code": 3}
    argv = ["--run", str(folder), "--timeout", "1", "get", "controller", "kp"]
    with daemon_stand_in(folder, reply) as requests:
        assert call_main(*argv) == (3, reply["stdout"], reply["stderr"])
    assert requests == [{"argv": argv}]


def test_the_command_waits_for_a_starting_runs_record_and_takes_the_newest_run_by_default(tmp_path, monkeypatch):
    """``--run`` names a folder whose record is written a moment later (a run starting in the background): the
    command waits for it, then asks that run. Without ``--run`` it asks the newest run of ./runs/."""
    folder = tmp_path / "run"
    folder.mkdir()
    reply = {"stdout": "String value is: pd\n", "stderr": "", "code": 0}
    with daemon_stand_in(folder, reply) as requests:
        writer = threading.Timer(0.3, run_folder, (tmp_path, 7))
        writer.start()
        try:
            assert call_main("--run", str(folder), "get", "controller", "controller") == (0, reply["stdout"], "")
        finally:
            writer.cancel()
    assert requests == [{"argv": ["--run", str(folder), "get", "controller", "controller"]}]
    runs = tmp_path / "cell" / "runs"
    newest = run_folder(runs, 8, "b")
    os.utime(run_folder(runs, 9, "a") / "run.json", (100, 100))
    monkeypatch.chdir(tmp_path / "cell")
    with daemon_stand_in(newest, reply) as requests:
        assert call_main("get", "controller", "controller") == (0, reply["stdout"], "")
    assert requests == [{"argv": ["get", "controller", "controller"]}]


def test_a_run_that_cannot_be_asked_is_refused_before_its_daemon_is_asked(tmp_path, monkeypatch):
    """A run whose launcher has exited: exit 1, 'not running' and why, its daemon not asked (a stale socket);
    a damaged record: exit 2 with the file and what to do; no run at all: exit 1; Ctrl-C while it waits: 130."""
    folder = run_folder(tmp_path, 7, launcher_pid=2**22 + 12345)
    with daemon_stand_in(folder, {"stdout": "", "stderr": "", "code": 0}) as requests:
        code, out, err = call_main("--run", str(folder), "list")
    assert (code, out, requests) == (1, "", [])
    assert err == f"run {folder} is not running: its launcher has exited; start one with scripts/run.sh\n"
    (folder / "run.json").write_text("{")
    code, _, err = call_main("--run", str(folder), "list")
    assert code == 2 and err.startswith(f"{folder / 'run.json'}: not JSON")
    monkeypatch.chdir(tmp_path)
    code, _, err = call_main("list")
    assert code == 1 and err.startswith("no run folder with a run.json in runs/")

    def interrupted(*_):
        raise KeyboardInterrupt

    run_folder(tmp_path, 7)
    monkeypatch.setattr(param, "ask", interrupted)
    assert call_main("--run", str(folder), "list") == (130, "", "")


RUN_NODES = ("controller", "fk", "recorder", "plant", "trajectory", "scene")  # no bridge: a run without --view


@contextlib.contextmanager
def stand_ins(tmp_path, names=RUN_NODES, silent=()):
    """Nodes named as a run's (``names``), in the namespace /cell of a ROS domain of their own, each with parameter
    services: the controller declares a law (refusing any but pd and feedforward), a gain and a read-only flag;
    the fk node one parameter; the others none of their own. A node of ``silent`` has its parameter services
    there, but answers none of them within 3 s. Spun in a thread; yields the run's folder and the nodes."""
    import time

    import rclpy
    from rcl_interfaces import srv
    from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
    from rclpy.executors import MultiThreadedExecutor

    domain = int(free_domain())
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    nodes = {name: rclpy.create_node(name, namespace="/cell", context=context, start_parameter_services=name
                                     not in silent) for name in names}
    if "controller" in nodes:
        controller = nodes["controller"]
        controller.declare_parameter("controller", "pd")
        controller.declare_parameter("kp", 20000.0)
        controller.declare_parameter("friction_compensation", True, ParameterDescriptor(read_only=True))
        controller.add_on_set_parameters_callback(lambda parameters: SetParametersResult(
            successful=all(p.name != "controller" or p.value in ("pd", "feedforward") for p in parameters),
            reason="unknown control law"))
    if "fk" in nodes:
        nodes["fk"].declare_parameter("method", "dnn")

    ending = threading.Event()

    def late(_request, response):
        ending.wait(3.0)  # or until the stand-ins end: an answer after its service is gone would be an error
        return response

    for name in silent:
        for kind, service in ((srv.DescribeParameters, "describe_parameters"), (srv.GetParameters, "get_parameters"),
                              (srv.GetParameterTypes, "get_parameter_types"), (srv.ListParameters, "list_parameters"),
                              (srv.SetParameters, "set_parameters"),
                              (srv.SetParametersAtomically, "set_parameters_atomically")):
            nodes[name].create_service(kind, f"~/{service}", late)
    executor = MultiThreadedExecutor(num_threads=2, context=context)
    for node in nodes.values():
        executor.add_node(node)
    spinning = threading.Thread(target=executor.spin, daemon=True)
    spinning.start()
    try:
        yield run_folder(tmp_path, domain), nodes
    finally:
        ending.set()
        time.sleep(0.2 if silent else 0.0)
        executor.shutdown()
        for node in nodes.values():
            node.destroy_node()
        rclpy.shutdown(context=context)
        spinning.join(timeout=10)


@pytest.fixture
def stand_in_run(tmp_path):
    """The nodes of a run without --view (``stand_ins``)."""
    with stand_ins(tmp_path) as run:
        yield run


def command(folder, *argv, timeout: float = 20.0) -> tuple[int, str, str]:
    """The command in this process (no daemon answers: the run folder has no socket), its exit code and output."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = param.main(["--run", str(folder), "--timeout", f"{timeout:g}", *argv])
    return code, out.getvalue(), err.getvalue()


@pytest.mark.ros
def test_the_command_lists_gets_and_sets_as_ros2_param_does(stand_in_run):
    """Each verb's output and exit code: list (every node of the run with its names, the nodes a run may not
    have left out when absent; one node by its name or its full name), get (the value with its type's label, an
    undeclared name refused), set (accepted, refused with the node's reason, read-only, undeclared, a value of
    another type), an unknown node named with the run's nodes."""
    folder, nodes = stand_in_run
    code, out, err = command(folder, "list")
    assert code == 0, err
    listed = [line for line in out.splitlines() if not line.startswith("  ")]
    assert listed == ["/cell/recorder:", "/cell/plant:", "/cell/fk:", "/cell/controller:", "/cell/trajectory:",
                      "/cell/scene:"]  # the graph's order; no bridge in this run
    assert "  controller\n  friction_compensation\n  kp\n" in out and "  method\n" in out
    for name in ("controller", "/cell/controller"):
        code, out, _ = command(folder, "list", name)
        assert code == 0 and out.startswith("/cell/controller:\n  controller\n")
    assert command(folder, "get", "controller", "controller")[:2] == (0, "String value is: pd\n")
    assert command(folder, "get", "/cell/controller", "kp")[:2] == (0, "Double value is: 20000.0\n")
    code, _, err = command(folder, "get", "controller", "gain")
    assert code == 1 and err == ("Parameter not set: /cell/controller has no parameter 'gain' (list them: "
                                 "scripts/pm5dof-param list controller)\n")
    assert command(folder, "set", "controller", "kp", "15000")[:2] == (0, "Set parameter successful\n")
    assert nodes["controller"].get_parameter("kp").value == 15000.0  # an integer for a double: as a double
    assert command(folder, "set", "controller", "controller", "feedforward")[:2] == (0, "Set parameter successful\n")
    code, _, err = command(folder, "set", "controller", "controller", "lqr")
    assert (code, err) == (1, "Set parameter failed: unknown control law\n")
    assert nodes["controller"].get_parameter("controller").value == "feedforward"
    code, _, err = command(folder, "set", "controller", "friction_compensation", "false")
    assert code == 1 and "read-only" in err and nodes["controller"].get_parameter("friction_compensation").value
    code, _, err = command(folder, "set", "controller", "gain", "1.0")
    assert code == 1 and err == ("Set parameter failed: /cell/controller has no parameter 'gain' (list them: "
                                 "scripts/pm5dof-param list controller)\n")
    code, _, err = command(folder, "set", "controller", "kp", "fast")
    assert (code, err) == (1, "Set parameter failed: expected a number, got 'fast'\n")
    code, _, err = command(folder, "get", "planner", "x")
    assert code == 1 and err.startswith("Node not found: /cell/planner; the run's nodes are /cell/recorder, ")


@pytest.mark.ros
def test_a_node_the_run_has_is_found_at_the_first_look_and_one_it_lacks_is_said_absent_and_why(stand_in_run):
    """The command's first look at the ROS graph waits for discovery, so a node of the run is found right after
    the command starts (``list`` leaves out a node a run may lack only when it is not there); a node of the graph
    the run lacks (no bridge here) is not found: with no launcher in the run's record, "no parameter service" and
    what to try; with a launcher that has exited, "not running"."""
    folder, _ = stand_in_run
    graph = param.GraphParameters(param.run_address(folder), 1.0)
    try:
        assert graph.has_node("scene") is True   # the first look, right after the command's node is made
        assert graph.has_node("bridge") is False
        with pytest.raises(param.ParamError, match=r"^Node not found: /cell/bridge \(no parameter service within 1 s "
                                                   r"in ROS domain \d+: is the run still starting\? try a longer "
                                                   r"--timeout\)$"):
            graph.names("bridge")
    finally:
        graph.close()
    record = json.loads((folder / "run.json").read_text())
    (folder / "run.json").write_text(json.dumps({**record, "launcher_pid": 2**22 + 12345}))
    graph = param.GraphParameters(param.run_address(folder), 1.0)
    try:
        with pytest.raises(param.ParamError, match=f"^run {folder} is not running: its launcher has exited"):
            graph.names("bridge")
    finally:
        graph.close()


@pytest.mark.ros
def test_list_leaves_out_the_nodes_a_run_lacks_and_says_why_one_it_should_have_did_not_answer(tmp_path):
    """A run with the live view's bridge and without the scene (--view --no-scene) and whose plant is not there:
    ``list`` lists every other node in the graph's order, the bridge included; it leaves out the scene, which a run
    may lack, saying nothing, and says on stderr why the plant, which every run has, is not listed; it exits 0.
    Asked for by name, a node the run lacks is not found (exit 1, the reason)."""
    names = ("recorder", "fk", "controller", "trajectory", "bridge")
    with stand_ins(tmp_path, names) as (folder, _):
        code, out, err = command(folder, "list", timeout=3.0)
        assert code == 0, err
        assert [line for line in out.splitlines() if not line.startswith("  ")] == [
            f"/cell/{name}:" for name in names]
        assert err.splitlines() == [f"Node not found: /cell/plant (no parameter service within 3 s in ROS domain "
                                    f"{param.run_address(folder)['domain']}: is the run still starting? try a "
                                    f"longer --timeout)"]
        code, out, _ = command(folder, "list", "bridge", timeout=3.0)
        assert code == 0 and out.startswith("/cell/bridge:\n  ") and "  use_sim_time\n" in out
        code, out, err = command(folder, "list", "scene", timeout=1.0)
        assert (code, out) == (1, "") and err.startswith("Node not found: /cell/scene (no parameter service within")


@pytest.mark.ros
@pytest.mark.filterwarnings("ignore:failed to send response")  # the late answers, after the command gave up
def test_a_node_that_does_not_answer_in_time_is_said_so_or_the_run_not_running(tmp_path):
    """A node whose parameter services are there but answer too late: 'no answer within' the timeout; the same
    with the run's launcher gone: the run is not running."""
    with stand_ins(tmp_path, ("fk", "controller"), silent=("fk",)) as (folder, _):
        graph = param.GraphParameters(param.run_address(folder), 1.0)
        try:
            with pytest.raises(param.ParamError, match=r"^/cell/fk: no answer within 1 s$"):
                graph.names("fk")
            assert graph.names("controller")[:3] == ["controller", "friction_compensation", "kp"]
            graph.address = {**graph.address, "pid": 2**22 + 12345}
            with pytest.raises(param.ParamError, match=f"^run {folder} is not running: its launcher has exited"):
                graph.names("fk")
        finally:
            graph.close()


@pytest.mark.ros
def test_the_commands_node_adds_only_its_clients_to_the_runs_graph_and_leaves_the_processs_context_alone(
        stand_in_run):
    """The command's node in the run's ROS graph has service clients of the nodes it asks and nothing else: no
    /rosout publisher, no parameter services of its own, only the /parameter_events publisher every rclpy node
    has. In a
    process whose default rclpy context is in use (a user's script), it makes its own and leaves that one up."""
    import time

    import rclpy
    import rclpy.signals

    folder, nodes = stand_in_run
    started = not rclpy.ok()
    if started:  # without rclpy's signal handlers, which would outlive it in this process
        rclpy.init(domain_id=int(free_domain()), signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    try:
        graph = param.GraphParameters(param.run_address(folder), 20.0)
        try:
            assert graph.names("fk")[0] == "method"
            watcher, deadline = nodes["controller"], time.monotonic() + 20
            while not any(name == "/cell/fk/list_parameters" for name, _ in
                          watcher.get_client_names_and_types_by_node("pm5dof_param", "/")):
                assert time.monotonic() < deadline, "the command's node was never discovered"
                time.sleep(0.05)
            assert [name for name, _ in watcher.get_publisher_names_and_types_by_node("pm5dof_param", "/")] == [
                "/parameter_events"]  # every rclpy node's
            assert not [name for name, _ in watcher.get_service_names_and_types_by_node("pm5dof_param", "/")
                        if "parameter" in name]
        finally:
            graph.close()
        assert rclpy.ok()
    finally:
        if started:
            rclpy.shutdown()


@pytest.mark.ros
def test_listing_a_run_none_of_whose_nodes_answers_fails_saying_why(tmp_path):
    """``list`` leaves out a node that does not answer and lists the others; where none answers (a run folder whose
    ROS domain has no node), it fails, exit 1, with the reason of the last."""
    code, out, err = command(run_folder(tmp_path, int(free_domain())), "list", timeout=0.5)
    assert (code, out) == (1, "")
    assert err.startswith("Node not found: /cell/") and "no parameter service within 0.5 s" in err


@pytest.mark.ros
def test_the_daemon_answers_as_the_command_and_refuses_a_bad_request(stand_in_run):
    """The daemon's answer to a request is what the command prints and its exit code; a request that is not the
    command's arguments is refused with exit 2, the daemon going on."""
    from pm5dof_bringup.param_daemon import answer

    folder, _ = stand_in_run
    graph = param.GraphParameters(param.run_address(folder), 20.0)
    try:
        request = json.dumps({"argv": ["get", "controller", "controller"]}).encode()
        assert answer(request, graph) == {"stdout": "String value is: pd\n", "stderr": "", "code": 0}
        refused = answer(json.dumps({"argv": ["get", "controller", "gain"]}).encode(), graph)
        assert refused["code"] == 1 and refused["stdout"] == "" and "has no parameter 'gain'" in refused["stderr"]
        refused = answer(json.dumps({"argv": ["sett", "controller"]}).encode(), graph)  # argparse's, its reason
        assert refused["code"] == 2 and "invalid choice: 'sett'" in refused["stderr"]
        for request in (b'{"args": []}', b"not json", b"[]", b'"argv"', b'{"argv": 5}', b'{"argv": null}',
                        b'{"argv": ["get", 2]}', b"\xff"):
            bad = answer(request, graph)
            assert bad["code"] == 2 and bad["stdout"] == "", request
            assert bad["stderr"].startswith("pm5dof-param daemon: a bad request (") and bad["stderr"].endswith(")\n")
        from pm5dof_bringup.catalogue import catalogue_text

        assert answer(json.dumps({"argv": ["laws"]}).encode(), graph) == {"stdout": catalogue_text() + "\n",
                                                                         "stderr": "", "code": 0}
        assert answer(json.dumps({"argv": ["set", "controller", "kp", "3"]}).encode(), graph) == {
            "stdout": "Set parameter successful\n", "stderr": "", "code": 0}
    finally:
        graph.close()


@pytest.mark.ros
def test_the_daemon_serves_its_run_on_a_socket_of_the_owners_alone_and_goes_when_told(stand_in_run):
    """``serve`` in this process (its signal handlers are the main thread's): the socket is created mode 0600 in the
    run's folder; a client's request is answered as the command answers it, a client that goes away mid-request
    stops nothing, the next is answered; SIGTERM ends it, exit 0, the socket removed; its log lines say each."""
    import contextlib
    import io
    import signal
    import socket
    import stat
    import time

    from pm5dof_bringup.param_daemon import serve

    folder, _ = stand_in_run
    path = param.socket_path(folder)
    answers = {}

    def client():
        deadline = time.monotonic() + 60
        while not path.exists():
            if time.monotonic() > deadline:
                return
            time.sleep(0.05)
        answers["mode"] = stat.S_IMODE(os.stat(path).st_mode)
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as gone:  # a client that goes away mid-request
            gone.connect(str(path))
            gone.sendall(b'{"argv": ["get", "cont')
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as bad:  # not a request: answered, the daemon goes on
            bad.connect(str(path))
            bad.sendall(b"[]\n")
            answers["bad"] = json.loads(param.read_line(bad))
        answers["get"] = param.ask(folder, ["get", "controller", "kp"], 20.0)
        answers["missing"] = param.ask(folder, ["get", "controller", "gain"], 20.0)
        os.kill(os.getpid(), signal.SIGTERM)

    handlers = {number: signal.getsignal(number) for number in (signal.SIGTERM, signal.SIGINT)}
    asking = threading.Thread(target=client, daemon=True)
    log = io.StringIO()
    try:
        asking.start()
        with contextlib.redirect_stdout(log):
            code = serve(folder, timeout=20.0)
    finally:
        for number, handler in handlers.items():
            signal.signal(number, handler)
        asking.join(timeout=30)
    assert code == 0 and not path.exists()
    assert answers["mode"] == 0o600
    assert answers["get"] == {"stdout": "Double value is: 20000.0\n", "stderr": "", "code": 0}
    assert answers["missing"]["code"] == 1 and "has no parameter 'gain'" in answers["missing"]["stderr"]
    lines = log.getvalue().splitlines()
    assert lines[0] == f"pm5dof-param daemon: listening on {path} (ROS domain {param.run_address(folder)['domain']})"
    assert lines[1].startswith("pm5dof-param daemon: a client went away (")
    assert answers["bad"]["code"] == 2 and answers["bad"]["stderr"].startswith("pm5dof-param daemon: a bad request")
    assert lines[2:] == ["pm5dof-param daemon: a bad request -> exit 2",
                         "pm5dof-param daemon: get controller kp -> exit 0",
                         "pm5dof-param daemon: get controller gain -> exit 1"]


@pytest.mark.ros
def test_the_daemon_as_its_launcher_starts_it_logs_each_line_as_it_goes_and_ends_on_sigterm(tmp_path):
    """``python -m pm5dof_bringup.param_daemon RUN_FOLDER`` with its output to a log file, as the launcher starts
    it: each line is in the log as it happens (a run's log is read while it runs), a client that goes away is
    said, the command's requests are answered after a while idle, a stale socket left by an earlier daemon is
    replaced, and SIGTERM ends it, exit 0, its socket gone (removed by it, or before it)."""
    import signal
    import socket
    import subprocess
    import sys
    import time

    with stand_ins(tmp_path) as (folder, _):
        stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        stale.bind(str(param.socket_path(folder)))  # bound and closed: its file stays
        stale.close()
        log = tmp_path / "param_daemon.log"
        with open(log, "w") as out:
            buffered = {name: value for name, value in os.environ.items() if name != "PYTHONUNBUFFERED"}
            daemon = subprocess.Popen([sys.executable, "-m", "pm5dof_bringup.param_daemon", str(folder)], stdout=out,
                                      stderr=subprocess.STDOUT, env=buffered)  # a file: Python's block buffering
        try:
            deadline = time.monotonic() + 60
            while "listening on" not in log.read_text():
                assert daemon.poll() is None and time.monotonic() < deadline, log.read_text()
                time.sleep(0.1)
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as gone:  # a client that goes away mid-request
                gone.connect(str(param.socket_path(folder)))
                gone.sendall(b'{"argv": ["get"')
            while "a client went away" not in log.read_text():
                assert time.monotonic() < deadline, log.read_text()
                time.sleep(0.05)
            time.sleep(1.0)  # idle: the daemon waits for its clients as long as the run lasts
            assert param.ask(folder, ["get", "fk", "method"], 20.0) == {"stdout": "String value is: dnn\n",
                                                                         "stderr": "", "code": 0}
            while log.read_text().splitlines()[-1] != "pm5dof-param daemon: get fk method -> exit 0":  # logged after
                assert time.monotonic() < deadline, log.read_text()
                time.sleep(0.05)
            param.socket_path(folder).unlink()  # the run's folder tidied under it: it still ends cleanly
            daemon.send_signal(signal.SIGTERM)
            assert daemon.wait(timeout=30) == 0, log.read_text()
        finally:
            if daemon.poll() is None:
                daemon.kill()
        assert not param.socket_path(folder).exists()
