"""From a recorded run to identification samples: what a real machine gives, and nothing else.

Read from the bag (never the ``truth`` topic):

* the legs as measured, and the force applied over each sample: ``joint_states`` (position, effort), or with
  ``forces="command"`` the controller's ``command``;
* the pose, from the FK ``estimate`` of each sample, refined by Newton's method on the measured lengths (so an
  estimator's error does not enter the derivatives);
* the reference (``reference``: q_d, qd_d, qdd_d), the instruments of the IV estimate (uncorrelated with the noise
  and the disturbance, which act on the measured motion).

Then the standard pipeline:

1. the poses through a zero-phase Butterworth low-pass (``scipy.signal.butter`` + ``filtfilt``, order ``ORDER``,
   cut-off ``cutoff`` Hz), the rates and accelerations by central differences of the filtered poses;
2. the regressor of every sample (``rows``), then Gautier's parallel filtering: the regressor's columns and the
   forces through the same low-pass, so that ``F = Y beta``, linear, holds after it as before it (a Coulomb
   friction's step is smoothed alike on both sides), the noise above the cut-off gone from both;
3. the ends dropped (the filter's transients: ``EDGE`` periods of the cut-off) and every ``decimation``-th sample
   kept (the samples are then closer to independent, and fewer).

The force a sample applies acts over [t_k, t_k+1): it is taken at t_k as the mean of the two samples about it,
(F_k-1 + F_k) / 2 (a zero-order hold's half-sample delay). A machine reports its motion some samples after the
forces that caused it (its sensors' and drives' delays, the fieldbus cycle): ``best_delay`` finds that latency as
the shift whose instrumental-variable fit leaves the least residual.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.signal import butter, filtfilt

from pm5dof_bag.reader import BagError, read_run
from pm5dof_plant.model import ForwardKinematicsError, Mechanism

ORDER = 4
CUTOFF = 10.0      # Hz: well above the excitation's harmonics (1.25 Hz), below the noise
DECIMATION = 10    # 1 kHz -> 100 Hz, the new Nyquist frequency 5 x the cut-off
EDGE = 3.0         # cut-off periods dropped at each end
STATE_FACTOR = 4.0  # the poses are filtered at this multiple of the cut-off before they are differentiated
FORCES = ("applied", "command")
MAX_DELAY = 5      # samples: the largest latency between the forces and the measured motion looked for
LATENCY_GAIN = 0.02  # a latency is taken where its fit's residual is at least 2 % below no shift's


@dataclass(frozen=True)
class Samples:
    """Identification samples of one run at its sample rate: times (n,), the filtered states (n, 5) each, the
    forces (n, 5, at t_k), the reference's states (instruments), and how to filter and decimate them."""

    source: str
    times: np.ndarray
    poses: np.ndarray
    rates: np.ndarray
    accelerations: np.ndarray
    forces: np.ndarray
    reference: tuple[np.ndarray, np.ndarray, np.ndarray]
    sample_period: float
    cutoff: float
    decimation: int

    delay: int = 0  # samples by which the measured motion was shifted back against the forces

    def __len__(self) -> int:
        return len(self.times)

    def shifted(self, delay: int) -> "Samples":
        """The motion measured ``delay`` samples after the forces it answers paired with them: a machine's
        latency between its drives and its position reports (sensor and actuator delays, a fieldbus cycle)."""
        if delay == 0:
            return self
        count = len(self) - delay
        return replace(self, times=self.times[:count], poses=self.poses[delay:], rates=self.rates[delay:],
                       accelerations=self.accelerations[delay:], forces=self.forces[:count],
                       reference=tuple(state[:count] for state in self.reference), delay=self.delay + delay)


class DataError(ValueError):
    """A run that cannot be identified from: the message says what is missing or wrong."""


def needed_topics(forces: str) -> tuple[str, ...]:
    return ("joint_states", "estimate", "reference") if forces == "applied" else \
        ("leg_state", "command", "estimate", "reference")


def _by_sample(data, field: str) -> tuple[np.ndarray, np.ndarray]:
    """(stamps (ns), values (n, 5)) of a topic's field, in the stamps' order."""
    values = np.asarray(data.fields[field], dtype=float)
    order = np.argsort(data.stamps, kind="stable")
    return data.stamps[order], values[order].reshape(len(order), -1)


def read_samples(path, mechanism: Mechanism, forces: str = "applied", cutoff: float = CUTOFF,
                 decimation: int = DECIMATION) -> Samples:
    """The identification samples of the run at ``path`` (a run folder, its bag folder or an .mcap file)."""
    if forces not in FORCES:
        raise ValueError(f"forces must be one of {', '.join(FORCES)}, got {forces!r}")
    path = Path(path)
    bag = path / "bag" if (path / "bag").is_dir() else path
    wanted = {"joint_states": ["position", "effort"], "leg_state": ["length"], "command": ["force"],
              "estimate": ["q"], "reference": ["q", "qd", "qdd"]}
    needed = needed_topics(forces)
    try:
        run = read_run(bag, fields={name: wanted[name] for name in needed})
    except BagError as exc:
        raise DataError(str(exc)) from None
    missing = [run.topic(name) for name in needed if not run.has(name)]
    if missing:
        raise DataError(f"{path}: the bag has no {', '.join(missing)}; identification needs "
                        f"{', '.join(run.topic(name) for name in needed)}"
                        + (" (or --forces command: leg_state and command)" if forces == "applied" else ""))
    if forces == "applied":
        stamps, lengths = _by_sample(run.by_name("joint_states"), "position")
        _, applied = _by_sample(run.by_name("joint_states"), "effort")
    else:
        stamps, lengths = _by_sample(run.by_name("leg_state"), "length")
        command_stamps, applied = _by_sample(run.by_name("command"), "force")
        common = np.intersect1d(stamps, command_stamps)
        lengths = lengths[np.isin(stamps, common)]
        applied = applied[np.isin(command_stamps, common)]
        stamps = common
    estimate_stamps, estimates = _by_sample(run.by_name("estimate"), "q")
    reference = run.by_name("reference")
    reference_stamps, reference_q = _by_sample(reference, "q")
    _, reference_qd = _by_sample(reference, "qd")
    _, reference_qdd = _by_sample(reference, "qdd")
    # the samples every topic has
    common = np.intersect1d(np.intersect1d(stamps, estimate_stamps), reference_stamps)
    if len(common) < 2:
        raise DataError(f"{path}: the topics share {len(common)} samples; nothing to identify from")
    lengths, applied = lengths[np.isin(stamps, common)], applied[np.isin(stamps, common)]
    estimates = estimates[np.isin(estimate_stamps, common)]
    keep = np.isin(reference_stamps, common)
    reference_states = (reference_q[keep], reference_qd[keep], reference_qdd[keep])
    times = (common - common[0]) * 1e-9
    steps = np.diff(common)
    if len(steps) and (steps.min() != steps.max()):
        raise DataError(f"{path}: the samples are not evenly spaced (steps from {steps.min()} to {steps.max()} ns: "
                        "a run with gaps); identification needs a run recorded whole")
    sample_period = float(steps[0]) * 1e-9
    nyquist = 0.5 / sample_period
    if not 0 < cutoff < nyquist:
        raise ValueError(f"the cut-off must be between 0 and the Nyquist frequency {nyquist:g} Hz, got {cutoff}")
    edge = int(np.ceil(EDGE / cutoff / sample_period))
    if len(common) <= 2 * edge + decimation:
        raise DataError(f"{path}: {len(common)} samples ({times[-1]:.3g} s) is too short to identify from: the "
                        f"filter's ends alone take {2 * edge} samples; record a longer run "
                        "(scripts/run.sh --scenario identification)")

    poses = np.empty_like(estimates)
    for k, (target, seed) in enumerate(zip(lengths, estimates, strict=True)):
        try:
            poses[k] = mechanism.forward_kinematics(target, seed if k == 0 else poses[k - 1])[0]
        except ForwardKinematicsError:
            poses[k] = mechanism.forward_kinematics(target, seed)[0]
    held = applied.copy()
    held[1:] = 0.5 * (applied[1:] + applied[:-1])   # F over [t_k-1, t_k) and [t_k, t_k+1): the force at t_k

    filtered_poses = low_pass(poses, min(STATE_FACTOR * cutoff, 0.4 / sample_period), sample_period)
    rates = np.gradient(filtered_poses, sample_period, axis=0)
    accelerations = np.gradient(rates, sample_period, axis=0)
    return Samples(str(path), times, filtered_poses, rates, accelerations, held, reference_states, sample_period,
                   float(cutoff), int(decimation))


def best_delay(samples: Samples, leg_rows, largest: int = MAX_DELAY) -> tuple[Samples, dict]:
    """The samples shifted by the machine's latency, and each delay's residual RMS (N): the delay (0 .. ``largest``
    samples) whose instrumental-variable fit leaves the least residual, where that minimum is a true one, below the
    largest delay tried and ``LATENCY_GAIN`` below no shift's; else no shift. Under feedback with a disturbance the
    motion that follows a force answers that sample's disturbance too, and every later shift fits the disturbance a
    little better (the residual falls to the largest delay tried): there the latency is not found, and ``--delay N``
    gives it."""
    from .estimate import residual_rms

    residuals = {}
    for delay in range(largest + 1):
        rows, forces, instruments = stacked(samples.shifted(delay), leg_rows)
        residuals[delay] = residual_rms(rows, forces, instruments)
    chosen = min(residuals, key=residuals.get)
    if chosen == largest or residuals[chosen] > (1 - LATENCY_GAIN) * residuals[0]:
        chosen = 0
    return samples.shifted(chosen), residuals


def low_pass(values: np.ndarray, cutoff: float, sample_period: float) -> np.ndarray:
    """The zero-phase Butterworth low-pass of the pipeline along the first axis."""
    numerator, denominator = butter(ORDER, cutoff * 2 * sample_period)
    return filtfilt(numerator, denominator, values, axis=0)


def stacked(samples: Samples, leg_rows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A (5 m, p), F (5 m,), Z (5 m, p)): the regressor of the measured states, the forces and the regressor of
    the reference (instruments), parallel-filtered and decimated; ``leg_rows(q, qd, qdd) -> (n, 5, p)``."""
    edge = int(np.ceil(EDGE / samples.cutoff / samples.sample_period))
    chosen = np.arange(edge, len(samples) - edge, samples.decimation)

    def filtered(values):
        return low_pass(values, samples.cutoff, samples.sample_period)[chosen]

    rows = filtered(leg_rows(samples.poses, samples.rates, samples.accelerations))
    instruments = filtered(leg_rows(*samples.reference))
    forces = filtered(samples.forces)
    count = rows.shape[-1]
    return rows.reshape(-1, count), forces.reshape(-1), instruments.reshape(-1, count)
