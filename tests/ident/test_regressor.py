"""The identification's regressor and base parameters against the model the plant integrates."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pm5dof_ident.base import base_parameters, random_states, reduce
from pm5dof_ident.regressor import INERTIAL, PARAMETERS, Regressor, standard_values
from pm5dof_plant.friction import limb_friction
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FrictionParameters

FRICTION = FrictionParameters(coulomb=30.0, viscous=200.0, smoothing_velocity=0.01)


@pytest.fixture(scope="module")
def mechanism():
    return Mechanism.from_config()


def _offset(mechanism, **changes):
    return Mechanism(dataclasses.replace(mechanism.parameters, **changes), mechanism.limits)


def _model_forces(mechanism, friction, poses, rates, accelerations):
    return np.array([np.ravel(mechanism.inverse_dynamics(q, qd, qdd))
                     + limb_friction(np.ravel(mechanism.leg_state(q, qd)[1]), friction)
                     for q, qd, qdd in zip(poses, rates, accelerations, strict=True)])


@pytest.mark.parametrize("changes", [{}, {"e3": 0.4, "m3": 22.0, "Ixx": 0.6}, {"m2": 7.0, "e2": 0.6, "Jc1": 0.3}])
def test_the_regressor_times_the_parameters_is_the_inverse_dynamics_with_friction(mechanism, changes):
    machine = _offset(mechanism, **changes)
    friction = FrictionParameters(45.0, 150.0, 0.02)
    states = random_states(machine, 300, seed=3)
    rows = Regressor(machine, friction.smoothing_velocity).leg_forces(*states)
    expected = _model_forces(machine, friction, *states)
    assert np.abs(rows @ standard_values(machine, friction) - expected).max() < 1e-9 * np.abs(expected).max()


def test_each_legs_friction_acts_on_that_leg_alone(mechanism):
    """The friction columns: Fc_i and Fv_i move leg i's force by tanh(Ldot_i / vs) and Ldot_i, no other leg's."""
    states = random_states(mechanism, 50, seed=4)
    rows = Regressor(mechanism, 0.01).leg_forces(*states)
    rates = np.array([np.ravel(mechanism.leg_state(q, qd)[1]) for q, qd in zip(states[0], states[1], strict=True)])
    for leg in range(5):
        coulomb = rows[:, :, PARAMETERS.index(f"Fc{leg + 1}")]
        viscous = rows[:, :, PARAMETERS.index(f"Fv{leg + 1}")]
        np.testing.assert_allclose(coulomb[:, leg], np.tanh(rates[:, leg] / 0.01), atol=1e-12)
        np.testing.assert_allclose(viscous[:, leg], rates[:, leg], atol=1e-12)
        others = [i for i in range(5) if i != leg]
        assert not coulomb[:, others].any() and not viscous[:, others].any()


def test_the_base_parameters_are_nineteen_with_the_limbs_inertias_as_one_sum(mechanism):
    base = base_parameters(mechanism, 0.01)
    assert len(base.kept) == 19
    assert base.unresolved == ("J2",)
    assert "J1 + J2" in base.names
    assert "(Jc1 + m1 e1^2) + (Jc2 + m2 e2^2)" in base.expressions
    # a base parameter that is one standard parameter is named by it alone, without parentheses
    named = dict(zip(base.names, base.expressions, strict=True))
    assert named["m1e1"] == "m1 e1" and named["MZ3"] == "m3 e3 H" and named["m3"] == "m3"
    assert named["Fc3"] == "friction.coulomb"
    # the rank test's gap: every kept column is far from the span before it, the one folded lies in it
    kept = base.distances[list(base.kept)]
    assert kept.min() > 1e-2 and base.distances[PARAMETERS.index("J2")] < 1e-12


def test_the_base_regressor_gives_the_same_forces_and_changing_a_folded_parameter_changes_none(mechanism):
    base = base_parameters(mechanism, 0.01)
    states = random_states(mechanism, 200, seed=5)
    rows = Regressor(mechanism, 0.01).leg_forces(*states)
    standard = standard_values(mechanism, FRICTION)
    forces = rows @ standard
    np.testing.assert_allclose(base.columns(rows) @ base.of(standard), forces, rtol=0, atol=1e-9)
    # moving inertia from the screw to the sleeve (J1 + J2 kept) moves no force: it is not identifiable
    moved = standard.copy()
    moved[INERTIAL.index("J1")] += 0.3
    moved[INERTIAL.index("J2")] -= 0.3
    np.testing.assert_allclose(rows @ moved, forces, rtol=0, atol=1e-9)
    np.testing.assert_allclose(base.of(moved), base.of(standard), rtol=0, atol=1e-12)
    # a base parameter changed does move them
    heavier = standard.copy()
    heavier[INERTIAL.index("m3")] += 1.0
    assert np.abs(rows @ heavier - forces).max() > 1.0


def test_the_reduction_finds_a_dependent_column_and_its_coefficient():
    """A made-up regressor: column 2 is 2.5 x column 0, column 3 is column 0 - column 1."""
    rng = np.random.default_rng(0)
    rows = np.zeros((100, len(PARAMETERS)))
    rows[:, :2] = rng.normal(size=(100, 2))
    rows[:, 2] = 2.5 * rows[:, 0]
    rows[:, 3] = rows[:, 0] - rows[:, 1]
    rows[:, 4:] = rng.normal(size=(100, len(PARAMETERS) - 4))
    base = reduce(rows)
    assert base.unresolved == (PARAMETERS[2], PARAMETERS[3])
    assert base.combination[0, 2] == 2.5 and base.combination[0, 3] == 1.0 and base.combination[1, 3] == -1.0
    assert base.names[0] == f"{PARAMETERS[0]} + 2.5 {PARAMETERS[2]} + {PARAMETERS[3]}"
    assert base.names[1] == f"{PARAMETERS[1]} - {PARAMETERS[3]}"
    # a column no state moves (here the sixth) is not a base parameter, and folds into none
    rows[:, 5] = 0.0
    silent = reduce(rows)
    assert 5 not in silent.kept and PARAMETERS[5] in silent.unresolved and not silent.combination[:, 5].any()
    assert len(silent.kept) == len(base.kept) - 1


def test_a_region_whose_limits_refuse_every_pose_is_refused_naming_them(mechanism, monkeypatch):
    """After 100 draws a state wanted, every one refused: the message says how many were drawn (counted here)."""
    tight = Mechanism(mechanism.parameters, dataclasses.replace(mechanism.limits, max_condition=1.0))
    drawn = []
    check = Mechanism.check_pose
    monkeypatch.setattr(Mechanism, "check_pose", lambda self, q: (drawn.append(q), check(self, q)))
    with pytest.raises(ValueError, match=r"^only 0 of 2000 random poses .* \(config limits\.\*\)"):
        random_states(tight, 20, seed=0)
    assert len(drawn) == 2000


def test_a_base_parameters_name_says_each_folded_coefficient_with_its_sign():
    """A made-up regressor: J2's column is -2 x m1e1's, m3's 0.25 x m2's. The names say the coefficients and their
    signs; in Table 1's symbols a definition of several symbols is parenthesised, a single symbol is not."""
    rng = np.random.default_rng(1)
    rows = rng.normal(size=(100, len(PARAMETERS)))
    rows[:, PARAMETERS.index("J2")] = -2.0 * rows[:, PARAMETERS.index("m1e1")]
    rows[:, PARAMETERS.index("m3")] = 0.25 * rows[:, PARAMETERS.index("m2")]
    base = reduce(rows)
    named = dict(zip(base.names, base.expressions, strict=True))
    assert named["m1e1 - 2 J2"] == "(m1 e1) - 2 (Jc2 + m2 e2^2)"
    assert named["m2 + 0.25 m3"] == "m2 + 0.25 m3"
    assert named["Fc1"] == "friction.coulomb" and named["J1"] == "Jc1 + m1 e1^2"


def test_the_base_parameters_are_the_same_over_other_random_states(mechanism):
    """The reduction's random states (their seed, their count) choose no base parameter: another seed and half the
    states give the same ones, folded the same way."""
    base = base_parameters(mechanism, 0.01)
    other = base_parameters(mechanism, 0.01, samples=200, seed=1)
    assert other.kept == base.kept and other.names == base.names
    np.testing.assert_allclose(other.combination, base.combination, rtol=0, atol=1e-9)


def test_the_rank_test_is_relative_to_each_columns_scale_and_a_column_no_state_moves_is_none():
    """A parameter whose column is 1e-12 of the others' (another unit) keeps its place: the distance is taken of
    the normalised column; a first column no state moves is no base parameter either."""
    rng = np.random.default_rng(2)
    rows = rng.normal(size=(100, len(PARAMETERS)))
    rows[:, 5] *= 1e-12
    assert reduce(rows).kept == tuple(range(len(PARAMETERS)))
    rows[:, 0] = 0.0
    silent = reduce(rows)
    assert silent.kept == tuple(range(1, len(PARAMETERS))) and silent.unresolved == (PARAMETERS[0],)


def test_the_base_parameters_command_prints_the_rank_test_column_by_column(capsys):
    """``python -m pm5dof_ident.base``: the count, the states and the threshold, then each standard parameter's
    distance from the span before it and its base parameter, or folded."""
    from pm5dof_ident.base import main

    assert main(["--samples", "200"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (f"19 base parameters of {len(PARAMETERS)} standard ones, over 200 random states (seed 0); "
                        "threshold 1e-08")
    assert lines[1].split() == ["column", "distance", "base", "parameter", "(in", "Table", "1's", "symbols)"]
    rows = {line.split()[0]: line for line in lines[2:]}
    assert list(rows) == list(PARAMETERS)
    assert rows["m1e1"].split() == ["m1e1", "1.000e+00", "m1e1", "=", "m1", "e1"]
    assert rows["J1"].endswith("J1 + J2 = (Jc1 + m1 e1^2) + (Jc2 + m2 e2^2)")
    assert rows["J2"].split()[2:] == ["folded"] and float(rows["J2"].split()[1]) < 1e-12
    assert rows["Fv5"].endswith("Fv5 = friction.viscous")
    main(["--samples", "200", "--seed", "3"])
    assert "(seed 3)" in capsys.readouterr().out.splitlines()[0]


def test_the_random_states_spread_as_documented_and_the_identification_uses_the_commands_base(mechanism, capsys):
    """docs/identification.md: rates and accelerations normal about 0 with 0.3 m/s and 3 m/s^2 on x, y, z, 1 rad/s
    and 10 rad/s^2 on alpha and beta; 400 states of seed 0 by default, the base the identification then uses is the
    one ``python -m pm5dof_ident.base`` prints."""
    from pm5dof_ident.base import main
    from pm5dof_ident.identify import Identification

    _, rates, accelerations = random_states(mechanism, 4000, seed=2)
    for values, spread in ((rates, [0.3, 0.3, 0.3, 1.0, 1.0]), (accelerations, [3.0, 3.0, 3.0, 10.0, 10.0])):
        assert np.allclose(values.std(axis=0), spread, rtol=0.05, atol=0)
        assert np.all(np.abs(values.mean(axis=0)) < 4 * np.array(spread) / np.sqrt(4000))
    assert main([]) == 0
    assert capsys.readouterr().out.splitlines()[0].endswith("over 400 random states (seed 0); threshold 1e-08")
    used = Identification(mechanism, 0.01).base
    assert np.array_equal(used.distances, base_parameters(mechanism, 0.01, samples=400, seed=0).distances)
