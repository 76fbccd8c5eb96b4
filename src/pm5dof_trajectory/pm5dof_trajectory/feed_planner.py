"""The feed planned within the machine's limits: a tool path's timing from its geometry (``path_geometry.py``).

Each stretch (rest to rest) is timed in three steps:

1. **Time-optimal under speed, acceleration and force limits** (TOPP-RA, ``toppra``, its authors' implementation,
   on a grid along s): the tool's speed within each move's programmed feed, each angle's rate within the angular
   feed, each leg's speed within ``leg_speed`` (through W(q), l_dot = W q_dot), each coordinate's acceleration
   within the tool's acceleration limits, and each leg's force within ``leg_force`` through the dynamic model:
   F = M(q) q_dd + C(q, q_d) q_d + G(q) along the path is a(s) s_dd + b(s) s_d^2 + c(s), the form TOPP-RA plans
   against (the frictionless inverse dynamics, as the pre-flight check takes it).
2. **Limited in jerk**: the path speed s_d(t) is averaged over a moving window of ``tau`` (a finite-impulse-
   response filter, as CNC interpolators smooth their feed): the acceleration then changes at most by its range
   over tau per tau, so the jerk is bounded, and s(t) stays on the same path from rest to rest. The speed limits
   are eroded by the distance the window spans first, so that averaging cannot carry the speed over them.
3. **Checked, sampled at 1 ms**: every limit on the final timing; where one is exceeded (the force and the blends'
   curvature terms are not bounded by the averaging exactly), that limit is planned again with its margin
   widened, and the window lengthened for the jerk, until none is.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from pm5dof_graph.params import Param

from .path_geometry import Stretch

FINE = 1e-4  # s: the timing's own samples (the signal interpolates between them)
CHECK = 1e-3  # s: the period the limits are checked at (the control sample)
GRID_STEP = 5e-4  # the planner's grid along s (scaled m), finer on short pieces
GRID_MAX = 6000  # points per stretch at most
ATTEMPTS = 10
SPEED_WITHIN = 1 + 1e-6  # the worst ratio to its limit a timing's speeds may reach (held exactly by step 1)
LIMIT_WITHIN = 1 - 1e-4  # ... and its accelerations, forces and jerk (the signal interpolates between samples)


class PlanError(ValueError):
    """A path the planner cannot time within the limits: the message names the move and the limit."""


# the signal's parameters of the planner (signal.<param>), shared by the tool path and the part program kinds;
# the defaults are the peaks of the paper's section 5.3 signal (config/signals/control.yaml: 0.1 m and pi/10 at
# 1 Hz), rounded down: the most the paper asks of the machine in its experiments
PARAMETERS = (
    Param("acceleration", default=3.9, positive=True, maximum=100.0,
          description="each of x, y, z: the tool's acceleration limit (m/s^2; the section 5.3 signal's peak, "
                      "0.1 m (2 pi/s)^2 = 3.95, rounded down)"),
    Param("angular_acceleration", default=12.0, positive=True, maximum=1000.0,
          description="alpha, beta: the acceleration limit (rad/s^2; section 5.3's peak, pi/10 (2 pi/s)^2 = 12.4)"),
    Param("jerk", default=24.0, positive=True, maximum=10000.0,
          description="each of x, y, z: the jerk limit (m/s^3; section 5.3's peak, 0.1 m (2 pi/s)^3 = 24.8)"),
    Param("angular_jerk", default=75.0, positive=True, maximum=100000.0,
          description="alpha, beta: the jerk limit (rad/s^3; section 5.3's peak, pi/10 (2 pi/s)^3 = 77.9)"),
    Param("leg_speed", default=1.3, positive=True, maximum=10.0,
          description="each leg's speed limit (m/s; section 5.3's signal asks up to 1.33 of the legs)"),
    Param("leg_force", default=0.0, minimum=0.0,
          description="each leg's force limit for the planned feed (N; 0: integrator.force_limit, the force the "
                      "plant refuses beyond)"),
)


@dataclass(frozen=True)
class Limits:
    """The limits a path is planned within (SI units; per coordinate x, y, z, alpha, beta where a vector)."""

    angular_feed: float
    acceleration: np.ndarray   # (5,)
    jerk: np.ndarray           # (5,)
    leg_speed: float
    leg_force: float

    @classmethod
    def of(cls, params: Mapping, angular_feed: float, force_limit: float | None) -> "Limits":
        linear, angular = params["acceleration"], params["angular_acceleration"]
        force = params["leg_force"] or force_limit
        if not force:
            raise PlanError("signal.leg_force is 0 (the plant's force limit) but no integrator.force_limit is "
                            "known here: give signal.leg_force")
        return cls(angular_feed, np.array([linear] * 3 + [angular] * 2),
                   np.array([params["jerk"]] * 3 + [params["angular_jerk"]] * 2), params["leg_speed"], float(force))


@dataclass
class Margins:
    """The share of each limit the time-optimal step plans to, and the jerk window; widened by the check."""

    speed: float = 1.0
    acceleration: float = 1.0
    force: float = 1.0
    curving: float = 0.5  # the share of the jerk limit a blend's turning may take at a steady speed
    window: float = 0.0  # s


@dataclass
class StretchTiming:
    """One stretch's timing: s, s_d and s_dd every FINE seconds from rest (t = 0) to rest (t = duration)."""

    stretch: Stretch
    s: np.ndarray
    rate: np.ndarray
    acceleration: np.ndarray
    margins: Margins
    binding: list = field(default_factory=list)  # (owner, share of its length below the feed, lowest speed, limit)

    @property
    def duration(self) -> float:
        return (len(self.s) - 1) * FINE

    def at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, s_d, s_dd) at times t (s, from the stretch's start), quintic Hermite between the samples."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        position = t / FINE
        k = np.minimum(position.astype(int), len(self.s) - 2)
        u = position - k
        p0, p1 = self.s[k], self.s[k + 1]
        v0, v1 = self.rate[k] * FINE, self.rate[k + 1] * FINE
        a0, a1 = self.acceleration[k] * FINE ** 2, self.acceleration[k + 1] * FINE ** 2
        # quintic Hermite: position, its first and second derivatives at both ends
        c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
        c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
        c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
        s = p0 + u * (v0 + u * (0.5 * a0 + u * (c3 + u * (c4 + u * c5))))
        rate = v0 + u * (a0 + u * (3 * c3 + u * (4 * c4 + u * 5 * c5)))
        acceleration = a0 + u * (6 * c3 + u * (12 * c4 + u * 20 * c5))
        return s, rate / FINE, acceleration / FINE ** 2


def grid(stretch: Stretch) -> np.ndarray:
    """The planner's grid along s: every piece's ends, at most GRID_STEP apart, at least 8 intervals a piece."""
    points = []
    budget = max(GRID_STEP, stretch.length / GRID_MAX * 1.2)
    for piece in stretch.pieces:
        count = max(8, math.ceil((piece.end - piece.start) / budget))
        points.append(np.linspace(piece.start, piece.end, count + 1)[:-1])
    points.append([stretch.length])
    return np.concatenate(points)


def speed_limit(stretch: Stretch, mechanism, limits: Limits, s: np.ndarray, share: float,
                curving: float) -> tuple:
    """The largest s_d^2 the first-order limits allow at each s and which limit sets it (an index of
    LIMIT_NAMES): the feed, the angular feed, the legs' speeds, and through a blend the jerk its turning alone
    asks at a steady speed (d3q/ds3 s_d^3, within ``curving`` of the jerk limit)."""
    poses, tangents, turning = stretch.evaluate(s, 0), stretch.evaluate(s, 1), stretch.evaluate(s, 3)
    _, jacobians, _ = mechanism.path_terms(poses, np.zeros_like(poses), np.zeros_like(poses))
    legs = np.abs(np.einsum("nij,nj->ni", jacobians, tangents))
    with np.errstate(divide="ignore"):
        bounds = np.column_stack([
            stretch.feeds(s) / np.linalg.norm(tangents[:, :3], axis=1),
            limits.angular_feed / np.max(np.abs(tangents[:, 3:]), axis=1),
            limits.leg_speed / legs,
        ]) * share
        jerk = np.min((curving * limits.jerk / np.abs(turning)) ** (1 / 3), axis=1)
    bounds = np.column_stack([bounds, jerk])
    which = np.argmin(bounds, axis=1)
    return np.min(bounds, axis=1) ** 2, which


def erode(values: np.ndarray, s: np.ndarray, window: float, speeds: np.ndarray) -> np.ndarray:
    """Each bound on s_d^2 replaced by the least within the distance ``speeds`` (s_d at each s, of a timing at
    least as fast) cover in ``window`` seconds, both ways: the span of the path the averaging window looks over."""
    reach = window * speeds
    low = np.searchsorted(s, s - reach, side="left")
    high = np.searchsorted(s, s + reach, side="right")
    out = values.copy()
    for i in range(len(s)):
        out[i] = values[low[i]:high[i]].min()
    return out


def force_terms(stretch: Stretch, mechanism, s: np.ndarray):
    """a, b, c with F = a s_dd + b s_d^2 + c along the path (n, 5) each: the dynamic model's inverse dynamics."""
    poses, tangents, curvatures = (stretch.evaluate(s, order) for order in range(3))
    zero = np.zeros_like(poses)
    _, _, gravity = mechanism.path_terms(poses, zero, zero)
    _, _, inertial = mechanism.path_terms(poses, zero, tangents)
    _, _, moving = mechanism.path_terms(poses, tangents, curvatures)
    return inertial - gravity, moving - gravity, gravity


def time_optimal(stretch: Stretch, mechanism, limits: Limits, margins: Margins, speeds=None):
    """Step 1: (s grid, s_d at each, which first-order limit sets each point's bound);
    ``speeds``: s_d on the grid of an earlier, faster timing, whose window's reach erodes the speed bounds."""
    import toppra
    from toppra.constraint import LinearConstraint

    toppra.setup_logging("CRITICAL")
    s = grid(stretch)
    bound, which = speed_limit(stretch, mechanism, limits, s, margins.speed, margins.curving)
    if speeds is not None:  # the averaging cannot carry the speed over a bound it looks across
        bound = erode(bound, s, margins.window, speeds)
    tangents, curvatures = stretch.evaluate(s, 1), stretch.evaluate(s, 2)
    a_force, b_force, c_force = force_terms(stretch, mechanism, s)
    acceleration = limits.acceleration * margins.acceleration
    force = limits.leg_force * margins.force

    class Limited(LinearConstraint):
        def __init__(self):
            super().__init__()  # collocated: each grid point's own bounds
            self.identical = True

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            a = np.hstack([tangents, a_force])
            b = np.hstack([curvatures, b_force])
            c = np.hstack([np.zeros_like(tangents), c_force])
            upper = np.concatenate([acceleration, np.full(5, force)])
            matrix = np.vstack([np.eye(10), -np.eye(10)])
            xbound = np.column_stack([np.zeros(len(s)), np.minimum(bound, 1e12)])
            return a, b, c, matrix, np.concatenate([upper, upper]), None, xbound

    path = _toppra_path(stretch)
    algorithm = toppra.algorithm.TOPPRA([Limited()], path, gridpoints=s, solver_wrapper="seidel")
    _, rates, _ = algorithm.compute_parameterization(0.0, 0.0)
    feasible = rates is not None and np.all(np.isfinite(rates))
    if not feasible or np.any(rates[1:-1] <= 0):
        # where it cannot go on: the first point it stops at, or (no timing at all) the stretch's middle
        near = stretch.evaluate([s[1 + int(np.argmax(rates[1:-1] <= 0))] if feasible else 0.5 * stretch.length])[0]
        raise PlanError(f"{stretch.moves[0].owner}: no timing within the limits moves the tool along this stretch "
                        f"(the legs' force at rest already exceeds {force:g} N, or the path passes a pose where "
                        f"the legs cannot move it; near {np.round(near, 4).tolist()})")
    return s, np.maximum(rates, 0.0), which


def _toppra_path(stretch: Stretch):
    """The stretch as toppra's geometric path: its interval alone. TOPP-RA's parameterization reads the path only
    through the constraints, and ``time_optimal``'s constraint computes its own from the stretch; toppra's
    trajectory, which would evaluate the path, is not built (its evaluation raises, as toppra's base class does)."""
    from toppra.interpolator import AbstractGeometricPath

    class Path(AbstractGeometricPath):
        @property
        def path_interval(self):
            return np.array([0.0, stretch.length])

    return Path()


def to_time(s: np.ndarray, rates: np.ndarray):
    """Samples every FINE seconds of (s, s_d, s_dd) of the profile through (s, s_d) at constant acceleration
    between them."""
    steps = np.diff(s)
    durations = 2 * steps / (rates[:-1] + rates[1:])  # a constant acceleration on each (time_optimal: s_d > 0 inside)
    # slowed by at most FINE in its duration so that it ends on a sample: the last sample is the rest it stops at
    count = int(math.ceil(float(np.sum(durations)) / FINE - 1e-9)) + 1
    slower = (count - 1) * FINE / float(np.sum(durations))
    durations, rates = durations * slower, rates / slower
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    times = np.minimum(np.arange(count) * FINE, starts[-1])
    k = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(steps) - 1)
    local = times - starts[k]
    acceleration = (rates[k + 1] - rates[k]) / durations[k]
    position = np.minimum(s[k] + rates[k] * local + 0.5 * acceleration * local ** 2, s[k + 1])
    rate = np.maximum(rates[k] + acceleration * local, 0.0)
    position[-1], rate[-1] = s[-1], 0.0
    return position, rate, acceleration


def smooth(s, rate, acceleration, window_seconds: float):
    """Step 2: (s, s_d, s_dd) averaged over the window, each exactly as the derivative of the one before: the
    average of s_d over [t - tau, t] is (s(t) - s(t - tau)) / tau, its rate (s_d(t) - s_d(t - tau)) / tau, and
    the average of s the same difference of its integral (a cubic's quadrature between samples). Each result is
    ``window`` samples longer than its input: at rest on s[-1] at its end."""
    window = max(1, int(round(window_seconds / FINE)))
    if window <= 1:
        return s.copy(), rate.copy(), acceleration.copy()
    tau = window * FINE
    s_ = np.concatenate([s, np.full(window, s[-1])])
    rate_ = np.concatenate([rate, np.zeros(window)])
    integral = np.concatenate([[0.0], np.cumsum(FINE * (s_[:-1] + s_[1:]) / 2
                                                  - FINE ** 2 * (rate_[1:] - rate_[:-1]) / 12)])

    def delayed(values, before):
        return np.concatenate([np.full(window, before), values[:-window]])

    return ((integral - delayed(integral, 0.0)) / tau, (s_ - delayed(s_, 0.0)) / tau,
            (rate_ - delayed(rate_, 0.0)) / tau)


@dataclass(frozen=True)
class Excess:
    """The worst ratio of each kind of quantity to its limit on a timing (1: at the limit)."""

    speed: float
    acceleration: float
    force: float
    jerk: float
    jerk_on_blend: bool  # the worst jerk is on a blended corner (else on a line)

    def within(self) -> bool:
        """Every ratio at most ``LIMIT_WITHIN`` (the signal interpolates between the samples checked), the speeds at
        most ``SPEED_WITHIN`` (the time-optimal step holds them exactly)."""
        return self.speed <= SPEED_WITHIN and max(self.acceleration, self.force, self.jerk) <= LIMIT_WITHIN


def sampled(timing: StretchTiming):
    """(times, q, qd, qdd) of the timing at its own samples, every FINE s from its start to its end."""
    times = np.arange(len(timing.s)) * FINE
    s, rate, acceleration = timing.s, timing.rate, timing.acceleration
    tangents, curvatures = timing.stretch.evaluate(s, 1), timing.stretch.evaluate(s, 2)
    poses = timing.stretch.evaluate(s, 0)
    rates = tangents * rate[:, None]
    accelerations = tangents * acceleration[:, None] + curvatures * (rate ** 2)[:, None]
    return times, poses, rates, accelerations


def excess(timing: StretchTiming, mechanism, limits: Limits) -> Excess:
    """Each limit's worst ratio over the timing: the speeds, accelerations and jerk (the accelerations' difference
    quotient) every FINE seconds, so that any sampling of the run at 1 ms sees no more; the legs' forces every
    CHECK seconds."""
    times, poses, rates, accelerations = sampled(timing)
    s = timing.s
    coarse = slice(None, None, int(round(CHECK / FINE)))
    _, jacobians, forces = mechanism.path_terms(poses[coarse], rates[coarse], accelerations[coarse])
    legs = np.abs(np.einsum("nij,nj->ni", jacobians, rates[coarse]))
    speed = max(float(np.max(np.linalg.norm(rates[:, :3], axis=1) / timing.stretch.feeds(s))),
                float(np.max(np.abs(rates[:, 3:]))) / limits.angular_feed,
                float(np.max(legs)) / limits.leg_speed)
    acceleration = float(np.max(np.abs(accelerations) / limits.acceleration))
    force = float(np.max(np.abs(forces))) / limits.leg_force
    jerk = np.max(np.abs(np.diff(accelerations, axis=0)) / np.diff(times)[:, None] / limits.jerk, axis=1)
    worst = int(np.argmax(jerk))
    pieces = timing.stretch.pieces
    on_blend = pieces[int(timing.stretch.piece_index(s[worst]))].blend or \
        pieces[int(timing.stretch.piece_index(s[worst + 1]))].blend
    return Excess(speed, acceleration, force, float(jerk[worst]), bool(on_blend))


def plan_stretch(stretch: Stretch, mechanism, limits: Limits) -> StretchTiming:
    """The stretch timed within every limit (steps 1-3 of the module's docstring)."""
    margins = Margins()
    s, rates, which = time_optimal(stretch, mechanism, limits, margins)
    # a stretch too slow to reach its acceleration within the jerk limit (v < a^2 / j) is quickest at the
    # acceleration sqrt(v j) and a window sqrt(v / j) (the jerk-limited rest-to-rest optimum, L / v + 2 sqrt(v / j))
    peaks = np.max(np.abs(stretch.evaluate(s, 1)) * rates[:, None], axis=0)
    moving = peaks > 1e-12
    if moving.any():
        reachable = np.sqrt(peaks[moving] * limits.jerk[moving]) / limits.acceleration[moving]
        share = float(min(1.0, np.max(reachable)))
        if share < 1.0:
            margins = replace(margins, acceleration=share)
            s, rates, which = time_optimal(stretch, mechanism, limits, margins)
    fine = to_time(s, rates)
    # the window the jerk limit asks of the time-optimal profile's acceleration
    steps = np.abs(stretch.evaluate(fine[0], 1) * fine[2][:, None])
    margins = replace(margins, window=float(np.max(np.max(steps, axis=0) / limits.jerk)))
    fastest = rates
    for _ in range(ATTEMPTS):
        s, rates, which = time_optimal(stretch, mechanism, limits, margins, fastest)
        fine = to_time(s, rates)
        timing = StretchTiming(stretch, *smooth(*fine, margins.window), margins)
        found = excess(timing, mechanism, limits)
        if found.within():
            timing.binding = binding(stretch, s, rates, which, mechanism, limits, margins)
            return timing
        margins = widened(margins, found)
    raise PlanError(f"{stretch.moves[0].owner}: the planned feed still exceeds a limit after {ATTEMPTS} attempts "
                    f"(worst: speed x{found.speed:.3f}, acceleration x{found.acceleration:.3f}, force "
                    f"x{found.force:.3f}, jerk x{found.jerk:.3f} of its limit)")


def widened(margins: Margins, found: Excess) -> Margins:
    """The margins of the next attempt: each limit a timing exceeded (``Excess.within``'s bounds) planned to 0.98 of
    the share that would have met it exactly (the speeds to 0.995), the jerk on a blend by the share of the
    jerk limit its turning may take (0.9 of it), the jerk on a line by a window 5 % longer than its excess;
    the other margins as they were."""
    over_jerk = found.jerk > LIMIT_WITHIN
    return replace(
        margins, speed=margins.speed * (0.995 / found.speed if found.speed > SPEED_WITHIN else 1.0),
        acceleration=margins.acceleration * (0.98 / found.acceleration if found.acceleration > LIMIT_WITHIN else 1.0),
        force=margins.force * (0.98 / found.force if found.force > LIMIT_WITHIN else 1.0),
        curving=margins.curving * (0.9 / found.jerk if over_jerk and found.jerk_on_blend else 1.0),
        window=margins.window * (1.05 * found.jerk if over_jerk and not found.jerk_on_blend else 1.0))


LIMIT_NAMES = ("the programmed feed", "the angular feed") + tuple(f"leg {i}'s speed" for i in range(1, 6)) + (
    "the jerk through the blended corner",)


def binding(stretch: Stretch, s, rates, which, mechanism, limits: Limits, margins: Margins) -> list:
    """Where the time-optimal speed stays below the programmed feed, per move: (owner, share of the move's
    length, lowest speed there (m/s), the limit that binds most of it)."""
    tangents = stretch.evaluate(s, 1)
    speed = rates * np.linalg.norm(tangents[:, :3], axis=1)
    feed = stretch.feeds(s)
    bound, _ = speed_limit(stretch, mechanism, limits, s, 1.0, margins.curving)
    rows = []
    owners = np.array(stretch.owners(s))
    weights = np.gradient(s)
    for owner in dict.fromkeys(owners):
        at = (owners == owner) & (np.linalg.norm(tangents[:, :3], axis=1) > 1e-9)
        slow = at & (speed < 0.99 * feed)
        if not slow.any():
            continue
        share = float(weights[slow].sum() / max(weights[at].sum(), 1e-300))
        # bound by a speed limit where the speed is at that limit's bound, else by the acceleration or force
        at_bound = slow & (rates ** 2 >= 0.98 * bound * margins.speed ** 2) & (which > 0)
        if at_bound.sum() * 2 >= slow.sum():
            limit = LIMIT_NAMES[int(np.bincount(which[at_bound]).argmax())]
        else:
            limit = "the acceleration and jerk (speeding up and slowing down)"
        rows.append((owner, share, float(speed[slow].min()), limit))
    return rows


def at_rest(timing: StretchTiming, at: float) -> bool:
    """Whether the stretch's timing has the tool at rest at time ``at`` (s from its start): no speed, no
    acceleration along the path."""
    _, rate, acceleration = (float(value[0]) for value in timing.at([at]))
    return rate <= 1e-12 and abs(acceleration) <= 1e-9


def brake(timing: StretchTiming, at: float, mechanism, limits: Limits) -> StretchTiming | None:
    """The stretch stopped at rest on its path from time ``at`` (s from its start), within the limits: the path
    speed brought to 0 by a jerk-limited S-curve (jerk down to the braking deceleration, held, jerk back to 0),
    each limit taken on the path's steepest coordinate at half its value and halved again until the stop is within
    every limit; None where the stretch's own plan stops sooner (it is at rest by ``at``, or its end is nearer)."""
    stretch = timing.stretch
    if at_rest(timing, at):
        return None
    s0, v0, a0 = (float(value[0]) for value in timing.at([at]))
    steepest = np.max(np.abs(stretch.evaluate(np.linspace(0.0, stretch.length, 400), 1)), axis=0)
    moving = steepest > 1e-12
    deceleration = 0.5 * float(np.min(limits.acceleration[moving] / steepest[moving]))
    jerk = 0.5 * float(np.min(limits.jerk[moving] / steepest[moving]))
    for _ in range(8):
        stop = _s_curve_stop(s0, v0, a0, deceleration, jerk)
        if stop is None or stop[0][-1] >= stretch.length:
            return None
        stopped = StretchTiming(stretch, *stop, timing.margins)
        if excess(stopped, mechanism, limits).within():
            return stopped
        deceleration, jerk = deceleration / 2, jerk / 2
    return None


def _s_curve_stop(s0: float, v0: float, a0: float, deceleration: float, jerk: float):
    """(s, s_d, s_dd) every FINE seconds from (s0, v0, a0) to rest: jerk -J to -a_b, -a_b held, jerk +J to 0."""
    peak = math.sqrt(max(jerk * v0 + a0 ** 2 / 2, 0.0))
    hold = 0.0
    if peak > deceleration:
        peak = deceleration
        hold = max((v0 + a0 ** 2 / (2 * jerk) - peak ** 2 / jerk) / peak, 0.0)
    peak = max(peak, -a0)
    phases = [((a0 + peak) / jerk, -jerk), (hold, 0.0), (peak / jerk, jerk)]
    total = sum(duration for duration, _ in phases)
    count = int(math.ceil(total / FINE - 1e-9)) + 1
    times = np.arange(count) * FINE  # the last at or after the stop: at rest there
    s, v, a = np.full(count, s0), np.full(count, v0), np.full(count, a0)
    start, state = 0.0, (s0, v0, a0)
    for duration, phase_jerk in phases:
        inside = (times >= start) & (times <= start + duration)
        local = times[inside] - start
        position, rate, acceleration = state
        s[inside] = position + rate * local + acceleration * local ** 2 / 2 + phase_jerk * local ** 3 / 6
        v[inside] = rate + acceleration * local + phase_jerk * local ** 2 / 2
        a[inside] = acceleration + phase_jerk * local
        state = (position + rate * duration + acceleration * duration ** 2 / 2 + phase_jerk * duration ** 3 / 6,
                 rate + acceleration * duration + phase_jerk * duration ** 2 / 2, acceleration + phase_jerk * duration)
        start += duration
    after = times > total
    s[after], v[after], a[after] = state[0], 0.0, 0.0
    if np.any(v < -1e-9):
        return None
    return np.maximum.accumulate(s), np.maximum(v, 0.0), a
