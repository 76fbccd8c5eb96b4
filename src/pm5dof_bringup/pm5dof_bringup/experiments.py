"""The paper's experiments, each one command: real runs of the node graph, recorded, analysed, tabulated.

    python -m pm5dof_bringup.experiments validation   # section 4, Figs. 4-5: positioning and periodic, joint PD
    python -m pm5dof_bringup.experiments control      # section 5.3, Figs. 11-13: cases 1 and 2, three controllers
    python -m pm5dof_bringup.experiments sweep        # Fig. 14: error against omega, feedforward vs computed torque
    python -m pm5dof_bringup.experiments fk           # section 5.1: Table 3 accuracy and Fig. 8 timing
    python -m pm5dof_bringup.experiments mujoco       # section 4's ADAMS check with MuJoCo (pm5dof_mujoco.validation)
    python -m pm5dof_bringup.experiments identification  # a machine that is not Table 1 identified, the loop closed
    python -m pm5dof_bringup.experiments all
Options: --out DIR (default results/), --duration S, --separate (one process per node; default: the composed
graph, which gives the same messages in lockstep and is faster). Each experiment writes
``<out>/<experiment>/README.md`` (the tables and the command), PNG figures, ``metrics.json``; the bags go to
``<out>/<experiment>/runs/`` (not kept in git).
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from pm5dof_bag.analyze import compare_table
from pm5dof_bag.metrics import aligned, summary
from pm5dof_bag.plots import plot_runs
from pm5dof_bag.reader import BagError, read_run
from pm5dof_bringup.launch import git_commit
from pm5dof_graph.params import DURATION
from pm5dof_loop.graph import PLANT

CONTROLLERS = ("pd", "feedforward", "computed_torque")
SWEEP_MULTIPLES = (1.0, 1.5, 2.0, 2.5)  # omega / (2 pi); why: the sweep's README


def run(out: Path, args, *arguments: str):
    """One recorded run through the launcher; returns its Run (raises with the launcher's output on failure).

    A run already in ``out`` is reused only when it is the same run (``reuse_problem``); otherwise it is removed
    and run again, so a killed, failed or outdated run never feeds the figures."""
    arguments = [*arguments, *([] if args.separate else ["--composed"])]
    if out.exists():
        recorded, problem = reusable(out, arguments)
        if recorded is not None:
            return recorded
        print(f"rerunning {out}: {problem}", file=sys.stderr)
        shutil.rmtree(out)
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), *arguments]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"run {out} failed:\n{result.stdout[-2000:]}\n{result.stderr[-2000:]}")
    return read_run(out / "bag")


def reusable(out: Path, arguments: list[str]):
    """(the run in ``out``, None) if it can stand for a new one with ``arguments``: its ``run.json`` names this
    commit (a clean tree's), the same launcher arguments, and its bag is complete; else (None, why not)."""
    try:
        info = json.loads((out / "run.json").read_text())
    except (OSError, ValueError) as exc:
        return None, f"no readable run.json ({exc})"
    commit = git_commit()
    if commit.endswith("-dirty") or commit == "unknown":
        return None, f"the working tree's code is not a commit ({commit})"
    if info.get("git_commit") != commit:
        return None, f"recorded at commit {info.get('git_commit')}, the code is at {commit}"
    if info.get("arguments") != arguments:
        return None, f"recorded with arguments {info.get('arguments')}, asked for {arguments}"
    try:
        recorded = read_run(out / "bag")
    except BagError as exc:
        return None, f"its bag is not readable ({exc})"
    if recorded.partial:
        return None, "its bag is incomplete: " + "; ".join(recorded.problems)
    return recorded, None


def reuse_problem(out: Path, arguments: list[str]) -> str | None:
    """None if the run in ``out`` can be reused (``reusable``), else why not."""
    return reusable(out, arguments)[1]


def command_line(experiment: str, args) -> str:
    extra = (f" --duration {args.duration:g}" if args.duration else "") + (" --separate" if args.separate else "")
    if experiment == "fk":
        extra = ""
    return f"python -m pm5dof_bringup.experiments {experiment}{extra}"


def legs_figure(runs, labels, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, len(runs), figsize=(6 * len(runs), 6), squeeze=False)
    for column, (run_, label) in enumerate(zip(runs, labels, strict=True)):
        legs = run_.by_name("leg_state")
        order = np.argsort(legs.fields["sample"])
        t = legs.stamps[order] / 1e9
        command = run_.by_name("command")
        corder = np.argsort(command.fields["sample"])
        for leg in range(5):
            axes[0][column].plot(t, legs.fields["length"][order, leg], label=f"l{leg + 1}")
            axes[1][column].plot(command.stamps[corder] / 1e9, command.fields["force"][corder, leg],
                                 label=f"F{leg + 1}")
        axes[0][column].set_title(label)
        axes[0][column].set_ylabel("leg length (m)")
        axes[1][column].set_ylabel("axial force (N)")
        axes[1][column].set_xlabel("t (s)")
        axes[0][column].legend(fontsize=7, ncol=5)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def validation(args) -> str:
    folder = args.out / "validation"
    runs, labels = [], []
    for scenario, duration in (("validation_positioning", 2.0), ("validation_periodic", 8.0)):
        runs.append(run(folder / "runs" / scenario, args, "--scenario", scenario, "--controller", "pd",
                        "--duration", str(args.duration or duration)))
        labels.append(scenario)
    legs_figure(runs, labels, folder / "legs_and_forces.png")
    results = [summary(r) for r in runs]
    rows = ["| run | final leg lengths (m) | final forces (N) | holding forces at the target (N) | max |z error| (m) |",
            "|---|---|---|---|---:|"]
    from pm5dof_plant import Mechanism

    mechanism = Mechanism.from_config()
    for run_, label, result in zip(runs, labels, results, strict=True):
        legs, command = run_.by_name("leg_state"), run_.by_name("command")
        last_legs = legs.fields["length"][np.argmax(legs.fields["sample"])]
        last_force = command.fields["force"][np.argmax(command.fields["sample"])]
        target = run_.by_name("reference").fields["q"][np.argmax(run_.by_name("reference").fields["sample"])]
        holding = mechanism.holding_forces(target)
        rows.append(f"| {label} | {np.array2string(last_legs, precision=4)} | "
                    f"{np.array2string(last_force, precision=1)} | "
                    f"{np.array2string(holding, precision=1)} | {result['tracking']['z']['max']:.3e} |")
    text = ("# Section 4: the dynamic model under joint PD (Figs. 4-5)\n\n"
            f"Command: `{command_line('validation', args)}`\n\n"
            "Joint PD (eq. 32, Kp = 20000, Kv = 400) at 1 kHz, ideal actuation (no friction, no disturbance). "
            "Positioning to [0, 0, -0.55, 0, 0] from rest at [0, 0, -0.6, 0, 0]; "
            "periodic z = -0.6 + 0.05 sin(pi t / 2). "
            "Leg lengths and axial forces over time: `legs_and_forces.png` (the paper's Figs. 4 and 5 show the same "
            "quantities from its Runge-Kutta solution and ADAMS). At rest the PD forces converge to the holding "
            "forces W^-T G of the model, which is what a steady joint PD must deliver:\n\n" + "\n".join(rows) + "\n")
    (folder / "README.md").write_text(text)
    (folder / "metrics.json").write_text(json.dumps(dict(zip(labels, results, strict=True)), indent=2) + "\n")
    return text


def control(args) -> str:
    folder = args.out / "control"
    parts = [("# Section 5.3: three controllers, cases 1 and 2 (Figs. 11-13)\n\n"
              f"Command: `{command_line('control', args)}`\n\n"
              "The section 5.3 trajectory (omega = 2 pi), Kp = 20000, Kv = 400; case 1 friction, case 2 friction and "
              "the cutting disturbance of eq. 35. Computed torque takes its feedback from the FK node: the network "
              "(`dnn`, the default; Newton's method answers the samples it flags). Figures per case: "
              "`caseK/tracking.png` (11a/12a), `caseK/tracking_error.png` (11b/12b), `caseK/forces.png` (13), "
              "`caseK/disturbance.png` (10), `caseK/fk_error.png`, `caseK/loop_timing.png`.\n")]
    metrics = {}
    for case in ("case1", "case2"):
        runs = [run(folder / "runs" / f"{case}_{c}", args, "--scenario", case, "--controller", c,
                    "--duration", str(args.duration or DURATION.default)) for c in CONTROLLERS]
        results = [summary(r) for r in runs]
        plot_runs(runs, list(CONTROLLERS), folder / case)
        parts.append(f"\n## {case}\n\n" + compare_table(results, list(CONTROLLERS)) + "\n")
        metrics[case] = dict(zip(CONTROLLERS, results, strict=True))
    text = "".join(parts)
    (folder / "README.md").write_text(text)
    (folder / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return text


def settled_mean_error(run_, after: float = 1.0) -> float:
    """Mean of the position error norm from ``after`` seconds on (past the start-up transient)."""
    samples, q, q_d = aligned(run_, "truth", "q", "reference", "q")
    keep = samples * run_.custom_data["parameters"][PLANT]["integrator.sample_period"] >= after
    return float(np.mean(np.linalg.norm((q - q_d)[keep, :3], axis=1)))


def sweep(args) -> str:
    folder = args.out / "sweep"
    table = ["| case | omega (rad/s) | feedforward mean position error (m) | computed torque mean position error (m) |",
             "|---|---:|---:|---:|"]
    data = {}
    for case in ("case1", "case2"):
        for multiple in SWEEP_MULTIPLES:
            omega = 2 * math.pi * multiple
            row = {}
            for controller in ("feedforward", "computed_torque"):
                run_ = run(folder / "runs" / f"{case}_{controller}_{multiple:g}", args, "--scenario", case,
                           "--controller", controller, "--omega", repr(omega), "--duration", str(args.duration or 3.0))
                row[controller] = settled_mean_error(run_)
            data.setdefault(case, []).append((omega, row["feedforward"], row["computed_torque"]))
            table.append(f"| {case} | {omega:.3f} | {row['feedforward']:.4e} | {row['computed_torque']:.4e} |")
    growth = ["| case | controller | error growth rate d(mean error)/d(omega), low to high omega (m per rad/s) |",
              "|---|---|---|"]
    for case, rows in data.items():
        omegas = np.array([r[0] for r in rows])
        for index, controller in ((1, "feedforward"), (2, "computed_torque")):
            errors = np.array([r[index] for r in rows])
            rates = np.diff(errors) / np.diff(omegas)
            growth.append(f"| {case} | {controller} | " + ", ".join(f"{v:.2e}" for v in rates) + " |")
    _sweep_figure(data, folder / "sweep.png")
    text = ("# Fig. 14: mean position error against the signal's speed\n\n"
            f"Command: `{command_line('sweep', args)}`\n\n"
            f"omega = 2 pi x {', '.join(f'{m:g}' for m in SWEEP_MULTIPLES)} rad/s. "
            "Why these: the paper does not list its "
            "omegas. The signal's amplitude does not change with omega (it stays in the Table 2 region), its velocity "
            "grows with omega and its acceleration with omega^2. The plant starts at rest on the signal's pose while "
            "the signal moves at 0.1 omega m/s; at 6 pi the start-up commands of computed torque exceed the 20 kN "
            "force limit, the plant refuses them (holding the last accepted one) and the run never recovers, so the "
            "sweep stops at 5 pi. The error is the mean of the position error norm from t = 1 s to the end of each "
            "3 s run (past the start-up transient).\n\n"
            + "\n".join(table) + "\n\n" + "\n".join(growth) + "\n\nFigure: `sweep.png`.\n")
    (folder / "README.md").write_text(text)
    (folder / "metrics.json").write_text(json.dumps(data, indent=2) + "\n")
    return text


def _sweep_figure(data, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(data), figsize=(6 * len(data), 4), squeeze=False)
    for axis, (case, rows) in zip(axes[0], data.items(), strict=True):
        omegas = [r[0] for r in rows]
        axis.semilogy(omegas, [r[1] for r in rows], "o-", label="feedforward")
        axis.semilogy(omegas, [r[2] for r in rows], "s-", label="computed torque")
        axis.set_title(case)
        axis.set_xlabel("omega (rad/s)")
        axis.set_ylabel("mean position error (m)")
        axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def fk(args) -> str:
    """Section 5.1: FK accuracy in Table 3's format and timing along the Fig. 8 motion (the repo's benchmarks)."""
    from pm5dof_graph.params import config_dir

    folder = args.out / "fk"
    benchmarks = config_dir().parent / "benchmarks"
    outputs = [f"`python benchmarks/{script}`\n\n"
               f"{_tool_output([sys.executable, str(benchmarks / script)], script).strip()}\n"
               for script in ("fk_accuracy.py", "fk_speed.py")]
    text = ("# Section 5.1: forward kinematics (Table 3, Fig. 8)\n\n"
            f"Command: `{command_line('fk', args)}`, which runs:\n\n" + "\n".join(outputs))
    readme = folder / "README.md"
    readme.write_text(with_kept_sections(text, readme.read_text() if readme.exists() else ""))
    return text


def with_kept_sections(generated: str, previous: str) -> str:
    """A generated README followed by the hand-written sections of the one it replaces: everything of
    ``previous`` from its first ``## `` heading on (the generated part has none), e.g. what the trial model
    files beside it are, so that rerunning an experiment does not erase them."""
    start = previous.find("\n## ")
    return generated if start < 0 else generated.rstrip("\n") + "\n" + previous[start:]


def mujoco(args) -> str:
    """The model against MuJoCo: ``python -m pm5dof_mujoco.validation --out <out>/mujoco``."""
    return _tool_output([sys.executable, "-m", "pm5dof_mujoco.validation", "--out", str(args.out / "mujoco")],
                        "pm5dof_mujoco.validation")


def _tool_output(command: list[str], name: str) -> str:
    """The standard output of a report command (raises with its error output when it fails)."""
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"{name} failed:\n{result.stderr[-2000:]}")
    return result.stdout


def settled_rms(run_, after: float = 1.0) -> float:
    """RMS of the position error norm from ``after`` seconds on (past the start-up transient)."""
    samples, q, q_d = aligned(run_, "truth", "q", "reference", "q")
    keep = samples * run_.custom_data["parameters"][PLANT]["integrator.sample_period"] >= after
    return float(np.sqrt(np.mean(np.sum((q - q_d)[keep, :3] ** 2, axis=1))))


IDENTIFICATION_MACHINES = {  # name: (the plant's files, the identification run's controller, the loop's scenario)
    "ideal": (("machine.yaml",), "computed_torque", "case2"),
    "sensors": (("machine.yaml", "sensors.yaml"), "pd", "machine"),
}


def identification(args) -> str:
    """A machine that is not Table 1 (examples/identification/machine.yaml), with ideal sensors and with the machine
    scenario's: its identification run, the model identified from it (checked on a run it did not see), and
    computed torque with Table 1's model, the identified one and the true one."""
    from pm5dof_graph.params import config_dir
    from pm5dof_ident import cli

    folder = args.out / "identification"
    examples = config_dir().parent / "examples" / "identification"
    truth = folder / "true_model.yaml"
    truth.write_text("# The machine's true values, for the controller (examples/identification/machine.yaml's)\n"
                     + (examples / "machine.yaml").read_text().replace("/**/plant:", "/**/controller:"))
    rows, metrics, fitted = [], {}, {}
    for machine, (files, controller, scenario) in IDENTIFICATION_MACHINES.items():
        plant = [argument for name in files for argument in ("--params-file", str(examples / name))]
        fit = folder / "runs" / f"{machine}_fit"
        check = folder / "runs" / f"{machine}_check"
        run(fit, args, "--scenario", "identification", "--controller", controller, *plant)
        run(check, args, "--scenario", "case1", "--controller", controller, "--duration", "10.0", *plant)
        identified = folder / f"identified_{machine}.yaml"
        code = cli.main([str(fit), "--out", str(identified), "--validate", str(check),
                         "--report", str(folder / f"report_{machine}")])
        if code != 0:
            raise RuntimeError(f"pm5dof-identify failed on {fit}")
        report = json.loads((folder / f"report_{machine}" / "report.json").read_text())
        errors = {}
        for model, extra in (("Table 1", []), ("identified", ["--params-file", str(identified)]),
                             ("true", ["--params-file", str(truth)])):
            try:
                errors[model] = settled_rms(run(folder / "runs" / f"{machine}_{model.replace(' ', '')}", args,
                                                "--scenario", scenario, "--controller", "computed_torque",
                                                "--duration", str(args.duration or 10.0), *plant, *extra))
            except RuntimeError as exc:  # the plant stopped (an end stop): no error to state
                errors[model] = None
                print(f"{machine}, {model}: the run stopped: {str(exc)[-300:]}", file=sys.stderr)
        fitted[machine] = report["base_parameters"]
        metrics[machine] = {"errors": errors, "validation": report["validation"],
                            "mechanism": report["mechanism"], "condition_number": report["condition_number"]}
        ratio = errors["identified"] / errors["true"] if errors["identified"] and errors["true"] else None
        rows.append(f"| {machine} | {scenario} | " + " | ".join(
            "stopped (end stop)" if errors[m] is None else f"{errors[m]:.4e}" for m in ("Table 1", "identified",
                                                                                         "true"))
                    + f" | {'-' if ratio is None else f'{ratio:.4f}'} | "
                    + f"{max(report['validation']['identified']):.4f} / {min(report['validation']['nominal']):.3f} |")
    true_values = _true_base_parameters(examples / "machine.yaml", [row["name"] for row in fitted["ideal"]])
    parameters = ["| base parameter | Table 1 | true | identified, ideal sensors | identified, machine sensors |",
                  "|---|---:|---:|---:|---:|"]
    for i, row in enumerate(fitted["ideal"]):
        cells = [f"{fitted[m][i]['value']:.5g} ± {fitted[m][i]['std']:.2g}" for m in IDENTIFICATION_MACHINES]
        parameters.append(f"| {row['name']} | {row['nominal']:.5g} | {true_values[i]:.5g} | "
                          + " | ".join(cells) + " |")
    metrics["true_base_parameters"] = dict(zip([row["name"] for row in fitted["ideal"]], true_values, strict=True))
    text = ("# Identifying a machine that is not Table 1, and the loop closed with the result\n\n"
            f"Command: `{command_line('identification', args)}`\n\n"
            "The machine: `examples/identification/machine.yaml` (tool 21 kg, not 15; its CoM 6 cm above o'; "
            "friction 45 N and 260 N s/m, not 30 and 200), with ideal sensors, and with the machine scenario's "
            "(`examples/identification/sensors.yaml`: 1 um encoders, noise, rates by difference, a sample's delay "
            "each way, 200 Hz drives). Each is identified from its run of `--scenario identification` (40 s; under "
            "computed torque with Table 1's model, and under joint PD with the sensors, where computed torque with "
            "Table 1's model stops at an end stop) by `scripts/pm5dof-identify RUN --validate CHECK` (IV, friction "
            "shared), checked on a case 1 run it did not see, then computed torque runs 10 s of the scenario with "
            "the controller's model Table 1's, the identified one and the true one (`true_model.yaml`).\n\n"
            "| machine | scenario | Table 1: RMS position error after 1 s (m) | identified | true | identified / "
            "true | validation force error: identified (worst leg) / Table 1 (best leg) |\n"
            "|---|---|---:|---:|---:|---:|---|\n" + "\n".join(rows) + "\n\n"
            "The base parameters found (± one standard deviation), against Table 1's and the machine's true ones:"
            "\n\n" + "\n".join(parameters) + "\n\n"
            "The reports (parameters against Table 1 with their standard deviations, the forces predicted on the "
            "check run, plots): `report_ideal/`, `report_sensors/`; the params files: `identified_*.yaml`.\n")
    (folder / "README.md").write_text(text)
    (folder / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return text


def _true_base_parameters(machine_file: Path, names) -> list[float]:
    """The base parameters of the plant a params file describes (config/'s with its plant section)."""
    from pm5dof_graph.params import default_files
    from pm5dof_ident.identify import Identification, node_model
    from pm5dof_plant import Mechanism

    machine, friction = node_model([*default_files(), machine_file], "plant")
    identification = Identification(Mechanism.from_config(), friction.smoothing_velocity)
    assert list(identification.names) == list(names)
    return identification.values_of(machine, friction).tolist()


EXPERIMENTS = {"validation": validation, "control": control, "sweep": sweep, "fk": fk, "mujoco": mujoco,
               "identification": identification}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pm5dof_bringup.experiments", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("experiment", choices=[*EXPERIMENTS, "all"])
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--duration", type=float, help="simulated seconds per run (default: per experiment)")
    parser.add_argument("--separate", action="store_true", help="one process per node (default: composed)")
    args = parser.parse_args(argv)
    names = list(EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    for name in names:
        (args.out / name).mkdir(parents=True, exist_ok=True)
        try:
            print(EXPERIMENTS[name](args))
        except RuntimeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
