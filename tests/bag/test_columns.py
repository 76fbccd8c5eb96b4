"""The column reader and the streaming summary against the message-by-message reader they replace (kept here as
``message_reader``): the same columns, dtypes and problems, and the same summary to the last bit, on a recorded
plain-loop bag, on bags cut into many small chunks, on bags without a message index, out of order, cut short or
damaged; numpy's own reductions against the carried sums the streaming summary relies on."""
import json
import math
import re
import struct
import warnings

import numpy as np
import pytest
from mcap.writer import IndexType, Writer
from message_reader import read_run as message_read_run
from test_analysis import N, make_bag

from pm5dof_bag import columns, streaming
from pm5dof_bag.columns import MAGIC, McapColumns
from pm5dof_bag.metrics import summary
from pm5dof_bag.reader import BagError, read_run
from pm5dof_bag.writer import BagWriter, qos_yaml
from pm5dof_graph import codec
from pm5dof_graph.topics import TOPICS, resolve


def same(a, b) -> bool:
    """Equal to the last bit, NaN equal to NaN, numpy arrays compared whole with their dtypes."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.dtype != b.dtype or a.shape != b.shape:
            return False
        if a.dtype == object:  # mcap_ros2's decoded messages (the scene's), which have no equality: their text
            return [repr(x) for x in a.ravel()] == [repr(x) for x in b.ravel()]
        if a.dtype.kind == "f":
            return bool(np.array_equal(a.view(np.int64) if a.dtype == np.float64 else a,
                                       b.view(np.int64) if b.dtype == np.float64 else b))
        return bool(np.array_equal(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or struct.pack("<d", a) == struct.pack("<d", b)
    return type(a) is type(b) and a == b


def assert_same_run(path):
    new, old = read_run(path, keep_raw=True), message_read_run(path, keep_raw=True)
    assert new.problems == old.problems and new.partial == old.partial
    assert list(new.topics) == list(old.topics)
    for topic, data in old.topics.items():
        mine = new.topics[topic]
        assert mine.type_name == data.type_name
        assert same(mine.stamps, data.stamps) and same(mine.receive_times, data.receive_times), topic
        assert list(mine.fields) == list(data.fields), topic
        for name in data.fields:
            assert same(mine.fields[name], data.fields[name]), (topic, name)
        assert [bytes(r) for r in mine.raw] == [bytes(r) for r in data.raw], topic
    assert new.custom_data == old.custom_data
    return new, old


def assert_same_summary(path):
    expected = summary(message_read_run(path))
    assert same(streaming.summarise(path), expected)
    assert same(summary(read_run(path)), expected)
    return expected


@pytest.fixture(scope="module")
def loop_bag(tmp_path_factory):
    """A real run: the plain closed loop of case 2 under computed torque, 1.5 s, recorded as the graph records it."""
    from pm5dof_bag.loop_bag import LoopRecorder
    from pm5dof_loop.simulation import simulate_scenario

    folder = tmp_path_factory.mktemp("loop") / "bag"
    simulate_scenario("case2", duration=1.5, recorder=LoopRecorder(folder, {"scenario": "case2"}))
    return folder


@pytest.fixture(scope="module")
def small_chunks(tmp_path_factory):
    """The known bag of test_analysis written in 4 KiB chunks."""
    return make_bag(tmp_path_factory.mktemp("small") / "bag", chunk_size=4096)


@pytest.fixture(params=[1, 64 << 10, 8 << 20], ids=["chunk", "64KiB", "8MiB"])
def batch(request, monkeypatch):
    """Chunks decoded one at a time (every join spans blocks), a few together, all together."""
    monkeypatch.setattr(columns, "BATCH_BYTES", request.param)
    return request.param


def test_a_recorded_run_reads_as_before_and_summarises_to_the_last_bit(loop_bag):
    new, _ = assert_same_run(loop_bag)
    assert len(new.by_name("truth")) == 1500 and not new.partial
    result = assert_same_summary(loop_bag)
    assert result["samples"] == 1500 and result["controllers"] == ["computed_torque"]


def test_small_chunks_and_the_known_bag(small_chunks, batch):
    assert_same_run(small_chunks)
    result = assert_same_summary(small_chunks)
    assert result["forces"]["roughness"] == pytest.approx([10, 20, 30, 40, 50], rel=1e-9)


def test_chunked_reading_leaves_no_row_out(small_chunks, batch):
    """Every message of every topic, each once, in file order: the blocks' rows against the index's counts."""
    mcap = next(small_chunks.glob("*.mcap"))
    reader = McapColumns(mcap)
    blocks = list(reader.blocks())
    assert len(blocks) > (50 if batch == 1 else 0)  # a block per topic and chunk, one chunk at a time
    truth = np.concatenate([b.fields["sample"] for b in blocks if b.topic == resolve("truth")])
    assert np.array_equal(truth, np.arange(N))
    assert reader.state.counts[resolve("command")] == N and not reader.state.problems


def unindexed_bag(folder, chunk_size=2048, shuffle=(), reverse=()):
    """The known bag's messages rewritten by mcap's own writer with no message index (so every chunk is walked
    record by record), optionally with the samples 10 and 11 of the topics named in ``shuffle`` swapped, or those
    named in ``reverse`` written last message first."""
    run = message_read_run(make_bag(folder / "source"), keep_raw=True)
    folder = folder / "bag"
    folder.mkdir()
    with open(folder / "bag_0.mcap", "wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size, index_types=IndexType.NONE)
        writer.start(profile="ros2", library="test")
        from pm5dof_bag.schemas import schema_text

        messages = []
        for topic, data in run.topics.items():
            schema = writer.register_schema(data.type_name, "ros2msg", schema_text(data.type_name).encode())
            channel = writer.register_channel(topic, "cdr", schema)
            order = np.arange(len(data))
            if topic in {resolve(name) for name in shuffle}:
                order[10], order[11] = order[11], order[10]
            if topic in {resolve(name) for name in reverse}:
                order = order[::-1]
            messages += [(int(data.receive_times[i]), channel, int(data.stamps[i]), data.raw[i]) for i in order]
        for log_time, channel, stamp, raw in messages:
            writer.add_message(channel, log_time, raw, stamp)
        writer.finish()
    return folder


def test_a_bag_without_a_message_index_reads_the_same(tmp_path):
    folder = unindexed_bag(tmp_path)
    assert_same_run(folder)
    assert_same_summary(folder)


@pytest.mark.parametrize("topic", ["truth", "command", "leg_state"])
@pytest.mark.parametrize("chunk_size", [2048, 1], ids=["in-a-chunk", "across-chunks"])
def test_a_topic_out_of_order_is_summarised_in_memory_with_the_same_figures(tmp_path, monkeypatch, topic,
                                                                            chunk_size):
    """Two samples of one topic swapped, within a chunk or (a message a chunk, read a chunk at a time) from one
    block to the next: the summary is made in memory, with the same figures."""
    monkeypatch.setattr(columns, "BATCH_BYTES", 1)
    folder = unindexed_bag(tmp_path, chunk_size=chunk_size, shuffle=(topic,))
    calls = []
    original = streaming.metrics.summary
    monkeypatch.setattr(streaming.metrics, "summary", lambda run: calls.append(1) or original(run))
    assert_same_summary(folder)
    assert calls  # the fallback ran


def test_a_clock_written_last_message_first_gives_the_same_real_time_factor(tmp_path, monkeypatch):
    """The real-time factor spans the clock's earliest and latest stamps and receive times, whatever the order
    they were written in: a clock written newest first, read a chunk at a time, gives the in-memory figure."""
    monkeypatch.setattr(columns, "BATCH_BYTES", 1)
    folder = unindexed_bag(tmp_path, reverse=("clock",))
    clock = read_run(folder).by_name("clock")
    assert clock.stamps[0] > clock.stamps[-1] and len(list(McapColumns(
        next(folder.glob("*.mcap")), {resolve("clock"): set()}).blocks())) > 2  # newest first, over many blocks
    assert assert_same_summary(folder)["real_time_factor"] == pytest.approx(0.5, rel=1e-9)


def hand_bag(folder, topics=("truth", "reference", "command"), controllers=("pd", "pd", "pd"), chunk_size=None,
             received=lambda k: 10**18 + k * 10**6, first=0, lead=0, swap=None):
    """A bag written message by message: a sample of each of ``topics`` per law of ``controllers`` (the
    commands'), from sample ``first`` on, sample k stamped k ms and received at ``received(k)`` ns; the reference
    ``lead`` samples further (a recording's references run ahead); ``swap``: (topic, k, j), that topic's samples k
    and j swapped; chunks of ``chunk_size`` bytes."""
    writer = BagWriter(folder) if chunk_size is None else BagWriter(folder, chunk_size=chunk_size)
    for name in topics:
        writer.add_topic(resolve(name), TOPICS[name][1], qos_yaml("reliable", "volatile", 10))

    def message(name, k, law):
        header = (k * 1_000_000, "base")
        values = {
            "truth": dict(header=header, sample=k, q=np.full(5, 1e-3 * k), qd=np.zeros(5), gamma=0.0, source="truth",
                          valid=True, iterations=0),
            "reference": dict(header=header, sample=k, q=np.zeros(5), qd=np.zeros(5), qdd=np.zeros(5)),
            "command": dict(header=header, sample=k, force=np.full(5, float(k % 7)), controller=law),
            "leg_state": dict(header=header, sample=k, length=np.ones(5), velocity=np.zeros(5))}[name]
        writer.write(resolve(name), codec.encode(TOPICS[name][1], values), received(k), k * 1_000_000)

    samples = list(range(first, first + len(controllers) + lead))
    order = {name: list(samples) for name in topics}
    if swap is not None:
        name, k, j = swap
        at, other = samples.index(k), samples.index(j)
        order[name][at], order[name][other] = order[name][other], order[name][at]
    for at, k in enumerate(samples):
        for name in topics:
            if k < first + len(controllers) or name == "reference":
                message(name, order[name][at], controllers[min(at, len(controllers) - 1)])
    writer.close(complete=True)
    return folder


def test_commands_that_name_no_law_are_a_switch_of_their_own(tmp_path):
    """A machine's own bag whose commands name no law at first (an empty controller), then several: the
    summary's switches are the in-memory ones, the first at sample 0 with no name."""
    folder = hand_bag(tmp_path / "bag", controllers=("", "", "pd", "pd", "computed_torque", "pd"))
    expected = assert_same_summary(folder)
    assert expected["controller_switches"] == [[0, ""], [2, "pd"], [4, "computed_torque"], [5, "pd"]]
    assert expected["controllers"] == ["", "pd", "computed_torque"]


def test_law_switches_at_and_between_block_ends_are_the_in_memory_ones(tmp_path, monkeypatch):
    """A run that changes law often, read a small chunk at a time: a switch on a block's first command, on its
    last and inside it, the same law on either side of a block's end (no switch): the in-memory switches."""
    monkeypatch.setattr(columns, "BATCH_BYTES", 1)
    laws = [name for name, count in (("pd", 7), ("feedforward", 1), ("pd", 12), ("computed_torque", 13),
                                     ("pd", 30), ("feedforward", 2)) for _ in range(count)]
    folder = hand_bag(tmp_path / "bag", topics=("truth", "reference", "command"), controllers=laws, chunk_size=600)
    blocks = [len(block) for block in McapColumns(next(folder.glob("*.mcap")), {resolve("command"): set()}).blocks()]
    assert len(blocks) > 8 and max(blocks) < 12  # many blocks, each of a few commands
    expected = assert_same_summary(folder)
    assert expected["controller_switches"] == [[0, "pd"], [7, "feedforward"], [8, "pd"], [20, "computed_torque"],
                                               [33, "pd"], [63, "feedforward"]]


@pytest.mark.parametrize("count", [1, 2, 3])
def test_a_run_of_one_two_or_three_samples_has_the_in_memory_figures(tmp_path, count):
    """The smallest runs: one command has no roughness (zeros), one leg state no cycle; a hop whose second
    topic the bag lacks is left out (the bag has no plant_input, no estimate)."""
    folder = hand_bag(tmp_path / "bag", topics=("truth", "reference", "command", "leg_state"),
                      controllers=("pd",) * count)
    expected = assert_same_summary(folder)
    assert ("cycle" in expected["latency_ms"]) == (count > 1) and set(expected["latency_ms"]) <= {"cycle"}
    if count == 1:
        assert expected["forces"]["roughness"] == [0.0] * 5 and math.isnan(expected["real_time_factor"])


def test_messages_all_received_at_once_have_no_real_time_factor(tmp_path):
    """A bag whose messages all carry one receive time (a converter that sets no log time): no wall time passed,
    so no real-time factor (NaN), not an infinite one."""
    folder = hand_bag(tmp_path / "bag", received=lambda k: 10**18)
    assert math.isnan(assert_same_summary(folder)["real_time_factor"])


@pytest.mark.parametrize("swap", [None, ("reference", 1100, 1101)], ids=["streamed", "in-memory"])
def test_a_window_that_misses_the_run_says_the_time_its_truth_covers(tmp_path, monkeypatch, swap):
    """A run whose truth covers t = 0.5 to 0.999 s, its references 0.2 s further, read a small chunk at a time
    (or, two references out of order in the window, in memory): a window without the truth is refused with the
    truth's span, not the references'."""
    from pm5dof_bag.window import Window

    monkeypatch.setattr(columns, "BATCH_BYTES", 1)
    folder = hand_bag(tmp_path / "bag", controllers=("pd",) * 500, first=500, lead=200, chunk_size=2048, swap=swap)
    with pytest.raises(BagError, match=re.escape("no sample lies in the window t = 1.05 to 3 s: the run covers "
                                                 "t = 0.5 to 0.999 s; give a window within it")):
        streaming.summarise(folder, Window(1.05, 3.0))
    inside = streaming.summarise(folder, Window(0.9, 3.0))
    assert inside["samples"] == 100 and inside["window"] == [0.9, 3.0]


def test_the_machines_sensors_and_drives_are_in_the_summary(tmp_path):
    custom = {"sensors": "encoder 1e-6 m", "actuators": "first order 2 ms"}
    expected = assert_same_summary(make_bag(tmp_path / "bag", custom=custom))
    assert expected["machine"] == custom


def test_a_bag_without_truth_says_which_topics_it_has(tmp_path):
    with pytest.raises(KeyError, match=r"no messages on /pm5dof/truth \(topics: /pm5dof/reference, "
                                       r"/pm5dof/command\)"):
        streaming.summarise(hand_bag(tmp_path / "some", topics=("reference", "command")))
    with pytest.raises(KeyError, match=r"no messages on /pm5dof/truth \(topics: none\)"):
        streaming.summarise(hand_bag(tmp_path / "none", topics=(), controllers=()))


def test_a_bag_cut_anywhere_reads_what_came_before(small_chunks, tmp_path, batch):
    data = next(small_chunks.glob("*.mcap")).read_bytes()
    for fraction in (0.13, 0.5, 0.77, 0.999):
        cut = tmp_path / f"cut{fraction}"
        cut.mkdir()
        (cut / "cut_0.mcap").write_bytes(data[:int(len(data) * fraction)])
        new = read_run(cut)
        old = message_read_run(cut)
        assert new.partial and any("ends early" in p for p in new.problems)
        for topic, held in old.topics.items():  # all the old reader read, and at most the chunk it stopped in more
            assert same(new.topics[topic].fields["sample"][:len(held)], held.fields["sample"]) if "sample" in \
                held.fields else True
        assert same(streaming.summarise(cut), summary(new))


def test_a_chunk_with_a_wrong_crc_ends_the_reading_there(small_chunks, tmp_path, batch):
    data = bytearray(next(small_chunks.glob("*.mcap")).read_bytes())
    position = data.find(b"zstd", len(data) // 2)  # a chunk's compression field, past the middle
    struct.pack_into("<I", data, position - 8, 12345)  # its uncompressed CRC
    folder = tmp_path / "crc"
    folder.mkdir()
    (folder / "crc_0.mcap").write_bytes(bytes(data))
    run = read_run(folder)
    assert run.partial and any("CRC" in p for p in run.problems)
    assert 0 < len(run.by_name("truth")) < N
    assert same(streaming.summarise(folder), summary(run))


def test_a_message_that_does_not_fit_its_schema_is_left_out_and_said(tmp_path):
    folder = tmp_path / "bag"
    writer = BagWriter(folder)
    topic = resolve("command")
    writer.add_topic(topic, TOPICS["command"][1], qos_yaml("reliable", "volatile", 10))
    for k in range(5):
        raw = codec.encode(TOPICS["command"][1], dict(header=(k, "base"), sample=k, force=np.full(5, k * 1.0),
                                                      controller="pd" if k != 3 else "computed_torque"))
        writer.write(topic, raw[:30] if k == 2 else raw, k, k)
    writer.close(complete=True)
    run = read_run(folder)
    assert list(run[topic].fields["sample"]) == [0, 1, 3, 4]
    assert list(run[topic].fields["controller"]) == ["pd", "pd", "computed_torque", "pd"]
    assert run[topic].fields["controller"].dtype == np.dtype("<U15")
    assert any("1 message(s) do not fit its schema" in p for p in run.problems)


def test_not_an_mcap_file_and_nothing_readable(tmp_path):
    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / "x.mcap").write_bytes(b"not mcap at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        streaming.summarise(folder)
    (folder / "x.mcap").write_bytes(MAGIC + b"\x01\xff\xff")
    with pytest.raises(BagError, match="nothing readable"):
        streaming.summarise(folder)


@pytest.mark.parametrize("rows", [0, 1, 2, 7, 8, 9, 127, 128, 129, 1000, 4099, 100_003])
def test_row_sums_carried_across_blocks_are_numpys_reduction(rows):
    """The forces' RMS and roughness are means over axis 0: numpy adds the rows one after another, so a sum
    carried from block to block is numpy's to the bit, whatever the blocks."""
    generator = np.random.default_rng(rows)
    values = generator.standard_normal((rows, 5)) * 10.0 ** generator.integers(-6, 6, size=(rows, 5))
    for cut in (1, 3, 64, 1000):
        sums = streaming.RowSums()
        for start in range(0, rows, cut):
            sums.add(values[start:start + cut])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # no rows: numpy's mean of nothing, NaN with a warning
            assert same(sums.mean(5), np.mean(values, axis=0)), cut


@pytest.mark.parametrize("consecutive", [False, True], ids=["scattered", "runs"])
def test_sample_join_is_intersect1d(consecutive):
    generator = np.random.default_rng(7)
    if consecutive:  # as a recording has them: every sample, one side starting later and ending sooner
        first, second = np.arange(100, 4000), np.arange(0, 3900)
    else:
        first = np.sort(generator.choice(5000, 3000, replace=False))
        second = np.sort(generator.choice(5000, 3500, replace=False))
    got = []
    join = streaming.SampleJoin(lambda samples, a, b: got.append((samples, a[0], b[0])))
    a_at = b_at = 0
    while a_at < len(first) or b_at < len(second):
        step_a, step_b = generator.integers(0, 200, size=2)
        join.add(0, first[a_at:a_at + step_a], first[a_at:a_at + step_a] * 10)
        join.add(1, second[b_at:b_at + step_b], second[b_at:b_at + step_b] * 100)
        a_at, b_at = a_at + step_a, b_at + step_b
    samples = np.concatenate([g[0] for g in got])
    expected = np.intersect1d(first, second)
    assert np.array_equal(samples, expected)
    assert np.array_equal(np.concatenate([g[1] for g in got]), expected * 10)
    assert np.array_equal(np.concatenate([g[2] for g in got]), expected * 100)
    with pytest.raises(streaming.Unordered):
        join.add(0, np.array([1]), np.array([0]))


@pytest.mark.parametrize("first_blocks, second_blocks", [
    ([[0, 1, 2, 4, 6, 7, 8, 9]], [list(range(10))]),               # two samples lost in one block
    ([list(range(10))], [[0, 1, 2, 4, 6, 7, 8, 9]]),
    ([[0, 1, 2, 4, 6, 7, 8, 9, 10, 11]], [[0, 1, 3, 4, 5, 6, 8, 9], [10, 11]]),  # both sides lost two
    ([[0, 1, 2, 3, 4, 9, 10]], [[7, 8], [9, 10, 11]]),             # one side lost the samples the other has
    ([[7, 8], [9, 10, 11]], [[0, 1, 2, 3, 4, 9, 10]]),
    ([[0, 1, 2, 3, 4], [10, 11]], [[7, 8, 9], [12]]),              # no sample in common
], ids=["two-lost", "two-lost-other", "both-lost-two", "gap-over-other", "gap-over-other-swapped", "disjoint"])
def test_sample_join_with_lost_samples_is_intersect1d(first_blocks, second_blocks):
    """A recording that lost messages on one topic: the samples left in a block are not consecutive, and a run of
    consecutive ones may lie wholly before the other side's: the join is still intersect1d's, block for block."""
    got = [(np.zeros(0, dtype=np.int64),) * 3]  # none yet: a join with no match gives empty rows
    join = streaming.SampleJoin(lambda samples, a, b: got.append((samples, a[0], b[0])))
    for i in range(max(len(first_blocks), len(second_blocks))):
        for side, blocks in ((0, first_blocks), (1, second_blocks)):
            if i < len(blocks):
                samples = np.array(blocks[i], dtype=np.int64)
                join.add(side, samples, samples * (10 if side == 0 else 100))
    first, second = np.concatenate(first_blocks), np.concatenate(second_blocks)
    expected = np.intersect1d(first, second)
    assert np.array_equal(np.concatenate([g[0] for g in got]), expected)
    assert np.array_equal(np.concatenate([g[1] for g in got]), expected * 10)
    assert np.array_equal(np.concatenate([g[2] for g in got]), expected * 100)


@pytest.mark.parametrize("blocks", [[[1, 2, 2, 3]], [[1, 2], [2, 3]], [[1, 3, 2]], [[3, 4], [1]]],
                         ids=["repeated-in-a-block", "repeated-across-blocks", "back-in-a-block",
                              "back-across-blocks"])
def test_a_sample_repeated_or_going_back_is_not_rising(blocks):
    """A message recorded twice, or out of order: the join cannot stream it (the summary is then made in
    memory), whether within a block or from one block to the next."""
    join = streaming.SampleJoin(lambda *matched: None)
    with pytest.raises(streaming.Unordered):
        for block in blocks:
            join.add(0, np.array(block), np.array(block))


def test_the_summary_json_is_the_same_text(loop_bag):
    assert json.dumps(streaming.summarise(loop_bag)) == json.dumps(summary(message_read_run(loop_bag)))


def test_joined_errors_are_aligned_as_the_study_reads_them(loop_bag, small_chunks, batch, tmp_path, monkeypatch):
    """The study's recorded points read truth - reference and estimate - truth in one pass: the same numbers as
    metrics.aligned over the whole run, in order, for a recorded run, for small chunks and for a bag out of order;
    only the bag out of order is read whole, and none leaves its scratch files behind."""
    from pm5dof_bag.metrics import aligned
    from pm5dof_study.point import error_metrics, error_metrics_of, recorded_error_metrics

    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(streaming.tempfile, "tempdir", str(scratch))
    read_whole = []
    monkeypatch.setattr(streaming, "read_run", lambda *a, **k: read_whole.append(a[0]) or read_run(*a, **k))
    pairs = {"tracking": ("truth", "q", "reference", "q"), "estimation": ("estimate", "q", "truth", "q")}
    shuffled = unindexed_bag(tmp_path, shuffle=("truth",))
    for bag in (loop_bag, small_chunks, shuffled):
        run = message_read_run(bag)
        # kept while it is read and after: its files go at the end of the block, not when it is collected
        joined = streaming.JoinedErrors(bag, pairs, optional=["estimation"])
        with joined as errors:
            for key, (first, first_field, second, second_field) in pairs.items():
                samples, a, b = aligned(run, first, first_field, second, second_field)
                series = errors[key]
                assert same(series.samples.load(), samples)
                assert same(np.stack([c.load() for c in series.columns], axis=1), a - b)
            tracking = errors["tracking"]
            loaded = error_metrics_of(tracking.samples.load() * 1e-3, tracking.norm.load(),
                                      lambda i, tracking=tracking: tracking.columns[i].load(), 0.5)
            streamed = recorded_error_metrics(tracking, 1e-3, 0.5)
        samples, truth, reference = aligned(run, "truth", "q", "reference", "q")
        assert same(loaded, error_metrics(samples * 1e-3, truth - reference, 0.5))
        assert same(streamed, loaded)
        assert read_whole == ([shuffled] if bag == shuffled else []) and not list(scratch.iterdir())
    # a bag without estimates, in order and out of order (joined in memory): the optional pair (named first, so
    # that the pair after it is still joined) is None, and without it optional a KeyError naming the topic
    estimation_first = {"estimation": pairs["estimation"], "tracking": pairs["tracking"]}
    for swap in (None, ("truth", 1, 2)):
        only_truth = hand_bag(tmp_path / f"only{swap is None}", topics=("truth", "reference"), swap=swap)
        with streaming.JoinedErrors(only_truth, estimation_first, optional=["estimation"]) as errors:
            assert errors["estimation"] is None and list(errors["tracking"].samples.load()) == [0, 1, 2]
            assert list(errors["tracking"].columns[0].load()) == [0.0, 1e-3, 2e-3]
        with pytest.raises(KeyError, match="no messages on /pm5dof/estimate"):
            with streaming.JoinedErrors(only_truth, estimation_first, optional=["tracking"]):
                pass
    assert not list(scratch.iterdir())


def test_a_chunk_whose_records_are_damaged_ends_the_reading_there(small_chunks, tmp_path, batch):
    """A chunk that decompresses and passes its CRC but whose records do not parse (a record's length running
    past its chunk, rewritten here with its CRC made to match): what came before it is read and the damage said."""
    import zlib

    import zstandard

    data = bytearray(next(small_chunks.glob("*.mcap")).read_bytes())
    position = data.find(b"zstd", len(data) // 2)
    crc_at, (length,) = position - 8, struct.unpack_from("<Q", data, position + 4)
    records = bytearray(zstandard.ZstdDecompressor().decompress(bytes(data[position + 12:position + 12 + length])))
    struct.pack_into("<Q", records, 1, len(records))  # the first record's length: past the chunk
    packed = zstandard.ZstdCompressor().compress(bytes(records))
    struct.pack_into("<I", data, crc_at, zlib.crc32(records))
    rebuilt = data[:position + 4] + struct.pack("<Q", len(packed)) + packed + data[position + 12 + length:]
    struct.pack_into("<Q", rebuilt, crc_at - 24 - 8, struct.unpack_from("<Q", data, crc_at - 32)[0]
                     - length + len(packed))  # the chunk record's own length
    folder = tmp_path / "records"
    folder.mkdir()
    (folder / "records_0.mcap").write_bytes(bytes(rebuilt))
    run = read_run(folder)
    assert run.partial and any("runs past its chunk" in p or "ends early" in p for p in run.problems)
    assert 0 < len(run.by_name("truth")) < N
    assert same(streaming.summarise(folder), summary(run))
