"""The base parameters: the combinations of the standard parameters that the leg forces determine.

Some standard parameters never act alone (the sleeve's and the screw's inertias about their joints only act as
their sum, ``J1 + J2``: both turn with the limb); a regressor of any motion cannot tell them apart. Over random
states of the configured region (Table 2) the columns of Y (normalised) are taken in ``PARAMETERS`` order and each
is kept if it adds to the span of the kept ones by more than ``THRESHOLD`` (the relative distance of the column
from that span; the one scale of the test); a column within it is a combination ``Y_j = Y_kept c_j`` (least
squares, coefficients rounded to ``DIGITS`` places). Then ``Y pi = Y_kept beta`` with

    beta = pi_kept + sum_j c_j pi_j                               (``BaseParameters.of(pi)``)

Gautier's sequential form of the QR reduction, with the columns in the order of their physical meaning, so each
base parameter is named by a standard one and what is folded into it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pm5dof_plant.model import Mechanism

from .regressor import DEFINITIONS, PARAMETERS, Regressor

THRESHOLD = 1e-8  # relative distance of a column from the span of those kept before it
DIGITS = 9
SAMPLES = 400
RATE_SCALE = (0.3, 0.3, 0.3, 1.0, 1.0)          # m/s, rad/s: the spread of the random states' rates
ACCELERATION_SCALE = (3.0, 3.0, 3.0, 10.0, 10.0)  # m/s^2, rad/s^2


@dataclass(frozen=True)
class BaseParameters:
    """``kept``: the indices (into PARAMETERS) of the standard parameters that name the base ones;
    ``combination`` (len(kept), len(PARAMETERS)): beta = combination @ pi; ``distances``: each column's relative
    distance from the span of those before it (the rank test's numbers)."""

    kept: tuple[int, ...]
    combination: np.ndarray
    distances: np.ndarray

    @property
    def names(self) -> tuple[str, ...]:
        """Each base parameter as its combination of standard ones, e.g. ``J1 + J2``."""
        return tuple(self._combination_text(row, str) for row in self.combination)

    @property
    def expressions(self) -> tuple[str, ...]:
        """Each base parameter in Table 1's symbols, e.g. ``(Jc1 + m1 e1^2) + (Jc2 + m2 e2^2)``."""
        texts = []
        for row in self.combination:
            several = np.count_nonzero(row) > 1
            texts.append(self._combination_text(
                row, lambda name, several=several: _parenthesised(DEFINITIONS[name][1]) if several
                else DEFINITIONS[name][1]))
        return tuple(texts)

    @property
    def unresolved(self) -> tuple[str, ...]:
        """The standard parameters that act only within others' base parameters (folded into them)."""
        return tuple(PARAMETERS[j] for j in range(len(PARAMETERS)) if j not in self.kept)

    def of(self, standard) -> np.ndarray:
        """beta of a standard parameter vector pi."""
        return self.combination @ np.asarray(standard, dtype=float)

    def columns(self, regressor_rows: np.ndarray) -> np.ndarray:
        """The base regressor: the kept columns of Y (..., len(PARAMETERS)), so Y pi = Y_base beta."""
        return regressor_rows[..., list(self.kept)]

    @staticmethod
    def _combination_text(row, word) -> str:
        terms = []
        for j in np.flatnonzero(row):
            magnitude = "" if abs(abs(row[j]) - 1) < 1e-12 else f"{abs(row[j]):.6g} "
            terms.append(("-" if row[j] < 0 else "+", magnitude + word(PARAMETERS[j])))
        first_sign, first = terms[0]
        return ("-" if first_sign == "-" else "") + first + "".join(f" {sign} {term}" for sign, term in terms[1:])


def _parenthesised(text: str) -> str:
    return f"({text})" if " " in text.strip() and not text.startswith("friction.") else text


def random_states(mechanism: Mechanism, count: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``count`` states (q, qd, qdd) with q uniform in the configured region (inside its stroke and conditioning
    limits) and normal rates and accelerations (``RATE_SCALE``, ``ACCELERATION_SCALE``)."""
    rng = np.random.default_rng(seed)
    lower, upper = np.asarray(mechanism.limits.lower), np.asarray(mechanism.limits.upper)
    poses, tries = [], 0
    while len(poses) < count:
        if tries == 100 * count:  # the region's own checks refuse nearly all of it: a configuration to fix
            raise ValueError(f"only {len(poses)} of {tries} random poses of the configured region pass its stroke "
                             "and conditioning limits (config limits.*); widen them or the region")
        tries += 1
        q = rng.uniform(lower, upper)
        try:
            mechanism.check_pose(q)
        except ValueError:
            continue
        poses.append(q)
    rates = rng.normal(0.0, RATE_SCALE, (count, 5))
    accelerations = rng.normal(0.0, ACCELERATION_SCALE, (count, 5))
    return np.array(poses), rates, accelerations


def reduce(regressor_rows: np.ndarray, threshold: float = THRESHOLD) -> BaseParameters:
    """The base parameters of a stacked regressor (rows, len(PARAMETERS)) (the sequential reduction above)."""
    rows = np.asarray(regressor_rows, dtype=float).reshape(-1, len(PARAMETERS))
    norms = np.linalg.norm(rows, axis=0)
    normalised = rows / np.where(norms > 0, norms, 1.0)
    kept, distances = [], np.zeros(len(PARAMETERS))
    for j in range(len(PARAMETERS)):
        column = normalised[:, j]
        if norms[j] == 0:
            continue
        if kept:
            coefficients, *_ = np.linalg.lstsq(normalised[:, kept], column, rcond=None)
            distances[j] = np.linalg.norm(column - normalised[:, kept] @ coefficients)
        else:
            distances[j] = 1.0
        if distances[j] > threshold:
            kept.append(j)
    combination = np.zeros((len(kept), len(PARAMETERS)))
    combination[np.arange(len(kept)), kept] = 1.0
    for j in range(len(PARAMETERS)):
        if j in kept:
            continue
        # Y_j = Y_kept c (unnormalised), so Y_kept pi_kept + Y_j pi_j = Y_kept (pi_kept + c pi_j)
        coefficients, *_ = np.linalg.lstsq(rows[:, kept], rows[:, j], rcond=None)
        combination[:, j] = np.round(coefficients, DIGITS)
    return BaseParameters(tuple(kept), combination, distances)


def base_parameters(mechanism: Mechanism, smoothing_velocity: float, samples: int = SAMPLES,
                    seed: int = 0) -> BaseParameters:
    """The base parameters of the mechanism's regressor over ``samples`` random states of its region."""
    regressor = Regressor(mechanism, smoothing_velocity)
    return reduce(regressor.leg_forces(*random_states(mechanism, samples, seed)))


def main(argv=None) -> int:
    """``python -m pm5dof_ident.base``: the base parameters of config/'s mechanism, with the rank test's numbers."""
    import argparse

    from pm5dof_plant.parameters import load_plant

    parser = argparse.ArgumentParser(prog="python -m pm5dof_ident.base", description=main.__doc__)
    parser.add_argument("--samples", type=int, default=SAMPLES)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    mechanism = Mechanism.from_config()
    friction, _, _ = load_plant()
    base = base_parameters(mechanism, friction.smoothing_velocity, args.samples, args.seed)
    print(f"{len(base.kept)} base parameters of {len(PARAMETERS)} standard ones, over {args.samples} random states "
          f"(seed {args.seed}); threshold {THRESHOLD:g}")
    print(f"{'column':8s} {'distance':>10s}  base parameter (in Table 1's symbols)")
    for j, name in enumerate(PARAMETERS):
        if j in base.kept:
            row = base.kept.index(j)
            print(f"{name:8s} {base.distances[j]:10.3e}  {base.names[row]} = {base.expressions[row]}")
        else:
            print(f"{name:8s} {base.distances[j]:10.3e}  folded")
    return 0


if __name__ == "__main__":
    import signal
    import sys

    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # a closed pipe (| head) ends it quietly, as any Unix tool
    sys.exit(main())
