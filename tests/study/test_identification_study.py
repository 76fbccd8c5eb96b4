"""Identification as a study: the spec's ``study.identify``, and a point's identification against the truth."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pm5dof_study import results as studies
from pm5dof_study.spec import SpecError, load_study

ROOT = Path(__file__).resolve().parents[2]
MACHINE = """
mismatches:
  heavy:
    plant: {mechanism.m3: 21.0, mechanism.e3: 0.2, friction.coulomb: 45.0}
  heavy_cutting:
    plant: {mechanism.m3: 21.0, mechanism.e3: 0.2, friction.coulomb: 45.0, scenario.disturbance: true}
"""


@pytest.mark.parametrize("identify, message", [
    ("{validate: case7}", "study.identify.validate: 'case7' is not a scenario"),
    ("{estimators: [ols, lsq]}", "study.identify.estimators: expected a list of ols, wls, iv"),
    ("{validate_duration: 0.1}", "study.identify.validate_duration: expected seconds from 0.5 to 600"),
    ("{validat: case1}", "study.identify: unknown key 'validat'"),
    ("[case1]", "study.identify: expected a mapping"),
])
def test_a_wrong_identify_setting_is_refused_naming_it(identify, message):
    with pytest.raises(SpecError, match=message.replace("(", r"\(").replace("[", r"\[")):
        load_study(text=f"study: {{duration: 4.0, identify: {identify}}}\ngrid: {{controller: [pd]}}\n")


def test_identification_needs_the_plain_layout_and_changes_the_points_ids():
    text = "study: {duration: 4.0, identify: {validate: case1}}\ngrid: {controller: [pd], case: identification}\n"
    with pytest.raises(SpecError, match="layout must be plain"):
        load_study(text=text.replace("identify:", "layout: graph, identify:"))
    identified = load_study(text=text)
    tracked = load_study(text=text.replace(", identify: {validate: case1}", ""))
    assert identified.identify == {"validate": "case1", "validate_duration": 4.0, "estimators": ["ols", "wls", "iv"]}
    assert identified.point_id(identified.points[0]) != tracked.point_id(tracked.points[0])


@pytest.mark.slow
def test_an_identification_studys_points_measure_each_estimator_against_the_plants_truth(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("study: {duration: 8.0, settle: 1.0, identify: {validate: case1, validate_duration: 1.0, "
                    "estimators: [ols, iv]}}\ngrid: {controller: pd, case: identification, "
                    "mismatch: [heavy, heavy_cutting]}\n" + MACHINE)
    result = subprocess.run([sys.executable, "-m", "pm5dof_study.cli", str(spec), "--out", str(tmp_path / "out"),
                             "--workers", "1", "--quiet"], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr
    rows = {row["mismatch"]: row for row in studies.read_points(tmp_path / "out" / "points.csv")}
    assert set(rows) == {"heavy", "heavy_cutting"} and {row["status"] for row in rows.values()} == {"done"}
    ideal, cutting = rows["heavy"]["metrics"], rows["heavy_cutting"]["metrics"]
    # without noise or disturbance the hidden change is found (the truth: the plant's values, not Table 1's)
    assert ideal["iv_parameter_error"] < 0.01 and ideal["ols_parameter_error"] < 0.01
    assert ideal["iv_validation_error"] < 0.05 * ideal["nominal_validation_error"]
    assert ideal["latency_samples"] == 0
    # the cutting disturbance under feedback: far worse, and least squares the worse of the two
    assert cutting["iv_parameter_error"] > 10 * ideal["iv_parameter_error"]
    assert cutting["ols_parameter_error"] > cutting["iv_parameter_error"]
    for metrics in (ideal, cutting):
        assert 0 <= metrics["iv_within_2sigma"] <= 1
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "iv_parameter_error" in summary["metrics"] and summary["by"] == ["mismatch"]
    group = next(group for group in summary["groups"] if group["mismatch"] == "heavy_cutting")
    assert group["iv_parameter_error"]["mean"] == pytest.approx(cutting["iv_parameter_error"], rel=1e-12)
    assert "iv_parameter_error: mean ± std" in studies.format_table(summary)
    # no bag is left behind (the identification's were for it alone)
    assert not list((tmp_path / "out").rglob("*.mcap"))
