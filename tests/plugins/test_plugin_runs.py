"""A user's plug-ins over real processes (issue 32): the example package installed into a virtual environment of
its own layered on the project's, run as five processes, switched by schedule and live, compared, studied, and
equal to the plain loop bit for bit; a law that raises mid-run stops the run naming it, the bag kept."""
from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from graph_helpers import free_domain, launch, param_command, progress_lines, start
from pm5dof_bag.reader import read_run

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "pm5dof_example_laws"
DURATION = 1.0
SCHEDULE = ("--controller", "pid", "--switch", "0.3:pd_gravity", "--switch", "0.6:pid")
PER_SAMPLE = ("/pm5dof/reference", "/pm5dof/leg_state", "/pm5dof/estimate", "/pm5dof/truth", "/pm5dof/command",
              "/pm5dof/plant_input", "/clock")

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope="module")
def user_python(tmp_path_factory) -> Path:
    """A user's virtual environment on top of the project's, with the example package installed into it as the
    issue says a user does (``pip install --no-deps --no-build-isolation -e``).

    ``python -m venv --system-site-packages`` layers a venv on its base interpreter, not on the venv it is made
    from, so the project's venv is added as a site directory (a ``.pth`` line): its packages, and its own ``.pth``
    files, are then seen after the user's. ``--without-pip``: the project's pip and setuptools do the install."""
    folder = tmp_path_factory.mktemp("user") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True, timeout=120)
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = folder / "lib" / version / "site-packages"
    project = sysconfig.get_paths()["purelib"]
    (site / "pm5dof_project.pth").write_text(f"import site; site.addsitedir({project!r})\n")
    python = folder / "bin" / "python"
    installed = subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--no-build-isolation",
                                "--no-index", "-e", str(EXAMPLE)], capture_output=True, text=True, timeout=300)
    assert installed.returncode == 0, installed.stdout + installed.stderr
    assert not (ROOT / ".venv" / "lib" / version / "site-packages" / "pm5dof_example_laws").exists()
    return python


def in_user_python(python: Path, code: str) -> str:
    """Run ``code`` by the user's Python; its standard output."""
    done = subprocess.run([str(python), "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done.stdout


def ordered(run, topic):
    return [run[topic].raw[i] for i in np.argsort(run[topic].stamps, kind="stable")]


def by_sample(run, topic, field):
    data = run[topic]
    return np.asarray(data.fields[field])[np.argsort(data.fields["sample"], kind="stable")]


def switched_at(run, before: str, after: str) -> int:
    """The sample from which a run's commands say ``after``, every one before it ``before`` (asserted)."""
    laws = by_sample(run, "/pm5dof/command", "controller")
    first = int(np.argmax(laws == after))
    assert 0 < first and set(laws[:first]) == {before} and set(laws[first:]) == {after}, (first, set(laws))
    return first


@pytest.fixture(scope="module")
def scheduled(user_python, tmp_path_factory):
    """Two runs of the example's laws and estimator, switched on a schedule pid -> pd_gravity -> pid, same seed."""
    folder = tmp_path_factory.mktemp("scheduled")
    runs = []
    for name in ("first", "second"):
        process = launch(folder / name, *SCHEDULE, "--fk", "fixed_newton", "--duration", str(DURATION), "--seed",
                         "7", python=user_python)
        assert process.returncode == 0, process.stderr
        runs.append((read_run(folder / name / "bag", keep_raw=True), process, folder / name))
    return runs


def test_the_example_package_passes_its_own_tests_in_the_users_environment(user_python):
    done = subprocess.run([str(user_python), "-m", "pytest", "-q", "-p", "no:cacheprovider", "-c", "/dev/null",
                           str(EXAMPLE / "tests")], capture_output=True, text=True, timeout=300, cwd=EXAMPLE)
    assert done.returncode == 0 and "4 passed" in done.stdout, done.stdout + done.stderr


def test_the_users_laws_and_estimator_are_listed_with_their_parameters(user_python):
    listed = subprocess.run([str(user_python), "-m", "pm5dof_bringup.launch", "--list-laws"], capture_output=True,
                            text=True, timeout=120).stdout
    assert "  pd_gravity (pm5dof-example-laws): Joint PD (eq. 32) plus gravity compensation" in listed
    assert "      laws.pid.ki = 200000.0  [>= 0.0]: integral gain Ki (N/(m s))" in listed
    assert "  fixed_newton (pm5dof-example-laws): Newton's method with a fixed number of steps" in listed
    assert "      estimators.fixed_newton.steps = 2  [>= 1, <= 20]: Newton steps per sample" in listed
    assert "  circle (pm5dof-example-laws): A circle in the x-y plane" in listed
    assert "      signal.radius = 0.03" in listed


def test_scheduled_switches_between_a_users_laws_land_on_their_samples_and_repeat_bit_for_bit(scheduled):
    (first, process, _), (second, _, _) = scheduled
    laws = by_sample(first, "/pm5dof/command", "controller")
    assert list(laws[:300]) == ["pid"] * 300 and set(laws[300:600]) == {"pd_gravity"} and set(laws[600:]) == {"pid"}
    assert set(first["/pm5dof/estimate"].fields["source"]) == {"fixed_newton"}
    assert "controller(s): pid, pd_gravity from sample 300, pid from sample 600" in process.stdout
    for topic in PER_SAMPLE:  # a stateful law (the integral) gives the same bag for the same seed, switched too
        assert ordered(first, topic) == ordered(second, topic), f"{topic} differs between two runs"


def test_a_switch_back_to_the_stateful_law_starts_its_integral_afresh(scheduled):
    """At sample 600 pid is activated again: its command is Kp e + Kv edot + Ki e T, the integral of one sample
    (computed here from the recorded reference and legs, with the mechanism's inverse kinematics)."""
    from pm5dof_control.laws import load_control
    from pm5dof_plant import Mechanism

    run = scheduled[0][0]
    mechanism, control = Mechanism.from_config(), load_control()
    k = 600
    q_d, qd_d = by_sample(run, "/pm5dof/reference", "q")[k], by_sample(run, "/pm5dof/reference", "qd")[k]
    lengths = by_sample(run, "/pm5dof/leg_state", "length")[k]
    rates = by_sample(run, "/pm5dof/leg_state", "velocity")[k]
    desired, desired_rates = mechanism.leg_state(q_d, qd_d)
    error = desired - lengths
    expected = control.kp * error + control.kv * (desired_rates - rates) + 200000.0 * error * 0.001
    assert np.allclose(by_sample(run, "/pm5dof/command", "force")[k], expected, rtol=1e-12, atol=1e-9)


def test_the_five_processes_equal_the_plain_loop_of_the_users_laws_bit_for_bit(scheduled, user_python, tmp_path):
    run = scheduled[0][0]
    saved = tmp_path / "loop.npz"
    legs = tmp_path / "legs.npy"
    np.save(legs, by_sample(run, "/pm5dof/leg_state", "length"))
    in_user_python(user_python, f"""
        import numpy as np
        from pm5dof_loop.simulation import simulate_scenario
        from pm5dof_fk import make_estimator
        from pm5dof_plant.scenario import load_scenario
        result = simulate_scenario("case2", "pid", {DURATION}, seed=7, fk_method="fixed_newton",
                                   switches=[(0.3, "pd_gravity"), (0.6, "pid")])
        # the user's estimator alone over the legs the FK node was given, from the scenario's initial pose
        estimator = make_estimator("fixed_newton", initial_guess=load_scenario("case2").initial_pose)
        estimates = np.array([estimator.solve(lengths) for lengths in np.load({str(legs)!r})])
        np.savez({str(saved)!r}, truth=result.truth, force=result.force, estimates=estimates)
        """)
    loop = np.load(saved)
    assert np.array_equal(by_sample(run, "/pm5dof/truth", "q"), loop["truth"])
    assert np.array_equal(by_sample(run, "/pm5dof/command", "force"), loop["force"])
    assert np.array_equal(by_sample(run, "/pm5dof/estimate", "q"), loop["estimates"])


def test_a_live_switch_to_a_users_law_acts_from_the_next_sample(user_python, tmp_path):
    out = tmp_path / "live"
    process = start(out, "--controller", "pd", "--duration", "10", domain=free_domain(), python=user_python)
    try:
        progress_lines(out, process, 1)
        wrong = param_command("--run", str(out), "set", "controller", "controller", "pd_gravty")
        assert wrong.returncode == 1 and "did you mean 'pd_gravity'?" in wrong.stderr, wrong.stderr
        switched = param_command("--run", str(out), "set", "controller", "controller", "pd_gravity")
        assert switched.returncode == 0 and "Set parameter successful" in switched.stdout, switched.stderr
        output, _ = process.communicate(timeout=240)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, output
    first = switched_at(read_run(out / "bag"), "pd", "pd_gravity")
    assert first < 10000
    assert f"controller switched to pd_gravity from sample {first}" in (out / "logs" / "controller.log").read_text()


def test_a_users_runs_appear_in_compare(scheduled, user_python, tmp_path):
    (_, _, first), _ = scheduled
    other = tmp_path / "gravity"
    assert launch(other, "--controller", "pd_gravity", "--duration", "0.5", python=user_python).returncode == 0
    compared = subprocess.run([str(ROOT / "scripts" / "pm5dof-analyze"), str(first), str(other), "--compare"],
                              capture_output=True, text=True, timeout=120)
    assert compared.returncode == 0, compared.stderr
    assert "| metric | first | gravity |" in compared.stdout
    assert "| law(s) | pid, pd_gravity | pd_gravity |" in compared.stdout


def test_a_small_study_takes_a_users_law_and_its_points_equal_the_plain_loop(user_python, tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("study: {duration: 0.2, settle: 0.1}\ngrid: {controller: [pd, pd_gravity], seed: [3]}\n")
    done = subprocess.run([str(user_python), "-m", "pm5dof_study.cli", str(spec), "--out", str(tmp_path / "out"),
                           "--workers", "1", "--quiet"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    from pm5dof_study import results

    rows = {row["controller"]: row for row in results.read_points(tmp_path / "out" / "points.csv")}
    assert set(rows) == {"pd", "pd_gravity"} and {row["status"] for row in rows.values()} == {"done"}
    expected = json.loads(in_user_python(user_python, """
        import json
        from pm5dof_loop.simulation import simulate_scenario
        from pm5dof_study.point import error_metrics
        alone = simulate_scenario("case2", "pd_gravity", duration=0.2, seed=3)
        print(json.dumps(error_metrics(alone.time, alone.position_error, 0.1)["rms"]))
        """))
    assert rows["pd_gravity"]["metrics"]["rms"] == expected
    assert rows["pd_gravity"]["metrics"]["rms"] < rows["pd"]["metrics"]["rms"]  # the gravity it no longer carries


def test_a_law_that_raises_mid_run_stops_the_run_naming_it_and_the_sample_and_keeps_the_bag(tmp_path):
    """A law named as package.module:Class from the user's folder (no install): the controller's log has the
    traceback, the launcher's error names the law and the sample, the bag is closed and summarised."""
    (tmp_path / "boom.py").write_text(textwrap.dedent("""
        from pm5dof_control.paper_laws import JointPD

        class Boom(JointPD):
            name = "boom"

            def compute(self, sample):
                if sample.k == 300:
                    raise RuntimeError("the law's own bug")
                return super().compute(sample)
        """))
    out = tmp_path / "run"
    process = launch(out, "--controller", "boom:Boom", "--duration", "1", cwd=tmp_path)
    assert process.returncode != 0
    errors = [line for line in process.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1, process.stderr
    assert "node 'controller' failed (exit 3)" in errors[0]
    assert "law 'boom' raised at sample 300 (t = 0.300 s): RuntimeError: the law's own bug" in process.stderr
    log = (out / "logs" / "controller.log").read_text()
    assert "Traceback (most recent call last)" in log and 'raise RuntimeError("the law\'s own bug")' in log
    summary = json.loads((out / "summary.json").read_text())
    # the plant measured sample 300 and waited for its command, which never came
    assert summary["samples"] == 301 and summary["ended"]["exit_code"] == process.returncode
    run = read_run(out / "bag")
    assert np.array_equal(np.sort(run["/pm5dof/command"].fields["sample"]), np.arange(300))
    assert set(run["/pm5dof/command"].fields["controller"]) == {"boom"}


def test_a_plug_in_that_cannot_start_is_refused_before_any_process(user_python, tmp_path):
    params = tmp_path / "wrong.yaml"
    params.write_text(yaml.safe_dump({"/**/controller": {"ros__parameters": {"laws": {"pid": {"kj": 1.0}}}}}))
    refused = launch(tmp_path / "run", "--controller", "pid", "--params-file", str(params), python=user_python,
                     timeout=120)
    assert refused.returncode == 2 and "unknown parameter 'laws.pid.kj'; did you mean 'laws.pid.ki'?" in \
        refused.stderr, refused.stderr
    unknown = launch(tmp_path / "run", "--fk", "fixed_newtn", python=user_python, timeout=120)
    assert unknown.returncode == 2 and "did you mean 'fixed_newton'?" in unknown.stderr, unknown.stderr
    assert not (tmp_path / "run").exists()


def test_a_users_signal_plays_in_a_run_as_its_class_computes_it(user_python, tmp_path):
    """--signal with a signal's params file of the user's own (the example's circle): the trajectory node
    publishes exactly what the class computes at each sample's time, and the run follows it."""
    signal = tmp_path / "ring.yaml"
    signal.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"signal": {
        "name": "ring", "kind": "circle", "radius": 0.02, "feed": 0.04, "ramp": 0.3}}}}))
    out = tmp_path / "ring"
    process = launch(out, "--signal", str(signal), "--duration", "1", python=user_python)
    assert process.returncode == 0, process.stderr
    run = read_run(out / "bag")
    reference = by_sample(run, "/pm5dof/reference", "q")
    expected = np.array(json.loads(in_user_python(user_python, """
        import json
        import numpy as np
        from pm5dof_plant.scenario import load_scenario
        from pm5dof_trajectory.signals import SignalContext, signal_class
        circle = signal_class("circle").build(SignalContext("ring", load_scenario("case2").initial_pose),
                                              {"radius": 0.02, "feed": 0.04, "ramp": 0.3})
        print(json.dumps([circle.evaluate(k * 0.001)[0].tolist() for k in range(1000)]))
        """)))
    assert np.array_equal(reference, expected)
    assert json.loads((out / "run.json").read_text())["signal"] == "circle 'ring' (radius 0.02 m at 0.04 m/s)"
    assert np.max(np.abs(by_sample(run, "/pm5dof/truth", "q") - reference)[:, :3]) < 1e-3


def test_a_law_that_returns_a_wrong_shape_in_a_run_is_refused_by_the_plant_and_counted(tmp_path):
    (tmp_path / "sloppy.py").write_text(textwrap.dedent("""
        import numpy as np
        from pm5dof_control.paper_laws import JointPD

        class Sloppy(JointPD):
            name = "sloppy"

            def compute(self, sample):
                if 100 <= sample.k < 105:
                    return np.zeros(3)
                return super().compute(sample)
        """))
    out = tmp_path / "run"
    process = launch(out, "--controller", "sloppy:Sloppy", "--duration", "0.5", cwd=tmp_path)
    assert process.returncode == 0, process.stderr
    assert "late 0, missing 0, refused 5" in process.stdout
    log = (out / "logs" / "controller.log").read_text()
    assert "law 'sloppy' at sample 100: returned an array of shape (3,), not (5,); the plant refuses" in log
    assert log.count("returned an array of shape") == 1  # said once, counted in the summary
    force = by_sample(read_run(out / "bag"), "/pm5dof/plant_input", "force")
    assert all(np.array_equal(force[k], force[99]) for k in range(100, 105))  # the last accepted command held


def test_a_live_switch_to_a_class_named_by_its_module_declares_its_parameters_then(tmp_path):
    """A law not installed and not named at start (``module:Class``, from the run's folder) switched to live: it is
    imported by the controller, its own parameters are declared then (readable through pm5dof-param) and it
    computes from the next sample."""
    (tmp_path / "gainlaw.py").write_text(textwrap.dedent("""
        from pm5dof_control.paper_laws import JointPD
        from pm5dof_graph.params import Param

        class Gain(JointPD):
            name = "gainpd"
            parameters = (Param("gain", default=1.5, positive=True, description="a factor on PD"),)

            def compute(self, sample):
                return self.params["gain"] * super().compute(sample)
        """))
    out = tmp_path / "live"
    process = start(out, "--controller", "pd", "--duration", "10", domain=free_domain(),
                    cwd=tmp_path)  # every node runs from there
    try:
        progress_lines(out, process, 1)
        switched = param_command("--run", str(out), "set", "controller", "controller", "gainlaw:Gain")
        assert switched.returncode == 0 and "Set parameter successful" in switched.stdout, switched.stderr
        gain = param_command("--run", str(out), "get", "controller", "laws.gainpd.gain")
        assert gain.returncode == 0 and "Double value is: 1.5" in gain.stdout, gain.stderr
        output, _ = process.communicate(timeout=240)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, output
    switched_at(read_run(out / "bag"), "pd", "gainpd")
