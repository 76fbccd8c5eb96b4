"""The part-program reader (``pm5dof_trajectory.gcode``): every supported word, the modal state across lines, the
units and the work offset, and each refusal naming its line and word."""
import math
from pathlib import Path

import numpy as np
import pytest

from pm5dof_trajectory.gcode import GcodeError, read_program, read_program_file

START = np.array([0.0, 0.1, -0.55, 0.0, 0.0])


def targets(program):
    return np.array([move.target for move in program.moves])


def test_every_supported_word_and_the_modal_state_across_lines():
    text = """%
(a pocket, then a tilted pass)
N10 G90 G21 G61
N20 G0 X10 Y20 Z-600 ; a rapid to above the part
N30 G1 Z-610 F600
N40 X20
N50 G91 Y-5 A10
N60 G64 P0.5 X1 B-5
N70 G20 X1
N80 M30
%
"""
    program = read_program(text, START)
    assert [m.line for m in program.moves] == [4, 5, 6, 7, 8, 9] and program.end_line == 10
    expected = np.array([
        [0.010, 0.020, -0.600, 0.0, 0.0],                       # G0 absolute, mm; alpha, beta kept
        [0.010, 0.020, -0.610, 0.0, 0.0],                       # G1 Z alone: the rest modal
        [0.020, 0.020, -0.610, 0.0, 0.0],                       # motion and feed modal
        [0.020, 0.015, -0.610, math.radians(10), 0.0],          # G91: increments, degrees
        [0.021, 0.015, -0.610, math.radians(10), math.radians(-5)],
        [0.021 + 0.0254, 0.015, -0.610, math.radians(10), math.radians(-5)],  # G20: inches
    ])
    assert np.allclose(targets(program), expected, atol=1e-15)
    rapid, *fed = program.moves
    assert rapid.rapid and rapid.feed is None
    assert all(not m.rapid and m.feed == pytest.approx(0.6 / 60) for m in fed[:4])  # 600 mm/min = 0.01 m/s
    assert fed[4].feed == pytest.approx(600 * 0.0254 / 60)  # F is in the program's units per minute
    assert [m.exact_stop for m in program.moves] == [True, True, True, True, False, False]
    assert program.moves[4].tolerance == pytest.approx(0.0005) and program.moves[5].tolerance == pytest.approx(0.0005)


def test_axes_not_yet_given_keep_the_start_pose_and_the_work_offset_maps_the_part_to_the_machine():
    offset = np.array([0.01, -0.02, -0.6, math.radians(5), 0.0])
    program = read_program("G0 X5\nG1 Z-3 F100\nG91 G1 A2\n", START, work_offset=offset)
    start_in_part = START - offset
    assert np.allclose(program.moves[0].target, [0.005 + 0.01, START[1], START[2], START[3], START[4]])
    assert np.allclose(program.moves[1].target[2], -0.003 - 0.6)
    assert np.allclose(program.moves[2].target[3], start_in_part[3] + math.radians(2) + offset[3])
    assert program.end_line is None  # no M2 or M30: the file's end is the program's


def test_letters_in_either_case_and_words_without_spaces():
    assert np.allclose(read_program("g1x10y-2.5z-600f1200\n", START).moves[0].target[:3], [0.01, -0.0025, -0.6])
    assert read_program("G1 X.5 F60", START).moves[0].target[0] == pytest.approx(0.0005)


@pytest.mark.parametrize("text, message", [
    ("G2 X1 Y1 I1", "line 1: 'G2' is not supported (the reader takes G0, G1, G20, G21, G61, G64, G90, G91)"),
    ("G0 X1\nM3 S1000", "line 2: 'M3' is not supported (the reader takes M2 and M30"),
    ("T1 M6", "line 1: 'T1' is not supported"),
    ("G0 X1\nG1 X2", "line 2: G1 without a feed (F, units per minute) given on it or before it"),
    ("X1", "line 1: a move without G0 or G1 before it"),
    ("G0 G1 X1", "line 1: 'G1' and G0 on one line set the same mode"),
    ("G1 X1 X2 F10", "line 1: X twice on one line"),
    ("G1 X1 F0", "line 1: 'F0': a feed must be > 0"),
    ("G1 X1 F10 P0.1", "line 1: P is G64's tolerance, on its line"),
    ("G64 P-1", "line 1: G64's tolerance P must be >= 0"),
    ("G0 X1 (unclosed", "line 1: a comment '(' not closed on its line"),
    ("G0 X1 )", "line 1: ')' without its '('"),
    ("G0 X", "line 1: 'X' is not a word (a letter and a number)"),
    ("G0 X1\nG0 X3\nM2\nG0 X2", "line 4: 'G0 X2' after the program's end (M2 at line 3)"),
    ("#G0 X1", "line 1: '#' is not a word (a letter and a number)"),  # before the first word too
    ("G1.5 X1", "line 1: 'G1.5' is not supported"),
])
def test_anything_else_is_refused_naming_the_line_and_the_word(text, message):
    with pytest.raises(GcodeError) as error:
        read_program(text, START)
    assert message in str(error.value)


def test_a_damaged_or_missing_file_is_refused_in_one_line(tmp_path):
    binary = tmp_path / "part.ngc"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(GcodeError, match=r"part.ngc: binary data \(a NUL byte at byte 0\), not a part program"):
        read_program_file(binary, START)
    with pytest.raises(GcodeError, match="no such file"):
        read_program_file(tmp_path / "none.ngc", START)
    good = tmp_path / "good.ngc"
    good.write_text("G0 X1 Y2\nM30\n")
    assert len(read_program_file(good, START).moves) == 1
    with pytest.raises(GcodeError, match="the work offset must be five finite numbers"):
        read_program("G0 X1", START, work_offset=[0.0, 0.0])


def test_each_mode_alone_and_back_exact_stop_by_default_and_each_boundary():
    """Each modal setting alone and switched back (G20 then G21, G91 then G90), exact stop when the program says
    nothing, the boundaries of a feed (any F > 0, however small) and of G64's P (0 is a tolerance)."""
    program = read_program("G0 X0 Y0 Z-600\nG1 X1 F600\nG20 X1\nG21 X2\nG91 X1\nG90 X5\n", START)
    assert [m.exact_stop for m in program.moves] == [True] * 6 and program.moves[0].tolerance is None
    assert np.allclose(targets(program)[:, 0], [0.0, 0.001, 0.0254, 0.002, 0.003, 0.005], rtol=0, atol=1e-15)
    slow = read_program("G1 X1 F0.5", START).moves[0]
    assert slow.feed == pytest.approx(0.5 * 0.001 / 60.0, rel=1e-15)
    blended = read_program("G64 P0\nG1 X1 F60\nG64\nG1 X2\nG61\nG1 X3", START).moves
    assert [(m.exact_stop, m.tolerance) for m in blended] == [(False, 0.0), (False, None), (True, None)]


def test_a_refusal_names_the_file_it_read_or_says_part_program():
    with pytest.raises(GcodeError, match=r"^/parts/bracket.ngc, line 1: 'G2' is not supported"):
        read_program("G2 X1", START, path=Path("/parts/bracket.ngc"))
    with pytest.raises(GcodeError, match=r"^part program, line 1: 'G2' is not supported"):
        read_program("G2 X1", START)
