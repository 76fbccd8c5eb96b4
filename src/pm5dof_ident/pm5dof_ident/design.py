"""``scripts/pm5dof-identify design``: the excitation trajectory (``excitation.py``) designed and written as a
signal (``config/signals/identification.yaml``) and a scenario that plays it (``config/scenarios/
identification.yaml``), the condition number it reached printed against the paper's control signal's.
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

import numpy as np

from pm5dof_graph.params import ConfigError, config_dir, default_files
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import load_mechanism, load_plant
from pm5dof_trajectory.signals import load_signal

from .excitation import ExcitationProblem, Margins

PERIODS = 10  # a run of the scenario: this many periods (noise averages over them; the first is the transient's)


def _floats(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in np.ravel(values)) + "]"


def signal_text(design, command: str, reference: float) -> str:
    signal = design.signal
    return f"""# The excitation trajectory of dynamic identification (docs/identification.md): a finite Fourier
# series per coordinate (signal kind fourier: pm5dof_trajectory/fourier.py), at rest at t = 0 and at the end of
# each period.
# Its coefficients were chosen, for the condition number of the base regressor over a period within the
# machine's limits, by
#   {command}
# which reached {design.condition:.4g} (the paper's control signal over the same period: {reference:.4g}); the largest
# leg force of the model over a period is {design.peak_force:.4g} N, the fastest leg {design.peak_leg_speed:.3g} m/s.
/**:
  ros__parameters:
    signal:
      name: {signal.name}
      kind: fourier
      period: {signal.period!r}
      offset: {_floats(signal.offset)}
      sine: {_floats(signal.sine)}
      cosine: {_floats(signal.cosine)}
"""


def scenario_text(design, command: str, duration: float) -> str:
    return f"""# A run to identify the machine from (docs/identification.md): the excitation trajectory of
# config/signals/identification.yaml for {duration / design.signal.period:g} periods, with friction (identified with
# the rest) and without the cutting disturbance (a machine is identified in the air). Written by
#   {command}
/**:
  ros__parameters:
    scenario:
      name: identification
      signal: identification
      friction: true
      disturbance: false
      initial_pose: {_floats(design.signal.start())}   # the series' start (m, m, m, rad, rad)
      duration: {float(duration)!r}   # s: {duration / design.signal.period:g} periods
"""


def reference_condition(problem: ExcitationProblem) -> float:
    """The condition number of the paper's control signal (config/signals/control.yaml) over one period of the
    design, at the design's instants."""
    return problem.condition(load_signal("control").evaluate_many(problem.times))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="scripts/pm5dof-identify design", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--period", type=float, default=4.0, help="the series' period (s; default 4)")
    parser.add_argument("--harmonics", type=int, default=5, help="harmonics per coordinate (default 5)")
    parser.add_argument("--starts", type=int, default=3, help="random starts of the optimiser (default 3)")
    parser.add_argument("--iterations", type=int, default=60, help="SLSQP iterations per start (default 60)")
    parser.add_argument("--seed", type=int, default=0, help="the random starts' seed (default 0)")
    parser.add_argument("--periods", type=int, default=PERIODS,
                        help=f"the scenario's duration in periods (default {PERIODS})")
    parser.add_argument("--params-file", type=Path, action="append", default=[], dest="params_files",
                        metavar="FILE", help="the machine's model (mechanism, friction, force limit) after config/'s")
    parser.add_argument("--signal-out", type=Path, default=None,
                        help="where the signal goes (default config/signals/identification.yaml)")
    parser.add_argument("--scenario-out", type=Path, default=None,
                        help="where the scenario goes (default config/scenarios/identification.yaml)")
    args = parser.parse_args(argv)
    for name in ("period", "harmonics", "starts", "iterations", "periods"):
        if not getattr(args, name) > 0:
            parser.error(f"--{name} must be > 0, got {getattr(args, name)}")
    files = [*default_files(), *args.params_files]
    try:
        mechanism = Mechanism(*load_mechanism(files))
        friction, _, integrator = load_plant(files)
        problem = ExcitationProblem(mechanism, friction, integrator.force_limit, args.period, args.harmonics,
                                    margins=Margins())
    except (ConfigError, ValueError, OSError) as exc:
        print(f"pm5dof-identify design: {exc}", file=sys.stderr)
        return 2
    command = "scripts/pm5dof-identify design " + shlex.join(argv if argv is not None else sys.argv[1:])
    print(f"designing: {args.starts} starts x {args.iterations} SLSQP iterations, {args.harmonics} harmonics of "
          f"{args.period:g} s ...", flush=True)
    design = problem.design(starts=args.starts, iterations=args.iterations, seed=args.seed,
                            progress=lambda number, starts, condition: print(
                                f"  start {number} of {starts}: condition number {condition:.4g}", flush=True))
    reference = reference_condition(problem)
    signal_out = args.signal_out or config_dir() / "signals" / "identification.yaml"
    scenario_out = args.scenario_out or config_dir() / "scenarios" / "identification.yaml"
    signal_out.write_text(signal_text(design, command.strip(), reference))
    scenario_out.write_text(scenario_text(design, command.strip(), args.periods * args.period))
    print(f"condition number of the base regressor over a period: {design.condition:.4g} (its best random start: "
          f"{design.start_condition:.4g}; the paper's control signal: {reference:.4g})")
    print(f"largest leg force {design.peak_force:.4g} N, fastest leg {design.peak_leg_speed:.3g} m/s")
    print(f"wrote {signal_out} and {scenario_out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
