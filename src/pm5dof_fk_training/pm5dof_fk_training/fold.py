"""Where the mechanism folds: det W = 0 (W = dL/dq, eq. 13-14), the boundary between two assembly modes.

On a fold the forward kinematics L -> q has a square-root branch point (two solutions meet), so its derivatives
grow without bound towards it. One lies just outside the Table 2 region, beyond its corner x, y high, alpha,
beta low and the mirror image of that corner (``src/pm5dof_fk_training/benchmarks/fk_fold.py``): that is where
the network's largest errors sit.
"""
from __future__ import annotations

import numpy as np


def fold_distance(mechanism, pose, step: float = 0.01, limit: float = 3.0, bisections: int = 30) -> float:
    """How far the first sign change of det W lies along the ray from the region's centre through ``pose``, in
    box units: the ray is scaled so that it leaves the region (its nearest face in the ray's direction) at 1.
    Searched in ``step``s up to ``limit``, then bisected; ``inf`` if det W keeps its sign up to ``limit``."""
    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    centre, half = (upper + lower) / 2, (upper - lower) / 2
    direction = (np.asarray(pose, dtype=float) - centre) / half
    if not np.all(np.isfinite(direction)) or not np.any(direction):
        raise ValueError(f"fold_distance needs a finite pose other than the region's centre, got {pose}")
    direction = direction / np.abs(direction).max()

    def sign(t):
        return np.sign(np.linalg.det(mechanism.jacobian(centre + half * direction * t)))

    start = sign(0.0)
    inside = 0.0
    for t in np.arange(step, limit + step / 2, step):
        if sign(t) != start:
            outside = t
            for _ in range(bisections):
                middle = (inside + outside) / 2
                inside, outside = (middle, outside) if sign(middle) == start else (inside, middle)
            return (inside + outside) / 2
        inside = t
    return float("inf")
