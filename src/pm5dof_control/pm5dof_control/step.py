"""One sample of the controller: the controller node and the plain loop run this same step.

Sample k: the law due by the schedule (``due``; a switch is applied by the caller: the node through its
``controller`` parameter, as a live switch, the plain loop directly), then the law's input assembled from the
reference of t_k, the measured legs and, for a law that asks for it (``needs_estimate``), the FK estimate, and the
active law's command (``compute``: ``laws.ActiveLaw.compute``, which activates a law at its first sample and says
what is wrong with a command the plant will refuse).
"""
from __future__ import annotations

import numpy as np

from .laws import ActiveLaw, LawSchedule, Sample


class ControllerStep:
    """The active law and its schedule, a sample at a time (``period``: the sample period, s)."""

    def __init__(self, active: ActiveLaw, schedule: LawSchedule, period: float):
        self.active, self.schedule, self.period = active, schedule, period

    @property
    def law(self):
        return self.active.law

    @property
    def needs_estimate(self) -> bool:
        return self.active.law.needs_estimate

    def due(self, k: int) -> str | None:
        """The law the schedule switches to at sample k, if any."""
        return self.schedule.due(k)

    def compute(self, k: int, reference, lengths: np.ndarray, rates: np.ndarray,
                estimate: tuple | None = None) -> tuple[np.ndarray, str | None]:
        """(the command of sample k, what is wrong with it or None) from ``reference`` (q_d, qd_d, qdd_d at t_k),
        the measured legs and ``estimate`` ((q^, qd^), seen only by a law that asks for it)."""
        q_d, qd_d, qdd_d = reference
        sample = Sample(q_d, qd_d, qdd_d, lengths, rates, t=k * self.period, k=k)
        if estimate is not None and self.needs_estimate:
            sample.q_hat, sample.qd_hat = estimate
        return self.active.compute(sample)
