"""The excitation trajectory: a finite Fourier series per coordinate (signal kind ``fourier``) whose coefficients
minimise the condition number of the base regressor over one period, within the machine's limits.

The decision variables are the coefficients of harmonics 2 .. N; the first harmonic's follow from them so that
the series starts at rest (sum_l a_jl = 0, sum_l l b_jl = 0). Over ``SAMPLES`` instants of a period:

* the objective is log cond(Y_base), the base regressor (``base.BaseParameters``) stacked over the instants with
  each column scaled to unit norm (so the number does not depend on the parameters' units);
* the constraints, each with its margin (``Margins``): the pose within the configured region (Table 2, shrunk),
  every leg within its stroke, cond(W) below a share of ``limits.max_condition``, every leg's force (the model's
  inverse dynamics with friction) below a share of ``integrator.force_limit``, every leg's speed below
  ``leg_speed``.

Solved by scipy's SLSQP (sequential least squares programming: a smooth objective under smooth inequality
constraints, here about 40 variables and 20 constraint functions per instant), from several random feasible starts.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FrictionParameters
from pm5dof_trajectory.fourier import FourierSignal
from pm5dof_trajectory.signals import SignalContext

from .base import BaseParameters, base_parameters
from .regressor import Regressor

SAMPLES = 100  # instants of a period the objective and the constraints are evaluated at


@dataclass(frozen=True)
class Margins:
    """What the design leaves of each limit (shares of the limit, or absolute values)."""

    region: float = 0.9         # of the region's half width about its centre
    stroke: float = 0.02        # m inside [leg_length_min, l_total]
    condition: float = 0.5      # of limits.max_condition
    force: float = 0.5          # of integrator.force_limit (the feedback and the disturbance need the rest)
    leg_speed: float = 1.0      # m/s


@dataclass(frozen=True)
class Design:
    signal: FourierSignal
    condition: float          # cond of the scaled base regressor over a period, reached
    start_condition: float    # of the best random start
    iterations: int
    peak_force: float         # N, the largest leg force of the model over a period
    peak_leg_speed: float     # m/s


def signal_values(period: float, offset, sine, cosine, name: str = "identification") -> dict:
    """The trajectory node's values of a Fourier series (``signal.*``)."""
    return {"signal.name": name, "signal.kind": "fourier", "signal.period": float(period),
            "signal.offset": [float(v) for v in offset], "signal.sine": [float(v) for v in np.ravel(sine)],
            "signal.cosine": [float(v) for v in np.ravel(cosine)]}


def make_signal(period: float, offset, sine, cosine, name: str = "identification") -> FourierSignal:
    values = signal_values(period, offset, sine, cosine, name)
    params = {key.removeprefix("signal."): value for key, value in values.items()
              if key not in ("signal.name", "signal.kind")}
    return FourierSignal(SignalContext(name), params)


def _coefficients(variables: np.ndarray, harmonics: int) -> tuple[np.ndarray, np.ndarray]:
    """(a, b), each (5, harmonics), of harmonics 2..N's coefficients; the first's make the series start at rest."""
    free = variables.reshape(2, 5, harmonics - 1)
    orders = np.arange(2, harmonics + 1)
    sine = np.concatenate([-free[0].sum(axis=1, keepdims=True), free[0]], axis=1)
    cosine = np.concatenate([-(free[1] * orders).sum(axis=1, keepdims=True), free[1]], axis=1)
    return sine, cosine


class ExcitationProblem:
    """The design problem of one machine (its mechanism, friction model and force limit)."""

    def __init__(self, mechanism: Mechanism, friction: FrictionParameters, force_limit: float, period: float,
                 harmonics: int, offset=None, margins: Margins = Margins(), base: BaseParameters | None = None):
        if harmonics < 2:
            raise ValueError(f"an excitation needs at least 2 harmonics (the first keeps it at rest), got {harmonics}")
        self.mechanism, self.friction, self.force_limit = mechanism, friction, float(force_limit)
        self.period, self.harmonics, self.margins = float(period), int(harmonics), margins
        limits = mechanism.limits
        self.lower, self.upper = np.asarray(limits.lower, dtype=float), np.asarray(limits.upper, dtype=float)
        self.offset = 0.5 * (self.lower + self.upper) if offset is None else np.asarray(offset, dtype=float)
        self.regressor = Regressor(mechanism, friction.smoothing_velocity)
        self.base = base or base_parameters(mechanism, friction.smoothing_velocity)
        self.times = np.arange(SAMPLES) * self.period / SAMPLES
        half = margins.region * 0.5 * (self.upper - self.lower)
        centre = 0.5 * (self.upper + self.lower)
        self.box = centre - half, centre + half

    def signal(self, variables) -> FourierSignal:
        return make_signal(self.period, self.offset, *_coefficients(np.asarray(variables), self.harmonics))

    def condition(self, states) -> float:
        rows = self.base.columns(self.regressor.leg_forces(*states)).reshape(-1, len(self.base.kept))
        rows = rows / np.maximum(np.linalg.norm(rows, axis=0), 1e-300)
        singular = np.linalg.svd(rows, compute_uv=False)
        return float(singular[0] / singular[-1]) if singular[-1] > 0 else np.inf

    def constraints(self, states) -> tuple[np.ndarray, dict]:
        """Every constraint's slack (>= 0 where it holds), normalised by its limit; and the peaks."""
        poses, rates, accelerations = states
        lengths, jacobians, forces = self.mechanism.path_terms(poses, rates, accelerations)
        leg_rates = np.einsum("kij,kj->ki", jacobians, rates)
        forces = forces + self.friction.coulomb * np.tanh(leg_rates / self.friction.smoothing_velocity) \
            + self.friction.viscous * leg_rates
        width = self.upper - self.lower
        limits, margins = self.mechanism.limits, self.margins
        shortest, longest = limits.leg_length_min + margins.stroke, self.mechanism.parameters.l_total - margins.stroke
        singular = np.linalg.svd(jacobians, compute_uv=False)
        force_bound = margins.force * self.force_limit
        # each constraint's smallest slack over the instants (one value per coordinate, leg and kind of limit:
        # 31 constraints for the solver, not 31 per instant)
        slack = np.concatenate([
            ((poses - self.box[0]) / width).min(axis=0), ((self.box[1] - poses) / width).min(axis=0),
            ((lengths - shortest) / longest).min(axis=0), ((longest - lengths) / longest).min(axis=0),
            [1 - (singular[:, 0] / singular[:, -1]).max() / (margins.condition * limits.max_condition)],
            1 - np.abs(forces).max(axis=0) / force_bound, 1 - np.abs(leg_rates).max(axis=0) / margins.leg_speed])
        return slack, {"force": float(np.abs(forces).max()), "leg_speed": float(np.abs(leg_rates).max())}

    def states(self, variables):
        return self.signal(variables).evaluate_many(self.times)

    def _feasible(self, variables, factor: float = 0.995):
        """``variables`` scaled toward rest (the offset) by ``factor`` until every constraint holds (SLSQP ends
        within its tolerance of the active constraints, on either side)."""
        variables = np.asarray(variables, dtype=float)
        while self.constraints(self.states(variables))[0].min() < 0:
            variables = variables * factor
        return variables

    def design(self, starts: int = 4, iterations: int = 60, seed: int = 0, scale: float = 0.05,
               progress=None) -> Design:
        """The best of ``starts`` SLSQP runs from random feasible coefficients (velocity amplitudes of about
        ``scale`` m/s, rad/s, shrunk until feasible); ``progress(start, starts, condition)`` after each."""
        rng = np.random.default_rng(seed)
        size = 2 * 5 * (self.harmonics - 1)
        best = None
        for number in range(1, starts + 1):
            start = self._feasible(rng.normal(0.0, scale, size), 0.7)
            start_condition = self.condition(self.states(start))

            def objective(variables):
                return float(np.log(self.condition(self.states(variables))))

            result = minimize(objective, start, method="SLSQP",
                              constraints=[{"type": "ineq", "fun": lambda v: self.constraints(self.states(v))[0]}],
                              options={"maxiter": iterations, "ftol": 1e-6})
            variables = self._feasible(result.x)
            condition = self.condition(self.states(variables))
            if best is None or condition < best[0]:
                best = (condition, start_condition, variables, int(result.nit))
            if progress is not None:
                progress(number, starts, condition)
        condition, start_condition, variables, count = best
        _, peaks = self.constraints(self.states(variables))
        return Design(self.signal(variables), condition, start_condition, count, peaks["force"], peaks["leg_speed"])
