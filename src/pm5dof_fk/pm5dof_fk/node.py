"""The forward-kinematics node: /pm5dof/leg_state -> /pm5dof/estimate.

For each measured sample it estimates q^ from the leg lengths (``method``, by default the network of section 5.1),
the velocity qd^ = W(q^)^-1 Ldot, and publishes them stamped with the sample's time. A sample the network flags
as outside its region is solved by Newton's method instead (``fallback``): its message says ``source: newton``,
and the node's exit line and the run's summary count them.
"""
from __future__ import annotations

import sys
import time

from pm5dof_plant import graph, wire
from pm5dof_plant.scenario import load_scenario
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import load_mechanism

from .estimators import DEFAULT_METHOD, METHODS, make_estimator
from .model_file import ModelFileError

SPECS = (
    graph.ParamSpec("method", DEFAULT_METHOD, "forward-kinematics estimator", choices=METHODS),
    graph.ParamSpec("fallback", True, "dnn: a sample the network flags as outside its region is solved by Newton's "
                    "method instead (false: the flagged answer goes out marked invalid)"),
    graph.ParamSpec("tolerance", 1e-5, "Newton (and the dnn's fallback): stop when the step is below this (m, rad)",
                    minimum=1e-15, maximum=1e-2),
    graph.ParamSpec("scenario", "case2", "scenario whose initial pose seeds the first Newton solve"),
    graph.ParamSpec("model", "", "dnn, hybrid: path of the model file; empty: the shipped one"),
    graph.ParamSpec("mirror", True, "dnn, hybrid: average the network on the legs and on their mirror image "
                    "(the mechanism's y-z symmetry); false: one evaluation, as the paper"),
    graph.mode_spec("lockstep: answer every sample; realtime: only the newest"),
    graph.WITH_RECORDER,
    graph.START_TIMEOUT,
    graph.MECHANISM_CONFIG,
)
LEG_STATE = graph.TOPICS["leg_state"][1]
ESTIMATE = graph.TOPICS["estimate"][1]


class FkNode(graph.GraphNode):
    def __init__(self):
        super().__init__("fk", SPECS)
        p = self.params
        self.mechanism = Mechanism(*load_mechanism(p["mechanism_config"] or None))
        newton = {"tolerance": p["tolerance"], "initial_guess": load_scenario(p["scenario"]).initial_pose}
        options = {"newton": newton,
                   "dnn": {"model_path": p["model"] or None, "mirror": p["mirror"], "fallback": p["fallback"], **newton},
                   "hybrid": {"model_path": p["model"] or None, "mirror": p["mirror"]}}[p["method"]]
        try:
            self.estimator = make_estimator(p["method"], self.mechanism, **options)
        except ModelFileError as exc:
            raise graph.ParameterError(f"fk: method '{p['method']}' needs a model: {exc}") from exc
        except ValueError as exc:  # a mechanism without the mirror symmetry
            raise graph.ParameterError(f"fk: {exc}") from exc
        self.method = p["method"]
        self.publisher = self.create_publisher(graph.message_class(ESTIMATE), graph.TOPICS["estimate"][0],
                                               graph.STREAM_QOS)
        self.create_subscription(graph.message_class(LEG_STATE), graph.TOPICS["leg_state"][0], self.on_leg_state,
                                 graph.STREAM_QOS if p["mode"] == "lockstep" else graph.NEWEST_QOS, raw=True)
        self.gate = graph.StartGate(self, graph.Readiness(self), timeout=p["start_timeout"],
                                    publishers={graph.TOPICS["leg_state"][0]: 1},
                                    subscribers={graph.TOPICS["estimate"][0]: 1 + int(p["with_recorder"])})
        self.published = 0   # samples answered so far
        self.warned = False
        self.end = None      # (samples of the run, deadline) once the plant has finished
        self.create_subscription(graph.message_class(graph.TOPICS["diagnostics"][1]), graph.TOPICS["diagnostics"][0],
                                 self.on_diagnostics, graph.LATCHED_QOS, raw=True)

    def on_leg_state(self, data: bytes) -> None:
        message = wire.decode(LEG_STATE, data)
        q, qd, gamma, error = self.estimator.estimate(message["length"], message["velocity"])
        if error and not self.warned:
            # no solution near the last one (the plant left the workspace): the last estimate goes out marked
            # invalid rather than the node dying; the plant's own checks stop such a run
            self.get_logger().error(f"sample {message['sample']}: {error}")
            self.warned = True
        self.publisher.publish(wire.encode(ESTIMATE, dict(
            header=message["header"], sample=message["sample"], q=q, qd=qd, gamma=gamma,
            source=self.estimator.source, valid=bool(self.estimator.valid),
            iterations=int(self.estimator.iterations))))
        self.published = message["sample"] + 1

    def close(self) -> None:
        if self.method == "dnn":
            print(f"fk: {self.published} samples, {self.estimator.fallbacks} answered by the Newton fallback", flush=True)

    def on_diagnostics(self, data: bytes) -> None:
        report = wire.decode(graph.TOPICS["diagnostics"][1], data)
        if report["status"] not in ("starting", "running") and self.end is None:
            # the plant is done; finish the samples still queued (a law that does not wait for the estimate
            # lets the plant run ahead), then stop
            self.end = (report["samples"], time.monotonic() + 10.0)

    def poll(self) -> None:
        self.gate.poll()
        if self.end is not None:
            samples, deadline = self.end
            self.done = self.published >= samples or time.monotonic() > deadline


def main(args=None) -> int:
    return graph.run_node(FkNode, args)


if __name__ == "__main__":
    sys.exit(main())
