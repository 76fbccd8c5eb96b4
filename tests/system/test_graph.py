"""The node graph as real processes over DDS: counts, stamps, determinism, controller switching, ordering."""
from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from graph_helpers import finish, free_domain, launch, param_command, progress_lines, start
from pm5dof_bag.reader import read_run
from pm5dof_loop.graph import GRAPH
from pm5dof_loop.simulation import simulate_scenario

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]
DURATION = 1.0
SAMPLES = 1000
PER_SAMPLE = ("/pm5dof/reference", "/pm5dof/leg_state", "/pm5dof/estimate", "/pm5dof/truth", "/pm5dof/command",
              "/pm5dof/plant_input", "/clock")


def ordered_raw(run, topic):
    """The recorded bytes of a topic in stamp order."""
    return [run[topic].raw[i] for i in np.argsort(run[topic].stamps, kind="stable")]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One 1 s lockstep run of case 2 per controller, and a second computed-torque run for determinism, with the
    nodes' probes on (benchmarks/loop_cost.py's timings: they must not change a message)."""
    results = {}
    for name in ("pd", "feedforward", "computed_torque", "computed_torque_again"):
        controller = name.replace("_again", "")
        out = tmp_path_factory.mktemp(name) / "run"
        probed = {"PM5DOF_PROBE": str(out.parent / "probe")} if name.endswith("_again") else {}
        process = launch(out, "--controller", controller, "--case", "2", "--duration", str(DURATION), "--seed", "7",
                         env=probed)
        assert process.returncode == 0, f"{name}: exit {process.returncode}\n{process.stdout}\n{process.stderr}"
        results[name] = (read_run(out / "bag", keep_raw=True), process)
    return results


@pytest.mark.parametrize("controller", ["pd", "feedforward", "computed_torque"])
def test_exact_message_counts_and_stamps(runs, controller):
    run, process = runs[controller]
    assert not run.partial, run.problems
    assert run.custom_data["complete"] == "true" and run.custom_data["status"] == "finished"
    expected_stamps = np.arange(SAMPLES, dtype=np.int64) * 1_000_000
    for topic in PER_SAMPLE:
        data = run[topic]
        assert len(data) == SAMPLES, f"{topic}: {len(data)} messages"
        assert np.array_equal(np.sort(data.stamps), expected_stamps), f"{topic}: stamps not 0, 1, 2, ... ms"
        if "sample" in data.fields:
            assert np.array_equal(np.sort(data.fields["sample"]), np.arange(SAMPLES))
    assert set(run["/pm5dof/command"].fields["controller"]) == {controller}
    assert "tracking error" in process.stdout and "real-time factor" in process.stdout


def test_the_probes_time_every_sample_once_and_each_hop_after_its_publish(runs):
    """The probed run's timings (pm5dof_graph.probe): each part of the loop once per sample, the recorder's writes
    once per recorded message, and every hop's reader starting on sample k after its writer began publishing it;
    the run's start-up (summary.json) is measured, within the launcher's own wall time."""
    from pm5dof_graph import probe

    _, process = runs["computed_torque_again"]
    out = Path(process.args[process.args.index("--out") + 1])
    nodes = probe.load(out.parent / "probe")
    _, unprobed = runs["computed_torque"]  # off unless PM5DOF_PROBE is set: nothing written
    assert not (Path(unprobed.args[unprobed.args.index("--out") + 1]).parent / "probe").exists()
    assert set(nodes) == {"plant", "fk", "controller", "trajectory", "recorder", "scene"}
    every = np.arange(SAMPLES)
    for node, part in (("plant", "decode command"), ("plant", "compute physics"), ("plant", "publish leg_state"),
                       ("plant", "publish truth"), ("plant", "publish plant_input"), ("fk", "decode leg_state"),
                       ("fk", "compute estimate"), ("fk", "publish estimate"), ("controller", "compute law"),
                       ("controller", "publish command"), ("trajectory", "publish reference")):
        assert np.array_equal(np.sort(nodes[node][part][:, 0]), every), (node, part)
    for name in ("leg_state", "estimate", "command", "truth", "plant_input", "reference", "clock"):
        assert len(nodes["recorder"][f"write {name}"]) == SAMPLES, name
    start = {(node, part): dict(zip(rows[:, 0], rows[:, 1], strict=True))
             for node, parts in nodes.items() for part, rows in parts.items() if not part.endswith("_cpu_ns")}
    for (writer, reader), topic in {("plant", "fk"): "leg_state", ("plant", "controller"): "leg_state",
                                    ("fk", "controller"): "estimate", ("controller", "plant"): "command"}.items():
        sent, got = start[(writer, f"publish {topic}")], start[(reader, f"decode {topic}")]
        assert all(got[k] > sent[k] for k in every), (writer, reader)
    for parts in nodes.values():
        assert 0 < parts["loop_cpu_ns"] < parts["process_cpu_ns"]
        assert all((rows[:, 2:] >= 0).all() for key, rows in parts.items() if not key.endswith("_cpu_ns"))
    startup = json.loads((out / "summary.json").read_text())["startup_seconds"]
    wall = float(process.stdout.split("wall time ")[1].split(" s")[0])
    assert 0 < startup < wall


def test_same_seed_gives_the_same_messages_bit_for_bit(runs):
    first, _ = runs["computed_torque"]
    second, _ = runs["computed_torque_again"]
    for topic in PER_SAMPLE:
        assert ordered_raw(first, topic) == ordered_raw(second, topic), \
            f"{topic} differs between two runs with the same seed"


def test_graph_equals_the_plain_python_loop(runs):
    """The five processes compute exactly what pm5dof_loop.simulation computes in one loop."""
    run, _ = runs["computed_torque"]
    reference = simulate_scenario("case2", "computed_torque", DURATION, seed=7)
    truth = run["/pm5dof/truth"]
    order = np.argsort(truth.fields["sample"])
    assert np.array_equal(truth.fields["q"][order], reference.truth)
    command = run["/pm5dof/command"]
    assert np.array_equal(command.fields["force"][np.argsort(command.fields["sample"])], reference.force)
    noise = run["/pm5dof/plant_input"]
    assert np.array_equal(noise.fields["disturbance"][np.argsort(noise.fields["sample"])], reference.disturbance)


def test_default_run_records_the_networks_estimates(runs):
    """The default FK method is the network (issue 22): every estimate of a default run says so, and the summary
    counts them."""
    run, process = runs["computed_torque"]
    assert set(run["/pm5dof/estimate"].fields["source"]) == {"dnn"}
    assert run.custom_data["fk"] == "dnn"
    assert f"fk estimates by method: dnn {SAMPLES}" in process.stdout


def test_legs_outside_the_networks_region_fall_back_to_newton_and_back(tmp_path):
    """A run that starts outside the Table 2 region (x = 0.17 m, the limit 0.15) and is pulled back in by joint PD:
    the estimates of the samples outside come from Newton's method (exact), those inside from the network, and the
    summary and the FK node's log count the fallbacks."""
    outside = tmp_path / "outside.yaml"  # the positioning scenario, started beyond the region in x
    outside.write_text("/**:\n  ros__parameters:\n    scenario:\n      friction: true\n"
                       "      initial_pose: [0.17, 0.0, -0.6, 0.0, 0.0]\n")
    out = tmp_path / "run"
    process = launch(out, "--scenario", "validation_positioning", "--params-file", str(outside), "--controller", "pd",
                     "--duration", "1")
    assert process.returncode == 0, process.stdout + process.stderr
    run = read_run(out / "bag")
    estimate, truth = run["/pm5dof/estimate"], run["/pm5dof/truth"]
    assert np.array_equal(estimate.fields["sample"], truth.fields["sample"])
    x = truth.fields["q"][:, 0]
    sources = estimate.fields["source"]
    outside, inside = x > 0.152, x < 0.148
    assert outside[0] and inside[-1] and 10 < outside.sum() < 900      # out and back
    assert set(sources[outside]) == {"newton"} and set(sources[inside]) == {"dnn"}
    assert np.max(np.abs(estimate.fields["q"][outside] - truth.fields["q"][outside])) < 1e-8
    fallbacks = int(np.sum(sources == "newton"))
    assert f"fk estimates by method: dnn {SAMPLES - fallbacks}, newton {fallbacks}" in process.stdout
    fk_log = (out / "logs" / "fk.log").read_text()
    assert f"fk: {SAMPLES} samples, {fallbacks} answered by the Newton fallback" in fk_log


def test_case2_error_orders_pd_feedforward_computed_torque(runs):
    rms = {}
    for controller in ("pd", "feedforward", "computed_torque"):
        run, _ = runs[controller]
        truth, reference = run["/pm5dof/truth"], run["/pm5dof/reference"]
        error = truth.fields["q"][np.argsort(truth.fields["sample"])] - \
            reference.fields["q"][np.argsort(reference.fields["sample"])]
        rms[controller] = math.sqrt(np.mean(np.sum(error[:, :3] ** 2, axis=1)))
    assert rms["pd"] > rms["feedforward"] > rms["computed_torque"], rms


SWITCHES = ("--controller", "pd", "--switch", "0.25:computed_torque", "--switch", "0.6:feedforward")


@pytest.fixture(scope="module")
def switched(tmp_path_factory):
    """Two 1 s runs with the same seed and the same scheduled switches, FK by Newton (whose warm start carries
    from sample to sample, so the plain loop must estimate every sample as the FK node does)."""
    runs = []
    for name in ("first", "second"):
        out = tmp_path_factory.mktemp(f"switched_{name}") / "run"
        process = launch(out, *SWITCHES, "--duration", str(DURATION), "--seed", "7", "--fk", "newton")
        assert process.returncode == 0, f"{name}: exit {process.returncode}\n{process.stdout}\n{process.stderr}"
        runs.append((read_run(out / "bag", keep_raw=True), process, out))
    return runs


def test_scheduled_switches_land_on_exactly_their_samples(switched):
    run, process, out = switched[0]
    command = run["/pm5dof/command"]
    order = np.argsort(command.fields["sample"])
    assert np.array_equal(command.fields["sample"][order], np.arange(SAMPLES))
    laws = command.fields["controller"][order]
    assert set(laws[:250]) == {"pd"} and set(laws[250:600]) == {"computed_torque"} and set(laws[600:]) == {
        "feedforward"}
    assert "controller(s): pd, computed_torque from sample 250, feedforward from sample 600" in process.stdout
    info = json.loads((out / "run.json").read_text())
    assert info["controller"] == "pd" and info["switches"] == "0.25 s: computed_torque, 0.6 s: feedforward"
    log = (out / "logs" / "controller.log").read_text()
    assert "controller switched to computed_torque from sample 250" in log
    assert "controller switched to feedforward from sample 600" in log


def test_runs_with_the_same_switches_are_bit_identical_and_equal_the_plain_loop(switched):
    (first, _, _), (second, _, _) = switched
    for topic in PER_SAMPLE:
        assert ordered_raw(first, topic) == ordered_raw(second, topic), f"{topic} differs between the two runs"
    reference = simulate_scenario("case2", "pd", DURATION, seed=7, fk_method="newton",
                                  switches=[(0.25, "computed_torque"), (0.6, "feedforward")])
    truth = first["/pm5dof/truth"]
    assert np.array_equal(truth.fields["q"][np.argsort(truth.fields["sample"])], reference.truth)
    command = first["/pm5dof/command"]
    assert np.array_equal(command.fields["force"][np.argsort(command.fields["sample"])], reference.force)


@pytest.mark.parametrize("switch, message", [
    ("12:pd", "--switch at 12 s: after the run's end (10 s)"),
    ("5:lqr", "unknown control law 'lqr'; the registered ones are: computed_torque, feedforward, pd"),
    ("five:pd", "write TIME:LAW with TIME in seconds >= 0"),
    ("-1:pd", "switch '-1:pd': write TIME:LAW with TIME in seconds >= 0"),  # not argparse's "expected one argument"
])
def test_a_wrong_switch_is_refused_before_start(tmp_path, switch, message):
    process = launch(tmp_path / "run", "--switch", switch, "--duration", "10", timeout=60)
    assert process.returncode == 2 and message in process.stderr, process.stderr
    assert not (tmp_path / "run").exists()


def test_live_switch_with_pm5dof_param(tmp_path):
    """pd -> feedforward mid-run through scripts/pm5dof-param, addressing the run by its folder: the new law acts
    from one sample on; the gain kp set live acts from the sample the log names, every command after it that of
    the new gain; an unknown law and a read-only parameter are refused with the node's reason and exit 1; a
    parameter that does not exist says so; once the run has ended the command says it is not running."""
    out = tmp_path / "run"
    process = start(out, "--controller", "pd", "--duration", "60", domain=free_domain())
    try:
        progress_lines(out, process, 1)  # the run is going: the switch cannot land before sample 0
        deadline = time.monotonic() + 60
        while not (out / "param.sock").exists():  # the run's parameter daemon, started at sample 0
            assert time.monotonic() < deadline and process.poll() is None, "no parameter daemon"
            time.sleep(0.1)
        import stat

        assert stat.S_IMODE((out / "param.sock").stat().st_mode) == 0o600  # the owner's alone: it sets the law
        run = ("--run", str(out))
        listed = param_command("list", "controller", *run)
        assert listed.returncode == 0 and listed.stdout.startswith("/pm5dof/controller:\n"), listed
        assert "\n  controller\n" in listed.stdout and "\n  switches\n" in listed.stdout
        got = param_command("get", "controller", "controller", *run)
        assert (got.returncode, got.stdout) == (0, "String value is: pd\n"), got
        refused = param_command("set", "controller", "controller", "lqr", *run)
        assert refused.returncode == 1, refused
        assert "Set parameter failed: parameter 'controller' = 'lqr': unknown control law 'lqr'; the registered " \
               "ones are: computed_torque, feedforward, pd" in refused.stderr
        read_only = param_command("set", "/pm5dof/controller", "friction_compensation", "false", *run)
        assert read_only.returncode == 1 and "read-only parameter: friction_compensation" in read_only.stderr, \
            read_only
        missing = param_command("get", "controller", "gain", *run)
        assert missing.returncode == 1 and "has no parameter 'gain'" in missing.stderr, missing
        unknown = param_command("set", "controller", "gain", "1.0", *run)
        assert unknown.returncode == 1 and ("Set parameter failed: /pm5dof/controller has no parameter 'gain'"
                                            in unknown.stderr), unknown
        gain = param_command("set", "controller", "kp", "15000.0", *run)
        assert (gain.returncode, gain.stdout) == (0, "Set parameter successful\n"), gain
        progress_lines(out, process, progress_lines(out, process, 0) + 2)  # over a simulated second at the new gain
        accepted = param_command("set", "controller", "controller", "feedforward", *run)
        assert (accepted.returncode, accepted.stdout) == (0, "Set parameter successful\n"), accepted
        assert param_command("get", "controller", "controller", *run).stdout == "String value is: feedforward\n"
        # the run's daemon answered all eight (pm5dof_bringup.param_daemon); without it, the same answer
        served = (out / "logs" / "param_daemon.log").read_text()
        assert served.count("\npm5dof-param daemon: ") == 9 and "set controller controller lqr" in served
        assert "get controller gain --run" in served and served.count("-> exit 1") == 4, served
        (out / "param.sock").rename(out / "hidden.sock")
        direct = param_command("get", "controller", "controller", *run)
        (out / "hidden.sock").rename(out / "param.sock")
        assert (direct.returncode, direct.stdout) == (0, "String value is: feedforward\n"), direct.stderr
        assert (out / "logs" / "param_daemon.log").read_text() == served  # not through the daemon
        # a closed pipe ends the command quietly, as any Unix tool (it ended in a BrokenPipeError traceback)
        piped = subprocess.run(["bash", "-c", f"{ROOT / 'scripts' / 'pm5dof-param'} list --run {out} | head -1"],
                               capture_output=True, text=True, timeout=120)
        assert (piped.returncode, piped.stdout, piped.stderr) == (0, "/pm5dof/recorder:\n", ""), piped
        # the switch landed before the plant's next progress line; two lines on, the new law has run for over 1 s
        seen = progress_lines(out, process, 0)
        progress_lines(out, process, seen + 2)
        process.send_signal(signal.SIGINT)  # stop the run as a user does (the bag is closed, marked incomplete)
        output, _ = finish(process, 120)
        assert process.returncode == 130, output
    finally:
        if process.poll() is None:
            process.kill()
    ended = param_command("get", "controller", "controller", *run)
    assert ended.returncode == 1 and f"run {out} is not running" in ended.stderr, ended
    assert not (out / "param.sock").exists()  # the daemon ended with the run
    command = read_run(out / "bag")["/pm5dof/command"]
    order = np.argsort(command.fields["sample"])
    laws = command.fields["controller"][order]
    changes = np.flatnonzero(laws[1:] != laws[:-1])
    assert len(changes) == 1, f"expected one switch, got {len(changes)}"
    switch = changes[0] + 1
    assert set(laws[:switch]) == {"pd"} and set(laws[switch:]) == {"feedforward"}
    assert switch >= 1000 and len(laws) - switch >= 900  # after the first simulated second, and with time to act
    log = (out / "logs" / "controller.log").read_text()
    assert f"controller switched to feedforward from sample {switch}" in log
    gain_from = int(re.search(r"kp = 15000\.0 from sample (\d+)", log).group(1))
    assert 1000 <= gain_from < switch - 900, (gain_from, switch)
    # pd's command (eq. 32) recomputed from the bag's reference and legs: kp 20000 before the set, 15000 after
    from pm5dof_plant import Mechanism

    bag = read_run(out / "bag")
    def by_sample(topic, field):
        data = bag[topic]
        return data.fields[field][np.argsort(data.fields["sample"])]
    q_d, qd_d = by_sample("/pm5dof/reference", "q"), by_sample("/pm5dof/reference", "qd")
    lengths, rates = by_sample("/pm5dof/leg_state", "length"), by_sample("/pm5dof/leg_state", "velocity")
    force = by_sample("/pm5dof/command", "force")
    mechanism = Mechanism.from_config()
    for k in (gain_from - 2, gain_from - 1, gain_from, gain_from + 1, switch - 1):
        desired, desired_rates = mechanism.leg_state(q_d[k], qd_d[k])
        kp = 15000.0 if k >= gain_from else 20000.0
        expected = kp * (desired - lengths[k]) + 400.0 * (desired_rates - rates[k])
        assert np.allclose(force[k], expected, rtol=1e-12, atol=1e-9), (k, force[k], expected)


def test_a_trajectory_the_mechanism_cannot_follow_is_refused_before_start(tmp_path):
    process = launch(tmp_path / "run", "--omega", "1000", "--duration", "1")
    assert process.returncode == 2
    assert "will not run" in process.stderr and "beyond the force limit" in process.stderr
    assert not (tmp_path / "run").exists()


def test_recorded_bags_read_and_summarise_as_the_message_reader_does(runs):
    """The graph's own bags (every topic, the scene's MarkerArray among them, as the recorder wrote them over DDS):
    the column reader gives the message-by-message reader's columns and the streaming summary its summary, to the
    last bit; the summary.json the launcher wrote is that summary."""
    import sys

    sys.path.insert(0, str(ROOT / "tests" / "bag"))
    from message_reader import read_run as message_read_run
    from test_columns import assert_same_run, same

    from pm5dof_bag.metrics import summary
    from pm5dof_bag.streaming import summarise

    for name in ("pd", "computed_torque"):
        run, _ = runs[name]
        assert_same_run(run.path)
        expected = summary(message_read_run(run.path))
        assert same(summarise(run.path), expected)
        written = json.loads((run.path.parent / "summary.json").read_text())
        assert {k: v for k, v in written.items() if k not in ("ended", "startup_seconds")} == json.loads(
            json.dumps(expected))


def test_bag_opens_with_stock_readers(runs):
    """rosbags reads the rosbag2 layout and decodes every message from the stored ros2msg schemas;
    the mcap library's ROS 2 decoder does the same from the MCAP file alone."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    run, _ = runs["feedforward"]
    counts = {}
    with Reader(run.path) as reader:
        store = get_typestore(Stores.ROS2_JAZZY)
        for connection in reader.connections:
            if connection.msgtype.startswith("pm5dof_msgs/"):
                store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        for connection, _, raw in reader.messages():
            message = store.deserialize_cdr(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == "/pm5dof/command":
                assert message.controller == "feedforward" and message.force.shape == (5,)
        assert reader.ros_distro == "jazzy" and reader.message_count == sum(counts.values())
    assert all(counts[topic] == SAMPLES for topic in PER_SAMPLE)
    mcap_file = next(run.path.glob("*.mcap"))
    with open(mcap_file, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        decoded = sum(1 for _ in reader.iter_decoded_messages(topics=["/pm5dof/truth"]))
    assert decoded == SAMPLES
    assert run.custom_data["controller"] == "feedforward" and run.custom_data["git_commit"]


def test_ctrl_c_stops_every_node_and_finalises_the_bag(tmp_path):

    domain = free_domain()
    process = start(tmp_path / "run", "--duration", "60", domain=domain)
    progress_lines(tmp_path / "run", process, 1, timeout=90)
    children = __import__("subprocess").run(["pgrep", "-P", str(process.pid)], capture_output=True, text=True)
    pids = [int(pid) for pid in children.stdout.split()]
    commands = [open(f"/proc/{pid}/cmdline").read().replace("\0", " ") for pid in pids]
    assert len(pids) == len(GRAPH.always) + 1, commands  # every node and the run's parameter daemon (from sample 0)
    assert sum("pm5dof_bringup.param_daemon" in command for command in commands) == 1, commands
    process.send_signal(signal.SIGINT)
    output, _ = finish(process, 60)
    assert process.returncode == 130, output
    assert "interrupted" in output
    for pid in pids:
        assert not __import__("os").path.exists(f"/proc/{pid}") or \
            open(f"/proc/{pid}/stat").read().split()[2] == "Z", f"process {pid} still running after Ctrl-C"
    run = read_run(tmp_path / "run" / "bag")
    assert run.custom_data["complete"] == "false"
    assert 1000 < len(run["/pm5dof/truth"]) < 60000
    samples = np.sort(run["/pm5dof/truth"].fields["sample"])
    assert np.array_equal(samples, np.arange(len(samples)))  # nothing lost up to the stop
    # ... and nothing lost at it: the recorder, behind the loop (which runs at SCHED_FIFO), writes what has reached
    # it before it closes the bag, up to the plant's last sample, which its interrupted report names
    reason = run["/pm5dof/diagnostics"].fields["reason"][-1]
    last = int(re.fullmatch(r"at sample (\d+)", reason).group(1))
    assert len(samples) == last + 1 and len(run["/pm5dof/leg_state"]) == last + 1, (reason, len(samples))
    assert (tmp_path / "run" / "summary.json").exists(), output
    result = json.loads((tmp_path / "run" / "summary.json").read_text())  # summarised up to the stop
    assert result["ended"]["exit_code"] == 130 and result["ended"]["status"] == "interrupted"
    assert result["samples"] == len(samples) and "run ended: interrupted" in output


def test_composed_graph_gives_the_same_messages(runs, tmp_path):
    """All five nodes in one process (--composed): the same messages as five processes, bit for bit."""
    process = launch(tmp_path / "run", "--controller", "computed_torque", "--case", "2", "--duration", str(DURATION),
                     "--seed", "7", "--composed")
    assert process.returncode == 0, process.stdout + process.stderr
    composed = read_run(tmp_path / "run" / "bag", keep_raw=True)
    separate, _ = runs["computed_torque"]
    for topic in PER_SAMPLE:
        assert ordered_raw(separate, topic) == ordered_raw(composed, topic), topic
