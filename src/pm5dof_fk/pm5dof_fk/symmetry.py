"""The mechanism's mirror symmetry, and the network evaluated with it.

The SPR-4SPU of Table 1 is symmetric about the y-z plane: mirroring a pose (x -> -x, beta -> -beta; y, z and
alpha unchanged) swaps legs 2 and 3 and legs 4 and 5 and leaves leg 1 (the SPR limb) as it is, so
``L(S q) = P L(q)`` and the forward kinematics obeys ``FK(P L) = S FK(L)``. The Table 2 region is mirrored onto
itself. ``MirrorAveraged`` evaluates a trained network ``N`` on the legs and on their mirror image and averages,
``q = (N(L) + S N(P L)) / 2``: the estimate then has the symmetry exactly, and the parts of the network's error
that differ between a pose and its mirror image (nearly all of it: they are almost uncorrelated) halve in
variance. ``check_mirror`` verifies the symmetry on the configured mechanism before it is relied on.
"""
from __future__ import annotations

import numpy as np

from .network import NumpyNetwork, make_dataset

MIRROR_LEGS = (0, 2, 1, 4, 3)              # P: leg i of the mirrored pose is leg MIRROR_LEGS[i] of the pose
MIRROR_SIGNS = (-1.0, 1.0, 1.0, 1.0, -1.0)  # S: x, y, z, alpha, beta of the mirrored pose


def mirror_violation(mechanism, samples: int = 32, seed: int = 0) -> float:
    """How far the configured mechanism and region are from the mirror symmetry: the largest of
    |L(S q) - P L(q)| (m) over ``samples`` poses of the region and the region's own asymmetry (its limits
    against their mirror image). 0 up to rounding for Table 1 and Table 2."""
    signs, legs = np.array(MIRROR_SIGNS), list(MIRROR_LEGS)
    poses = make_dataset(mechanism, samples, seed).poses
    legs_error = max(float(np.max(np.abs(mechanism.leg_lengths(signs * q) - mechanism.leg_lengths(q)[legs])))
                     for q in poses)
    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    mirrored = np.sort(np.stack([signs * lower, signs * upper]), axis=0)
    return max(legs_error, float(np.max(np.abs(mirrored - np.stack([lower, upper])))))


def check_mirror(mechanism, tolerance: float = 1e-12) -> None:
    """Refuse a mechanism or region without the mirror symmetry (a mirror-averaged estimate would be wrong)."""
    violation = mirror_violation(mechanism)
    if not violation <= tolerance:
        raise ValueError(f"the configured mechanism or region is not symmetric about the y-z plane (legs 2/3 and "
                         f"4/5 mirror pairs, x and beta limits symmetric): off by {violation:.3g}; the "
                         "mirror-averaged network would be wrong here: use mirror=False (FK node: mirror:=false)")


class MirrorAveraged(NumpyNetwork):
    """A trained network evaluated as ``(N(L) + S N(P L)) / 2`` (batch or single sample, numpy or C)."""

    def __init__(self, network: NumpyNetwork):
        super().__init__(network.weights, network.biases, network.norm)
        self._legs, self._signs = list(MIRROR_LEGS), np.array(MIRROR_SIGNS)

    def __call__(self, lengths) -> np.ndarray:
        lengths = np.asarray(lengths, dtype=float)
        return (super().__call__(lengths) + super().__call__(lengths[..., self._legs]) * self._signs) / 2

    def expression(self, lengths):
        import casadi as ca

        mirrored = ca.vertcat(*[lengths[i] for i in self._legs])
        return (super().expression(lengths) + super().expression(mirrored) * ca.DM(self._signs)) / 2
