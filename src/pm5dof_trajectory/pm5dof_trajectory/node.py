"""The trajectory node: the leading signal on /pm5dof/reference, published ahead of need.

It publishes the references of samples 0 .. lead-1 at start and, each time the plant reports its progress
(/pm5dof/diagnostics, every 100 samples), tops them up to sample k + lead, so the controller never waits for
one and the trajectory costs the loop no message per sample; exactly one message per sample of the run.
The signal is checked against the workspace, the stroke, the conditioning and the force limit first.
"""
from __future__ import annotations

import sys

from pm5dof_plant import graph, wire
from pm5dof_plant.scenario import load_scenario
from pm5dof_plant.model import Mechanism, WorkspaceError
from pm5dof_plant.parameters import load_mechanism, load_plant

from .signals import load_signal
from .validation import check_trajectory

REFERENCE = graph.TOPICS["reference"][1]
SPECS = (
    graph.ParamSpec("scenario", "case2", "scenario of config/scenarios.yaml whose signal to play"),
    graph.ParamSpec("signal", "", "a signal of config/trajectories.yaml; empty: the scenario's"),
    graph.ParamSpec("omega", -1.0, "angular frequency (rad/s); negative: the signal's own", minimum=-1.0, maximum=1e6),
    graph.ParamSpec("duration", 10.0, "simulated seconds", minimum=0.001, maximum=3600.0),
    graph.ParamSpec("lead", 2000, "samples published ahead of the plant", minimum=200, maximum=5000),
    graph.WITH_RECORDER,
    graph.START_TIMEOUT,
    graph.MECHANISM_CONFIG,
)


class TrajectoryNode(graph.GraphNode):
    def __init__(self):
        super().__init__("trajectory", SPECS)
        p = self.params
        scenario = load_scenario(p["scenario"])
        self.signal = load_signal(p["signal"] or scenario.signal, omega=p["omega"] if p["omega"] >= 0 else None)
        _, _, integrator = load_plant()
        self.period_ns = int(round(integrator.sample_period * 1e9))
        self.sample_period = integrator.sample_period
        self.samples = int(round(p["duration"] / integrator.sample_period))
        mechanism = Mechanism(*load_mechanism(p["mechanism_config"] or None))
        try:
            check_trajectory(self.signal, mechanism, p["duration"], integrator.sample_period, integrator.force_limit)
        except WorkspaceError as exc:
            raise graph.ParameterError(f"trajectory refused: {exc}") from exc
        self.lead = p["lead"]
        self.publisher = self.create_publisher(graph.message_class(REFERENCE), graph.TOPICS["reference"][0],
                                               graph.STREAM_QOS)
        self.create_subscription(graph.message_class(graph.TOPICS["diagnostics"][1]), graph.TOPICS["diagnostics"][0],
                                 self.on_diagnostics, graph.LATCHED_QOS, raw=True)
        self.gate = graph.StartGate(self, graph.Readiness(self), timeout=p["start_timeout"],
                                    subscribers={graph.TOPICS["reference"][0]: 1 + int(p["with_recorder"])})
        self.published = 0

    def publish_until(self, end: int) -> None:
        while self.published < min(end, self.samples):
            k = self.published
            q, qd, qdd = self.signal.evaluate(k * self.sample_period)  # t_k exactly as the plant computes it
            self.publisher.publish(wire.encode(REFERENCE, dict(header=(k * self.period_ns, "base"), sample=k,
                                                               q=q, qd=qd, qdd=qdd)))
            self.published += 1

    def on_diagnostics(self, data: bytes) -> None:
        report = wire.decode(graph.TOPICS["diagnostics"][1], data)
        if report["status"] not in ("starting", "running"):
            self.done = True
        elif self.published:
            self.publish_until(report["sample"] + self.lead)

    def poll(self) -> None:
        if self.gate.poll() and self.published == 0:
            self.publish_until(self.lead)


def main(args=None) -> int:
    return graph.run_node(TrajectoryNode, args)


if __name__ == "__main__":
    sys.exit(main())
