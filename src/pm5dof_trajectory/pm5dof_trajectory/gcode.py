"""Part programs: the subset of G-code (RS-274) that 5-axis CAM post-processors write for this machine, read into
the moves of a tool path.

The words, each a letter and a number (``G1 X10.5 F1200``, spaces optional, letters in either case):

- ``G0`` a rapid move, ``G1`` a move at the feed ``F`` (units per minute; modal, required before the first
  ``G1``); the motion is modal: a line of axis words alone moves as the last ``G0`` or ``G1`` did;
- ``X Y Z`` the tool's position, ``A B`` its angles alpha and beta in degrees (eq. 1's), each modal;
- ``G90`` absolute (the default), ``G91`` incremental coordinates;
- ``G21`` millimetres (the default), ``G20`` inches;
- ``G61`` exact stop at every programmed point (the default), ``G64`` blending within the tolerance ``P`` (in the
  program's units; none given: the planner's own);
- ``N`` a line number (ignored), ``( ... )`` and ``;`` comments, ``%`` the tape's delimiters;
- ``M2`` or ``M30`` the program's end: nothing but comments and blank lines after it.

Anything else (another G or M code, a tool change, a spindle speed, a word without a number) is refused naming the
file, the line and the word. The part's frame maps to the machine's by a work offset (added to every programmed
pose; none: the part's frame is the base frame). Axes a program has not yet given keep the start pose's values.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

INCH = 0.0254  # m
MILLIMETRE = 0.001
SUPPORTED_G = {0: "motion", 1: "motion", 90: "distance", 91: "distance", 20: "units", 21: "units",
               61: "path", 64: "path"}
SUPPORTED_M = (2, 30)
AXES = "XYZAB"
_WORD = re.compile(r"([A-Za-z])\s*([+-]?(?:\d+\.?\d*|\.\d+))")


class GcodeError(ValueError):
    """A part program that cannot be read: the file, the line and what is wrong."""


@dataclass(frozen=True)
class Move:
    """One programmed move to ``target`` (the machine's pose: x, y, z in m, alpha, beta in rad)."""

    line: int                 # where it is in the file
    rapid: bool               # G0 (the machine's own speed) or G1 (at ``feed``)
    target: np.ndarray
    feed: float | None        # m/s along the path (G1), None for a rapid
    exact_stop: bool          # G61: the tool stops at the target; G64: it may blend past it
    tolerance: float | None   # G64's P (m), None: the planner's own


@dataclass
class Program:
    """A part program's moves, and the line its end is on (None: the file ends without M2 or M30)."""

    path: Path | None
    moves: list[Move] = field(default_factory=list)
    end_line: int | None = None


def _words(text: str, where: str) -> list[tuple[str, float, str]]:
    """The (letter, value, as written) words of a line without its comments; GcodeError for anything else."""
    position, words = 0, []
    for match in _WORD.finditer(text):
        between = text[position:match.start()]
        if between.strip():
            raise GcodeError(f"{where}: {between.strip()!r} is not a word (a letter and a number)")
        words.append((match.group(1).upper(), float(match.group(2)), match.group(0).replace(" ", "")))
        position = match.end()
    if text[position:].strip():
        raise GcodeError(f"{where}: {text[position:].strip()!r} is not a word (a letter and a number)")
    return words


def _strip_comments(text: str, where: str) -> str:
    out, depth = [], 0
    for character in text:
        if character == ";" and depth == 0:
            break
        if character == "(":
            if depth:
                raise GcodeError(f"{where}: a comment inside a comment")
            depth = 1
        elif character == ")":
            if not depth:
                raise GcodeError(f"{where}: ')' without its '('")
            depth = 0
        elif not depth:
            out.append(character)
    if depth:
        raise GcodeError(f"{where}: a comment '(' not closed on its line")
    return "".join(out)


def read_program(text: str, start, path: Path | None = None, work_offset=None) -> Program:
    """The moves of the part program ``text`` from the machine's pose ``start`` (5,), each programmed pose plus
    ``work_offset`` (5,: x, y, z in m, alpha, beta in rad; None: none). GcodeError naming the line and the word."""
    name = str(path) if path is not None else "part program"
    offset = np.zeros(5) if work_offset is None else np.asarray(work_offset, dtype=float)
    if offset.shape != (5,) or not np.all(np.isfinite(offset)):
        raise GcodeError(f"{name}: the work offset must be five finite numbers, got {work_offset!r}")
    current = np.asarray(start, dtype=float) - offset  # in the part's frame
    program = Program(path)
    ended = None  # (line, M code) of the program's end
    motion, absolute, scale, exact, tolerance, feed = None, True, MILLIMETRE, True, None, None
    for number, raw in enumerate(text.splitlines(), 1):
        where = f"{name}, line {number}"
        code = _strip_comments(raw, where).strip()
        if not code or code == "%":
            continue
        if ended is not None:
            raise GcodeError(f"{where}: {code!r} after the program's end (M{ended[1]} at line {ended[0]})")
        words = _words(code, where)
        groups, axes, letters, end = {}, {}, set(), None
        given_p = None
        for letter, value, written in words:
            if letter == "N":
                continue
            if letter == "G":
                if value != int(value) or int(value) not in SUPPORTED_G:
                    raise GcodeError(f"{where}: {written!r} is not supported (the reader takes G0, G1, G20, G21, "
                                     f"G61, G64, G90, G91)")
                group = SUPPORTED_G[int(value)]
                if group in groups:
                    raise GcodeError(f"{where}: {written!r} and G{groups[group]} on one line set the same mode")
                groups[group] = int(value)
            elif letter == "M":
                if value != int(value) or int(value) not in SUPPORTED_M:
                    raise GcodeError(f"{where}: {written!r} is not supported (the reader takes M2 and M30, the "
                                     f"program's end)")
                end = int(value)
            elif letter in AXES or letter in "FP":
                if letter in letters:
                    raise GcodeError(f"{where}: {letter} twice on one line")
                letters.add(letter)
                if not math.isfinite(value):
                    raise GcodeError(f"{where}: {written!r} is not a finite number")
                if letter in AXES:
                    axes[letter] = value
                elif letter == "F":
                    if value <= 0:
                        raise GcodeError(f"{where}: {written!r}: a feed must be > 0")
                    feed = value
                else:
                    given_p = value
            else:
                raise GcodeError(f"{where}: {written!r} is not supported (the reader takes G, M2, M30, N, X, Y, Z, A, "
                                 f"B, F and G64's P)")
        scale = {20: INCH, 21: MILLIMETRE}.get(groups.get("units"), scale)
        absolute = {90: True, 91: False}.get(groups.get("distance"), absolute)
        if "path" in groups:
            exact = groups["path"] == 61
            if not exact:
                if given_p is not None and given_p < 0:
                    raise GcodeError(f"{where}: G64's tolerance P must be >= 0")
                tolerance = None if given_p is None else given_p * scale
        if given_p is not None and groups.get("path") != 64:
            raise GcodeError(f"{where}: P is G64's tolerance, on its line")
        motion = groups.get("motion", motion)
        if axes:
            if motion is None:
                raise GcodeError(f"{where}: a move without G0 or G1 before it")
            if motion == 1 and feed is None:
                raise GcodeError(f"{where}: G1 without a feed (F, units per minute) given on it or before it")
            target = current.copy()
            for letter, value in axes.items():
                index = AXES.index(letter)
                amount = value * scale if index < 3 else math.radians(value)
                target[index] = amount if absolute else target[index] + amount
            program.moves.append(Move(number, motion == 0, target + offset,
                                      None if motion == 0 else feed * scale / 60.0, exact, tolerance))
            current = target
        if end is not None:
            ended = (number, end)
    program.end_line = None if ended is None else ended[0]
    return program


def read_program_file(path, start, work_offset=None) -> Program:
    """``read_program`` of a file (one reader of text: a damaged file is refused in one line)."""
    from pm5dof_graph.text_files import read_text

    path = Path(path)
    return read_program(read_text(path, "a part program (G-code)", GcodeError), start, path, work_offset)
