"""Which samples become display frames, and what each holds: shared by the scene node (live) and the rebuild of an
older bag's scene (``pm5dof_view.rebuild``), so both make the same frames from the same messages (no ROS).

A frame is made at every ``step``-th sample of truth (``display_rate``: 30 Hz of simulated time, so a bag played
at its own speed shows 30 frames a second whatever the loop's rate was), once the estimate and the command of that
sample have come too (or, if one never comes, a realtime run's skipped sample, once truth is a frame further on:
then with the newest before it). Its tracking error is the reference message of the sample minus truth's pose.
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
    error: np.ndarray | None  # q_d - q at the sample (None without its reference)
    position_error: float
    controller: str


class Frames:
    """Messages in (their fields, any order across topics), frames out (``ready``)."""

    def __init__(self, mechanism, step: int, ahead_samples: int, path_points: int = 60, trail_frames: int = 90):
        self.scene = Scene(mechanism, trail_frames)
        self.step, self.ahead_samples, self.path_points = step, ahead_samples, path_points
        self.references: dict[int, np.ndarray] = {}
        self.pending: dict[int, tuple[int, np.ndarray]] = {}  # frame sample -> (stamp, truth q)
        self.estimates: dict[int, tuple[np.ndarray, bool]] = {}
        self.commands: dict[int, str] = {}
        self.latest_estimate: tuple[int, np.ndarray, bool] | None = None
        self.latest_command: tuple[int, str] | None = None
        self.newest_truth = -1

    def frame_sample(self, sample: int) -> bool:
        return sample % self.step == 0

    def reference(self, sample: int, q) -> None:
        self.references[int(sample)] = np.asarray(q, dtype=float)

    def truth(self, sample: int, stamp_ns: int, q) -> None:
        sample = int(sample)
        self.newest_truth = max(self.newest_truth, sample)
        if self.frame_sample(sample):
            self.pending[sample] = (int(stamp_ns), np.asarray(q, dtype=float))

    def estimate(self, sample: int, q, valid: bool) -> None:
        sample = int(sample)
        entry = (np.asarray(q, dtype=float), bool(valid))
        if self.frame_sample(sample):
            self.estimates[sample] = entry
        if self.latest_estimate is None or sample >= self.latest_estimate[0]:
            self.latest_estimate = (sample, *entry)

    def command(self, sample: int, controller: str) -> None:
        sample = int(sample)
        if self.frame_sample(sample):
            self.commands[sample] = controller
        if self.latest_command is None or sample >= self.latest_command[0]:
            self.latest_command = (sample, controller)

    def ready(self, final: bool = False) -> list[Frame]:
        """The frames now complete, in sample order (``final``: every pending one, the run has ended)."""
        frames = []
        for sample in sorted(self.pending):
            complete = sample in self.estimates and sample in self.commands
            if not (complete or final or self.newest_truth >= sample + self.step):
                break  # frames go out in order
            frames.append(self._make(sample))
        return frames

    def _make(self, sample: int) -> Frame:
        stamp, q = self.pending.pop(sample)
        if sample in self.estimates:
            estimate, valid = self.estimates.pop(sample)
        elif self.latest_estimate is not None and self.latest_estimate[0] <= sample:
            _, estimate, valid = self.latest_estimate
        else:
            estimate, valid = None, True
        controller = self.commands.pop(sample, None)
        if controller is None:
            controller = self.latest_command[1] if self.latest_command and self.latest_command[0] <= sample else ""
        ahead = [self.references[k] for k in np.linspace(sample, sample + self.ahead_samples, self.path_points)
                 .round().astype(int) if k in self.references]
        reference = self.references.get(sample)
        for old in [k for k in self.references if k < sample]:
            del self.references[old]
        for table in (self.estimates, self.commands):
            for old in [k for k in table if k < sample]:
                del table[old]
        markers = self.scene.frame(stamp / 1e9, q, estimate, valid, controller, ahead)
        error = None if reference is None else reference - q
        position_error = float("nan") if error is None else float(np.linalg.norm(error[:3]))
        return Frame(sample, stamp, markers, error, position_error, controller)
