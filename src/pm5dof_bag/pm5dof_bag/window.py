"""A part of a run by its simulated time: the window a run's figures are taken over (``pm5dof-analyze --window``).

A message is in the window when its stamp, the simulated time of its sample, lies in [start, end] (``end`` None:
to the run's end). The plant's diagnostics are not cut: their last report is the run's end, wherever the window
lies. Every figure of the summary is then that of the messages in the window, as if the bag held no others: the
errors' RMS and max, the forces' RMS and roughness (the first force difference is the window's own), the
latencies, the real-time factor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

UNCUT = ("diagnostics",)  # the topics whose every message counts, whatever the window


@dataclass(frozen=True)
class Window:
    """[start, end] seconds of a run's simulated time; ``end`` None: to the end."""

    start: float
    end: float | None = None

    def __post_init__(self):
        if not math.isfinite(self.start) or self.start < 0:
            raise ValueError(f"the window's start must be a time >= 0 s, got {self.start!r}")
        if self.end is not None and (not math.isfinite(self.end) or self.end <= self.start):
            raise ValueError(f"the window's end must be after its start ({self.start:g} s), got {self.end!r}")

    @classmethod
    def parse(cls, text: str) -> Window:
        """``START:END``, ``START:`` (to the end) or ``:END`` (from 0), in seconds; ValueError saying what is wrong."""
        start, colon, end = str(text).partition(":")
        if not colon:
            raise ValueError(f"a window is START:END in seconds (1:, :5, 1:5), got {text!r}")
        try:
            return cls(float(start) if start.strip() else 0.0, float(end) if end.strip() else None)
        except ValueError as exc:
            if "window" in str(exc):
                raise
            raise ValueError(f"a window is START:END in seconds (1:, :5, 1:5), got {text!r}") from None

    @property
    def whole(self) -> bool:
        return self.start == 0 and self.end is None

    def text(self) -> str:
        if self.end is None:
            return f"t = {self.start:g} s to the end"
        return f"t = {self.start:g} to {self.end:g} s"

    def as_list(self) -> list:
        return [self.start, self.end]

    def mask(self, stamps_ns: np.ndarray) -> np.ndarray:
        """Which of the stamps (ns of simulated time) lie in the window."""
        stamps = np.asarray(stamps_ns)
        inside = stamps >= round(self.start * 1e9)
        if self.end is not None:
            inside &= stamps <= round(self.end * 1e9)
        return inside

    def cut(self, part):
        """``part`` (a ``columns.Block`` or a ``reader.TopicData``) with only its messages in the window."""
        inside = self.mask(part.stamps)
        if inside.all():
            return part
        fields = {name: values[inside] for name, values in part.fields.items()}
        raw = getattr(part, "raw", None)
        kept = [message for message, keep in zip(raw, inside, strict=True) if keep] if raw else raw
        return replace(part, stamps=part.stamps[inside], receive_times=part.receive_times[inside], fields=fields,
                       raw=kept)

    def cut_run(self, run):
        """A ``reader.Run`` with each topic's messages in the window (the uncut topics whole)."""
        uncut = {run.topic(name) for name in UNCUT}
        topics = {topic: data if topic in uncut else self.cut(data) for topic, data in run.topics.items()}
        return replace(run, topics=topics)
