"""The live view and the scene in real runs: a client of the Foxglove WebSocket protocol (the test's own,
``foxglove_client``) against ``scripts/run.sh --view``; the scene in the bag against the model; an older bag's scene
rebuilt by ``pm5dof-analyze --scene``."""
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from view.foxglove_client import FoxgloveClient, stalled_client

from graph_helpers import ROOT, finish, free_domain, launch, progress_lines, start
from pm5dof_bag.reader import read_run
from pm5dof_graph import codec
from pm5dof_graph.topics import PER_SAMPLE, TOPICS, resolve
from pm5dof_plant.model import Mechanism
from pm5dof_view.scene import CYLINDER

MECHANISM = Mechanism.from_config()
DURATION = 6.0
SAMPLES = int(DURATION * 1000)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def wait_for_line(path, text: str, process, timeout: float = 120.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        content = path.read_text() if path.exists() else ""
        if text in content:
            return content
        assert process.poll() is None, f"the run ended before {path.name} said {text!r}: {process.stdout.read()}"
        time.sleep(0.1)
    raise AssertionError(f"{path.name} did not say {text!r} within {timeout:g} s")


def by_stamp(data) -> dict:
    return {int(stamp): i for i, stamp in enumerate(data.stamps)}


def check_scene(run) -> int:
    """Every recorded frame: its leg cylinders are as long as leg_state's legs at the same stamp (1e-9 m) and end
    at the model's attachment points of truth's pose at that stamp; its tracking error is the reference minus
    truth of that sample. Returns the frames checked."""
    scene, legs, truth = run.by_name("scene"), run.by_name("leg_state"), run.by_name("truth")
    errors, reference = run.by_name("tracking_error"), run.by_name("reference")
    leg_at, truth_at, reference_at = by_stamp(legs), by_stamp(truth), by_stamp(reference)
    assert len(errors) == len(scene) > 0
    for markers, stamp in zip(scene.fields["markers"], scene.stamps, strict=True):
        drawn = sorted((m for m in markers if m.ns == "legs" and m.type == CYLINDER), key=lambda m: m.id)
        assert [m.id for m in drawn] == [1, 2, 3, 4, 5]
        lengths = np.array([m.scale.z for m in drawn])
        assert np.allclose(lengths, legs.fields["length"][leg_at[int(stamp)]], rtol=0, atol=1e-9)
        q = truth.fields["q"][truth_at[int(stamp)]]
        base, platform, _, _ = MECHANISM.attachment_points(q)
        for i, marker in enumerate(drawn):
            p, o = marker.pose.position, marker.pose.orientation
            x, y, z, w = o.x, o.y, o.z, o.w
            axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
            centre = np.array([p.x, p.y, p.z])
            assert np.allclose(centre - axis * marker.scale.z / 2, base[i], atol=1e-9)
            assert np.allclose(centre + axis * marker.scale.z / 2, platform[i], atol=1e-9)
    for error, sample, stamp in zip(errors.fields["error"], errors.fields["sample"], errors.stamps, strict=True):
        row = reference_at[int(stamp)]
        assert int(reference.fields["sample"][row]) == int(sample)
        assert np.array_equal(error, reference.fields["q"][row] - truth.fields["q"][truth_at[int(stamp)]])
    return len(scene)


@pytest.mark.ros
@pytest.mark.slow
def test_a_live_client_gets_the_bags_bytes_switches_the_law_and_a_stalled_client_stalls_nothing(tmp_path):
    """``--view``: a client of the protocol finds every topic with its ros2msg schema, and each message it gets is
    the bag's message of that topic and stamp, byte for byte (decoded, the same values); the controller's
    ``controller`` set through the protocol switches the law from the next sample and a refused value is refused
    with the node's reason; a second client that subscribes to everything and never reads stalls nothing: the
    bag is complete, every sample of every per-sample topic is in it, and the plant reports no late, missing or
    refused command."""
    port, out, domain = free_port(), tmp_path / "run", free_domain()
    process = start(out, "--duration", str(DURATION), "--view", "--view-port", str(port), domain=domain)
    try:
        wait_for_line(out / "logs" / "bridge.log", "bridge: serving", process)
        url = f"ws://127.0.0.1:{port}"
        client = FoxgloveClient(url)
        client.until(lambda: len(client.channels) == len(TOPICS))
        from websockets.exceptions import ConnectionClosed

        stalled = stalled_client(url)  # subscribed to every topic, never reading
        assert {topic: c["schemaName"] for topic, c in client.channels.items()} == {
            resolve(name): type_name for name, (_, type_name) in TOPICS.items()}
        assert {c["encoding"] for c in client.channels.values()} == {"cdr"}
        assert {c["schemaEncoding"] for c in client.channels.values()} == {"ros2msg"}
        client.subscribe(client.channels)
        truth = resolve("truth")

        def newest_truth_time() -> float:
            return client.newest.get(truth, 0) / 1e9

        client.until(lambda: newest_truth_time() >= 2.0, timeout=120)
        name = "/pm5dof/controller.controller"
        before = client.get_parameters([name], "before")
        assert before == [{"name": name, "value": "computed_torque"}]
        assert client.set_parameters({name: "pd"}, "switch") == [{"name": name, "value": "pd"}]
        switched_at = newest_truth_time()
        assert client.set_parameters({name: "nonsense"}, "refuse") == [{"name": name, "value": "pd"}]
        refusal = client.until(lambda: [s for s in client.statuses if "nonsense" in s["message"]], timeout=10)[0]
        assert refusal["level"] == 2 and "unknown control law 'nonsense'" in refusal["message"], refusal
        deadline = time.monotonic() + 180
        while process.poll() is None and time.monotonic() < deadline:
            try:
                client.receive(timeout=0.2)
            except ConnectionClosed:  # the bridge stops serving after the run's end
                break
        output, _ = finish(process, timeout=60)
        stalled.close()  # it never read a message of the run
    finally:
        if process.poll() is None:
            process.terminate()
    assert process.returncode == 0, output
    run = read_run(out / "bag", keep_raw=True)
    assert not run.partial, run.problems
    for topic in PER_SAMPLE:
        assert len(run.by_name(topic)) == SAMPLES, topic
    report = run.by_name("diagnostics").fields
    assert report["samples"][-1] == SAMPLES
    assert report["late_commands"][-1] == report["missing_commands"][-1] == report["rejected_commands"][-1] == 0
    # what the client got is the bag's, byte for byte, at the same stamps
    raw = {topic: {int(stamp): bytes(data) for stamp, data in zip(run[topic].stamps, run[topic].raw, strict=True)}
           for topic in run.topics}
    got = {}
    for topic, timestamp, payload in client.messages:
        stamp = codec.stamp_of(payload, codec.stamp_offset(client.channels[topic]["schemaName"]))
        assert timestamp == stamp  # the bridge logs each message at its own stamp
        assert raw[topic][stamp] == payload, (topic, stamp)
        got[topic] = got.get(topic, 0) + 1
        if not codec.has_layout(client.channels[topic]["schemaName"]):
            continue  # the scene: checked against the model below
        ours = codec.decode(client.channels[topic]["schemaName"], payload)
        recorded = run[topic]
        row = by_stamp(recorded)[stamp]
        for field, value in ours.items():
            if field != "header" and field in recorded.fields:
                assert np.array_equal(np.asarray(recorded.fields[field][row]), np.asarray(value)), (topic, field)
    # every topic with messages in this run: all but the jobs, which a run takes only when its signal is hold
    assert set(got) == {resolve(name) for name in TOPICS if name != "jobs"}, got
    assert got[truth] >= 20 and got[resolve("scene")] >= 20
    # the law switched from the set on, as pm5dof-param set switches it
    commands = run.by_name("command").fields["controller"]
    first_pd = int(np.argmax(commands == "pd"))
    assert set(commands[:first_pd]) == {"computed_torque"} and set(commands[first_pd:]) == {"pd"}
    assert first_pd / 1000 >= switched_at - 0.5
    assert check_scene(run) >= 20


@pytest.mark.ros
@pytest.mark.slow
def test_a_bag_without_a_scene_gets_one_from_pm5dof_analyze_scene(tmp_path):
    """A run with ``--no-scene`` (as a bag recorded before the scene node) has no scene; ``pm5dof-analyze --scene``
    writes a new bag with every message of the old one and a frame every 1/30 s of simulated time, whose legs are
    the model's at leg_state's lengths; a second call refuses to overwrite it."""
    out = tmp_path / "run"
    process = launch(out, "--duration", "2", "--no-scene", "--controller", "pd")
    assert process.returncode == 0, process.stdout + process.stderr
    assert not (out / "logs" / "scene.log").exists()
    old = read_run(out / "bag")
    assert not old.has("scene") or len(old.by_name("scene")) == 0
    assert not old.partial, old.problems
    command = [str(ROOT / "scripts" / "pm5dof-analyze"), "--scene", str(out)]
    made = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stdout + made.stderr
    new = read_run(out / "bag_scene")
    for topic, data in old.topics.items():
        if data.stamps.size:
            assert np.array_equal(new[topic].stamps, data.stamps), topic
    step = 33  # round(1 / (30 Hz * 1 ms))
    expected = sorted({k for k in range(2000) if k % step == 0} | {1999})
    assert list(new.by_name("tracking_error").fields["sample"]) == expected
    assert check_scene(new) == len(expected)
    again = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert again.returncode == 2 and "exists and is not empty" in again.stderr
    for topic in PER_SAMPLE:
        assert len(new.by_name(topic)) == 2000


@pytest.mark.slow
def test_view_options_are_refused_clearly(tmp_path):
    """--view-port without --view, a port in use: refused before any node starts, saying what to do."""
    alone = subprocess.run([sys.executable, "-m", "pm5dof_bringup.launch", "--view-port", "9000", "--out",
                            str(tmp_path / "a")], capture_output=True, text=True, timeout=120)
    assert alone.returncode == 2
    assert "--view-allow-set and --view-tls-cert/--view-tls-key go with --view" in alone.stderr
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        taken = subprocess.run([sys.executable, "-m", "pm5dof_bringup.launch", "--view", "--view-port", str(port),
                                "--duration", "1", "--out", str(tmp_path / "b")], capture_output=True, text=True,
                               timeout=120)
    assert taken.returncode == 2, taken.stderr
    assert f"cannot serve on 127.0.0.1:{port}" in taken.stderr and "choose another --view-port" in taken.stderr
    assert not (tmp_path / "b" / "logs").exists()


@pytest.mark.slow
def test_on_a_network_address_the_live_view_is_read_only_unless_allowed(tmp_path):
    """``--view --view-host 0.0.0.0``: the header and the bridge say read-only; a client's set is refused with a
    status saying why and what allows it, and the law runs on; the run's bag has the start law only."""
    port, out, domain = free_port(), tmp_path / "run", free_domain()
    process = start(out, "--duration", "60", "--controller", "pd", "--view", "--view-host", "0.0.0.0",
                    "--view-port", str(port), domain=domain)  # long enough to outlast the set; stopped below
    try:
        served = wait_for_line(out / "logs" / "bridge.log", "bridge: serving", process)
        assert "read-only: its clients cannot set parameters" in served
        client = FoxgloveClient(f"ws://127.0.0.1:{port}")
        client.until(lambda: len(client.channels) == len(TOPICS))
        progress_lines(out, process, 1)  # the run is going: the law computes while the set is tried
        name = "/pm5dof/controller.controller"
        assert client.set_parameters({name: "feedforward"}, "switch") == [{"name": name, "value": "pd"}]
        refusal = client.until(lambda: [s for s in client.statuses if "read-only" in s["message"]], timeout=10)[0]
        assert refusal["level"] == 2 and "--view-allow-set" in refusal["message"], refusal
        client.close()
        process.send_signal(signal.SIGINT)  # as a user stops a run: the bag is closed, marked incomplete
        output, _ = finish(process, timeout=120)
    finally:
        if process.poll() is None:
            process.terminate()
    assert process.returncode == 130, output
    assert "read-only on this address" in output
    laws = read_run(out / "bag")["/pm5dof/command"].fields["controller"]
    assert set(laws) == {"pd"}


def self_signed(folder, name: str = "") -> tuple:
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout",
                    str(folder / f"key{name}.pem"), "-out", str(folder / f"cert{name}.pem"), "-days", "2",
                    "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
                   check=True, capture_output=True, timeout=60)
    return folder / f"cert{name}.pem", folder / f"key{name}.pem"


@pytest.mark.ros
@pytest.mark.slow
def test_the_live_view_serves_tls_with_a_certificate_and_refuses_a_key_of_another(tmp_path):
    """``--view-tls-cert/--view-tls-key``: the header and the bridge say wss://; a client that trusts the
    certificate gets the channels over TLS, a plain ws:// one gets nothing; a key of another certificate is
    refused before any node starts."""
    import ssl

    if subprocess.run(["which", "openssl"], capture_output=True).returncode != 0:
        pytest.skip("no openssl to make a certificate")
    cert, key = self_signed(tmp_path)
    _, other_key = self_signed(tmp_path, "2")
    port, out, domain = free_port(), tmp_path / "run", free_domain()
    mismatched = subprocess.run([sys.executable, "-m", "pm5dof_bringup.launch", "--view", "--view-tls-cert", str(cert),
                                 "--view-tls-key", str(other_key), "--duration", "1", "--out", str(tmp_path / "bad")],
                                capture_output=True, text=True, timeout=120)
    assert mismatched.returncode == 2 and "keys may not be consistent" in mismatched.stderr, mismatched.stderr
    assert f"TLS certificate {cert} and key {other_key} cannot serve" in mismatched.stderr
    assert not (tmp_path / "bad" / "logs").exists()
    process = start(out, "--duration", "60", "--controller", "pd", "--view", "--view-port", str(port),
                    "--view-tls-cert", str(cert), "--view-tls-key", str(key), domain=domain)
    try:
        served = wait_for_line(out / "logs" / "bridge.log", "bridge: serving", process)
        assert f"serving wss://127.0.0.1:{port}" in served
        context = ssl.create_default_context(cafile=str(cert))
        client = FoxgloveClient(f"wss://127.0.0.1:{port}", ssl=context)
        client.until(lambda: len(client.channels) == len(TOPICS))
        assert client.server_info["name"] == "pm5dof /pm5dof"
        client.close()
        with pytest.raises(Exception):  # noqa: B017 - a plain client: the TLS server does not speak to it
            FoxgloveClient(f"ws://127.0.0.1:{port}", timeout=5).until(lambda: False, timeout=5)
        process.send_signal(signal.SIGINT)
        output, _ = finish(process, timeout=120)
    finally:
        if process.poll() is None:
            process.terminate()
    assert process.returncode == 130, output
    assert f"view: open wss://127.0.0.1:{port}" in output
