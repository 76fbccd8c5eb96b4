"""The machine as it is measured and driven: the legs' sensors and drives between the mechanism and the graph.

The paper's plant reports the leg lengths and rates exactly and applies each force command at once and in full.
A real machine does neither, so the plant has two more parts, both off by default (then they pass
their input through untouched, and a run is bit for bit the paper's):

``LegSensors`` (``sensors.*``): what ``leg_state`` reports for sample k.
  - the length: the true L plus seeded white noise of ``sensors.noise`` (m, its own seed ``sensors.seed``),
    counted by an encoder of resolution ``sensors.resolution`` (m): the reported value is always a whole number
    of counts, round((L + noise) / resolution) * resolution;
  - the rate (``sensors.rate``): ``exact`` (the true Ldot), ``sensor`` (a velocity sensor: the true Ldot plus
    noise of ``sensors.rate_noise``, m/s) or ``difference`` (as most drives do: the backward difference of the
    reported lengths over one sample, then, if ``sensors.rate_filter`` > 0 Hz, a first-order low-pass of that
    cut-off: y_k = y_k-1 + a (x_k - y_k-1), a = 1 - exp(-2 pi f T), the discrete exact response of
    1 / (1 + s / (2 pi f)); one parameter, causal, and what a drive's velocity filter is);
  - ``sensors.delay``: whole samples between the measurement and its report (the reading of sample k - d; the
    first reading until then).
  The truth (``truth``) stays exact, and the plant's end stops act on the true legs.

``LegDrives`` (``actuators.*``): the force that acts over sample k.
  - the command, after the plant's guard (refused if not finite or above the force limit, the last accepted one
    held, as ever), is delayed by ``actuators.delay`` whole samples (a real controller's computation: sample k's
    command acts from sample k + d);
  - and passed through the drive, a first-order lag of bandwidth ``actuators.bandwidth`` (Hz; time constant
    tau = 1 / (2 pi f)): its force F follows the command u as dF/dt = (u - F) / tau, exactly over each sample
    with u held. The plant integrates the sample with the lag's mean force over it, u + (F_k - u) (tau / T)
    (1 - exp(-T / tau)): the impulse the drive delivers in the sample, exactly.
  Before the first delayed command arrives, and as the lag's start, the drives hold the machine at its initial
  pose (its holding forces): the machine starts held at rest, as the paper's plant starts at rest.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from pm5dof_graph.params import Param, group

RATES = ("exact", "sensor", "difference")

SENSORS = group(
    "sensors",
    resolution=Param("", default=0.0, minimum=0.0, maximum=1e-3,
                     description="encoder resolution: the reported lengths are whole counts of it (m; 0: exact)"),
    noise=Param("", default=0.0, minimum=0.0, maximum=1e-3,
                description="standard deviation of white noise on the measured lengths (m)"),
    rate=Param("", kind=str, default="exact", choices=RATES,
               description="the reported rates: exact (the paper's), sensor (a velocity sensor with rate_noise) or "
                           "difference (the backward difference of the reported lengths, low-passed at "
                           "rate_filter)"),
    rate_noise=Param("", default=0.0, minimum=0.0, maximum=1.0,
                     description="rate: sensor: standard deviation of white noise on the rates (m/s)"),
    rate_filter=Param("", default=0.0, minimum=0.0, maximum=1e5,
                      description="rate: difference: cut-off of the first-order low-pass on the differenced rate "
                                  "(Hz; 0: none)"),
    delay=Param("", kind=int, default=0, minimum=0, maximum=100,
                description="whole samples between a measurement and its report"),
    seed=Param("", kind=int, default=11, minimum=0, description="the sensor noise's seed (its own: not the "
                                                                "disturbance's)"),
)
ACTUATORS = group(
    "actuators",
    delay=Param("", kind=int, default=0, minimum=0, maximum=100,
                description="whole samples between a command and the sample it acts in (computation delay)"),
    bandwidth=Param("", default=0.0, minimum=0.0, maximum=1e6,
                    description="the drives' force bandwidth: a first-order lag of 1 / (2 pi f) s (Hz; 0: none, the "
                                "force acts at once)"),
)
HARDWARE = SENSORS + ACTUATORS  # the plant node's parameters (config/plant.yaml)


@dataclass(frozen=True)
class SensorParameters:
    """The ``sensors.*`` values (their defaults: ``SENSORS``, the one place they are stated)."""
    resolution: float
    noise: float
    rate: str
    rate_noise: float
    rate_filter: float
    delay: int
    seed: int

    @classmethod
    def from_values(cls, values: dict) -> "SensorParameters":
        return cls(**{param.name.removeprefix("sensors."): values[param.name] for param in SENSORS})

    @property
    def ideal(self) -> bool:
        """Exact lengths and rates at once: the paper's."""
        return self.resolution == 0 and self.noise == 0 and self.rate == "exact" and self.delay == 0

    def describe(self) -> str:
        if self.ideal:
            return "ideal (exact lengths and rates)"
        parts = [f"encoder {self.resolution * 1e6:g} um" if self.resolution else "lengths exact"]
        if self.noise:
            parts.append(f"noise {self.noise * 1e6:g} um")
        parts.append({"exact": "rates exact",
                      "sensor": f"rate sensor, noise {self.rate_noise * 1e3:g} mm/s",
                      "difference": "rates by difference" + (f", {self.rate_filter:g} Hz low-pass"
                                                             if self.rate_filter else "")}[self.rate])
        if self.delay:
            parts.append(f"delay {self.delay} sample{'s' if self.delay > 1 else ''}")
        if self.noise or self.rate == "sensor" and self.rate_noise:
            parts.append(f"seed {self.seed}")
        return ", ".join(parts)


@dataclass(frozen=True)
class ActuatorParameters:
    """The ``actuators.*`` values (their defaults: ``ACTUATORS``)."""
    delay: int
    bandwidth: float

    @classmethod
    def from_values(cls, values: dict) -> "ActuatorParameters":
        return cls(values["actuators.delay"], values["actuators.bandwidth"])

    @property
    def ideal(self) -> bool:
        """Each command acts at once and in full: the paper's."""
        return self.delay == 0 and self.bandwidth == 0

    def describe(self) -> str:
        if self.ideal:
            return "ideal (the force acts at once)"
        parts = []
        if self.delay:
            parts.append(f"delay {self.delay} sample{'s' if self.delay > 1 else ''}")
        if self.bandwidth:
            parts.append(f"first-order lag {self.bandwidth:g} Hz")
        return ", ".join(parts)


def describe(values: dict) -> dict[str, str]:
    """Which sensor and actuator model a plant node's values give, in words (run.json, the bag, the summary)."""
    return {"sensors": SensorParameters.from_values(values).describe(),
            "actuators": ActuatorParameters.from_values(values).describe()}


class LegSensors:
    """What the plant reports of its legs, one sample at a time: ``measure(lengths, rates)`` once per sample, in
    order from sample 0 (the node and the plain loop both call it exactly so)."""

    def __init__(self, parameters: SensorParameters, sample_period: float):
        self.parameters, self.period = parameters, float(sample_period)
        self.ideal = parameters.ideal
        lengths_seed, rates_seed = np.random.SeedSequence(parameters.seed).spawn(2)
        self.length_noise, self.rate_noise = np.random.default_rng(lengths_seed), np.random.default_rng(rates_seed)
        self.previous: np.ndarray | None = None   # the last reported length (difference)
        self.filtered = np.zeros(5)               # the low-pass's state (difference)
        self.alpha = (1.0 - math.exp(-2 * math.pi * parameters.rate_filter * self.period)
                      if parameters.rate_filter > 0 else 1.0)
        self.readings: deque = deque(maxlen=parameters.delay + 1)

    def read(self, lengths: np.ndarray, rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """This sample's reading of the true ``lengths`` and ``rates`` (before the report's delay)."""
        p = self.parameters
        measured = np.asarray(lengths, dtype=float)
        if p.noise:
            measured = measured + p.noise * self.length_noise.standard_normal(5)
        if p.resolution:
            measured = np.round(measured / p.resolution) * p.resolution
        if p.rate == "exact":
            rate = np.asarray(rates, dtype=float)
        elif p.rate == "sensor":
            rate = np.asarray(rates, dtype=float) + p.rate_noise * self.rate_noise.standard_normal(5)
        else:  # the first sample has no reading before it: the machine starts at rest
            raw = np.zeros(5) if self.previous is None else (measured - self.previous) / self.period
            self.filtered = self.filtered + self.alpha * (raw - self.filtered)
            rate = self.filtered.copy()
        self.previous = measured
        return measured, rate

    def measure(self, lengths: np.ndarray, rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What ``leg_state`` reports for this sample: the reading ``sensors.delay`` samples before (the first
        one until then)."""
        if self.ideal:
            return lengths, rates
        self.readings.append(self.read(lengths, rates))
        return self.readings[0]


class LegDrives:
    """The force that acts over each sample, from the accepted command: ``apply(force)`` once per sample, in order
    from sample 0. ``holding`` is where it starts: the forces that hold the machine at its initial pose."""

    def __init__(self, parameters: ActuatorParameters, sample_period: float, holding: np.ndarray):
        self.parameters, self.period = parameters, float(sample_period)
        self.ideal = parameters.ideal
        holding = np.asarray(holding, dtype=float)
        self.queue: deque = deque([holding.copy() for _ in range(parameters.delay)])
        self.force = holding.copy()  # the lag's state: the drives' force at the start of the sample
        if parameters.bandwidth > 0:
            tau = 1.0 / (2 * math.pi * parameters.bandwidth)
            self.decay = math.exp(-self.period / tau)
            self.mean_weight = tau / self.period * (1.0 - self.decay)  # of (F_k - u) in the sample's mean force

    def apply(self, command: np.ndarray) -> np.ndarray:
        """The mean force over this sample, for the accepted ``command`` (N on each leg)."""
        if self.ideal:
            return command
        self.queue.append(np.asarray(command, dtype=float))
        target = self.queue.popleft()
        if not self.parameters.bandwidth:
            return target
        mean = target + (self.force - target) * self.mean_weight
        self.force = target + (self.force - target) * self.decay
        return mean
