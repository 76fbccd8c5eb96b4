"""Faults, round two (issue 24): damaged inputs of every kind give one line, or the readable part with a warning
saying how much; never a traceback, never a hang."""
from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from graph_helpers import child, finish, free_domain, launch, node_command, progress_lines, start
from pm5dof_bag import analyze
from pm5dof_bag.reader import BagError, read_run
from pm5dof_fk.model_file import DEFAULT_MODEL, ModelFileError, load_model
from pm5dof_graph import lines
from pm5dof_loop.graph import GRAPH


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    """A real recorded bag of 0.3 s (several 64 KiB chunks), its MCAP bytes and the offsets of its chunks that hold
    leg_state messages (which chunks do depends on when each topic's messages reached the recorder: under load the
    last chunk may hold only the last estimates and commands)."""
    out = tmp_path_factory.mktemp("small") / "run"
    small_chunks = out.parent / "chunks.yaml"  # 64 KiB chunks: a 0.3 s bag of several (the default is 768 KiB)
    small_chunks.write_text("/**/recorder:\n  ros__parameters:\n    chunk_size: 65536\n")
    process = launch(out, "--controller", "pd", "--duration", "0.3", "--params-file", str(small_chunks))
    assert process.returncode == 0, process.stderr
    mcap = out / "bag" / "bag_0.mcap"
    with open(mcap, "rb") as stream:
        summary = make_reader(stream).get_summary()
    legs = next(channel.id for channel in summary.channels.values() if channel.topic.endswith("/leg_state"))
    chunks = sorted((index.chunk_start_offset, index.chunk_length) for index in summary.chunk_indexes
                    if legs in index.message_index_offsets)
    assert len(chunks) >= 3, chunks
    return out / "bag", mcap.read_bytes(), chunks


def analyse(folder: Path) -> tuple[int, str, str]:
    """pm5dof-analyze on ``folder`` in this process: (exit code, stdout, stderr); an exception fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = analyze.main([str(folder)])
    return code, out.getvalue(), err.getvalue()


def damaged_copy(bag: Path, content: bytes, folder: Path, metadata: str | None = None) -> Path:
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    (folder / "bag_0.mcap").write_bytes(content)
    (folder / "metadata.yaml").write_text(metadata if metadata is not None else (bag / "metadata.yaml").read_text())
    return folder


@pytest.mark.ros
def test_a_bag_cut_at_any_offset_reads_in_part_or_is_refused_in_one_line(small_bag, tmp_path):
    bag, data, chunks = small_bag
    size = len(data)
    first_chunk, (last_start, last_length) = chunks[0][0], chunks[-1]
    summary_start = last_start + last_length  # the end of the last chunk with leg_state in it
    offsets = sorted({0, 4, 8, 9, 12, 20, first_chunk - 1, first_chunk, first_chunk + 1, first_chunk + 40,
                      *(start + length // 2 for start, length in chunks),
                      *(start + length + d for start, length in chunks for d in (-1, 0, 1)),
                      summary_start + 10, (summary_start + size) // 2, size - 30, size - 9, size - 8, size - 1,
                      *np.linspace(0, size, 25, endpoint=False).astype(int).tolist()})
    held_before, refused = 0, []
    for offset in offsets:
        folder = damaged_copy(bag, data[:offset], tmp_path / "cut")
        code, out, err = analyse(folder)
        assert "Traceback" not in out + err
        if code != 0:  # nothing readable: one line saying so
            assert code == 2 and err.count("\n") == 1 and err.startswith("error: "), (offset, err)
            assert held_before == 0, f"a cut at {offset} lost what a shorter cut could read: {err}"
            refused.append(offset)
            continue
        assert "warning:" in err and "read the" in err and "messages before it" in err, (offset, err)
        held = len(read_run(folder).by_name("leg_state"))
        assert held >= held_before, f"a cut at {offset} read fewer messages than a shorter one"
        held_before = held
        # a cut inside the data loses the samples from its chunk on; one after the last of them loses none
        assert (held == 300) == (offset >= summary_start), (offset, held)
    assert len(refused) < len(offsets) / 2, f"{len(refused)} of {len(offsets)} cuts gave nothing to read"


@pytest.mark.ros
def test_a_corrupted_chunk_keeps_the_chunks_before_it(small_bag, tmp_path):
    bag, data, chunks = small_bag
    start, length = chunks[-1]  # the last chunk with leg_state (the first ones hold the references, 2 s ahead)
    damaged = bytearray(data)
    damaged[start + length // 2] ^= 0xFF
    folder = damaged_copy(bag, bytes(damaged), tmp_path / "flipped")
    code, _, err = analyse(folder)
    assert code == 0 and "damaged" in err and "CRC" in err.upper(), err
    assert 0 < len(read_run(folder).by_name("leg_state")) < 300


@pytest.mark.ros
def test_metadata_that_lies_about_its_counts_is_said(small_bag, tmp_path):
    bag, data, _ = small_bag
    text = (bag / "metadata.yaml").read_text().replace("message_count: 300\n", "message_count: 400\n")
    folder = damaged_copy(bag, data, tmp_path / "lying", text)
    code, _, err = analyse(folder)
    assert code == 0 and "message counts disagree with the file" in err and "300 of 400" in err, err
    broken = damaged_copy(bag, data, tmp_path / "broken", "rosbag2_bagfile_information: [unclosed\n")
    code, _, err = analyse(broken)
    assert code == 2 and "metadata.yaml: not valid YAML" in err and err.count("\n") == 1, err


def test_a_flipped_byte_in_the_network_file_is_refused_or_changes_nothing(tmp_path):
    original = DEFAULT_MODEL.read_bytes()
    network, _ = load_model()
    rng = np.random.default_rng(0)
    offsets = sorted({*range(40), *range(len(original) - 40, len(original)),
                      *rng.choice(len(original), 300, replace=False).tolist()})
    refused = 0
    for offset in offsets:
        damaged = bytearray(original)
        damaged[offset] ^= 0x01 if damaged[offset] != 0x0a else 0x02
        path = tmp_path / "fk_dnn.json"
        path.write_bytes(bytes(damaged))
        try:
            loaded, _ = load_model(path)
        except ModelFileError as exc:
            assert str(exc).startswith(str(path)) and "\n" not in str(exc), str(exc)
            refused += 1
            continue
        # accepted: only where the byte was layout (whitespace), so nothing the network computes changed
        assert all(np.array_equal(a, b) for a, b in zip(loaded.weights, network.weights, strict=True))
        assert all(np.array_equal(a, b) for a, b in zip(loaded.biases, network.biases, strict=True))
        assert json.dumps(loaded.norm.as_dict()) == json.dumps(network.norm.as_dict()), offset
    assert refused > 0.8 * len(offsets)


def test_a_file_that_is_not_a_bag_is_one_line(tmp_path):
    (tmp_path / "x.mcap").write_bytes(b"not a bag at all")
    code, _, err = analyse(tmp_path / "x.mcap")
    assert code == 2 and err == f"error: {tmp_path / 'x.mcap'}: not an MCAP file (bad magic bytes)\n"
    with pytest.raises(BagError, match="no such bag"):
        read_run(tmp_path / "missing")


# ----------------------------------------------------------------------------- how a run ends (launcher level)
def ended(out: Path) -> tuple[dict, dict]:
    """(the bag's custom metadata, summary.json) of a run folder."""
    run = read_run(out / "bag")
    return run.custom_data, json.loads((out / "summary.json").read_text())


@pytest.mark.ros
def test_an_end_stop_marks_the_bag_incomplete_and_still_summarises(tmp_path):
    weak = tmp_path / "weak.yaml"  # no gains to speak of, shorter screws: the platform sinks until a leg hits its stop
    weak.write_text("/**:\n  ros__parameters:\n    mechanism: {l_total: 1.2}\n"
                    "/**/controller:\n  ros__parameters:\n    kp: 1.0\n    kv: 0.0\n")
    out = tmp_path / "run"
    process = launch(out, "--controller", "pd", "--duration", "3", "--params-file", str(weak))
    assert process.returncode == 1, process.stderr
    assert "node 'plant' failed (exit 3)" in process.stderr  # the cause, not the recorder that follows it
    custom, result = ended(out)
    assert custom["complete"] == "false" and custom["status"] == "stopped" and "end stop" in custom["reason"]
    assert result["ended"]["status"] == "stopped" and "exceeds the screw length" in result["ended"]["reason"]
    assert result["partial"] and 1000 < result["samples"] < 3000
    assert f"run ended: stopped: end stop at t = {result['samples'] / 1000:.3f} s" in process.stdout
    assert "tracking error" in process.stdout


@pytest.mark.ros
def test_a_command_timeout_marks_the_bag_incomplete_and_still_summarises(tmp_path):
    quick = tmp_path / "quick.yaml"
    quick.write_text("/**/plant:\n  ros__parameters:\n    command_timeout: 1.0\n")
    out = tmp_path / "run"
    process = start(out, "--controller", "pd", "--duration", "60", "--params-file", str(quick), domain=free_domain())
    controller = None
    try:
        progress_lines(out, process, 1)
        controller = child(process, "controller")
        os.kill(controller, signal.SIGSTOP)  # a controller that stops answering, alive
        deadline = time.monotonic() + 60
        while "timeout: no /pm5dof/command" not in (out / "logs" / "plant.log").read_text():
            assert time.monotonic() < deadline and process.poll() is None, "the plant did not time out"
            time.sleep(0.1)
        os.kill(controller, signal.SIGCONT)
        output, _ = finish(process, 90)
    finally:
        if controller is not None:
            try:
                os.kill(controller, signal.SIGCONT)
            except ProcessLookupError:
                pass
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1, output
    custom, result = ended(out)
    assert custom["complete"] == "false" and custom["status"] == "stopped"
    assert custom["reason"].startswith("timeout: no /pm5dof/command for sample")
    assert result["ended"]["status"] == "stopped" and result["ended"]["reason"] == custom["reason"]
    assert "run ended: stopped: timeout: no /pm5dof/command" in output


# ----------------------------------------------------------------------------- a full disk
@contextlib.contextmanager
def small_disk(folder: Path, size: str):
    """A tmpfs of ``size`` mounted at ``folder`` (the tests run as root here, as the brief's machines do)."""
    import subprocess

    folder.mkdir(parents=True, exist_ok=True)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({mounted.stderr.strip()}): the full-disk tests need root")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


@pytest.mark.slow
def test_a_run_that_cannot_fit_its_disk_is_refused_before_start(tmp_path):
    with small_disk(tmp_path / "tiny", "600k") as disk:
        process = launch(disk / "run", "--controller", "pd", "--duration", "4", timeout=120)
        assert process.returncode == 2, process.stderr
        assert "error: will not run: a 4 s run needs about 3.3 MB for its bag, and " in process.stderr
        assert "MB free: choose another --out or a shorter --duration" in process.stderr
        assert not (disk / "run").exists()


@pytest.mark.ros
def test_the_size_estimate_covers_a_real_run(small_bag):
    """The estimate the refusal rests on is above what a real run writes, and not wildly so."""
    from pm5dof_bringup.launch import bytes_needed

    bag, _, _ = small_bag
    written = sum(path.stat().st_size for path in bag.parent.rglob("*") if path.is_file())
    assert written < bytes_needed(0.3, 0.001) < 4 * written


@pytest.mark.ros
def test_a_disk_that_fills_mid_run_stops_it_in_one_line_and_keeps_the_bag(tmp_path):
    with small_disk(tmp_path / "small", "3m") as disk:
        out = disk / "run"
        process = start(out, "--controller", "pd", "--duration", "3", domain=free_domain())
        try:
            progress_lines(out, process, 2)  # a 768 KiB chunk or two written before the disk fills
            with open(disk / "filler", "wb", buffering=0) as filler:  # fill the disk, racing the recorder
                with contextlib.suppress(OSError):
                    while True:
                        filler.write(b"\0" * 16384)
            output, _ = finish(process, 120)
        finally:
            if process.poll() is None:
                process.kill()
        assert process.returncode == 1, output
        failures = [line for line in output.splitlines() if line.startswith("error: ")]
        assert len(failures) == 1 and "node 'recorder' failed (exit 4)" in failures[0], output
        assert "cannot write the bag (No space left on device) at t = " in failures[0]
        assert f"the part written is readable: {out / 'bag'}" in failures[0]
        assert "python -m pm5dof_bag.recover" in failures[0]
        assert "Traceback" not in output and "Traceback" in (out / "logs" / "recorder.log").read_text()
        (disk / "filler").unlink()
        run = read_run(out / "bag")
        assert run.partial and 0 < len(run.by_name("truth")) < 3000
        samples = np.sort(run.by_name("truth").fields["sample"])
        assert np.array_equal(samples, np.arange(len(samples)))  # what was written is whole up to its end


# ----------------------------------------------------------------------------- a start that fails
def run_processes(launcher: int) -> list[int]:
    """Every process of a run: the launcher's children (each node runs in a session of its own)."""
    import subprocess

    listed = subprocess.run(["pgrep", "-P", str(launcher)], capture_output=True, text=True).stdout.split()
    return [int(pid) for pid in listed]


def alive(pid: int) -> bool:
    try:
        return open(f"/proc/{pid}/stat").read().split()[2] != "Z"
    except OSError:
        return False


@pytest.mark.ros
def test_a_node_that_never_says_ready_ends_the_run_in_bounded_time_naming_it(tmp_path):
    out = tmp_path / "run"
    began = time.monotonic()
    process = start(out, "--controller", "pd", "--duration", "5", "--start-timeout", "5", domain=free_domain())
    pids, fk = [], None
    try:
        deadline = time.monotonic() + 60
        while fk is None:  # catch the fk node while it is still importing: it never gets to say ready
            assert time.monotonic() < deadline and process.poll() is None, "no fk process appeared"
            with contextlib.suppress(AssertionError):
                fk = child(process, "fk")
            time.sleep(0.02)
        os.kill(fk, signal.SIGSTOP)
        while len(pids) < 5 and time.monotonic() < deadline:
            pids = run_processes(process.pid)
            time.sleep(0.1)
        output, _ = finish(process, 120)
    finally:
        if process.poll() is None:
            process.kill()
    took = time.monotonic() - began
    assert process.returncode == 1, output
    failure = [line for line in output.splitlines() if line.startswith("error: ")][0]
    assert "still waiting for" in failure and ("node 'fk' to report ready" in failure or "the fk node" in failure)
    assert took < 5 + 10 + 30, f"the failed start took {took:.0f} s"  # timeout, stop grace, start-up
    assert not lines.said_ready("fk", (out / "logs" / "fk.log").read_text())
    assert not [pid for pid in [*pids, fk] if alive(pid)], "a process of the run was left behind"


@pytest.mark.ros
def test_sigterm_to_the_run_script_leaves_no_process_behind(tmp_path):
    import subprocess

    out = tmp_path / "run"
    script = Path(__file__).resolve().parents[2] / "scripts" / "run.sh"
    process = subprocess.Popen([str(script), "--controller", "pd", "--duration", "60", "--quiet", "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "ROS_DOMAIN_ID": free_domain()})
    try:
        progress_lines(out, process, 1)
        pids = run_processes(process.pid)
        assert len(pids) == len(GRAPH.always) + 1, pids  # every node of a run and its parameter daemon
        process.send_signal(signal.SIGTERM)
        output, _ = finish(process, 90)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130 and "interrupted" in output, output
    assert not [pid for pid in pids if alive(pid)], "a process of the run was left behind"
    assert read_run(out / "bag").custom_data["status"] == "interrupted"


@pytest.mark.slow
def test_a_missing_network_file_is_refused_before_start(tmp_path):
    missing = tmp_path / "fk.yaml"
    missing.write_text(f"/**/fk:\n  ros__parameters:\n    model: {tmp_path / 'nowhere.json'}\n")
    process = launch(tmp_path / "run", "--params-file", str(missing), timeout=120)
    assert process.returncode == 2 and not (tmp_path / "run").exists()
    assert f"error: will not run: {tmp_path / 'nowhere.json'}: no forward-kinematics model here" in process.stderr


# ----------------------------------------------------------------------------- nothing lost silently
def message(type_name: str, k: int, **values) -> bytes:
    """Sample k of a topic, its fields zero but the header, the sample index and ``values``."""
    from pm5dof_graph import codec

    defaults = {"header": (k * 1_000_000, "base"), "f64x5": [0.0] * 5, "f64": 0.0, "string": "test", "bool": True,
                "time": k * 1_000_000, "string[]": ("leg1", "leg2", "leg3", "leg4", "leg5"), "f64[]": [0.0] * 5}
    fields = {name: k if name == "sample" else defaults.get(kind, 0) for name, kind in codec.layout(type_name)}
    return codec.encode(type_name, {**fields, **values})


@pytest.mark.ros
def test_messages_the_recorder_never_received_mark_the_bag_and_the_summary(tmp_path):
    """The test process plays the graph to a real recorder: 50 samples on every per-sample topic but three
    estimates never sent, then the plant's final report. The bag is marked incomplete with the missing count,
    and pm5dof-analyze says so."""
    import subprocess

    import rclpy
    from rclpy.experimental import EventsExecutor

    from pm5dof_graph import status, topics

    domain = free_domain()
    recorder = subprocess.Popen(node_command("recorder", f"output:={tmp_path / 'bag'}",
                                             "finish_timeout:=1.0"),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "ROS_DOMAIN_ID": domain})
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(domain))
    try:
        node = rclpy.create_node("plant", namespace=topics.DEFAULT_NAMESPACE, context=context)
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        publishers = {name: node.create_publisher(topics.message_class(topics.type_name(name)),
                                                  topics.topic_name(name),
                                                  topics.latched_qos() if name == "diagnostics" else
                                                  topics.stream_qos())
                      for name in (*topics.PER_SAMPLE, "diagnostics")}
        deadline = time.monotonic() + 60
        while not all(p.get_subscription_count() >= 1 for p in publishers.values()):
            assert time.monotonic() < deadline and recorder.poll() is None, "the recorder never subscribed"
            executor.spin_once(timeout_sec=0.05)
        for k in range(50):
            for name in topics.PER_SAMPLE:
                if not (name == "estimate" and k in (10, 11, 12)):
                    publishers[name].publish(message(topics.type_name(name), k))
        publishers["diagnostics"].publish(message(topics.type_name("diagnostics"), 50, samples=50, mode="lockstep",
                                                  status=status.FINISHED, reason=""))
        while recorder.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        out, err = recorder.communicate(timeout=30)
    finally:
        if recorder.poll() is None:
            recorder.kill()
        rclpy.shutdown(context=context)
    assert recorder.returncode == 3, out + err  # an incomplete bag
    assert "still missing messages of the 50 samples the plant ran: /pm5dof/estimate 3" in err
    run = read_run(tmp_path / "bag")
    assert run.custom_data["complete"] == "false" and json.loads(run.custom_data["missing_messages"]) == {
        "/pm5dof/estimate": 3}
    assert "missing 3 on /pm5dof/estimate" in " ".join(run.problems)
    code, shown, warned = analyse(tmp_path / "bag")
    assert code == 0 and "PARTIAL" in shown and "missing 3 on /pm5dof/estimate" in warned


# ----------------------------------------------------------------------------- a realtime run that does not hold
@pytest.mark.ros
@pytest.mark.parametrize("layout", ["five processes", "composed"])
def test_a_realtime_run_that_misses_its_deadlines_stops_with_the_reason_and_is_summarised(tmp_path, layout):
    """The reason says what to try: lockstep, or --composed for a run in five processes (not for a composed one,
    which is that already)."""
    strict = tmp_path / "strict.yaml"  # every missed deadline counts from sample 200 on; the wall clock is not judged
    strict.write_text("/**/plant:\n  ros__parameters:\n    max_missed_share: 0.0\n    deadline_window: 200\n"
                      "    max_lag: 60.0\n")
    out = tmp_path / "run"
    composed = ["--composed"] if layout == "composed" else []
    process = launch(out, "--controller", "pd", "--mode", "realtime", "--duration", "5", "--params-file", str(strict),
                     *composed)
    assert process.returncode == 1, process.stdout + process.stderr
    custom, result = ended(out)
    assert custom["complete"] == "false" and custom["status"] == "stopped"
    assert custom["reason"].startswith("realtime: ") and "deadlines missed" in custom["reason"]
    assert "more than max_missed_share = 0.0%" in custom["reason"]
    assert result["ended"]["reason"] == custom["reason"] and result["samples"] < 5000
    assert result["diagnostics"]["missing_commands"] > 0
    assert "run ended: stopped: realtime: " in process.stdout
    assert custom["reason"].endswith("run lockstep" if composed else "run lockstep, or --composed")


def test_a_run_whose_node_failed_after_every_sample_says_so_in_one_line_agreeing_with_its_exit_code(tmp_path):
    """Issue 35: a plant killed after its last sample ended 'run ended: finished (exit 1)' beside 'node 'plant'
    failed (exit -9)'. The one line says both: every sample ran and was recorded, then the node failed."""
    from pm5dof_bringup.launch import ended_line

    result = {"samples": 1000, "ended": {"status": "finished", "reason": "", "exit_code": 1}}
    message = "node 'plant' failed (exit -9); stopped the others. Last lines of logs/plant.log:"
    line = ended_line("finished", result, message, 1, tmp_path / "bag")
    assert line == (f"run ended: every sample ran and was recorded (1000), then node 'plant' failed (exit -9) "
                    f"(exit 1); the bag is complete: {tmp_path / 'bag'}")
    stopped = {"samples": 412, "ended": {"status": "stopped", "reason": "end stop at t = 0.412 s", "exit_code": 3}}
    assert ended_line("stopped", stopped, "node 'plant' failed (exit 3)", 1, tmp_path / "bag").startswith(
        "run ended: stopped: end stop at t = 0.412 s (exit 1); the summary covers the 412 samples recorded")


@pytest.mark.ros
def test_a_realtime_plant_that_falls_behind_the_wall_clock_stops(tmp_path):
    lenient = tmp_path / "lenient.yaml"  # misses allowed: only the wall clock is judged
    lenient.write_text("/**/plant:\n  ros__parameters:\n    max_missed_share: 1.0\n    max_lag: 0.2\n")
    out = tmp_path / "run"
    process = start(out, "--controller", "pd", "--mode", "realtime", "--duration", "60", "--params-file",
                    str(lenient), domain=free_domain())
    try:
        deadline = time.monotonic() + 90
        while lines.started_at((out / "logs" / "plant.log").read_text()
                               if (out / "logs" / "plant.log").exists() else "") is None:
            assert time.monotonic() < deadline and process.poll() is None, "the run did not start"
            time.sleep(0.05)
        plant = child(process, "plant")
        os.kill(plant, signal.SIGSTOP)  # half a second in which the plant does not run: it is then behind
        time.sleep(0.5)
        os.kill(plant, signal.SIGCONT)
        output, _ = finish(process, 90)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1, output
    custom, result = ended(out)
    assert custom["status"] == "stopped" and custom["reason"].startswith("realtime: cannot hold the wall clock, ")
    assert "(max_lag = 0.2 s)" in custom["reason"] and result["ended"]["status"] == "stopped"


@pytest.mark.slow
def test_an_output_folder_that_is_not_empty_is_refused_not_mixed_into(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    process = launch(out, "--duration", "1", timeout=120)
    assert process.returncode == 2 and f"error: {out} exists and is not empty; choose another --out" in process.stderr
    assert [path.name for path in out.iterdir()] == ["notes.txt"] and (out / "notes.txt").read_text() == "mine"
