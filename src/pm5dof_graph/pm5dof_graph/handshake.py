"""The start handshake: no node's first sample goes to subscribers that are not matched yet.

Each node publishes its name on ``ready`` (latched, in the graph's namespace) once the topics it needs are
matched (the counts come from the graph's table the node was handed: ``Graph.gate``); the plant starts sample 0
only when every node it waits for has said so.
"""
from __future__ import annotations

import time

from rclpy.node import Node

from . import lines
from .scheduling import enter_realtime
from .topics import READY, latched_qos, message_class, topic_name


class Readiness:
    """Announce this node's readiness, and (for the plant) collect the others'."""

    def __init__(self, node: Node):
        string = message_class(READY[1])
        self._node = node
        self._string = string
        self._publisher = node.create_publisher(string, READY[0], latched_qos())
        self.ready_nodes: set[str] = set()
        node.create_subscription(string, READY[0], lambda msg: self.ready_nodes.add(msg.data), latched_qos())

    def announce(self) -> None:
        self._publisher.publish(self._string(data=self._node.get_name()))


def graph_shortfall(node: Node, publishers: dict[str, int] | None = None,
                    subscribers: dict[str, int] | None = None) -> list[str]:
    """The topics (table names of ``topics.TOPICS``) that have fewer publishers / subscribers than required,
    each named as resolved in the node's namespace with the nodes that should be there (by the table of
    ``node.graph``); empty when all are."""
    graph = node.graph
    def count(name, kind):
        resolved = node.resolve_topic_name(topic_name(name))
        if kind == "publishers":
            return node.count_publishers(resolved)
        # an optional node (the live view's bridge) reads whatever it likes and is nobody's gate: its readers are
        # not counted, or a run with it would start before a reader it waits for has matched
        return sum(1 for info in node.get_subscriptions_info_by_topic(resolved)
                   if not graph.is_optional_endpoint(info.node_name))

    def behind(name, kind):  # the nodes that should be there, by the graph's table
        if kind == "publishers":
            expected = (graph.published_by[name],)
        else:
            expected = (*graph.subscribed_by[name], graph.recorder)
        return f": the {' or '.join(expected)} node"

    return [f"{node.resolve_topic_name(topic_name(t))} ({kind} {count(t, kind)}/{n}{behind(t, kind)})"
            for kind, required in (("publishers", publishers), ("subscribers", subscribers))
            for t, n in (required or {}).items() if count(t, kind) < n]


class StartGate:
    """Poll until the graph has what a node needs; then announce readiness once. Times out with a clear message.

    The nodes of the graph that run beside this one are those its parameter ``values`` leave in
    (``Graph.present``: the gate counts of the node's table are for them), or ``wait_for`` if given (a partial
    graph: a test's, a machine's driver beside one node); the node that starts the run (``readiness`` given)
    waits for each of them to report ready too."""

    def __init__(self, node: Node, values, readiness: Readiness | None = None, wait_for=(), timeout: float = 30.0):
        self.node = node
        self.readiness = readiness if readiness is not None else Readiness(node)
        name = node.get_name()
        present = tuple(wait_for) or node.graph.present(values)
        self.publishers, self.subscribers = node.graph.gate(name, present)
        self.nodes = tuple(other for other in present if other != name) if node.row.starts_run else ()
        self.deadline = time.monotonic() + timeout
        self.timeout = timeout
        self.open = False

    def poll(self) -> bool:
        """True once everything is there (and readiness has been announced)."""
        if self.open:
            return True
        short = graph_shortfall(self.node, self.publishers, self.subscribers)
        short += [f"node '{n}' to report ready" for n in self.nodes if n not in self.readiness.ready_nodes]
        if not short:
            self.open = True
            enter_realtime()  # the realtime loop's processes: SCHED_FIFO from here on (pm5dof_graph.scheduling)
            self.readiness.announce()
            print(lines.ready(self.node.get_name()), flush=True)  # the supervisor reads it (a start that hangs)
            return True
        if time.monotonic() > self.deadline:
            raise TimeoutError(f"{self.node.get_name()}: after {self.timeout:g} s still waiting for "
                               + ", ".join(short))
        return False

