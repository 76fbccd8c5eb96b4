"""Limb friction (section 5.3; the model is a shared decision, docs/model.md).

``Ff_i = Fc tanh(Ldot_i / vs) + Fv Ldot_i`` per limb. The plant evaluates it at the state inside every
integrator stage (symbolic.friction_expr); the controllers evaluate this numpy twin at the measured Ldot.
"""
from __future__ import annotations

import numpy as np

from .parameters import FrictionParameters


def limb_friction(length_rates, parameters: FrictionParameters) -> np.ndarray:
    """Friction force of each limb (N) at leg velocities ``length_rates`` (m/s)."""
    rates = np.asarray(length_rates, dtype=float)
    return parameters.coulomb * np.tanh(rates / parameters.smoothing_velocity) + parameters.viscous * rates
