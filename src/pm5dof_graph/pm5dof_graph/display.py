"""The display rate: which samples the scene draws (``pm5dof_view``), and so how many frames a run's bag holds
(the recorder waits for them as it waits for every sample). Without rclpy."""
from __future__ import annotations

from .params import Param

DISPLAY_RATE = Param("display_rate", default=30.0, minimum=1.0, maximum=200.0,
                     description="frames of the scene a second of simulated time (Hz): one every "
                                 "round(1 / (display_rate * sample_period)) samples, from sample 0")


def frame_step(display_rate: float, sample_period: float) -> int:
    """Samples from one frame to the next."""
    return max(1, int(round(1.0 / (display_rate * sample_period))))


def frame_count(samples: int, step: int) -> int:
    """The frames of a run of ``samples`` samples: one at each sample k < samples with k % step == 0."""
    return 0 if samples <= 0 else (samples - 1) // step + 1
