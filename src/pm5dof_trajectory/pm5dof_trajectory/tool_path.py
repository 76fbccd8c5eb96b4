"""A tool path from a file: the signal kind ``tool_path``.

The file (``signal.path``: CSV or YAML) holds either timed poses (columns ``t, x, y, z, alpha, beta``: s, m, m, m,
rad, rad) or waypoints without times (``x, y, z, alpha, beta``). Waypoints are timed one of two ways
(``signal.timing``):

- ``planned`` (the default): straight moves from waypoint to waypoint, the tool stopping at each (or each corner
  blended within ``signal.corner_tolerance``), the feed planned within the programmed feed and the machine's
  limits (``feed_planner.py``: the tool's acceleration and jerk, the legs' speed and force through the dynamic
  model); the pre-flight check says the cycle time and where a limit holds the feed below ``signal.feed``;
- ``feed``: the constant feed, each stretch taking ``max(distance / signal.feed, turn / signal.angular_feed)``. A
  stretch of waypoints longer than ``signal.spacing`` is divided evenly first, so that a straight line of the file
  stays a straight line (at the default 2 mm the speed mid-way along a side of the example pocket is the feed to
  within 0.1 %, as ``tests/plugins/test_plugins.py`` checks; at a sharp corner the spline rounds it within a few
  millimetres and the speed swings there: a constant feed cannot turn a corner without an acceleration, which is
  why ``planned`` is the default).

The path starts where the machine is: the scenario's initial pose is its first point at t = 0, at rest, and the
file's first pose is reached from it without a jump (at the feed; for timed poses, at the first row's time, which
then must be > 0, or the first row must be the initial pose). After the last point the pose is held.

Interpolation (timed poses, and waypoints at ``timing: feed``): a quintic B-spline through every point
(``scipy.interpolate.make_interp_spline``, k = 5) with the velocity and the acceleration zero at both ends. It is
C4, so q_d, qd_d and qdd_d are continuous everywhere, including where the path starts from rest and where it stops
to hold (a clamped cubic spline is C2 inside but starts and ends with an acceleration step; Akima and PCHIP are
only C1: the computed-torque law would feed an acceleration step forward as a force step). It passes exactly
through every waypoint.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pm5dof_graph import plugins
from pm5dof_graph.params import ConfigError, Param, config_dir
from pm5dof_plant.model import COORDINATES

from .feed_planner import PARAMETERS as PLANNER_PARAMETERS
from .signals import Signal, SignalContext

COLUMNS = COORDINATES  # x, y, z, alpha, beta
TIMINGS = ("planned", "feed")


class ToolPathError(ConfigError):
    """The tool path's file cannot be read or used; the message names the file and the row."""


@dataclass(frozen=True)
class Waypoint:
    """One row of the file: its pose, its time (None: timed at the feed) and where it is in the file."""

    pose: np.ndarray
    time: float | None
    number: int   # 1-based, the file's order
    line: int     # the file's line (CSV) or 0 (YAML: the entry's number says it)


def resolve(path: str) -> Path:
    """A path's file: absolute as given; relative, in config/signals/ and then the current directory."""
    given = Path(path).expanduser()
    if given.is_absolute():
        return given
    for candidate in (config_dir() / "signals" / given, Path.cwd() / given):
        if candidate.is_file():
            return candidate
    return config_dir() / "signals" / given


def read_waypoints(path: Path) -> list[Waypoint]:
    """The rows of a CSV (a header line naming the columns; lines starting with # are comments) or YAML file
    (``waypoints:``, a list of mappings with the same keys)."""
    from pm5dof_graph.text_files import read_text, read_yaml

    if not path.exists():
        raise ToolPathError(f"tool path {path}: no such file (a relative signal.path is looked for in "
                            f"{config_dir() / 'signals'} and the current directory)")
    if path.suffix.lower() in (".yaml", ".yml"):
        document = read_yaml(path, "a tool path", ToolPathError)
        entries = document.get("waypoints") if isinstance(document, dict) else None
        if not isinstance(entries, list) or not entries:
            raise ToolPathError(f"tool path {path}: expected 'waypoints:', a list of mappings with keys "
                                f"{', '.join(COLUMNS)} (and t for timed poses)")
        rows = [(entry, 0) for entry in entries]
    elif path.suffix.lower() == ".csv":
        lines = [(number, line) for number, line in enumerate(read_text(path, "a tool path", ToolPathError)
                                                              .splitlines(), 1)
                 if line.strip() and not line.lstrip().startswith("#")]
        if not lines:
            raise ToolPathError(f"tool path {path}: empty")
        header_line, header = lines[0]
        names = [name.strip() for name in next(csv.reader([header]))]
        rows = []
        for number, line in lines[1:]:
            values = [value.strip() for value in next(csv.reader([line]))]
            if len(values) != len(names):
                raise ToolPathError(f"tool path {path}, line {number}: {len(values)} values for the {len(names)} "
                                    f"columns of line {header_line} ({', '.join(names)})")
            rows.append((dict(zip(names, values, strict=True)), number))
    else:
        raise ToolPathError(f"tool path {path}: expected a .csv or .yaml file")
    return [_waypoint(entry, i, line, path) for i, (entry, line) in enumerate(rows, 1)]


def _waypoint(entry, number: int, line: int, path: Path) -> Waypoint:
    where = f"tool path {path}, " + (f"line {line}" if line else f"waypoint {number}")
    if not isinstance(entry, dict):
        raise ToolPathError(f"{where}: expected a mapping with keys {', '.join(COLUMNS)}")
    unknown = sorted(set(entry) - {*COLUMNS, "t"})
    missing = [name for name in COLUMNS if name not in entry]
    if unknown or missing:
        raise ToolPathError(f"{where}: the columns are t (optional), {', '.join(COLUMNS)}"
                            + (f"; unknown: {', '.join(unknown)}" if unknown else "")
                            + (f"; missing: {', '.join(missing)}" if missing else ""))

    def number_of(name):
        try:
            value = float(entry[name])
        except (TypeError, ValueError):
            raise ToolPathError(f"{where}: {name} = {entry[name]!r} is not a number") from None
        if not math.isfinite(value):
            raise ToolPathError(f"{where}: {name} = {value} is not finite")
        return value

    pose = np.array([number_of(name) for name in COLUMNS])
    return Waypoint(pose, number_of("t") if "t" in entry else None, number, line)


class ToolPathSignal(Signal):
    """A path of timed poses or waypoints at a feed (a file), a quintic spline from the initial pose."""

    kind = "tool_path"
    description = "a tool path from a file (CSV or YAML: timed poses, or waypoints at a feed), a C4 quintic spline"
    too_fast = "lower signal.feed (or space the timed poses further apart)"
    parameters = (
        Param("path", kind=str, description="the file: CSV or YAML; relative: in config/signals/, then the "
                                            "current directory"),
        Param("feed", default=0.02, positive=True, maximum=2.0,
              description="waypoints without times: the tool's speed along the path (m/s)"),
        Param("angular_feed", default=0.5, positive=True, maximum=20.0,
              description="waypoints without times: the fastest turn of alpha or beta (rad/s)"),
        Param("spacing", default=0.002, minimum=0.0, maximum=1.0,
              description="timing feed: a stretch longer than this is divided evenly, so that it stays straight "
                          "(m; 0: not divided)"),
        Param("timing", kind=str, default="planned", validate=lambda value: None if value in TIMINGS else
              f"expected one of {', '.join(TIMINGS)}",
              description="waypoints without times: planned (straight moves, the feed planned within the limits "
                          "below: feed_planner.py) or feed (the constant feed, a quintic spline through them)"),
        Param("corner_tolerance", default=0.0, minimum=0.0, maximum=0.01,
              description="timing planned: each corner between waypoints blended within this (m; 0: the tool "
                          "stops at every waypoint)"),
    ) + PLANNER_PARAMETERS

    def __init__(self, context: SignalContext, params: Mapping):
        from scipy.interpolate import make_interp_spline

        params = plugins.own_values(type(self), params, f"signal kind {self.kind!r}")  # defaults filled
        self.name, self.path = context.name, resolve(params["path"])
        self.feed, self.angular_feed, self.spacing = params["feed"], params["angular_feed"], params["spacing"]
        rows = read_waypoints(self.path)
        self.rows = rows
        timed = [row.time is not None for row in rows]
        if any(timed) and not all(timed):
            first = rows[timed.index(False) if timed[0] else timed.index(True)]
            raise ToolPathError(f"{self.where(first)}: give t on every row or on none (timed poses or waypoints)")
        self.planned = None
        if not all(timed) and params["timing"] == "planned":
            self._plan(rows, context, params)
            return
        times, poses, owners = self._timed(rows, context.initial_pose) if all(timed) else \
            self._at_feed(rows, context.initial_pose)
        self.times, self.poses, self.owners = times, poses, owners  # owners: the file's row of each point
        zero = np.zeros(5)
        if len(times) == 1:
            times, poses = np.array([0.0, 1.0]), np.vstack([poses, poses])
        self.spline = make_interp_spline(times, poses, k=5, bc_type=([(1, zero), (2, zero)], [(1, zero), (2, zero)]))
        self.rate, self.acceleration = self.spline.derivative(1), self.spline.derivative(2)
        self.end = float(times[-1])

    # ------------------------------------------------------------------ timing
    def _plan(self, rows: list[Waypoint], context: SignalContext, params: Mapping) -> None:
        """The waypoints as straight moves at the feed, planned (feed_planner.py), from the initial pose."""
        from .feed_planner import Limits, PlanError
        from .path_geometry import Move, PathError
        from .planned_path import plan_path

        start = rows[0].pose if context.initial_pose is None else np.asarray(context.initial_pose, dtype=float)
        for previous, row in zip(rows, rows[1:], strict=False):
            if np.array_equal(previous.pose, row.pose):
                raise ToolPathError(f"{self.where(row)}: the waypoint repeats the one before it (a pause is a "
                                    f"timed path: give t on every row)")
        moves = [Move(row.pose, self.feed, params["corner_tolerance"] == 0, params["corner_tolerance"],
                      self._row_words(row.number)) for row in rows]
        if np.allclose(rows[0].pose, start, rtol=0, atol=1e-9):
            moves = moves[1:]
        if not moves:
            raise ToolPathError(f"tool path {self.path}: every waypoint is the initial pose; nothing to move")
        try:
            limits = Limits.of(params, self.angular_feed, context.force_limit())
            self.planned = plan_path(start, moves, context.mechanism(), limits)
        except (PlanError, PathError) as exc:
            raise ToolPathError(f"tool path {self.path}, {exc}") from None
        self.times = self.poses = self.owners = None
        self.end = self.planned.duration

    def where(self, row: Waypoint) -> str:
        return f"tool path {self.path}, " + (f"line {row.line}" if row.line else f"waypoint {row.number}")

    def _timed(self, rows: list[Waypoint], initial):
        times = np.array([row.time for row in rows])
        poses = np.array([row.pose for row in rows])
        for previous, row in zip(rows, rows[1:], strict=False):
            if not row.time > previous.time:
                raise ToolPathError(f"{self.where(row)}: t = {row.time:g} s does not come after the row before's "
                                    f"{previous.time:g} s (the times must increase)")
        owners = [row.number for row in rows]
        if initial is not None and not np.allclose(poses[0], initial, rtol=0, atol=1e-9):
            if rows[0].time <= 0:
                raise ToolPathError(f"{self.where(rows[0])}: the path starts at t = {rows[0].time:g} s at "
                                    f"{poses[0].tolist()}, but the machine starts at {list(initial)} (the "
                                    f"scenario's initial pose): start the path at t > 0, so that it is approached, "
                                    f"or at the initial pose")
            times, poses, owners = np.concatenate([[0.0], times]), np.vstack([initial, poses]), [0, *owners]
        elif rows[0].time < 0:
            raise ToolPathError(f"{self.where(rows[0])}: t = {rows[0].time:g} s is before the run's start")
        elif rows[0].time > 0:  # at the initial pose from t = 0 to the first row
            times, poses, owners = np.concatenate([[0.0], times]), np.vstack([poses[0], poses]), [0, *owners]
        return times, poses, owners

    def _at_feed(self, rows: list[Waypoint], initial):
        points = [(row.pose, row.number) for row in rows]
        if initial is not None and not np.allclose(points[0][0], initial, rtol=0, atol=1e-9):
            points.insert(0, (np.asarray(initial, dtype=float), 0))  # the approach, at the feed
        times, poses, owners = [0.0], [points[0][0]], [points[0][1]]
        for (start, _), (stop, number) in zip(points, points[1:], strict=False):
            distance = float(np.linalg.norm(stop[:3] - start[:3]))
            turn = float(np.max(np.abs(stop[3:] - start[3:])))
            duration = max(distance / self.feed, turn / self.angular_feed)
            if duration <= 0:
                row = rows[number - 1]
                raise ToolPathError(f"{self.where(row)}: the waypoint repeats the one before it (a pause is a "
                                    f"timed path: give t on every row)")
            pieces = max(1, math.ceil(distance / self.spacing - 1e-9)) if self.spacing > 0 else 1
            for piece in range(1, pieces + 1):
                fraction = piece / pieces
                times.append(times[-1] + duration / pieces)
                poses.append(start + fraction * (stop - start))
                owners.append(number)
        return np.array(times), np.array(poses), owners

    # ------------------------------------------------------------------ the signal
    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at time t: at rest on the first point until t = 0, the last pose held after the end."""
        if self.planned is not None:
            return self.planned.evaluate(t)
        if t >= self.end:
            return self.poses[-1].copy(), np.zeros(5), np.zeros(5)
        if t <= 0.0:
            return self.poses[0].copy(), np.zeros(5), np.zeros(5)
        return self.spline(t), self.rate(t), self.acceleration(t)

    def evaluate_many(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.planned is not None:
            return self.planned.evaluate_many(times)
        times = np.asarray(times, dtype=float)
        held, resting = times >= self.end, times <= 0.0
        inside = np.clip(times, 0.0, self.end)
        q, qd, qdd = self.spline(inside), self.rate(inside), self.acceleration(inside)
        q[held], qd[held], qdd[held] = self.poses[-1], 0.0, 0.0
        q[resting], qd[resting], qdd[resting] = self.poses[0], 0.0, 0.0
        return q, qd, qdd

    @property
    def duration(self) -> float:
        """When the path ends (s): the pose is held after it."""
        return self.end

    def title(self) -> str:
        timing = ", its feed planned" if self.planned is not None else ""
        return f"tool path {self.name!r} ({self.path.name}, {self.end:.3f} s long{timing})"

    def report(self) -> list[str]:
        return self.planned.report() if self.planned is not None else []

    def locate(self, t: float) -> str:
        """``, on the way to waypoint N (line L)``: the file's row the path is heading for at time ``t``."""
        if self.planned is not None:
            owner = self.planned.owner_at(t)
            return f", on the way to {owner}" if owner else (", holding the last waypoint" if t > 0 else
                                                               ", at the initial pose")
        if t >= self.end:
            return f", holding the last waypoint ({self._row_words(self.owners[-1])})"
        index = min(int(np.searchsorted(self.times, t, side="right")), len(self.owners) - 1)
        owner, previous = self.owners[index], self.owners[max(index - 1, 0)]
        if previous == 0 and owner != 0:
            return f", on the approach from the initial pose to {self._row_words(owner)}"
        return f", on the way to {self._row_words(owner)}"

    def _row_words(self, number: int) -> str:
        if number == 0:
            return "the initial pose"
        row = self.rows[number - 1]
        return f"waypoint {number}" + (f" (line {row.line} of {self.path.name})" if row.line else "")
