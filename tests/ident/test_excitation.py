"""The excitation trajectory: the Fourier series signal and its design."""
from __future__ import annotations

import numpy as np
import pytest

from pm5dof_ident.excitation import ExcitationProblem, Margins, _coefficients, make_signal
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FrictionParameters, load_plant
from pm5dof_plant.scenario import load_scenario
from pm5dof_trajectory import check_trajectory
from pm5dof_trajectory.signals import load_signal

FRICTION = FrictionParameters(30.0, 200.0, 0.01)


@pytest.fixture(scope="module")
def mechanism():
    return Mechanism.from_config()


def _random_series(seed=0, harmonics=4, scale=0.02):
    rng = np.random.default_rng(seed)
    sine, cosine = _coefficients(rng.normal(0, scale, 2 * 5 * (harmonics - 1)), harmonics)
    return make_signal(3.0, [0.0, 0.0, -0.65, 0.0, 0.0], sine, cosine)


def test_a_series_starts_at_rest_and_each_period_ends_where_it_began():
    signal = _random_series()
    q0, qd0, qdd0 = signal.evaluate(0.0)
    assert np.abs(qd0).max() < 1e-12 and np.abs(qdd0).max() < 1e-12
    for periods in (1, 2, 5):
        q, qd, qdd = signal.evaluate(periods * signal.period)
        np.testing.assert_allclose(q, q0, atol=1e-12)
        assert np.abs(qd).max() < 1e-12 and np.abs(qdd).max() < 1e-12
    np.testing.assert_array_equal(signal.start(), q0)
    # mid-period it moves
    assert np.abs(signal.evaluate(0.37 * signal.period)[1]).max() > 1e-3


def test_the_series_derivatives_are_those_of_its_pose():
    signal = _random_series(seed=1)
    times = np.linspace(0.1, 2.9, 57)
    h = 1e-5
    q, qd, qdd = signal.evaluate_many(times)
    ahead, behind = signal.evaluate_many(times + h), signal.evaluate_many(times - h)
    np.testing.assert_allclose((ahead[0] - behind[0]) / (2 * h), qd, atol=1e-8)
    np.testing.assert_allclose((ahead[1] - behind[1]) / (2 * h), qdd, atol=1e-6)
    # evaluate and evaluate_many agree
    for k in (0, 13, 56):
        for single, many in zip(signal.evaluate(times[k]), (q, qd, qdd), strict=True):
            np.testing.assert_allclose(single, many[k], rtol=0, atol=1e-15)


def test_each_harmonic_of_each_coordinate_acts_on_that_coordinate_alone():
    harmonics = 3
    for coordinate in range(5):
        for order in (2, 3):
            sine, cosine = np.zeros((5, harmonics)), np.zeros((5, harmonics))
            sine[coordinate, [0, order - 1]] = [-0.01, 0.01]  # at rest: the first harmonic balances it
            signal = make_signal(2.0, np.zeros(5), sine, cosine)
            q, qd, _ = signal.evaluate_many(np.linspace(0, 2, 41))
            others = [i for i in range(5) if i != coordinate]
            assert not q[:, others].any() and not qd[:, others].any()
            # the velocity is 0.01 (cos(w l t) - cos(w t)): at t = period / 2, 0.01 ((-1)^l + 1)
            np.testing.assert_allclose(signal.evaluate(1.0)[1][coordinate], 0.01 * ((-1) ** order + 1), atol=1e-12)


def test_a_series_that_does_not_start_at_rest_is_refused_saying_so():
    sine, cosine = np.zeros((5, 2)), np.zeros((5, 2))
    sine[2, 1] = 0.05
    with pytest.raises(ValueError, match="must start at rest.*qd = \\[0.0, 0.0, 0.05"):
        make_signal(2.0, np.zeros(5), sine, cosine)
    sine[2, 0] = -0.05
    cosine[4, 1] = 0.01
    with pytest.raises(ValueError, match="must start at rest"):
        make_signal(2.0, np.zeros(5), sine, cosine)
    with pytest.raises(ValueError, match="5 x the number of harmonics"):
        make_signal(2.0, np.zeros(5), np.zeros(7), np.zeros(7))


def test_at_rest_is_within_a_billionth_and_the_refusal_gives_the_rates_to_nine_places():
    """qd(0) and qdd(0) up to 1e-9 (m/s, rad/s; and m/s^2) are at rest, past it not; the refusal quotes them to nine
    decimal places. With a period of 2 pi, w = 1: qdd(0) is sum_l l b_l itself."""
    period = 2 * np.pi
    for index in (0, 1):  # sine, cosine
        for value, refused in ((1e-9, False), (1.5e-9, True)):
            arrays = [np.zeros((5, 2)), np.zeros((5, 2))]
            arrays[index][1, 0] = value
            if refused:
                with pytest.raises(ValueError, match="must start at rest"):
                    make_signal(period, np.zeros(5), *arrays)
            else:
                make_signal(period, np.zeros(5), *arrays)
    sine = np.zeros((5, 2))
    sine[0, 0] = 1.23456789012e-3
    with pytest.raises(ValueError) as error:
        make_signal(period, np.zeros(5), sine, np.zeros((5, 2)))
    assert "at t = 0 qd = [0.001234568, 0.0, 0.0, 0.0, 0.0] and qdd = [0.0, 0.0, 0.0, 0.0, 0.0]" in str(error.value)
    cosine = np.zeros((5, 2))
    cosine[1, 0] = 1.23456789012e-3
    with pytest.raises(ValueError) as error:
        make_signal(period, np.zeros(5), np.zeros((5, 2)), cosine)
    assert "and qdd = [0.0, 0.001234568, 0.0, 0.0, 0.0]; " in str(error.value)


@pytest.mark.parametrize("sine, cosine", [(np.zeros(0), np.zeros(0)), (np.zeros(5), np.zeros(10)),
                                          (np.zeros(10), np.zeros(5))])
def test_an_empty_or_mismatched_series_is_refused(sine, cosine):
    with pytest.raises(ValueError, match=f"sine and cosine must have the same length, 5 x the number of harmonics "
                                         f"\\(x's first\\), got {len(sine)} and {len(cosine)}"):
        make_signal(2.0, np.zeros(5), sine, cosine)


def test_the_fourier_kind_says_what_it_is_refuses_a_period_of_zero_and_says_how_to_slow_it(mechanism):
    from pm5dof_graph import plugins
    from pm5dof_graph.params import ConfigError
    from pm5dof_plant.model import WorkspaceError
    from pm5dof_trajectory.fourier import FourierSignal

    assert plugins.summary(FourierSignal) == ("a finite Fourier series per coordinate, at rest at t = 0 "
                                              "(identification's excitation)")
    values = {"offset": [0.0, 0.0, -0.65, 0.0, 0.0], "sine": [0.0] * 5, "cosine": [0.0] * 5}
    with pytest.raises(ConfigError, match="period: must be > 0, got 0.0"):
        plugins.own_values(FourierSignal, {**values, "period": 0.0}, "signal")
    with pytest.raises(WorkspaceError) as error:
        check_trajectory(_random_series(), mechanism, 3.0, 0.001, force_limit=10.0)
    assert str(error.value).endswith("; lower the coefficients or lengthen the period")


def test_the_design_lowers_the_condition_number_and_keeps_every_limit(mechanism):
    problem = ExcitationProblem(mechanism, FRICTION, 20000.0, period=3.0, harmonics=3, margins=Margins())
    design = problem.design(starts=1, iterations=8, seed=2)
    assert design.condition < 0.8 * design.start_condition
    # every limit, on a grid ten times finer than the design's own
    times = np.linspace(0, design.signal.period, 10 * len(problem.times))
    poses, rates, accelerations = design.signal.evaluate_many(times)
    slack, peaks = problem.constraints((poses, rates, accelerations))
    assert slack.min() > -1e-3
    lower, upper = np.asarray(mechanism.limits.lower), np.asarray(mechanism.limits.upper)
    assert (poses >= lower).all() and (poses <= upper).all()
    assert peaks["force"] <= 0.5 * 20000.0 and peaks["leg_speed"] <= 1.0 + 1e-3


def test_the_shipped_identification_scenario_plays_the_shipped_series_from_its_start_and_passes_the_preflight(
        mechanism):
    scenario = load_scenario("identification")
    signal = load_signal("identification")
    assert scenario.signal == "identification" and signal.kind == "fourier"
    np.testing.assert_allclose(scenario.initial_pose, signal.start(), atol=1e-12)
    assert scenario.duration >= 5 * signal.period and scenario.friction
    _, _, integrator = load_plant()
    check_trajectory(signal, mechanism, scenario.duration, integrator.sample_period, integrator.force_limit)
    # better conditioned than the paper's control signal over the same instants
    problem = ExcitationProblem(mechanism, FRICTION, integrator.force_limit, signal.period, signal.harmonics)
    times = np.arange(0, signal.period, 0.01)
    shipped = problem.condition(signal.evaluate_many(times))
    paper = problem.condition(load_signal("control").evaluate_many(times))
    assert shipped < 0.7 * paper


def test_a_run_of_the_scenario_lasts_its_duration_unless_the_run_says_otherwise():
    from pm5dof_bringup.launch import parse_args
    from pm5dof_plant.scenario import scenario_duration

    assert scenario_duration("identification") == 40.0 and scenario_duration("case2") == 0.0
    assert parse_args(["--scenario", "identification"]).duration == 40.0
    assert parse_args(["--scenario", "identification", "--duration", "3"]).duration == 3.0
    assert parse_args([]).duration == 10.0 and parse_args(["--scenario", "case1"]).duration == 10.0
    # an unknown scenario is the pre-flight's to refuse, naming the scenarios there are
    assert parse_args(["--scenario", "nosuch"]).duration == 10.0
