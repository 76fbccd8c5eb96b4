"""The signal kind ``fourier``: a finite Fourier series per coordinate, the excitation trajectory of dynamic
identification (Swevers et al., 1997; Gautier): periodic, so a run of several periods averages the noise, and
starting (and so ending each period) at rest.

    q_j(t)   = offset_j + sum_l  a_jl / (w l) sin(w l t) - b_jl / (w l) cos(w l t)
    qd_j(t)  = sum_l  a_jl cos(w l t) + b_jl sin(w l t)
    qdd_j(t) = sum_l -a_jl w l sin(w l t) + b_jl w l cos(w l t),        w = 2 pi / period, l = 1 .. harmonics

``sine`` holds the a_jl, ``cosine`` the b_jl, coordinate by coordinate (x's harmonics first, then y's, ...), so
each has 5 x harmonics values. At rest at t = 0 means sum_l a_jl = 0 and sum_l l b_jl = 0 for every coordinate; a
series that is not is refused. ``scripts/pm5dof-identify design`` writes the coefficients, optimised for the
identification (``config/signals/identification.yaml``), and the pose it starts from into its scenario.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pm5dof_graph.params import FLOATS, Param

from .signals import Signal, SignalContext

REST_TOLERANCE = 1e-9  # m/s, rad/s (and times w: m/s^2, rad/s^2): what "at rest" at t = 0 allows


class FourierSignal(Signal):
    """A finite Fourier series per coordinate (the module's docstring)."""

    kind = "fourier"
    description = "a finite Fourier series per coordinate, at rest at t = 0 (identification's excitation)"
    too_fast = "lower the coefficients or lengthen the period"
    parameters = (
        Param("period", positive=True, description="the series' period (s); each period ends at rest"),
        Param("offset", kind=FLOATS, length=5, description="the mean pose (m, m, m, rad, rad)"),
        Param("sine", kind=FLOATS, description="a_jl: 5 x harmonics velocity amplitudes of cos(w l t) in qd, "
                                               "x's harmonics first (m/s, rad/s)"),
        Param("cosine", kind=FLOATS, description="b_jl: 5 x harmonics velocity amplitudes of sin(w l t) in qd, "
                                                 "as sine"),
    )

    def __init__(self, context: SignalContext, params: Mapping | None = None):
        super().__init__(context, params)
        sine, cosine = (np.asarray(self.params[name], dtype=float) for name in ("sine", "cosine"))
        if len(sine) != len(cosine) or len(sine) == 0 or len(sine) % 5:
            raise ValueError(f"signal {self.name!r}: sine and cosine must have the same length, 5 x the number "
                             f"of harmonics (x's first), got {len(sine)} and {len(cosine)}")
        self.period = float(self.params["period"])
        self.offset = np.asarray(self.params["offset"], dtype=float)
        self.sine, self.cosine = sine.reshape(5, -1), cosine.reshape(5, -1)
        self.harmonics = self.sine.shape[1]
        self.omega = 2 * np.pi / self.period
        self._orders = np.arange(1, self.harmonics + 1)
        rate, acceleration = self.sine.sum(axis=1), self.omega * (self.cosine * self._orders).sum(axis=1)
        if np.abs(rate).max() > REST_TOLERANCE or np.abs(acceleration).max() > REST_TOLERANCE:
            raise ValueError(
                f"signal {self.name!r}: the series must start at rest (sum_l sine_jl = 0 and sum_l l cosine_jl = 0 "
                f"for each coordinate), but at t = 0 qd = {np.round(rate, 9).tolist()} and qdd = "
                f"{np.round(acceleration, 9).tolist()}; scripts/pm5dof-identify design writes such coefficients")

    def start(self) -> np.ndarray:
        """q(0): where the series starts (its scenario's initial pose)."""
        return self.evaluate(0.0)[0]

    def evaluate(self, t: float):
        q, qd, qdd = self.evaluate_many(np.array([t], dtype=float))
        return q[0], qd[0], qdd[0]

    def evaluate_many(self, times):
        angles = self.omega * np.asarray(times, dtype=float).reshape(-1, 1) * self._orders  # (n, harmonics)
        sin, cos = np.sin(angles), np.cos(angles)
        scale = self.omega * self._orders
        q = self.offset + sin @ (self.sine / scale).T - cos @ (self.cosine / scale).T
        qd = cos @ self.sine.T + sin @ self.cosine.T
        qdd = -sin @ (self.sine * scale).T + cos @ (self.cosine * scale).T
        return q, qd, qdd

    def title(self) -> str:
        return f"signal {self.name!r} (Fourier series, {self.harmonics} harmonics of {self.period:g} s)"
