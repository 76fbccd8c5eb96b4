"""The identification's report (``scripts/pm5dof-identify ... --report DIR``): ``report.md`` and ``report.json``
(the base parameters with their standard deviations against the nominal model's, the mechanism values they
realise, the condition number; on the validation run, each leg's relative RMS force error of the identified and of
the nominal model), ``forces.png`` (measured against predicted leg forces over the validation run) and
``parameters.png`` (each base parameter as a ratio to the nominal one, with its two-sigma bar)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def _table(header, rows) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return lines


def write_report(folder: Path, result, realised, identification, nominal, friction, validation, command) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    nominal_values = identification.values_of(nominal, friction)
    nominal_table1 = {name: getattr(nominal.parameters, name) for name in realised.mechanism}
    nominal_table1.update(coulomb=friction.coulomb, viscous=friction.viscous)
    expressions = dict(zip(identification.base.names, identification.base.expressions, strict=True))
    summary = {
        "command": command, "estimator": result.estimator, "friction": identification.friction_mode,
        "samples": result.rows // 5, "condition_number": result.condition, "constrained": list(result.constrained),
        "base_parameters": [{"name": n, "expression": expressions.get(n, n), "value": float(v), "std": float(s),
                             "nominal": float(t)}
                            for n, v, s, t in zip(result.names, result.values, result.std, nominal_values,
                                                  strict=True)],
        "mechanism": {name: {"value": float(value), "std": float(realised.std[name]),
                             "nominal": float(nominal_table1.get(name, np.nan))}
                      for name, value in {**realised.mechanism, **realised.friction}.items()},
        "leg_residual_std": result.leg_residual_std.tolist(),
    }
    lines = ["# Identification report", "", f"`{command}`", "",
             f"Estimator {result.estimator}, friction {identification.friction_mode}, {result.rows // 5} samples, "
             f"condition number of the scaled base regressor {result.condition:.4g}.", ""]
    if result.constrained:
        lines += ["Held at physical consistency: " + "; ".join(result.constrained) + ".", ""]
    lines += ["## Base parameters", ""]
    lines += _table(("parameter", "in Table 1's symbols", "identified", "std", "std (%)", "nominal"),
                    [(row["name"], row["expression"], f"{row['value']:.6g}", f"{row['std']:.2g}",
                      f"{100 * row['std'] / abs(row['value']):.2g}" if row["value"] else "-", f"{row['nominal']:.6g}")
                     for row in summary["base_parameters"]])
    lines += ["", "## The mechanism values they realise", ""]
    lines += _table(("value", "identified", "std", "nominal"),
                    [(name, f"{entry['value']:.6g}", f"{entry['std']:.2g}", f"{entry['nominal']:.6g}")
                     for name, entry in summary["mechanism"].items()])
    if validation:
        summary["validation"] = {"run": validation["run"], "identified": validation["identified"],
                                 "nominal": validation["nominal"]}
        lines += ["", f"## Validation on {validation['run']} (not fitted)", "",
                  "Relative RMS error of the predicted leg forces, RMS(F - F_predicted) / RMS(F):", ""]
        lines += _table(("model", *(f"leg {i}" for i in range(1, 6))),
                        [("identified", *(f"{v:.4f}" for v in validation["identified"])),
                         ("nominal", *(f"{v:.4f}" for v in validation["nominal"]))])
        _forces_plot(folder / "forces.png", validation, result.values, nominal_values)
        lines += ["", "![forces](forces.png)"]
    _parameters_plot(folder / "parameters.png", result, nominal_values)
    lines += ["", "![parameters](parameters.png)", ""]
    (folder / "report.md").write_text("\n".join(lines))
    (folder / "report.json").write_text(json.dumps(summary, indent=2) + "\n")


def _forces_plot(path: Path, validation, identified, nominal) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, forces, samples = validation["rows"], validation["forces"], validation["samples"]
    count = len(forces) // 5
    times = np.arange(count) * samples.decimation * samples.sample_period
    measured = forces.reshape(count, 5)
    figure, axes = plt.subplots(5, 1, sharex=True, figsize=(9, 10))
    for leg, axis in enumerate(axes):
        axis.plot(times, measured[:, leg], color="black", lw=1.2, label="measured")
        axis.plot(times, (rows @ identified).reshape(count, 5)[:, leg], lw=0.9, label="identified")
        axis.plot(times, (rows @ nominal).reshape(count, 5)[:, leg], lw=0.9, ls="--", label="nominal")
        axis.set_ylabel(f"F{leg + 1} (N)")
    axes[0].legend(loc="upper right", ncol=3)
    axes[-1].set_xlabel("t (s, after the filter's edge)")
    figure.suptitle("Leg forces on the validation run")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def _parameters_plot(path: Path, result, nominal) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ratio = result.values / np.where(nominal != 0, nominal, np.nan)
    bars = 2 * result.std / np.abs(np.where(nominal != 0, nominal, np.nan))
    figure, axis = plt.subplots(figsize=(9, 4))
    positions = np.arange(len(result.names))
    axis.bar(positions, ratio, yerr=bars, capsize=3, color="tab:blue")
    axis.axhline(1.0, color="black", lw=0.8)
    axis.set_xticks(positions, result.names, rotation=45, ha="right")
    axis.set_ylabel("identified / nominal (2 sigma bars)")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
