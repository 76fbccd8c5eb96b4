"""Bag analysis: metrics of a bag made from known signals, the CLI's outputs and its errors."""
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from pm5dof_bag import analyze
from pm5dof_bag.metrics import summary
from pm5dof_bag.reader import BagError, read_run
from pm5dof_bag.writer import BagWriter, qos_yaml
from pm5dof_graph import codec, status
from pm5dof_graph.topics import RECORDED, TOPICS, resolve

N = 2000
PERIOD = 1_000_000


def make_bag(folder, rtf=0.5, period=None, chunk_size=None, custom=None):
    """Reference 0; truth with x error 1 mm, y error 2 mm sin(2 pi t), z error 0; estimate = truth + 1e-6 on
    alpha; forces F_i = 10 i t (a ramp: |dF/dt| = 10 i N/s); received at 1/rtf of real time."""
    writer = BagWriter(folder) if chunk_size is None else BagWriter(folder, chunk_size=chunk_size)
    for name in RECORDED:
        writer.add_topic(resolve(name), TOPICS[name][1], qos_yaml("reliable", "volatile", 10))
    writer.custom_data.update({"controller": "pd", "scenario": "test", **(custom or {})})
    period = PERIOD if period is None else period
    t = np.arange(N) * period / 1e9
    for k in range(N):
        stamp = k * period
        receive = 10**18 + int(stamp / rtf)
        error = np.array([1e-3, 2e-3 * math.sin(2 * math.pi * t[k]), 0.0, 0.0, 0.0])
        truth = error
        messages = {
            "reference": dict(header=(stamp, "base"), sample=k, q=np.zeros(5), qd=np.zeros(5), qdd=np.zeros(5)),
            "truth": dict(header=(stamp, "base"), sample=k, q=truth, qd=np.zeros(5), gamma=0.0, source="truth",
                          valid=True, iterations=0),
            "estimate": dict(header=(stamp, "base"), sample=k, q=truth + [0, 0, 0, 1e-6, 0], qd=np.zeros(5), gamma=0.0,
                             source="newton", valid=True, iterations=2),
            "command": dict(header=(stamp, "base"), sample=k, force=10.0 * np.arange(1, 6) * t[k], controller="pd"),
            "leg_state": dict(header=(stamp, "base"), sample=k, length=np.ones(5), velocity=np.zeros(5)),
            "clock": dict(clock=stamp),
            "plant_input": dict(header=(stamp, "base"), sample=k, force=10.0 * np.arange(1, 6) * t[k],
                                friction=np.zeros(5), disturbance=[100.0, -100.0, 50.0, 0.0, 0.0],
                                command_rejected=False),
        }
        for name, values in messages.items():
            writer.write(resolve(name), codec.encode(TOPICS[name][1], values),
                         receive + 1000 * list(messages).index(name), stamp)
    writer.write(resolve("diagnostics"), codec.encode(TOPICS["diagnostics"][1], dict(
        header=(N * period, "base"), sample=N, mode="lockstep", samples=N, late_commands=0, missing_commands=0,
        rejected_commands=0, status=status.FINISHED, reason="")), 10**18 + int(N * period / rtf), N * period)
    writer.custom_data["status"] = "finished"
    writer.close(complete=True)
    return folder


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    return make_bag(tmp_path_factory.mktemp("known") / "bag")


def test_metrics_equal_the_known_values(bag):
    result = summary(read_run(bag))
    tracking = result["tracking"]
    assert tracking["x"]["rms"] == pytest.approx(1e-3, rel=1e-12) and tracking["x"]["max"] == pytest.approx(1e-3)
    assert tracking["y"]["rms"] == pytest.approx(2e-3 / math.sqrt(2), rel=1e-3)
    assert tracking["y"]["max"] == pytest.approx(2e-3, rel=1e-5)
    assert tracking["z"]["rms"] == 0.0
    assert tracking["position"]["rms"] == pytest.approx(math.sqrt(1e-6 + 2e-6), rel=1e-3)
    assert result["estimation"]["alpha"]["max"] == pytest.approx(1e-6, rel=1e-9)
    assert result["estimation"]["x"]["max"] == 0.0
    assert result["forces"]["roughness"] == pytest.approx([10, 20, 30, 40, 50], rel=1e-9)
    assert result["real_time_factor"] == pytest.approx(0.5, rel=1e-9)
    assert result["samples"] == N and not result["partial"]
    assert result["latency_ms"]["leg_state->estimate"]["median"] == pytest.approx((2 - 4) * 1e-3)  # by construction
    assert result["diagnostics"]["status"] == "finished"


@pytest.mark.slow
def test_cli_json_round_trips_and_plots_are_written(bag, tmp_path, capsys):
    code = analyze.main([str(bag), str(bag), "--compare", "--json", str(tmp_path / "m.json"),
                         "--csv", str(tmp_path / "csv"), "--plots", str(tmp_path / "plots")])
    assert code == 0
    printed = capsys.readouterr().out
    assert "| position RMS (m) |" in printed and "| law(s) | pd | pd |" in printed and "| scenario | test | test |" \
        in printed
    stored = json.loads((tmp_path / "m.json").read_text())
    expected = json.loads(json.dumps(summary(read_run(bag))))
    assert {k: v for k, v in stored["runs"][0].items() if k != "label"} == expected
    assert [run["label"] for run in stored["runs"]] == ["known0 #1", "known0 #2"]  # the same run given twice
    for name in ("known0_1.csv", "known0_2.csv"):
        rows = (tmp_path / "csv" / name).read_text().splitlines()
        assert len(rows) == N + 1 and rows[0].startswith("sample,t,")
    for name in ("tracking", "tracking_error", "forces", "disturbance", "fk_error", "loop_timing"):
        png = (tmp_path / "plots" / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


def test_bad_input_gives_clear_errors(tmp_path, bag, capsys):
    assert analyze.main([str(tmp_path / "missing")]) == 2
    error = capsys.readouterr().err
    assert "no such bag" in error and error.count(str(tmp_path / "missing")) == 1  # the path once, not twice
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.mcap").write_text("hello")
    assert analyze.main([str(foreign)]) == 2
    error = capsys.readouterr().err
    assert "not an MCAP file" in error and error.count("notes.mcap") == 1
    with pytest.raises(BagError, match="no .mcap file in this folder"):
        read_run(tmp_path)


def test_a_truncated_bag_is_read_in_part_and_said_so(bag, tmp_path, capsys):
    cut = tmp_path / "cut"
    cut.mkdir()
    data = next(bag.glob("*.mcap")).read_bytes()
    (cut / "cut_0.mcap").write_bytes(data[: len(data) // 2])
    run = read_run(cut)
    assert run.partial and any("ends early" in p for p in run.problems)
    assert 0 < len(run["/pm5dof/truth"]) < N
    assert analyze.main([str(cut)]) == 0
    assert "was read only in part" in capsys.readouterr().err


def test_rerunning_an_experiment_keeps_the_hand_written_sections_of_its_readme():
    """results/fk/README.md carries, below the generated tables, what the trial model files beside it are; a
    rerun of `experiments fk` replaces the tables and keeps those sections as they were."""
    from pm5dof_bringup.experiments import with_kept_sections

    previous = "# Section 5.1\n\nold table\n| a | b |\n\n## The trial files\n\nkept text\n\n## Another\n\nmore\n"
    result = with_kept_sections("# Section 5.1\n\nnew table\n", previous)
    assert result == "# Section 5.1\n\nnew table\n\n## The trial files\n\nkept text\n\n## Another\n\nmore\n"
    assert with_kept_sections("# Section 5.1\n\nnew table\n", "") == "# Section 5.1\n\nnew table\n"
    assert with_kept_sections("# G\n", "# Section 5.1\n\nno sections\n") == "# G\n"


def synthetic_run():
    """Four samples, out of order, whose every metric is known by hand."""
    from pm5dof_bag.reader import Run, TopicData

    order = np.array([2, 0, 3, 1])  # the recorder's order is not the samples'
    ms = 1_000_000
    truth = np.array([[0, 0, 0, 0, 0], [0.3, 0.4, 0, 0, 0], [0, 0, 0.12, 0.1, 0], [0, 0, 0, 0, -0.2]], dtype=float)
    legs = np.arange(1.0, 6.0)
    force = np.array([legs * (k + 1) for k in range(4)])  # leg j: (j + 1) (k + 1) N

    def topic(name, type_name, fields, offset_ms):
        """Sample k received at 2k ms + ``offset_ms[k]``: each hop's latencies differ from sample to sample, so
        that a median, a 99th percentile and a maximum each have their own value."""
        fields = {"sample": order, **{key: value[order] for key, value in fields.items()}}
        receive = (order * 2 * ms + np.round(np.asarray(offset_ms, dtype=float)[order] * ms)).astype(np.int64)
        return TopicData(f"/pm5dof/{name}", type_name, order * ms, receive, fields)

    topics = {t.topic: t for t in (
        topic("reference", "pm5dof_msgs/msg/TaskReference", {"q": np.full((4, 5), 0.01)}, [0.0] * 4),
        topic("truth", "pm5dof_msgs/msg/TaskState", {"q": truth + 0.01}, [0.0] * 4),  # errors on a moving reference
        topic("leg_state", "pm5dof_msgs/msg/LegState", {"length": np.ones((4, 5))}, LEG_OFFSETS),
        topic("estimate", "pm5dof_msgs/msg/TaskState",
              {"q": truth + 0.01 + [0.001, 0, 0, 0, 0], "source": np.array(["dnn", "newton", "dnn", "dnn"])},
              HOP_MS[0] + LEG_OFFSETS),
        topic("command", "pm5dof_msgs/msg/LegForce",
              {"force": force, "controller": np.array(["pd", "pd", "feedforward", "feedforward"])},
              np.sum(HOP_MS[:2], axis=0) + LEG_OFFSETS),
        topic("plant_input", "pm5dof_msgs/msg/PlantInput", {"force": force}, np.sum(HOP_MS, axis=0) + LEG_OFFSETS),
    )}
    clock = TopicData("/clock", "rosgraph_msgs/msg/Clock", order * ms, order * 2 * ms, {})
    topics["/clock"] = clock
    return Run(Path("synthetic"), topics, {}, {})


LEG_OFFSETS = np.array([0.0, 0.5, 0.2, 0.1])  # ms after 2k ms that sample k's leg_state is received
HOP_MS = np.array([[0.3, 0.1, 0.5, 0.2],    # leg_state -> estimate, per sample (ms)
                   [0.2, 0.4, 0.1, 0.3],    # estimate -> command
                   [0.4, 0.2, 0.6, 0.1]])   # command -> plant_input


def synthetic_bag(folder, in_order: bool, chunk_size: int = 256):
    """``synthetic_run`` written as a bag (the fields it does not set zero), its messages in the recorder's order
    or in sample order, in chunks of a few messages."""
    run = synthetic_run()
    writer = BagWriter(folder, chunk_size=chunk_size)
    messages = []
    for topic, data in run.topics.items():
        name = next(name for name in TOPICS if resolve(name) == topic)
        type_name = TOPICS[name][1]
        writer.add_topic(topic, type_name, qos_yaml("reliable", "volatile", 10))
        rows = np.argsort(data.fields["sample"]) if in_order and "sample" in data.fields else range(len(data))
        for row in rows:
            values = {}
            for field, kind in codec.layout(type_name):
                given = data.fields.get(field)
                values[field] = (given[row] if given is not None else
                                 (int(data.stamps[row]), "base") if kind == "header" else
                                 int(data.stamps[row]) if kind == "time" else "" if kind == "string" else
                                 np.zeros(int(kind[4:])) if kind.startswith("f64x") else 0)
                if kind in ("u8", "u16", "u32", "u64", "i8", "i16", "i32", "i64") and given is not None:
                    values[field] = int(values[field])
            messages.append((int(data.receive_times[row]), topic, codec.encode(type_name, values),
                             int(data.stamps[row])))
    for receive, topic, raw, stamp in sorted(messages, key=lambda m: m[0]) if in_order else messages:
        writer.write(topic, raw, receive, stamp)
    writer.close(complete=True)
    return folder


@pytest.mark.parametrize("source", ["in memory", "streamed", "streamed out of order"])
def test_every_metric_the_analysis_reports_has_its_known_value(source, tmp_path, monkeypatch):
    """Each figure on four samples computed by hand: by the in-memory metrics, by the streaming summary over a
    bag in sample order (its joins and carried sums, a chunk of a few messages at a time), and over a bag in the
    recorder's order (the in-memory fallback)."""
    from pm5dof_bag import columns, streaming

    monkeypatch.setattr(columns, "BATCH_BYTES", 1)
    if source == "in memory":
        result = summary(synthetic_run())
    else:
        if source == "streamed":  # no fallback to the in-memory metrics
            monkeypatch.setattr(streaming.metrics, "summary", None)
        result = streaming.summarise(synthetic_bag(tmp_path / "bag", in_order=source == "streamed"))
        assert result["partial"] is False
    expected = {"x": (0.15, 0.3), "y": (0.2, 0.4), "z": (0.06, 0.12), "alpha": (0.05, 0.1), "beta": (0.1, 0.2)}
    for name, (rms, peak) in expected.items():
        assert result["tracking"][name] == pytest.approx({"rms": rms, "max": peak}, abs=1e-14), name
    assert result["tracking"]["position"] == pytest.approx(
        {"rms": math.sqrt((0.25 + 0.0144) / 4), "max": 0.5, "mean": (0.5 + 0.12) / 4}, abs=1e-14)
    assert result["estimation"]["x"] == pytest.approx({"rms": 0.001, "max": 0.001}, abs=1e-14)
    assert result["estimation"]["y"] == {"rms": 0.0, "max": 0.0}
    assert result["estimate_sources"] == {"dnn": 3, "newton": 1}
    legs = np.arange(1.0, 6.0)
    assert result["forces"]["rms"] == pytest.approx((legs * math.sqrt(7.5)).tolist(), rel=1e-14)  # per leg
    assert result["forces"]["roughness"] == pytest.approx((legs * 1000.0).tolist(), rel=1e-12)  # N/s
    assert result["controller_switches"] == [[0, "pd"], [2, "feedforward"]]
    assert result["controllers"] == ["pd", "feedforward"]
    assert result["real_time_factor"] == pytest.approx(0.5, rel=1e-12)  # 3 ms simulated over 6 ms of wall time
    assert result["samples"] == 4
    # by hand: the median of four is the mean of the middle two, the 99th percentile numpy's linear one (between
    # the third and fourth of four at 0.97, between the second and third of three at 0.98), the maximum the largest
    latency = result["latency_ms"]
    for hop, (median, p99, peak) in (("leg_state->estimate", (0.25, 0.3 + 0.97 * 0.2, 0.5)),
                                     ("estimate->command", (0.25, 0.3 + 0.97 * 0.1, 0.4)),
                                     ("command->plant_input", (0.3, 0.4 + 0.97 * 0.2, 0.6)),
                                     ("cycle", (1.9, 1.9 + 0.98 * 0.6, 2.5))):  # 2.5, 1.7 and 1.9 ms
        assert latency[hop] == pytest.approx({"median": median, "p99": p99, "max": peak}, abs=1e-9), hop


@pytest.mark.parametrize("source", ["in memory", "streamed", "streamed out of order"])
def test_a_window_gives_every_figure_of_its_samples_alone(source, tmp_path, monkeypatch):
    """The four samples of ``synthetic_run`` over the window t = 1 to 2 ms: samples 1 and 2 alone, each figure by
    hand, by the in-memory metrics of the cut run, the streaming summary and its in-memory fallback."""
    from pm5dof_bag import columns, streaming
    from pm5dof_bag.window import Window

    monkeypatch.setattr(columns, "BATCH_BYTES", 1)
    window = Window(0.001, 0.002)
    if source == "in memory":
        result = summary(window.cut_run(synthetic_run()))
    else:
        if source == "streamed":
            monkeypatch.setattr(streaming.metrics, "summary", None)
        result = streaming.summarise(synthetic_bag(tmp_path / "bag", in_order=source == "streamed"), window)
        assert result["window"] == [0.001, 0.002]
    half = math.sqrt(0.5)
    expected = {"x": (0.3 * half, 0.3), "y": (0.4 * half, 0.4), "z": (0.12 * half, 0.12), "alpha": (0.1 * half, 0.1),
                "beta": (0.0, 0.0)}
    for name, (rms, peak) in expected.items():
        assert result["tracking"][name] == pytest.approx({"rms": rms, "max": peak}, abs=1e-14), name
    assert result["tracking"]["position"] == pytest.approx(
        {"rms": math.sqrt((0.25 + 0.0144) / 2), "max": 0.5, "mean": (0.5 + 0.12) / 2}, abs=1e-14)
    assert result["samples"] == 2 and result["estimate_sources"] == {"dnn": 1, "newton": 1}
    legs = np.arange(1.0, 6.0)
    assert result["forces"]["rms"] == pytest.approx((legs * math.sqrt(6.5)).tolist(), rel=1e-14)  # 2 and 3 N/leg
    assert result["forces"]["roughness"] == pytest.approx((legs * 1000.0).tolist(), rel=1e-12)  # the one step
    assert result["controller_switches"] == [[1, "pd"], [2, "feedforward"]]
    assert result["real_time_factor"] == pytest.approx(0.5, rel=1e-12)


def test_a_window_is_read_as_written_and_one_that_misses_the_run_is_refused(tmp_path):
    from pm5dof_bag.streaming import summarise
    from pm5dof_bag.window import Window

    assert Window.parse("1:") == Window(1.0) and Window.parse(":5") == Window(0.0, 5.0)
    assert Window.parse("0.5:2") == Window(0.5, 2.0) and Window.parse("0:").whole
    for text, message in (("5", "a window is START:END"), ("a:b", "a window is START:END"),
                          ("2:1", "end must be after its start (2 s)"), ("-1:", "start must be a time >= 0 s"),
                          ("nan:", "start must be a time >= 0 s"), ("1:1", "end must be after its start")):
        with pytest.raises(ValueError, match=re.escape(message)):
            Window.parse(text)
    bag = synthetic_bag(tmp_path / "bag", in_order=True)
    with pytest.raises(BagError, match=r"no sample lies in the window t = 5 s to the end: the run covers t = 0 to "
                                       r"0.003 s"):
        summarise(bag, Window(5.0))
    assert "window" not in summarise(bag, Window(0.0))  # the whole run is no window


def test_analyze_takes_a_window_and_a_study_points_run_defaults_to_its_settle_time(tmp_path, capsys):
    folder = tmp_path / "points" / "p1" / "run"
    make_bag(folder / "bag")
    assert analyze.main([str(folder), "--window", "1:", "--json", str(tmp_path / "a.json")]) == 0
    out = capsys.readouterr().out
    assert "window: t = 1 s to the end (every figure below is of this part alone)" in out
    windowed = json.loads((tmp_path / "a.json").read_text())["runs"][0]
    assert windowed["window"] == [1.0, None] and windowed["samples"] == 1000  # samples 1000..1999
    assert windowed["tracking"]["x"]["rms"] == pytest.approx(1e-3, rel=1e-12)
    (folder.parent / "point.json").write_text(json.dumps({"id": "p1", "settle": 1.0}))
    assert analyze.main([str(folder), "--json", str(tmp_path / "b.json")]) == 0
    captured = capsys.readouterr()
    assert "a study's point: every figure from its settle time t = 1 s on (--window 0: for the whole run)" \
        in captured.err
    assert json.loads((tmp_path / "b.json").read_text())["runs"][0]["samples"] == 1000
    assert analyze.main([str(folder), "--window", "0:", "--json", str(tmp_path / "c.json")]) == 0
    whole = json.loads((tmp_path / "c.json").read_text())["runs"][0]
    assert whole["samples"] == N and "window" not in whole
    assert analyze.main([str(folder), "--window", "3:4"]) == 2
    assert "no sample lies in the window t = 3 to 4 s: the run covers t = 0 to 1.999 s" in capsys.readouterr().err
    assert analyze.main([str(folder), "--window", "4"]) == 2
    assert "error: --window: a window is START:END in seconds" in capsys.readouterr().err


def test_compare_shows_each_runs_gains_changed_plugin_parameters_and_the_parameters_that_differ(tmp_path, capsys):
    first = {"parameters": json.dumps({"controller": {"kp": 20000.0, "kv": 400.0, "mechanism.m3": 15.0,
                                                      "laws.pid.ki": 1.0},
                                       "plant": {"mechanism.m3": 15.0, "disturbance.seed": 1}}),
             "changed_parameters": json.dumps([["controller", "laws.pid.ki", 1.0]])}
    second = {"parameters": json.dumps({"controller": {"kp": 15000.0, "kv": 400.0, "mechanism.m3": 15.0,
                                                       "laws.pid.ki": 1.0},
                                        "plant": {"mechanism.m3": 18.0, "disturbance.seed": 1}}),
              "changed_parameters": "[]"}
    make_bag(tmp_path / "a" / "bag", custom=first)
    make_bag(tmp_path / "b" / "bag", custom=second)
    assert analyze.main([str(tmp_path / "a"), str(tmp_path / "b"), "--compare", "--window", ":1"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert "| gains | kp 20000, kv 400 | kp 15000, kv 400 |" in table
    assert "| plug-in parameters changed from their defaults | controller:laws.pid.ki = 1.0 | none |" in table
    differs = [line for line in table if line.startswith("| differs:")]
    assert differs == ["| differs: kp | 20000.0 | 15000.0 |", "| differs: plant:mechanism.m3 | 15.0 | 18.0 |"]
    assert "| window | t = 0 to 1 s | t = 0 to 1 s |" in table


def test_the_csv_time_column_is_the_samples_stamp(tmp_path):
    """The time series' t is each sample's stamp, whatever the sample period (it was k * 1 ms)."""
    bag = make_bag(tmp_path / "bag", period=2_000_000)  # 2 ms samples
    assert analyze.main([str(bag), "--csv", str(tmp_path / "csv")]) == 0
    rows = (tmp_path / "csv" / f"{tmp_path.name}.csv").read_text().splitlines()  # the run's folder names it
    header, row = rows[0].split(","), rows[11].split(",")
    assert header[:2] == ["sample", "t"] and row[0] == "10" and float(row[1]) == pytest.approx(0.020, abs=1e-15)


def test_the_summary_text_and_the_metrics_edges():
    """The printed summary line by line, and the metrics' edges: two clock messages, a clock not starting at
    zero, no wall time, one and two commands, a hop whose topic is missing, spread latencies, the last of
    several diagnostics."""
    from pm5dof_bag.metrics import final_diagnostics, forces, format_summary, latencies, real_time_factor
    from pm5dof_bag.reader import Run, TopicData

    ms = 1_000_000

    def run_of(**topics):
        return Run(Path("edges"), {f"/pm5dof/{name}" if name != "clock" else "/clock": data
                                   for name, data in topics.items()}, {}, {})

    def data(name, stamps, receive, **fields):
        return TopicData(name, "t", np.asarray(stamps, dtype=np.int64), np.asarray(receive, dtype=np.int64), fields)

    two = run_of(clock=data("/clock", [5 * ms, 7 * ms], [0, 4 * ms]))
    assert real_time_factor(two) == pytest.approx(0.5)  # 2 ms simulated over 4 ms, from t = 5 ms
    assert math.isnan(real_time_factor(run_of(clock=data("/clock", [0, ms], [3, 3]))))  # no wall time
    assert math.isnan(real_time_factor(run_of(clock=data("/clock", [0], [0]))))
    one = run_of(command=data("command", [0], [0], sample=np.array([0]), force=np.ones((1, 5))))
    assert forces(one) == {"rms": [1.0] * 5, "roughness": [0.0] * 5}
    pair = run_of(command=data("command", [0, ms], [0, 0], sample=np.array([0, 1]),
                               force=np.array([np.ones(5), 3 * np.ones(5)])))
    assert forces(pair)["roughness"] == pytest.approx([2000.0] * 5)
    samples = np.arange(101)
    spread = run_of(leg_state=data("leg_state", samples * ms, samples * 2 * ms, sample=samples),
                    command=data("command", samples * ms, samples * 2 * ms + samples * 1000, sample=samples),
                    plant_input=data("plant_input", samples * ms, samples * 2 * ms + samples * 3000, sample=samples))
    hops = latencies(spread)
    assert set(hops) == {"command->plant_input", "cycle"}  # no estimate topic: its hops are left out
    assert hops["command->plant_input"] == pytest.approx({"median": 0.1, "p99": 0.198, "max": 0.2})
    assert latencies(run_of(leg_state=data("leg_state", [0], [0], sample=np.array([0])))) == {}
    assert "cycle" in latencies(run_of(leg_state=data("leg_state", [0, ms], [0, 2 * ms], sample=np.array([0, 1]))))
    diagnostics = data("diagnostics", [0, ms, 2 * ms], [0, 1, 2], status=np.array([1, 1, 3]),
                       reason=np.array(["", "", "end stop"]), mode=np.array(["lockstep"] * 3),
                       late_commands=np.array([0, 0, 1]), missing_commands=np.array([0, 0, 2]),
                       rejected_commands=np.array([0, 0, 3]))
    final = final_diagnostics(run_of(diagnostics=diagnostics))
    assert final == {"status": "stopped", "reason": "end stop", "mode": "lockstep", "late_commands": 1,
                     "missing_commands": 2, "rejected_commands": 3}
    result = summary(synthetic_run())
    result.update(partial=True, problems=["cut short"], diagnostics=final)
    lines = format_summary(result).splitlines()
    assert lines[0] == "bag: synthetic  (PARTIAL: cut short)"
    assert lines[1] == "samples: 4, real-time factor 0.50, controller(s): pd, feedforward from sample 2"
    assert lines[2] == "plant: stopped: end stop (lockstep); late 1, missing 2, refused 3"
    assert lines[3] == "fk estimates by method: dnn 3, newton 1 (newton: the samples the network flagged)"
    assert lines[4] == "tracking error (truth - reference):"
    units = [line.split()[-1] for line in lines[6:12]]
    assert [line.split()[0] for line in lines[6:12]] == ["x", "y", "z", "alpha", "beta", "position"]
    assert units == ["m", "m", "m", "rad", "rad", "m"]
    del result["diagnostics"]
    result["estimate_sources"] = {"newton": 4}
    assert "fk estimates by method: newton 4\n" in format_summary(result) + "\n"  # no network: nothing flagged


def test_two_runs_of_one_law_and_case_are_told_apart_by_their_folders_and_no_output_is_overwritten(tmp_path, capsys):
    """Issue 35: two runs of the same law and case (A: 2000 samples, B: 1000) were both labelled pd/test and the
    second's CSV replaced the first's. Each is labelled by its folder (the name given with --out), writes a file
    of its own, a label's shell characters stay out of file names, and outputs that exist are refused (nothing
    written) unless --overwrite."""
    global N
    first = make_bag(tmp_path / "A" / "bag")
    saved, N = N, 1000
    try:
        second = make_bag(tmp_path / "B" / "bag")
        odd = make_bag(tmp_path / "pd>ff case 2" / "bag")
    finally:
        N = saved
    csv_folder = tmp_path / "csv"
    arguments = [str(first.parent), str(second), "--compare", "--csv", str(csv_folder), "--json",
                 str(tmp_path / "m.json")]
    assert analyze.main(arguments) == 0
    printed = capsys.readouterr().out
    assert "| metric | A | B |" in printed
    assert [run["label"] for run in json.loads((tmp_path / "m.json").read_text())["runs"]] == ["A", "B"]
    assert len((csv_folder / "A.csv").read_text().splitlines()) == 2000 + 1
    assert len((csv_folder / "B.csv").read_text().splitlines()) == 1000 + 1
    before = {path.name: path.read_bytes() for path in csv_folder.iterdir()}
    assert analyze.main([str(second), str(first), "--csv", str(csv_folder)]) == 2  # would overwrite A.csv, B.csv
    error = capsys.readouterr().err
    assert f"{csv_folder / 'B.csv'} exists (and 1 more outputs); nothing was written" in error
    assert "--overwrite" in error
    assert {path.name: path.read_bytes() for path in csv_folder.iterdir()} == before
    assert analyze.main([str(second), "--csv", str(csv_folder), "--overwrite"]) == 0
    assert analyze.main([str(odd / "bag_0.mcap"), str(tmp_path / "A"), "--csv", str(tmp_path / "other")]) == 0
    assert sorted(path.name for path in (tmp_path / "other").iterdir()) == ["A.csv", "pd_ff_case_2.csv"]
    same_name = make_bag(tmp_path / "elsewhere" / "A" / "bag")
    assert analyze.run_labels([first.parent, same_name.parent]) == [f"{tmp_path.name}/A", "elsewhere/A"]


def test_the_help_names_every_door_of_the_command(capsys):
    """``pm5dof-analyze --help`` lists the runs' options and the two the script hands on: a study's tables and an
    older bag's scene."""
    from pm5dof_bag.analyze import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    text = capsys.readouterr().out
    assert exit_info.value.code == 0
    for option in ("--compare", "--json", "--csv", "--plots", "--overwrite", "--study DIR", "--scene BAG"):
        assert option in text, option


def test_a_window_cuts_a_runs_raw_messages_with_their_stamps(tmp_path):
    """A run read with its raw bytes (as the live view's and the scene's checks read it): each topic cut to the
    window keeps the bytes of the messages in it, in the bag's order, and its stamps and fields with them; the
    plant's diagnostics are not cut."""
    from pm5dof_bag.reader import read_run
    from pm5dof_bag.window import Window

    run = read_run(synthetic_bag(tmp_path / "bag", in_order=False), keep_raw=True)
    window = Window(0.001, 0.002)
    cut = window.cut_run(run)
    for topic, data in run.topics.items():
        if topic == run.topic("diagnostics"):
            assert cut[topic] is data
            continue
        inside = (data.stamps >= 1_000_000) & (data.stamps <= 2_000_000)
        assert inside.any() and not inside.all(), topic
        assert cut[topic].raw == [raw for raw, keep in zip(data.raw, inside, strict=True) if keep], topic
        assert np.array_equal(cut[topic].stamps, data.stamps[inside])
        for name, values in data.fields.items():
            assert np.array_equal(cut[topic].fields[name], values[inside]), (topic, name)
