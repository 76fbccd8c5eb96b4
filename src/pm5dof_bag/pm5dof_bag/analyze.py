"""pm5dof-analyze: metrics, comparisons, time series and plots of recorded runs.

    pm5dof-analyze RUN [RUN ...] [--compare] [--window START:END] [--json FILE] [--csv DIR] [--plots DIR]

RUN is a run folder (with bag/), a bag folder (with metadata.yaml) or an .mcap file. For each run: RMS and max
tracking error per coordinate and of the position norm, FK estimate error, forces and their roughness (mean
|dF/dt|, the jitter of Fig. 13), real-time factor, per-hop latency, realtime deadline misses. ``--compare``
puts the runs side by side (as the paper compares controllers), with what each run was: its laws, scenario,
gains, the plug-in parameters changed from their defaults and every parameter that differs between the runs.
``--window START:END`` takes every figure over that part of the simulated time alone (``1:`` from 1 s on; a study
point's run: from the study's settle time on unless given; ``0:`` the whole run).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

from pm5dof_graph.topics import COORDINATES

from .metrics import format_summary
from .plots import PLOT_NAMES
from .reader import BagError, bag_info, read_run
from .streaming import summarise
from .window import Window

# what the time series (--csv) and the figures (--plots) read of a run: its columns, not the whole bag
SERIES_FIELDS = {"reference": ["sample", "q"], "truth": ["sample", "q"], "estimate": ["sample", "q"],
                 "command": ["sample", "force"], "plant_input": ["sample", "disturbance"], "leg_state": ["sample"]}


def resolve(path: Path) -> Path:
    return path / "bag" if (path / "bag").is_dir() and not (path / "metadata.yaml").exists() else path


def run_folder(path: Path) -> Path:
    """The folder the user named a run by (``--out``), also when given its bag folder or its .mcap file (a bare
    .mcap file: its path without the suffix)."""
    path = Path(path).resolve()
    if path.suffix == ".mcap":
        path = path.parent if (path.parent / "metadata.yaml").exists() else path.with_suffix("")
    if (path / "metadata.yaml").exists() and path.name == "bag" and path.parent.name:
        path = path.parent  # the bag of a run folder: the run's name
    return path


def run_labels(paths) -> list[str]:
    """Each run's label, what tells the runs apart: its folder's name as the user gave it; where two share a name,
    the parent folders are added until they differ, and a run given twice is numbered (#1, #2)."""
    folders = [run_folder(path) for path in paths]
    labels = []
    for index, folder in enumerate(folders):
        for depth in range(len(folder.parts)):
            label = "/".join(folder.parts[-depth - 1:])
            others = {"/".join(other.parts[-depth - 1:]) for j, other in enumerate(folders)
                      if j != index and other != folder}
            if label not in others:
                break
        labels.append(label)
    seen: dict[str, int] = {}
    numbered = []
    for label in labels:
        seen[label] = seen.get(label, 0) + 1
        numbered.append(f"{label} #{seen[label]}" if labels.count(label) > 1 else label)
    return numbered


def file_name(label: str) -> str:
    """A label as a file name without shell characters: letters, digits, '.', '-' and '_'."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", label).strip("_.") or "run"


def laws_text(result: dict, run) -> str:
    """The laws a run used, in order (``pd, feedforward``), else the one its metadata names."""
    laws = list(dict.fromkeys(law for _, law in result.get("controller_switches", [])))
    return ", ".join(laws) or run.custom_data.get("controller", "?")


def extended_text(result: dict) -> str:
    lines = [format_summary(result)]
    if result.get("window"):
        lines.insert(1, f"window: {Window(*result['window']).text()} (every figure below is of this part alone)")
    if "estimation" in result:
        # the estimate is the FK of the legs as measured: on a machine with sensors (the machine scenario) it holds
        # the encoders' resolution, the noise and the delay as much as the estimator's own error
        lines.append("FK estimate error (estimate - truth, from the legs as measured: the sensors' errors included):")
        for name in (*COORDINATES, "position"):
            stats = result["estimation"][name]
            lines.append(f"  {name:<10} {stats['rms']:.4e} {stats['max']:.4e}")
    if "forces" in result:
        lines.append("forces per leg: RMS " + ", ".join(f"{v:.1f}" for v in result["forces"]["rms"]) + " N; roughness "
                     + ", ".join(f"{v:.3g}" for v in result["forces"]["roughness"]) + " N/s")
    if result.get("latency_ms"):
        lines.append("latency (recorder receive times, ms, median / p99 / max): " + "; ".join(
            f"{k} {v['median']:.3f} / {v['p99']:.3f} / {v.get('max', float('nan')):.3f}"
            for k, v in result["latency_ms"].items()))
    return "\n".join(lines)


def parameters_text(run) -> str:
    """The run's effective parameters (what the launcher resolved and handed every node, from the bag's metadata):
    a value every node that declares it shares, once; a node's own values under its name."""
    parameters = run.custom_data.get("parameters")
    if not isinstance(parameters, dict) or not parameters:
        return "parameters: not recorded in this bag (a bag of an earlier version)"
    shared, own = {}, {}
    names = sorted({name for values in parameters.values() for name in values})
    for name in names:
        values = {node: json.dumps(params[name]) for node, params in parameters.items() if name in params}
        if len(set(values.values())) == 1 and len(values) > 1:
            shared[name] = next(iter(values.values()))
        else:
            for node, value in values.items():
                own.setdefault(node, {})[name] = value
    lines = ["parameters (effective; shared by every node that declares them):"]
    groups = {}
    for name, value in shared.items():
        prefix, _, key = name.rpartition(".")
        groups.setdefault(prefix, []).append(f"{key}={value}")
    for prefix, items in groups.items():
        lines.append(f"  {prefix or '(unprefixed)'}: " + " ".join(items))
    for node, values in own.items():
        lines.append(f"  {node}: " + " ".join(f"{name}={value}" for name, value in values.items()))
    return "\n".join(lines)


def _recorded(run) -> dict:
    """The run's effective parameters as its bag records them (node -> name -> value), {} for an earlier bag."""
    parameters = run.custom_data.get("parameters")
    return parameters if isinstance(parameters, dict) else {}


def gains_text(run) -> str:
    control = _recorded(run).get("controller", {})
    if "kp" not in control:
        gains = run.custom_data.get("gains")
        control = json.loads(gains) if isinstance(gains, str) and gains.startswith("{") else {}
    return f"kp {control['kp']:g}, kv {control['kv']:g}" if "kp" in control and "kv" in control else "?"


def changed_text(run) -> str:
    """The plug-in parameters the run changed from their defaults, as its header said (the bag's record)."""
    changed = run.custom_data.get("changed_parameters")
    if not isinstance(changed, str):
        return "?"  # a bag of an earlier version
    items = json.loads(changed)
    return ", ".join(f"{node}:{name} = {json.dumps(value)}" for node, name, value in items) or "none"


DIFFERENCES_SHOWN = 12  # rows of parameters that differ between the runs, before "and N more"


def differing_parameters(runs) -> list[tuple[str, list[str]]]:
    """(name, each run's value) of every parameter whose value differs between the runs: by its name where every
    node that declares it has the same value in each run (a mechanism value), else as ``node:name``. Those a run
    lacks show "-"."""
    recorded = [_recorded(run) for run in runs]
    names = sorted({name for parameters in recorded for values in parameters.values() for name in values})
    rows = []
    for name in names:
        per_run = [{node: json.dumps(values[name]) for node, values in parameters.items() if name in values}
                   for parameters in recorded]
        shared = all(len(set(values.values())) <= 1 for values in per_run)
        if shared:
            cells = [next(iter(values.values()), "-") for values in per_run]
            if len(set(cells)) > 1:
                rows.append((name, cells))
            continue
        for node in sorted({node for values in per_run for node in values}):
            cells = [values.get(node, "-") for values in per_run]
            if len(set(cells)) > 1:
                rows.append((f"{node}:{name}", cells))
    return rows


def _rms_of(coordinate: str):
    return lambda result: result["tracking"][coordinate]["rms"]


def compare_table(results: list[dict], labels: list[str], runs=None) -> str:
    rows = [("position RMS (m)", lambda r: r["tracking"]["position"]["rms"]),
            ("position max (m)", lambda r: r["tracking"]["position"]["max"]),
            ("position mean (m)", lambda r: r["tracking"]["position"]["mean"])]
    rows += [(f"{c} RMS", _rms_of(c)) for c in COORDINATES]
    rows += [("estimate - truth, position RMS (m)",
              lambda r: r.get("estimation", {}).get("position", {}).get("rms", float("nan"))),
             ("force RMS mean (N)", lambda r: float(np.mean(r["forces"]["rms"])) if "forces" in r else math.nan),
             ("roughness mean (N/s)",
              lambda r: float(np.mean(r["forces"]["roughness"])) if "forces" in r else math.nan),
             ("real-time factor", lambda r: r["real_time_factor"])]
    out = ["| metric | " + " | ".join(labels) + " |", "|---|" + "---:|" * len(labels)]
    if runs is not None:  # what each run was: its laws and scenario
        out.append("| law(s) | " + " | ".join(laws_text(r, run) for r, run in zip(results, runs, strict=True)) + " |")
        out.append("| scenario | " + " | ".join(run.custom_data.get("scenario", "?") for run in runs) + " |")
        for part in ("sensors", "actuators"):  # the machine's legs, where the bags say (pm5dof_plant.hardware)
            if any(part in run.custom_data for run in runs):
                out.append(f"| {part} | " + " | ".join(run.custom_data.get(part, "?") for run in runs) + " |")
        out.append("| gains | " + " | ".join(gains_text(run) for run in runs) + " |")
        out.append("| plug-in parameters changed from their defaults | "
                   + " | ".join(changed_text(run) for run in runs) + " |")
        differing = differing_parameters(runs)
        for name, cells in differing[:DIFFERENCES_SHOWN]:
            out.append(f"| differs: {name} | " + " | ".join(cells) + " |")
        if len(differing) > DIFFERENCES_SHOWN:
            out.append(f"| differs: and {len(differing) - DIFFERENCES_SHOWN} more | "
                       + " | ".join("" for _ in runs) + " |")
    windows = {json.dumps(r.get("window")) for r in results}
    if windows != {"null"}:
        out.append("| window | " + " | ".join(Window(*r["window"]).text() if r.get("window") else "whole run"
                                               for r in results) + " |")
    for name, get in rows:
        out.append(f"| {name} | " + " | ".join(f"{get(r):.4g}" for r in results) + " |")
    return "\n".join(out)


def write_csv(run, folder: Path, name: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    truth, reference = run.by_name("truth"), run.by_name("reference")
    by_sample, times = {}, {}
    for data, prefix, field in ((reference, "ref", "q"), (truth, "q", "q")):
        for k, values, stamp in zip(data.fields["sample"], data.fields[field], data.stamps, strict=True):
            row = {f"{prefix}_{c}": v for c, v in zip(COORDINATES, values, strict=True)}
            by_sample.setdefault(int(k), {}).update(row)
            times[int(k)] = stamp / 1e9  # the sample's time as stamped (any sample period)
    for topic, prefix, field in (("estimate", "est", "q"), ("command", "F", "force"),
                                 ("plant_input", "N", "disturbance")):
        if run.has(topic):
            data = run.by_name(topic)
            names = COORDINATES if prefix == "est" else [str(i + 1) for i in range(5)] if prefix == "F" else COORDINATES
            for k, values in zip(data.fields["sample"], data.fields[field], strict=True):
                row = {f"{prefix}_{c}": v for c, v in zip(names, values, strict=True)}
                by_sample.setdefault(int(k), {}).update(row)
    path = folder / f"{name}.csv"
    columns = sorted({key for row in by_sample.values() for key in row})
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["sample", "t"] + columns)
        for k in sorted(by_sample):
            writer.writerow([k, times.get(k, "")] + [by_sample[k].get(c, "") for c in columns])
    return path


def default_window(path: Path) -> tuple[Window | None, str]:
    """The window a run is read over when ``--window`` is not given, and why: a study point's run (``run/`` beside
    its ``point.json``) from the study's settle time on, as the study's settled figures are; else the whole run."""
    folder = run_folder(path)
    point = folder.parent / "point.json"
    if folder.name != "run" or not point.is_file():
        return None, ""
    try:
        settle = json.loads(point.read_text()).get("settle")
    except (OSError, ValueError, AttributeError):
        return None, ""
    if not isinstance(settle, (int, float)) or isinstance(settle, bool) or settle <= 0:
        return None, ""
    return Window(float(settle)), (f"a study's point: every figure from its settle time t = {settle:g} s on "
                                   f"(--window 0: for the whole run)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="pm5dof-analyze", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="scripts/pm5dof-analyze also takes, in place of runs:\n"
               "  --study DIR   a study's tables, statistics and figures (--help there: pm5dof_study.results)\n"
               "  --scene BAG   the scene of a bag recorded without one (--help there: pm5dof_view.rebuild)")
    parser.add_argument("runs", nargs="*", type=Path)
    parser.add_argument("--compare", action="store_true", help="one table with the runs side by side")
    parser.add_argument("--window", metavar="START:END", help="every figure over this part of the simulated time "
                        "(seconds: 1: from 1 s on, :5 up to 5 s, 0: the whole run); a study point's run: from the "
                        "study's settle time on unless given")
    parser.add_argument("--json", type=Path, help="write the metrics of every run to this file")
    parser.add_argument("--csv", type=Path, help="write each run's time series into this folder")
    parser.add_argument("--plots", type=Path, help="write PNG figures into this folder")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace outputs that exist already (without it such a run is refused, nothing written)")
    args = parser.parse_args(argv)
    if not args.runs:
        parser.error("give one or more runs (their folders or bags); a study's table: scripts/pm5dof-analyze "
                     "--study DIR (pm5dof_study.results)")
    try:
        given = Window.parse(args.window) if args.window is not None else None
    except ValueError as exc:
        print(f"error: --window: {exc}", file=sys.stderr)
        return 2
    results, runs = [], []
    labels = run_labels(args.runs)
    csv_names = [f"{file_name(name)}.csv" for name in labels]
    for index, name in enumerate(csv_names):  # two labels that read alike as file names still get two files
        if csv_names.count(name) > 1:
            csv_names[index] = f"{name[:-4]}-{csv_names[:index + 1].count(name)}.csv"
    existing = [path for path in [*(([args.csv / name for name in csv_names]) if args.csv else []),
                                  *([args.json] if args.json else []),
                                  *([args.plots / name for name in PLOT_NAMES] if args.plots else [])]
                if path.exists()]
    if existing and not args.overwrite:
        print(f"error: {existing[0]} exists{f' (and {len(existing) - 1} more outputs)' if len(existing) > 1 else ''}"
              f"; nothing was written: choose another folder, or replace them with --overwrite", file=sys.stderr)
        return 2
    windows = []
    for path in args.runs:
        window, why = (given, "") if given is not None else default_window(path)
        if why:
            print(f"{path}: {why}", file=sys.stderr)
        windows.append(window)
        try:  # the figures in one streaming pass; the bag's metadata alone beside them
            result = summarise(resolve(path), window)
            run = bag_info(resolve(path))
        except (BagError, KeyError, OSError) as exc:
            text = str(exc).strip("'\"")  # a KeyError's message comes quoted
            print(f"error: {text}" if str(path) in text else f"error: {path}: {text}", file=sys.stderr)
            return 2
        runs.append(run)
        results.append(result)
    if args.compare and len(results) > 1:
        print(compare_table(results, labels, runs))
    else:
        for name, result, run in zip(labels, results, runs, strict=True):
            print(f"run: {name}\n" + extended_text(result) + "\n" + parameters_text(run) + "\n")
    if args.json:
        labelled = [dict(r, label=name) for r, name in zip(results, labels, strict=True)]
        args.json.write_text(json.dumps({"runs": labelled}, indent=2) + "\n")
    if args.csv or args.plots:  # these need the series themselves: read as columns, only those they draw
        runs = [read_run(resolve(path), fields=SERIES_FIELDS) for path in args.runs]
        runs = [run if window is None or window.whole else window.cut_run(run)
                for run, window in zip(runs, windows, strict=True)]
    if args.csv:
        for run, name in zip(runs, csv_names, strict=True):
            write_csv(run, args.csv, name[:-4])
    if args.plots:
        from .plots import plot_runs

        written = plot_runs(runs, labels, args.plots)
        print(f"wrote {len(written)} figures to {args.plots}")
    for result in results:
        if result["partial"]:
            print(f"warning: {result['path']} was read only in part: " + "; ".join(result["problems"]), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
