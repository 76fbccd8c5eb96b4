#!/usr/bin/env python3
"""The planned feed against the constant feed on the shipped paths: cycle time, the peaks the path asks of the
machine, and each law's tracking error.

    python benchmarks/feed_planning.py [--laws pd feedforward computed_torque]

The pocket (config/signals/pocket.csv, 50 mm/s) at ``signal.timing: feed`` (the constant feed, a quintic spline
through the waypoints) and ``planned`` (straight moves, exact stops, the feed planned within the limits of
feed_planner.py); the example part program (config/signals/part.ngc) is planned only (G-code has no constant-feed
timing). Each run is the scenario's (friction and the cutting disturbance of section 5.3) in the plain closed loop
(pm5dof_loop.simulation, which the node graph reproduces bit for bit), from its initial pose to 0.5 s after the
path's end; the errors are the truth against the reference over the whole run. The peaks are the reference's,
sampled at 1 ms (the jerk: the acceleration's difference quotient over one sample). The planning's wall time (a
fresh plan) and the time to load the plan kept in the cache folder are printed beside the pre-flight check's of
the same signal, a ratio measured in the same run.
"""
import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from pm5dof_bag.metrics import position_norm, position_rms
from pm5dof_loop.run import RunConfig
from pm5dof_loop.simulation import simulate_scenario
from pm5dof_trajectory.planned_path import PlannedPath, plan_path
from pm5dof_trajectory.validation import check_trajectory


def params_file(folder: Path, timing: str | None) -> list[Path]:
    if timing is None:
        return []
    path = folder / f"timing_{timing}.yaml"
    path.write_text(f"/**:\n  ros__parameters:\n    signal:\n      timing: {timing}\n")
    return [path]


def peaks(signal, duration: float):
    times = np.arange(int(round(duration / 1e-3)) + 1) * 1e-3
    _, qd, qdd = signal.evaluate_many(times)
    jerk = np.abs(np.diff(qdd, axis=0)) / 1e-3
    return (float(np.max(np.linalg.norm(qd[:, :3], axis=1))), float(np.max(np.abs(qdd[:, :3]))),
            float(np.max(np.abs(qdd[:, 3:]))), float(np.max(jerk[:, :3])), float(np.max(jerk[:, 3:])))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--laws", nargs="+", default=["pd", "feedforward", "computed_torque"])
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="feed_planning_"))
    cases = [("pocket", "feed"), ("pocket", "planned"), ("part", None)]
    print("| path | timing | cycle time (s) | peak speed (mm/s) | peak acceleration x,y,z (m/s^2) | "
          "alpha, beta (rad/s^2) | peak jerk x,y,z (m/s^3) | alpha, beta (rad/s^3) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    signals = {}
    for scenario, timing in cases:
        started = time.perf_counter()
        config = RunConfig.of_scenario(scenario, params_file(folder, timing))
        signal = config.signal
        built = time.perf_counter() - started
        started = time.perf_counter()
        check_trajectory(signal, config.mechanism("trajectory"), signal.duration + 0.5, 0.001,
                         config.integrator.force_limit)
        checked = time.perf_counter() - started
        signals[scenario, timing] = (signal, built, checked)
        speed, linear, angular, jerk, angular_jerk = peaks(signal, signal.duration + 0.5)
        print(f"| {scenario} | {timing or 'planned (G-code)'} | {signal.duration:.3f} | {speed * 1e3:.2f} | "
              f"{linear:.3f} | {angular:.3f} | {jerk:.1f} | {angular_jerk:.1f} |", flush=True)
    print("\n| path | timing | law | RMS position error (mm) | max position error (mm) | max angle error (mrad) |")
    print("|---|---|---|---:|---:|---:|")
    for scenario, timing in cases:
        signal = signals[scenario, timing][0]
        for law in args.laws:
            result = simulate_scenario(scenario, law, signal.duration + 0.5, fk_method="newton",
                                       params_files=params_file(folder, timing))
            error = result.position_error
            print(f"| {scenario} | {timing or 'planned (G-code)'} | {law} | {position_rms(error) * 1e3:.4f} | "
                  f"{position_norm(error).max() * 1e3:.4f} | {np.abs(error[:, 3:]).max() * 1e3:.4f} |", flush=True)
    print("\n| path | timing | planning it (s) | loading the kept plan (s) | its pre-flight check (s) | "
          "planning / check |")
    print("|---|---|---:|---:|---:|---:|")
    for (scenario, timing), (signal, _, checked) in signals.items():
        plan = getattr(signal, "planned", None)
        if plan is None:
            continue
        started = time.perf_counter()
        PlannedPath(plan.start, plan.moves, plan.mechanism, plan.limits)
        planning = time.perf_counter() - started
        started = time.perf_counter()
        plan_path(plan.start, plan.moves, plan.mechanism, plan.limits)
        loading = time.perf_counter() - started
        print(f"| {scenario} | {timing or 'planned (G-code)'} | {planning:.3f} | {loading:.4f} | {checked:.3f} | "
              f"{planning / checked:.1f} |")


if __name__ == "__main__":
    main()
