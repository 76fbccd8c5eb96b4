"""The signal kind ``hold``: the machine holds the scenario's initial pose (read without a scenario: the centre of
the configured region) for as long as the run lasts. A run of it takes jobs (``scripts/run.sh --signal hold``,
``scripts/pm5dof-job``): the trajectory node's job server runs each job's planned path from where the machine is
(``jobs.py``)."""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pm5dof_graph import plugins

from .signals import Signal, SignalContext


class HoldSignal(Signal):
    """q_d = the pose held, at rest."""

    kind = "hold"
    description = "hold a pose (the scenario's initial pose) and take jobs: scripts/pm5dof-job send FILE"
    parameters = ()

    def __init__(self, context: SignalContext, params: Mapping | None = None):
        plugins.own_values(type(self), params or {}, f"signal kind {self.kind!r}")
        self.name = context.name
        if context.initial_pose is not None:
            self.pose = np.asarray(context.initial_pose, dtype=float)
        else:  # read without a scenario: the centre of the configured region (config limits)
            limits = context.mechanism().limits
            self.pose = 0.5 * (limits.lower + limits.upper)

    def evaluate(self, t: float):
        return self.pose.copy(), np.zeros(5), np.zeros(5)

    def evaluate_many(self, times):
        count = len(np.atleast_1d(times))
        return np.tile(self.pose, (count, 1)), np.zeros((count, 5)), np.zeros((count, 5))

    def title(self) -> str:
        return f"signal {self.name!r} (hold {np.round(self.pose, 6).tolist()}, taking jobs)"
