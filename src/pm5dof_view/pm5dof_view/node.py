"""The scene node: the machine in 3D on /pm5dof/scene (visualization_msgs/MarkerArray) and the tracking error on
/pm5dof/tracking_error, at the display rate, recorded in every bag.

Off the loop's critical path and nearly free to it: truth, the estimate and the command reach it through
best-effort subscriptions that keep only the newest message, on a node no executor spins, taken ``display_rate``
times a second of wall time (DDS keeps the newest sample without waking Python: measured here at
8x less CPU than a callback per message). Each take of a new truth sample makes a frame
(``pm5dof_view.frames``) with the newest estimate and command. The path ahead and the tracking error come from the
trajectory node's own signal: at start the node asks the trajectory node for its ``signal.*`` and ``scenario.*``
values (its parameter service) and builds the same signal (``signal_from_values``), whatever params files or
plug-in chose it. When the plant reports the end, a last frame is made at the last sample; the recorder waits for
it.
"""
from __future__ import annotations

import time

from pm5dof_graph import codec, handshake, nodes, status, topics
from pm5dof_graph.node import GraphNode, ParameterError
from pm5dof_graph.parameter_client import ParameterClient, native_value
from pm5dof_graph.tap import Tap, best_effort
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import IntegratorParameters
from pm5dof_trajectory.hold import HoldSignal
from pm5dof_trajectory.signals import signal_from_values

from .frames import Frames
from .messages import scene_bytes, tracking_error_bytes

SIGNAL_PREFIXES = ("signal", "scenario")  # the trajectory node's values its signal is built from
END_GRACE = 2.0  # s after the plant's end that its last truth may take to arrive


class SceneNode(GraphNode):
    def __init__(self, graph, name: str = "scene"):
        super().__init__(graph, name)
        p = self.params
        self.taken = nodes.streams(self.row.subscribes)  # truth, the estimate, the command
        self.period = IntegratorParameters.from_values(p).sample_period
        self.mechanism = Mechanism.from_values(p)
        self.frames = None  # once the trajectory node's signal is known
        self.tap = Tap(name)  # the subscriptions it takes from itself, newest only
        for topic in self.taken:
            self.tap.subscribe(topic, best_effort(1))
        self.layouts = {topic: codec.layout(topics.type_name(topic)) for topic in self.taken}
        self.scene = self.publisher("scene")
        self.errors = self.publisher("tracking_error")
        self.reader("diagnostics", self.on_diagnostics)
        signal_node = graph.published_by["reference"]  # the node of the signal, by the table
        self.signal_node = ParameterClient(self, f"{self.get_namespace().rstrip('/')}/{signal_node}")
        self.asked = None  # the pending call: the names, then their values
        self.gate = handshake.StartGate(self, p, timeout=p["start_timeout"])
        self.create_timer(1.0 / p["display_rate"], self.take)
        self.newest = {topic: None for topic in self.taken}
        self.drawn = -1  # the sample of the last frame
        self.published = 0
        self.last_sample, self.end_deadline = None, None  # once the plant has reported its end

    # ------------------------------------------------------------------ start: the trajectory node's signal
    def ask_for_signal(self) -> None:
        if self.asked is None:
            if self.signal_node.ready():
                self.asked = ("list", self.signal_node.list(SIGNAL_PREFIXES))
            return
        kind, future = self.asked
        if not future.done():
            return
        if kind == "list":
            self.asked = ("get", self.signal_node.get(future.result()))
            return
        values = {name: native_value(value) for name, value in future.result().items()}
        try:
            signal = signal_from_values(values)
        except (ValueError, KeyError) as exc:
            raise ParameterError(f"{self.get_name()}: cannot build the trajectory node's signal ({exc})") from exc
        p = self.params
        if isinstance(signal, HoldSignal):  # a run that takes jobs: each job's path, planned again from its events
            import tempfile

            from pm5dof_trajectory.jobs import JobReplay

            signal = JobReplay(signal.pose, p, self.period, tempfile.mkdtemp(prefix="pm5dof_scene_jobs_"))
            self.reader("jobs", self.on_job)
        self.frames = Frames(self.mechanism, signal, self.period, p["ahead"], p["path_points"],
                             int(round(p["trail"] * p["display_rate"])) + 1, p["duration"])

    def on_job(self, data: bytes) -> None:
        """A job's event: its path joins the replay the path ahead and the tracking error are drawn from."""
        self.frames.signal.apply(self.decode("jobs", data))

    def poll(self) -> None:
        if self.frames is None:
            self.ask_for_signal()
            return
        self.gate.poll()
        if self.last_sample is not None:
            # the plant has ended: its last truth may still be on its way; draw it, then stop
            self.take_newest()
            self.draw()
            if self.drawn >= self.last_sample or time.monotonic() > self.end_deadline:
                self.done = True

    # ------------------------------------------------------------------ frames
    def take_newest(self) -> None:
        for name in self.taken:
            for data in self.tap.take(name):  # the history keeps one
                self.newest[name] = codec.decode(topics.type_name(name), data, self.layouts[name])

    def take(self) -> None:
        if self.frames is None or not self.gate.open or self.done or self.last_sample is not None:
            return
        self.take_newest()
        self.draw()

    def draw(self) -> None:
        truth = self.newest["truth"]
        if truth is None or truth["sample"] <= self.drawn:
            return
        estimate, command = self.newest["estimate"], self.newest["command"]
        frame = self.frames.make(truth["sample"], truth["header"][0], truth["q"],
                                 None if estimate is None else estimate["q"],
                                 True if estimate is None else estimate["valid"],
                                 "" if command is None else command["controller"])
        self.scene.publish(scene_bytes(frame))
        self.errors.publish(tracking_error_bytes(frame))
        self.drawn = frame.sample
        self.published += 1

    def on_diagnostics(self, data: bytes) -> None:
        report = self.decode("diagnostics", data)
        if status.ended(report["status"]) and self.last_sample is None:
            self.last_sample, self.end_deadline = report["samples"] - 1, time.monotonic() + END_GRACE

    def close(self) -> None:
        self.tap.close()
