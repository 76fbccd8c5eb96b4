"""The three control laws of the paper (eqs. 32-34), each a ``ControlLaw`` of one sample (``laws.LAWS`` names them).

``Ff`` is the friction model of docs/model.md evaluated at the measured leg velocities (when friction compensation
is on).
"""
from __future__ import annotations

import numpy as np

from .laws import ControlLaw, Sample


class JointPD(ControlLaw):
    """Eq. 32: F = Kp (L_d - L) + Kv (Ldot_d - Ldot), L_d and Ldot_d by inverse kinematics of q_d."""

    name = "pd"

    def compute(self, sample: Sample) -> np.ndarray:
        desired_lengths, desired_rates = self.mechanism.leg_state(sample.q_d, sample.qd_d)
        return self.kp * (desired_lengths - sample.lengths) + self.kv * (desired_rates - sample.length_rates)


class DynamicFeedforward(ControlLaw):
    """Eq. 34: F = W~^-T (M~ qdd_d + C~ qd_d + G~) + Kp (L_d - L) + Kv (Ldot_d - Ldot) + Ff, model at q_d."""

    name = "feedforward"

    def compute(self, sample: Sample) -> np.ndarray:
        desired_lengths, desired_rates = self.mechanism.leg_state(sample.q_d, sample.qd_d)
        feedforward = self.mechanism.inverse_dynamics(sample.q_d, sample.qd_d, sample.qdd_d)
        return (feedforward + self.kp * (desired_lengths - sample.lengths)
                + self.kv * (desired_rates - sample.length_rates) + self.friction_compensation(sample.length_rates))


class ComputedTorque(ControlLaw):
    """Eq. 33: F = W^-T (M^ (qdd_d + Kp e + Kv edot) + C^ qd^ + G^) + Ff, e = q_d - q^, model at the estimate."""

    name = "computed_torque"
    needs_estimate = True

    def compute(self, sample: Sample) -> np.ndarray:
        if sample.q_hat is None or sample.qd_hat is None:
            raise ValueError("computed torque needs the forward-kinematics estimate (q_hat, qd_hat)")
        acceleration = sample.qdd_d + self.kp * (sample.q_d - sample.q_hat) + self.kv * (sample.qd_d - sample.qd_hat)
        return (self.mechanism.inverse_dynamics(sample.q_hat, sample.qd_hat, acceleration)
                + self.friction_compensation(sample.length_rates))
