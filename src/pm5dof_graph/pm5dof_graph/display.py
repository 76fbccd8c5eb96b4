"""The display rate: how often the scene is drawn (``pm5dof_view``). Without rclpy."""
from __future__ import annotations

from .params import Param

DISPLAY_RATE = Param("display_rate", default=30.0, minimum=1.0, maximum=200.0,
                     description="frames of the scene a second (Hz): live, of wall time (each draws the newest "
                                 "truth sample); rebuilt from a bag, of simulated time")


def frame_step(display_rate: float, sample_period: float) -> int:
    """Samples from one frame to the next at ``display_rate`` frames a second of simulated time."""
    return max(1, int(round(1.0 / (display_rate * sample_period))))
