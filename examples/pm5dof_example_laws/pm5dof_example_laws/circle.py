"""A circular contour at a constant feed, starting where the machine stands: the signal kind ``circle``.

The circle lies in the x-y plane through the initial pose (its centre ``radius`` behind it in x); the tool
speeds up from rest to ``feed`` over ``ramp`` seconds with a quintic smooth step, so q_d, qd_d and qdd_d are
continuous from the start, then goes round at the feed.
"""
from __future__ import annotations

import numpy as np

from pm5dof_graph.params import Param
from pm5dof_trajectory.signals import Signal, SignalContext

HOME = np.array([0.0, 0.0, -0.65, 0.0, 0.0])


class CircularContour(Signal):
    """A circle in the x-y plane through the initial pose, at a constant feed after a smooth start."""

    kind = "circle"
    too_fast = "lower signal.feed or raise signal.ramp"
    parameters = (
        Param("radius", default=0.03, positive=True, maximum=0.15, description="the circle's radius (m)"),
        Param("feed", default=0.05, positive=True, maximum=1.0, description="the tool's speed round it (m/s)"),
        Param("ramp", default=0.5, positive=True, maximum=10.0,
              description="seconds from rest to the feed (a quintic smooth step)"),
    )

    def __init__(self, context: SignalContext, params: dict):
        self.name = context.name
        self.start = HOME.copy() if context.initial_pose is None else np.array(context.initial_pose, dtype=float)
        self.radius, self.feed, self.ramp = params["radius"], params["feed"], params["ramp"]
        self.centre = self.start - np.array([self.radius, 0.0, 0.0, 0.0, 0.0])

    def arc(self, t: float) -> tuple[float, float, float]:
        """The distance travelled along the circle, the speed and its rate at time t."""
        if t <= 0:
            return 0.0, 0.0, 0.0
        if t >= self.ramp:
            return self.feed * (t - self.ramp / 2), self.feed, 0.0
        u = t / self.ramp
        distance = self.feed * self.ramp * (2.5 * u ** 4 - 3 * u ** 5 + u ** 6)
        speed = self.feed * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5)
        rate = self.feed / self.ramp * (30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4)
        return distance, speed, rate

    def evaluate(self, t: float):
        distance, speed, rate = self.arc(t)
        angle, angular, angular_rate = distance / self.radius, speed / self.radius, rate / self.radius
        c, s = np.cos(angle), np.sin(angle)
        q = self.centre + self.radius * np.array([c, s, 0.0, 0.0, 0.0])
        qd = self.radius * angular * np.array([-s, c, 0.0, 0.0, 0.0])
        qdd = self.radius * (angular_rate * np.array([-s, c, 0.0, 0.0, 0.0])
                             - angular ** 2 * np.array([c, s, 0.0, 0.0, 0.0]))
        return q, qd, qdd

    def title(self) -> str:
        return f"circle {self.name!r} (radius {self.radius:g} m at {self.feed:g} m/s)"
