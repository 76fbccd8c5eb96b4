"""The random cutting-force disturbance of eq. 35, reproducible from a seed.

``N_k = [U(-a1, a1), U(-a2, a2), U(-a3, a3), U(-a4, a4), U(-a5, a5)]`` for sample k, held over
[t_k, t_k+1) (docs/model.md: a = [500, 500, 500, 0, 0] N). The values are a pure function of
(seed, k): samples are drawn in blocks of ``BLOCK`` from ``numpy.random.default_rng([seed, block])``,
so lockstep, realtime and restarted runs see the same disturbance at the same sample.
"""
from __future__ import annotations

import numpy as np

from .parameters import DisturbanceParameters

BLOCK = 1000


class CuttingDisturbance:
    """Disturbance generator; ``sample(k)`` is the task-space force N held over sample k."""

    def __init__(self, amplitude, seed: int):
        self.amplitude = np.asarray(amplitude, dtype=float)
        if self.amplitude.shape != (5,) or np.any(self.amplitude < 0) or not np.all(np.isfinite(self.amplitude)):
            raise ValueError(f"disturbance amplitude must be 5 finite non-negative numbers, got {amplitude}")
        self.seed = int(seed)
        self._block_index = -1
        self._block = np.zeros((BLOCK, 5))

    @classmethod
    def from_parameters(cls, parameters: DisturbanceParameters, enabled: bool = True) -> "CuttingDisturbance":
        amplitude = parameters.amplitude if enabled else np.zeros(5)
        return cls(amplitude, parameters.seed)

    def sample(self, k: int) -> np.ndarray:
        if k < 0:
            raise ValueError(f"sample index must be >= 0, got {k}")
        block, offset = divmod(int(k), BLOCK)
        if block != self._block_index:
            rng = np.random.default_rng([self.seed, block])
            self._block = rng.uniform(-1.0, 1.0, size=(BLOCK, 5)) * self.amplitude
            self._block_index = block
        return self._block[offset].copy()
