"""Joint PID: eq. 32 plus an integral of each leg's length error, clamped against wind-up.

    F = Kp (L_d - L) + Kv (Ldot_d - Ldot) + clamp(Ki * sum_k (L_d - L)_k T, +-integral_limit)

A law with state: the integral starts at zero whenever the law is activated (the run's start, or a switch to it:
``on_activate``) and is dropped when the controller switches away (``on_deactivate``), so that a run with it is
as reproducible as one without, and a switch away and back starts it afresh.
"""
from __future__ import annotations

import numpy as np

from pm5dof_control.laws import ControlLaw, Sample
from pm5dof_graph.params import Param


class JointPID(ControlLaw):
    """Joint PD (eq. 32) plus a clamped integral of the leg-length error (state reset on every activation)."""

    name = "pid"
    parameters = (
        Param("ki", default=200000.0, minimum=0.0, description="integral gain Ki (N/(m s))"),
        Param("integral_limit", default=2000.0, positive=True,
              description="the integral term's largest force on a leg (N): anti-windup"),
    )

    def on_activate(self, sample: Sample) -> None:
        self.integral = np.zeros(5)  # the accumulated Ki * error * T, N

    def on_deactivate(self) -> None:
        self.integral = None

    def compute(self, sample: Sample) -> np.ndarray:
        desired_lengths, desired_rates = self.mechanism.leg_state(sample.q_d, sample.qd_d)
        error = desired_lengths - sample.lengths
        limit = self.params["integral_limit"]
        self.integral = np.clip(self.integral + self.params["ki"] * error * self.context.sample_period, -limit, limit)
        return self.kp * error + self.kv * (desired_rates - sample.length_rates) + self.integral
