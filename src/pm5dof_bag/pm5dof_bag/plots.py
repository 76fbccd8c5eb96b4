"""Figures of recorded runs, after the paper's: tracking (Figs. 11a/12a), tracking errors (11b/12b), control
forces with a zoom window (13), the disturbance (10), the FK error, and the loop timing histogram."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from pm5dof_graph.topics import COORDINATES

UNITS = ("m", "m", "m", "rad", "rad")


def _series(run, name, field):
    data = run.by_name(name)
    order = np.argsort(data.fields["sample"]) if "sample" in data.fields else np.argsort(data.stamps)
    return data.stamps[order] / 1e9, data.fields[field][order]


def steady_range(t: np.ndarray, force: np.ndarray) -> tuple[float, float]:
    """The y range of the forces after the start-up transient (the first tenth of the run, at most 0.2 s), with
    a tenth of margin: the scale on which the steady forces show."""
    steady = force[t >= t[0] + min(0.2, 0.1 * (t[-1] - t[0]))]
    steady = steady if len(steady) else force
    low, high = float(np.min(steady)), float(np.max(steady))
    margin = 0.1 * (high - low) or 1.0
    return low - margin, high + margin


PLOT_NAMES = ("tracking.png", "tracking_error.png", "forces.png", "disturbance.png", "fk_error.png",
              "loop_timing.png")  # what plot_runs may write


def plot_runs(runs, labels, folder: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []

    def save(figure, name):
        path = folder / name
        figure.tight_layout()
        figure.savefig(path, dpi=110)
        plt.close(figure)
        written.append(path)

    # tracking of each coordinate against the leading signal
    figure, axes = plt.subplots(5, 1, figsize=(8, 10), sharex=True)
    t_ref, reference = _series(runs[0], "reference", "q")
    for i, axis in enumerate(axes):
        axis.plot(t_ref, reference[:, i], "k--", linewidth=1.2, label="LS (leading signal)")
        for run, label in zip(runs, labels, strict=True):
            t, q = _series(run, "truth", "q")
            axis.plot(t, q[:, i], linewidth=0.9, label=label)
        axis.set_ylabel(f"{COORDINATES[i]} ({UNITS[i]})")
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    save(figure, "tracking.png")

    # tracking errors
    figure, axes = plt.subplots(5, 1, figsize=(8, 10), sharex=True)
    for run, label in zip(runs, labels, strict=True):
        t, q = _series(run, "truth", "q")
        _, q_d = _series(run, "reference", "q")
        n = min(len(q), len(q_d))
        for i, axis in enumerate(axes):
            axis.plot(t[:n], q[:n, i] - q_d[:n, i], linewidth=0.8, label=label)
    for i, axis in enumerate(axes):
        axis.set_ylabel(f"e_{COORDINATES[i]} ({UNITS[i]})")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t (s)")
    save(figure, "tracking_error.png")

    # control forces, each run on the scale of its steady forces (a start-up peak off that scale is marked with
    # its value), and a zoom window, the same 50 ms for every run
    commanded = [_series(run, "command", "force") if run.has("command") else None for run in runs]
    ends = [t[-1] for t, _ in filter(None, commanded) if len(t)]
    zoom_start = 0.5 * min(ends) if ends else 0.0
    figure, axes = plt.subplots(len(runs), 2, figsize=(11, 2.6 * len(runs)), squeeze=False,
                                gridspec_kw={"width_ratios": [3, 1]})
    for row, (series, label) in enumerate(zip(commanded, labels, strict=True)):
        if series is None or not len(series[0]):
            continue
        t, force = series
        window = (t >= zoom_start) & (t <= zoom_start + 0.05)
        for leg in range(5):
            axes[row][0].plot(t, force[:, leg], linewidth=0.6, label=f"F{leg + 1}")
            axes[row][1].plot(t[window], force[window, leg], linewidth=0.8)
        low, high = steady_range(t, force)
        axes[row][0].set_ylim(low, high)
        peak = int(np.argmax(np.abs(force).max(axis=1)))
        value = force[peak][np.argmax(np.abs(force[peak]))]
        if not low <= value <= high:
            clipped = high if value > high else low
            axes[row][0].plot([t[peak]], [clipped], marker="^" if value > high else "v", color="red")
            axes[row][0].annotate(f"peak {value:.0f} N at t = {t[peak]:.3f} s (off scale)", (t[peak], clipped),
                                  xytext=(8, -12 if value > high else 4), textcoords="offset points", fontsize=7,
                                  color="red")
        axes[row][0].set_title(label, fontsize=9)
        axes[row][0].set_ylabel("F (N)")
        axes[row][1].set_title(f"zoom, {zoom_start:.2f}-{zoom_start + 0.05:.2f} s", fontsize=9)
        axes[row][1].set_xlabel("t (s)")
    axes[0][0].legend(fontsize=7, ncol=5)
    axes[-1][0].set_xlabel("t (s)")
    save(figure, "forces.png")

    # the disturbance over the first second
    if runs[0].has("plant_input"):
        figure, axis = plt.subplots(figsize=(8, 3))
        t, noise = _series(runs[0], "plant_input", "disturbance")
        first = t <= 1.0
        for i in range(3):
            axis.plot(t[first], noise[first, i], linewidth=0.5, label=f"N_{COORDINATES[i]}")
        axis.set_xlabel("t (s)")
        axis.set_ylabel("N (N)")
        axis.legend(fontsize=7)
        save(figure, "disturbance.png")

    # FK estimate error
    figure, axis = plt.subplots(figsize=(8, 3))
    for run, label in zip(runs, labels, strict=True):
        if run.has("estimate"):
            t, estimate = _series(run, "estimate", "q")
            _, truth = _series(run, "truth", "q")
            n = min(len(estimate), len(truth))
            axis.semilogy(t[:n], np.linalg.norm(estimate[:n, :3] - truth[:n, :3], axis=1) + 1e-18, linewidth=0.6,
                          label=label)
    axis.set_xlabel("t (s)")
    axis.set_ylabel("|position estimate error| (m)")
    axis.legend(fontsize=7)
    save(figure, "fk_error.png")

    # loop timing: the cycle between consecutive samples, wall clock
    figure, axis = plt.subplots(figsize=(8, 3))
    for run, label in zip(runs, labels, strict=True):
        data = run.by_name("leg_state")
        cycle = np.diff(np.sort(data.receive_times)) / 1e6
        if len(cycle):
            axis.hist(cycle, bins=100, range=(0, max(3.0, float(np.percentile(cycle, 99)))), histtype="step",
                      label=label)
    axis.set_xlabel("time between consecutive samples (ms, wall clock)")
    axis.set_ylabel("samples")
    axis.legend(fontsize=7)
    save(figure, "loop_timing.png")
    return written
