"""A part program as a signal: the kind ``part_program``, a G-code file (``gcode.py``) whose moves are timed by the
feed planner (``feed_planner.py``) within the programmed feeds and the machine's limits.

G1 moves go at most at their F, G0 at ``signal.rapid_feed``; G61 stops at every programmed point, G64 blends the
corners within its P (or ``signal.blend_tolerance``). The program is read from the machine's pose where the run
starts (the scenario's initial pose; read without a scenario, the centre of the configured region): axes the
program has not given keep that pose's values, and its first move leaves from there. ``signal.work_offset`` maps
the part's frame to the machine's (added to every programmed pose).
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from pm5dof_graph import plugins
from pm5dof_graph.params import FLOATS, ConfigError, Param

from .feed_planner import PARAMETERS as PLANNER_PARAMETERS
from .signals import Signal, SignalContext
from .tool_path import resolve

SUFFIXES = (".ngc", ".nc", ".gcode", ".tap")


class PartProgramError(ConfigError):
    """A part program that cannot be run: the file, the line and the reason."""


class PartProgramSignal(Signal):
    """A G-code part program, its feed planned within the machine's limits."""

    kind = "part_program"
    description = "a part program (G-code: G0/G1 X Y Z A B F, G61/G64), its feed planned within the limits"
    too_fast = "lower the program's feeds (F) or the planner's limits (signal.leg_force)"
    parameters = (
        Param("path", kind=str, description="the program: .ngc, .nc, .gcode or .tap; relative: in config/signals/, "
                                            "then the current directory"),
        Param("work_offset", kind=FLOATS, length=5, default=[0.0, 0.0, 0.0, 0.0, 0.0],
              description="the part's frame in the machine's, added to every programmed pose (m, m, m, rad, rad; "
                          "zeros: the part's frame is the base frame)"),
        Param("rapid_feed", default=0.1, positive=True, maximum=2.0,
              description="G0's speed along the path (m/s)"),
        Param("angular_feed", default=0.5, positive=True, maximum=20.0,
              description="the fastest turn of alpha or beta (rad/s)"),
        Param("blend_tolerance", default=0.0001, minimum=0.0, maximum=0.01,
              description="G64 without P: a blended corner's largest distance from the programmed moves (m; the "
                          "angles within it / 0.1 m per rad)"),
    ) + PLANNER_PARAMETERS

    def __init__(self, context: SignalContext, params: Mapping):
        from .feed_planner import Limits, PlanError
        from .gcode import GcodeError, read_program_file
        from .path_geometry import Move, PathError
        from .planned_path import plan_path

        params = plugins.own_values(type(self), params, f"signal kind {self.kind!r}")  # defaults filled
        self.name, self.path = context.name, resolve(params["path"])
        if self.path.suffix.lower() not in SUFFIXES:
            raise PartProgramError(f"part program {self.path}: expected a {', '.join(SUFFIXES)} file")
        if not self.path.exists():
            raise PartProgramError(f"part program {self.path}: no such file")
        mechanism = context.mechanism()
        if context.initial_pose is not None:
            start = np.asarray(context.initial_pose, dtype=float)
        else:  # no scenario read: from the centre of the configured region (config limits)
            start = 0.5 * (mechanism.limits.lower + mechanism.limits.upper)
        try:
            program = read_program_file(self.path, start, params["work_offset"])
        except GcodeError as exc:
            raise PartProgramError(str(exc)) from None
        if not program.moves:
            raise PartProgramError(f"part program {self.path}: no move (G0 or G1 with an axis word)")
        moves = [Move(move.target, params["rapid_feed"] if move.rapid else move.feed, move.exact_stop,
                      params["blend_tolerance"] if move.tolerance is None else move.tolerance,
                      f"line {move.line} of {self.path.name}") for move in program.moves]
        self.program = program
        try:
            limits = Limits.of(params, params["angular_feed"], context.force_limit())
            self.planned = plan_path(start, moves, mechanism, limits)
        except (PlanError, PathError) as exc:
            raise PartProgramError(f"part program {self.path}, {exc}") from None

    def evaluate(self, t: float):
        return self.planned.evaluate(t)

    def evaluate_many(self, times):
        return self.planned.evaluate_many(times)

    @property
    def duration(self) -> float:
        """The cycle time (s): the last pose is held after it."""
        return self.planned.duration

    def title(self) -> str:
        return f"part program {self.name!r} ({Path(self.path).name}, cycle time {self.duration:.3f} s)"

    def locate(self, t: float) -> str:
        owner = self.planned.owner_at(t)
        return f", on the move of {owner}" if owner else ""

    def report(self) -> list[str]:
        return self.planned.report()
