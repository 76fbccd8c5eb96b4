"""The trajectory node: the leading signal on /pm5dof/reference, published ahead of need.

It publishes the references of samples 0 .. lead-1 at start and, each time the plant reports its progress
(/pm5dof/diagnostics, every 100 samples), tops them up to sample k + lead, so the controller never waits for
one and the trajectory costs the loop no message per sample; exactly one message per sample of the run.
The signal is checked against the workspace, the stroke, the conditioning and the force limit first (unless the
launcher's pre-flight has: ``preflight_checked``).
"""
from __future__ import annotations

from pm5dof_graph import handshake, messages, status
from pm5dof_graph.node import GraphNode, ParameterError
from pm5dof_plant.model import Mechanism, WorkspaceError
from pm5dof_plant.parameters import IntegratorParameters

from .hold import HoldSignal
from .signals import signal_from_values
from .validation import check_trajectory


class TrajectoryNode(GraphNode):
    def __init__(self, graph, name: str = "trajectory"):
        super().__init__(graph, name)
        p = self.params
        self.signal = signal_from_values(p)
        integrator = IntegratorParameters.from_values(p)
        self.period_ns = integrator.sample_period_ns
        self.sample_period = integrator.sample_period
        self.samples = int(round(p["duration"] / integrator.sample_period))
        mechanism = Mechanism.from_values(p)
        if not p["preflight_checked"]:
            try:
                check_trajectory(self.signal, mechanism, p["duration"], integrator.sample_period,
                                 integrator.force_limit)
            except WorkspaceError as exc:
                raise ParameterError(f"trajectory refused: {exc}") from exc
        self.lead = p["lead"]
        self.references = self.publisher("reference")
        self.job_events = self.publisher("jobs")  # in every run: the recorder's gate waits for each stream's publisher
        self.reader("diagnostics", self.on_diagnostics)
        self.published = 0
        self.jobs = None
        if isinstance(self.signal, HoldSignal):  # a run that takes jobs: the action server (job_server.py)
            from .job_server import JobServer

            self.jobs = JobServer(self, self.signal.pose)
            self.linger = 1.0  # the results of the jobs the run's end aborts reach their clients
        self.gate = handshake.StartGate(self, p, timeout=p["start_timeout"])

    def publish_until(self, end: int) -> None:
        while self.published < min(end, self.samples):
            k = self.published
            t = k * self.sample_period  # t_k exactly as the plant computes it
            q, qd, qdd = self.signal.evaluate(t) if self.jobs is None else self.jobs.reference(t)
            self.send(self.references, "reference", messages.reference(k, self.period_ns, q, qd, qdd))
            self.published += 1

    def on_diagnostics(self, data: bytes) -> None:
        report = self.decode("diagnostics", data)
        if status.ended(report["status"]):
            if self.jobs is not None:
                self.jobs.abort_all(f"the run ended ({report['reason'] or 'its duration'}) before the job did")
            self.done = True
        elif self.published:
            self.publish_until(report["sample"] + self.lead)

    def poll(self) -> None:
        if self.gate.poll() and self.published == 0:
            self.publish_until(self.lead)
