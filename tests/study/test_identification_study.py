"""Identification as a study: the spec's ``study.identify``, and a point's identification against the truth."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pm5dof_study import results as studies
from pm5dof_study.spec import SpecError, load_study

ROOT = Path(__file__).resolve().parents[2]
MACHINE = """
mismatches:
  heavy:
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
                    "estimators: [ols, iv]}}\ngrid: {controller: pd, case: identification, seed: [1, 2], "
                    "mismatch: heavy}\n" + MACHINE)
    result = subprocess.run([sys.executable, "-m", "pm5dof_study.cli", str(spec), "--out", str(tmp_path / "out"),
                             "--workers", "1", "--quiet"], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr
    rows = [row for row in studies.read_points(tmp_path / "out" / "points.csv")]
    assert len(rows) == 2 and {row["status"] for row in rows} == {"done"}
    for row in rows:
        metrics = row["metrics"]
        # IV: a few per cent of the truth; the controller's model (Table 1) predicts the forces far worse
        assert metrics["iv_parameter_error"] < 0.05
        assert metrics["iv_validation_error"] < 0.2 * metrics["nominal_validation_error"]
        # under feedback with the disturbance least squares is the worse of the two
        assert metrics["ols_parameter_error"] > metrics["iv_parameter_error"]
        assert 0 <= metrics["iv_within_2sigma"] <= 1
    # the seeds differ (the disturbance), so do the estimates
    assert rows[0]["metrics"]["iv_parameter_error"] != rows[1]["metrics"]["iv_parameter_error"]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "iv_parameter_error" in summary["metrics"] and summary["groups"][0]["iv_parameter_error"]["n"] == 2
    assert summary["groups"][0]["iv_parameter_error"]["mean"] == pytest.approx(
        np.mean([row["metrics"]["iv_parameter_error"] for row in rows]), rel=1e-12)
    assert "iv_parameter_error: mean ± std" in studies.format_table(summary)
    # no bag is left behind (the identification's were for it alone)
    assert not list((tmp_path / "out").rglob("*.mcap"))
