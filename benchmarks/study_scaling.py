"""Points per minute of a study with 1 and 2 Dask workers, and the same points in one process without Dask, in one
run (so the ratios hold whatever the machine's speed).

    python benchmarks/study_scaling.py [--points 16] [--duration 2.0] [--repeat 2]

The points: computed torque and joint PD in case 2 over seeds (the plain layout, the DNN estimator), each
``--duration`` simulated seconds. Each layout runs ``--repeat`` times, interleaved; a study's time includes starting
its LocalCluster and writing its tables and figures, as a user's command does.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

SPEC = """
study: {{name: scaling, duration: {duration}}}
grid:
  controller: [pd, computed_torque]
  case: case2
  seed: {{from: 1, count: {seeds}}}
"""


def serial(study) -> float:
    """The points one after another in this process: the plain loop alone, no Dask, no files."""
    from pm5dof_study.point import _plain, point_files

    started = time.monotonic()
    with tempfile.TemporaryDirectory() as folder:
        import yaml

        for point in study.points:
            params = Path(folder) / "params.yaml"
            params.write_text(yaml.safe_dump(point_files(study, point)[0]))
            _plain(study, point, params)
    return time.monotonic() - started


def on_dask(study, workers: int) -> float:
    from pm5dof_study.runner import run_study

    with tempfile.TemporaryDirectory() as folder:
        started = time.monotonic()
        outcome = run_study(study, Path(folder) / "out", workers=workers, quiet=True)
        seconds = time.monotonic() - started
    if outcome.failed or outcome.done != len(study.points):
        raise RuntimeError(f"the study did not finish: {outcome}")
    return seconds


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=16, help="points per study (even: two controllers)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per point")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args(argv)
    from pm5dof_study.spec import load_study

    study = load_study(text=SPEC.format(duration=args.duration, seeds=max(1, args.points // 2)))
    count = len(study.points)
    times: dict[str, list[float]] = {"one process, no Dask": [], "Dask, 1 worker": [], "Dask, 2 workers": []}
    for _ in range(args.repeat):
        times["one process, no Dask"].append(serial(study))
        times["Dask, 1 worker"].append(on_dask(study, 1))
        times["Dask, 2 workers"].append(on_dask(study, 2))
    base = statistics.median(times["Dask, 1 worker"])
    print(f"{count} points of {args.duration:g} s (pd and computed torque, case 2), median of {args.repeat}")
    print("| layout | wall time (s) | points per minute | against Dask with 1 worker |")
    print("|---|---:|---:|---:|")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"| {name} | {median:.1f} | {count / median * 60:.1f} | {base / median:.2f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
