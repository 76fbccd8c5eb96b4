"""The identification model: the base parameters the samples are fitted in, and the mechanism values they realise.

The inertial base parameters are ``base.BaseParameters``' (nine: ``J1 + J2`` and the standard ones that act
alone). Friction is per leg (``Fc1 .. Fc5``, ``Fv1 .. Fv5``) or shared by the legs (``Fc``, ``Fv``: the model of
docs/model.md, and what the controller's model takes); ``friction_mode`` says which.

A base estimate is realised as Table 1 values (``realise``) with the values the data cannot tell kept at the
nominal model's: e1 (the sleeve's CoM; its mass follows from m1 e1), the split of ``J1 + J2`` between the sleeve and
the screw (Jc1 kept, unless the sum leaves less than it), H and the geometry. Each value's standard deviation comes
from the estimate's covariance through the Jacobian of the realisation (first order).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FRICTION, LIMITS, MECHANISM, FrictionParameters

from . import data
from .base import BaseParameters, base_parameters
from .regressor import INERTIAL, LEGS, PARAMETERS, Regressor, standard_values

FRICTION_MODES = ("shared", "per-leg")
MECHANISM_VALUES = ("m1", "m2", "e2", "Jc1", "Jc2", "m3", "e3", "Ixx", "Iyy", "Izz")


def node_model(files, node: str) -> tuple[Mechanism, FrictionParameters]:
    """The mechanism and the friction model that ``node`` (``controller``: the model it controls with; ``plant``: the
    machine) sees in the params files ``files``."""
    from pm5dof_graph.params import load_values

    values = load_values(MECHANISM + LIMITS + FRICTION, files, node=node)
    return Mechanism.from_values(values), FrictionParameters.from_values(values)


@dataclass(frozen=True)
class Realised:
    mechanism: dict      # Table 1 name -> value
    friction: dict       # coulomb, viscous (shared), or per leg lists
    std: dict            # name -> standard deviation, for both


class Identification:
    """Rows of the stacked base regressor of a nominal mechanism's geometry, and the way back to its values."""

    def __init__(self, mechanism: Mechanism, smoothing_velocity: float, friction_mode: str = "shared",
                 base: BaseParameters | None = None):
        if friction_mode not in FRICTION_MODES:
            raise ValueError(f"friction must be one of {', '.join(FRICTION_MODES)}, got {friction_mode!r}")
        self.mechanism, self.friction_mode = mechanism, friction_mode
        self.regressor = Regressor(mechanism, smoothing_velocity)
        self.base = base or base_parameters(mechanism, smoothing_velocity)
        inertial_rows = [i for i, j in enumerate(self.base.kept) if j < len(INERTIAL)]
        self._inertial = self.base.combination[inertial_rows][:, :len(INERTIAL)]
        self._inertial_kept = [self.base.kept[i] for i in inertial_rows]
        inertial_names = tuple(self.base.names[i] for i in inertial_rows)
        friction_names = ("Fc", "Fv") if friction_mode == "shared" else PARAMETERS[len(INERTIAL):]
        self.names = inertial_names + friction_names

    def samples(self, run, forces: str = "applied", cutoff: float = data.CUTOFF, decimation: int = data.DECIMATION,
                delay="auto") -> "data.Samples":
        """A recorded run's samples (``data.read_samples``), shifted by its latency: ``delay`` samples, or with
        ``auto`` the one ``data.best_delay`` finds."""
        samples = data.read_samples(run, self.mechanism, forces, cutoff, decimation)
        if delay == "auto":
            return data.best_delay(samples, self.leg_rows)[0]
        return samples.shifted(int(delay))

    def rows(self, poses, rates, accelerations) -> np.ndarray:
        """The stacked base regressor (5 n, len(names)), sample-major, leg-minor."""
        return self.leg_rows(poses, rates, accelerations).reshape(-1, len(self.names))

    def leg_rows(self, poses, rates, accelerations) -> np.ndarray:
        """The base regressor of each sample (n, 5, len(names))."""
        full = self.regressor.leg_forces(poses, rates, accelerations)
        inertial = full[:, :, self._inertial_kept]
        friction = full[:, :, len(INERTIAL):]
        if self.friction_mode == "shared":
            friction = np.stack([friction[:, :, :LEGS].sum(axis=2), friction[:, :, LEGS:].sum(axis=2)], axis=2)
        return np.concatenate([inertial, friction], axis=2)

    def values_of(self, mechanism: Mechanism, friction: FrictionParameters) -> np.ndarray:
        """The base parameters of a known mechanism and friction model (the truth a test compares with)."""
        standard = standard_values(mechanism, friction)
        inertial = self._inertial @ standard[:len(INERTIAL)]
        if self.friction_mode == "shared":
            return np.concatenate([inertial, [friction.coulomb, friction.viscous]])
        return np.concatenate([inertial, standard[len(INERTIAL):]])

    def _realise_values(self, beta) -> dict:
        b = dict(zip(self.names, np.asarray(beta, dtype=float), strict=True))
        nominal = self.mechanism.parameters
        e1, height = nominal.e1, nominal.H
        m1 = b["m1e1"] / e1
        m2 = b["m2"]
        e2 = b["m2e2"] / m2
        rest = b["J1 + J2"] - m1 * e1 ** 2 - m2 * e2 ** 2          # Jc1 + Jc2
        if rest >= nominal.Jc1:
            jc1, jc2 = nominal.Jc1, rest - nominal.Jc1
        else:  # less than Table 1's sleeve alone: split as Table 1 does
            share = nominal.Jc1 / (nominal.Jc1 + nominal.Jc2)
            jc1, jc2 = share * rest, (1 - share) * rest
        m3 = b["m3"]
        offset = b["MZ3"] / m3                                      # e3 H
        values = {"m1": m1, "m2": m2, "e2": e2, "Jc1": jc1, "Jc2": jc2, "m3": m3, "e3": offset / height,
                  "Ixx": b["XX3"] - m3 * offset ** 2, "Iyy": b["YY3"] - m3 * offset ** 2, "Izz": b["ZZ3"]}
        if self.friction_mode == "shared":
            values.update(coulomb=b["Fc"], viscous=b["Fv"])
        else:
            values.update({f"coulomb{i}": b[f"Fc{i}"] for i in range(1, LEGS + 1)})
            values.update({f"viscous{i}": b[f"Fv{i}"] for i in range(1, LEGS + 1)})
        return values

    def realise(self, beta, covariance) -> Realised:
        """Table 1 values of a base estimate, with standard deviations."""
        beta = np.asarray(beta, dtype=float)
        values = self._realise_values(beta)
        names = list(values)
        jacobian = np.zeros((len(names), len(beta)))
        for j in range(len(beta)):
            step = 1e-6 * max(abs(beta[j]), 1e-3)
            up, down = beta.copy(), beta.copy()
            up[j] += step
            down[j] -= step
            high, low = self._realise_values(up), self._realise_values(down)
            jacobian[:, j] = [(high[name] - low[name]) / (2 * step) for name in names]
        std = np.sqrt(np.clip(np.diag(jacobian @ covariance @ jacobian.T), 0, None))
        mechanism = {name: values[name] for name in MECHANISM_VALUES}
        friction = {name: values[name] for name in names if name not in MECHANISM_VALUES}
        return Realised(mechanism, friction, dict(zip(names, std, strict=True)))
