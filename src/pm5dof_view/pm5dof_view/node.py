"""The scene node: the machine in 3D on /pm5dof/scene (visualization_msgs/MarkerArray) and the tracking error on
/pm5dof/tracking_error, at the display rate, recorded in every bag.

Off the loop's critical path: it reads reference, truth, estimate and command through subscriptions it takes
from itself at 50 Hz (a node no executor spins, so a 1 kHz message costs it no callback), makes the frames of
``pm5dof_view.frames`` and publishes them. The loop never waits for it; the recorder waits for its frames at the
end as it waits for every sample.
"""
from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.parameter import Parameter

from pm5dof_graph import codec, display, handshake, spin, status, topics
from pm5dof_graph.node import GraphNode
from pm5dof_graph.topics import DEFAULT_NAMESPACE
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import IntegratorParameters, mechanism_from_values

from .frames import Frames
from .messages import scene_bytes, tracking_error_bytes
from .node_parameters import PARAMETERS

TAKEN = ("reference", "truth", "estimate", "command")
TAKE_PERIOD = 0.02  # s of wall time between takes
END_GRACE = 2.0  # s after the plant's end that the last frames may wait for their estimate and command


class SceneNode(GraphNode):
    def __init__(self):
        super().__init__("scene", PARAMETERS)
        p = self.params
        period = IntegratorParameters.from_values(p).sample_period
        rate = p["display_rate"]
        self.frames = Frames(Mechanism(*mechanism_from_values(p)), display.frame_step(rate, period),
                             int(round(p["ahead"] / period)), p["path_points"], int(round(p["trail"] * rate)) + 1)
        # the subscriptions it takes from itself live on a node of their own, which no executor spins
        self.tap = Node("scene_tap", namespace=DEFAULT_NAMESPACE, enable_rosout=False,
                        start_parameter_services=False,
                        parameter_overrides=[Parameter("start_type_description_service", value=False)])
        self.taps = {name: self.tap.create_subscription(topics.message_class(topics.type_name(name)),
                                                        topics.topic_name(name), lambda _data: None,
                                                        topics.stream_qos(), raw=True)
                     for name in TAKEN}
        self.layouts = {name: codec.layout(topics.type_name(name)) for name in TAKEN}
        self.scene = self.create_publisher(topics.message_class(topics.type_name("scene")),
                                           topics.topic_name("scene"), topics.stream_qos())
        self.errors = self.create_publisher(topics.message_class(topics.type_name("tracking_error")),
                                            topics.topic_name("tracking_error"), topics.stream_qos())
        self.create_subscription(topics.message_class(topics.type_name("diagnostics")),
                                 topics.topic_name("diagnostics"), self.on_diagnostics, topics.latched_qos(), raw=True)
        self.gate = handshake.StartGate(self, handshake.Readiness(self), handshake.present(p["with_recorder"]),
                                        timeout=p["start_timeout"])
        self.create_timer(TAKE_PERIOD, self.take)
        self.ended, self.end_deadline, self.expected = False, None, None
        self.published = 0

    def take_all(self) -> int:
        """Take every message waiting on the tapped topics into the frames; how many were taken."""
        taken = 0
        for name in TAKEN:
            subscription = self.taps[name]
            type_name = topics.type_name(name)
            while True:
                with subscription.handle:
                    got = subscription.handle.take_message(subscription.msg_type, True)
                if got is None:
                    break
                taken += 1
                fields = codec.decode(type_name, got[0], self.layouts[name])
                if name == "reference":
                    self.frames.reference(fields["sample"], fields["q"])
                elif name == "truth":
                    self.frames.truth(fields["sample"], fields["header"][0], fields["q"])
                elif name == "estimate":
                    self.frames.estimate(fields["sample"], fields["q"], fields["valid"])
                else:
                    self.frames.command(fields["sample"], fields["controller"])
        return taken

    def take(self) -> None:
        if not self.gate.open:
            return
        self.take_all()
        self.publish(self.frames.ready())

    def publish(self, frames) -> None:
        for frame in frames:
            self.scene.publish(scene_bytes(frame))
            if frame.error is not None:
                self.errors.publish(tracking_error_bytes(frame))
            self.published += 1

    def on_diagnostics(self, data: bytes) -> None:
        report = self.decode("diagnostics", data)
        if status.ended(report["status"]) and not self.ended:
            self.ended, self.end_deadline = True, time.monotonic() + END_GRACE
            self.expected = display.frame_count(report["samples"], self.frames.step)

    def poll(self) -> None:
        self.gate.poll()
        if self.ended and not self.done:
            # the plant has ended: the messages of its last samples may still be on their way; once every frame's
            # truth, estimate and command are in (or after END_GRACE), every pending frame goes out
            self.take_all()
            self.publish(self.frames.ready())
            arrived = self.published + len(self.frames.pending) >= self.expected
            if (arrived and not self.frames.pending) or time.monotonic() > self.end_deadline:
                self.publish(self.frames.ready(final=True))
                self.done = True

    def close(self) -> None:
        self.tap.destroy_node()


def main(args=None) -> int:
    return spin.run_node(SceneNode, args)


if __name__ == "__main__":
    sys.exit(main())
