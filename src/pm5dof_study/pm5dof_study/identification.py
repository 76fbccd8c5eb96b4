"""Identification as a study (``study.identify`` in a spec): each point's run is recorded (the plain loop's bag), the
machine's model identified from it with each estimator, and the result measured against the truth, the plant's own
values, as BIRDy's benchmark does (error against ground truth over Monte Carlo runs):

* ``<estimator>_parameter_error``: the RMS over the base parameters of |estimate - truth| / |truth| (those whose
  truth is 0 left out);
* ``<estimator>_within_2sigma``: the share of the base parameters within two of their standard deviations of the
  truth;
* ``<estimator>_validation_error``: the legs' mean relative RMS force error on a run of ``validate`` (another
  scenario, the same machine) that the fit did not see; ``nominal_validation_error``: the controller's model's.

    study:
      identify:
        validate: case1            # the scenario of the validation run (default case1)
        validate_duration: 4.0     # s (default 4)
        estimators: [ols, wls, iv] # (default all)
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

IDENTIFY_KEYS = {"validate", "validate_duration", "estimators"}
METRIC_SUFFIXES = ("parameter_error", "within_2sigma", "validation_error")


def check_identify(settings, layout: str, error) -> dict | None:
    """``study.identify`` checked (``error``: the exception class for a problem), or None when absent."""
    if settings is None:
        return None
    from pm5dof_ident.estimate import ESTIMATORS
    from pm5dof_plant.scenario import scenario_names

    if not isinstance(settings, dict):
        raise error("study.identify: expected a mapping (validate, validate_duration, estimators)")
    unknown = sorted(set(settings) - IDENTIFY_KEYS)
    if unknown:
        raise error(f"study.identify: unknown key {unknown[0]!r} (the keys: {', '.join(sorted(IDENTIFY_KEYS))})")
    if layout != "plain":
        raise error("study.identify: identifies from the plain loop's bags: layout must be plain")
    validate = settings.get("validate", "case1")
    if validate not in scenario_names():
        raise error(f"study.identify.validate: {validate!r} is not a scenario of config/scenarios/")
    duration = settings.get("validate_duration", 4.0)
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0.5 <= duration <= 600:
        raise error(f"study.identify.validate_duration: expected seconds from 0.5 to 600, got {duration!r}")
    estimators = settings.get("estimators", list(ESTIMATORS))
    if not isinstance(estimators, list) or not estimators or any(e not in ESTIMATORS for e in estimators):
        raise error(f"study.identify.estimators: expected a list of {', '.join(ESTIMATORS)}, got {estimators!r}")
    return {"validate": validate, "validate_duration": float(duration), "estimators": list(estimators)}


def identification_metrics(identify: dict, point, params: Path, bag: Path, effective: dict) -> dict:
    """The identification metrics of a point whose run is recorded in ``bag`` (its check run's bag is removed
    after)."""
    from pm5dof_bag.loop_bag import LoopRecorder
    from pm5dof_ident import data, estimate
    from pm5dof_ident.estimate import relative_rms
    from pm5dof_ident.identify import Identification
    from pm5dof_loop.graph import CONTROLLER, PLANT
    from pm5dof_loop.simulation import simulate_scenario
    from pm5dof_plant.model import Mechanism
    from pm5dof_plant.parameters import FrictionParameters

    plant, control = effective[PLANT], effective[CONTROLLER]
    truth = Mechanism.from_values(plant)
    true_friction = FrictionParameters.from_values(plant)
    nominal = Mechanism.from_values(control)
    nominal_friction = FrictionParameters.from_values(control)
    identification = Identification(nominal, nominal_friction.smoothing_velocity)
    expected = identification.values_of(truth, true_friction)
    check = bag.parent / "validate_bag"
    try:
        samples = identification.samples(bag.parent)
        rows, forces, instruments = data.stacked(samples, identification.leg_rows)
        shutil.rmtree(check, ignore_errors=True)
        simulate_scenario(identify["validate"], controller=point.controller, duration=identify["validate_duration"],
                          params_files=[params], recorder=LoopRecorder(check, {"scenario": identify["validate"]}))
        check_samples = identification.samples(check, delay=samples.delay)
        check_rows, check_forces, _ = data.stacked(check_samples, identification.leg_rows)
    finally:
        shutil.rmtree(check, ignore_errors=True)
    metrics = {"latency_samples": samples.delay}
    known = expected != 0
    for estimator in identify["estimators"]:
        result = estimate.solve(rows, forces, identification.names, estimator, instruments)
        relative = np.abs(result.values - expected)[known] / np.abs(expected[known])
        metrics[f"{estimator}_parameter_error"] = float(np.sqrt(np.mean(relative ** 2)))
        metrics[f"{estimator}_within_2sigma"] = float(np.mean(np.abs(result.values - expected) < 2 * result.std))
        metrics[f"{estimator}_validation_error"] = float(np.mean(relative_rms(check_forces,
                                                                              check_rows @ result.values)))
    nominal_values = identification.values_of(nominal, nominal_friction)
    metrics["nominal_validation_error"] = float(np.mean(relative_rms(check_forces, check_rows @ nominal_values)))
    return metrics
