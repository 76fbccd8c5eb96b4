"""A fixed-step Newton estimator: a set number of Newton steps per sample from the last estimate, no
convergence test. The bounded cost of the real-time forward kinematics of many parallel-machine controllers: at
1 kHz the legs move little between samples, so one or two steps from the last answer track the pose to far
below the encoder's resolution, at a fixed cost per sample (the paper's Newton iterates to a tolerance, so its
cost varies).
"""
from __future__ import annotations

import numpy as np

from pm5dof_fk.estimators import Estimator, EstimatorContext, Solution
from pm5dof_graph.params import Param


class FixedStepNewton(Estimator):
    """Newton's method with a fixed number of steps per sample, warm-started from the last estimate."""

    method = "fixed_newton"
    parameters = (
        Param("steps", kind=int, default=2, minimum=1, maximum=20, description="Newton steps per sample"),
    )

    def __init__(self, context: EstimatorContext, params: dict):
        super().__init__(context, params)  # the base keeps the context, the mechanism and its values (self.params)
        self.steps = self.params["steps"]
        self.q = np.array(context.initial_pose, dtype=float)  # the machine starts here, at rest
        self.lower, self.upper = context.mechanism.limits.lower, context.mechanism.limits.upper

    def answer(self, lengths) -> Solution:
        lengths = np.asarray(lengths, dtype=float)
        for _ in range(self.steps):
            residual = self.mechanism.leg_lengths(self.q) - lengths
            self.q = self.q - np.linalg.solve(self.mechanism.jacobian(self.q), residual)
        valid = bool(np.all(np.isfinite(self.q)) and np.all(self.q >= self.lower) and np.all(self.q <= self.upper))
        return Solution(self.q.copy(), valid, self.steps, self.method)
