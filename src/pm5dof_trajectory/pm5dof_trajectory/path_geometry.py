"""The geometry of a tool path: straight moves between programmed poses, their corners blended within a tolerance,
as a path q(s) with its derivatives in s, for the feed planner (``feed_planner.py``) to time.

A path is cut into **stretches**, each travelled from rest to rest: a programmed point with an exact stop (G61, the
waypoints of a file by default) ends one and starts the next; inside a stretch every corner is blended (G64). A
stretch is C2 in s: each corner is replaced by a quintic (Hermite, zero curvature at both ends) from a point on the
incoming move to one on the outgoing move, as far from the corner as the tolerance allows and at most half of
either move; so the tool's speed, acceleration and direction stay continuous through it.

The parameter s measures the pose change: ds^2 = |dp|^2 + (ANGLE_LENGTH da)^2 (p the position in m, a alpha and
beta in rad), so a turn in place has a length too. The measure spaces the planner's grid, and it sets how far a
blend may turn the angles from the programmed moves: the tolerance / ANGLE_LENGTH (rad).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ANGLE_LENGTH = 0.1  # m per rad: the measure of a turn in the path parameter
_SCALE = np.array([1.0, 1.0, 1.0, ANGLE_LENGTH, ANGLE_LENGTH])
# quintic Hermite basis, coefficients of sigma^0..sigma^5: position, velocity at 0 and 1 (accelerations zero)
_HERMITE = np.array([
    [1, 0, 0, -10, 15, -6],   # p0
    [0, 1, 0, -6, 8, -3],     # v0
    [0, 0, 0, 10, -15, 6],    # p1
    [0, 0, 0, -4, 7, -3],     # v1
], dtype=float)
_REVERSAL = -0.99  # a corner sharper than this (cos of the turn) stops instead of blending
_STRAIGHT = 1 - 1e-12  # a corner flatter than this (cos of the turn) is a straight continuation: no blend needed
_MINIMUM_MOVE = 1e-9  # m (scaled): a move shorter than this is no move


class PathError(ValueError):
    """A path the planner cannot use: the message names the move."""


@dataclass(frozen=True)
class Move:
    """One straight move of a tool path, to ``target`` (x, y, z in m, alpha, beta in rad).

    ``feed`` is the most speed of the tool's position along it (m/s; the angles' turn is held by the angular
    feed alone, so a turn in place goes at that);
    ``stop``: the tool stops at the target (exact stop); otherwise the corner after it is blended within
    ``tolerance`` (m). ``owner``: what an error or a report names it by (its line, its waypoint)."""

    target: np.ndarray
    feed: float
    stop: bool
    tolerance: float
    owner: str


@dataclass(frozen=True)
class Piece:
    """A piece of a stretch on s in [start, end]: a line (``coefficients`` None) or a corner's blend."""

    start: float
    end: float
    origin: np.ndarray        # scaled pose at ``start`` (line)
    direction: np.ndarray     # scaled unit direction (line)
    coefficients: np.ndarray | None  # (6, 5) of sigma^k, sigma = (s - start) / (end - start) (blend)
    feed: float
    owner: str
    blend: bool


class Stretch:
    """A C2 path from rest to rest: q(s), s in [0, length], through its moves' lines and blended corners."""

    def __init__(self, start, moves: list[Move]):
        self.moves = moves
        points = [np.asarray(start, dtype=float) * _SCALE] + [np.asarray(m.target, dtype=float) * _SCALE
                                                                for m in moves]
        steps = [b - a for a, b in zip(points, points[1:], strict=False)]
        lengths = [float(np.linalg.norm(step)) for step in steps]
        for move, length in zip(moves, lengths, strict=True):
            if length < _MINIMUM_MOVE:
                raise PathError(f"{move.owner}: the move goes nowhere (its target is where the tool is)")
        directions = [step / length for step, length in zip(steps, lengths, strict=True)]
        # each inner corner's half-length d: the blend runs from d before the corner to d after it
        half = [0.0] * (len(moves) + 1)
        for i in range(1, len(moves)):
            half[i] = _blend_half_length(directions[i - 1], directions[i], moves[i - 1].tolerance,
                                         lengths[i - 1], lengths[i])
        self.pieces: list[Piece] = []
        s = 0.0
        for i, move in enumerate(moves):
            line = lengths[i] - half[i] - half[i + 1]
            if line > 1e-12:
                self.pieces.append(Piece(s, s + line, points[i] + half[i] * directions[i], directions[i], None,
                                         move.feed, move.owner, False))
                s += line
            if i + 1 < len(moves) and half[i + 1] > 0:
                corner, d = points[i + 1], half[i + 1]
                span = 2.0 * d
                ends = (corner - d * directions[i], span * directions[i], corner + d * directions[i + 1],
                        span * directions[i + 1])
                coefficients = np.einsum("bk,bj->kj", _HERMITE, np.array(ends))
                self.pieces.append(Piece(s, s + span, ends[0], directions[i], coefficients,
                                         min(move.feed, moves[i + 1].feed), moves[i + 1].owner, True))
                s += span
        self.length = s
        self.starts = np.array([piece.start for piece in self.pieces])
        self.start_pose = points[0] / _SCALE
        self.end_pose = points[-1] / _SCALE

    # ------------------------------------------------------------------ evaluation
    def piece_index(self, s) -> np.ndarray:
        return np.clip(np.searchsorted(self.starts, np.asarray(s, dtype=float), side="right") - 1, 0,
                       len(self.pieces) - 1)

    def evaluate(self, s, order: int = 0) -> np.ndarray:
        """d^order q / ds^order at each s (n, 5): m and rad, per unit of s."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        out = np.empty((len(s), 5))
        index = self.piece_index(s)
        for k in np.unique(index):
            piece, at = self.pieces[k], index == k
            local = np.clip(s[at], piece.start, piece.end) - piece.start
            if piece.coefficients is None:
                if order == 0:
                    out[at] = piece.origin + local[:, None] * piece.direction
                elif order == 1:
                    out[at] = piece.direction
                else:
                    out[at] = 0.0
                continue
            span = piece.end - piece.start
            sigma = local / span
            coefficients = piece.coefficients
            for _ in range(order):
                coefficients = coefficients[1:] * np.arange(1, len(coefficients))[:, None]
            powers = sigma[:, None] ** np.arange(len(coefficients))
            out[at] = powers @ coefficients / span ** order
        return out / _SCALE

    def feeds(self, s) -> np.ndarray:
        """The most speed along the path at each s (each piece's move's feed)."""
        return np.array([piece.feed for piece in self.pieces])[self.piece_index(s)]

    def owners(self, s) -> list[str]:
        return [self.pieces[k].owner for k in self.piece_index(s)]


def _blend_half_length(incoming, outgoing, tolerance: float, length_in: float, length_out: float) -> float:
    """How far from a corner its blend starts and ends (scaled): the position's and the angles' deviation from the
    two moves within ``tolerance`` (m, and tolerance / ANGLE_LENGTH rad), at most half of either move; 0: no blend
    (a straight continuation, a zero tolerance or a reversal, where the tool stops)."""
    cosine = float(incoming @ outgoing)
    if tolerance <= 0 or cosine > _STRAIGHT or cosine < _REVERSAL:
        return 0.0
    deviation = unit_blend_deviation(incoming, outgoing)
    limit = min(0.5 * length_in, 0.5 * length_out)
    if deviation <= 0:
        return limit
    return min(tolerance / deviation, limit)


def unit_blend_deviation(incoming, outgoing, samples: int = 201) -> float:
    """The blend's largest distance from the two moves (position in m, or angles in rad times ANGLE_LENGTH: the
    larger) for a half-length of 1: the deviation scales with the half-length. Sampled, then refined about the
    farthest sample: the farthest point is where the nearer of the two lines changes, a kink the samples step over
    (at 201 samples a corner's deviation came out up to 1 % short)."""
    from scipy.optimize import minimize_scalar

    ends = (-incoming, 2.0 * incoming, outgoing, 2.0 * outgoing)
    coefficients = np.einsum("bk,bj->kj", _HERMITE, np.array(ends))
    sigma = np.linspace(0.0, 1.0, samples)
    worst = 0.0
    for part in (slice(0, 3), slice(3, 5)):
        lines = np.array([-incoming[part], np.zeros(len(incoming[part])), outgoing[part]])

        def deviation(at, part=part, lines=lines):
            curve = (np.atleast_1d(at)[:, None] ** np.arange(6)) @ coefficients[:, part]
            return distance_to_polyline(curve, lines)

        values = deviation(sigma)
        best = int(np.argmax(values))
        refined = minimize_scalar(lambda at, deviation=deviation: -deviation(at)[0], method="bounded",
                                  bounds=(sigma[max(best - 1, 0)], sigma[min(best + 1, samples - 1)]),
                                  options={"xatol": 1e-12})
        worst = max(worst, float(values[best]), -float(refined.fun))
    return worst


def distance_to_polyline(points, corners) -> np.ndarray:
    """Each point's distance (n,) to the polyline through ``corners`` (m, d)."""
    points, corners = np.atleast_2d(points), np.atleast_2d(corners)
    best = np.full(len(points), np.inf)
    for a, b in zip(corners, corners[1:], strict=False):
        step = b - a
        span = float(step @ step)
        fraction = np.zeros(len(points)) if span == 0 else np.clip((points - a) @ step / span, 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (a + fraction[:, None] * step), axis=1))
    return best


def stretches(start, moves: list[Move]) -> list[Stretch]:
    """The path of ``moves`` from ``start`` cut into stretches at its exact stops, at reversals and at the corners
    of a zero tolerance (G64 P0): the tool stops at each, as it must where the direction changes with no blend."""
    out, current, position = [], [], np.asarray(start, dtype=float)
    for i, move in enumerate(moves):
        current.append(move)
        following = moves[i + 1] if i + 1 < len(moves) else None
        stop = move.stop or following is None
        if not stop:
            a = (move.target - (current[-2].target if len(current) > 1 else position)) * _SCALE
            b = (following.target - move.target) * _SCALE
            na, nb = np.linalg.norm(a), np.linalg.norm(b)
            if na > 0 and nb > 0:  # (a move that goes nowhere is refused by its stretch)
                cosine = float(a @ b) / (na * nb)
                # a corner the tool cannot pass moving: a reversal, or a turn with no tolerance to blend it within
                stop = cosine < _REVERSAL or (move.tolerance <= 0 and cosine <= _STRAIGHT)
        if stop:
            out.append(Stretch(position, current))
            position, current = np.asarray(move.target, dtype=float), []
    return out
