"""The estimators of the base parameters from stacked samples: ``F = Y_base beta + e``.

* ``ols``: ordinary least squares; covariance ``s^2 (A^T A)^-1``, s^2 the residuals' variance.
* ``wls``: weighted, each leg's rows by the inverse of that leg's residual standard deviation in the OLS fit (the
  legs differ in how much noise and disturbance reach them); covariance ``(A^T S^-2 A)^-1``.
* ``iv``: instrumental variables (IDIM-IV): under feedback the disturbance that moves the measured motion is in the
  force's residual too, so ``Y`` of the measured states is correlated with the residual and least squares is
  biased. The instruments ``Z = Y_base`` of the reference (q_d, qd_d, qdd_d), close to ``Y`` and uncorrelated with
  the noise, give ``beta = (Z^T S^-2 A)^-1 Z^T S^-2 F``; covariance ``(Z^T S^-2 A)^-1 Z^T S^-2 Z (A^T S^-2 Z)^-1``,
  weights as wls.

Physical consistency (``consistent``): masses, inertias and friction coefficients not negative, and each body's
inertia at least what its first moment needs (``XX3 m3 >= MZ3^2``: ``Ixx >= 0``; ``J1 + J2 >= m1e1 e1 + m2e2^2 / m2``:
``Jc1 + Jc2 >= 0`` with Table 1's e1). Where the estimate breaks one, the weighted least-squares objective is
minimised under them by scipy's SLSQP, from the estimate: a handful of smooth inequality constraints on about a dozen
parameters, which it solves exactly; an SDP solver (the pseudo-inertia LMIs) would add a dependency for the same
constraints, since every body here is described by a mass, one first moment and principal inertias.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize

ESTIMATORS = ("ols", "wls", "iv")
MAX_CONDITION = 1e4   # of the column-scaled stacked regressor: beyond it a run does not excite the parameters
RESOLVED = 1e-3       # a column closer than this (relative) to the span of the others is not resolved


@dataclass(frozen=True)
class Estimate:
    names: tuple[str, ...]
    values: np.ndarray
    covariance: np.ndarray
    estimator: str
    leg_residual_std: np.ndarray      # N, per leg
    condition: float                  # of the column-scaled stacked regressor
    rows: int
    constrained: tuple[str, ...] = ()  # the consistency constraints that were active

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    def value(self, name: str) -> float:
        return float(self.values[self.names.index(name)])


class ExcitationError(ValueError):
    """The samples do not determine the parameters (the message names those they cannot resolve)."""


def scaled_condition(rows: np.ndarray) -> float:
    norms = np.linalg.norm(rows, axis=0)
    if (norms == 0).any():
        return np.inf
    return float(np.linalg.cond(rows / norms))   # infinite where a singular value is 0


def unresolved(rows: np.ndarray, names) -> list[str]:
    """The parameters whose columns lie within RESOLVED of the span of all the others' (column-scaled)."""
    norms = np.linalg.norm(rows, axis=0)
    scaled = rows / np.where(norms > 0, norms, 1.0)
    result = []
    for j, name in enumerate(names):
        if norms[j] == 0:
            result.append(name)
            continue
        others = np.delete(scaled, j, axis=1)
        coefficients, *_ = np.linalg.lstsq(others, scaled[:, j], rcond=None)
        if np.linalg.norm(scaled[:, j] - others @ coefficients) < RESOLVED:
            result.append(name)
    return result


def check_excitation(rows: np.ndarray, names) -> float:
    """The condition number of the stacked regressor, or ExcitationError naming what it cannot resolve."""
    condition = scaled_condition(rows)
    rank = int(np.linalg.matrix_rank(rows / np.maximum(np.linalg.norm(rows, axis=0), 1e-300)))
    if not condition <= MAX_CONDITION:
        missing = ", ".join(unresolved(rows, names)) or "none alone (a combination of them)"
        raise ExcitationError(
            f"the samples do not excite the parameters: rank {rank} of {len(names)}, condition number "
            f"{condition:.3g} (at most {MAX_CONDITION:.0e}); not resolved: {missing}; record an excitation run "
            "(scripts/run.sh --scenario identification)")
    return condition


def relative_rms(measured: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """Per leg: RMS(measured - predicted) / RMS(measured), of stacked (5 n,) forces."""
    measured, predicted = per_leg(measured), per_leg(predicted)
    return np.sqrt(((measured - predicted) ** 2).mean(axis=0) / (measured ** 2).mean(axis=0))


def residual_rms(rows: np.ndarray, forces: np.ndarray, instruments: np.ndarray | None = None) -> float:
    """The RMS residual (N) of the instrumental-variable fit (of the ordinary least-squares one without
    instruments)."""
    if instruments is None:
        values, *_ = np.linalg.lstsq(rows, forces, rcond=None)
    else:
        values = np.linalg.lstsq(instruments.T @ rows, instruments.T @ forces, rcond=None)[0]
    return float(np.sqrt(np.mean((forces - rows @ values) ** 2)))


def per_leg(stacked: np.ndarray) -> np.ndarray:
    """Stacked values (5 n,), sample-major and leg-minor, as (n, 5): a leg per column."""
    return stacked.reshape(-1, 5)


def leg_std(residuals: np.ndarray) -> np.ndarray:
    """Each leg's standard deviation of stacked residuals (5,)."""
    return per_leg(residuals).std(axis=0)


def leg_weights(std: np.ndarray, samples: int) -> np.ndarray:
    """Per stacked row: 1 / its leg's residual standard deviation ``std`` (a leg fitted exactly weighs 1e9 times
    the noisiest), scaled to a mean of 1; every leg alike where all are fitted exactly."""
    if not std.max() > 0:
        return np.ones(5 * samples)
    weights = 1.0 / np.maximum(std, 1e-9 * std.max())
    return np.tile(weights / weights.mean(), samples)


def solve(rows: np.ndarray, forces: np.ndarray, names, estimator: str = "iv",
          instruments: np.ndarray | None = None) -> Estimate:
    """The estimate of ``names`` from stacked ``rows`` (5 n, p) and ``forces`` (5 n,) (sample-major, leg-minor)."""
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    names = tuple(names)
    condition = check_excitation(rows, names)
    values, *_ = np.linalg.lstsq(rows, forces, rcond=None)
    residuals = forces - rows @ values
    dof = max(len(forces) - len(names), 1)
    if estimator == "ols":
        variance = residuals @ residuals / dof
        covariance = variance * np.linalg.inv(rows.T @ rows)
        return Estimate(names, values, covariance, estimator, leg_std(residuals), condition, len(forces))
    weights = leg_weights(leg_std(residuals), len(forces) // 5)
    weighted_rows, weighted_forces = rows * weights[:, None], forces * weights
    if estimator == "wls":
        values, *_ = np.linalg.lstsq(weighted_rows, weighted_forces, rcond=None)
        covariance = np.linalg.inv(weighted_rows.T @ weighted_rows) * _unit_variance(weighted_forces,
                                                                                     weighted_rows, values, dof)
    else:
        if instruments is None or instruments.shape != rows.shape:
            raise ValueError("the iv estimate needs instruments shaped as the rows")
        weighted_instruments = instruments * weights[:, None]
        cross = weighted_instruments.T @ weighted_rows
        values = np.linalg.solve(cross, weighted_instruments.T @ weighted_forces)
        inverse = np.linalg.inv(cross)
        covariance = inverse @ (weighted_instruments.T @ weighted_instruments) @ inverse.T * _unit_variance(
            weighted_forces, weighted_rows, values, dof)
    return Estimate(names, values, covariance, estimator, leg_std(forces - rows @ values), condition, len(forces))


def _unit_variance(weighted_forces, weighted_rows, values, dof) -> float:
    residuals = weighted_forces - weighted_rows @ values
    return float(residuals @ residuals / dof)


def consistency_constraints(names, e1: float) -> list[tuple[str, callable]]:
    """(what, g(beta) >= 0) for the base parameters present in ``names``."""
    index = {name: i for i, name in enumerate(names)}
    constraints = []
    for name in ("m2", "m3", "ZZ3", "m1e1", "Fc", "Fv", *(f"Fc{i}" for i in range(1, 6)),
                 *(f"Fv{i}" for i in range(1, 6))):
        if name in index:
            constraints.append((f"{name} >= 0", lambda b, i=index[name]: b[i]))
    if {"m3", "MZ3", "XX3", "YY3"} <= index.keys():
        m3, mz3 = index["m3"], index["MZ3"]
        for axis in ("XX3", "YY3"):
            constraints.append((f"{axis} m3 >= MZ3^2",
                                lambda b, a=index[axis]: b[a] * b[m3] - b[mz3] ** 2))
    if {"J1 + J2", "m1e1", "m2", "m2e2"} <= index.keys():
        j, m1e1, m2, m2e2 = index["J1 + J2"], index["m1e1"], index["m2"], index["m2e2"]
        constraints.append(("J1 + J2 >= m1e1 e1 + m2e2^2 / m2",
                            lambda b: (b[j] - b[m1e1] * e1) * b[m2] - b[m2e2] ** 2))
    return constraints


def consistent(estimate: Estimate, rows: np.ndarray, forces: np.ndarray, e1: float) -> Estimate:
    """``estimate`` if it is physically consistent; else the weighted least squares under the constraints."""
    constraints = consistency_constraints(estimate.names, e1)
    broken = [what for what, g in constraints if g(estimate.values) < 0]
    if not broken:
        return estimate
    weights = leg_weights(estimate.leg_residual_std, len(forces) // 5)   # mean 1: the objective's scale is N^2
    weighted_rows, weighted_forces = rows * weights[:, None], forces * weights
    scale = np.maximum(np.abs(estimate.values), 1e-6)

    def objective(scaled):
        residual = weighted_rows @ (scaled * scale) - weighted_forces
        return float(residual @ residual) / len(forces)

    def gradient(scaled):
        residual = weighted_rows @ (scaled * scale) - weighted_forces
        return 2 * (weighted_rows.T @ residual) * scale / len(forces)

    result = minimize(objective, np.ones(len(scale)), jac=gradient, method="SLSQP",
                      constraints=[{"type": "ineq", "fun": lambda s, g=g: g(s * scale)} for _, g in constraints],
                      options={"maxiter": 500, "ftol": 1e-12})
    values = result.x * scale
    if min(g(values) for _, g in constraints) < -1e-6 * np.abs(estimate.values).max() ** 2:
        raise ExcitationError(f"no physically consistent parameters near the estimate (SLSQP: {result.message}); "
                              f"the estimate breaks {'; '.join(broken)}")
    active = tuple(what for what, g in constraints if g(values) < 1e-9 * max(1.0, abs(g(estimate.values))))
    return replace(estimate, values=values, constrained=active or tuple(broken),
                   leg_residual_std=leg_std(forces - rows @ values))
