"""Joint PD with gravity compensation: eq. 32 plus the leg forces that hold the platform at the desired pose.

    F = Kp (L_d - L) + Kv (Ldot_d - Ldot) + scale * G_L(q_d) + Ff

G_L(q_d) solves W(q_d)^T G_L = G(q_d) (``Mechanism.holding_forces``): the static part of the dynamic model alone,
at the reference, so it needs no forward kinematics. Why this law next: the paper's PD (eq. 32) carries the
weight of the 15 kg platform and the limbs on its position error, so it sags; the feedforward law (eq. 34) adds
the whole model. Gravity compensation is the step between them (the classic Takegaki-Arimoto law): the one model
term that acts at rest, with ``gravity_scale`` to see how much of the gap it closes, or how a wrong mass (0.9,
1.1) shows.
"""
from __future__ import annotations

import numpy as np

from pm5dof_control.laws import ControlLaw, Sample
from pm5dof_graph.params import Param


class GravityCompensatedPD(ControlLaw):
    """Joint PD (eq. 32) plus gravity compensation at the reference, W(q_d)^-T G(q_d)."""

    name = "pd_gravity"
    parameters = (
        Param("gravity_scale", default=1.0, minimum=0.0, maximum=2.0,
              description="how much of the model's gravity to compensate (0: the paper's PD; 1: all of it)"),
    )

    def compute(self, sample: Sample) -> np.ndarray:
        desired_lengths, desired_rates = self.mechanism.leg_state(sample.q_d, sample.qd_d)
        return (self.kp * (desired_lengths - sample.lengths) + self.kv * (desired_rates - sample.length_rates)
                + self.params["gravity_scale"] * self.mechanism.holding_forces(sample.q_d)
                + self.friction_compensation(sample.length_rates))
