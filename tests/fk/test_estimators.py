"""What every forward-kinematics estimator shares (newton, dnn, hybrid: the base class's contract): the round
trip through inverse kinematics, a failed solve, the FK node's settings, the velocity, Table 3's measure."""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from pm5dof_fk import make_estimator
from pm5dof_fk.network import make_dataset


@pytest.mark.slow
def test_estimators_agree_with_the_inverse_kinematics_round_trip(tiny, mechanism):
    _, path, _ = tiny
    poses = make_dataset(mechanism, 200, seed=99).poses
    lengths = np.array([mechanism.leg_lengths(q) for q in poses])
    hybrid = make_estimator("hybrid", mechanism, model_path=path)
    dnn = make_estimator("dnn", mechanism, model_path=path)
    rough = dnn.solve_batch(lengths)
    assert np.max(np.abs(rough - poses)) < 0.2            # a rough start from the tiny network
    refined = np.array([hybrid.solve(legs) for legs in lengths])
    assert np.max(np.abs(refined - poses)) <= 1e-10      # the hybrid's target
    # Newton from the home pose each time (warm starts across unrelated poses can land on another assembly mode)
    from_home = np.array([make_estimator("newton", mechanism, tolerance=1e-10).solve(legs) for legs in lengths])
    assert np.max(np.abs(from_home - poses)) <= 1e-9
    assert np.max(np.abs(np.array([mechanism.leg_lengths(q) for q in refined]) - lengths)) <= 1e-12


@pytest.mark.parametrize("method, fallback", [("newton", True), ("dnn", True), ("dnn", False), ("hybrid", True)])
def test_a_failed_solve_holds_the_last_estimate_marked_invalid(method, fallback, mechanism):
    """What the FK node publishes (Estimator.estimate): a good sample gives q, W^-1 Ldot and gamma; legs 0.3 m
    short of the home pose's (no pose near any start: Newton fails) give the last answer held, NaN rates, invalid,
    and the error's message, for newton, hybrid and the dnn with its Newton fallback (the network alone, without
    it, answers flagged invalid); the next good sample is answered again."""
    estimator = make_estimator(method, mechanism, fallback=fallback)
    pose = np.array([0.02, -0.03, -0.64, 0.05, -0.04])
    lengths, rates = mechanism.leg_lengths(pose), np.array([0.01, -0.02, 0.0, 0.03, 0.01])
    answer = estimator.estimate(lengths, rates)
    q, qd, gamma, error = answer.q, answer.qd, answer.gamma, answer.error
    assert error is None and estimator.valid and answer.valid and answer.source == estimator.source
    assert np.max(np.abs(q - pose)) < (1e-4 if method == "dnn" else 1e-8)
    assert np.allclose(mechanism.jacobian(q) @ qd, rates, rtol=0, atol=1e-12)
    assert gamma == pytest.approx(mechanism.estimate_outputs(q, rates)[0], rel=1e-12)
    answer = estimator.estimate(lengths - 0.3, rates)
    held, qd, gamma, error = answer.q, answer.qd, answer.gamma, answer.error
    assert not estimator.valid and not answer.valid
    if not fallback:
        assert error is None and np.all(np.isfinite(held)) and estimator.source == "dnn"
    else:
        assert "did not converge" in error and np.array_equal(held, q)
        assert np.all(np.isnan(qd)) and np.isnan(gamma)
    again = estimator.estimate(lengths, rates)
    assert again.error is None and again.valid and np.max(np.abs(again.q - pose)) < 1e-4


def test_table3_holds_the_figures_the_shared_model_page_quotes():
    """The targets every FK benchmark divides by (pm5dof_fk.table3) are the ones the shared model page quotes from
    the paper (tests/data/paper_figures.md, copied from it): the six max errors exactly, the MSEs within its stated
    range "3.3e-13 to 8.4e-12"."""
    import re

    from pm5dof_fk.table3 import OUTPUTS, TABLE3, TABLE3_MAX, TABLE3_MSE

    text = (Path(__file__).resolve().parents[1] / "data" / "paper_figures.md").read_text()
    line = re.search(r"Table 3, DNN max abs error[^\n]*\n[^\n]*", text).group(0)
    quoted = {name: float(value) for name, value in re.findall(r"(x|y|z|alpha|beta|\|\|L\|\|) ([0-9.]+e-[0-9]+)", line)}
    assert {("L" if name == "||L||" else name): value for name, value in quoted.items()} == {
        name: figures[0] for name, figures in TABLE3.items()}
    low, high = (float(v) for v in re.search(r"MSE ([0-9.]+e-[0-9]+) to ([0-9.]+e-[0-9]+)", line).groups())
    mses = [figures[1] for figures in TABLE3.values()]
    assert round(min(mses), 14) == low and round(max(mses), 13) == high
    assert list(TABLE3_MAX) == [TABLE3[name][0] for name in OUTPUTS]
    assert list(TABLE3_MSE) == [TABLE3[name][1] for name in OUTPUTS]


# ----------------------------------------------------------------------------- the edges (mutation testing found)
def test_a_fresh_estimator_reports_an_exact_answer_and_holds_the_home_pose(mechanism):
    """Before any solve: zero iterations, valid, its own method as the source; the home pose it holds is
    [0, 0, -0.65, 0, 0] (a first solve that fails: test_every_estimator_reports_a_failed_first_solve_the_same_way)."""
    from pm5dof_fk.estimators import HOME_POSE

    assert np.array_equal(HOME_POSE, [0.0, 0.0, -0.65, 0.0, 0.0])
    for method in ("newton", "dnn", "hybrid"):
        estimator = make_estimator(method, mechanism)
        assert (estimator.iterations, estimator.valid, estimator.source) == (0, True, method)


def test_the_fk_settings_reach_the_estimator_and_their_ranges_hold(tmp_path):
    from pm5dof_fk.estimators import estimator_from_values, inside_box, load_fk_settings
    from pm5dof_fk.model_file import ModelFileError
    from pm5dof_graph.params import ConfigError, default_files
    from pm5dof_loop.graph import load_config
    from pm5dof_plant.scenario import run_files

    def settings(**values):
        path = tmp_path / "fk.yaml"
        path.write_text(json.dumps({"/**/fk": {"ros__parameters": values}}))
        return load_fk_settings([*default_files(), path])

    def built(**values):  # as the FK node builds it, from a run's files
        path = tmp_path / "fk.yaml"
        path.write_text(yaml.safe_dump({"/**/fk": {"ros__parameters": values}}))
        return estimator_from_values(load_config([*run_files("case2"), path])["fk"])

    assert settings(tolerance=1.5e-15)["tolerance"] == 1.5e-15 and settings(tolerance=0.01)["tolerance"] == 0.01
    for wrong in (5e-16, 0.02):
        with pytest.raises(ConfigError, match="tolerance"):
            settings(tolerance=wrong)
    dnn = built(method="dnn", tolerance=1e-7)
    assert dnn.fallback.tolerance == 1e-7 and dnn.mirror and np.array_equal(dnn.fallback.guess, [0, 0.1, -0.55, 0, 0])
    assert built(method="dnn", fallback=False).fallback is None
    assert not built(method="hybrid", mirror=False).mirror
    assert built(method="newton", tolerance=1e-9).tolerance == 1e-9
    with pytest.raises(ModelFileError, match="other.npz"):
        built(method="dnn", model="/models/other.npz")
    bounds = [(0.0, 1.0)] * 5
    assert inside_box(np.zeros(5), bounds) and inside_box(np.ones(5), bounds)  # the bounds are inside
    assert not inside_box(np.full(5, 1.0 + 1e-12), bounds)


def test_every_estimator_reports_a_failed_first_solve_the_same_way(mechanism):
    """NaN legs on a fresh estimator of each method: the home pose held, qd and gamma NaN (five of qd), invalid,
    and the iterations reported as that method's most allowed (Newton's 50, the hybrid's 10; the network does
    none, and its fallback's failure reports the network's 0)."""
    from pm5dof_fk.estimators import HOME_POSE

    for method, iterations in (("newton", 50), ("dnn", 0), ("hybrid", 10)):
        estimator = make_estimator(method, mechanism)
        answer = estimator.estimate(np.full(5, np.nan), np.zeros(5))
        assert answer.error and np.array_equal(answer.q, HOME_POSE), method
        assert answer.qd.shape == (5,) and np.isnan(answer.qd).all() and np.isnan(answer.gamma), method
        assert (answer.valid, answer.iterations) == (False, iterations), method
        assert (estimator.valid, estimator.iterations) == (False, iterations), method


def test_the_velocity_is_the_inverse_jacobian_times_the_leg_rates(mechanism):
    """``velocity(q, Ldot)`` is the qd^ that ``estimate`` reports, and W(q) qd^ gives Ldot back."""
    pose, rates = np.array([0.05, -0.02, -0.66, 0.04, 0.03]), np.array([0.01, -0.02, 0.005, 0.0, 0.015])
    estimator = make_estimator("newton", mechanism)
    answer = estimator.estimate(mechanism.leg_lengths(pose), rates)
    q, qd = answer.q, answer.qd
    assert answer.error is None and np.allclose(q, pose, atol=1e-8)
    assert np.array_equal(estimator.velocity(q, rates), qd)
    assert np.allclose(mechanism.jacobian(q) @ qd, rates, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="tolerance must be > 0"):
        make_estimator("newton", mechanism, tolerance=0.0)


def test_an_estimator_returns_its_answer_as_a_value_and_the_node_publishes_that_value(mechanism):
    """The plug-in contract: ``answer(lengths) -> Solution``; ``estimate`` publishes exactly that answer (its pose,
    flag, iterations and source, with the rate W(q)^-1 Ldot), and ``solve`` gives its pose with the attributes
    describing it, for the research tools."""
    from pm5dof_fk.estimators import Estimator, EstimatorContext, Solution

    pose = np.array([0.02, -0.03, -0.6, 0.05, -0.04])

    class Oracle(Estimator):
        method = "oracle"

        def answer(self, lengths):
            return Solution(pose.copy(), False, 7, "someone")

    oracle = Oracle(EstimatorContext.around(mechanism, {"tolerance": 1e-5, "fallback": True, "mirror": True,
                                                        "model": ""}))
    lengths, rates = mechanism.leg_state(pose, np.full(5, 0.01))
    estimate = oracle.estimate(lengths, rates)
    assert np.array_equal(estimate.q, pose) and (estimate.valid, estimate.iterations, estimate.source) == (
        False, 7, "someone")
    assert np.allclose(estimate.qd, np.full(5, 0.01), atol=1e-12)
    assert np.array_equal(oracle.solve(lengths), pose) and (oracle.valid, oracle.iterations, oracle.source) == (
        False, 7, "someone")
