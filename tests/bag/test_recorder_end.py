"""The recorder's end of a run, in process: a real recorder node whose writers are handed the messages in the
order a test chooses (DDS gives no order across topics), so the end condition is checked for each order."""
import time
from types import SimpleNamespace

import numpy as np
import pytest

from graph_helpers import free_domain
from pm5dof_bag.reader import read_run
from pm5dof_graph import codec, messages, status, topics
from pm5dof_loop.graph import GRAPH
from pm5dof_plant.model import Mechanism
from pm5dof_plant.scenario import run_files
from pm5dof_trajectory.signals import load_signal
from pm5dof_view.frames import Frames
from pm5dof_view.messages import scene_bytes, tracking_error_bytes

PERIOD = 1_000_000
SAMPLES = 3
Q0 = np.array([0.0, 0.0, -0.55, 0.0, 0.0])


def sample_messages(k: int, mechanism) -> dict[str, bytes]:
    legs, zeros = mechanism.leg_lengths(Q0), np.zeros(5)
    values = {"reference": messages.reference(k, PERIOD, Q0, zeros, zeros),
              "leg_state": messages.leg_state(k, PERIOD, legs, zeros),
              "truth": messages.truth(k, PERIOD, Q0, zeros, 0.0),
              "command": messages.command(k, PERIOD, zeros, "pd"),
              "plant_input": messages.plant_input(k, PERIOD, zeros, zeros, zeros, False),
              "clock": messages.clock(k, PERIOD),
              "joint_states": messages.joint_states(k, PERIOD, legs, zeros, zeros)}
    values["estimate"] = messages.estimate(k, PERIOD, SimpleNamespace(q=Q0, qd=zeros, gamma=0.0, source="newton",
                                                                      valid=True, iterations=1))
    return {name: codec.encode(topics.type_name(name), value) for name, value in values.items()}


@pytest.mark.ros
@pytest.mark.parametrize("last_frame_order", [("scene", "tracking_error"), ("tracking_error", "scene")])
def test_the_bag_closes_only_once_the_last_frame_is_in_on_both_of_the_scene_nodes_topics(tmp_path,
                                                                                         last_frame_order):
    """Every per-sample message in and the plant's end reported: the recorder still waits for the scene node's
    frame of the last sample, on the scene and on the tracking error, whichever comes first; with both in, the
    bag closes complete and holds that frame on both."""
    import rclpy

    from pm5dof_bag.recorder import RecorderNode

    mechanism = Mechanism.from_config()
    arguments = ["--ros-args"]
    for file in run_files("case1"):
        arguments += ["--params-file", str(file)]
    out = tmp_path / "bag"
    arguments += ["-p", f"output:={out}", "-p", "start_timeout:=600.0", "-p", "finish_timeout:=600.0"]
    rclpy.init(args=arguments, domain_id=int(free_domain()))  # the default context: the node's own way
    try:
        node = RecorderNode(GRAPH)
        scene_node = rclpy.create_node("scene", namespace=topics.DEFAULT_NAMESPACE)
        scene_node.create_publisher(topics.message_class(topics.type_name("scene")), topics.topic_name("scene"),
                                    topics.qos_for("scene"))
        deadline = time.monotonic() + 30
        while node.count_publishers(node.recorded["scene"]) == 0:
            assert time.monotonic() < deadline, "the scene publisher was never seen"
            time.sleep(0.05)
        write = {name: node.writer_for(name, topic) for name, topic in node.recorded.items()}
        frames = Frames(mechanism, load_signal("control"), PERIOD / 1e9, 1.0, 10, 5, SAMPLES * PERIOD / 1e9)
        for k in range(SAMPLES):
            for name, data in sample_messages(k, mechanism).items():
                write[name](data)
        first = frames.make(0, 0, Q0, Q0, True, "pd")
        write["scene"](scene_bytes(first))
        write["tracking_error"](tracking_error_bytes(first))
        write["diagnostics"](codec.encode(topics.type_name("diagnostics"), messages.diagnostics(
            SAMPLES, PERIOD, "stepped", 0, 0, 0, status.FINISHED, "")))
        node.poll()
        assert not node.done  # the last frame is not in yet
        last = frames.make(SAMPLES - 1, (SAMPLES - 1) * PERIOD, Q0, Q0, True, "pd")
        frame_bytes = {"scene": scene_bytes(last), "tracking_error": tracking_error_bytes(last)}
        write[last_frame_order[0]](frame_bytes[last_frame_order[0]])
        node.poll()
        assert not node.done, f"closed with the last frame on {last_frame_order[0]} only"
        write[last_frame_order[1]](frame_bytes[last_frame_order[1]])
        node.poll()
        assert node.done
        node.close()
        scene_node.destroy_node()
        node.destroy_node()
    finally:
        rclpy.shutdown()
    run = read_run(out)
    assert not run.partial, run.problems
    assert list(run.by_name("tracking_error").fields["sample"]) == [0, SAMPLES - 1]
    assert list(run.by_name("scene").stamps) == [0, (SAMPLES - 1) * PERIOD]
    for name in ("truth", "leg_state", "command"):
        assert len(run.by_name(name)) == SAMPLES
