"""Forward-kinematics estimators with one interface: ``make_estimator(method, mechanism, ...)``.

Each estimator has ``solve(L) -> q`` (shape (5,)) and ``solve_batch(L) -> q`` (shape (n, 5)); after
``solve`` the attributes ``iterations`` and ``valid`` describe the last answer. ``velocity(q, Ldot)``
gives ``qd = W(q)^-1 Ldot``.

* ``newton``: Newton's method on L(q) = L, warm-started from the previous solution (section 5.1), stopping
  when the step is below ``tolerance`` (1e-5 m as in the paper by default).
"""
from __future__ import annotations

import numpy as np

from pm5dof_plant.model import ForwardKinematicsError, Mechanism

METHODS = ("newton",)
HOME_POSE = np.array([0.0, 0.0, -0.65, 0.0, 0.0])


class Estimator:
    method = ""

    def __init__(self, mechanism: Mechanism):
        self.mechanism = mechanism
        self.iterations = 0
        self.valid = True

    def solve(self, lengths) -> np.ndarray:
        raise NotImplementedError

    def solve_batch(self, lengths) -> np.ndarray:
        lengths = np.atleast_2d(np.asarray(lengths, dtype=float))
        return np.array([self.solve(row) for row in lengths])

    def velocity(self, q, length_rates) -> np.ndarray:
        """qd = W(q)^-1 Ldot."""
        return self.mechanism.estimate_outputs(q, length_rates)[1]


class NewtonEstimator(Estimator):
    """Newton's method, warm-started from the previous solution (or ``initial_guess``)."""

    method = "newton"

    def __init__(self, mechanism: Mechanism, tolerance: float = 1e-5, max_iterations: int = 50,
                 initial_guess=None):
        super().__init__(mechanism)
        if not tolerance > 0:
            raise ValueError(f"tolerance must be > 0, got {tolerance}")
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.guess = np.array(HOME_POSE if initial_guess is None else initial_guess, dtype=float)
        self._lower, self._upper = mechanism.limits.lower, mechanism.limits.upper

    def solve(self, lengths) -> np.ndarray:
        lengths = np.asarray(lengths, dtype=float)
        try:
            q, self.iterations = self.mechanism.forward_kinematics(lengths, self.guess, self.tolerance, self.max_iterations)
        except ForwardKinematicsError:
            # a lost warm start (a jump in L): try once more from the home pose before giving up
            if not np.all(np.isfinite(lengths)):
                raise
            q, self.iterations = self.mechanism.forward_kinematics(lengths, HOME_POSE, self.tolerance, self.max_iterations)
        self.valid = bool(np.all(q >= self._lower) and np.all(q <= self._upper))
        self.guess = q
        return q.copy()

    def solve_batch(self, lengths) -> np.ndarray:
        """Each row solved from the previous row's answer (a trajectory), as solve() would."""
        return super().solve_batch(lengths)


def make_estimator(method: str, mechanism: Mechanism | None = None, **options) -> Estimator:
    """An estimator by name: one of ``METHODS``."""
    mechanism = mechanism or Mechanism()
    if method == "newton":
        return NewtonEstimator(mechanism, **options)
    raise ValueError(f"unknown forward-kinematics method {method!r}; choose one of {', '.join(METHODS)}")
