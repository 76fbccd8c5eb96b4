"""A tool path's moves timed by the feed planner: its stretches one after the other, at rest between them, as the
reference q_d(t), qd_d(t), qdd_d(t) a signal gives; and what the pre-flight check says of it (the cycle time, where
the feed falls below the programmed one and which limit binds there)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from pm5dof_plant.model import COORDINATES

from .feed_planner import Limits, plan_stretch
from .path_geometry import Move, PathError, stretches


class PlannedPath:
    """``moves`` from ``start``, planned within ``limits`` on ``mechanism`` (feed_planner.plan_stretch)."""

    def __init__(self, start, moves: list[Move], mechanism, limits: Limits):
        self.start = np.asarray(start, dtype=float)
        self.moves = moves
        self.mechanism = mechanism
        lower, upper = mechanism.limits.lower, mechanism.limits.upper
        for move in moves:  # the region is a box: the straight moves between targets inside it stay inside
            outside = (move.target < lower) | (move.target > upper)
            if outside.any():
                i = int(np.argmax(outside))
                raise PathError(f"{move.owner}: {COORDINATES[i]} = {move.target[i]:.6g} outside [{lower[i]:.6g}, "
                                f"{upper[i]:.6g}] (config limits.{COORDINATES[i]})")
        self.limits = limits
        self.timings, self.stopped_blends = [], 0
        for stretch in stretches(self.start, moves):
            timing = plan_stretch(stretch, mechanism, limits)
            if any(piece.blend for piece in stretch.pieces):
                # blending is meant to be quicker than stopping: where it is not (a tolerance too tight for the
                # jerk limit to round the corners faster than a stop), the tool stops at those corners instead
                stops = [replace(move, stop=True) for move in stretch.moves]
                stopping = [plan_stretch(part, mechanism, limits) for part in stretches(stretch.start_pose, stops)]
                if sum(part.duration for part in stopping) < timing.duration:
                    self.timings.extend(stopping)
                    self.stopped_blends += 1
                    continue
            self.timings.append(timing)
        self.starts = np.concatenate([[0.0], np.cumsum([timing.duration for timing in self.timings])])
        self.duration = float(self.starts[-1])
        self.end_pose = self.timings[-1].stretch.end_pose if self.timings else self.start

    def _timed(self, timings: list) -> None:
        self.timings = timings
        self.starts = np.concatenate([[0.0], np.cumsum([timing.duration for timing in timings])])
        self.duration = float(self.starts[-1])
        self.end_pose = timings[-1].stretch.evaluate([timings[-1].s[-1]])[0] if timings else self.start

    def stopped(self, t: float) -> "PlannedPath":
        """This path brought to rest on itself from time ``t`` within the limits (``feed_planner.brake``), the rest
        of it dropped: a copy; this one where it is at rest by ``t`` or its own stop comes sooner."""
        import copy

        from .feed_planner import FINE, StretchTiming, at_rest, brake

        if t >= self.duration:
            return self
        k = max(int(np.searchsorted(self.starts, t, side="right")) - 1, 0)
        timing = self.timings[k]
        index = int(round((t - self.starts[k]) / FINE))
        stopped = copy.copy(self)
        if at_rest(timing, index * FINE):  # at rest there (a stretch's start, an exact stop): it stays there
            kept = [StretchTiming(timing.stretch, timing.s[:index + 1], timing.rate[:index + 1],
                                  timing.acceleration[:index + 1], timing.margins)] if index > 0 else []
            stopped._timed(self.timings[:k] + kept)
            return stopped
        stop = brake(timing, index * FINE, self.mechanism, self.limits)
        if stop is None:  # its own end nearer than a stop: the stretch as planned, the later ones dropped
            stopped._timed(self.timings[:k + 1])
            return stopped
        spliced = StretchTiming(timing.stretch, *(np.concatenate([old[:index], new]) for old, new in (
            (timing.s, stop.s), (timing.rate, stop.rate), (timing.acceleration, stop.acceleration))), timing.margins)
        stopped._timed(self.timings[:k] + [spliced])
        return stopped

    def evaluate_many(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at each time (n, 5): the start pose before 0, the last pose held after the end."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        q, qd, qdd = np.tile(self.start, (len(times), 1)), np.zeros((len(times), 5)), np.zeros((len(times), 5))
        index = np.searchsorted(self.starts, times, side="right") - 1
        q[times >= self.duration] = self.end_pose
        for k in np.unique(index[(index >= 0) & (index < len(self.timings))]):
            at = index == k
            timing = self.timings[k]
            s, rate, acceleration = timing.at(times[at] - self.starts[k])
            stretch = timing.stretch
            tangents, curvatures = stretch.evaluate(s, 1), stretch.evaluate(s, 2)
            q[at] = stretch.evaluate(s, 0)
            qd[at] = tangents * rate[:, None]
            qdd[at] = tangents * acceleration[:, None] + curvatures * (rate ** 2)[:, None]
        return q, qd, qdd

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, qd, qdd = self.evaluate_many([t])
        return q[0], qd[0], qdd[0]

    def owner_at(self, t: float) -> str | None:
        """The move the tool is on at time ``t`` (its owner's words), None before the start or after the end."""
        if t < 0 or t >= self.duration or not self.timings:
            return None
        k = min(int(np.searchsorted(self.starts, t, side="right")) - 1, len(self.timings) - 1)
        timing = self.timings[k]
        s, _, _ = timing.at([t - self.starts[k]])
        return timing.stretch.owners(s)[0]

    def report(self, most: int = 5) -> list[str]:
        """The pre-flight's lines: the cycle time and the moves where the feed falls below the programmed one,
        the slowest shares first."""
        rows = [row for timing in self.timings for row in timing.binding]
        lines = [f"planned feed: cycle time {self.duration:.3f} s over {len(self.moves)} moves in "
                 f"{len(self.timings)} stretches from rest to rest (limits: acceleration "
                 f"{self.limits.acceleration[0]:g} m/s^2, jerk {self.limits.jerk[0]:g} m/s^3, leg speed "
                 f"{self.limits.leg_speed:g} m/s, leg force {self.limits.leg_force:g} N)"]
        held = [row for row in rows if not row[3].startswith("the acceleration")]
        if held:
            for owner, share, lowest, limit in sorted(held, key=lambda row: -row[1])[:most]:
                lines.append(f"  {owner}: the feed is below the programmed one over {share:.0%} of it (down to "
                             f"{lowest * 1000:.1f} mm/s), bound by {limit}")
            if len(held) > most:
                lines.append(f"  ... and {len(held) - most} more moves")
        if self.stopped_blends:
            lines.append(f"  {self.stopped_blends} blended stretches stop at their corners instead: quicker within "
                         f"the limits (the tolerance is too tight to round them faster)")
        ramps = len(rows) - len(held)
        if ramps:
            lines.append(f"  {ramps} moves speed up or slow down within the acceleration and jerk limits, below the "
                         f"feed there")
        return lines


def plan_path(start, moves: list[Move], mechanism, limits: Limits) -> PlannedPath:
    """``PlannedPath(start, moves, mechanism, limits)``, kept in the cache folder (``PM5DOF_CACHE_DIR``, else
    ~/.cache/pm5dof/plans) under a digest of everything it depends on: the moves, the limits, the mechanism's
    parameters and region, the model's and the planner's own source. The launcher's pre-flight, the trajectory
    node and the scene each build the signal; the first plans it (about a second for the example part), the
    others load the same plan, the same to the bit."""
    import hashlib
    import os
    import pickle
    import tempfile

    from pm5dof_plant.codegen import cache_dir
    from pm5dof_plant.compiled import source_hash

    digest = hashlib.sha256()
    for module in ("feed_planner.py", "path_geometry.py", "planned_path.py"):
        digest.update((Path(__file__).parent / module).read_bytes())
    # a canonical key (pickle's bytes depend on which objects are shared, not only on their values)
    parts = [np.asarray(start, dtype=float), limits.acceleration, limits.jerk,
             np.array([limits.angular_feed, limits.leg_speed, limits.leg_force]), mechanism.parameters.vector(),
             np.asarray(mechanism.limits.lower, dtype=float), np.asarray(mechanism.limits.upper, dtype=float)]
    for move in moves:
        parts.append(np.asarray(move.target, dtype=float))
        digest.update(repr((float(move.feed), bool(move.stop), float(move.tolerance), move.owner)).encode())
    for part in parts:
        digest.update(np.ascontiguousarray(part, dtype=float).tobytes())
    digest.update(repr(mechanism.limits).encode())
    digest.update(source_hash().encode())  # the dynamic model's own (its generated library's name)
    folder = cache_dir() / "plans"
    path = folder / f"{digest.hexdigest()[:24]}.pickle"
    try:
        with open(path, "rb") as file:
            plan = pickle.load(file)
        plan.mechanism = mechanism
        return plan
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError, TypeError):
        pass  # not planned yet (or a damaged entry): plan it
    plan = PlannedPath(start, moves, mechanism, limits)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        plan.mechanism = None
        with tempfile.NamedTemporaryFile(dir=folder, delete=False, suffix=".part") as file:
            pickle.dump(plan, file, protocol=5)
        os.replace(file.name, path)  # whole or not at all, when several processes plan at once
    except OSError:
        pass  # a read-only cache: plan each time
    finally:
        plan.mechanism = mechanism
    return plan
