"""Studies over many runs (issue 23): specs refused before any run, model mismatch acting on one node only and as
the model predicts, the statistics over seeds, and studies on a real Dask LocalCluster that are interrupted, lose a
worker, fail a point, and resume."""
from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from pm5dof_loop.simulation import simulate_scenario
from pm5dof_plant import Mechanism
from pm5dof_study import results as studies
from pm5dof_study.point import error_metrics
from pm5dof_study.spec import SpecError, load_study, point_files

ROOT = Path(__file__).resolve().parents[2]
SMALL = """
study: {duration: 0.2, settle: 0.1}
grid:
  controller: [pd, computed_torque]
  seed: {from: 3, count: 3}
"""


def write(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def stop(*processes) -> None:
    """Terminate a scheduler's and its workers' processes (killed if they linger)."""
    for process in processes:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()


def study_command(*arguments, **kwargs):
    return subprocess.run([sys.executable, "-m", "pm5dof_study.cli", *map(str, arguments)], capture_output=True,
                          text=True, timeout=600, **kwargs)


# ----------------------------------------------------------------------------- the spec
def test_a_grid_expands_to_every_combination_with_stable_distinct_ids():
    study = load_study(text=SMALL + "  frequency: [1.0, 1.5]\ndefaults: {case: case1, kp: 15000.0}\n")
    assert len(study.points) == 2 * 3 * 2
    assert {p.omega for p in study.points} == {2 * math.pi, 3 * math.pi}
    assert {(p.case, p.kp) for p in study.points} == {("case1", 15000.0)}  # the defaults
    assert study.varying == ("controller", "omega", "seed")
    ids = [study.point_id(p) for p in study.points]
    assert len(set(ids)) == len(ids)
    again = load_study(text=SMALL + "  frequency: [1.0, 1.5]\ndefaults: {case: case1, kp: 15000.0}\n")
    assert ids == [again.point_id(p) for p in again.points]
    longer = load_study(text=SMALL.replace("0.2,", "0.3,") + "  frequency: [1.0, 1.5]\n"
                        "defaults: {case: case1, kp: 15000.0}\n")
    assert not set(ids) & {longer.point_id(p) for p in longer.points}  # another duration is another run
    listed = load_study(text="points:\n  - {controller: pd, seed: 2}\n  - {controller: feedforward, omega: 3.0}\n")
    assert [(p.controller, p.seed, p.omega) for p in listed.points] == [("pd", 2, None), ("feedforward", None, 3.0)]


@pytest.mark.parametrize("text, message", [
    ("grid: {controler: [pd]}", "grid.controler: unknown key; did you mean 'controller'?"),
    ("study: {duraton: 1.0}\ngrid: {seed: [1]}", "study.duraton: unknown key; did you mean 'duration'?"),
    ("grdi: {seed: [1]}", "grdi: unknown key; did you mean 'grid'?"),
    ("grid: {seed: []}", "grid.seed: no values: the grid is empty"),
    ("grid: {}", "grid: the study has no points"),
    ("study: {duration: 1.0}", "grid: the study has no points"),
    ("grid: {seed: {from: 1, count: 0}}", "grid.seed: no values: the grid is empty"),
    ("grid: {kp: [20000.0, -5.0]}", "grid.kp[1]: must be > 0, got -5.0"),
    ("grid: {seed: [1, -2]}", "grid.seed[1]: a seed is an integer >= 0, got -2"),
    ("grid: {case: [case3]}", "grid.case[0]: 'case3' is not a scenario of config/scenarios/"),
    ("grid: {controller: [pid]}", "grid.controller[0]: unknown control law 'pid'; the registered ones are: "
                                  "computed_torque, feedforward, pd; did you mean 'pd'?"),
    ("grid: {omega: [6.0], frequency: [1.0]}", "grid: give omega or frequency, not both"),
    ("grid: {seed: [1, 1]}", "grid.seed: a value is listed twice"),
    ("study: {duration: 1.0, settle: 2.0}\ngrid: {seed: [1]}", "study.settle: must be in [0, duration)"),
    ("grid: {mismatch: [heavy]}", "grid.mismatch: 'heavy' is not defined under mismatches"),
    ("grid: {mismatch: [heavy]}\nmismatches: {heavy: {plnt: {mechanism.m3: {scale: 1.2}}}}",
     "mismatches.heavy.plnt: unknown key; did you mean 'plant'?"),
    ("grid: {mismatch: [heavy]}\nmismatches: {heavy: {plant: {mechanism.m4: {scale: 1.2}}}}",
     "mismatches.heavy.plant.mechanism.m4: the plant node has no parameter 'mechanism.m4'; did you mean "
     "'mechanism.m3'?"),
    ("grid: {mismatch: [heavy]}\nmismatches: {heavy: {plant: {mechanism.m3: {times: 1.2}}}}",
     "mismatches.heavy.plant.mechanism.m3.times: unknown key"),
    ("grid: {mismatch: [light]}\nmismatches: {light: {plant: {mechanism.m3: {scale: -1.0}}}}",
     "mismatches.light.plant.mechanism.m3: must be > 0"),
    ("grid: {mismatch: [odd]}\nmismatches: {odd: {controller: {friction_compensation: {scale: 2.0}}}}",
     "mismatches.odd.controller.friction_compensation: scale and add are for numbers"),
    ("grid: {hardware: [coarse]}", "grid.hardware: 'coarse' is not defined under hardware (defined: ideal)"),
    ("grid: {hardware: [coarse]}\nhardware: {coarse: {sensors.resolutoin: 1.0e-5}}",
     "hardware.coarse.sensors.resolutoin: the plant node has no parameter 'sensors.resolutoin'; did you mean "
     "'sensors.resolution'?"),
    ("grid: {hardware: [heavy]}\nhardware: {heavy: {mechanism.m3: 18.0}}",
     "hardware.heavy.mechanism.m3: a hardware changes the plant's sensors.* and actuators.* only"),
    ("grid: {hardware: [ideal]}\nhardware: {ideal: {sensors.delay: 1}}",
     "hardware.ideal: 'ideal' is the paper's sensors and drives and cannot change anything"),
    ("grid: {hardware: [slow]}\nhardware: {slow: {actuators.bandwidth: -5.0}}",
     "hardware.slow.actuators.bandwidth: must be >= 0.0, got -5.0"),
])
def test_a_spec_that_cannot_run_is_refused_naming_the_key(text, message):
    with pytest.raises(SpecError) as error:
        load_study(text=text)
    assert message in str(error.value)


@pytest.mark.slow
def test_the_command_refuses_a_bad_spec_before_any_run_and_writes_nothing(tmp_path):
    spec = write(tmp_path, "grid: {seed: [1]}\nmismatches: {heavy: {plant: {mechanism.m3: {scale: 0.0}}}}\n"
                           "points: [{mismatch: heavy}]\n")
    result = study_command(spec, "--out", tmp_path / "out")
    assert result.returncode == 2
    assert "mismatches.heavy.plant.mechanism.m3: must be > 0" in result.stderr and "nothing was run" in result.stderr
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- model mismatch
def mismatch_files(tmp_path: Path, text: str, case: str) -> Path:
    study = load_study(text=text)
    (point,) = [p for p in study.points if p.case == case]
    sections, _, _ = point_files(study, point)
    return write(tmp_path, yaml.safe_dump(sections), "point.yaml")


def test_a_zero_mismatch_reproduces_the_matched_run_bit_for_bit(tmp_path):
    """The same values given to the plant, the controller and the estimator as their own (scale 1, add 0) change
    nothing: the parts read their model from their own node's view without a difference."""
    params = mismatch_files(tmp_path, """
points: [{case: case2, mismatch: zero}]
mismatches:
  zero:
    plant: {mechanism.m3: {scale: 1.0}, mechanism.e3: {add: 0.0}}
    controller: {mechanism.m3: {scale: 1.0}, friction.coulomb: {scale: 1.0}}
    fk: {mechanism.R1: {scale: 1.0}}
""", "case2")
    for controller in ("feedforward", "computed_torque"):
        matched = simulate_scenario("case2", controller, duration=0.3, fk_method="newton")
        zero = simulate_scenario("case2", controller, duration=0.3, fk_method="newton", params_files=[params])
        for field in ("truth", "force", "estimate", "disturbance"):
            assert np.array_equal(getattr(matched, field), getattr(zero, field), equal_nan=True), (controller, field)


def steady_error(tmp_path, side: str, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Computed torque at rest on the positioning target with one side's m3 scaled: the measured steady error
    q - q_d, and the model's prediction -(Kp M^(q))^-1 (G(q) - G^(q)) (at rest eq. 33 leaves Kp M^ e = G - G^)."""
    params = mismatch_files(tmp_path, f"""
points: [{{case: validation_positioning, controller: computed_torque, fk: newton, mismatch: m}}]
mismatches: {{m: {{{side}: {{mechanism.m3: {{scale: {scale}}}}}}}}}
""", "validation_positioning")
    result = simulate_scenario("validation_positioning", duration=3.0, params_files=[params])
    nominal = Mechanism.from_config()
    changed = Mechanism(dataclasses.replace(nominal.parameters, m3=nominal.parameters.m3 * scale), nominal.limits)
    plant, model = (changed, nominal) if side == "plant" else (nominal, changed)
    q = result.truth[-1]
    predicted = -np.linalg.solve(20000.0 * model.mass_matrix(q), plant.gravity(q) - model.gravity(q))
    return result.truth[-1] - result.reference[-1], predicted


def test_a_heavier_plant_makes_computed_torque_sag_under_gravity_as_the_model_predicts(tmp_path):
    errors = {}
    for scale in (1.1, 1.2):
        error, predicted = steady_error(tmp_path, "plant", scale)
        assert error[2] < -1e-5  # the tool sags below the reference
        assert np.allclose(error, predicted, rtol=1e-5, atol=1e-12), (error, predicted)
        errors[scale] = error[2]
    assert errors[1.2] < errors[1.1]  # more mismatch, more sag


def test_a_controller_that_thinks_the_tool_heavier_lifts_it_above_the_reference(tmp_path):
    """The same change on the controller's side only: it overcompensates gravity (the opposite sign), which it
    could not if the mismatch reached the plant too or not the controller."""
    error, predicted = steady_error(tmp_path, "controller", 1.2)
    assert error[2] > 1e-5
    assert np.allclose(error, predicted, rtol=1e-5, atol=1e-12), (error, predicted)


# ----------------------------------------------------------------------------- statistics
def test_a_hardware_axis_reaches_the_plant_alone_and_leaves_the_ideal_points_ids_as_they_were(tmp_path):
    """A hardware name gives the plant its sensors.* and actuators.* (the other nodes unchanged); an ideal point
    has the id it had before the axis existed (its run is the same, so a study resumes it); the point's run is
    the plain loop's with those values."""
    from pm5dof_study.point import run_point

    text = ("study: {duration: 0.3, settle: 0.1}\ngrid: {controller: [computed_torque], seed: [2], "
            "hardware: [ideal, late]}\nhardware: {late: {sensors.delay: 2, actuators.bandwidth: {add: 100.0}}}\n")
    study = load_study(text=text)
    ideal, late = study.points
    assert (ideal.hardware, late.hardware) == ("ideal", "late") and study.varying == ("hardware",)
    sections, used, effective = point_files(study, late)
    assert sections["/**/plant"]["ros__parameters"] == {"disturbance": {"seed": 2},
                                                      "sensors": {"delay": 2}, "actuators": {"bandwidth": 100.0}}
    assert effective["plant"]["sensors.delay"] == 2 and used["hardware"] == "late"
    assert "sensors.delay" not in effective["controller"]
    before = load_study(text=text.replace(", hardware: [ideal, late]", "").replace(
        "hardware: {late: {sensors.delay: 2, actuators.bandwidth: {add: 100.0}}}\n", ""))
    assert study.point_id(ideal).split("_")[-1] == before.point_id(before.points[0]).split("_")[-1]
    # what a hardware name means is part of its point's run: another meaning, another id
    assert study.definition(late)["hardware_changes"] == {"plant": {"sensors.delay": 2,
                                                                    "actuators.bandwidth": {"add": 100.0}}}
    other = load_study(text=text.replace("sensors.delay: 2", "sensors.delay: 3"))
    assert other.point_id(other.points[1]) != study.point_id(late)
    metrics = run_point(study, late, tmp_path / "late")
    params = tmp_path / "late.yaml"
    params.write_text(yaml.safe_dump({"/**/plant": {"ros__parameters": {"sensors": {"delay": 2},
                                                                        "actuators": {"bandwidth": 100.0}}}}))
    alone = simulate_scenario("case2", "computed_torque", duration=0.3, seed=2, params_files=[params])
    assert metrics["rms"] == error_metrics(alone.time, alone.position_error, 0.1)["rms"]


EXAMPLE_LAWS = ROOT / "examples" / "pm5dof_example_laws"  # an outside package of laws, as a user writes one
PID = "pm5dof_example_laws.pid:JointPID"  # its law 'pid', with its own parameters ki and integral_limit


def test_a_law_parameter_is_an_axis_given_to_the_controller_alone_and_its_run_uses_it(tmp_path, monkeypatch):
    """``laws.<law>.<param>`` is an axis: each value goes to the controller's section alone, the point's run has
    it (the plain loop's run with that value in a params file, bit for bit), the ids and the table name it, and
    the summary groups by it."""
    from pm5dof_study import runner
    from pm5dof_study.point import run_point

    monkeypatch.syspath_prepend(str(EXAMPLE_LAWS))
    study = load_study(text=f"study: {{duration: 0.3, settle: 0.1}}\ngrid: {{controller: ['{PID}'], seed: [2], "
                            f"laws.pid.ki: [0, 400000.0]}}\n")
    assert study.varying == ("laws.pid.ki",) and study.law_axes == ("laws.pid.ki",)
    off, on = study.points
    assert (off.law_parameters, on.law_parameters) == ((("laws.pid.ki", 0.0),), (("laws.pid.ki", 400000.0),))
    assert study.point_id(off).startswith("ki0_") and study.point_id(on).startswith("ki400000_")
    sections, used, effective = point_files(study, on)
    assert sections["/**/controller"]["ros__parameters"]["laws"] == {"pid": {"ki": 400000.0}}
    assert effective["controller"]["laws.pid.ki"] == 400000.0 and used["laws.pid.ki"] == 400000.0
    assert effective["controller"]["laws.pid.integral_limit"] == 2000.0  # the other parameter: the law's default
    assert not any(key.startswith("laws.") for key in effective["plant"])
    out = tmp_path / "study"
    metrics = {}
    for point in study.points:
        ki = dict(point.law_parameters)["laws.pid.ki"]
        metrics[ki] = run_point(study, point, out / "points" / study.point_id(point))
        params = tmp_path / f"ki{ki:g}.yaml"
        params.write_text(yaml.safe_dump({"/**/controller": {"ros__parameters": {"laws": {"pid": {"ki": ki}}}}}))
        alone = simulate_scenario("case2", PID, duration=0.3, seed=2, params_files=[params])
        assert metrics[ki]["rms"] == error_metrics(alone.time, alone.position_error, 0.1)["rms"]
    assert metrics[0.0]["rms"] != metrics[400000.0]["rms"]  # the integral acts
    rows = runner.rows(study, out)
    studies.write_points(rows, tmp_path / "points.csv")
    read = studies.read_points(tmp_path / "points.csv")
    assert [row["laws.pid.ki"] for row in read] == [0.0, 400000.0]
    summary = studies.summarise(read)
    assert summary["by"] == ["laws.pid.ki"]
    assert [group["rms"]["mean"] for group in summary["groups"]] == [metrics[0.0]["rms"], metrics[400000.0]["rms"]]
    assert "| laws.pid.ki |" in studies.format_table(summary)


def test_the_plant_is_an_axis_and_a_point_on_configs_plant_keeps_its_id():
    text = "study: {duration: 0.2, settle: 0.1}\ngrid: {controller: [pd], seed: [2], plant: [lagrangian, mujoco]}\n"
    study = load_study(text=text)
    assert study.varying == ("plant",) and [p.plant for p in study.points] == ["lagrangian", "mujoco"]
    sections, used, effective = point_files(study, study.points[1])
    assert sections["/**/plant"]["ros__parameters"]["plant"] == "mujoco" and used["plant"] == "mujoco"
    assert effective["plant"]["physics.timestep"] == 1e-4  # the chosen plant's own parameters, declared
    plain = load_study(text=text.replace(", plant: [lagrangian, mujoco]", ""))
    assert plain.points[0].plant is None and point_files(plain, plain.points[0])[1]["plant"] == "lagrangian"
    # a point that leaves the plant to config/ has the id it had before the axis existed (its definition without
    # it): the hash of the definition the earlier code wrote
    import hashlib

    definition = {axis: getattr(plain.points[0], axis) for axis in
                  ("controller", "case", "omega", "seed", "kp", "kv", "mismatch", "fk")}
    definition.update(mismatch_changes={}, duration=0.2)
    digest = hashlib.sha256(json.dumps(definition, sort_keys=True).encode()).hexdigest()[:8]
    assert plain.point_id(plain.points[0]) == digest
    with pytest.raises(SpecError, match=r"grid.plant\[0\]: unknown plant 'mujoko'.*did you mean 'mujoco'"):
        load_study(text=text.replace("[lagrangian, mujoco]", "[mujoko]"))


@pytest.mark.slow  # MuJoCo in this process (its import runs glfw's version check in a process)
def test_a_point_on_mujoco_is_the_plain_loops_run_on_mujoco(tmp_path):
    from pm5dof_study.point import run_point

    study = load_study(text="study: {duration: 0.2, settle: 0.1}\ngrid: {controller: [pd], seed: [2], "
                            "plant: [lagrangian, mujoco]}\n")
    metrics = {point.plant: run_point(study, point, tmp_path / point.plant) for point in study.points}
    for plant in ("lagrangian", "mujoco"):
        alone = simulate_scenario("case2", "pd", duration=0.2, seed=2, plant=plant)
        assert metrics[plant]["rms"] == error_metrics(alone.time, alone.position_error, 0.1)["rms"]
    assert metrics["lagrangian"]["rms"] != metrics["mujoco"]["rms"]
    assert abs(metrics["mujoco"]["rms"] - metrics["lagrangian"]["rms"]) < 1e-3 * metrics["lagrangian"]["rms"]


@pytest.mark.parametrize("grid, message", [
    ("{controller: [pd], laws.pid.ki: [1.0]}", "grid.laws.pid.ki[0]: no law the study's controllers name has a "
                                               "parameter 'pid.ki' (their parameters: none)"),
    (f"{{controller: ['{PID}'], laws.pid.kii: [1.0]}}", "grid.laws.pid.kii[0]: no law the study's controllers name "
                                                        "has a parameter 'pid.kii'; did you mean 'laws.pid.ki'?"),
    (f"{{controller: ['{PID}'], laws.pid.ki: [-1.0]}}", "grid.laws.pid.ki[0]: must be >= 0.0, got -1.0"),
    (f"{{controller: ['{PID}', pd], laws.pid.ki: [1.0]}}", "grid.laws.pid.ki: the point's controller 'pd' does "
                                                           "not declare it"),
    (f"{{controller: ['{PID}'], laws.pid.integral_limit: [true]}}", "grid.laws.pid.integral_limit[0]:"),
])
def test_a_law_parameter_axis_the_points_controller_does_not_declare_is_refused_naming_it(grid, message,
                                                                                          monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE_LAWS))
    with pytest.raises(SpecError) as error:
        load_study(text=f"grid: {grid}\n")
    assert message in str(error.value)


def test_the_summary_gives_each_groups_mean_deviation_and_t_interval_over_seeds():
    rows = []
    values = {"pd": [1.0, 2.0, 4.0], "computed_torque": [0.1, 0.3]}
    for controller, rms in values.items():
        for seed, value in enumerate(rms):
            rows.append({"id": f"{controller}{seed}", "status": "done", "controller": controller, "case": "case2",
                         "omega": 6.0, "seed": seed, "kp": 1.0, "kv": 1.0, "mismatch": "none", "fk": "dnn",
                         "hardware": "ideal",
                         "metrics": {"rms": value, "max": 2 * value, "settled_mean": value / 2}})
    rows.append({**rows[0], "id": "failed", "seed": 9, "status": "failed", "metrics": {}, "error": "end stop"})
    summary = studies.summarise(rows)
    assert summary["by"] == ["controller"] and (summary["points"], summary["done"], summary["failed"]) == (6, 5, 1)
    pd, ct = summary["groups"]
    assert (pd["controller"], pd["points"], pd["done"], pd["failed"]) == ("pd", 4, 3, 1)
    assert pd["rms"]["mean"] == pytest.approx(7 / 3)
    assert pd["rms"]["std"] == pytest.approx(np.std([1, 2, 4], ddof=1))
    half = 4.302652729911275 * np.std([1, 2, 4], ddof=1) / math.sqrt(3)  # t(0.975, 2 degrees of freedom)
    # an error norm is never negative: a t interval reaching below 0 (three seeds this spread) is clipped at 0,
    # and the table says why ('[-1.461e+00, ...]' read wrong)
    assert 7 / 3 - half < 0 and pd["rms"]["clipped"]
    assert pd["rms"]["ci95"] == pytest.approx([0.0, 7 / 3 + half])
    assert ct["max"]["mean"] == pytest.approx(0.4) and ct["settled_mean"]["n"] == 2
    table = studies.format_table(summary)
    assert f"| pd | 3/4 | 1 | 2.333e+00 ± 1.5e+00 [0 (clipped: n = 3, too few seeds), {7 / 3 + half:.3e}] |" in table
    narrow = studies.spread([1.0, 1.1, 1.2])  # an interval above 0 is Student's t, not clipped
    assert not narrow["clipped"] and narrow["ci95"][0] == pytest.approx(1.1 - 4.302652729911275 * 0.1 / math.sqrt(3))
    (ranked,) = studies.orderings(rows)  # seeds 0 and 1 have both controllers, seed 2 only pd
    assert ranked["seeds"] == 2 and ranked["rankings"] == {"computed_torque < pd": 2}
    rows[4]["metrics"]["rms"] = 5.0  # computed torque's seed 1 worse than pd's (2.0)
    assert studies.orderings(rows)[0]["rankings"] == {"computed_torque < pd": 1, "pd < computed_torque": 1}
    # equal results are ties, named in the spec's order, whatever rounding put first; a real difference is not
    order = ["pd", "pd_copy", "ct"]
    assert studies.ranked({"pd": 2.0 + 1e-17, "pd_copy": 2.0, "ct": 1.0}, order) == "ct < pd = pd_copy"
    assert studies.ranked({"pd": 2.0, "pd_copy": 2.0 + 1e-17, "ct": 3.0}, order[::-1]) == "pd_copy = pd < ct"
    assert studies.ranked({"pd": 2.0, "other": 2.0 + 1e-6}, ["other", "pd"]) == "pd < other"


def test_the_error_metrics_are_those_of_the_position_norm_and_its_settled_part():
    t = np.arange(5) * 0.5
    error = np.zeros((5, 5))
    error[:, 0] = [3.0, 0.0, 0.0, 0.0, 3.0]
    error[:, 1] = [4.0, 1.0, 0.0, 2.0, 4.0]
    metrics = error_metrics(t, error, settle=1.0)
    norms = np.array([5.0, 1.0, 0.0, 2.0, 5.0])
    assert metrics["rms"] == pytest.approx(np.sqrt(np.mean(norms ** 2))) and metrics["max"] == 5.0
    assert metrics["settled_mean"] == pytest.approx(7 / 3) and metrics["settled_max"] == 5.0
    assert metrics["y_settled_mean"] == pytest.approx(2.0) and metrics["x_rms"] == pytest.approx(np.sqrt(18 / 5))


# ----------------------------------------------------------------------------- studies on Dask
def read_csv(out: Path) -> list[dict]:
    return studies.read_points(out / "points.csv")


@pytest.mark.slow
def test_a_study_runs_on_a_local_cluster_and_its_points_are_the_plain_loops_runs(tmp_path):
    spec = write(tmp_path, SMALL)
    result = subprocess.run([str(ROOT / "scripts" / "pm5dof-study"), spec, "--out", tmp_path / "out", "--workers",
                             "2", "--quiet"], capture_output=True, text=True, timeout=600)  # the user's command
    assert result.returncode == 0, result.stderr
    rows = read_csv(tmp_path / "out")
    assert len(rows) == 6 and {row["status"] for row in rows} == {"done"}
    assert {row["seed"] for row in rows} == {3, 4, 5} and {row["kp"] for row in rows} == {20000.0}
    workers = {row["metrics"]["worker"] for row in rows}
    assert len(workers) == 2  # two worker processes shared the points
    row = next(row for row in rows if row["controller"] == "computed_torque" and row["seed"] == 4)
    alone = simulate_scenario("case2", "computed_torque", duration=0.2, seed=4)
    expected = error_metrics(alone.time, alone.position_error, 0.1)
    assert row["metrics"]["rms"] == expected["rms"] and row["metrics"]["settled_mean"] == expected["settled_mean"]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["by"] == ["controller"] and [g["done"] for g in summary["groups"]] == [3, 3]
    pd_rms = [r["metrics"]["rms"] for r in rows if r["controller"] == "pd"]
    assert summary["groups"][0]["rms"]["mean"] == pytest.approx(np.mean(pd_rms), rel=1e-12)
    assert (tmp_path / "out" / "error_distributions.png").stat().st_size > 10_000
    printed = subprocess.run([ROOT / "scripts" / "pm5dof-analyze", "--study", tmp_path / "out"],  # as a user
                             capture_output=True, text=True, timeout=60)
    assert printed.returncode == 0 and "study spec: 6 points, 6 done, 0 failed" in printed.stdout
    assert f"| pd | 3/3 | 0 | {summary['groups'][0]['rms']['mean']:.3e} ± " in printed.stdout


@pytest.mark.slow
def test_a_failed_point_is_reported_and_the_others_run(tmp_path):
    """A plant 400 times heavier (a 6 t tool) falls onto its end stop under either law: those points fail with
    the plant's reason, the rest of the study runs."""
    spec = write(tmp_path, """
study: {duration: 1.0}
grid: {controller: [pd, computed_torque], mismatch: [none, anvil]}
mismatches: {anvil: {plant: {mechanism.m3: {scale: 400.0}}}}
""")
    result = study_command(spec, "--out", tmp_path / "out", "--workers", "2", "--quiet")
    rows = {(r["controller"], r["mismatch"]): r for r in read_csv(tmp_path / "out")}
    failed = sorted(key for key, row in rows.items() if row["status"] == "failed")
    assert result.returncode == 1 and failed == [("computed_torque", "anvil"), ("pd", "anvil")], result.stderr
    for key in failed:
        assert "end stop at t = " in rows[key]["error"] and "exceeds the screw length" in rows[key]["error"]
        assert f"failed {rows[key]['id']}: PlantStopped: end stop at t = " in result.stderr
    assert rows["pd", "none"]["status"] == rows["computed_torque", "none"]["status"] == "done"
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert (summary["done"], summary["failed"]) == (2, 2)


def done_points(out: Path) -> dict[str, int]:
    return {path.parent.name: path.stat().st_mtime_ns for path in (out / "points").glob("*/metrics.json")}


def wait_for(condition, timeout: float = 120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError("timed out")


@pytest.mark.slow
def test_an_interrupted_study_started_again_runs_only_the_missing_points(tmp_path):
    # 30 points: with 8, a fast machine finished them all before the interrupt took effect (exit 0)
    spec = write(tmp_path, "study: {duration: 1.0}\ngrid: {controller: [pd], seed: {from: 1, count: 30}}\n")
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "pm5dof_study.cli", str(spec), "--out", str(out),
                                "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: len(done_points(out)) >= 2)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    first = done_points(out)
    assert 2 <= len(first) < 30 and "interrupted: run the same command with --resume" in err
    refused = study_command(spec, "--out", out, "--workers", "2")  # without --resume: nothing runs, nothing lost
    assert refused.returncode == 2 and f"holds a study already ({len(first)} points done): --resume" in \
        refused.stderr, refused.stderr
    assert done_points(out) == first
    result = study_command(spec, "--out", out, "--workers", "2", "--resume")
    assert result.returncode == 0, result.stderr
    assert f"{len(first)} done before, {30 - len(first)} to run" in result.stderr
    after = done_points(out)
    assert len(after) == 30 and all(after[pid] == stamp for pid, stamp in first.items())  # not run again
    assert [row["status"] for row in read_csv(out)] == ["done"] * 30


@pytest.mark.slow
def test_a_killed_worker_loses_no_point(tmp_path):
    """SIGKILL to the worker process that ran the first point: its nanny starts another and the scheduler gives
    the dead worker's point to a live one; every point ends done."""
    spec = write(tmp_path, "study: {duration: 1.0}\ngrid: {controller: [pd], seed: {from: 1, count: 8}}\n")
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "pm5dof_study.cli", str(spec), "--out", str(out),
                                "--workers", "2", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    first = wait_for(lambda: next(iter((out / "points").glob("*/metrics.json")), None) if out.exists() else None)
    worker = json.loads(first.read_text())["worker"]
    os.kill(int(worker.rsplit(":", 1)[1]), signal.SIGKILL)
    before = set(done_points(out))
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err
    rows = read_csv(out)
    assert len(before) < 8 and [row["status"] for row in rows] == ["done"] * 8
    assert all(row["metrics"]["worker"] != worker for row in rows if row["id"] not in before)


@pytest.mark.ros
def test_a_graph_layout_point_records_its_bag_and_equals_the_plain_loops_point(tmp_path):
    """Two points of the recorded graph at once, each in a ROS domain of its own, against the same points as the
    plain loop with --bags: the same numbers and the same messages byte for byte (the plain loop is the graph's
    lockstep computation, its bag what the nodes publish), with a mismatch on the plant and one on the
    controller."""
    spec = write(tmp_path, """
study: {duration: 0.3, settle: 0.1}
grid: {controller: [pd, computed_torque], fk: [newton], mismatch: [both]}
mismatches:
  both: {plant: {mechanism.m3: {scale: 1.2}}, controller: {friction_compensation: false}}
""")
    graph = study_command(spec, "--out", tmp_path / "graph", "--workers", "2", "--layout", "graph", "--composed",
                          "--quiet", env={**os.environ, "ROS_DOMAIN_ID": "7"})  # a user's shell that sets one
    plain = study_command(spec, "--out", tmp_path / "plain", "--workers", "2", "--bags", "--quiet")
    assert graph.returncode == 0 and plain.returncode == 0, graph.stderr + plain.stderr
    graph_rows, plain_rows = read_csv(tmp_path / "graph"), read_csv(tmp_path / "plain")
    for g, p in zip(graph_rows, plain_rows, strict=True):
        assert g["id"] == p["id"] and g["metrics"]["layout"] == "graph" and p["metrics"]["layout"] == "plain"
        for metric in ("rms", "max", "settled_mean", "z_settled_mean"):
            assert g["metrics"][metric] == p["metrics"][metric], (g["id"], metric)
        graph_bag = messages(tmp_path / "graph" / "points" / g["id"] / "run" / "bag")
        plain_bag = messages(tmp_path / "plain" / "points" / p["id"] / "bag")
        drawn = {"/pm5dof/scene", "/pm5dof/tracking_error"}  # the scene node's, at a display rate of wall time
        assert drawn <= set(graph_bag) and all(graph_bag[topic] for topic in drawn)
        graph_bag = {topic: by_stamp for topic, by_stamp in graph_bag.items() if topic not in drawn}
        assert sorted(graph_bag) == sorted(plain_bag) and len(graph_bag) == 9  # every topic of the loop
        for topic, by_stamp in graph_bag.items():  # the same messages, byte for byte, diagnostics too
            assert by_stamp == plain_bag[topic], topic
        assert len(graph_bag["/pm5dof/command"]) == 300
    assert len({row["metrics"]["ros_domain_id"] for row in graph_rows}) == 2
    from pm5dof_bag.metrics import summary
    from pm5dof_bag.reader import read_run

    plain_run = read_run(tmp_path / "plain" / "points" / plain_rows[0]["id"] / "bag")
    assert plain_run.custom_data["layout"] == "plain" and plain_run.custom_data["parameters"]["plant"]
    assert summary(plain_run)["tracking"]["position"]["rms"] == plain_rows[0]["metrics"]["rms"]


def messages(bag: Path) -> dict[str, dict[int, bytes]]:
    """Each topic's messages of a bag by their publish time (the sample's stamp)."""
    from mcap.reader import make_reader

    by_topic: dict[str, dict[int, bytes]] = {}
    with open(next(bag.glob("*.mcap")), "rb") as handle:
        for _, channel, message in make_reader(handle).iter_messages():
            by_topic.setdefault(channel.topic, {})[message.publish_time] = message.data
    return by_topic


@pytest.mark.slow
def test_a_study_runs_on_an_existing_scheduler_and_its_workers(tmp_path):
    """--scheduler: a scheduler and a worker started apart (as dask-jobqueue starts them on a cluster) run the
    points, the study waiting for the worker to join; the output is the LocalCluster's, number for number. No
    scheduler at the address: refused in one line, exit 2."""
    import socket

    with socket.socket() as probe:  # a free port
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        spec = write(tmp_path, "study: {duration: 0.2, settle: 0.1}\ngrid: {controller: [pd, feedforward]}\n")
        remote = study_command(spec, "--out", tmp_path / "remote", "--scheduler", address)
        assert remote.returncode == 0, remote.stderr
        assert f"dask: 1 workers ({address})" in remote.stderr
        local = study_command(spec, "--out", tmp_path / "local", "--workers", "1", "--quiet")
        assert local.returncode == 0, local.stderr
        remote_rows, local_rows = read_csv(tmp_path / "remote"), read_csv(tmp_path / "local")
        assert [r["metrics"]["rms"] for r in remote_rows] == [r["metrics"]["rms"] for r in local_rows]
        assert [r["status"] for r in remote_rows] == ["done", "done"]
        nobody = study_command(spec, "--out", tmp_path / "nobody", "--scheduler", "tcp://127.0.0.1:1")
        assert nobody.returncode == 2 and "error: Timed out trying to connect to tcp://127.0.0.1:1" in nobody.stderr
    finally:
        stop(worker, scheduler)


@pytest.mark.slow
def test_a_study_reaches_a_tls_scheduler_with_its_certificates_and_refuses_half_a_tls_setting(tmp_path):
    """--scheduler tls://... with --tls-ca/--tls-cert/--tls-key: a scheduler and a worker that speak only TLS run
    the points (the numbers of a LocalCluster); a tls:// address without the three, the three without a tls://
    address or a file that is not PEM are refused in one line, exit 2, nothing run."""
    import socket

    if subprocess.run(["which", "openssl"], capture_output=True).returncode != 0:
        pytest.skip("no openssl to make a certificate")
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out",
                    str(cert), "-days", "2", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
                   check=True, capture_output=True, timeout=60)
    tls = ["--tls-ca", cert, "--tls-cert", cert, "--tls-key", key]
    spec = write(tmp_path, "study: {duration: 0.2, settle: 0.1}\ngrid: {controller: [pd, feedforward]}\n")
    for arguments, message in (
            (["--scheduler", "tls://127.0.0.1:1"], "a scheduler at a tls:// address needs --tls-ca, --tls-cert, "
                                                   "--tls-key; missing: --tls-ca, --tls-cert, --tls-key"),
            (["--scheduler", "tls://127.0.0.1:1", "--tls-ca", cert], "missing: --tls-cert, --tls-key"),
            (["--scheduler", "tcp://127.0.0.1:1", *tls], "are for a scheduler at a tls:// address"),
            (tls, "are for a scheduler at a tls:// address"),
            (["--scheduler", "tls://127.0.0.1:1", "--tls-ca", spec, "--tls-cert", cert, "--tls-key", key],
             f"--tls-ca {spec}: not a PEM file"),
            (["--scheduler", "tls://127.0.0.1:1", "--tls-ca", tmp_path / "none.pem", "--tls-cert", cert,
              "--tls-key", key], f"--tls-ca {tmp_path / 'none.pem'}: cannot be read (No such file or directory)")):
        refused = study_command(spec, "--out", tmp_path / "refused", *arguments)
        assert refused.returncode == 2 and message in refused.stderr, (arguments, refused.stderr)
        assert not (tmp_path / "refused").exists()
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = f"tls://127.0.0.1:{port}"
    files = ["--tls-ca-file", str(cert), "--tls-cert", str(cert), "--tls-key", str(key)]
    dask = str(Path(sys.executable).with_name("dask"))
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                                  "--protocol", "tls", *files], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-dashboard", *files],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        remote = study_command(spec, "--out", tmp_path / "remote", "--scheduler", address, *tls)
        assert remote.returncode == 0, remote.stderr
        assert f"dask: 1 workers ({address})" in remote.stderr
        local = study_command(spec, "--out", tmp_path / "local", "--workers", "1", "--quiet")
        assert local.returncode == 0, local.stderr
        assert [r["metrics"]["rms"] for r in read_csv(tmp_path / "remote")] == \
            [r["metrics"]["rms"] for r in read_csv(tmp_path / "local")]
    finally:
        stop(worker, scheduler)


def test_a_study_without_settle_says_where_its_settled_errors_start():
    """Issue 35: a spec without settle used min(1 s, duration / 2) silently; the study's output and
    pm5dof-analyze --study say it (from summary.json's settle and settle_given)."""
    quiet = load_study(text="study: {duration: 1.0}\ngrid: {controller: [pd]}\n")
    assert quiet.settle == 0.5 and not quiet.settle_given
    assert studies.settle_text(quiet.settle, quiet.duration, quiet.settle_given) == (
        "settled errors (settled_mean, settled_max) from t = 0.5 s on (the spec gives no settle: min(1 s, "
        "duration / 2) of 1 s)")
    given = load_study(text="study: {duration: 4.0, settle: 1.5}\ngrid: {controller: [pd]}\n")
    assert given.settle_given and studies.settle_text(given.settle, 4.0, True) == (
        "settled errors (settled_mean, settled_max) from t = 1.5 s on")


def test_a_study_never_writes_over_an_output_it_was_not_asked_to(tmp_path):
    """``claim_output``: a new or empty folder is taken; one that holds a study only with --resume (kept) or
    --overwrite (removed first); a file, or a folder of something else, never (its files untouched)."""
    from pm5dof_study.cli import claim_output, parse_args

    assert parse_args(["s.yaml"]).out is None  # the default is chosen from the spec's name: runs/studies/<name>
    assert claim_output(tmp_path / "new", False, False) is None
    (tmp_path / "empty").mkdir()
    assert claim_output(tmp_path / "empty", False, False) is None
    study = tmp_path / "study"
    (study / "points" / "abc").mkdir(parents=True)
    (study / "points" / "abc" / "metrics.json").write_text("{}")
    (study / "summary.json").write_text("{}")
    assert "holds a study already (1 points done): --resume" in claim_output(study, False, False)
    assert claim_output(study, True, False) is None and (study / "summary.json").exists()  # resumed: kept
    assert claim_output(study, False, True) is None and not study.exists()  # overwritten: removed first
    other = tmp_path / "other"
    other.mkdir()
    (other / "thesis.tex").write_text("mine")
    for resume, overwrite in ((False, False), (True, False), (False, True)):
        assert "holds something else than a study" in claim_output(other, resume, overwrite)
    assert (other / "thesis.tex").read_text() == "mine"
    (tmp_path / "file").write_text("x")
    assert "is a file" in claim_output(tmp_path / "file", False, True)
    with pytest.raises(SystemExit):
        parse_args(["s.yaml", "--resume", "--overwrite"])
