"""The path geometry (``pm5dof_trajectory.path_geometry``) alone, without the planner: a stretch's q(s) through its
lines and blended corners is C2 in s, each derivative the difference quotient of the one below; s measures the pose
change at 0.1 m per rad; each blend within its tolerance, using it, and at most half of either move; the feeds and
owners along it; where a path is cut into stretches; a point's distance to a polyline, by hand."""
import math

import numpy as np
import pytest

from pm5dof_trajectory.path_geometry import (
    Move,
    PathError,
    Stretch,
    distance_to_polyline,
    stretches,
    unit_blend_deviation,
)

START = np.array([0.0, 0.0, -0.6, 0.0, 0.0])
SCALE = np.array([1.0, 1.0, 1.0, 0.1, 0.1])  # the documented measure: 0.1 m per rad
TARGETS = [START + np.array([0.02, 0.0, 0.0, 0.1, 0.0]), START + np.array([0.02, 0.03, 0.005, 0.1, 0.2]),
           START + np.array([0.0, 0.03, 0.0, 0.0, 0.2])]
FEEDS = (0.05, 0.03, 0.04)


def corners(tolerance=0.0005):
    """Three moves, the first two corners blended within ``tolerance``, the last move's end a stop."""
    return Stretch(START, [Move(target, feed, i == 2, tolerance, f"move {i + 1}")
                           for i, (target, feed) in enumerate(zip(TARGETS, FEEDS, strict=True))])


def test_a_stretch_is_c2_in_s_where_its_pieces_meet_and_at_rest_at_its_ends():
    """At each join of a line and a blend, q, dq/ds and d2q/ds2 from either side agree (d2q/ds2 is zero there:
    a blend starts and ends straight); inside a blend the path curves."""
    stretch = corners()
    assert [piece.blend for piece in stretch.pieces] == [False, True, False, True, False]
    for piece in stretch.pieces[1:]:
        before, after = piece.start - 1e-13, piece.start
        for order, atol in ((0, 1e-12), (1, 1e-9), (2, 1e-6)):
            left, right = stretch.evaluate([before, after], order)
            assert np.allclose(left, right, rtol=0, atol=atol), (piece.start, order, left - right)
        assert np.max(np.abs(stretch.evaluate(after, 2))) < 1e-6
    for piece in stretch.pieces[1::2]:
        assert np.max(np.abs(stretch.evaluate(0.5 * (piece.start + piece.end), 2))) > 1.0
    assert np.array_equal(stretch.evaluate(0.0)[0], START)
    assert np.allclose(stretch.evaluate(stretch.length)[0], TARGETS[-1], rtol=0, atol=1e-15)
    assert np.array_equal(stretch.start_pose, START) and np.allclose(stretch.end_pose, TARGETS[-1], atol=1e-15)


@pytest.mark.parametrize("order", [0, 1, 2])
def test_each_derivative_in_s_is_the_difference_quotient_of_the_one_below(order):
    stretch = corners()
    step = 1e-6
    for piece in stretch.pieces:
        s = np.linspace(piece.start, piece.end, 9)[1:-1]
        quotient = (stretch.evaluate(s + step, order) - stretch.evaluate(s - step, order)) / (2 * step)
        scale = max(1.0, float(np.max(np.abs(quotient))))
        assert np.allclose(stretch.evaluate(s, order + 1), quotient, rtol=0, atol=1e-5 * scale), (piece, order)


def test_s_measures_the_pose_change_at_a_tenth_of_a_metre_per_radian():
    """On a line |dq/ds| is 1 in the measure ds^2 = |dp|^2 + (0.1 da)^2; a stretch is as long as its moves' lengths
    in that measure (a blend spans as much of s as the two lines it replaces)."""
    stretch = corners()
    lengths = [np.linalg.norm((b - a) * SCALE) for a, b in zip([START] + TARGETS, TARGETS, strict=False)]
    assert stretch.length == pytest.approx(sum(lengths), rel=1e-14)
    for piece in stretch.pieces[::2]:
        tangent = stretch.evaluate(0.5 * (piece.start + piece.end), 1)[0]
        assert np.linalg.norm(tangent * SCALE) == pytest.approx(1.0, rel=1e-14)
    turn = Stretch(START, [Move(START + np.array([0, 0, 0, 0.5, 0]), 0.1, True, 0.0, "turn")])
    assert turn.length == pytest.approx(0.05, rel=1e-14)


def test_a_right_angles_blend_deviates_three_sixteenths_of_its_half_length():
    """The blend of a right angle (a quintic through the corner's two lines, straight at both ends): by hand, its
    middle is at (-3/16, 3/16) of a half-length from the corner, its farthest point from the two lines."""
    x, y = np.eye(5)[0], np.eye(5)[1]
    assert unit_blend_deviation(x, y) == pytest.approx(3 / 16, rel=1e-9)
    # the angles' deviation counts at 0.1 m per rad
    a, b = np.eye(5)[3], np.eye(5)[4]
    assert unit_blend_deviation(a, b) == pytest.approx(3 / 16, rel=1e-9)
    assert unit_blend_deviation(x, (x + y) / math.sqrt(2)) < 3 / 16


@pytest.mark.parametrize("tolerance", [0.0002, 0.0005])
def test_each_blend_stays_within_its_tolerance_uses_it_and_takes_at_most_half_a_move(tolerance):
    """Sampled densely, the blended stretch's position is within the tolerance of the programmed moves and its angles
    within the tolerance / 0.1 m per rad, and one of the two reaches it; a tolerance too wide for the moves blends
    over half the shorter move, no more."""
    stretch = corners(tolerance)
    s = np.linspace(0.0, stretch.length, 200001)
    q = stretch.evaluate(s)
    programmed = np.array([START] + TARGETS)
    position = np.max(distance_to_polyline(q[:, :3], programmed[:, :3]))
    angles = np.max(distance_to_polyline(q[:, 3:], programmed[:, 3:])) * 0.1
    assert max(position, angles) <= tolerance * (1 + 1e-9) and max(position, angles) > tolerance * 0.999
    wide = corners(0.01)
    lengths = [np.linalg.norm((b - a) * SCALE) for a, b in zip([START] + TARGETS, TARGETS, strict=False)]
    spans = [piece.end - piece.start for piece in wide.pieces if piece.blend]
    assert spans == pytest.approx([min(lengths[0], lengths[1]), min(lengths[1], lengths[2])], rel=1e-12)


def test_the_feed_and_the_owner_along_a_stretch_are_its_moves_and_a_blend_goes_at_the_slower():
    stretch = corners()
    middles = [0.5 * (piece.start + piece.end) for piece in stretch.pieces]
    assert stretch.feeds(middles).tolist() == [0.05, 0.03, 0.03, 0.03, 0.04]
    assert stretch.owners(middles) == ["move 1", "move 2", "move 2", "move 3", "move 3"]
    assert stretch.piece_index([-1.0, 0.0, stretch.length, stretch.length + 1]).tolist() == [0, 0, 4, 4]
    assert np.array_equal(stretch.evaluate(-1.0), stretch.evaluate(0.0))
    assert np.array_equal(stretch.evaluate(stretch.length + 1), stretch.evaluate(stretch.length))


def test_a_path_is_cut_at_its_stops_its_reversals_and_its_corners_of_no_tolerance():
    """Every stop ends a stretch, as does the last move; a corner blended within a tolerance does not, nor a
    straight continuation of no tolerance; a reversal (a turn sharper than cos -0.99) and a turn of no tolerance do."""
    x, y = np.array([0.01, 0, 0, 0, 0]), np.array([0, 0.01, 0, 0, 0])

    def cut(*moves):
        return [len(stretch.moves) for stretch in stretches(START, [Move(START + target, 0.05, stop, tolerance, "m")
                                                                    for target, stop, tolerance in moves])]

    assert cut((x, False, 0.001), (x + y, False, 0.001)) == [2]
    assert cut((x, True, 0.001), (x + y, False, 0.001)) == [1, 1]
    assert cut((x, False, 0.0), (x + y, False, 0.0)) == [1, 1]
    assert cut((x, False, 0.0), (2 * x, False, 0.0)) == [2]
    assert cut((x, False, 0.001), (0.5 * x, False, 0.001)) == [1, 1]  # straight back: a reversal
    sharp = np.array([-0.01, 0.001, 0, 0, 0])  # cos -0.995: a reversal
    blunt = np.array([-0.01, 0.002, 0, 0, 0])  # cos -0.981: blended
    assert cut((x, False, 0.001), (x + sharp, False, 0.001)) == [1, 1]
    assert cut((x, False, 0.001), (x + blunt, False, 0.001)) == [2]
    assert cut((x, False, 0.001), (x + y, False, 0.001), (x + 2 * y, True, 0.0), (2 * x + 2 * y, False, 0.0)) \
        == [3, 1]
    # each corner's turn is of the move into it, not of the stretch so far: y then back along -y is a reversal
    assert cut((x, False, 0.001), (x + y, False, 0.001), (x, False, 0.001)) == [2, 1]
    # and in the path's measure (0.1 m per rad): 10 mm along x and back with 1 mrad of alpha each way is a reversal
    tilt = np.array([0.0, 0.0, 0.0, 0.001, 0.0])
    assert cut((x + tilt, False, 0.001), (2 * tilt, False, 0.001)) == [1, 1]


def test_a_move_that_goes_nowhere_is_refused_naming_it():
    with pytest.raises(PathError, match="^line 4 of p.ngc: the move goes nowhere"):
        Stretch(START, [Move(START + np.array([0.01, 0, 0, 0, 0]), 0.05, False, 0.001, "line 3 of p.ngc"),
                        Move(START + np.array([0.01, 0, 0, 0, 0]), 0.05, True, 0.0, "line 4 of p.ngc")])
    with pytest.raises(PathError, match="the move goes nowhere"):
        Stretch(START, [Move(START + np.array([5e-10, 0, 0, 0, 0]), 0.05, True, 0.0, "m")])
    assert Stretch(START, [Move(START + np.array([1.5e-9, 0, 0, 0, 0]), 0.05, True, 0.0, "m")]).length == \
        pytest.approx(1.5e-9, rel=1e-6)


def test_a_points_distance_to_a_polyline_by_hand():
    corners_ = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    points = np.array([[0.5, 0.5], [-1.0, 0.0], [2.0, 2.0], [0.5, -0.25], [1.5, 0.5], [1.0, 0.0]])
    expected = [0.5, 1.0, math.sqrt(2), 0.25, 0.5, 0.0]
    assert distance_to_polyline(points, corners_) == pytest.approx(expected, rel=0, abs=1e-15)
    # a segment of no length is its point
    assert distance_to_polyline([[3.0, 4.0]], [[0.0, 0.0], [0.0, 0.0]]) == pytest.approx([5.0], rel=1e-15)


def test_each_corner_is_blended_within_the_tolerance_of_the_move_into_it():
    """A tolerance that changes along the path (G64 P0.2, then P0.5): the first corner within 0.2 mm, the second
    within 0.5 mm, each using it."""
    moves = [Move(target, feed, i == 2, tolerance, f"move {i + 1}")
             for i, (target, feed, tolerance) in enumerate(zip(TARGETS, FEEDS, (0.0002, 0.0005, 0.0), strict=True))]
    stretch = Stretch(START, moves)
    programmed = np.array([START] + TARGETS)
    for piece, tolerance in zip([piece for piece in stretch.pieces if piece.blend], (0.0002, 0.0005), strict=True):
        q = stretch.evaluate(np.linspace(piece.start, piece.end, 20001))
        deviation = max(np.max(distance_to_polyline(q[:, :3], programmed[:, :3])),
                        0.1 * np.max(distance_to_polyline(q[:, 3:], programmed[:, 3:])))
        assert tolerance * 0.999 < deviation <= tolerance * (1 + 1e-9)


def test_a_straight_continuation_needs_no_blend_whatever_its_tolerance():
    """Three waypoints on one line, blended within 1 mm: the stretch is its two lines, no blend between them, and
    q(s) is the line itself, from a start whose angles are not zero."""
    start = START + np.array([0.0, 0.0, 0.0, 0.1, -0.05])
    step = np.array([0.01, 0.005, 0.0, 0.02, 0.01])
    stretch = Stretch(start, [Move(start + step, 0.05, False, 0.001, "a"),
                              Move(start + 3 * step, 0.05, True, 0.0, "b")])
    assert [piece.blend for piece in stretch.pieces] == [False, False]
    assert np.allclose(stretch.start_pose, start, rtol=0, atol=1e-15)
    assert np.allclose(stretch.end_pose, start + 3 * step, rtol=0, atol=1e-15)
    s = np.linspace(0.0, stretch.length, 101)
    along = s[:, None] / np.linalg.norm(step * SCALE) * step
    assert np.allclose(stretch.evaluate(s), start + along, rtol=0, atol=1e-15)
