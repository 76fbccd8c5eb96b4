"""The results of a study over many runs (``scripts/pm5dof-study``): its table of points, the statistics over seeds,
the table ``scripts/pm5dof-analyze --study DIR`` prints (``main``), and its figures. Pure functions of the rows
of ``points.csv``.

A row is one point: its axes (controller, case, omega, seed, kp, kv, mismatch, fk, hardware, and any law
parameter the study varies, ``laws.<law>.<param>``: the values its run used), its status (``done`` or
``failed``), its metrics (``rms``, ``max``, ``settled_mean``, ... of the position error norm,
``pm5dof_study.point.error_metrics``) and, when it failed, its error.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from .spec import LAW_AXIS
from .spec import POINT_AXES as AXES  # the axes of a point, as the spec names them

NUMERIC_AXES = {"omega": float, "seed": int, "kp": float, "kv": float}
SUMMARISED = ("rms", "max", "settled_mean")  # the metrics whose spread over seeds the summary gives
CONFIDENCE = 0.95


def axes_of(rows: list[dict]) -> list[str]:
    """The axes of a study's rows: every point's, then the law parameters any row has (sorted)."""
    return [*AXES, *sorted({key for row in rows for key in row if key.startswith(LAW_AXIS)})]


def varying_axes(rows: list[dict]) -> list[str]:
    """The axes that take more than one value over ``rows``."""
    return [axis for axis in axes_of(rows) if len({repr(row.get(axis)) for row in rows}) > 1]


def write_points(rows: list[dict], path: Path) -> Path:
    metric_columns = sorted({key for row in rows for key in row.get("metrics", {})})
    axes = axes_of(rows)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["id", "status", *axes, *metric_columns, "error"])
        for row in rows:
            metrics = row.get("metrics", {})
            writer.writerow([row["id"], row["status"], *(_cell(row.get(axis)) for axis in axes),
                             *(_cell(metrics.get(column)) for column in metric_columns), row.get("error", "")])
    return path


def _cell(value):
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else value


class StudyFolderError(ValueError):
    """A study's output folder that cannot be read: which file, and what is wrong with it."""


REWRITE = "pm5dof-study SPEC --out DIR --resume writes it again from the points"


def read_points(path: Path) -> list[dict]:
    """The rows of a ``points.csv`` (axes and metrics converted back to numbers); StudyFolderError naming the file
    and what is wrong when it is damaged."""
    import io

    from pm5dof_graph.text_files import read_text

    text = read_text(path, "a study's points.csv", StudyFolderError)
    rows = []
    reader = csv.DictReader(io.StringIO(text, newline=""))
    missing = [column for column in ("id", "status", "error") if column not in (reader.fieldnames or [])]
    if missing:
        raise StudyFolderError(f"{path}: not a study's points.csv (no {', '.join(missing)} column); {REWRITE}")
    for number, record in enumerate(reader, 2):
        if None in record or any(value is None for value in record.values()):
            raise StudyFolderError(f"{path}, line {number}: not as many values as columns; {REWRITE}")
        try:
            row = _row(record)
        except ValueError as exc:
            raise StudyFolderError(f"{path}, line {number}: {exc}; {REWRITE}") from None
        rows.append(row)
    return rows


def _row(record: dict) -> dict:
    """One record of points.csv as a row: its axes and metrics as numbers (ValueError for an axis that is not)."""
    row = {"id": record.pop("id"), "status": record.pop("status"), "error": record.pop("error")}
    for axis in AXES:
        value = record.pop(axis, "ideal" if axis == "hardware" else "")  # a study before that axis
        try:
            row[axis] = NUMERIC_AXES[axis](float(value)) if axis in NUMERIC_AXES and value != "" else value
        except ValueError:
            raise ValueError(f"{axis} = {value!r} is not a number") from None
    for axis in [key for key in record if key.startswith(LAW_AXIS)]:  # a law parameter's: as its run had it
        value = record.pop(axis)
        row[axis] = float(value) if _is_number(value) else value
    row["metrics"] = {key: float(value) if _is_number(value) else value for key, value in record.items() if value != ""}
    return row


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def spread(values) -> dict:
    """Mean, sample standard deviation and the 95 % confidence interval of the mean (Student's t) of ``values``;
    with one value the deviation and the interval are None."""
    from scipy import stats

    values = np.asarray(values, dtype=float)
    n = len(values)
    mean = float(np.mean(values))
    if n < 2:
        return {"n": n, "mean": mean, "std": None, "ci95": None}
    std = float(np.std(values, ddof=1))
    half = float(stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1) * std / math.sqrt(n))
    low = mean - half
    # the metrics are error norms, never negative: a t interval reaching below 0 (few seeds, a wide spread) is
    # clipped at 0 and says so, rather than claiming a negative error is plausible
    clipped = bool(low < 0 <= np.min(values))
    return {"n": n, "mean": mean, "std": std, "ci95": [0.0 if clipped else low, mean + half], "clipped": clipped}


def group_key(row: dict, varying: list[str]) -> tuple:
    return tuple(row.get(axis) for axis in varying if axis != "seed")


def summarise(rows: list[dict]) -> dict:
    """Per group of points that differ only in their seed (per controller, case, omega, and mismatch or gains where
    the study varies them): how many ran and failed, and the spread of each of SUMMARISED over the seeds."""
    varying = varying_axes(rows)
    by = [axis for axis in varying if axis != "seed"]
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(group_key(row, varying), []).append(row)
    metrics = summarised_metrics(rows)
    summary = []
    for key, members in groups.items():
        done = [row for row in members if row["status"] == "done"]
        entry = {**dict(zip(by, key, strict=True)), "points": len(members), "done": len(done),
                 "failed": sum(row["status"] == "failed" for row in members)}
        fixed = {axis: members[0].get(axis) for axis in axes_of(rows) if axis not in by and axis != "seed"}
        entry["fixed"] = fixed
        for metric in metrics:
            entry[metric] = spread([row["metrics"][metric] for row in done]) if done else None
        summary.append(entry)
    return {"by": by, "varying": varying, "points": len(rows), "done": sum(row["status"] == "done" for row in rows),
            "failed": sum(row["status"] == "failed" for row in rows), "groups": summary, "metrics": metrics}


def summarised_metrics(rows: list[dict]) -> list[str]:
    """SUMMARISED, and an identification study's metrics where every point that ran has them
    (``pm5dof_study.identification``)."""
    from .identification import METRIC_SUFFIXES

    done = [row for row in rows if row["status"] == "done"]
    extra = [name for name in (done[0]["metrics"] if done else {})
             if name.endswith(METRIC_SUFFIXES) and all(name in row["metrics"] for row in done)]
    return [*SUMMARISED, *extra]


TIE = dict(rel_tol=1e-9, abs_tol=1e-15)  # results this close are equal: float rounding, not a difference (m)


def ranked(values: dict, order) -> str:
    """``values`` (controller -> metric) ranked best first: ``a < b``, and ``a = b`` for results equal to within
    ``TIE`` (two identical laws differ by rounding alone), the tied ones in ``order`` (the spec's)."""
    import math

    position = {name: index for index, name in enumerate(order)}
    names = sorted(values, key=lambda name: (values[name], position.get(name, len(position))))
    groups: list[list[str]] = []
    for name in names:
        if groups and math.isclose(values[name], values[groups[-1][0]], **TIE):
            groups[-1].append(name)
        else:
            groups.append([name])
    return " < ".join(" = ".join(sorted(group, key=lambda name: position.get(name, len(position))))
                      for group in groups)


def orderings(rows: list[dict], metric: str = "rms") -> list[dict]:
    """How the controllers rank by ``metric`` seed by seed: per group of points that differ only in their controller
    and seed, the count of seeds giving each ranking (best first; equal results tied: ``ranked``), over the seeds
    where every controller ran."""
    done = [row for row in rows if row["status"] == "done"]
    varying = varying_axes(done)
    if "controller" not in varying:
        return []
    by = [axis for axis in varying if axis not in ("controller", "seed")]
    controllers = list(dict.fromkeys(row["controller"] for row in done))
    groups: dict[tuple, dict] = {}
    for row in done:
        groups.setdefault(tuple(row.get(axis) for axis in by), {}).setdefault(row["seed"], {})[row["controller"]] = \
            row["metrics"][metric]
    result = []
    for key, seeds in groups.items():
        rankings: dict[str, int] = {}
        for values in seeds.values():
            if set(values) != set(controllers):
                continue
            ranking = ranked(values, controllers)
            rankings[ranking] = rankings.get(ranking, 0) + 1
        result.append({**dict(zip(by, key, strict=True)), "metric": metric, "seeds": sum(rankings.values()),
                       "rankings": dict(sorted(rankings.items(), key=lambda item: -item[1]))})
    return result


def format_table(summary: dict) -> str:
    """The summary as a markdown table: a row per group, mean +- std and the 95 % interval of each metric."""
    by = summary["by"]
    metrics = summary.get("metrics", SUMMARISED)
    header = [*by, "done", "failed", *(f"{metric}{' (m)' if metric in SUMMARISED else ''}: mean ± std [95 % CI]"
                                        for metric in metrics)]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(by) + "---:|" * (len(header) - len(by))]
    for group in summary["groups"]:
        cells = [_axis_text(axis, group[axis]) for axis in by]
        cells += [f"{group['done']}/{group['points']}", str(group["failed"])]
        for metric in metrics:
            s = group[metric]
            low = f"0 (clipped: n = {s['n']}, too few seeds)" if s and s.get("clipped") else \
                f"{s['ci95'][0]:.3e}" if s and s["ci95"] else ""
            cells.append("-" if s is None else f"{s['mean']:.3e}" if s["n"] < 2 else
                         f"{s['mean']:.3e} ± {s['std']:.1e} [{low}, {s['ci95'][1]:.3e}]")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _axis_text(axis: str, value) -> str:
    if value is None:  # the run has none (a signal without omega: a tool path, a Fourier series)
        return "-"
    if axis == "omega":
        return f"{value:.4g} (2π × {value / (2 * math.pi):.3g})"
    return f"{value:g}" if isinstance(value, float) else str(value)


def settle_text(settle, duration, given: bool = True) -> str:
    """Where the settled errors start, and why there when the spec did not say."""
    if settle is None:
        return "settled errors: from an unrecorded time (a study of an earlier version)"
    why = "" if given else f" (the spec gives no settle: min(1 s, duration / 2) of {duration:g} s)"
    return f"settled errors (settled_mean, settled_max) from t = {settle:g} s on{why}"


SUMMARY_KEYS = ("points", "done", "failed", "groups", "by")  # what the table needs of summary.json


def read_summary(folder: Path) -> dict:
    """A study's ``summary.json``, or StudyFolderError naming the file and what is wrong."""
    from pm5dof_graph.text_files import read_text

    path = folder / "summary.json"
    if not folder.is_dir() or not path.exists():
        raise StudyFolderError(f"{folder}: not a study's output folder (no summary.json): give the folder "
                               f"pm5dof-study wrote (runs/studies/<name>)")
    text = read_text(path, "a study's summary.json", StudyFolderError)
    try:
        summary = json.loads(text)
    except ValueError as exc:
        raise StudyFolderError(f"{path}: not JSON ({exc}); {REWRITE}") from None
    if not isinstance(summary, dict):
        raise StudyFolderError(f"{path}: not a study's summary (a JSON object); {REWRITE}")
    missing = [key for key in SUMMARY_KEYS if key not in summary]
    wrong = [key for key in ("points", "done", "failed") if key in summary
             and (isinstance(summary[key], bool) or not isinstance(summary[key], int))]
    if missing or wrong or not isinstance(summary.get("groups"), list):
        what = f"no {', '.join(missing)}" if missing else (f"{wrong[0]} = {summary[wrong[0]]!r} is not a count"
                                                            if wrong else "groups is not a list")
        raise StudyFolderError(f"{path}: not a study's summary ({what}); {REWRITE}")
    return summary


def study_text(folder: Path) -> str:
    """What ``pm5dof-analyze --study DIR`` prints: the study's points, failures and its table."""
    summary = read_summary(folder)
    failed = [row for row in read_points(folder / "points.csv") if row["status"] != "done"]
    lines = [f"study {summary.get('name', folder.name)}: {summary['points']} points, {summary['done']} done, "
             f"{summary['failed']} failed "
             f"({summary.get('layout', '?')} layout, {summary.get('duration', '?')} s each)",
             settle_text(summary.get("settle"), summary.get("duration"), summary.get("settle_given", True))]
    fixed = summary["groups"][0]["fixed"] if summary["groups"] else {}
    if fixed:
        lines.append("fixed: " + ", ".join(f"{axis} {_axis_text(axis, value)}" for axis, value in fixed.items()))
    lines += ["", format_table(summary)]
    rankings = summary.get("orderings") or []
    if rankings:
        lines += ["", "the controllers ranked by RMS position error, seed by seed (best first):"]
    for group in rankings:
        where = ", ".join(f"{axis} {_axis_text(axis, group[axis])}" for axis in group
                          if axis not in ("metric", "seeds", "rankings"))
        counts = "; ".join(f"{ranking} in {count} of {group['seeds']}" for ranking, count in group["rankings"].items())
        counts = counts or "no seed where every controller's point ran (see the failed points)"
        lines.append(f"  {where or 'all'}: {counts}")
    for row in failed:
        lines.append(f"failed {row['id']}: {row['error']}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- figures
def plot_study(rows: list[dict], folder: Path, metric: str = "settled_mean") -> list[Path]:
    """The figures that the study's axes allow: error against omega with 95 % bands (omega varies), the error's
    distribution per controller (seeds vary), and the sensitivity to mismatch and to the sensors and drives (the
    mismatch, the hardware varies)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [row for row in rows if row["status"] == "done"]
    if not done:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    varying = varying_axes(done)
    cases = sorted({row["case"] for row in done})
    controllers = list(dict.fromkeys(row["controller"] for row in done))  # the spec's order
    written = []

    def save(figure, name: str) -> None:
        figure.tight_layout()
        written.append(folder / name)
        figure.savefig(written[-1], dpi=110)
        plt.close(figure)

    label = {"settled_mean": "mean position error after settling (m)", "rms": "RMS position error (m)"}[metric]

    def groups(**fixed):
        selected = [row for row in done if all(row[axis] == value for axis, value in fixed.items())]
        return selected

    if "omega" in varying:
        figure, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 4), squeeze=False)
        for axis, case in zip(axes[0], cases, strict=True):
            for controller in controllers:
                omegas = sorted({row["omega"] for row in groups(case=case, controller=controller)})
                stats = [spread([row["metrics"][metric] for row in groups(case=case, controller=controller,
                                                                            omega=omega)]) for omega in omegas]
                means = np.array([s["mean"] for s in stats])
                axis.semilogy(omegas, means, "o-", label=controller)
                low = np.array([s["ci95"][0] if s["ci95"] else np.nan for s in stats])
                high = np.array([s["ci95"][1] if s["ci95"] else np.nan for s in stats])
                if np.isfinite(low).all():
                    axis.fill_between(omegas, np.maximum(low, means * 1e-3), high, alpha=0.25)
            axis.set_title(f"{case}: mean over seeds, 95 % band")
            axis.set_xlabel("omega (rad/s)")
            axis.set_ylabel(label)
            axis.legend()
        save(figure, "error_vs_omega.png")
    if "seed" in varying:
        figure, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 4), squeeze=False)
        for axis, case in zip(axes[0], cases, strict=True):
            data = [[row["metrics"]["rms"] for row in groups(case=case, controller=c)] for c in controllers]
            axis.boxplot(data, tick_labels=controllers)
            axis.set_yscale("log")
            axis.set_title(f"{case}: RMS position error over seeds")
            axis.set_ylabel("RMS position error (m)")
        save(figure, "error_distributions.png")
    for named, title in (("mismatch", "model mismatch"), ("hardware", "sensors and drives")):
        if named not in varying:
            continue
        mismatches = list(dict.fromkeys(row[named] for row in rows))  # a name whose points all failed: no bar
        figure, axes = plt.subplots(1, len(cases), figsize=(max(7, 0.9 * len(mismatches)) * len(cases), 4),
                                    squeeze=False)
        width = 0.8 / len(controllers)
        for axis, case in zip(axes[0], cases, strict=True):
            for j, controller in enumerate(controllers):
                stats = [spread([row["metrics"][metric] for row in groups(case=case, controller=controller,
                                                                            **{named: m})] or [math.nan])
                         for m in mismatches]
                means = np.array([s["mean"] for s in stats])
                errors = np.array([[s["mean"] - s["ci95"][0], s["ci95"][1] - s["mean"]] if s["ci95"] else [0, 0]
                                   for s in stats]).T
                axis.bar(np.arange(len(mismatches)) + j * width, means, width,
                         yerr=np.nan_to_num(errors), label=controller)
            axis.set_xticks(np.arange(len(mismatches)) + width * (len(controllers) - 1) / 2, mismatches,
                            rotation=30, ha="right")
            axis.set_yscale("log")
            axis.set_title(f"{case}: {title}")
            axis.set_ylabel(label)
            axis.legend()
        save(figure, f"{named}.png")
    return written


def main(argv=None) -> int:
    """``scripts/pm5dof-analyze --study DIR`` (or ``python -m pm5dof_study.results --study DIR``): the table of a
    study's output folder."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(prog="pm5dof-analyze --study", description=main.__doc__)
    parser.add_argument("--study", type=Path, metavar="DIR", required=True, help="a study's output folder")
    args = parser.parse_args(argv)
    try:
        print(study_text(args.study))
    except StudyFolderError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (OSError, ValueError, KeyError) as exc:
        print(f"error: {args.study}: not a study's output folder with points.csv and summary.json ({exc})",
              file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
