"""The forward-kinematics node: /pm5dof/leg_state -> /pm5dof/estimate.

For each measured sample it estimates q^ from the leg lengths (``method``, by default the network of section 5.1),
the velocity qd^ = W(q^)^-1 Ldot, and publishes them stamped with the sample's time. A sample the network flags
as outside its region is solved by Newton's method instead (``fallback``): its message says ``source: newton``,
and the node's exit line and the run's summary count them.
"""
from __future__ import annotations

import time

from pm5dof_graph import handshake, messages, status
from pm5dof_graph.node import GraphNode, ParameterError
from pm5dof_plant.parameters import sample_period_ns

from .estimators import estimator_from_values
from .model_file import ModelFileError


class FkNode(GraphNode):
    def __init__(self, graph, name: str = "fk"):
        super().__init__(graph, name)
        p = self.params
        try:
            self.estimator = estimator_from_values(p)
        except ModelFileError as exc:
            raise ParameterError(f"{name}: method '{p['method']}' needs a model: {exc}") from exc
        except ValueError as exc:  # a mechanism without the mirror symmetry
            raise ParameterError(f"{name}: {exc}") from exc
        self.method = p["method"]
        self.period_ns = sample_period_ns(p["integrator.sample_period"])
        self.estimates = self.publisher("estimate")
        self.reader("leg_state", self.on_leg_state, newest=p["mode"] == "realtime")
        self.gate = handshake.StartGate(self, p, timeout=p["start_timeout"])
        self.published = 0   # samples answered so far
        self.warned = False
        self.end = None      # (samples of the run, deadline) once the plant has finished
        self.reader("diagnostics", self.on_diagnostics)

    def on_leg_state(self, data: bytes) -> None:
        message = self.decode("leg_state", data)
        started = self.probe.start()
        answer = self.estimator.estimate(message["length"], message["velocity"])
        self.probe.stop("compute", "estimate", message["sample"], started)
        if answer.error and not self.warned:
            # no solution near the last one (the plant left the workspace): the last estimate goes out marked
            # invalid rather than the node dying; the plant's own checks stop such a run
            self.get_logger().error(f"sample {message['sample']}: {answer.error}")
            self.warned = True
        self.send(self.estimates, "estimate", messages.estimate(message["sample"], self.period_ns, answer))
        self.published = message["sample"] + 1

    def close(self) -> None:
        if self.method == "dnn":
            print(f"fk: {self.published} samples, {self.estimator.fallbacks} answered by the Newton fallback",
                  flush=True)

    def on_diagnostics(self, data: bytes) -> None:
        report = self.decode("diagnostics", data)
        if status.ended(report["status"]) and self.end is None:
            # the plant is done; finish the samples still queued (a law that does not wait for the estimate
            # lets the plant run ahead), then stop
            self.end = (report["samples"], time.monotonic() + 10.0)

    def poll(self) -> None:
        self.gate.poll()
        if self.end is not None:
            samples, deadline = self.end
            self.done = self.published >= samples or time.monotonic() > deadline
