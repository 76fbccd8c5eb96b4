"""Identification from real recorded runs (MCAP bags of the plain loop, which the graph reproduces bit for bit) of a
machine that is not Table 1 (examples/identification/machine.yaml): its hidden change found, the loop closed
with the result, least squares' bias under feedback with the disturbance against the IV estimate, the refusals."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from pm5dof_bag.loop_bag import LoopRecorder
from pm5dof_graph.params import config_dir, default_files, load_values
from pm5dof_ident import cli, data, estimate
from pm5dof_ident.identify import Identification
from pm5dof_loop.simulation import simulate_scenario
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FRICTION, LIMITS, MECHANISM, FrictionParameters, mechanism_from_values
from pm5dof_study.point import error_metrics

pytestmark = pytest.mark.slow  # each run here is a plain loop of several seconds

MACHINE = config_dir().parent / "examples" / "identification" / "machine.yaml"
SENSORS = config_dir().parent / "examples" / "identification" / "sensors.yaml"


def _record(folder, scenario, controller, duration, files):
    recorder = LoopRecorder(folder / "bag", {"scenario": scenario})
    simulate_scenario(scenario, controller=controller, duration=duration, params_files=files, recorder=recorder)
    return folder


def _truth():
    values = load_values(MECHANISM + LIMITS + FRICTION, [*default_files(), MACHINE], node="plant")
    friction = FrictionParameters(values["friction.coulomb"], values["friction.viscous"],
                                  values["friction.smoothing_velocity"])
    return Mechanism(*mechanism_from_values(values)), friction


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("identification")
    return {"fit": _record(root / "fit", "identification", "computed_torque", 12.0, [MACHINE]),
            "check": _record(root / "check", "case1", "computed_torque", 4.0, [MACHINE])}


@pytest.fixture(scope="module")
def identified(runs, tmp_path_factory):
    out = tmp_path_factory.mktemp("identified")
    code = cli.main([str(runs["fit"]), "--out", str(out / "machine.yaml"), "--validate", str(runs["check"]),
                     "--report", str(out / "report")])
    assert code == 0
    return out


def test_a_hidden_change_of_the_machine_is_identified(identified):
    truth, friction = _truth()
    nominal = Mechanism.from_config()
    identification = Identification(nominal, 0.01)
    report = yaml.safe_load((identified / "report" / "report.json").read_text())
    values = np.array([row["value"] for row in report["base_parameters"]])
    stds = np.array([row["std"] for row in report["base_parameters"]])
    expected = identification.values_of(truth, friction)
    # within 1 % of the truth each, where Table 1 is off by 40 % (m3) and more (MZ3 was 0)
    np.testing.assert_allclose(values, expected, rtol=0.01)
    assert (stds > 0).all()
    mechanism = report["mechanism"]
    assert mechanism["m3"]["value"] == pytest.approx(21.0, rel=0.005) and mechanism["m3"]["nominal"] == 15.0
    assert mechanism["e3"]["value"] == pytest.approx(0.2, rel=0.01)
    assert mechanism["coulomb"]["value"] == pytest.approx(45.0, rel=0.005)
    assert mechanism["viscous"]["value"] == pytest.approx(260.0, rel=0.005)


def test_the_validation_run_is_predicted_by_the_identified_model_and_not_by_table_1(identified):
    report = yaml.safe_load((identified / "report" / "report.json").read_text())
    assert max(report["validation"]["identified"]) < 0.01
    assert min(report["validation"]["nominal"]) > 0.1
    text = (identified / "report" / "report.md").read_text()
    assert "## Validation on" in text and (identified / "report" / "forces.png").stat().st_size > 10000
    assert (identified / "report" / "parameters.png").stat().st_size > 5000


def test_computed_torque_with_the_identified_model_tracks_as_with_the_true_one(identified, tmp_path):
    truth_file = tmp_path / "truth.yaml"
    truth_file.write_text(MACHINE.read_text().replace("/**/plant:", "/**/controller:"))
    errors = {}
    for name, files in (("table1", [MACHINE]), ("identified", [MACHINE, identified / "machine.yaml"]),
                        ("true", [MACHINE, truth_file])):
        result = simulate_scenario("case2", duration=3.0, params_files=files)
        errors[name] = error_metrics(result.time, result.position_error, 1.0)["rms"]
    assert abs(errors["identified"] - errors["true"]) < 0.1 * errors["true"]
    assert errors["table1"] > 1.5 * errors["true"]


def test_under_feedback_with_the_disturbance_least_squares_is_biased_and_the_iv_estimate_is_not(tmp_path):
    disturbed = tmp_path / "disturbed.yaml"
    disturbed.write_text("/**:\n  ros__parameters:\n    scenario:\n      disturbance: true\n")
    run = _record(tmp_path / "pd", "identification", "pd", 20.0, [MACHINE, disturbed])
    truth, friction = _truth()
    identification = Identification(Mechanism.from_config(), 0.01)
    rows, forces, instruments = data.stacked(data.read_samples(run, identification.mechanism),
                                             identification.leg_rows)
    expected = identification.values_of(truth, friction)
    inertial = slice(0, 9)
    scores = {}
    for estimator in ("ols", "iv"):
        result = estimate.solve(rows, forces, identification.names, estimator, instruments)
        scores[estimator] = np.abs((result.values - expected) / result.std)[inertial]
    assert scores["ols"].max() > 5          # biased: several sigma off
    assert scores["iv"].max() < 3.5         # within what its standard deviations say
    assert np.median(scores["iv"]) < 0.5 * np.median(scores["ols"])


def test_the_latency_of_a_machine_with_the_sensors_delays_is_found(tmp_path):
    run = _record(tmp_path / "sensors", "identification", "pd", 12.0, [MACHINE, SENSORS])
    identification = Identification(Mechanism.from_config(), 0.01)
    samples = data.read_samples(run, identification.mechanism)
    shifted, residuals = data.best_delay(samples, identification.leg_rows)
    # the lengths are reported a sample late (sensors.delay: 1); the effort is the force after the drives
    assert shifted.delay == 1 and residuals[1] < 0.5 * residuals[0]


def test_a_run_without_motion_is_refused_naming_the_parameters_it_cannot_resolve(tmp_path, capsys):
    run = _record(tmp_path / "still", "case1", "computed_torque", 1.0, [_hold(tmp_path)])
    assert cli.main([str(run), "--out", str(tmp_path / "x.yaml")]) == 2
    message = capsys.readouterr().err
    assert "do not excite the parameters" in message and "rank" in message and "not resolved:" in message
    assert "scripts/run.sh --scenario identification" in message
    assert not (tmp_path / "x.yaml").exists()


def _hold(folder):
    path = folder / "hold.yaml"
    path.write_text("/**:\n  ros__parameters:\n    scenario:\n      signal: hold\n")
    return path


class _WithoutEstimates(LoopRecorder):
    """A machine's bag that has no FK estimate (its driver publishes the legs and forces only)."""

    def write(self, name, stamp_ns, values):
        if name != "estimate":
            super().write(name, stamp_ns, values)


def test_a_bag_without_the_topics_it_needs_gets_one_line_naming_them(tmp_path, capsys):
    recorder = _WithoutEstimates(tmp_path / "run" / "bag", {})
    simulate_scenario("case1", duration=0.2, recorder=recorder)
    assert cli.main([str(tmp_path / "run"), "--out", str(tmp_path / "x.yaml")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "has no /pm5dof/estimate" in lines[0]
    assert "needs /pm5dof/joint_states, /pm5dof/estimate, /pm5dof/reference" in lines[0]


def test_the_commanded_forces_give_the_applied_ones_fit_where_the_drives_are_ideal(runs, tmp_path):
    identification = Identification(Mechanism.from_config(), 0.01)
    fits = {}
    for forces in ("applied", "command"):
        samples = data.read_samples(runs["fit"], identification.mechanism, forces=forces)
        rows, measured, instruments = data.stacked(samples, identification.leg_rows)
        fits[forces] = estimate.solve(rows, measured, identification.names, "iv", instruments).values
    np.testing.assert_allclose(fits["command"], fits["applied"], rtol=1e-12)


def test_the_design_command_writes_a_signal_and_a_scenario_that_run(tmp_path):
    import subprocess
    import sys

    signal, scenario = tmp_path / "excite.yaml", tmp_path / "excite_scenario.yaml"
    result = subprocess.run([sys.executable, "-m", "pm5dof_ident.cli", "design", "--period", "3", "--harmonics", "3",
                             "--starts", "1", "--iterations", "4", "--periods", "2", "--signal-out", str(signal),
                             "--scenario-out", str(scenario)], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "condition number of the base regressor over a period:" in result.stdout
    assert "the paper's control signal:" in result.stdout
    written = yaml.safe_load(signal.read_text())["/**"]["ros__parameters"]["signal"]
    assert written["kind"] == "fourier" and len(written["sine"]) == 15
    settings = yaml.safe_load(scenario.read_text())["/**"]["ros__parameters"]["scenario"]
    assert settings["duration"] == 6.0
    from pm5dof_ident.excitation import make_signal

    series = make_signal(written["period"], written["offset"], written["sine"], written["cosine"])
    np.testing.assert_allclose(settings["initial_pose"], series.start(), atol=1e-12)
    bad = subprocess.run([sys.executable, "-m", "pm5dof_ident.cli", "design", "--harmonics", "1",
                          "--signal-out", str(signal)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "at least 2 harmonics" in bad.stderr
