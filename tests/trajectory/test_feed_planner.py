"""The feed planner (``pm5dof_trajectory.feed_planner``, ``path_geometry``, ``planned_path``) and the signals it
times (``tool_path``'s waypoints, ``part_program``): every limit held on the planned timing sampled at 1 ms, computed
here from the signal alone; the cycle time against the jerk-limited optimum in closed form and against toppra's own
time-optimal bound; exact stops met at rest, blends within their tolerance; the refusals."""
import math
import re
from pathlib import Path

import numpy as np
import pytest
from bounds_helpers import assert_bounds
from limits_helpers import assert_within, sampled

from pm5dof_graph.params import ConfigError
from pm5dof_loop.run import RunConfig
from pm5dof_plant.model import Mechanism
from pm5dof_trajectory.feed_planner import PARAMETERS, Limits
from pm5dof_trajectory.path_geometry import Move, distance_to_polyline, stretches
from pm5dof_trajectory.planned_path import PlannedPath
from pm5dof_trajectory.signals import SignalContext, signal_class
from pm5dof_trajectory.validation import check_trajectory

MECHANISM = Mechanism.from_config()
DEFAULTS = {param.name: param.default for param in PARAMETERS}
START = np.array([0.0, 0.0, -0.6, 0.0, 0.0])


def limits(**changes) -> Limits:
    return Limits.of({**DEFAULTS, **changes}, 0.5, 20000.0)


def test_the_planned_pocket_holds_every_limit_and_its_derivatives_are_its_poses():
    """The example pocket's waypoints, planned (the default timing): within every limit at 1 ms; qd_d and qdd_d
    the central differences of q_d and qd_d; at rest at the start and at the end, the last waypoint held."""
    signal = RunConfig.of_scenario("pocket").signal
    assert signal.planned is not None and "its feed planned" in signal.title()
    times, q, qd, qdd = assert_within(signal, signal.planned.limits, feed=0.05)
    step = 1e-6
    inside = (times > step) & (times < signal.duration - step)
    q0, qd0, _ = signal.evaluate_many(times[inside] - step)
    q1, qd1, _ = signal.evaluate_many(times[inside] + step)
    assert np.allclose((q1 - q0) / (2 * step), qd[inside], rtol=0, atol=1e-8)
    assert np.allclose((qd1 - qd0) / (2 * step), qdd[inside], rtol=0, atol=1e-4)
    assert np.array_equal(q[0], START) and not qd[0].any() and not qdd[0].any()
    waypoints = np.loadtxt(signal.path, delimiter=",", comments="#", skiprows=3)
    assert np.allclose(q[-1], waypoints[-1], rtol=0, atol=1e-15) and not qd[-1].any() and not qdd[-1].any()
    # the tool reaches the feed mid-way along the outer loop's long side (60 mm), and no more
    speed = np.linalg.norm(qd[:, :3], axis=1)
    assert abs(np.max(speed) - 0.05) < 1e-6


def test_every_exact_stop_is_met_at_rest_on_its_programmed_point():
    signal = RunConfig.of_scenario("pocket").signal
    plan = signal.planned
    waypoints = np.loadtxt(signal.path, delimiter=",", comments="#", skiprows=3)
    q, qd, qdd = plan.evaluate_many(plan.starts[1:])  # the end of each stretch
    assert len(plan.timings) == len(waypoints) - 1 + 1  # the approach, then a stretch per waypoint after the first
    assert np.allclose(q, waypoints, rtol=0, atol=1e-12)
    assert np.max(np.abs(qd)) < 1e-12 and np.max(np.abs(qdd)) < 1e-9


def jerk_limited_optimum(length, feed, acceleration, jerk):
    """The least time of a rest-to-rest move of ``length`` within the three limits (the seven-phase S-curve)."""
    if feed * jerk >= acceleration ** 2:  # the acceleration is reached on the way to the feed
        ramp_time, ramp_length = feed / acceleration + acceleration / jerk, feed * (feed / acceleration
                                                                                     + acceleration / jerk)
    else:
        ramp_time, ramp_length = 2 * math.sqrt(feed / jerk), 2 * feed * math.sqrt(feed / jerk)
    if length >= ramp_length:
        return length / feed + ramp_time
    raise ValueError("the move is too short to reach the feed")


@pytest.mark.parametrize("feed, jerk", [(0.05, 24.0), (0.3, 400.0)])
def test_a_straight_move_takes_the_jerk_limited_optimum_and_no_less_than_toppras_bound(feed, jerk):
    """A 60 mm move along x from rest to rest: the planned time equals the S-curve's closed form within 1 %
    (with the acceleration reached and not: the two cases of the optimum), never below it, and above the
    time-optimal time without a jerk limit that toppra computes with its own stock constraints."""
    import toppra
    from toppra.constraint import JointAccelerationConstraint, JointVelocityConstraint

    length, limit = 0.06, limits(jerk=jerk)
    target = START + np.array([length, 0, 0, 0, 0])
    plan = PlannedPath(START, [Move(target, feed, True, 0.0, "the move")], MECHANISM, limit)
    optimum = jerk_limited_optimum(length, feed, limit.acceleration[0], jerk)
    assert optimum - 1e-4 <= plan.duration <= optimum * 1.01
    path = toppra.SplineInterpolator([0.0, 1.0], np.array([START, target]), bc_type="clamped")
    velocity = JointVelocityConstraint(np.array([feed, 1, 1, 1, 1]))
    acceleration = JointAccelerationConstraint(np.concatenate([limit.acceleration]))
    unlimited = toppra.algorithm.TOPPRA([velocity, acceleration], path, gridpoints=np.linspace(0, 1, 2001),
                                        solver_wrapper="seidel").compute_trajectory(0, 0).duration
    bang_bang = length / feed + feed / limit.acceleration[0]
    assert abs(unlimited - bang_bang) < 1e-2 * bang_bang  # toppra's own bound is the trapezoid's (its grid's)
    assert plan.duration > unlimited
    assert_within(plan_signal(plan), limit, feed)


def plan_signal(plan):
    class Planned:
        duration = plan.duration
        evaluate_many = staticmethod(plan.evaluate_many)
    return Planned()


def test_the_leg_force_limit_binds_through_the_dynamic_model():
    """With a leg-force limit a little above what holding the tool still needs, a fast move is held back by the
    force (the forces along it reach the limit, within it), and the plan takes longer than without the limit."""
    target = START + np.array([0.1, 0.0, -0.1, 0.0, 0.0])
    _, _, holding = MECHANISM.path_terms(np.array([START, target]), np.zeros((2, 5)), np.zeros((2, 5)))
    force = float(np.max(np.abs(holding))) * 1.02
    free = PlannedPath(START, [Move(target, 0.5, True, 0.0, "m")], MECHANISM, limits(jerk=1000.0,
                                                                                    acceleration=50.0))
    held = PlannedPath(START, [Move(target, 0.5, True, 0.0, "m")], MECHANISM, limits(jerk=1000.0,
                                                                                    acceleration=50.0,
                                                                                    leg_force=force))
    assert held.duration > free.duration * 1.05
    _, q, qd, qdd = sampled(plan_signal(held), 1e-3)
    peak = float(np.max(np.abs(MECHANISM.path_terms(q, qd, qdd)[2])))
    assert force * 0.98 < peak <= force * (1 + 1e-6)


def test_a_blend_stays_within_its_tolerance_and_uses_it():
    """The part program's pocket corners (G64 P0.5): every sample at 0.1 ms within 0.5 mm of the programmed moves,
    and the corners rounded (the largest distance above half the tolerance); the tool does not stop there."""
    signal = RunConfig.of_scenario("part").signal
    blended = [timing for timing in signal.planned.timings if any(piece.blend for piece in timing.stretch.pieces)]
    assert len(blended) == 1
    stretch = blended[0].stretch
    corners = np.array([stretch.start_pose] + [move.target for move in stretch.moves])
    assert len(stretch.moves) == 5  # the plunge's end, then the four sides
    s = blended[0].at(np.arange(0, blended[0].duration, 1e-4))[0]
    positions = stretch.evaluate(s)[:, :3]
    distance = distance_to_polyline(positions, corners[:, :3])
    assert np.max(distance) <= 0.0005 * (1 + 1e-9) and np.max(distance) > 0.00025
    rates = np.linalg.norm(blended[0].at(np.arange(0.2, blended[0].duration - 0.2, 1e-3))[1][:, None] *
                           stretch.evaluate(s[0:1], 1)[:, :3], axis=1)
    assert np.min(rates) > 0.0


def test_the_part_program_passes_the_pre_flight_check_by_construction_and_says_its_cycle_time(capsys):
    config = RunConfig.of_scenario("part")
    signal = config.signal
    check_trajectory(signal, config.mechanism("trajectory"), signal.duration + 0.5, 0.001,
                     config.integrator.force_limit)
    report = signal.report()
    assert report[0].startswith(f"planned feed: cycle time {signal.duration:.3f} s over 11 moves")
    # the retract that stands the tool upright (line 18) is held by the angular feed, not by the feed
    assert any("line 18 of part.ngc" in line and "bound by the angular feed" in line for line in report)
    assert_within(signal, signal.planned.limits, feed=0.1)  # the rapids' feed is the program's fastest
    # the planned run follows the programmed feed where no limit binds: the pocket's sides at 50 mm/s
    speeds = np.linalg.norm(sampled(signal)[2][:, :3], axis=1)
    assert abs(np.max(speeds[(speeds < 0.0501)]) - 0.05) < 1e-3


def test_a_part_program_is_a_signal_by_its_file(tmp_path):
    """``--signal part.ngc``: the kind part_program on that file; a wrong word refused naming the file and line."""
    from pm5dof_loop.choices import RunChoices

    program = tmp_path / "slot.ngc"
    program.write_text("G21 G90\nG0 X0 Y0 Z-620\nG1 Z-630 F300\nG1 X15 F1200\nG0 Z-620\nM30\n")
    signal = RunConfig.of_scenario("pocket", choices=RunChoices(signal=str(program), duration=1.0)).signal
    assert signal.kind == "part_program" and signal.name == "slot"
    assert np.allclose(signal.evaluate(signal.duration + 1)[0], [0.015, 0.0, -0.62, 0.0, 0.0], atol=1e-15)
    program.write_text("G21 G90\nG0 X0 Y0 Z-620\nG2 X10 Y0 I5\n")
    with pytest.raises(ConfigError, match=r"slot.ngc, line 3: 'G2' is not supported"):
        RunConfig.of_scenario("pocket", choices=RunChoices(signal=str(program), duration=1.0)).signal  # noqa: B018


@pytest.mark.parametrize("text, message", [
    ("G0 X200 Y0 Z-620\n", r"line 1 of p.ngc: x = 0.2 outside \[-0.15, 0.15\] \(config limits.x\)"),
    ("G0 X0 Y0 Z-600\n", "line 1 of p.ngc: the move goes nowhere"),
    ("G21\n", "no move"),
])
def test_a_program_the_planner_cannot_take_is_refused_naming_its_line(tmp_path, text, message):
    program = tmp_path / "p.ngc"
    program.write_text(text)
    with pytest.raises(ConfigError, match=message):
        signal_class("part_program").build(SignalContext("p", START), {"path": str(program)})


def test_a_leg_force_limit_below_holding_the_tool_is_refused_naming_the_stretch(tmp_path):
    program = tmp_path / "p.ngc"
    program.write_text("G0 X10 Y0 Z-620\n")
    with pytest.raises(ConfigError, match=r"p.ngc, line 1 of p.ngc: no timing within the limits"):
        signal_class("part_program").build(SignalContext("p", START), {"path": str(program), "leg_force": 10.0})


def test_waypoints_blended_at_a_corner_tolerance_are_quicker_than_a_dwell_free_straight_line_cannot_be():
    """signal.corner_tolerance blends the waypoints' corners; 0 stops at each: the stops' stretches are the
    waypoints', the blended path one stretch."""
    moves = [Move(START + np.array([0.02, 0, 0, 0, 0]), 0.05, False, 0.001, "a"),
             Move(START + np.array([0.02, 0.02, 0, 0, 0]), 0.05, True, 0.0, "b")]
    assert len(stretches(START, moves)) == 1
    stops = [Move(move.target, move.feed, True, 0.0, move.owner) for move in moves]
    assert len(stretches(START, stops)) == 2


@pytest.mark.parametrize("kind", ["tool_path", "part_program"])
def test_each_planned_kind_declares_each_parameter_once(kind):
    """The planner's limits join each kind's own parameters: a name declared twice would stop the node at start."""
    names = [param.name for param in signal_class(kind).parameters]
    assert len(names) == len(set(names)) and {"acceleration", "jerk", "leg_speed", "leg_force"} <= set(names)


def test_a_part_programs_work_offset_moves_every_programmed_pose_by_it(tmp_path):
    """signal.work_offset: the part's frame in the machine's. The same program with an offset ends at its last
    programmed pose plus the offset, and passes through each exact stop shifted by it; the zeros of the default
    leave the program's poses as written."""
    program = tmp_path / "square.ngc"
    program.write_text("G21 G90 G61\nG0 X0 Y0 Z-620 A0 B0\nG1 X10 F1200\nG1 Y10\nM30\n")
    offset = [0.02, -0.01, -0.005, 0.0, math.radians(5)]
    plain = signal_class("part_program").build(SignalContext("p", START), {"path": str(program)})
    moved = signal_class("part_program").build(SignalContext("p", START), {"path": str(program),
                                                                          "work_offset": offset})
    assert np.allclose(plain.evaluate(plain.duration + 1)[0], [0.01, 0.01, -0.62, 0.0, 0.0], rtol=0, atol=1e-15)
    assert np.allclose(moved.evaluate(moved.duration + 1)[0], np.array([0.01, 0.01, -0.62, 0.0, 0.0]) + offset,
                       rtol=0, atol=1e-15)
    stops = moved.planned.evaluate_many(moved.planned.starts[1:])[0]
    expected = np.array([[0.0, 0.0, -0.62, 0, 0], [0.01, 0.0, -0.62, 0, 0], [0.01, 0.01, -0.62, 0, 0]]) + offset
    assert np.allclose(stops, expected, rtol=0, atol=1e-12)


def test_a_leg_speed_limit_holds_the_feed_back_and_the_report_names_the_leg():
    """signal.leg_speed below what the feed asks of the legs: the legs' speeds reach the limit and stay within it
    (through W, computed here), the tool below its feed there, and the report names the leg that binds."""
    target = START + np.array([0.06, 0.0, -0.04, 0.0, 0.0])
    limit = limits(leg_speed=0.02)
    plan = PlannedPath(START, [Move(target, 0.05, True, 0.0, "line 7 of p.ngc")], MECHANISM, limit)
    times, q, qd, _ = assert_within(plan_signal(plan), limit, 0.05)
    legs = np.abs(np.einsum("nij,nj->ni", MECHANISM.path_terms(q, qd, np.zeros_like(qd))[1], qd))
    assert 0.02 * 0.99 < np.max(legs) <= 0.02 * (1 + 1e-6)
    assert np.max(np.linalg.norm(qd[:, :3], axis=1)) < 0.05 * 0.9
    binding = [line for line in plan.report() if "line 7 of p.ngc" in line]
    at_limit = int(np.argmax(np.max(legs, axis=0))) + 1  # the leg whose speed reaches the limit
    assert len(binding) == 1 and binding[0].endswith(f"bound by leg {at_limit}'s speed"), plan.report()


def test_a_plan_is_kept_once_and_loaded_the_same_to_the_bit_and_a_damaged_one_is_planned_again(tmp_path,
                                                                                                  monkeypatch):
    """The pre-flight, the trajectory node and the scene each build a planned signal: the first plans it, the others
    load the plan from the cache folder (PM5DOF_CACHE_DIR); a change of a limit is another plan; a damaged entry is
    planned again, not an error."""
    monkeypatch.setenv("PM5DOF_CACHE_DIR", str(tmp_path))
    moves = [Move(START + np.array([0.03, 0.01, -0.02, 0.05, 0.0]), 0.05, True, 0.0, "m")]
    times = np.arange(0, 1.5, 1e-3)
    from pm5dof_trajectory.planned_path import plan_path

    first = plan_path(START, moves, MECHANISM, limits())
    (entry,) = (tmp_path / "plans").iterdir()
    again = plan_path(START, moves, MECHANISM, limits())
    assert again is not first and again.mechanism is MECHANISM
    assert all(np.array_equal(a, b) for a, b in zip(first.evaluate_many(times), again.evaluate_many(times),
                                                    strict=True))
    other = plan_path(START, moves, MECHANISM, limits(acceleration=0.2))
    assert len(list((tmp_path / "plans").iterdir())) == 2 and other.duration > first.duration
    entry.write_bytes(b"not a plan")
    damaged = plan_path(START, moves, MECHANISM, limits())
    assert np.array_equal(damaged.evaluate_many(times)[0], first.evaluate_many(times)[0])
    assert entry.read_bytes() != b"not a plan"  # planned again and kept


X_MOVE, ALPHA_MOVE = np.array([0.06, 0.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 0.3, 0.0])
# each of the planner's limits lowered alone: (its lowered value, a move it binds, the move's feed, the coordinate
# and the quantity it limits (2: acceleration, 3: jerk), a move of the other coordinates it leaves alone)
ALONE = {"acceleration": (0.5, X_MOVE, 0.1, 0, 2, ALPHA_MOVE),
         "jerk": (2.0, X_MOVE, 0.1, 0, 3, ALPHA_MOVE),
         "angular_acceleration": (1.0, ALPHA_MOVE, 0.05, 3, 2, X_MOVE),
         "angular_jerk": (5.0, ALPHA_MOVE, 0.05, 3, 3, X_MOVE)}


@pytest.mark.parametrize("name", sorted(ALONE))
def test_each_limit_alone_binds_its_own_coordinates_and_leaves_the_others_as_they_were(name):
    """signal.<limit> lowered alone: on a move of its coordinates the quantity it limits (computed here from the
    samples at 1 ms) reaches it and stays within it, every other limit held, and the move takes longer; a move of
    the other coordinates (the angles for a linear limit, x for an angular one) is planned as with the defaults."""
    value, move, feed, coordinate, quantity, other = ALONE[name]
    lowered = limits(**{name: value})
    plan = PlannedPath(START, [Move(START + move, feed, True, 0.0, "m")], MECHANISM, lowered)
    _, _, _, qdd = assert_within(plan_signal(plan), lowered, feed)
    measured = qdd if quantity == 2 else np.diff(qdd, axis=0) / 1e-3
    assert 0.9 * value < np.max(np.abs(measured[:, coordinate])) <= value * (1 + 1e-6)
    default = PlannedPath(START, [Move(START + move, feed, True, 0.0, "m")], MECHANISM, limits())
    assert plan.duration > default.duration * 1.1
    times = np.arange(0, 2.0, 1e-3)
    untouched = [PlannedPath(START, [Move(START + other, feed, True, 0.0, "m")], MECHANISM, limit)
                 for limit in (lowered, limits())]
    assert untouched[0].duration == untouched[1].duration
    assert np.array_equal(untouched[0].evaluate_many(times)[0], untouched[1].evaluate_many(times)[0])


def _program(tmp_path, text, **settings):
    program = tmp_path / "p.ngc"
    program.write_text(text)
    return signal_class("part_program").build(SignalContext("p", START), {"path": str(program), **settings})


def _speeds_by_stretch(signal):
    times, _, qd, _ = sampled(signal)
    speeds = np.linalg.norm(qd[:, :3], axis=1)
    starts = signal.planned.starts
    return [float(np.max(speeds[(times >= begin) & (times <= end)])) for begin, end in zip(starts[:-1], starts[1:],
                                                                                            strict=True)]


@pytest.mark.parametrize("rapid_feed", [None, 0.05])
def test_a_part_programs_rapid_feed_sets_g0s_speed_and_leaves_g1s_feed(tmp_path, rapid_feed):
    """signal.rapid_feed (default 0.1 m/s): a G0 goes at it, the G1 after it at its own F (1200 mm/min)."""
    settings = {} if rapid_feed is None else {"rapid_feed": rapid_feed}
    signal = _program(tmp_path, "G21 G90 G61\nG0 X20\nG1 X40 F1200\nM30\n", **settings)
    rapid, cut = _speeds_by_stretch(signal)
    assert abs(rapid - (rapid_feed or 0.1)) < 1e-4 and abs(cut - 0.02) < 1e-4


@pytest.mark.parametrize("angular_feed", [None, 0.2])
def test_a_part_programs_angular_feed_sets_the_fastest_turn(tmp_path, angular_feed):
    """signal.angular_feed (default 0.5 rad/s): a G1 of A alone turns at most at it, and reaches it; it ends on
    the programmed angle (A in degrees)."""
    settings = {} if angular_feed is None else {"angular_feed": angular_feed}
    signal = _program(tmp_path, "G21 G90 G61\nG1 A10 F1200\nM30\n", **settings)
    _, q, qd, _ = sampled(signal)
    assert abs(np.max(np.abs(qd[:, 3])) - (angular_feed or 0.5)) < 1e-3 * (angular_feed or 0.5)
    assert np.max(np.abs(qd[:, 3])) <= (angular_feed or 0.5) * (1 + 1e-6)
    assert np.allclose(q[-1], START + [0, 0, 0, math.radians(10), 0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("tolerance", [None, 0.0005, 0.0])
def test_a_part_programs_blend_tolerance_bounds_g64s_corners_without_p(tmp_path, tolerance):
    """signal.blend_tolerance (default 0.1 mm), for a G64 without P: the tool passes every corner within it of the
    programmed moves and uses more than half of it; 0 keeps it on the moves (it comes to rest at each corner)."""
    settings = {} if tolerance is None else {"blend_tolerance": tolerance}
    signal = _program(tmp_path, "G21 G90 G64\nG1 X20 F1200\nG1 Y20\nG1 X0\nM30\n", **settings)
    corners = START + np.array([[0, 0, 0, 0, 0], [0.02, 0, 0, 0, 0], [0.02, 0.02, 0, 0, 0], [0, 0.02, 0, 0, 0]])
    _, q, qd, _ = sampled(signal, 1e-4)
    distance = np.max(distance_to_polyline(q[:, :3], corners[:, :3]))
    tolerance = 0.0001 if tolerance is None else tolerance
    if tolerance:
        assert tolerance / 2 < distance <= tolerance * (1 + 1e-9)
    else:
        assert distance < 1e-12
        for corner in corners[1:3]:  # the tool at rest where it passes each corner
            nearest = np.argmin(np.linalg.norm(q[:, :3] - corner[:3], axis=1))
            assert np.linalg.norm(q[nearest, :3] - corner[:3]) < 1e-9 and np.linalg.norm(qd[nearest]) < 1e-5


# the part program's own settings and the planner's limits: (lowest accepted, highest accepted, lowest refused,
# highest refused or None where there is no maximum)
PART_PROGRAM_BOUNDS = {"rapid_feed": (1e-9, 2.0, 0.0, 2.5), "angular_feed": (1e-9, 20.0, 0.0, 25.0),
                       "blend_tolerance": (0.0, 0.01, -0.005, 0.015), "acceleration": (1e-9, 100.0, 0.0, 150.0),
                       "angular_acceleration": (1e-9, 1000.0, 0.0, 1500.0), "jerk": (1e-9, 1e4, 0.0, 1.5e4),
                       "angular_jerk": (1e-9, 1e5, 0.0, 1.5e5), "leg_speed": (1e-9, 10.0, 0.0, 15.0),
                       "leg_force": (0.0, 1e9, -1.0, None)}


@pytest.mark.parametrize("name", sorted(PART_PROGRAM_BOUNDS))
def test_each_part_program_setting_is_accepted_at_its_bounds_and_refused_past_them(name):
    from pm5dof_trajectory.part_program import PartProgramSignal

    assert_bounds(PartProgramSignal, "part program", {"path": "p.ngc"}, name, *PART_PROGRAM_BOUNDS[name])


def test_a_part_program_that_names_only_its_file_gets_the_documented_settings():
    """What a program gets for the settings it leaves out: no work offset, G0 at 0.1 m/s, 0.5 rad/s of turn, G64's
    corners within 0.1 mm, and the planner's limits of the paper's section 5.3 signal (its peaks rounded down),
    the legs' force limit the plant's."""
    from pm5dof_graph import plugins
    from pm5dof_trajectory.part_program import PartProgramSignal

    values = plugins.own_values(PartProgramSignal, {"path": "p.ngc"}, "part program")
    del values["path"]
    assert values == {"work_offset": [0.0] * 5, "rapid_feed": 0.1, "angular_feed": 0.5, "blend_tolerance": 0.0001,
                      "acceleration": 3.9, "angular_acceleration": 12.0, "jerk": 24.0, "angular_jerk": 75.0,
                      "leg_speed": 1.3, "leg_force": 0.0}
    assert Limits.of(values, 0.5, 20000.0).leg_force == 20000.0


def test_a_blend_holds_the_angles_within_the_tolerance_at_0_1_m_per_rad(tmp_path):
    """G64 P0.5 at a corner of the angles alone (A then B, the position straight on): alpha and beta pass the
    corner within 0.5 mm / (0.1 m per rad) = 5 mrad of the programmed turns and use more than half of it; the
    position stays on its line."""
    signal = _program(tmp_path, "G21 G90 G64 P0.5\nG1 X20 A10 F1200\nG1 X40 B10\nM30\n")
    _, q, _, _ = sampled(signal, 1e-4)
    turn = math.radians(10)
    angles = np.max(distance_to_polyline(q[:, 3:], np.array([[0.0, 0.0], [turn, 0.0], [turn, turn]])))
    assert 0.0025 < angles <= 0.005 * (1 + 1e-9)
    assert np.max(distance_to_polyline(q[:, :3], np.array([START[:3], START[:3] + [0.04, 0, 0]]))) < 1e-12


def test_the_cycle_times_the_docs_state_are_those_the_shipped_paths_get(tmp_path):
    """docs/results.md's table of the shipped paths (benchmarks/feed_planning.py's first) and docs/machining.md's
    pre-flight lines say each path's cycle time to the millisecond and where its feed falls below the programmed
    one: they are what the paths get as the code is (a plan that changed, within the limits all the same, has to
    be measured again there)."""
    docs = Path(__file__).resolve().parents[2] / "docs"
    results, machining = (docs / "results.md").read_text(), (docs / "machining.md").read_text()
    feed = tmp_path / "timing_feed.yaml"
    feed.write_text("/**:\n  ros__parameters:\n    signal:\n      timing: feed\n")
    for scenario, timing, params in (("pocket", "feed", [feed]), ("pocket", "planned", []),
                                     ("part", "planned (G-code)", [])):
        duration = RunConfig.of_scenario(scenario, params).signal.duration
        assert f"| {scenario} | {timing} | {duration:.3f} |" in results, (scenario, timing, duration)
    part = RunConfig.of_scenario("part").signal
    assert f"pre-flight: planned feed: cycle time {part.duration:.3f} s over 11 moves" in machining
    report = part.planned.report()  # the pre-flight's lines as docs/machining.md shows them
    assert f"pre-flight: {report[0].split(' (limits: ')[0]} (limits: ...)\n" in machining
    for line in report[1:]:
        assert f"pre-flight: {line}\n" in machining, line


def test_between_its_samples_a_timing_is_the_quintic_through_their_positions_rates_and_accelerations():
    """The reference between the planner's samples (every FINE s; a control period or a job's start need not fall
    on one) is the quintic Hermite of the two samples around: a quintic timing comes back exactly, off its samples
    and at its end, and its rate and acceleration with it."""
    from pm5dof_trajectory.feed_planner import FINE, Margins, StretchTiming

    coefficients = np.array([0.02, 0.3, -1.5, 4.0, -7.0, 9.0])   # s(t) = sum c_k t^k over 0.0 .. 0.01 s

    def exact(t, derivative=0):
        return np.polynomial.polynomial.polyval(t, np.polynomial.polynomial.polyder(coefficients, derivative))

    samples = np.arange(101) * FINE
    timing = StretchTiming(None, exact(samples), exact(samples, 1), exact(samples, 2), Margins())
    times = np.array([0.0, 0.37 * FINE, 12.5 * FINE, 57.91 * FINE, 99.999 * FINE, 100 * FINE])
    s, rate, acceleration = timing.at(times)
    np.testing.assert_allclose(s, exact(times), rtol=0, atol=1e-14)
    np.testing.assert_allclose(rate, exact(times, 1), rtol=0, atol=1e-10)
    np.testing.assert_allclose(acceleration, exact(times, 2), rtol=0, atol=1e-6)


def test_at_and_past_its_end_a_timing_is_its_last_sample():
    """Samples no polynomial passes through (a sine of 1.2 rad a sample): at its end and after it the timing gives
    its last sample, not the quintic of the interval before carried on."""
    from pm5dof_trajectory.feed_planner import FINE, Margins, StretchTiming

    t = np.arange(51) * FINE
    omega = 1.2 / FINE
    timing = StretchTiming(None, np.sin(omega * t), omega * np.cos(omega * t), -omega ** 2 * np.sin(omega * t),
                           Margins())
    assert timing.duration == pytest.approx(50 * FINE, rel=1e-12)
    s, rate, acceleration = timing.at([50 * FINE, 60 * FINE])
    np.testing.assert_allclose(s, np.sin(omega * t[-1]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(rate, omega * np.cos(omega * t[-1]), rtol=1e-9)
    np.testing.assert_allclose(acceleration, -omega ** 2 * np.sin(omega * t[-1]), rtol=1e-9)


def test_a_profile_of_constant_accelerations_is_sampled_exactly_and_ends_at_rest_on_a_sample():
    """Step 1's profile in time: (s, s_d) points with a constant acceleration between them, sampled every FINE s.
    Rest to rest over 1 m, accelerating at 1 m/s^2 then braking at 1 m/s^2: exactly 2 s, 20001 samples, each the
    closed form. A profile whose time is not a whole number of samples is slowed to end on the next one: its speeds
    scaled by the ratio of the two times, its end at rest on the end of s."""
    from pm5dof_trajectory.feed_planner import FINE, to_time

    s, rate, acceleration = to_time(np.array([0.0, 0.5, 1.0]), np.array([0.0, 1.0, 0.0]))
    t = np.arange(20001) * FINE
    assert len(s) == 20001
    braking = t > 1.0
    np.testing.assert_allclose(s, np.where(braking, 0.5 + (t - 1) - (t - 1) ** 2 / 2, t ** 2 / 2), rtol=0, atol=1e-12)
    np.testing.assert_allclose(rate, np.where(braking, 2.0 - t, t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(acceleration[:-1], np.where(t >= 1.0, -1.0, 1.0)[:-1], rtol=0, atol=1e-9)
    assert (s[-1], rate[-1]) == (1.0, 0.0)
    peak = 1.0 + 0.3e-4 / 2   # the same moves 3e-5 s quicker: 2 s - 0.3 samples, slowed to 2 s
    s, rate, _ = to_time(np.array([0.0, 0.5, 1.0]), np.array([0.0, peak, 0.0]))
    assert len(s) == 20001 and (s[-1], rate[-1]) == (1.0, 0.0)
    slower = 2.0 / (2.0 / peak)
    np.testing.assert_allclose(rate[10000], peak / slower, rtol=1e-12)
    np.testing.assert_allclose(s[10000], 0.5, rtol=0, atol=1e-12)


@pytest.mark.parametrize("samples", [0, 0.6, 1, 1.4, 2, 3, 50])
def test_the_jerk_window_averages_over_its_whole_samples_and_one_sample_or_none_leaves_the_timing(samples):
    """Step 2 over ``samples`` FINE-periods: a window of less than one and a half samples (rounded to one, or none)
    is the timing itself; a window of n samples gives a timing n samples longer, at rest on the end at its end,
    whose speed is the difference quotient of the input's s over the window and whose acceleration that of its
    speed, starting from rest."""
    from pm5dof_trajectory.feed_planner import FINE, smooth, to_time

    s, rate, acceleration = to_time(np.array([0.0, 0.002, 0.004]), np.array([0.0, 0.2, 0.0]))
    averaged = smooth(s, rate, acceleration, samples * FINE)
    window = round(samples)
    if window <= 1:
        for result, given in zip(averaged, (s, rate, acceleration), strict=True):
            assert np.array_equal(result, given) and result is not given
        return
    smoothed_s, smoothed_rate, smoothed_acceleration = averaged
    assert len(smoothed_s) == len(s) + window
    padded = np.concatenate([np.zeros(window), s, np.full(window, s[-1])])
    np.testing.assert_allclose(smoothed_rate, (padded[window:] - padded[:-window])[:len(s) + window] / (window * FINE),
                               rtol=0, atol=1e-9)
    padded_rate = np.concatenate([np.zeros(window), rate, np.zeros(window)])
    np.testing.assert_allclose(smoothed_acceleration, (padded_rate[window:] - padded_rate[:-window])[:len(s) + window]
                               / (window * FINE), rtol=0, atol=1e-6)
    assert smoothed_s[-1] == pytest.approx(s[-1], abs=1e-15) and smoothed_rate[-1] == 0.0
    assert np.all(np.diff(smoothed_s) >= -1e-15) and smoothed_s[0] == 0.0


def test_the_planners_grid_holds_each_pieces_ends_is_fine_on_a_short_stretch_and_bounded_on_a_long_one():
    """The grid along s: every piece's ends among its points, at least 8 intervals a piece; at most GRID_STEP apart
    on a stretch short enough, and on a long one at most GRID_MAX points, 1.2 times the even spacing apart at
    most."""
    from pm5dof_trajectory.feed_planner import GRID_MAX, GRID_STEP, grid

    corner = [Move(START + np.array([0.002, 0, 0, 0, 0]), 0.05, False, 0.0005, "a"),
              Move(START + np.array([0.002, 0.03, 0, 0, 0]), 0.05, True, 0.0, "b")]
    for stretch, fine in ((stretches(START, corner)[0], True),
                          (stretches(START, [Move(START + np.array([3.0, 0, 0, 0, 0]), 0.05, True, 0.0, "a")])[0],
                           False)):
        points = grid(stretch)
        assert points[0] == 0.0 and points[-1] == stretch.length and np.all(np.diff(points) > 0)
        for piece in stretch.pieces:
            inside = np.count_nonzero((points >= piece.start) & (points <= piece.end))
            assert piece.start in points and piece.end in points and inside >= 9
        if fine:
            assert np.max(np.diff(points)) <= GRID_STEP * (1 + 1e-12)
            assert len(stretch.pieces) == 3 and len(points) > 64
        else:
            assert len(points) <= GRID_MAX
            assert np.max(np.diff(points)) <= 1.2 * stretch.length / GRID_MAX * (1 + 1e-12)


def test_a_stretch_the_legs_cannot_move_along_is_refused_near_where_it_stops_or_its_middle(monkeypatch, tmp_path):
    """No timing at all (the legs cannot hold the tool): the refusal names the stretch's middle pose; a path through
    a pose where the first-order limits leave no speed (a bound of 0, as a singular pose would): the first such pose,
    not an endless plan."""
    from pm5dof_trajectory import feed_planner

    program = tmp_path / "p.ngc"
    program.write_text("G0 X10 Y0 Z-620\n")
    with pytest.raises(ConfigError) as refused:
        signal_class("part_program").build(SignalContext("p", START), {"path": str(program), "leg_force": 10.0})
    near = [float(value) for value in re.search(r"near \[([^]]*)\]", str(refused.value)).group(1).split(",")]
    stretch = stretches(START, [Move(np.array([0.01, 0.0, -0.62, 0.0, 0.0]), 1.0, True, 0.0, "m")])[0]
    assert near == np.round(stretch.evaluate([0.5 * stretch.length])[0], 4).tolist()

    speed_limit = feed_planner.speed_limit
    stuck = {}

    def no_speed_inside(stretch, mechanism, limits, s, share, curving):
        bound, which = speed_limit(stretch, mechanism, limits, s, share, curving)
        stuck["at"] = s[len(s) // 3]
        bound[len(s) // 3:len(s) // 2] = 0.0
        return bound, which

    monkeypatch.setattr(feed_planner, "speed_limit", no_speed_inside)
    with pytest.raises(feed_planner.PlanError, match="the legs cannot move it; near") as refused:
        PlannedPath(START, [Move(START + np.array([0.06, 0, 0, 0, 0]), 0.05, True, 0.0, "the move")], MECHANISM,
                    limits())
    near = [float(value) for value in re.search(r"near \[([^]]*)\]", str(refused.value)).group(1).split(",")]
    assert str(refused.value).startswith("the move: no timing within the limits")
    assert near == np.round(START + np.array([stuck["at"] * 0.06 / stretch_length(0.06), 0, 0, 0, 0]), 4).tolist()


def stretch_length(x_length: float) -> float:
    return stretches(START, [Move(START + np.array([x_length, 0, 0, 0, 0]), 0.05, True, 0.0, "m")])[0].length


def test_the_jerk_windows_position_is_the_exact_average_of_a_cubic_timing_over_the_window():
    """Step 2's position: the average of s over [t - tau, t], the tool at 0 before its start and at the end after
    it. Between the samples s is the cubic through their positions and rates, whose integral the corrected
    trapezoid gives exactly: a cubic rest-to-rest timing comes back as its exact moving average."""
    from pm5dof_trajectory.feed_planner import FINE, smooth

    P = np.polynomial.polynomial
    duration, length, window = 100 * FINE, 0.01, 20
    cubic = np.array([0.0, 0.0, 3 * length / duration ** 2, -2 * length / duration ** 3])  # rest to rest
    t = np.arange(101) * FINE
    s, rate, acceleration = (P.polyval(t, P.polyder(cubic, k)) for k in range(3))
    averaged, _, _ = smooth(s, rate, acceleration, window * FINE)
    antiderivative = P.polyint(cubic)

    def integral(upto):  # of s from 0 (the tool at 0 before), the end held after the end
        inside = P.polyval(np.clip(upto, 0.0, duration), antiderivative)
        return np.where(upto > duration, inside + length * (upto - duration), inside)

    times = np.arange(len(averaged)) * FINE
    tau = window * FINE
    np.testing.assert_allclose(averaged, (integral(times) - integral(times - tau)) / tau, rtol=0, atol=1e-14)


@pytest.mark.parametrize("ratios, within", [
    ((1 + 1e-6, 1 - 1e-4, 1 - 1e-4, 1 - 1e-4), True),    # each at its boundary
    ((1 + 1.5e-6, 0.5, 0.5, 0.5), False), ((1.5, 0.5, 0.5, 0.5), False),
    ((1.0, 1 - 0.5e-4, 0.5, 0.5), False), ((1.0, 0.5, 1 - 0.5e-4, 0.5), False), ((1.0, 0.5, 0.5, 1 - 0.5e-4), False),
    ((0.5, 0.5, 0.5, 0.5), True)])
def test_a_timing_is_within_its_limits_up_to_a_millionth_over_the_speeds_and_a_ten_thousandth_under_the_rest(
        ratios, within):
    """The check's criterion: the speeds (held exactly by the time-optimal step) at most 1 + 1e-6 of their limits,
    the accelerations, forces and jerk at most 1 - 1e-4 (the signal interpolates between the samples checked)."""
    from pm5dof_trajectory.feed_planner import Excess

    assert Excess(*ratios, jerk_on_blend=False).within() is within


def quintic_timing(stretch, duration):
    """The stretch from rest to rest in ``duration`` s along s(t) = L (10 u^3 - 15 u^4 + 6 u^5), sampled every FINE."""
    from pm5dof_trajectory.feed_planner import FINE, Margins, StretchTiming

    u = np.arange(int(round(duration / FINE)) + 1) * FINE / duration
    length = stretch.length
    s = length * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5)
    rate = length * (30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4) / duration
    acceleration = length * (60 * u - 180 * u ** 2 + 120 * u ** 3) / duration ** 2
    return StretchTiming(stretch, s, rate, acceleration, Margins())


@pytest.mark.parametrize("binds", ["feed", "angular feed", "leg speed"])
def test_the_check_measures_each_limits_worst_ratio_as_the_reference_computes_it(binds):
    """The check (``excess``) on a quintic rest-to-rest timing against the quantities computed here from the poses
    alone: the speeds (the tool's against the move's feed, the angles' against the angular feed, each leg's from
    the central differences of its length), each coordinate's acceleration (the second central differences of the
    poses: through a blend the path's curvature counts), the jerk (the accelerations' difference quotient) and each
    leg's force (the inverse dynamics at every 1 ms sample); where the worst jerk is, on a blend or a line."""
    from pm5dof_trajectory.feed_planner import CHECK, FINE, excess

    moves = {"feed": [Move(START + np.array([0.03, 0, 0, 0, 0]), 0.05, False, 0.002, "a"),
                      Move(START + np.array([0.03, 0.03, 0, 0, 0]), 0.04, True, 0.0, "b")],
             "angular feed": [Move(START + np.array([0, 0, 0, 0.2, 0]), 0.05, True, 0.0, "a")],
             "leg speed": [Move(START + np.array([0.0, 0.05, 0.01, 0, 0]), 0.05, True, 0.0, "a")]}[binds]
    stretch = stretches(START, moves)[0]
    timing = quintic_timing(stretch, 2.0)
    limit = Limits(0.1, np.array([0.3, 0.4, 0.5, 6.0, 7.0]), np.array([1.5, 2.0, 2.5, 30.0, 35.0]),
                   0.01 if binds == "leg speed" else 10.0, 2000.0)
    found = excess(timing, MECHANISM, limit)

    times = np.arange(len(timing.s)) * FINE
    h = 1e-6

    def pose(at):
        return stretch.evaluate(timing.at(np.clip(at, 0.0, timing.duration))[0], 0)
    q = pose(times)
    inside = slice(1, -1)
    qd = (pose(times + h) - pose(times - h)) / (2 * h)
    qdd = (pose(times + h) - 2 * q + pose(times - h)) / h ** 2
    lengths = np.array([MECHANISM.leg_lengths(pose_) for pose_ in (pose(times[inside] + h))]) - np.array(
        [MECHANISM.leg_lengths(pose_) for pose_ in (pose(times[inside] - h))])
    feeds = stretch.feeds(timing.s)
    speeds = {"feed": np.max(np.linalg.norm(qd[inside, :3], axis=1) / feeds[inside]),
              "angular feed": np.max(np.abs(qd[inside, 3:])) / limit.angular_feed,
              "leg speed": np.max(np.abs(lengths) / (2 * h)) / limit.leg_speed}
    assert found.speed == pytest.approx(max(speeds.values()), rel=1e-4)
    assert max(speeds, key=speeds.get) == binds
    assert found.acceleration == pytest.approx(np.max(np.abs(qdd[inside]) / limit.acceleration), rel=1e-3)
    exact = np.array([stretch.evaluate([s_], 1)[0] * a + stretch.evaluate([s_], 2)[0] * r ** 2
                      for s_, r, a in zip(timing.s, timing.rate, timing.acceleration, strict=True)])
    jerks = np.max(np.abs(np.diff(exact, axis=0)) / FINE / limit.jerk, axis=1)
    assert found.jerk == pytest.approx(np.max(jerks), rel=1e-9)
    worst = int(np.argmax(jerks))
    on_blend = [piece.blend for piece in stretch.pieces
                if piece.start <= timing.s[worst] <= piece.end or piece.start <= timing.s[worst + 1] <= piece.end]
    assert found.jerk_on_blend is any(on_blend)
    coarse = slice(None, None, int(round(CHECK / FINE)))
    rates = np.array([stretch.evaluate([s_], 1)[0] * r for s_, r in zip(timing.s, timing.rate, strict=True)])
    forces = [MECHANISM.inverse_dynamics(q_, qd_, qdd_) for q_, qd_, qdd_ in zip(q[coarse], rates[coarse],
                                                                                  exact[coarse], strict=True)]
    assert found.force == pytest.approx(np.max(np.abs(forces)) / limit.leg_force, rel=1e-9)


@pytest.mark.parametrize("which, name", [(1, "the angular feed"), (2, "leg 1's speed"), (3, "leg 2's speed"),
                                         (4, "leg 3's speed"), (5, "leg 4's speed"), (6, "leg 5's speed"),
                                         (7, "the jerk through the blended corner"),
                                         (0, "the acceleration and jerk (speeding up and slowing down)")])
def test_the_report_names_each_first_order_limit_that_holds_a_move_below_its_feed(which, name):
    """Where the time-optimal speed stays at a first-order limit's bound below the feed, the report names that
    limit, each by its own name (the programmed feed is no reason for a speed below it: speeding up and slowing
    down is)."""
    from pm5dof_trajectory.feed_planner import Margins, binding, grid, speed_limit

    stretch = stretches(START, [Move(START + np.array([0.06, 0.0, -0.04, 0.0, 0.0]), 0.05, True, 0.0, "m")])[0]
    limit = limits(leg_speed=0.02)
    s = grid(stretch)
    bound, _ = speed_limit(stretch, MECHANISM, limit, s, 1.0, Margins().curving)
    rows = binding(stretch, s, np.sqrt(bound), np.full(len(s), which), MECHANISM, limit, Margins())
    assert [(owner, limit_name) for owner, _, _, limit_name in rows] == [("m", name)]


def test_the_margins_of_the_next_attempt_lower_each_exceeded_limits_share_and_leave_the_others():
    """Step 3's rule: a speed over its limit planned to 0.995 of the share that would have met it, an acceleration
    or a force to 0.98 of it; the jerk on a line by a window 5 % longer than its excess, on a blend by a turning
    share 0.9 of it; what is within its bound (``Excess.within``) leaves its margin as it was."""
    from dataclasses import astuple

    from pm5dof_trajectory.feed_planner import Excess, Margins, widened

    margins = Margins(speed=0.9, acceleration=0.8, force=0.7, curving=0.5, window=0.2)
    assert widened(margins, Excess(1 + 1e-6, 1 - 1e-4, 1 - 1e-4, 1 - 1e-4, jerk_on_blend=False)) == margins
    over = widened(margins, Excess(1.02, 1.1, 1.2, 1.3, jerk_on_blend=False))
    assert astuple(over) == pytest.approx((0.9 * 0.995 / 1.02, 0.8 * 0.98 / 1.1, 0.7 * 0.98 / 1.2, 0.5,
                                           0.2 * 1.05 * 1.3), rel=1e-12)
    on_blend = widened(margins, Excess(0.5, 0.5, 0.5, 1.3, jerk_on_blend=True))
    assert astuple(on_blend) == pytest.approx((0.9, 0.8, 0.7, 0.5 * 0.9 / 1.3, 0.2), rel=1e-12)
    for ratios, changed in (((1 + 2e-6, 0.5, 0.5, 0.5), "speed"), ((1.0, 1 - 0.5e-4, 0.5, 0.5), "acceleration"),
                            ((1.0, 0.5, 1 - 0.5e-4, 0.5), "force"), ((1.0, 0.5, 0.5, 1 - 0.5e-4), "window")):
        after = widened(margins, Excess(*ratios, jerk_on_blend=False))
        assert [name for name in ("speed", "acceleration", "force", "curving", "window")
                if getattr(after, name) != getattr(margins, name)] == [changed]


def test_a_stretch_still_over_a_limit_after_every_attempt_is_refused_naming_its_first_move(monkeypatch):
    """A check that never passes (its acceleration twice its limit, each attempt): the plan gives up after its
    attempts, naming the stretch's first move and each limit's worst ratio."""
    from pm5dof_trajectory import feed_planner

    checks = []

    def never_within(timing, mechanism, limits):
        checks.append(timing)
        return feed_planner.Excess(1.0, 2.0, 0.5, 0.25, jerk_on_blend=False)

    monkeypatch.setattr(feed_planner, "excess", never_within)
    moves = [Move(START + np.array([0.03, 0, 0, 0, 0]), 0.05, False, 0.002, "line 3 of p.ngc"),
             Move(START + np.array([0.03, 0.03, 0, 0, 0]), 0.05, True, 0.0, "line 4 of p.ngc")]
    with pytest.raises(feed_planner.PlanError) as refused:
        PlannedPath(START, moves, MECHANISM, limits())
    assert str(refused.value) == (f"line 3 of p.ngc: the planned feed still exceeds a limit after {len(checks)} "
                                  f"attempts (worst: speed x1.000, acceleration x2.000, force x0.500, jerk x0.250 "
                                  f"of its limit)")


def test_the_report_says_over_which_share_of_a_move_a_leg_holds_the_feed_back():
    """A line along x in three moves (one stretch: they go on straight), whose legs speed up along it, with a
    leg-speed limit the feed exceeds over the line's last half: the report lists the last move, over the share of
    it where the feed would ask more of a leg than 0.99 of the limit (computed here from the legs' lengths), bound
    by the leg that is fastest there; the first move only speeds up, the middle one keeps the feed: neither is
    held back by a limit, and one move speeds up or slows down."""
    ends = [0.03, 0.045, 0.1]
    moves = [Move(START + np.array([x, 0.0, 0.0, 0.0, 0.0]), 0.05, x == ends[-1], 0.0005, f"move {i}")
             for i, x in enumerate(ends, start=1)]
    poses = START + np.outer(np.linspace(ends[1], ends[2], 2001), [1.0, 0, 0, 0, 0])
    h = 1e-7
    along = np.array([1.0, 0, 0, 0, 0])
    legs = np.array([np.abs(MECHANISM.leg_lengths(pose + h * along) - MECHANISM.leg_lengths(pose - h * along))
                     / (2 * h) for pose in poses])   # each leg's speed per unit of the tool's, along the last move
    fastest = np.max(legs, axis=1)
    leg_speed = 0.05 * float(np.quantile(fastest, 0.3))
    plan = PlannedPath(START, moves, MECHANISM, limits(leg_speed=leg_speed))
    assert len(plan.timings) == 1
    limited = fastest * 0.99 * 0.05 > leg_speed
    expected = float(np.mean(limited))
    report = plan.report()
    held = [line for line in report if line.startswith("  move ")]
    assert len(held) == 1 and held[0].startswith("  move 3: "), report
    share = int(re.search(r"over (\d+)% of it", held[0]).group(1)) / 100
    assert 0.5 < expected <= share <= expected + 0.05  # and the speed's changes at its ends
    leg = int(np.bincount(np.argmax(legs[limited], axis=1)).argmax()) + 1
    assert held[0].endswith(f"(down to 0.0 mm/s), bound by leg {leg}'s speed")
    assert report[-1].startswith("  1 moves speed up or slow down")


def test_a_turn_in_place_is_not_reported_below_a_feed_it_does_not_have():
    """A move that only turns the tool (alpha): its feed is the tool's speed, which it has none of; the report
    lists nothing held back (the angular feed times it) and no move speeding up below its feed."""
    plan = PlannedPath(START, [Move(START + np.array([0, 0, 0, 0.2, 0]), 0.05, True, 0.0, "turn")], MECHANISM,
                       limits())
    assert len(plan.report()) == 1 and plan.report()[0].startswith("planned feed: cycle time")


def test_a_stop_brakes_from_where_the_tool_is_at_half_the_limits_and_never_past_the_stretchs_end():
    """``brake`` (a job canceled mid-move): on a diagonal line at its feed, the stop starts from the timing's s,
    s_d and s_dd at that time, holds the path, and reaches half the acceleration and half the jerk limit on the
    steepest coordinate (x here), and no more; it ends at rest. Where the plan's own stop is nearer than such a
    stop would be (near its end) there is none, and a timing at rest (its start, its end) needs none."""
    from pm5dof_trajectory.feed_planner import FINE, at_rest, brake

    limit = limits(acceleration=1.0)
    plan = PlannedPath(START, [Move(START + np.array([0.06, 0.03, 0, 0, 0]), 0.05, True, 0.0, "m")], MECHANISM, limit)
    timing = plan.timings[0]
    middle = timing.duration / 2
    assert not at_rest(timing, middle) and at_rest(timing, 0.0) and at_rest(timing, timing.duration)
    assert brake(timing, 0.0, MECHANISM, limit) is None and brake(timing, timing.duration, MECHANISM, limit) is None
    stop = brake(timing, middle, MECHANISM, limit)
    assert (stop.s[0], stop.rate[0], stop.acceleration[0]) == tuple(float(v[0]) for v in timing.at([middle]))
    assert stop.rate[-1] == 0.0 and stop.acceleration[-1] == 0.0 and stop.s[-1] < timing.stretch.length
    q = timing.stretch.evaluate(stop.s, 0)
    qdd = np.gradient(np.gradient(q, FINE, axis=0), FINE, axis=0)
    assert np.max(distance_to_polyline(q[:, :3], np.array([START[:3], START[:3] + [0.06, 0.03, 0]]))) < 1e-12
    x_acceleration = stop.acceleration * timing.stretch.evaluate(stop.s, 1)[:, 0]
    assert np.max(np.abs(x_acceleration)) == pytest.approx(0.5 * 1.0, rel=1e-9)
    assert np.max(np.abs(qdd[2:-2, 0])) == pytest.approx(0.5, rel=1e-2)
    assert np.max(np.abs(np.diff(x_acceleration))) / FINE == pytest.approx(0.5 * 24.0, rel=1e-6)
    assert brake(timing, timing.duration - 0.1, MECHANISM, limit) is None


@pytest.mark.parametrize("v0, a0", [(0.05, 0.0), (0.05, 0.6), (0.05, -0.4), (0.01, 0.8), (0.3, -0.9), (0.3, 0.0),
                                    (0.002, -0.2), (0.4, 1.5)])
def test_an_s_curve_stop_comes_to_rest_from_any_speed_and_acceleration_smoothly_within_its_limits(v0, a0):
    """The stop's S-curve from (s0, v0, a0): its speed and acceleration continuous (each sample's step no more than
    the one above it allows) and its position their integral, its jerk within the given one, its deceleration
    within the given one (or a0's, where that is more), held there when it is fast, never moving backwards, at
    rest at its end."""
    from pm5dof_trajectory.feed_planner import FINE, _s_curve_stop

    deceleration, jerk = 1.0, 12.0
    s, v, a = _s_curve_stop(0.2, v0, a0, deceleration, jerk)
    assert (s[0], v[0], a[0]) == (0.2, v0, a0) and (v[-1], a[-1]) == (0.0, 0.0)
    assert np.all(np.diff(s) >= 0) and np.all(v >= 0)
    assert np.max(np.abs(np.diff(a))) <= jerk * FINE * (1 + 1e-9)
    assert np.max(np.abs(np.diff(v))) <= max(deceleration, abs(a0)) * FINE * (1 + 1e-9) + 1e-12
    np.testing.assert_allclose(np.diff(s), (v[1:] + v[:-1]) / 2 * FINE, rtol=0, atol=jerk * FINE ** 3)
    assert np.min(a) >= -max(deceleration, -a0) * (1 + 1e-9)
    if v0 >= 0.3:  # fast enough that it brakes at the given deceleration, and holds it
        assert np.count_nonzero(np.abs(a + deceleration) < 1e-9) > 100


def test_a_stop_that_half_the_limits_would_carry_over_one_is_tried_again_at_half_of_those():
    """Through a blended corner the path's curvature adds its own acceleration to the braking: a stop at half the
    limits can exceed one there, and is tried again with the jerk and deceleration halved, until it is within
    every limit. Canceled anywhere along the corner's stretch, each stop is within every limit and its jerk along
    the path is the linear jerk limit (the moves run along x, then y) halved once or more; at least one needed a
    second try."""
    from pm5dof_trajectory.feed_planner import FINE, brake, excess

    limit = limits()
    moves = [Move(START + np.array([0.03, 0, 0, 0, 0]), 0.1, False, 0.002, "a"),
             Move(START + np.array([0.03, 0.03, 0, 0, 0]), 0.1, True, 0.0, "b")]
    timing = PlannedPath(START, moves, MECHANISM, limit).timings[0]
    halvings = []
    for at in np.linspace(0.05, timing.duration - 0.05, 40):
        stop = brake(timing, at, MECHANISM, limit)
        if stop is None:
            continue
        assert excess(stop, MECHANISM, limit).within() and stop.rate[-1] == 0.0
        jerk = np.max(np.abs(np.diff(stop.acceleration))) / FINE
        halvings.append(math.log2(limit.jerk[0] / jerk))
    assert len(halvings) > 20
    np.testing.assert_allclose(halvings, np.round(halvings), rtol=0, atol=1e-6)
    assert min(halvings) == pytest.approx(1.0) and max(halvings) == pytest.approx(2.0)
