"""The start handshake: no node's first sample goes to subscribers that are not matched yet.

Each node publishes its name on ``ready`` (latched, in the graph's namespace) once the topics it needs are
matched; the plant starts sample 0 only when every node it waits for has said so.
"""
from __future__ import annotations

import time

from rclpy.node import Node

from .supervisor import enter_realtime
from .topics import PUBLISHED_BY, READY, SUBSCRIBED_BY, latched_qos, message_class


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
    """The topics (relative names, resolved in the node's namespace) that have fewer publishers / subscribers
    than required; empty when all are there."""
    def count(topic, kind):
        resolved = node.resolve_topic_name(topic)
        return node.count_publishers(resolved) if kind == "publishers" else node.count_subscribers(resolved)

    def behind(topic, kind):  # the nodes that should be there, by the graph's tables
        name = topic.rsplit("/", 1)[-1]
        if kind == "publishers":
            nodes = (PUBLISHED_BY[name],) if name in PUBLISHED_BY else ()
        else:
            nodes = (*SUBSCRIBED_BY[name], "recorder") if name in SUBSCRIBED_BY else ()
        return f": the {' or '.join(nodes)} node" if nodes else ""

    return [f"{node.resolve_topic_name(t)} ({kind} {count(t, kind)}/{n}{behind(t, kind)})"
            for kind, required in (("publishers", publishers), ("subscribers", subscribers))
            for t, n in (required or {}).items() if count(t, kind) < n]


class StartGate:
    """Poll until the graph has what a node needs; then announce readiness once. Times out with a clear message."""

    def __init__(self, node: Node, readiness: Readiness, publishers=None, subscribers=None, nodes=(),
                 timeout: float = 30.0):
        self.node, self.readiness = node, readiness
        self.publishers, self.subscribers, self.nodes = publishers or {}, subscribers or {}, tuple(nodes)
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
            enter_realtime()  # the realtime loop's processes: SCHED_FIFO from here on (pm5dof_graph.supervisor)
            self.readiness.announce()
            print(f"{self.node.get_name()}: ready", flush=True)  # the supervisor reads it (a start that hangs)
            return True
        if time.monotonic() > self.deadline:
            raise TimeoutError(f"{self.node.get_name()}: after {self.timeout:g} s still waiting for "
                               + ", ".join(short))
        return False
