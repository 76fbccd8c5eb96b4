"""Refuse a trajectory before a run: every sample inside the region, the leg stroke and the conditioning limit."""
from __future__ import annotations

import numpy as np

from pm5dof_plant.model import COORDINATES, Mechanism, WorkspaceError

from .signals import SinusoidalSignal


def check_trajectory(signal: SinusoidalSignal, mechanism: Mechanism, duration: float, sample_period: float,
                     force_limit: float | None = None) -> None:
    """Raise WorkspaceError naming the first sample time and what fails there; return None if all is well.

    With ``force_limit``, the frictionless inverse dynamics along the signal (the force the mechanism needs
    just to follow it) must also stay within the limit on every leg.
    """
    count = int(round(duration / sample_period)) + 1
    times = np.arange(count) * sample_period
    poses, rates, accelerations = signal.evaluate_many(times)
    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    outside = (poses < lower) | (poses > upper)
    if outside.any():
        k, i = np.argwhere(outside)[0]
        raise WorkspaceError(
            f"signal {signal.name!r} (omega = {signal.omega:g} rad/s) leaves the configured region at "
            f"t = {times[k]:.3f} s: {COORDINATES[i]} = {poses[k, i]:.6g} outside [{lower[i]:.6g}, {upper[i]:.6g}] "
            f"(config limits.{COORDINATES[i]})")
    for k in range(count):
        problem = (mechanism.stroke_violation(mechanism.leg_lengths(poses[k]))
                   or mechanism.conditioning_violation(poses[k]))
        if problem:
            raise WorkspaceError(f"signal {signal.name!r} (omega = {signal.omega:g} rad/s) at t = {times[k]:.3f} s: "
                                 f"{problem}")
        if force_limit is not None:
            force = mechanism.inverse_dynamics(poses[k], rates[k], accelerations[k])
            leg = int(np.argmax(np.abs(force)))
            if not abs(force[leg]) <= force_limit:
                raise WorkspaceError(
                    f"signal {signal.name!r} (omega = {signal.omega:g} rad/s) at t = {times[k]:.3f} s needs "
                    f"{force[leg]:.4g} N on leg {leg + 1} just to follow it, beyond the force limit of "
                    f"{force_limit:g} N (config integrator.force_limit); lower omega")
