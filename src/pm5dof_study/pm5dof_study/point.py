"""One point of a study: its run (the plain closed loop or the recorded node graph) and its metrics.

Each point keeps, under ``<study>/points/<id>/``: ``point.json`` (its choices and what they mean), ``params.yaml``
(the params file its run reads after config/'s: the same for both layouts), ``metrics.json`` (written last, in one
rename: a point is done when it is there) or ``error.txt`` (why it failed), and with the graph layout the run's
folder ``run/`` (bag, logs, summary).
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from pm5dof_bag import exact
from pm5dof_bag.metrics import position_norm, position_rms, rms
from pm5dof_graph.topics import COORDINATES
from pm5dof_loop.graph import PLANT

from .spec import Point, Study, point_files

METRICS = "metrics.json"
ERROR = "error.txt"


class PointError(RuntimeError):
    """A point whose run failed: the reason, and where its output is."""


def error_metrics(time_s: np.ndarray, error: np.ndarray, settle: float) -> dict:
    """The tracking error of one run (truth - reference, (n, 5)): the position norm's RMS, max and mean over the
    whole run, its mean and max from ``settle`` on (past the start-up transient, as Fig. 14 is read), and each
    coordinate's RMS and max (``pm5dof_bag.metrics``, as a run's summary computes them)."""
    return error_metrics_of(time_s, position_norm(error), lambda i: error[:, i], settle)


def error_metrics_of(time_s: np.ndarray, norm: np.ndarray, coordinate, settle: float) -> dict:
    """``error_metrics`` from the position norm and ``coordinate(i)``, the i-th coordinate's error, asked for one
    at a time (a recorded run's, loaded from its spilled series: ``pm5dof_bag.streaming.JoinedErrors``)."""
    after = time_s >= settle - 1e-12
    settled = norm[after]
    metrics = {"rms": rms(norm), "max": float(np.max(norm)), "mean": float(np.mean(norm)),
               "settled_mean": float(np.mean(settled)), "settled_max": float(np.max(settled)),
               "samples": int(len(norm))}
    for i, name in enumerate(COORDINATES):
        values = coordinate(i)
        metrics[f"{name}_rms"] = rms(values)
        metrics[f"{name}_max"] = float(np.max(np.abs(values)))
        metrics[f"{name}_settled_mean"] = float(np.mean(values[after]))
    return metrics


def recorded_error_metrics(tracking, period: float, settle: float) -> dict:
    """``error_metrics`` of a recorded point's error (``pm5dof_bag.streaming.JoinedErrors``), each series reduced
    block by block from its spilled file (``pm5dof_bag.exact``): the same bits, memory flat in the run's length.
    The samples rise, so the settled part is the series from the first sample at ``settle`` on."""
    samples = tracking.samples.file()
    start = samples.length
    for first, block in samples.blocks():
        after = np.flatnonzero(block * period >= settle - 1e-12)
        if len(after):
            start = first + int(after[0])
            break
    norm = tracking.norm.file()
    metrics = {"rms": exact.rms(norm), "max": float(exact.maximum(norm)),
               "mean": float(exact.mean(norm)), "settled_mean": float(exact.mean(norm, start)),
               "settled_max": float(exact.maximum(norm, start)), "samples": int(norm.length)}
    for name, column in zip(COORDINATES, tracking.columns, strict=True):
        values = column.file()
        metrics[f"{name}_rms"] = exact.rms(values)
        metrics[f"{name}_max"] = float(exact.maximum(values, transform=np.abs))
        metrics[f"{name}_settled_mean"] = float(exact.mean(values, start))
    return metrics


def write_atomically(path: Path, text: str) -> None:
    scratch = path.with_name(path.name + ".part")
    scratch.write_text(text)
    os.replace(scratch, path)


def run_point(study: Study, point: Point, folder: str | os.PathLike, layout: str | None = None,
              composed: bool = False, bags: bool = False) -> dict:
    """Run ``point`` into ``folder`` and return its metrics (also in ``folder/metrics.json``); PointError when
    its run fails (also in ``folder/error.txt``). Any earlier partial output of the point is replaced. ``bags``:
    the plain layout writes its bag too (``folder/bag``, ``pm5dof_bag.loop_bag``)."""
    folder = Path(folder)
    layout = layout or study.layout
    folder.mkdir(parents=True, exist_ok=True)
    for stale in (METRICS, ERROR):
        (folder / stale).unlink(missing_ok=True)
    sections, used, effective = point_files(study, point)
    params = folder / "params.yaml"
    params.write_text("# the point's choices and mismatch, after config/'s files (pm5dof-study)\n"
                      + yaml.safe_dump(sections, sort_keys=False))
    (folder / "point.json").write_text(json.dumps(
        {"id": folder.name, **study.definition(point), "layout": layout, "study": study.name, "settle": study.settle,
         "used": used},
        indent=1) + "\n")
    started = time.monotonic()
    try:
        if layout == "graph":
            metrics = _graph(study, point, folder, params, composed)
        else:
            metrics = _plain(study, point, params, folder / "bag" if bags or study.identify else None, used,
                             effective)
            if study.identify is not None:
                from .identification import identification_metrics

                metrics.update(identification_metrics(study.identify, point, params, folder / "bag", effective))
                if not bags:  # the bag was for the identification only
                    import shutil

                    shutil.rmtree(folder / "bag", ignore_errors=True)
    except Exception as exc:  # the point fails; the study goes on (its error is kept and reported)
        text = str(exc) if isinstance(exc, PointError) else f"{type(exc).__name__}: {exc}"
        write_atomically(folder / ERROR, text + "\n")
        if isinstance(exc, PointError):
            raise
        raise PointError(text) from exc
    metrics.update(layout=layout, wall_seconds=time.monotonic() - started,
                   worker=f"{socket.gethostname()}:{os.getpid()}")
    write_atomically(folder / METRICS, json.dumps(metrics, indent=1) + "\n")
    return metrics


def _plain(study: Study, point: Point, params: Path, bag: Path | None = None, used: dict | None = None,
           effective: dict | None = None) -> dict:
    from pm5dof_loop.simulation import simulate_scenario

    recorder = None
    if bag is not None:
        import shutil

        from pm5dof_bag.loop_bag import LoopRecorder

        if bag.exists():  # a point interrupted mid-run: its partial bag goes
            shutil.rmtree(bag)
        from pm5dof_bag.recorder_parameters import recorded_parameters
        from pm5dof_plant.scenario import run_files

        files = [*run_files(point.case), params]
        recorder = LoopRecorder(bag, {"study": study.name, "point": params.parent.name, "scenario": point.case,
                                      "duration": str(study.duration), **{k: str(v) for k, v in (used or {}).items()},
                                      "mode": "lockstep", "params_files": [str(f) for f in files],
                                      "parameters": recorded_parameters(effective or {})})
    result = simulate_scenario(point.case, duration=study.duration, params_files=[params], recorder=recorder)
    metrics = error_metrics(result.time, result.position_error, study.settle)
    if np.isfinite(result.estimate).all():
        metrics["estimate_rms"] = position_rms(result.estimate - result.truth)
    return metrics


def _graph(study: Study, point: Point, folder: Path, params: Path, composed: bool) -> dict:
    """The recorded node graph, through the launcher (which reserves a ROS domain of its own for the run)."""
    from pm5dof_bag.reader import BagError
    from pm5dof_bag.streaming import JoinedErrors

    run = folder / "run"
    if run.exists():  # a point interrupted mid-run: its partial run goes
        import shutil

        shutil.rmtree(run)
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--scenario", point.case,
               "--duration", repr(study.duration), "--params-file", str(params), "--out", str(run),
               *(["--composed"] if composed else [])]
    # a domain of its own for every run, even where the user's shell sets ROS_DOMAIN_ID (which the launcher
    # would take as it is: the workers' runs at the same time would hear each other)
    environment = {key: value for key, value in os.environ.items() if key != "ROS_DOMAIN_ID"}
    result = subprocess.run(command, capture_output=True, text=True, env=environment)
    if result.returncode != 0:
        lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
        raise PointError(f"the run exited {result.returncode}: " + " | ".join(lines[-4:]) + f" (its folder: {run})")
    info = json.loads((run / "run.json").read_text())
    period = info["parameters"][PLANT]["integrator.sample_period"]
    pairs = {"tracking": ("truth", "q", "reference", "q"), "estimation": ("estimate", "q", "truth", "q")}
    try:  # one streaming pass over the bag: a point's memory does not grow with its duration
        with JoinedErrors(run / "bag", pairs, optional=["estimation"]) as errors:
            metrics = recorded_error_metrics(errors["tracking"], period, study.settle)
            if errors["estimation"] is not None:
                metrics["estimate_rms"] = exact.rms(errors["estimation"].norm.file())
    except (BagError, KeyError) as exc:
        raise PointError(f"its bag {run / 'bag'} is not readable: {exc}") from None
    metrics["ros_domain_id"] = int(info["ros_domain_id"])
    return metrics
