"""Refuse a trajectory before a run: every sample inside the region, the leg stroke and the conditioning limit."""
from __future__ import annotations

import numpy as np

from pm5dof_plant.model import COORDINATES, Mechanism, WorkspaceError

from .signals import Signal


def check_trajectory(signal: Signal, mechanism: Mechanism, duration: float, sample_period: float,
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
            f"{signal.title()} leaves the configured region at t = {times[k]:.3f} s{signal.locate(times[k])}: "
            f"{COORDINATES[i]} = {poses[k, i]:.6g} outside [{lower[i]:.6g}, {upper[i]:.6g}] "
            f"(config limits.{COORDINATES[i]})")
    # every sample in one batch (Mechanism.path_terms): the first failing sample of any check is reported,
    # with the per-sample check's own words
    lengths, jacobians, forces = mechanism.path_terms(poses, rates, accelerations)
    stroke = ~np.all(np.isfinite(lengths) & (lengths <= mechanism.parameters.l_total)
                     & (lengths >= mechanism.limits.leg_length_min), axis=1)
    finite = np.all(np.isfinite(jacobians), axis=(1, 2))
    condition = np.full(count, np.inf)
    condition[finite] = np.linalg.cond(jacobians[finite])
    conditioning = ~(condition <= mechanism.limits.max_condition)
    force = ~np.all(np.abs(forces) <= force_limit, axis=1) if force_limit is not None else np.zeros(count, bool)
    failing = stroke | conditioning | force
    if not failing.any():
        return
    k = int(np.argmax(failing))
    if stroke[k] or conditioning[k]:
        problem = (mechanism.stroke_violation(lengths[k]) or mechanism.conditioning_violation(poses[k]))
        raise WorkspaceError(f"{signal.title()} at t = {times[k]:.3f} s{signal.locate(times[k])}: {problem}")
    leg = int(np.argmax(np.abs(forces[k])))
    raise WorkspaceError(
        f"{signal.title()} at t = {times[k]:.3f} s{signal.locate(times[k])} needs {forces[k, leg]:.4g} N on leg "
        f"{leg + 1} just to follow it, beyond the force limit of {force_limit:g} N (config integrator.force_limit); "
        f"{signal.too_fast}")
