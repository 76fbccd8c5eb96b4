"""The graph's table (pm5dof_loop.graph.GRAPH) and what follows from it (pm5dof_graph.nodes.Graph): the gate
counts each node waits for, who runs, the checks a wrong table fails, and that a node may use only its row's
topics."""
from __future__ import annotations

import dataclasses
import inspect

import pytest

from pm5dof_graph.nodes import BACKGROUND, LOOP, Graph, NodeRow
from pm5dof_graph.params import Param
from pm5dof_graph.topics import PER_SAMPLE, RECORDED, TOPICS
from pm5dof_loop.graph import GRAPH


def test_each_topic_has_one_publisher_and_the_recorder_reads_them_all():
    assert sorted(GRAPH.published_by) == sorted(TOPICS)
    assert GRAPH.published_by["command"] == "controller" and GRAPH.published_by["leg_state"] == "plant"
    assert GRAPH.recorder == "recorder" and set(GRAPH.row("recorder").subscribes) == set(RECORDED)
    assert GRAPH.starter == "plant" and GRAPH.loop_nodes == ("plant", "fk", "controller")
    assert GRAPH.always == ("recorder", "plant", "fk", "controller", "trajectory", "scene")
    assert GRAPH.optional == ("bridge",)


def test_the_gate_counts_each_present_reader_of_a_stream_and_the_publisher_of_each_stream_read():
    everyone = GRAPH.present({})
    # the plant publishes leg_state to the fk node, the controller and the recorder; truth to the scene too; the
    # latched diagnostics need no gate
    publishers, subscribers = GRAPH.gate("plant", everyone)
    assert publishers == {"command": 1}
    assert subscribers == {"leg_state": 3, "truth": 2, "plant_input": 1, "joint_states": 1, "clock": 1}
    without_scene = GRAPH.present({"with_scene": False})
    assert "scene" not in without_scene and without_scene == tuple(n for n in GRAPH.always if n != "scene")
    assert GRAPH.gate("plant", without_scene)[1]["truth"] == 1
    assert GRAPH.gate("controller", everyone) == ({"reference": 1, "leg_state": 1, "estimate": 1},
                                                  {"command": 3})  # the plant, the scene, the recorder
    assert GRAPH.gate("recorder", everyone) == ({topic: 1 for topic in TOPICS if topic != "diagnostics"}, {})
    # an optional node is nobody's gate, even when it is running
    assert GRAPH.gate("plant", (*everyone, "bridge")) == GRAPH.gate("plant", everyone)
    assert GRAPH.is_optional_endpoint("bridge") and GRAPH.is_optional_endpoint("bridge_tap")
    assert not GRAPH.is_optional_endpoint("scene_tap")


def test_every_row_names_a_graph_node_class_built_from_the_table():
    from pm5dof_graph.node import GraphNode

    for row in GRAPH.rows:
        cls = GRAPH.node_class(row.name)
        assert issubclass(cls, GraphNode), row.name
        assert list(inspect.signature(cls.__init__).parameters)[:3] == ["self", "graph", "name"], row.name
        declared = GRAPH.parameters(row.name)
        assert declared and all(isinstance(param, Param) for param in declared), row.name
        assert ("start_timeout" in {param.name for param in declared}) == (not row.optional), row.name  # a gate


def _rows():
    return [dataclasses.replace(row) for row in GRAPH.rows]


@pytest.mark.parametrize("change, message", [
    (lambda rows: rows + [NodeRow("echo", "m:C", (), BACKGROUND, publishes=("command",), subscribes=())],
     r"each topic needs exactly one publisher \(twice: \['command'\]"),
    (lambda rows: [dataclasses.replace(r, publishes=()) if r.name == "scene" else r for r in rows],
     r"none: \['scene', 'tracking_error'\]"),
    (lambda rows: [dataclasses.replace(r, subscribes=(*r.subscribes, "odometry")) if r.name == "fk" else r
                   for r in rows], r"fk names unknown topics \['odometry'\]"),
    (lambda rows: [dataclasses.replace(r, optional="view") if r.name == "fk" else r for r in rows],
     "fk: an optional node is off the loop"),
    (lambda rows: [dataclasses.replace(r, switch="with_fk") if r.name == "fk" else r for r in rows],
     "fk: a node of the loop cannot be left out"),
    (lambda rows: [dataclasses.replace(r, starts_run=True) if r.name == "trajectory" else r for r in rows],
     "exactly one node starts the run"),
    (lambda rows: rows + [dataclasses.replace(rows[0])], "a name is given twice"),
    (lambda rows: [dataclasses.replace(r, role="fast") if r.name == "fk" else r for r in rows],
     f"fk: role must be {LOOP!r} or {BACKGROUND!r}"),
])
def test_a_wrong_table_is_refused_saying_what_is_wrong(change, message):
    with pytest.raises(ValueError, match=message):
        Graph(change(_rows()))


def test_a_new_node_is_one_row():
    """A node added to the table (here a second reader of the per-sample streams) is counted by every gate it
    changes, without a change anywhere else."""
    rows = _rows() + [NodeRow("logger", "pm5dof_bag.recorder:RecorderNode", GRAPH.parameters("recorder"),
                              BACKGROUND, publishes=(), subscribes=PER_SAMPLE)]
    graph = Graph(rows)
    assert graph.present({})[-1] == "logger"
    assert graph.gate("plant", graph.present({}))[1]["leg_state"] == 4
    assert graph.gate("logger", graph.present({}))[0] == {topic: 1 for topic in PER_SAMPLE}


@pytest.mark.ros
def test_a_node_may_publish_and_read_only_the_topics_of_its_row():
    import rclpy

    from pm5dof_graph.node import GraphNode

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        class Probe(GraphNode):
            def __init__(self, graph, name):
                rclpy.node.Node.__init__(self, name, context=context)  # without the params files' parameters
                self.graph, self.row = graph, graph.row(name)

        node = Probe(GRAPH, "fk")
        try:
            assert node.publisher("estimate").topic_name == "/estimate"
            assert node.reader("leg_state", lambda data: None, newest=True).topic_name == "/leg_state"
            with pytest.raises(ValueError, match=r"node fk publishes estimate, not 'command'"):
                node.publisher("command")
            with pytest.raises(ValueError, match=r"node fk reads leg_state, diagnostics, not 'reference'"):
                node.reader("reference", lambda data: None)
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
