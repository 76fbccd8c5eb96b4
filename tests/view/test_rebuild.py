"""``pm5dof-analyze --scene`` as it streams, against the rebuild that read the whole bag first
(``message_rebuild``): the same messages on every topic, the same frames byte for byte, in log-time order."""
import numpy as np
import pytest
from message_rebuild import rebuild as whole_rebuild

from pm5dof_bag import columns
from pm5dof_bag.reader import BagError, read_run
from pm5dof_view import rebuild


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A plain-loop run of case 2, 1.2 s, recorded with its parameters (as a --no-scene run has no scene)."""
    from pm5dof_bag.loop_bag import LoopRecorder
    from pm5dof_bag.recorder_parameters import recorded_parameters
    from pm5dof_loop.graph import load_config
    from pm5dof_loop.simulation import simulate_scenario
    from pm5dof_plant.scenario import run_files

    folder = tmp_path_factory.mktemp("recorded") / "bag"
    info = {"scenario": "case2", "parameters": recorded_parameters(load_config(run_files("case2")))}
    simulate_scenario("case2", duration=1.2, recorder=LoopRecorder(folder, info))
    return folder


@pytest.mark.parametrize("batch", [1, 8 << 20], ids=["chunk-by-chunk", "batched"])
@pytest.mark.parametrize("rate", [30.0, 7.0])
def test_the_streamed_rebuild_is_the_whole_one(recorded, tmp_path, monkeypatch, batch, rate):
    monkeypatch.setattr(columns, "BATCH_BYTES", batch)
    streamed = rebuild.rebuild(recorded, tmp_path / "streamed", rate)
    whole = whole_rebuild(recorded, tmp_path / "whole", rate)
    assert streamed == {**whole, "bag": str(tmp_path / "streamed")}
    new, old = read_run(tmp_path / "streamed", keep_raw=True), read_run(tmp_path / "whole", keep_raw=True)
    assert sorted(new.topics) == sorted(old.topics) and not new.partial
    for topic, data in old.topics.items():
        mine = new.topics[topic]
        assert np.array_equal(mine.stamps, data.stamps) and np.array_equal(mine.receive_times, data.receive_times)
        assert [bytes(r) for r in mine.raw] == [bytes(r) for r in data.raw], topic
    step = int(round(1 / (rate * 1e-3)))
    expected = sorted({k for k in range(1200) if k % step == 0} | {1199})
    assert list(new.by_name("tracking_error").fields["sample"]) == expected
    logs = np.concatenate([d.receive_times for d in new.topics.values()])
    assert len(logs) == sum(len(d) for d in old.topics.values())


def test_a_bag_without_the_scenes_topics_leaves_nothing(recorded, tmp_path):
    from pm5dof_bag.writer import BagWriter

    run = read_run(recorded, keep_raw=True)
    lacking = tmp_path / "lacking"
    writer = BagWriter(lacking)
    import json

    writer.custom_data.update({k: v if isinstance(v, str) else json.dumps(v) for k, v in run.custom_data.items()})
    truth = run.by_name("truth")
    writer.add_topic(truth.topic, truth.type_name, [{"depth": 10}])
    for log, stamp, raw in zip(truth.receive_times.tolist(), truth.stamps.tolist(), truth.raw, strict=True):
        writer.write(truth.topic, bytes(raw), log, stamp)
    writer.close(complete=True)
    with pytest.raises(BagError, match="the scene needs truth, estimate and command"):
        rebuild.rebuild(lacking, tmp_path / "out")
    assert not (tmp_path / "out").exists()
