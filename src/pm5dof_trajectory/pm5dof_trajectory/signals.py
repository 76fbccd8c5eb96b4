"""The paper's leading signals (sections 4, 5.1, 5.3): sinusoids per coordinate with exact derivatives.

Each coordinate of ``q = [x, y, z, alpha, beta]`` follows ``offset + amplitude sin(omega t + phase)``;
the four signals of the paper are the entries of ``config/trajectories.yaml``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, replace

import numpy as np

from pm5dof_graph.params import ConfigError, Field, config_path, read_params_file, validate_section

SIGNAL_SCHEMA = {
    "offset": Field(list, length=5, description="m, m, m, rad, rad"),
    "amplitude": Field(list, length=5, minimum=0.0, description="m, m, m, rad, rad"),
    "phase": Field(list, length=5, description="rad"),
    "omega": Field(float, minimum=0.0, description="rad/s"),
}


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


def load_signals(path: str | os.PathLike | None = None) -> dict[str, SinusoidalSignal]:
    """All signals of ``config/trajectories.yaml`` (or ``path``), by name."""
    path = os.fspath(path) if path is not None else os.fspath(config_path("trajectories.yaml"))
    params = read_params_file(path)
    signals_section = params.get("signals")
    if not isinstance(signals_section, dict) or not signals_section:
        raise ConfigError(f"{path}: missing section 'signals' (a mapping of signal names)")
    signals = {}
    for name in signals_section:
        values = validate_section(signals_section, name, SIGNAL_SCHEMA, f"{path}: signals")
        signals[name] = SinusoidalSignal(name, np.array(values["offset"]), np.array(values["amplitude"]),
                                         np.array(values["phase"]), values["omega"])
    return signals


def load_signal(name: str, path: str | os.PathLike | None = None, omega: float | None = None) -> SinusoidalSignal:
    signals = load_signals(path)
    if name not in signals:
        raise ConfigError(f"unknown signal {name!r}; the signals are: {', '.join(signals)}")
    signal = signals[name]
    return signal.with_omega(omega) if omega is not None else signal
