"""The estimators, the physical consistency, the realisation as Table 1 values and the params file, on samples of
the model itself (exact states and forces), where the truth is known."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml
from scipy.optimize import least_squares

from pm5dof_graph.params import load_values
from pm5dof_ident import estimate
from pm5dof_ident.cli import params_text
from pm5dof_ident.identify import Identification
from pm5dof_plant.friction import limb_friction
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FRICTION, FrictionParameters, mechanism_from_values
from pm5dof_trajectory.signals import load_signal

TRUE_FRICTION = FrictionParameters(45.0, 260.0, 0.01)


@pytest.fixture(scope="module")
def nominal():
    return Mechanism.from_config()


@pytest.fixture(scope="module")
def machine(nominal):
    """A machine that is not Table 1: a heavier tool, its CoM higher, a heavier screw."""
    return Mechanism(dataclasses.replace(nominal.parameters, m3=21.0, e3=0.2, Ixx=0.55, Iyy=0.12, m2=6.3, e2=0.7),
                     nominal.limits)


@pytest.fixture(scope="module")
def identification(nominal):
    return Identification(nominal, 0.01)


@pytest.fixture(scope="module")
def exact(machine, identification):
    """Exact states of the shipped excitation (two periods at 100 Hz) and the machine's forces."""
    signal = load_signal("identification")
    poses, rates, accelerations = signal.evaluate_many(np.arange(0.0, 2 * signal.period, 0.01))
    forces = np.array([np.ravel(machine.inverse_dynamics(q, qd, qdd))
                       + limb_friction(np.ravel(machine.leg_state(q, qd)[1]), TRUE_FRICTION)
                       for q, qd, qdd in zip(poses, rates, accelerations, strict=True)])
    return identification.rows(poses, rates, accelerations), forces.ravel()


@pytest.mark.parametrize("estimator", estimate.ESTIMATORS)
def test_noise_free_samples_give_the_base_parameters_to_round_off(exact, machine, identification, estimator):
    rows, forces = exact
    result = estimate.solve(rows, forces, identification.names, estimator, instruments=rows)
    truth = identification.values_of(machine, TRUE_FRICTION)
    np.testing.assert_allclose(result.values, truth, rtol=1e-9, atol=1e-9)
    assert result.leg_residual_std.max() < 1e-8


def test_the_realised_values_are_the_machines_where_forces_tell_them(exact, machine, identification):
    rows, forces = exact
    result = estimate.solve(rows, forces, identification.names, "ols")
    realised = identification.realise(result.values, result.covariance)
    for name in ("m2", "e2", "m3", "e3", "Ixx", "Iyy", "Izz"):
        assert realised.mechanism[name] == pytest.approx(getattr(machine.parameters, name), rel=1e-8), name
    assert realised.friction["coulomb"] == pytest.approx(45.0, rel=1e-9)
    assert realised.friction["viscous"] == pytest.approx(260.0, rel=1e-9)
    # m1 e1 and Jc1 + m1 e1^2 + Jc2 + m2 e2^2 are what the forces tell: realised with e1 and Jc1 kept
    p = machine.parameters
    assert realised.mechanism["m1"] * p.e1 == pytest.approx(p.m1 * p.e1, rel=1e-8)
    assert realised.mechanism["Jc1"] == p.Jc1 and realised.mechanism["Jc2"] == pytest.approx(p.Jc2, rel=1e-7)


def test_weighted_least_squares_is_more_precise_than_ordinary_where_the_legs_noise_differs(exact, identification):
    rows, forces = exact
    noise = np.tile([0.5, 10.0, 0.5, 10.0, 0.5], len(forces) // 5)
    noisy = forces + noise * np.random.default_rng(3).standard_normal(len(forces))
    ols = estimate.solve(rows, noisy, identification.names, "ols")
    wls = estimate.solve(rows, noisy, identification.names, "wls")
    assert (wls.std < ols.std).all()
    np.testing.assert_allclose(wls.leg_residual_std, [0.5, 10, 0.5, 10, 0.5], rtol=0.15)


def test_an_inconsistent_estimate_is_brought_to_the_nearest_consistent_one(exact, identification, nominal):
    rows, forces = exact
    names = identification.names
    result = estimate.solve(rows, forces, names, "ols")
    # a made-up estimate whose tool inertia is less than its first moment needs (Ixx < 0)
    broken = result.values.copy()
    broken[names.index("XX3")] = 0.5 * broken[names.index("MZ3")] ** 2 / broken[names.index("m3")]
    bent = dataclasses.replace(result, values=broken)
    assert estimate.consistent(result, rows, forces, nominal.parameters.e1) is result  # consistent: unchanged
    fixed = estimate.consistent(bent, rows + 0.0, rows @ broken, nominal.parameters.e1)
    for what, check in estimate.consistency_constraints(names, nominal.parameters.e1):
        assert check(fixed.values) >= -1e-9, what
    assert "XX3 m3 >= MZ3^2" in fixed.constrained
    # the nearest: no other consistent point fits the forces better than it (nor the broken one's neighbours)
    residual = np.linalg.norm(rows @ fixed.values - rows @ broken)
    assert residual < np.linalg.norm(rows @ result.values - rows @ broken) + 1e-9
    # the residuals' deviation per leg is the fixed estimate's own, computed here
    np.testing.assert_allclose(fixed.leg_residual_std, (rows @ broken - rows @ fixed.values).reshape(-1, 5).std(axis=0),
                               rtol=1e-9, atol=1e-12)


def test_the_consistency_constraints_are_the_documented_ones_each_by_hand(identification, nominal):
    """Masses, inertias and friction coefficients not negative (per leg where friction is), each body's inertia at
    least what its first moment needs; each constraint's value at a made-up estimate, computed here."""
    e1 = nominal.parameters.e1
    inertia = ["XX3 m3 >= MZ3^2", "YY3 m3 >= MZ3^2", "J1 + J2 >= m1e1 e1 + m2e2^2 / m2"]
    per_leg = Identification(nominal, 0.01, "per-leg").names
    assert [what for what, _ in estimate.consistency_constraints(per_leg, e1)] == [
        "m2 >= 0", "m3 >= 0", "ZZ3 >= 0", "m1e1 >= 0", *(f"Fc{i} >= 0" for i in range(1, 6)),
        *(f"Fv{i} >= 0" for i in range(1, 6)), *inertia]
    names = identification.names
    constraints = estimate.consistency_constraints(names, e1)
    assert [what for what, _ in constraints] == ["m2 >= 0", "m3 >= 0", "ZZ3 >= 0", "m1e1 >= 0", "Fc >= 0", "Fv >= 0",
                                                 *inertia]
    beta = np.arange(3.0, 3.0 + len(names))
    b = dict(zip(names, beta, strict=True))
    value = {what: check(beta) for what, check in constraints}
    assert value["m2 >= 0"] == b["m2"] and value["Fv >= 0"] == b["Fv"]
    assert value["XX3 m3 >= MZ3^2"] == pytest.approx(b["XX3"] * b["m3"] - b["MZ3"] ** 2, rel=1e-15)
    assert value["YY3 m3 >= MZ3^2"] == pytest.approx(b["YY3"] * b["m3"] - b["MZ3"] ** 2, rel=1e-15)
    assert value["J1 + J2 >= m1e1 e1 + m2e2^2 / m2"] == pytest.approx(
        (b["J1 + J2"] - b["m1e1"] * e1) * b["m2"] - b["m2e2"] ** 2, rel=1e-15)


def test_each_inertia_constraint_is_there_when_exactly_the_names_it_reads_are_and_not_when_one_is_missing(nominal):
    """The constraints are those of the base parameters present: a body's inertia constraint needs its four names
    and no more (a model of the tool alone, or of the legs alone), and goes when any one of them is missing."""
    e1 = nominal.parameters.e1

    def named(names):
        return [what for what, _ in estimate.consistency_constraints(names, e1)]

    tool, legs = ["m3", "MZ3", "XX3", "YY3"], ["J1 + J2", "m1e1", "m2", "m2e2"]
    assert named(tool) == ["m3 >= 0", "XX3 m3 >= MZ3^2", "YY3 m3 >= MZ3^2"]
    assert named(legs) == ["m2 >= 0", "m1e1 >= 0", "J1 + J2 >= m1e1 e1 + m2e2^2 / m2"]
    for missing in range(4):
        assert named(tool[:missing] + tool[missing + 1:]) == ["m3 >= 0"] * (missing != 0)
        assert named(legs[:missing] + legs[missing + 1:]) == [
            f"{name} >= 0" for name in ("m2", "m1e1") if name != legs[missing]]


def _constrained_by_elimination(rows, forces, names, weights, active, start):
    """The weighted least squares with ``active`` (XX3 or YY3) held at MZ3^2 / m3, every other parameter free (m3
    kept positive): the constrained fit solved another way than the estimator's (elimination, then scipy's
    trust-region least squares), for a case where that one constraint is the only one active."""
    free = [name for name in names if name != active]

    def values(x):
        named = dict(zip(free, x, strict=True))
        named[active] = named["MZ3"] ** 2 / named["m3"]
        return np.array([named[name] for name in names])

    x0 = np.array([start[names.index(name)] for name in free])
    lower = np.full(len(free), -np.inf)
    lower[free.index("m3")] = 1e-6
    x0[free.index("m3")] = max(abs(x0[free.index("m3")]), 1e-3)
    fit = least_squares(lambda x: weights * (rows @ values(x) - forces), x0, bounds=(lower, np.inf),
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return values(fit.x)


@pytest.mark.parametrize(("bent", "leg_noise", "active"), [
    ({"XX3": 0.3 * 1.26 ** 2 / 21.0}, [0.1, 0.6, 0.1, 0.6, 0.1], "XX3"),      # the tool's Ixx below what MZ3 needs
    ({"m3": -0.5}, [0.1, 0.6, 0.1, 0.6, 0.1], "YY3"),                        # a negative tool mass: three broken
    ({"XX3": 0.3 * 1.26 ** 2 / 21.0}, [0.0] * 5, "XX3"),                       # an exact fit: every leg weighs 1
], ids=["XX3-below-its-moment", "negative-tool-mass", "exact-fit"])
def test_the_consistent_estimate_is_the_weighted_constrained_least_squares_solved_another_way(
        exact, machine, identification, nominal, bent, leg_noise, active):
    """Forces of a machine whose parameters break the constraints, each leg with its own noise: the consistent
    estimate is the least squares weighted by 1 / each leg's residual deviation (all legs alike where the fit is
    exact) under the constraints, found here by eliminating the one constraint active there; it names that one
    as held, not the ones the estimate broke (a negative tool mass breaks m3 >= 0 and both inertia constraints;
    once the tool's YY3 m3 >= MZ3^2 holds, m3 is positive)."""
    rows, _ = exact
    names, e1 = identification.names, nominal.parameters.e1
    beta = identification.values_of(machine, TRUE_FRICTION)
    for name, value in bent.items():
        beta[names.index(name)] = value
    leg_noise = np.tile(leg_noise, len(rows) // 5)
    forces = rows @ beta + leg_noise * np.random.default_rng(1).standard_normal(len(rows))
    result = estimate.solve(rows, forces, names, "wls")
    if not leg_noise.any():
        result = dataclasses.replace(result, leg_residual_std=np.zeros(5))
    constraints = estimate.consistency_constraints(names, e1)
    broken = [what for what, check in constraints if check(result.values) < 0]
    assert len(broken) == (3 if "m3" in bent else 1)
    fixed = estimate.consistent(result, rows, forces, e1)
    weights = np.tile(1.0 / result.leg_residual_std if leg_noise.any() else np.ones(5), len(rows) // 5)
    expected = _constrained_by_elimination(rows, forces, names, weights, active, result.values)
    held = {what: check(expected) for what, check in constraints}
    assert [what for what, value in held.items() if value <= 1e-9] == [f"{active} m3 >= MZ3^2"]  # the only one
    np.testing.assert_allclose(fixed.values, expected, rtol=1e-6)
    assert fixed.constrained == (f"{active} m3 >= MZ3^2",)
    np.testing.assert_allclose(fixed.leg_residual_std, (forces - rows @ expected).reshape(-1, 5).std(axis=0),
                               rtol=1e-6)


def test_samples_without_motion_are_refused_naming_what_they_cannot_resolve(nominal, identification):
    pose = np.array([0.0, 0.0, -0.65, 0.0, 0.0])
    poses = np.tile(pose, (200, 1))
    rows = identification.rows(poses, np.zeros((200, 5)), np.zeros((200, 5)))
    forces = np.tile(np.ravel(nominal.holding_forces(pose)), 200)
    with pytest.raises(estimate.ExcitationError, match=r"rank \d+ of 11, condition number .*not resolved: .*J1 \+ J2"):
        estimate.solve(rows, forces, identification.names, "ols")


def test_the_params_file_gives_the_controller_the_identified_model_and_no_other_node(exact, identification,
                                                                                       nominal, tmp_path):
    rows, forces = exact
    result = estimate.solve(rows, forces, identification.names, "iv", instruments=rows)
    realised = identification.realise(result.values, result.covariance)
    path = tmp_path / "identified.yaml"
    path.write_text(params_text(realised, result, identification, "scripts/pm5dof-identify RUN --out x.yaml",
                                [("RUN", 2)], None))
    document = yaml.safe_load(path.read_text())
    assert list(document) == ["/**/controller"]
    text = path.read_text()
    assert "# +- " in text and "RUN (2 samples)" in text and "m3       = 21" in text
    from pm5dof_plant.parameters import LIMITS, MECHANISM

    controller = load_values(MECHANISM + LIMITS + FRICTION, [*_defaults(), path], node="controller")
    plant = load_values(MECHANISM + LIMITS + FRICTION, [*_defaults(), path], node="plant")
    parameters, _ = mechanism_from_values(controller)
    assert parameters.m3 == pytest.approx(21.0, rel=1e-9) and controller["friction.coulomb"] == pytest.approx(45.0)
    assert plant["mechanism.m3"] == nominal.parameters.m3 and plant["friction.coulomb"] == 30.0
    # the model the file describes has the base parameters that were fitted
    described = Mechanism(parameters, nominal.limits)
    friction = FrictionParameters(controller["friction.coulomb"], controller["friction.viscous"], 0.01)
    np.testing.assert_allclose(identification.values_of(described, friction), result.values, rtol=1e-12)


def _defaults():
    from pm5dof_graph.params import default_files

    return default_files()


def test_friction_per_leg_recovers_each_legs_coefficients(machine, nominal):
    """Per leg, the 19 base parameters: a machine whose legs rub differently is told apart leg by leg."""
    per_leg = Identification(nominal, 0.01, "per-leg")
    assert len(per_leg.names) == 19 and per_leg.names[-10:] == tuple(f"Fc{i}" for i in range(1, 6)) + tuple(
        f"Fv{i}" for i in range(1, 6))
    signal = load_signal("identification")
    poses, rates, accelerations = signal.evaluate_many(np.arange(0.0, signal.period, 0.01))
    coulomb, viscous = np.array([30.0, 40.0, 50.0, 35.0, 45.0]), np.array([200.0, 180.0, 260.0, 220.0, 240.0])
    forces = []
    for q, qd, qdd in zip(poses, rates, accelerations, strict=True):
        leg_rates = np.ravel(machine.leg_state(q, qd)[1])
        forces.append(np.ravel(machine.inverse_dynamics(q, qd, qdd)) + coulomb * np.tanh(leg_rates / 0.01)
                      + viscous * leg_rates)
    rows = per_leg.rows(poses, rates, accelerations)
    result = estimate.solve(rows, np.ravel(forces), per_leg.names, "wls")
    np.testing.assert_allclose(result.values[-10:-5], coulomb, rtol=1e-8)
    np.testing.assert_allclose(result.values[-5:], viscous, rtol=1e-8)
    realised = per_leg.realise(result.values, result.covariance)
    assert realised.friction["coulomb3"] == pytest.approx(50.0, rel=1e-8)
    text = params_text(realised, result, per_leg, "scripts/pm5dof-identify RUN --friction per-leg", [("RUN", 0)],
                       None)
    controller = load_values(FRICTION, [*_defaults(), _written(text)], node="controller")
    assert controller["friction.coulomb"] == pytest.approx(coulomb.mean(), rel=1e-8)  # the legs' mean
    assert "per leg 30 +- " in text and ", 50 +- " in text


def _written(text: str):
    import tempfile
    from pathlib import Path

    path = Path(tempfile.mkdtemp()) / "per_leg.yaml"
    path.write_text(text)
    return path



def test_the_condition_number_is_numpys_of_the_column_scaled_regressor(exact):
    """The condition number an estimate reports: the 2-norm condition of the regressor with each column scaled
    to unit length, the square root of the ratio of its Gram matrix's extreme eigenvalues (computed another way than
    the module's singular values); a column no sample moves makes it infinite."""
    rows, _ = exact
    scaled = rows / np.linalg.norm(rows, axis=0)
    eigenvalues = np.linalg.eigvalsh(scaled.T @ scaled)
    assert estimate.scaled_condition(rows) == pytest.approx(math.sqrt(eigenvalues[-1] / eigenvalues[0]), rel=1e-9)
    assert estimate.solve(rows, exact[1], [f"p{j}" for j in range(rows.shape[1])], "ols").condition == \
        estimate.scaled_condition(rows)
    silent = rows.copy()
    silent[:, 2] = 0.0
    assert estimate.scaled_condition(silent) == np.inf


def _two_columns(condition: float) -> np.ndarray:
    """Two unit columns whose condition number is ``condition``: cos of their angle (K^2 - 1) / (K^2 + 1)."""
    cosine = (condition ** 2 - 1) / (condition ** 2 + 1)
    rows = np.zeros((10, 2))
    rows[0, 0], rows[0, 1], rows[1, 1] = 1.0, cosine, np.sqrt(1 - cosine ** 2)
    return rows * [1e6, 1e-6]  # scales twelve orders apart: the check scales each column to unit length first


def test_the_excitation_check_takes_a_condition_number_up_to_ten_thousand_and_no_more():
    assert estimate.check_excitation(_two_columns(1e4 * (1 - 1e-6)), ["a", "b"]) == pytest.approx(1e4, rel=1e-5)
    with pytest.raises(estimate.ExcitationError, match=r"rank 2 of 2, condition number 1e\+04 \(at most 1e\+04\)"):
        estimate.check_excitation(_two_columns(1e4 * (1 + 1e-5)), ["a", "b"])


def test_the_parameters_not_resolved_are_those_within_a_thousandth_of_the_others_span_at_any_scale():
    """Column d is 1000 x column a, within 1e-5 of it (relative): both are named; b, of a millionth of the others'
    scale, and c are resolved."""
    rng = np.random.default_rng(3)
    rows = rng.normal(size=(60, 4))
    rows[:, 1] *= 1e-6
    rows[:, 3] = 1000.0 * rows[:, 0] + 1e-5 * 1000.0 * rng.normal(size=60)
    assert estimate.unresolved(rows, ["a", "b", "c", "d"]) == ["a", "d"]
    rows[:, 2] = 0.0
    assert estimate.unresolved(rows, ["a", "b", "c", "d"]) == ["a", "c", "d"]
    rows[:, 2] = np.eye(60)[7]   # a column of length 1 exactly, apart from the others: resolved
    assert estimate.unresolved(rows, ["a", "b", "c", "d"]) == ["a", "d"]


def test_an_estimate_that_breaks_no_constraint_says_none_was_held(exact, identification, nominal):
    rows, forces = exact
    result = estimate.solve(rows, forces, identification.names, "ols")
    assert result.constrained == ()
    assert estimate.consistent(result, rows, forces, nominal.parameters.e1) is result


def test_an_estimate_on_its_bounds_a_frictionless_leg_and_a_tool_inertia_at_its_least_is_taken_as_it_is(
        exact, identification, nominal):
    """No friction at all (Fc = Fv = 0) and a tool inertia exactly what its first moment needs are physical: the
    estimate is taken as it is, with no constraint named as held."""
    rows, forces = exact
    names = identification.names
    result = estimate.solve(rows, forces, names, "ols")
    on_bound = result.values.copy()
    on_bound[names.index("Fc")] = on_bound[names.index("Fv")] = 0.0
    on_bound[names.index("MZ3")] = 2.0
    on_bound[names.index("m3")] = 4.0
    on_bound[names.index("XX3")] = on_bound[names.index("YY3")] = 1.0   # XX3 m3 = YY3 m3 = MZ3^2 exactly
    bounded = dataclasses.replace(result, values=on_bound)
    checks = dict(estimate.consistency_constraints(names, nominal.parameters.e1))
    on_bound_checks = ("Fc >= 0", "Fv >= 0", "XX3 m3 >= MZ3^2", "YY3 m3 >= MZ3^2")
    assert [checks[what](on_bound) for what in on_bound_checks] == [0.0] * 4
    assert estimate.consistent(bounded, rows, forces, nominal.parameters.e1) is bounded


def test_each_legs_weight_is_its_inverse_deviation_with_an_exact_leg_at_a_billion_times_the_noisiest():
    """The weights of wls, iv and the consistent fit: 1 / each leg's residual deviation per stacked row (sample-major,
    leg-minor), scaled to a mean of 1; a leg fitted exactly weighs 1e9 times the noisiest (not infinitely); all
    legs alike where every one is fitted exactly."""
    weights = estimate.leg_weights(np.array([0.5, 1.0, 2.0, 4.0, 0.25]), 3)
    expected = np.array([2.0, 1.0, 0.5, 0.25, 4.0])
    np.testing.assert_allclose(weights, np.tile(expected / expected.mean(), 3), rtol=1e-14)
    exact = estimate.leg_weights(np.array([0.0, 2.0, 2.0, 2.0, 2.0]), 2)
    assert exact[0] / exact[1] == pytest.approx(1e9, rel=1e-12)
    np.testing.assert_array_equal(exact[:5], exact[5:])
    assert exact.mean() == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_array_equal(estimate.leg_weights(np.zeros(5), 4), np.ones(20))


def test_the_relative_rms_force_error_of_each_leg_by_hand():
    """RMS(F - F_predicted) / RMS(F), each leg over its own samples: stacked forces sample-major, leg-minor."""
    measured = np.array([[1.0, 2.0, -3.0, 4.0, 5.0], [3.0, -2.0, 1.0, 0.0, 5.0], [1.0, 2.0, 3.0, 4.0, -5.0]])
    predicted = measured + np.array([[0.5, 0.0, 1.0, 2.0, 0.0], [-0.5, 1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 1.0, 5.0]])
    expected = [math.sqrt((0.25 + 0.25) / 3) / math.sqrt((1 + 9 + 1) / 3), math.sqrt(2 / 3) / math.sqrt(12 / 3),
                math.sqrt(1 / 3) / math.sqrt(19 / 3), math.sqrt(5 / 3) / math.sqrt(32 / 3),
                math.sqrt(25 / 3) / math.sqrt(75 / 3)]
    assert estimate.relative_rms(measured.ravel(), predicted.ravel()) == pytest.approx(expected, rel=1e-12)


def test_the_residual_rms_is_the_part_of_the_forces_no_fit_explains():
    """Forces = Y beta + e with e orthogonal to Y's columns: the least-squares fit leaves e (its RMS, computed here);
    the instrumental-variable fit with instruments Z leaves F - Y (Z^T Y)^-1 Z^T F (solved here), more than e."""
    rng = np.random.default_rng(4)
    rows = rng.normal(size=(50, 3))
    noise = rng.normal(size=50)
    noise -= rows @ np.linalg.solve(rows.T @ rows, rows.T @ noise)  # orthogonal to every column
    forces = rows @ np.array([2.0, -1.0, 0.5]) + noise
    assert estimate.residual_rms(rows, forces) == pytest.approx(math.sqrt(np.mean(noise ** 2)), rel=1e-12)
    instruments = rows + 0.3 * rng.normal(size=rows.shape)
    values = np.linalg.solve(instruments.T @ rows, instruments.T @ forces)
    iv = math.sqrt(np.mean((forces - rows @ values) ** 2))
    assert estimate.residual_rms(rows, forces, instruments) == pytest.approx(iv, rel=1e-10)
    assert iv > math.sqrt(np.mean(noise ** 2)) * 1.001


def test_each_realised_values_deviation_is_its_base_parameters_through_the_realisation(identification, nominal):
    """With independent base parameters (a diagonal covariance), a realised value's standard deviation is what
    first-order propagation gives by hand: m2 and Izz are base parameters themselves, m1 = m1e1 / e1,
    e2 = m2e2 / m2, e3 = MZ3 / (m3 H); the friction coefficients as estimated."""
    truth = identification.values_of(nominal, FrictionParameters(30.0, 200.0, 0.01))
    sigma = 0.01 * np.abs(truth) + 1e-4
    realised = identification.realise(truth, np.diag(sigma ** 2))
    p, at = nominal.parameters, dict(zip(identification.names, range(len(truth)), strict=True))
    std, value = realised.std, dict(zip(identification.names, truth, strict=True))
    assert std["m2"] == pytest.approx(sigma[at["m2"]], rel=1e-6)
    assert std["Izz"] == pytest.approx(sigma[at["ZZ3"]], rel=1e-6)
    assert std["m1"] == pytest.approx(sigma[at["m1e1"]] / p.e1, rel=1e-6)
    assert std["e2"] == pytest.approx(math.hypot(sigma[at["m2e2"]] / value["m2"],
                                                 value["m2e2"] * sigma[at["m2"]] / value["m2"] ** 2), rel=1e-6)
    assert std["e3"] == pytest.approx(math.hypot(sigma[at["MZ3"]] / value["m3"],
                                                 value["MZ3"] * sigma[at["m3"]] / value["m3"] ** 2) / p.H, rel=1e-6)
    assert std["coulomb"] == pytest.approx(sigma[at["Fc"]], rel=1e-6)
    assert std["viscous"] == pytest.approx(sigma[at["Fv"]], rel=1e-6)
    assert realised.mechanism["m2"] == pytest.approx(p.m2, rel=1e-12) and realised.friction["coulomb"] == 30.0


def test_limbs_inertia_below_table_1s_sleeve_alone_is_split_as_table_1_splits_it(identification, nominal):
    """Where J1 + J2 leaves less for Jc1 + Jc2 than Table 1's Jc1, both are scaled down in Table 1's ratio; above
    it, Jc1 is Table 1's and Jc2 takes the rest."""
    p = nominal.parameters
    truth = identification.values_of(nominal, FrictionParameters(30.0, 200.0, 0.01))
    index = identification.names.index("J1 + J2")
    covariance = np.eye(len(truth)) * 1e-12
    for rest in (0.5 * p.Jc1, p.Jc1 + 0.3 * p.Jc2):
        beta = truth.copy()
        beta[index] += rest - (p.Jc1 + p.Jc2)
        realised = identification.realise(beta, covariance).mechanism
        assert realised["Jc1"] + realised["Jc2"] == pytest.approx(rest, rel=1e-9)
        if rest < p.Jc1:
            assert realised["Jc1"] / realised["Jc2"] == pytest.approx(p.Jc1 / p.Jc2, rel=1e-9)
        else:
            assert realised["Jc1"] == p.Jc1
    # at exactly Table 1's Jc1 (no first moments, so the sum is Jc1 + Jc2 to the bit): Jc1 kept, no Jc2
    beta = truth.copy()
    for name, value in (("m1e1", 0.0), ("m2e2", 0.0), ("J1 + J2", p.Jc1)):
        beta[identification.names.index(name)] = value
    realised = identification.realise(beta, covariance).mechanism
    assert realised["Jc1"] == p.Jc1 and realised["Jc2"] == 0.0


def _few_noisy_samples(samples=8, columns=11, seed=5):
    """A made-up regressor of few samples (the degrees of freedom matter) and forces with each leg's own noise."""
    rng = np.random.default_rng(seed)
    rows = rng.normal(size=(5 * samples, columns))
    noise = np.tile([1.0, 5.0, 2.0, 0.5, 3.0], samples) * rng.normal(size=5 * samples)
    return rows, rows @ np.linspace(1.0, 3.0, columns) + noise


@pytest.mark.parametrize("samples, columns", [(8, 11), (3, 14)])
def test_the_least_squares_covariance_is_the_residual_variance_over_the_degrees_of_freedom(samples, columns):
    """OLS: s^2 (A^T A)^-1 with s^2 = |r|^2 / (rows - parameters), down to one degree of freedom."""
    rows, forces = _few_noisy_samples(samples, columns)
    result = estimate.solve(rows, forces, [f"p{j}" for j in range(columns)], "ols")
    residual = forces - rows @ np.linalg.pinv(rows) @ forces
    expected = residual @ residual / (len(forces) - columns) * np.linalg.pinv(rows.T @ rows)
    np.testing.assert_allclose(result.covariance, expected, rtol=1e-9)
    assert result.rows == len(forces)


def test_instrumental_variables_with_the_rows_as_instruments_are_weighted_least_squares():
    """IV with Z = A is WLS: the same values and the same covariance (both weighted by each leg's residual
    deviation, both scaled by the weighted residuals' variance, which with 29 degrees of freedom is not 1)."""
    rows, forces = _few_noisy_samples()
    names = [f"p{j}" for j in range(rows.shape[1])]
    weighted = estimate.solve(rows, forces, names, "wls")
    instrumental = estimate.solve(rows, forces, names, "iv", instruments=rows)
    ordinary = estimate.solve(rows, forces, names, "ols")
    np.testing.assert_allclose(instrumental.values, weighted.values, rtol=1e-9)
    np.testing.assert_allclose(instrumental.covariance, weighted.covariance, rtol=1e-8)
    assert np.abs(weighted.values - ordinary.values).max() > 1e-3  # the weights do weigh
    for instruments in (None, rows[:, 1:]):
        with pytest.raises(ValueError, match="^the iv estimate needs instruments shaped as the rows$"):
            estimate.solve(rows, forces, names, "iv", instruments=instruments)
    weights = np.tile(1.0 / (forces - rows @ ordinary.values).reshape(-1, 5).std(axis=0), len(forces) // 5)
    residual = (forces - rows @ weighted.values) * weights
    variance = residual @ residual / (len(forces) - len(names))
    assert abs(variance - 1.0) > 0.1
    np.testing.assert_allclose(weighted.covariance, variance * np.linalg.inv((rows * weights[:, None]).T
                                                                             @ (rows * weights[:, None])), rtol=1e-8)


def test_a_nodes_model_is_its_own_mechanism_limits_and_friction_in_the_params_files():
    """What the controller controls with and what the plant is, from the same files: a file giving the controller
    a heavier tool, a tighter region and more friction changes the controller's model and not the plant's."""
    from pm5dof_ident.identify import node_model

    files = [*_defaults(), _written("controller:\n  ros__parameters:\n    mechanism:\n      m3: 20.0\n"
                                    "    limits:\n      max_condition: 150.0\n    friction:\n      coulomb: 41.0\n")]
    controller, controller_friction = node_model(files, "controller")
    plant, plant_friction = node_model(files, "plant")
    assert (controller.parameters.m3, controller.limits.max_condition, controller_friction.coulomb) == \
        (20.0, 150.0, 41.0)
    assert (plant.parameters.m3, plant.limits.max_condition, plant_friction.coulomb) == (15.0, 200.0, 30.0)
    assert controller_friction.viscous == plant_friction.viscous == 200.0


def test_a_recorded_runs_samples_are_shifted_by_the_latency_given_or_found(nominal, tmp_path):
    """A second of a recorded plain-loop run (in this process): its samples as read, shifted back by a given number
    of samples, or by the latency ``data.best_delay`` finds (``auto``, the default)."""
    from pm5dof_bag.loop_bag import LoopRecorder
    from pm5dof_ident import data
    from pm5dof_loop.simulation import simulate_scenario

    simulate_scenario("identification", duration=1.0, recorder=LoopRecorder(tmp_path / "bag", {}))
    identification = Identification(nominal, 0.01)
    read = data.read_samples(tmp_path, nominal)
    given = identification.samples(tmp_path, delay=2)
    assert given.delay == 2 and len(given) == len(read) - 2 and np.array_equal(given.poses, read.poses[2:])
    assert identification.samples(tmp_path, delay="0").delay == 0
    found, _ = data.best_delay(read, identification.leg_rows)
    automatic = identification.samples(tmp_path)
    assert automatic.delay == found.delay and np.array_equal(automatic.forces, found.forces)

# last in the file: the mutation driver's runs stop at the first failing test, and this one takes the longest
def test_with_white_noise_the_errors_fall_within_the_stated_standard_deviations(exact, machine, identification):
    rows, forces = exact
    truth = identification.values_of(machine, TRUE_FRICTION)
    rng = np.random.default_rng(7)
    leg_noise = np.tile([2.0, 5.0, 3.0, 1.0, 4.0], len(forces) // 5)  # N, each leg its own
    scores = {estimator: [] for estimator in estimate.ESTIMATORS}
    for _ in range(60):
        noisy = forces + leg_noise * rng.standard_normal(len(forces))
        for estimator in estimate.ESTIMATORS:
            result = estimate.solve(rows, noisy, identification.names, estimator, instruments=rows)
            scores[estimator].append((result.values - truth) / result.std)
    for estimator, values in scores.items():
        z = np.abs(np.array(values))
        # Gaussian: 95.4 % within 2 sigma, 68 % within 1; both, over 60 seeds x 11 parameters, with some slack
        assert (z < 2).mean() > 0.92, estimator
        assert 0.58 < (z < 1).mean() < 0.78, estimator
