"""Bad input, faults and limits: each refused or survived with a clear message and nothing lost."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from graph_helpers import child, finish, free_domain, node_command, progress_lines, start
from pm5dof_bag.reader import read_run
from pm5dof_graph import codec, status, topics
from pm5dof_plant import Mechanism

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]


def run_node(node, *parameters, timeout=60, files=()):
    environment = {**os.environ, "ROS_DOMAIN_ID": free_domain()}
    return subprocess.run(node_command(node, *parameters, files=files), capture_output=True,
                          text=True, env=environment, timeout=timeout)


# ----------------------------------------------------------------------------- parameters and config
@pytest.mark.parametrize("node, parameter, message", [
    ("plant", "mode:=fast", "parameter 'mode' = 'fast' is not one of lockstep, realtime"),
    ("plant", "duration:=-1.0", "parameter 'duration'"),
    ("plant", "duration:=abc", "parameter 'duration'"),
    ("fk", "method:=magic", "parameter 'method' = 'magic': unknown forward-kinematics estimator "
                                         "'magic'; the registered ones are: dnn, hybrid, newton"),
    ("controller", "controller:=lqr",
     "parameter 'controller' = 'lqr': unknown control law 'lqr'; the registered ones are: computed_torque, "
     "feedforward, pd"),
    ("trajectory", "signal.omega:=1000.0", "trajectory refused: .* beyond the force limit"),
    ("plant", "disturbance.seed:=-3", "parameter 'disturbance.seed'"),
    ("plant", "friction.coulomb:=30", "parameter 'friction.coulomb'"),  # an integer for a double
])
def test_wrong_parameter_at_start_stops_the_node_naming_it(node, parameter, message, tmp_path):
    """The value given to that node in a params file of its own (as a user's --params-file would, applied last)."""
    import yaml

    name, value = parameter.split(":=")
    override = tmp_path / "override.yaml"
    override.write_text(yaml.safe_dump({f"/**/{node}": {"ros__parameters": {name: yaml.safe_load(value)}}}))
    result = run_node(node, files=[override])
    assert result.returncode == 2, result.stdout + result.stderr
    import re
    assert re.search(message, result.stderr), result.stderr


def test_a_bad_value_in_a_params_file_given_to_a_node_stops_it_naming_the_parameter(tmp_path):
    """A node started by hand with a bad file (not through the launcher, which checks the files first): rclpy
    refuses the value by the descriptor the parameter's declaration gives, and the node says which and why."""
    bad = tmp_path / "mechanism.yaml"
    bad.write_text((ROOT / "config" / "mechanism.yaml").read_text().replace("m1: 34.443", "m1: -34.443"))
    result = run_node("plant", files=[bad])
    assert result.returncode == 2
    assert "plant: parameter 'mechanism.m1'" in result.stderr and "allowed: > 0" in result.stderr


# ----------------------------------------------------------------------------- a plant driven by the test
class FakeController:
    """The test process as the graph's controller: answers the plant's samples with commands of its choosing.
    Its node is named ``controller`` so that the plant, told to wait for it, also waits until it sees the fake's
    command publisher and leg_state subscription (the plant's own start gate): announced readiness alone let the
    plant publish sample 0 before its leg_state writer had matched the fake's reader, and the sample was lost."""

    def __init__(self, domain: str, answer):
        import rclpy
        from rclpy.experimental import EventsExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(domain))
        self.node = rclpy.create_node("controller", namespace=topics.DEFAULT_NAMESPACE, context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.answer = answer
        self.inputs, self.diagnostics = [], []
        topic = topics.TOPICS
        self.publisher = self.node.create_publisher(topics.message_class(topic["command"][1]), topic["command"][0],
                                                    topics.stream_qos())
        self.node.create_subscription(topics.message_class(topic["leg_state"][1]), topic["leg_state"][0],
                                      self.on_leg_state, topics.stream_qos(), raw=True)
        self.node.create_subscription(topics.message_class(topic["plant_input"][1]), topic["plant_input"][0],
                                      lambda d: self.inputs.append(codec.decode(topic["plant_input"][1], d)),
                                      topics.stream_qos(), raw=True)
        self.node.create_subscription(topics.message_class(topic["diagnostics"][1]), topic["diagnostics"][0],
                                      lambda d: self.diagnostics.append(codec.decode(topic["diagnostics"][1], d)),
                                      topics.latched_qos(), raw=True)
        from std_msgs.msg import String
        self.ready = self.node.create_publisher(String, topics.READY[0], topics.latched_qos())
        self.announced = False
        self.String = String

    def on_leg_state(self, data: bytes) -> None:
        message = codec.decode(topics.type_name("leg_state"), data)
        answer = self.answer(message["sample"], message)  # None, a force, or [(sample, force), ...]
        if answer is None:
            return
        for sample, force in answer if isinstance(answer, list) else [(message["sample"], answer)]:
            self.publisher.publish(codec.encode(topics.type_name("command"), dict(
                header=message["header"], sample=sample, force=force, controller="test")))

    def spin_until(self, process: subprocess.Popen, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while process.poll() is None and time.monotonic() < deadline:
            if not self.announced and self.node.count_subscribers(topics.resolve("command")) >= 1:
                self.ready.publish(self.String(data="controller"))
                self.announced = True
            self.executor.spin_once(timeout_sec=0.05)
        for _ in range(20):  # the last latched diagnostics
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        import rclpy

        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def drive_plant(answer, *parameters, duration=0.05):
    domain = free_domain()
    plant = subprocess.Popen(node_command("plant", f"duration:={duration}", "wait_for:=controller",
                                          *parameters),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env={**os.environ, "ROS_DOMAIN_ID": domain})
    fake = FakeController(domain, answer)
    try:
        fake.spin_until(plant)
        out, err = finish(plant, 30)
    finally:
        if plant.poll() is None:
            plant.kill()
        fake.close()
    return plant.returncode, out, err, fake


def test_non_finite_or_absurd_commands_are_refused_and_a_safe_one_held():
    holding = Mechanism.from_config().holding_forces([0.0, 0.1, -0.55, 0.0, 0.0])
    bad = {5: np.full(5, np.nan), 6: np.array([0, 0, np.inf, 0, 0]), 9: np.full(5, 1e7)}
    code, out, err, fake = drive_plant(lambda k, _: bad.get(k, holding), duration=0.02)
    assert code == 0, out + err
    inputs = {m["sample"]: m for m in fake.inputs}
    assert len(inputs) == 20
    for k in range(20):
        assert inputs[k]["command_rejected"] == (k in bad)
        assert np.all(np.isfinite(inputs[k]["force"]))
        if k in bad:
            assert np.array_equal(inputs[k]["force"], inputs[k - 1]["force"])  # the last accepted command held
    final = fake.diagnostics[-1]
    assert final["status"] == status.FINISHED and final["rejected_commands"] == 3
    assert "refused 3" in out and "refused command" in err


def test_a_leg_at_its_end_stop_stops_the_run_with_the_reason():
    code, out, err, fake = drive_plant(lambda k, _: np.full(5, 15000.0), duration=2.0)
    assert code == 3
    assert "end stop at t = " in err and "exceeds the screw length l_total = 1.5 m" in err
    assert fake.diagnostics[-1]["status"] == status.STOPPED and fake.diagnostics[-1]["reason"].startswith("end stop")


def test_a_silent_controller_times_out_naming_the_topic():
    holding = Mechanism.from_config().holding_forces([0.0, 0.1, -0.55, 0.0, 0.0])
    code, out, err, fake = drive_plant(lambda k, _: holding if k < 10 else None, "command_timeout:=1.0", duration=1.0)
    assert code == 3
    assert "timeout: no /pm5dof/command for sample 10 (t = 0.010 s) within command_timeout = 1 s" in err
    assert fake.diagnostics[-1]["status"] == status.STOPPED and fake.diagnostics[-1]["reason"].startswith("timeout")


# ----------------------------------------------------------------------------- whole runs
def wait_for_progress(tmp_path: Path, process: subprocess.Popen) -> None:
    progress_lines(tmp_path / "run", process, 1, timeout=60)


def test_a_node_that_dies_stops_the_run_and_leaves_a_bag_marked_incomplete(tmp_path):
    process = start(tmp_path / "run", "--duration", "60", domain=free_domain())
    wait_for_progress(tmp_path, process)
    os.kill(child(process, "fk"), signal.SIGKILL)
    output, _ = finish(process, 90)
    assert process.returncode != 0
    assert "node 'fk' failed (exit -9); stopped the others" in output
    run = read_run(tmp_path / "run" / "bag")
    assert run.custom_data["complete"] == "false" and run.partial
    result = json.loads((tmp_path / "run" / "summary.json").read_text())  # summarised all the same
    assert result["ended"]["exit_code"] == 1 and "node 'fk' failed" in result["ended"]["launcher"]
    assert result["samples"] == len(run["/pm5dof/truth"]) and "run ended:" in output
    samples = np.sort(run["/pm5dof/truth"].fields["sample"])
    assert len(samples) > 500 and np.array_equal(samples, np.arange(len(samples)))


def test_a_node_hung_in_its_teardown_after_its_exit_line_is_killed_and_counted_with_its_code(tmp_path, monkeypatch):
    """Seen in CI: the fk node printed 'fk: exit 0' (its work done and published, the bag complete) and then spun
    in Fast DDS's destroy_participant, and the launcher waited for it forever. A node that has printed its exit
    line gets TEARDOWN_GRACE to exit, then is killed and counted with the code it printed; a node still at work
    (no exit line) is left alone; a printed failure stays a failure."""
    from pm5dof_bringup import supervisor as supervision

    monkeypatch.setattr(supervision, "TEARDOWN_GRACE", 0.5)

    def supervisor(directory, nodes):
        (directory / "logs").mkdir(parents=True)
        result = supervision.Supervisor(directory, dict(os.environ), quiet=True)
        for name, script in nodes.items():
            result.start(name, [sys.executable, "-c", script])
        return result

    hang = "import time; print({line!r}, flush=True); time.sleep(120)"
    done = supervisor(tmp_path / "done", {"fk": hang.format(line="fk: exit 0, cpu 1.57 s"),
                                         "recorder": "print('recorder: exit 0, cpu 0.10 s')"})
    assert done.watch() == (0, "finished")
    assert done.processes["fk"].returncode == -signal.SIGKILL and done.assumed == {"fk": 0}
    working = supervisor(tmp_path / "working", {"plant": hang.format(line="progress 12 %")})
    try:
        time.sleep(1.5)
        assert working.exit_codes() == {"plant": None} and working.processes["plant"].poll() is None
    finally:
        working.stop_all(grace=1.0)
    failed = supervisor(tmp_path / "failed", {"plant": hang.format(line="plant: exit 3, cpu 0.20 s"),
                                             "recorder": "import time; time.sleep(120)"})
    code, message = failed.watch()
    assert code == 1 and "node 'plant' failed (exit 3)" in message
    assert failed.processes["recorder"].poll() is not None  # the others were stopped


def test_a_recorder_killed_with_sigkill_leaves_a_recoverable_bag(tmp_path):
    process = start(tmp_path / "run", "--duration", "60", domain=free_domain())
    wait_for_progress(tmp_path, process)
    time.sleep(3.0)  # a few 768 KiB chunks written (about 1.2 s of the run each)
    os.kill(child(process, "recorder"), signal.SIGKILL)
    output, _ = finish(process, 90)
    assert process.returncode != 0 and "node 'recorder' failed (exit -9)" in output
    bag = tmp_path / "run" / "bag"
    damaged = read_run(bag)  # no summary, maybe a torn last chunk: read what is there
    assert damaged.partial and len(damaged["/pm5dof/truth"]) > 500
    recovered_folder = tmp_path / "recovered"
    result = subprocess.run([sys.executable, "-m", "pm5dof_bag.recover", str(bag), str(recovered_folder)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    recovered = read_run(recovered_folder)
    for topic, data in damaged.topics.items():
        assert len(recovered[topic]) == len(data)
    from rosbags.rosbag2 import Reader

    with Reader(recovered_folder) as reader:
        assert reader.message_count == sum(len(d) for d in recovered.topics.values())


def test_two_runs_at_once_do_not_hear_each_other(tmp_path):
    environment = {key: value for key, value in os.environ.items() if key != "ROS_DOMAIN_ID"}
    commands = [[sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(tmp_path / name),
                 "--duration", "1", "--controller", controller]
                for name, controller in (("a", "pd"), ("b", "computed_torque"))]
    processes = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=environment)
                 for c in commands]
    outputs = [finish(p, 240)[0] for p in processes]
    for process, output in zip(processes, outputs, strict=True):
        assert process.returncode == 0, output
    for name, controller in (("a", "pd"), ("b", "computed_torque")):
        run = read_run(tmp_path / name / "bag")
        assert len(run["/pm5dof/command"]) == 1000 and len(run["/pm5dof/truth"]) == 1000
        assert set(run["/pm5dof/command"].fields["controller"]) == {controller}
    domains = {read_run(tmp_path / n / "bag").custom_data["ros_domain_id"] for n in ("a", "b")}
    assert len(domains) == 2


def test_reserved_domains_exclude_each_other_across_processes():
    """The test helpers reserve domains as the launcher does (domain_coordinator): two reservations never share an
    id, and a domain held here is refused to another process (its port is bound), so concurrent test sessions and
    runs stay apart; released, it is free again."""
    from pm5dof_graph.domains import reserve_domain

    first, held = reserve_domain(use_environment=False)
    second, other = reserve_domain(use_environment=False)
    probe = ("import socket, sys; s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)\n"
             "try:\n    s.bind(('', 32768 + int(sys.argv[1]))); print('free')\n"
             "except OSError:\n    print('held')")
    try:
        assert first != second
        answer = subprocess.run([sys.executable, "-c", probe, str(first)], capture_output=True, text=True, timeout=60)
        assert answer.stdout.strip() == "held"
    finally:
        held.close()
        other.close()
    answer = subprocess.run([sys.executable, "-c", probe, str(first)], capture_output=True, text=True, timeout=60)
    assert answer.stdout.strip() == "free"
    # the environment's id is taken as it is only when asked to
    environment = {**os.environ, "ROS_DOMAIN_ID": "150"}  # outside the reserved range
    code = ("from pm5dof_graph.domains import DOMAIN_RANGE, reserve_domain; print(reserve_domain()[0], "
            "reserve_domain(use_environment=False)[0] in DOMAIN_RANGE)")
    answer = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environment, timeout=60)
    assert answer.stdout.split() == ["150", "True"], answer.stderr


def test_the_reserved_domains_ports_stay_below_the_ephemeral_range():
    """DDS's ports for a domain (RTPS: 7400 + 250 id, unicast user traffic at + 11 + 2 per participant) must lie
    below the range the kernel hands outbound sockets, or any socket on the machine can hold one and a run's
    nodes never discover each other (seen with domain 199). Twenty participants: a run's five nodes and a test's
    own, with room to spare."""
    from pm5dof_graph.domains import DOMAIN_RANGE

    low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    highest = 7400 + 250 * max(DOMAIN_RANGE) + 11 + 2 * 20
    assert highest < min(low, 32768), f"domain {max(DOMAIN_RANGE)} reaches port {highest}"
    assert 0 not in DOMAIN_RANGE and len(DOMAIN_RANGE) >= 100  # not everyone's default; room for many runs


def test_a_test_that_times_out_stops_its_launcher_by_sigterm_and_kills_only_after_the_grace(tmp_path):
    """The graph tests' helper: a launcher still running at its timeout gets SIGTERM (it stops its nodes, which
    live in sessions of their own), is killed only if it ignores it, and the timeout is raised with its output."""
    polite = ("import signal, sys, time, pathlib\n"
              "def stop(*_):\n"
              "    pathlib.Path(sys.argv[1]).write_text('stopped')\n"
              "    print('stopping nodes', flush=True); sys.exit(0)\n"
              "signal.signal(signal.SIGTERM, stop)\n"
              "print('running', flush=True)\n"
              "time.sleep(60)\n")
    marker = tmp_path / "stopped"
    process = subprocess.Popen([sys.executable, "-c", polite, str(marker)], stdout=subprocess.PIPE, text=True)
    with pytest.raises(subprocess.TimeoutExpired) as info:
        finish(process, 2.0, grace=20.0)
    assert process.returncode == 0 and marker.read_text() == "stopped"
    assert info.value.output == "running\nstopping nodes\n"
    stubborn = ("import signal, time\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
                "print('running', flush=True)\ntime.sleep(60)\n")
    process = subprocess.Popen([sys.executable, "-c", stubborn], stdout=subprocess.PIPE, text=True)
    with pytest.raises(subprocess.TimeoutExpired) as info:
        finish(process, 2.0, grace=1.0)
    assert process.returncode == -signal.SIGKILL and info.value.output == "running\n"


def test_the_realtime_plant_counts_late_and_missing_commands_exactly():
    """A stand-in controller answers chosen samples after their tick (late) and skips others, at 20 Hz so that the
    other answers are surely in time: the plant counts exactly those, holds the newest command over a missed
    deadline, and applies a late command at the next tick when nothing newer came. A late sample is answered when
    the next sample's state arrives, which the plant publishes only once the late sample's tick has passed: late by
    construction, not by a sleep that a loaded machine can stretch past the next tick as well."""
    holding = Mechanism.from_config().holding_forces([0.0, 0.1, -0.55, 0.0, 0.0])
    late, skipped = {10, 30}, {11, 20, 31}
    samples = 40

    def answer(k, _message):
        command = holding + 0.001 * k  # each sample's command told apart by its force
        earlier = [(k - 1, holding + 0.001 * (k - 1))] if k - 1 in late else []
        if k in late:
            return None  # answered with the next sample's state: after this sample's tick
        return earlier + ([] if k in skipped else [(k, command)])

    code, out, err, fake = drive_plant(answer, "mode:=realtime", "integrator.sample_period:=0.05",
                                       duration=samples * 0.05)
    assert code == 0, out + err
    final = fake.diagnostics[-1]
    assert final["status"] == status.FINISHED and final["mode"] == "realtime"
    assert (final["late_commands"], final["missing_commands"]) == (len(late), len(late) + len(skipped)), final
    applied = {m["sample"]: m["force"] for m in fake.inputs}
    assert sorted(applied) == list(range(samples))
    for k in range(1, samples):
        source = k - 1 if k in late | skipped else k  # a missed deadline holds the newest command
        assert np.allclose(applied[k], holding + 0.001 * source, rtol=0, atol=1e-12), (k, applied[k] - holding)
    assert np.allclose(applied[11], holding + 0.001 * 10)  # the late command of sample 10, at the next tick


# A realtime run at normal priority on a loaded machine may miss every deadline: the plant then holds the last
# command (or none), the loop runs open, and seen in CI, a 0.3 s run fell to an end stop at 0.258 s. The tests of
# its scheduling run 0.1 s, where the open fall stays centimetres from any stop (measured under load: 0.84 m legs,
# limit 1.5 m).
NORMAL_PRIORITY_RUN = 0.1


def test_a_realtime_run_puts_its_loop_at_sched_fifo_and_says_so(tmp_path):
    """The loop's three processes run at SCHED_FIFO 50 once the run has started (read from the kernel at its first
    sample; their imports and start-up wait at normal priority), the recorder and the trajectory at normal
    priority; the plant says how it is scheduled, run.json and the bag record it. ``--rt-priority 0`` and lockstep
    runs stay at normal scheduling."""
    patient = tmp_path / "patient.yaml"  # a loaded machine misses deadlines; this test is about the scheduling
    patient.write_text("/**/plant:\n  ros__parameters: {max_missed_share: 1.0, max_lag: 30.0}\n")
    process = start(tmp_path / "rt", "--mode", "realtime", "--controller", "pd", "--duration", "3",
                    "--params-file", str(patient), domain=free_domain())
    try:
        log = tmp_path / "rt" / "logs" / "plant.log"
        deadline = time.monotonic() + 90  # from the first sample on (a loaded machine's realtime run may end early)
        while "plant: sample 0" not in (log.read_text() if log.exists() else ""):
            assert time.monotonic() < deadline and process.poll() is None, "the run did not start"
            time.sleep(0.01)
        policies = {name: os.sched_getscheduler(child(process, name))
                    for name in ("plant", "fk", "controller", "recorder", "trajectory")}
        priority = os.sched_getparam(child(process, "plant")).sched_priority
    finally:
        finish(process, 120)
    assert policies == {"plant": os.SCHED_FIFO, "fk": os.SCHED_FIFO, "controller": os.SCHED_FIFO,
                        "recorder": os.SCHED_OTHER, "trajectory": os.SCHED_OTHER} and priority == 50
    assert "plant: realtime, scheduling SCHED_FIFO 50\n" in (tmp_path / "rt" / "logs" / "plant.log").read_text()
    info = json.loads((tmp_path / "rt" / "run.json").read_text())
    assert info["scheduling"] == "SCHED_FIFO 50 (plant, fk, controller)"
    from pm5dof_bag.reader import read_run

    assert read_run(tmp_path / "rt" / "bag").custom_data["scheduling"] == info["scheduling"]
    for arguments, expected in ((["--mode", "realtime", "--rt-priority", "0", "--params-file", str(patient)],
                                 "realtime"), ([], "lockstep")):
        out = tmp_path / expected
        code = subprocess.run([sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out),
                               "--controller", "pd", "--duration", str(NORMAL_PRIORITY_RUN), *arguments],
                              capture_output=True,
                              text=True, timeout=120, env={**os.environ, "ROS_DOMAIN_ID": free_domain()}).returncode
        assert code == 0 and json.loads((out / "run.json").read_text())["scheduling"] == "normal"
        assert f"plant: {expected}, scheduling normal (nice 0)\n" in (out / "logs" / "plant.log").read_text()
    refused = subprocess.run([sys.executable, "-m", "pm5dof_bringup.launch", "--rt-priority", "150"],
                             capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and "argument --rt-priority: must be <= 99, got 150" in refused.stderr


@pytest.mark.skipif(shutil.which("capsh") is None, reason="needs capsh (libcap) to drop CAP_SYS_NICE")
def test_realtime_scheduling_the_system_refuses_is_said_and_the_run_goes_on_at_normal_priority(tmp_path):
    """Without CAP_SYS_NICE and with no rtprio limit (as a user's account would be; the tests run as root),
    SCHED_FIFO is refused: the launcher warns naming the cause, the run goes on at normal priority, and
    run.json and the plant's line say so."""
    patient = tmp_path / "patient.yaml"
    patient.write_text("/**/plant:\n  ros__parameters: {max_missed_share: 1.0, max_lag: 30.0}\n")
    out = tmp_path / "run"
    command = (f"ulimit -r 0; exec {sys.executable} -m pm5dof_bringup.launch --quiet --out {out} --mode realtime "
               f"--controller pd --duration {NORMAL_PRIORITY_RUN} --params-file {patient}")
    process = subprocess.run(["capsh", "--drop=cap_sys_nice", "--", "-c", command], capture_output=True, text=True,
                             timeout=120, env={**os.environ, "ROS_DOMAIN_ID": free_domain()})
    assert process.returncode == 0, process.stderr
    assert ("warning: realtime scheduling refused here: Operation not permitted (needs root or CAP_SYS_NICE, or "
            "an rtprio limit: ulimit -r); the loop runs at normal priority") in process.stderr
    assert json.loads((out / "run.json").read_text())["scheduling"].startswith(
        "normal (SCHED_FIFO refused here: Operation not permitted")
    assert "plant: realtime, scheduling normal (nice 0)\n" in (out / "logs" / "plant.log").read_text()
