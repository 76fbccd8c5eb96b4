"""``scripts/pm5dof-identify``: the machine's model identified from its recorded runs.

    scripts/pm5dof-identify RUN [RUN ...] --out FILE.yaml [--validate RUN] [--report DIR]
                            [--estimator iv|wls|ols] [--friction shared|per-leg] [--forces applied|command]
                            [--cutoff HZ] [--decimation N] [--params-file FILE ...]
    scripts/pm5dof-identify design [...]        the excitation trajectory (--help there)

Each RUN is a run folder (or its bag, or an .mcap file) of the machine moving (``scripts/run.sh --scenario
identification`` records one). Only what a real machine gives is read: the measured legs, the forces applied (or
commanded), the FK estimate and the reference (docs/identification.md). The runs are fitted together; the result,
``FILE.yaml``, is a params file for the controller's model alone (``scripts/run.sh --params-file FILE.yaml``: the
plant stays the machine it is): the mechanism's masses and inertias and the friction coefficients, each with its
standard deviation, the base parameters they realise and the runs they came from. ``--validate RUN`` predicts the
forces of a run the fit did not see, with the identified model and with the nominal one (config/'s and the
``--params-file``s: Table 1 unless they say otherwise); ``--report DIR`` writes that comparison, the parameters
and plots.
"""
from __future__ import annotations

import argparse
import datetime
import shlex
import sys
from pathlib import Path

import numpy as np

from pm5dof_graph.params import ConfigError, default_files

from . import data, estimate
from .estimate import relative_rms
from .identify import FRICTION_MODES, Identification, Realised, node_model


def _arguments(argv):
    parser = argparse.ArgumentParser(prog="scripts/pm5dof-identify", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN", help="recorded runs to fit (folders or bags)")
    parser.add_argument("--out", type=Path, required=True, help="the params file to write (.yaml)")
    parser.add_argument("--validate", type=Path, metavar="RUN", help="a run to check the fit on (not fitted)")
    parser.add_argument("--report", type=Path, metavar="DIR", help="write the report (report.md, report.json, plots)")
    parser.add_argument("--estimator", choices=estimate.ESTIMATORS, default="iv",
                        help="iv (default: instrumental variables, unbiased under feedback), wls or ols")
    parser.add_argument("--friction", choices=FRICTION_MODES, default="shared",
                        help="friction coefficients shared by the legs (default; the model's form) or per leg")
    parser.add_argument("--forces", choices=data.FORCES, default="applied",
                        help="applied: joint_states' effort (default); command: the controller's command")
    parser.add_argument("--cutoff", type=float, default=data.CUTOFF,
                        help=f"the low-pass cut-off (Hz, default {data.CUTOFF:g})")
    parser.add_argument("--decimation", type=int, default=data.DECIMATION,
                        help=f"keep every N-th sample after filtering (default {data.DECIMATION})")
    parser.add_argument("--delay", default="auto", metavar="auto|N",
                        help=f"samples between a force and the measured motion it causes (the machine's latency): "
                             f"auto (default: the one of 0 .. {data.MAX_DELAY} that fits best) or a number")
    parser.add_argument("--params-file", type=Path, action="append", default=[], dest="params_files",
                        metavar="FILE", help="the nominal model after config/'s (geometry, what is not identified)")
    args = parser.parse_args(argv)
    if args.delay != "auto" and not (args.delay.isdigit() and int(args.delay) <= 100):
        parser.error(f"--delay must be auto or a whole number of samples from 0 to 100, got {args.delay!r}")
    if args.out.suffix not in (".yaml", ".yml"):
        parser.error(f"--out must be a .yaml params file, got {args.out}")
    if args.decimation < 1:
        parser.error(f"--decimation must be >= 1, got {args.decimation}")
    return args


def _samples(identification: Identification, run, args):
    """A run's samples, shifted by its latency (``--delay``: found, or given)."""
    print(f"reading {run} ...", flush=True)
    samples = identification.samples(run, args.forces, args.cutoff, args.decimation, args.delay)
    print(f"  {len(samples)} samples ({samples.times[-1]:.1f} s), latency {samples.delay} samples", flush=True)
    return samples


def _fit_inputs(identification: Identification, runs, args):
    parts = []
    for run in runs:
        samples = _samples(identification, run, args)
        parts.append((samples, data.stacked(samples, identification.leg_rows)))
    rows = np.concatenate([part[1][0] for part in parts])
    forces = np.concatenate([part[1][1] for part in parts])
    instruments = np.concatenate([part[1][2] for part in parts])
    return parts, rows, forces, instruments


def params_text(realised: Realised, result: estimate.Estimate, identification: Identification, command: str,
                runs, validation: dict | None) -> str:
    """The params file of an identification: the controller's model, each value with its standard deviation."""
    lines = [
        "# The machine's model, identified from its recordings by",
        f"#   {command}",
        f"# on {datetime.date.today().isoformat()}: estimator {result.estimator}, "
        f"friction {identification.friction_mode}, "
        f"{result.rows // 5} samples, condition number {result.condition:.4g}.",
        "# Runs fitted (each with the latency found between its forces and its motion): "
        + ", ".join(f"{run} ({delay} samples)" for run, delay in runs),
        "# For the controller's model only (scripts/run.sh --params-file THIS_FILE: the plant stays the machine).",
        "# The base parameters fitted (value +- one standard deviation):",
    ]
    for name, value, std in zip(result.names, result.values, result.std, strict=True):
        lines.append(f"#   {name:8s} = {value:.6g} +- {std:.2g}")
    if result.constrained:
        lines.append("# Held at physical consistency: " + "; ".join(result.constrained))
    if validation:
        lines.append(f"# On {validation['run']} (not fitted), relative RMS force error per leg: identified "
                     + ", ".join(f"{v:.3g}" for v in validation["identified"]) + "; nominal "
                     + ", ".join(f"{v:.3g}" for v in validation["nominal"]))
    lines.append("# Not identifiable from forces, kept at the nominal model's: e1 (m1 follows from m1 e1), the split "
                 "of J1 + J2 (Jc1 kept), the geometry.")
    lines += ["/**/controller:", "  ros__parameters:", "    mechanism:"]
    for name, value in realised.mechanism.items():
        lines.append(f"      {name}: {float(value)!r}   # +- {realised.std[name]:.2g}")
    lines.append("    friction:")
    if identification.friction_mode == "shared":
        for name in ("coulomb", "viscous"):
            lines.append(f"      {name}: {float(realised.friction[name])!r}   # +- {realised.std[name]:.2g}")
    else:  # the model's friction is one law for every leg: the legs' mean, each leg's value beside it
        for name in ("coulomb", "viscous"):
            legs = [realised.friction[f"{name}{i}"] for i in range(1, 6)]
            lines.append(f"      {name}: {float(np.mean(legs))!r}   # the legs' mean; per leg "
                         + ", ".join(f"{v:.4g} +- {realised.std[f'{name}{i}']:.2g}" for i, v in enumerate(legs, 1)))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["design"]:
        from .design import main as design_main

        return design_main(argv[1:])
    args = _arguments(argv)
    files = [*default_files(), *args.params_files]
    try:
        nominal, friction = node_model(files, "controller")  # the model the controller has now
        identification = Identification(nominal, friction.smoothing_velocity, args.friction)
        parts, rows, forces, instruments = _fit_inputs(identification, args.runs, args)
        result = estimate.solve(rows, forces, identification.names, args.estimator, instruments)
        result = estimate.consistent(result, rows, forces, nominal.parameters.e1)
        realised = identification.realise(result.values, result.covariance)
        validation = None
        if args.validate is not None:
            samples = _samples(identification, args.validate, args)
            valid_rows, valid_forces, _ = data.stacked(samples, identification.leg_rows)
            nominal_values = identification.values_of(nominal, friction)
            validation = {"run": str(args.validate),
                          "identified": relative_rms(valid_forces, valid_rows @ result.values).tolist(),
                          "nominal": relative_rms(valid_forces, valid_rows @ nominal_values).tolist(),
                          "samples": samples, "rows": valid_rows, "forces": valid_forces}
    except (data.DataError, estimate.ExcitationError, ConfigError, ValueError, OSError) as exc:
        print(f"pm5dof-identify: {exc}", file=sys.stderr)
        return 2
    command = "scripts/pm5dof-identify " + shlex.join(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    runs = [(run, part[0].delay) for run, part in zip(args.runs, parts, strict=True)]
    args.out.write_text(params_text(realised, result, identification, command, runs, validation))
    print(f"identified {len(result.names)} base parameters from {len(args.runs)} run(s), {result.rows // 5} samples "
          f"({result.estimator}); condition number {result.condition:.4g}; latency "
          + ", ".join(f"{delay}" for _, delay in runs) + " samples")
    for name, value, std in zip(result.names, result.values, result.std, strict=True):
        print(f"  {name:8s} {value:12.6g} +- {std:.2g}")
    if validation:
        print("validation on " + validation["run"] + ": relative RMS force error per leg, identified "
              + " ".join(f"{v:.3g}" for v in validation["identified"]) + "; nominal "
              + " ".join(f"{v:.3g}" for v in validation["nominal"]))
    if args.report is not None:
        from .report import write_report

        write_report(args.report, result, realised, identification, nominal, friction, validation, command)
        print(f"report: {args.report / 'report.md'}")
    print(f"wrote {args.out}: scripts/run.sh --params-file {args.out} gives it to the controller")
    return 0


if __name__ == "__main__":
    sys.exit(main())
