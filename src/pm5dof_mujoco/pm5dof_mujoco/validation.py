"""Validate the Lagrangian model against MuJoCo, as the paper does against ADAMS (section 4, Figs. 4-5).

    python -m pm5dof_mujoco.validation [--out results/mujoco] [--short]

Both models are driven side by side by the same loop at 1 kHz (the force held over each sample), each closed
through its own measurements (our plant's leg lengths from the state, MuJoCo's slide coordinates):
- holding forces: the leg forces that hold the mechanism at rest at several poses (ours W^-T G; MuJoCo's from
  its own statics: gravity balanced by the actuators and the loop constraints);
- the section 4 runs under joint PD (eq. 32): positioning and periodic motion, leg lengths and forces;
- a free motion: open-loop forces (holding plus sines) from a skewed pose, which moves all five coordinates
  and loads the S-P-R limb's revolute constraint.
Reported: max differences of leg lengths, task pose and forces, MuJoCo's constraint violation, the constraint
force on the revolute, and each model's wall time per simulated second. ``--short`` runs shortened versions
(what the test suite runs).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pm5dof_plant import Mechanism, Plant, load_plant
from pm5dof_plant.scenario import load_scenario

from .engine import MujocoPlant
from .mjcf import EngineSettings

# the poses of the holding-force comparison: home, the section 4 poses, the corners of the Table 2 region
SKEWED_POSE = (0.05, -0.04, -0.62, 0.15, -0.2)
RUNS = {  # name: (duration s, short duration s)
    "validation_positioning": (2.0, 0.3),
    "validation_periodic": (8.0, 0.5),
    "free_motion": (1.0, 0.3),
}


@dataclass
class Trace:
    """One model's run: per sample k the leg lengths, rates, pose and the force applied over [t_k, t_k+1)."""

    time: list = field(default_factory=list)
    lengths: list = field(default_factory=list)
    rates: list = field(default_factory=list)
    pose: list = field(default_factory=list)
    force: list = field(default_factory=list)
    violation: list = field(default_factory=list)
    revolute_force: list = field(default_factory=list)
    seconds: float = 0.0

    def arrays(self) -> dict:
        return {k: np.asarray(v) for k, v in self.__dict__.items() if isinstance(v, list)}


def _measure(plant) -> tuple[np.ndarray, np.ndarray]:
    return plant.measure()[:2]


def run_side_by_side(mechanism: Mechanism, q0, duration: float, force_of, settings: EngineSettings):
    """Drive our plant and MuJoCo from rest at q0; ``force_of(t, lengths, rates)`` gives each one's command."""
    _, _, integrator = load_plant()
    ours = Plant(mechanism, integrator, None, q0)
    theirs = MujocoPlant(mechanism, q0, integrator.sample_period, settings)
    revolute_rows = theirs.equality_rows(5)  # the revolute's second connect (the rows do not change: no contacts)
    traces = (Trace(), Trace())
    for _ in range(int(round(duration / integrator.sample_period))):
        for plant, trace in zip((ours, theirs), traces, strict=True):
            lengths, rates = _measure(plant)
            force = force_of(plant.time, lengths, rates)
            trace.time.append(plant.time)
            trace.lengths.append(lengths)
            trace.rates.append(rates)
            trace.pose.append(plant.q)
            trace.force.append(force)
            if plant is theirs:
                trace.violation.append(theirs.constraint_violation())
                # the constraint force of the last engine step (the revolute's second connect)
                trace.revolute_force.append(float(np.linalg.norm(theirs.data.efc_force[revolute_rows])))
            start = time.perf_counter()
            plant.step(force)
            trace.seconds += time.perf_counter() - start
    return traces


def joint_pd(mechanism: Mechanism, scenario_name: str):
    """The section 4 loop: joint PD (eq. 32) on the scenario's signal, gains from config/control.yaml."""
    from pm5dof_control.laws import Sample, load_control, make_law
    from pm5dof_trajectory import load_signal

    scenario = load_scenario(scenario_name)
    control = load_control()
    law = make_law("pd", mechanism, control.kp, control.kv, None)
    signal = load_signal(scenario.signal)

    def force_of(t, lengths, rates):
        q_d, qd_d, qdd_d = signal.evaluate(t)
        return law.compute(Sample(q_d, qd_d, qdd_d, lengths, rates))

    return scenario.initial_pose, force_of


def free_motion(mechanism: Mechanism):
    """Open loop: the holding forces of a skewed pose plus 20 N sines of different frequencies per leg."""
    q0 = np.array(SKEWED_POSE)
    holding = mechanism.holding_forces(q0)
    frequencies, phases = np.array([1.0, 2.0, 3.0, 1.5, 2.5]), np.arange(5.0)

    def force_of(t, lengths, rates):
        return holding + 20.0 * np.sin(2 * np.pi * frequencies * t + phases)

    return q0, force_of


def compare(traces) -> dict:
    ours, theirs = (t.arrays() for t in traces)
    simulated = len(ours["time"]) * (ours["time"][1] - ours["time"][0])
    return {
        "samples": len(ours["time"]),
        "max_leg_length_difference_m": float(np.max(np.abs(ours["lengths"] - theirs["lengths"]))),
        "max_leg_rate_difference_m_s": float(np.max(np.abs(ours["rates"] - theirs["rates"]))),
        "max_position_difference_m": float(np.max(np.abs(ours["pose"][:, :3] - theirs["pose"][:, :3]))),
        "max_angle_difference_rad": float(np.max(np.abs(ours["pose"][:, 3:] - theirs["pose"][:, 3:]))),
        "max_force_difference_N": float(np.max(np.abs(ours["force"] - theirs["force"]))),
        "max_force_N": float(np.max(np.abs(ours["force"]))),
        "max_leg_travel_m": float(np.max(np.ptp(ours["lengths"], axis=0))),
        "max_constraint_violation_m": float(np.max(theirs["violation"])),
        "max_revolute_constraint_force_N": float(np.max(theirs["revolute_force"])),
        "ours_seconds_per_simulated_second": traces[0].seconds / simulated,
        "mujoco_seconds_per_simulated_second": traces[1].seconds / simulated,
    }


def holding_poses(mechanism: Mechanism) -> dict:
    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    poses = {"home [0, 0, -0.6, 0, 0]": np.array([0.0, 0.0, -0.6, 0.0, 0.0]),
             "positioning target [0, 0, -0.55, 0, 0]": np.array([0.0, 0.0, -0.55, 0.0, 0.0]),
             "skewed " + str(list(SKEWED_POSE)): np.array(SKEWED_POSE),
             "region corner (lower)": lower.copy(), "region corner (upper)": upper.copy(),
             "region corner (mixed)": np.where(np.arange(5) % 2 == 0, lower, upper)}
    return poses


def compare_holding(mechanism: Mechanism, settings: EngineSettings) -> dict:
    engine = MujocoPlant(mechanism, holding_poses(mechanism)["home [0, 0, -0.6, 0, 0]"], settings=settings)
    result = {}
    for name, q in holding_poses(mechanism).items():
        ours = mechanism.holding_forces(q)
        theirs, residual = engine.holding_forces(q)
        result[name] = {"ours_N": ours.tolist(), "mujoco_N": theirs.tolist(),
                        "max_difference_N": float(np.max(np.abs(ours - theirs))), "statics_residual_N": residual}
    return result


def validate(mechanism: Mechanism | None = None, short: bool = False, settings: EngineSettings | None = None):
    """Everything the report shows: {"holding": ..., "runs": {name: metrics}}, and the traces for the plots."""
    mechanism = mechanism or Mechanism.from_config()
    settings = settings or EngineSettings()
    report = {"settings": settings.__dict__ | {"solref": list(settings.solref), "solimp": list(settings.solimp)},
              "holding": compare_holding(mechanism, settings), "runs": {}}
    traces = {}
    for name, (duration, short_duration) in RUNS.items():
        q0, force_of = free_motion(mechanism) if name == "free_motion" else joint_pd(mechanism, name)
        traces[name] = run_side_by_side(mechanism, q0, short_duration if short else duration, force_of, settings)
        report["runs"][name] = {"duration_s": short_duration if short else duration, **compare(traces[name])}
    return report, traces


def plot(traces, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(3, len(traces), figsize=(6 * len(traces), 9), squeeze=False)
    for column, (name, (ours, theirs)) in enumerate(traces.items()):
        ours, theirs = ours.arrays(), theirs.arrays()
        t = ours["time"]
        for leg in range(5):
            line, = axes[0][column].plot(t, ours["lengths"][:, leg], label=f"l{leg + 1} ours")
            axes[0][column].plot(t, theirs["lengths"][:, leg], "--", color=line.get_color(), label=f"l{leg + 1} MuJoCo")
            axes[1][column].plot(t, ours["force"][:, leg], color=line.get_color(), label=f"F{leg + 1} ours")
            axes[1][column].plot(t, theirs["force"][:, leg], "--", color=line.get_color())
            axes[2][column].semilogy(t, np.abs(ours["lengths"][:, leg] - theirs["lengths"][:, leg]) + 1e-16,
                                     color=line.get_color(), label=f"|dl{leg + 1}|")
        axes[0][column].set_title(name)
        axes[0][column].set_ylabel("leg length (m), ours solid, MuJoCo dashed")
        axes[1][column].set_ylabel("axial force (N)")
        axes[2][column].set_ylabel("|leg length difference| (m)")
        axes[2][column].set_xlabel("t (s)")
        axes[0][column].legend(fontsize=6, ncol=5)
        axes[2][column].legend(fontsize=6, ncol=5)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def markdown(report: dict, command: str) -> str:
    s = report["settings"]
    lines = ["# The dynamic model against MuJoCo (section 4's ADAMS check, with an open engine)", "",
             f"Command: `{command}`", "",
             f"MuJoCo model generated from `config/mechanism.yaml` by `pm5dof_mujoco.mjcf` (free end-effector, ball + "
             f"slide per limb, `connect` loop closures, two for the S-P-R limb), RK4 at {s['timestep']:g} s, equality "
             f"solref {s['solref']}, solimp {s['solimp']}, axial limb inertia {s['axial_inertia']:g} kg m^2. Our "
             "model: the plant of `pm5dof_plant` (RK4, 4 substeps per 1 ms sample). Both at 1 kHz with the force held, "
             "each closed through its own leg measurements. Figures: `legs_forces_differences.png`.", "",
             "## Holding forces (at rest)", "",
             "| pose | ours (N) | max difference to MuJoCo (N) | MuJoCo statics residual (N) |", "|---|---|---:|---:|"]
    for name, row in report["holding"].items():
        lines.append(f"| {name} | {np.array2string(np.array(row['ours_N']), precision=2)} | "
                     f"{row['max_difference_N']:.2e} | {row['statics_residual_N']:.1e} |")
    lines += ["", "## Motions", "",
              "| run | s | leg travel (m) | max \\|dL\\| (m) | max \\|dLdot\\| (m/s) | max \\|dx,dy,dz\\| (m) | "
              "max \\|dalpha,dbeta\\| (rad) | max \\|F\\| (N) | max \\|dF\\| (N) | constraint violation (m) | "
              "revolute constraint force (N) | ours s/s | MuJoCo s/s |", "|---|---:|" + "---:|" * 11]
    for name, r in report["runs"].items():
        lines.append(f"| {name} | {r['duration_s']:g} | {r['max_leg_travel_m']:.3f} | "
                     f"{r['max_leg_length_difference_m']:.1e} | {r['max_leg_rate_difference_m_s']:.1e} | "
                     f"{r['max_position_difference_m']:.1e} | {r['max_angle_difference_rad']:.1e} | "
                     f"{r['max_force_N']:.0f} | {r['max_force_difference_N']:.1e} | "
                     f"{r['max_constraint_violation_m']:.1e} | {r['max_revolute_constraint_force_N']:.2g} | "
                     f"{r['ours_seconds_per_simulated_second']:.3f} | {r['mujoco_seconds_per_simulated_second']:.3f} |")
    lines += ["", "s/s: wall seconds of stepping per simulated second (this machine, both in the same run). "
              "Targets: 1e-8 m in leg length over the section 4 runs, 1e-6 N in holding forces.", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pm5dof_mujoco.validation", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("results/mujoco"))
    parser.add_argument("--short", action="store_true", help="shortened runs (as in the test suite)")
    parser.add_argument("--axial-inertia", type=float, default=EngineSettings.axial_inertia,
                        help="kg m^2 about each limb axis in MuJoCo (the paper's model has none)")
    parser.add_argument("--timestep", type=float, default=EngineSettings.timestep,
                        help="MuJoCo's RK4 step (s); the constraints' time constant is two steps")
    args = parser.parse_args(argv)
    if args.axial_inertia <= 0 or args.timestep <= 0:
        parser.error("--axial-inertia and --timestep must be positive")
    settings = EngineSettings(axial_inertia=args.axial_inertia, timestep=args.timestep,
                              solref=(2 * args.timestep, EngineSettings.solref[1]))
    report, traces = validate(short=args.short, settings=settings)
    args.out.mkdir(parents=True, exist_ok=True)
    command = "python -m pm5dof_mujoco.validation" + (" --short" if args.short else "") + (
        f" --axial-inertia {args.axial_inertia:g}" if args.axial_inertia != EngineSettings.axial_inertia else "") + (
        f" --timestep {args.timestep:g}" if args.timestep != EngineSettings.timestep else "")
    text = markdown(report, command)
    (args.out / "README.md").write_text(text)
    (args.out / "metrics.json").write_text(json.dumps(report, indent=2) + "\n")
    plot(traces, args.out / "legs_forces_differences.png")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
