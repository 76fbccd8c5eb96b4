"""What a display frame holds, made one way for the scene node (live) and for the rebuild of a bag's scene
(``pm5dof_view.rebuild``): the markers of ``pm5dof_view.scene`` at truth's pose, with the estimate and the law of
that moment, the path ahead and the tracking error from the run's own reference signal (the trajectory node's
signal, built from the same values: ``signal.evaluate(k T)`` is the reference message of sample k, to the bit).
No ROS.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Scene


@dataclass
class Frame:
    sample: int
    stamp_ns: int
    markers: list
    error: np.ndarray  # q_d - q at the sample
    position_error: float
    controller: str


class Frames:
    """Frames of one run: ``make(...)`` for each moment drawn, in time order (the path travelled is theirs)."""

    def __init__(self, mechanism, signal, sample_period: float, ahead: float, path_points: int, trail_frames: int,
                 duration: float | None = None):
        """``ahead`` (s), ``path_points`` and ``trail_frames``: the scene node's ``ahead``, ``path_points`` and
        ``trail`` (in frames), config/view.yaml; ``duration``: the run's, where the path ahead ends."""
        self.scene = Scene(mechanism, trail_frames)
        self.signal, self.sample_period = signal, sample_period
        self.ahead, self.path_points, self.duration = ahead, path_points, duration

    def make(self, sample: int, stamp_ns: int, q, estimate=None, valid: bool = True, controller: str = "") -> Frame:
        """The frame of truth's sample ``sample`` (stamped ``stamp_ns``) at pose ``q``, the estimate at
        ``estimate`` (or None) and the law ``controller``."""
        q = np.asarray(q, dtype=float)
        t = sample * self.sample_period  # t_k exactly as the plant and the trajectory node compute it
        reference, _, _ = self.signal.evaluate(t)
        end = t + self.ahead if self.duration is None else max(t, min(t + self.ahead, self.duration))
        ahead, _, _ = self.signal.evaluate_many(np.linspace(t, end, self.path_points))
        markers = self.scene.frame(stamp_ns / 1e9, q, estimate, valid, controller, ahead)
        error = np.asarray(reference, dtype=float) - q
        return Frame(int(sample), int(stamp_ns), markers, error, float(np.linalg.norm(error[:3])), controller)
