"""The paper's leading signals (sections 4, 5.1, 5.3): sinusoids per coordinate with exact derivatives.

Each coordinate of ``q = [x, y, z, alpha, beta]`` follows ``offset + amplitude sin(omega t + phase)``;
the four signals of the paper are the params files of ``config/signals/`` (parameters ``signal.*``).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from pm5dof_graph.params import FLOATS, Param, config_dir, group, load_values

SIGNAL = group(
    "signal", name=Param("", kind=str, description="the signal's name (its file's)"),
    offset=Param("", kind=FLOATS, length=5, description="m, m, m, rad, rad"),
    amplitude=Param("", kind=FLOATS, length=5, minimum=0.0, description="m, m, m, rad, rad"),
    phase=Param("", kind=FLOATS, length=5, description="rad"),
    omega=Param("", minimum=0.0, description="angular frequency (rad/s)", read_only=True))


@dataclass(frozen=True)
class SinusoidalSignal:
    """q_i(t) = offset_i + amplitude_i sin(omega t + phase_i)."""

    name: str
    offset: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    omega: float

    def with_omega(self, omega: float) -> "SinusoidalSignal":
        if not np.isfinite(omega) or omega < 0:
            raise ValueError(f"omega must be a finite number >= 0, got {omega}")
        return replace(self, omega=float(omega))

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at time t."""
        angle = self.omega * t + self.phase
        s, c = np.sin(angle), np.cos(angle)
        q = self.offset + self.amplitude * s
        qd = self.amplitude * self.omega * c
        qdd = -self.amplitude * self.omega ** 2 * s
        return q, qd, qdd

    def evaluate_many(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at each time, shape (n, 5)."""
        times = np.asarray(times, dtype=float)[:, None]
        angle = self.omega * times + self.phase
        s, c = np.sin(angle), np.cos(angle)
        return (self.offset + self.amplitude * s, self.amplitude * self.omega * c,
                -self.amplitude * self.omega ** 2 * s)


def signal_from_values(values: dict) -> SinusoidalSignal:
    def vector(name):
        return np.array(values[f"signal.{name}"], dtype=float)

    return SinusoidalSignal(values["signal.name"], vector("offset"), vector("amplitude"), vector("phase"),
                            float(values["signal.omega"]))


def load_signal(name: str, omega: float | None = None, files: Sequence[str | os.PathLike] = ()) -> SinusoidalSignal:
    """The signal of ``config/signals/<name>.yaml`` (then ``files``, later wins); ``omega`` replaces its own."""
    from pm5dof_plant.scenario import signal_file

    signal = signal_from_values(load_values(SIGNAL, [signal_file(name), *files], node="trajectory"))
    return signal.with_omega(omega) if omega is not None else signal


def load_signals() -> dict[str, SinusoidalSignal]:
    """Every signal of ``config/signals/``, by name."""
    return {path.stem: load_signal(path.stem) for path in sorted((config_dir() / "signals").glob("*.yaml"))}
