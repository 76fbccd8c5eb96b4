"""Subscriptions a node takes from itself at its own rate instead of being called per message: on a second node
that no executor spins, so DDS keeps each reader's newest samples without waking Python
(measured here: 8x less CPU than a callback per message). The
scene node and the live view's bridge read the 1 kHz topics this way."""
from __future__ import annotations

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from . import topics
from .topics import DEFAULT_NAMESPACE


def best_effort(depth: int) -> QoSProfile:
    """A reader that never holds a writer back: best effort, the newest ``depth`` samples."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def _never_called(_message) -> None:
    raise AssertionError("the tap's node is never spun")


class Tap:
    """Raw subscriptions to topics of the table on the node ``<owner>_tap`` (in the owner's namespace, remapped
    as every node of the process is); ``take(name)`` returns the CDR bytes waiting on one, oldest first."""

    def __init__(self, owner: str):
        self.node = Node(f"{owner}_tap", namespace=DEFAULT_NAMESPACE, enable_rosout=False,
                         start_parameter_services=False,
                         parameter_overrides=[Parameter("start_type_description_service", value=False)])
        self.subscriptions = {}

    def subscribe(self, name: str, qos) -> None:
        """A reader of ``name``: no executor spins the tap's node, so its callback is never called (``take`` reads
        the bytes itself)."""
        type_name = topics.type_name(name)
        self.subscriptions[name] = self.node.create_subscription(
            topics.message_class(type_name), topics.topic_name(name), _never_called, qos)

    def unsubscribe(self, name: str) -> None:
        self.node.destroy_subscription(self.subscriptions.pop(name))

    def take(self, name: str) -> list[bytes]:
        subscription, taken = self.subscriptions[name], []
        while True:
            with subscription.handle:
                got = subscription.handle.take_message(subscription.msg_type, True)
            if got is None:
                return taken
            taken.append(got[0])

    def close(self) -> None:
        self.node.destroy_node()
