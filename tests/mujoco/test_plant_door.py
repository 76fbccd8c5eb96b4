"""The plant door (``pm5dof_plant.physics``): the paper's Lagrangian plant and MuJoCo's through the same door, the
contract each keeps, and the graph and the plain loop on each; the legs on ``joint_states``."""
from __future__ import annotations

import dataclasses
import json
import math
import re

import mujoco  # noqa: F401 - here, at collection: importing it runs glfw's version check in a process
import numpy as np
import pytest
from bounds_helpers import assert_bounds

from graph_helpers import free_domain, launch
from pm5dof_bag.reader import read_run
from pm5dof_graph.params import ConfigError
from pm5dof_loop.run import RunConfig
from pm5dof_loop.simulation import simulate_scenario
from pm5dof_plant import Mechanism
from pm5dof_plant.assembly import SimulatedPlant
from pm5dof_plant.physics import PLANTS, PlantContext
from pm5dof_plant.plant import Plant


@pytest.fixture(scope="module")
def config():
    return RunConfig.of_scenario("case2", [], None)


def machine_values(config, **changes):
    return {**config.node("plant"), **changes}


def forces(mechanism: Mechanism, q0, samples: int) -> np.ndarray:
    """Open-loop leg forces: the holding forces at q0 and a sinusoid of 200 N on each leg, a different phase each."""
    hold = mechanism.holding_forces(q0)
    t = np.arange(samples)[:, None] * 1e-3
    return hold + 200.0 * np.sin(2 * np.pi * 3.0 * t + np.arange(5))


def test_both_plants_are_registered_and_the_lagrangian_one_is_the_default():
    assert set(PLANTS.names()) >= {"lagrangian", "mujoco"}
    assert PLANTS.load("lagrangian") is Plant and PLANTS.name_of("lagrangian") == "lagrangian"
    config = RunConfig.of_scenario("case2", [], None)
    assert config.node("plant")["plant"] == "lagrangian"  # config/plant.yaml's
    assert isinstance(config.machine().plant, Plant)


def test_a_plant_node_naming_no_plant_gets_the_papers_and_each_plant_its_own_parameters():
    """``plant`` unset or empty: the paper's Lagrangian plant, which has no parameters of its own; MuJoCo's are
    declared under ``physics.`` with its defaults."""
    from pm5dof_mujoco.plant import MujocoPhysics
    from pm5dof_plant.physics import plant_name, plant_parameters

    assert plant_name({}) == plant_name({"plant": ""}) == "lagrangian"
    assert plant_name({"plant": "mujoco"}) == "mujoco"
    assert plant_parameters({}) == plant_parameters({"plant": "lagrangian"}) == ()
    assert [(param.name, param.default) for param in plant_parameters({"plant": "mujoco"})] == [
        (f"physics.{param.name}", param.default) for param in MujocoPhysics.parameters]
    assert [param.name for param in MujocoPhysics.parameters] == ["timestep", "iterations"]


def test_a_users_plant_may_have_a_parameter_without_a_default():
    """A run uses the one plant it names (a law can be switched to, a plant cannot): its own parameters may be
    required, declared under ``physics.`` as they are."""
    from pm5dof_graph.params import REQUIRED, Param
    from pm5dof_plant.physics import Physics

    class Rig(Physics):
        name = "rig"
        parameters = (Param("address", kind=str, description="the rig's controller"),)

    (declared,) = PLANTS.own_parameters(Rig)
    assert declared.name == "physics.address" and declared.default is REQUIRED


def test_the_plant_nodes_plant_parameter_refuses_an_unknown_plant_naming_the_nearest():
    """What the plant node checks when ``plant`` is set (at its start, or live): a registered name or a class."""
    from pm5dof_plant.physics import PLANT

    assert PLANT.check_choice("mujoco") is None and PLANT.check_choice("lagrangian") is None
    assert PLANT.check_choice("pm5dof_mujoco.plant:MujocoPhysics") is None
    assert PLANT.check_choice("mujoko") == (
        "parameter 'plant' = 'mujoko': unknown plant 'mujoko'; the registered ones are: lagrangian, mujoco; did you "
        "mean 'mujoco'? (or name a class as package.module:Class)")


def test_the_lagrangian_plant_through_the_door_is_the_plant_built_by_hand_bit_for_bit(config):
    machine = SimulatedPlant.from_values(config.node("plant"))
    by_hand = Plant(machine.mechanism, machine.integrator, machine.plant.friction, machine.scenario.initial_pose)
    for force in forces(machine.mechanism, machine.scenario.initial_pose, 50):
        noise = np.array([100.0, -50.0, 30.0, 0.0, 0.0])
        machine.plant.step(force, noise)
        by_hand.step(force, noise)
    assert np.array_equal(machine.plant.q, by_hand.q) and np.array_equal(machine.plant.qd, by_hand.qd)
    assert machine.plant.k == by_hand.k == 50
    assert machine.plant.time == 50 * machine.integrator.sample_period


def test_an_unknown_or_broken_plant_is_refused_naming_it(config, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/**/plant:\n  ros__parameters:\n    plant: mujoko\n")
    with pytest.raises(ConfigError, match=r"unknown plant 'mujoko'.*did you mean 'mujoco'\?"):
        RunConfig.of_scenario("case2", [params], None)
    params.write_text("/**/plant:\n  ros__parameters:\n    plant: 'pm5dof_plant.parameters:FrictionParameters'\n")
    with pytest.raises(ConfigError, match="plant pm5dof_plant.parameters:FrictionParameters"):
        RunConfig.of_scenario("case2", [params], None)
    params.write_text("/**/plant:\n  ros__parameters:\n    plant: mujoco\n    physics:\n      timestep: 0.0003\n")
    wrong = RunConfig.of_scenario("case2", [params], None)  # a timestep that does not divide the sample
    with pytest.raises(ValueError, match="not a whole number of engine steps"):
        wrong.machine()


# ----------------------------------------------------------------------------- MuJoCo's plant
def mujoco_plant(config, amplitude=None, friction=True):
    values = machine_values(config, plant="mujoco")
    machine = SimulatedPlant.from_values(values)
    context = PlantContext(machine.mechanism, machine.integrator, machine.plant.friction if friction else None,
                           np.asarray(machine.scenario.initial_pose), np.asarray(
                               amplitude if amplitude is not None else [500.0, 500.0, 500.0, 0.0, 0.0]))
    return machine, PLANTS.build("mujoco", context, values)


def test_the_mujoco_plant_starts_where_the_lagrangian_one_does_and_keeps_the_contract(config):
    machine, engine = mujoco_plant(config)
    ours = machine.plant
    assert engine.k == 0 and engine.time == 0.0 and engine.sample_period == ours.sample_period
    assert np.allclose(engine.q, ours.q, atol=1e-12) and np.array_equal(engine.qd, np.zeros(5))
    theirs, mine = engine.measure(), ours.measure()
    assert np.allclose(theirs[0], mine[0], atol=1e-12) and abs(theirs[2] - mine[2]) < 1e-12
    assert np.array_equal(theirs[3], mine[3])  # the friction at rest: zero on both
    steps = forces(machine.mechanism, ours.q, 300)
    disturbance = np.random.default_rng(4).uniform(-500, 500, size=(300, 5)) * [1, 1, 1, 0, 0]
    poses, rates = [engine.q.copy()], [engine.qd.copy()]
    for force, noise in zip(steps, disturbance, strict=True):
        engine.step(force, noise)
        ours.step(force, noise)
        poses.append(engine.q.copy())
        rates.append(engine.qd.copy())
    assert engine.k == 300 and engine.time == pytest.approx(0.3)
    # the same motion by two engines (MuJoCo's constraints are soft: 1e-5 m is what they give here)
    assert np.max(np.abs(engine.q - ours.q)) < 2e-5 and np.max(np.abs(engine.qd - ours.qd)) < 2e-3
    # its rates (the Euler rates solved from the free body's angular velocity) are those of its poses: the
    # trapezoid of its rates over each sample is its step in q (the disturbance jumps every sample, so to its
    # acceleration's step: 0.5 a T^2 with a ~ 35 m/s^2)
    poses, rates = np.array(poses), np.array(rates)
    trapezoid = 0.5 * (rates[1:] + rates[:-1]) * engine.sample_period
    assert np.max(np.abs(np.diff(poses, axis=0) - trapezoid)) < 5e-5 * np.max(np.abs(np.diff(poses, axis=0))) + 1e-6
    assert np.max(np.abs(rates[:, 3:])) > 1.0  # alpha and beta turned: the solve was exercised
    lengths, leg_rates, _, friction = engine.measure()
    assert np.allclose(lengths, machine.mechanism.leg_lengths(engine.q), atol=1e-6)
    from pm5dof_plant.friction import limb_friction

    assert np.array_equal(friction, limb_friction(leg_rates, machine.plant.friction))


def test_the_mujoco_plant_applies_the_disturbance_and_friction_as_the_paper_does(config):
    """Against the Lagrangian plant under the same forces: with the disturbance and friction applied as the
    paper's the two agree to MuJoCo's softness; the disturbance with the wrong sign, or no friction, is 1000 times
    further off (what these checks catch)."""
    def run(flip: float = 1.0, friction: bool = True) -> float:
        machine, engine = mujoco_plant(config)
        if not friction:
            engine.friction = None
        ours = machine.plant
        noise = np.random.default_rng(7).uniform(-500, 500, size=(200, 5)) * [1, 1, 1, 0, 0]
        for force, n in zip(forces(machine.mechanism, ours.q, 200), noise, strict=True):
            engine.step(force, flip * n)
            ours.step(force, n)
        return float(np.max(np.abs(engine.q - ours.q)))

    agreed = run()
    assert agreed < 2e-5
    assert run(flip=-1.0) > 100 * agreed and run(friction=False) > 100 * agreed


def test_the_mujoco_plant_without_friction_measures_none_on_each_leg_and_moves_as_pushed(config):
    """A scenario without limb friction: measure() gives five zeros for it, moving as at rest, and the legs' forces
    move the machine unbraked (further than with friction, from the same pushes)."""
    free = mujoco_plant(config, friction=False)[1]
    rubbing = mujoco_plant(config)[1]
    for _ in range(100):
        for engine in (free, rubbing):
            engine.step(engine.mechanism.holding_forces(engine.q) + 300.0, np.zeros(5))
    assert np.array_equal(free.measure()[3], np.zeros(5)) and np.abs(rubbing.measure()[3]).min() > 1.0
    assert np.linalg.norm(free.qd) > np.linalg.norm(rubbing.qd)


def test_the_mujoco_plant_refuses_a_disturbance_with_moments(config):
    with pytest.raises(ValueError, match=r"the cutting disturbance's moments \(amplitude \[10.0, 0.0\] about alpha, "
                                         r"beta\) are not applied by the MuJoCo plant"):
        mujoco_plant(config, amplitude=[500.0, 500.0, 500.0, 10.0, 0.0])


@pytest.mark.slow  # three closed loops on MuJoCo in this process (about 4 s)
@pytest.mark.parametrize("law", ["pd", "feedforward", "computed_torque"])
def test_each_law_tracks_on_mujoco_as_on_the_paper_plant(law):
    """The plain loop on each plant, the same reference and seed: RMS position errors within 0.1 %, the poses
    within 5e-5 m (pinned from docs/results.md's measurement: 1.9e-5, 3.1e-5, 3.6e-6 m)."""
    ours = simulate_scenario("case2", law, duration=1.0, seed=3)
    theirs = simulate_scenario("case2", law, duration=1.0, seed=3, plant="mujoco")
    rms = [float(np.sqrt(np.mean(np.sum(r.position_error[:, :3] ** 2, axis=1)))) for r in (ours, theirs)]
    assert abs(rms[1] - rms[0]) < 1e-3 * rms[0], rms
    assert np.max(np.abs(ours.truth - theirs.truth)) < 5e-5


# ----------------------------------------------------------------------------- in the graph
@pytest.mark.ros
def test_the_graph_runs_on_mujoco_and_its_joint_states_are_its_legs_sample_by_sample(tmp_path):
    """``--plant mujoco`` on the machine scenario (sensors with a count, noise and a delay, drives with a lag: what
    the legs report differs from the truth): the header and the run's record name the plant; every sample's
    joint_states holds the legs as leg_state reported them and the force plant_input says was applied."""
    out = tmp_path / "run"
    result = launch(out, "--plant", "mujoco", "--scenario", "machine", "--duration", "0.5", domain=free_domain())
    assert result.returncode == 0, result.stderr
    assert ", plant mujoco;" in result.stderr
    assert json.loads((out / "run.json").read_text())["plant"] == "mujoco"
    run = read_run(out / "bag")
    joints, legs, applied = run.by_name("joint_states"), run.by_name("leg_state"), run.by_name("plant_input")
    assert len(joints) == len(legs) == len(applied) == 500
    by_sample = {int(k): i for i, k in enumerate(legs.fields["sample"])}
    applied_at = {int(k): i for i, k in enumerate(applied.fields["sample"])}
    for row in range(len(joints)):
        stamp = int(joints.stamps[row])
        k = stamp // 1_000_000
        assert tuple(joints.fields["name"][row]) == ("leg1", "leg2", "leg3", "leg4", "leg5")
        assert np.array_equal(joints.fields["position"][row], legs.fields["length"][by_sample[k]])
        assert np.array_equal(joints.fields["velocity"][row], legs.fields["velocity"][by_sample[k]])
        assert np.array_equal(joints.fields["effort"][row], applied.fields["force"][applied_at[k]])
    truth = run.by_name("truth").fields["q"]
    assert not np.array_equal(legs.fields["length"][:10], legs.fields["length"][:1].repeat(10, 0))  # it moved
    assert np.all(np.isfinite(truth))


def test_the_loop_bags_joint_states_are_the_graphs_messages():
    """The plain loop writes the same joint_states (``messages.joint_states``) as the plant node: a field
    check here; the byte-for-byte check of every topic is the graph tests' (tests/system/test_graph.py)."""
    from pm5dof_graph import codec, messages

    lengths, rates, force = np.arange(5.0), -np.arange(5.0), np.full(5, 3.5)
    values = messages.joint_states(7, 1_000_000, lengths, rates, force)
    decoded = codec.decode("sensor_msgs/msg/JointState", codec.encode("sensor_msgs/msg/JointState", values))
    assert decoded["header"] == (7_000_000, "base") and decoded["name"] == messages.LEGS
    for field, expected in (("position", lengths), ("velocity", rates), ("effort", force)):
        assert np.array_equal(decoded[field], expected)
    assert dataclasses.is_dataclass(PlantContext)


# ----------------------------------------------------------------------------- a plant outside the launcher
def external_run(out, start_timeout: str):
    """``--plant external`` in the background and its external_plant.sh, once written: (the launcher, the
    script)."""
    import os
    import subprocess
    import sys
    import time

    launcher = subprocess.Popen([sys.executable, "-m", "pm5dof_bringup.launch", "--plant", "external", "--duration",
                                 "0.5", "--start-timeout", start_timeout, "--quiet", "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "ROS_DOMAIN_ID": free_domain()})
    script = out / "external_plant.sh"
    deadline = time.monotonic() + 120
    while not script.exists():
        if launcher.poll() is not None or time.monotonic() > deadline:
            launcher.kill()
            raise AssertionError(f"no external_plant.sh: {launcher.communicate()}")
        time.sleep(0.1)
    time.sleep(0.2)  # written whole before the header is printed
    return launcher, script
@pytest.mark.ros
def test_an_external_plant_started_by_hand_runs_the_graph_to_a_complete_bag(tmp_path):
    """``--plant external``: every node but the plant, waiting; the header says for what and where the run
    folder's external_plant.sh is; that script, run by hand as another process in an empty environment with a
    params file choosing MuJoCo, is the plant: the run finishes, its bag is complete and is MuJoCo's motion."""
    import os
    import subprocess

    out = tmp_path / "run"
    launcher, script = external_run(out, "60")
    try:
        choice = tmp_path / "mujoco.yaml"
        choice.write_text("/**/plant:\n  ros__parameters:\n    plant: mujoco\n")
        plant = subprocess.run([str(script), "--params-file", str(choice)], capture_output=True, text=True,
                               timeout=180, env={"HOME": os.environ["HOME"], "PATH": "/usr/bin:/bin"})
        output, errors = launcher.communicate(timeout=120)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert plant.returncode == 0, plant.stdout[-2000:] + plant.stderr[-2000:]
    assert '"plant": "mujoco"' in plant.stdout  # the plant's parameters line: the physics it ran
    assert launcher.returncode == 0, errors
    assert ", plant external;" in errors and "plant: external: the nodes wait up to 60 s for a plant on ROS " \
        "domain" in errors and f"{script} [--params-file FILE.yaml]" in errors
    assert json.loads((out / "run.json").read_text())["plant"] == "external"
    run = read_run(out / "bag")
    assert not run.partial, run.problems
    assert len(run.by_name("leg_state")) == len(run.by_name("joint_states")) == 500
    summary = json.loads((out / "summary.json").read_text())
    assert summary["samples"] == 500 and summary["startup_seconds"] > 0
    alone = simulate_scenario("case2", None, duration=0.5, plant="mujoco")  # config/'s law, seed and signal
    assert np.max(np.abs(run.by_name("truth").fields["q"] - alone.truth)) < 1e-12  # MuJoCo's, bit for bit


@pytest.mark.ros
def test_a_run_whose_external_plant_never_comes_says_what_it_waited_for(tmp_path):
    out = tmp_path / "run"
    result = launch(out, "--plant", "external", "--duration", "0.5", "--start-timeout", "3", domain=free_domain())
    assert result.returncode == 1
    lines = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and "no plant answered within" in lines[0], result.stderr
    assert "for a plant on ROS domain" in lines[0] and "namespace /pm5dof" in lines[0]
    assert (out / "bag").exists()  # what the recorder holds, kept


# ----------------------------------------------------------------------------- the door at its bad inputs
class _Broken(Plant):
    """The Lagrangian plant, broken on purpose: ``how`` says what its measure() gives from sample ``after`` on."""

    name = "broken"
    how, after = "nan", 0

    def measure(self):
        lengths, rates, gamma, friction = super().measure()
        if self.k >= self.after:
            if self.how == "nan":
                lengths = np.full(5, np.nan)
            elif self.how == "shape":
                lengths = lengths[:4]
            elif self.how == "blown":
                self.q = np.full(5, np.nan)
        return lengths, rates, gamma, friction


@pytest.mark.parametrize("how, after, message", [
    ("shape", 0, "plant 'broken': its L must be five numbers, got shape (4,) at its start"),
    ("nan", 0, "plant 'broken': its L at sample 0 is not finite"),
])
def test_a_plant_that_breaks_its_contract_at_the_start_is_refused_naming_it(config, monkeypatch, how, after, message):
    from pm5dof_plant.step import PlantStep

    monkeypatch.setattr(_Broken, "how", how)
    monkeypatch.setattr(_Broken, "after", after)
    machine = SimulatedPlant.from_values(config.node("plant"))
    broken = _Broken(machine.mechanism, machine.integrator, machine.plant.friction, machine.scenario.initial_pose)
    machine.plant = broken
    machine.guard.plant = broken
    with pytest.raises(ValueError, match=re.escape(message)):
        PlantStep.of(machine)


@pytest.mark.parametrize("how, message", [
    ("nan", "plant 'broken': its L at sample 3 is not finite"),
    ("shape", "plant 'broken': its L must be five numbers, got shape (4,)"),
    ("blown", "integration blew up before t = 0.003 s (state not finite)"),  # the guard's own words
])
def test_a_plant_that_breaks_its_contract_mid_run_stops_it_naming_it(config, monkeypatch, how, message):
    from pm5dof_plant.step import PlantStep

    monkeypatch.setattr(_Broken, "how", how)
    monkeypatch.setattr(_Broken, "after", 3)
    machine = SimulatedPlant.from_values(config.node("plant"))
    broken = _Broken(machine.mechanism, machine.integrator, machine.plant.friction, machine.scenario.initial_pose)
    machine.plant = broken
    machine.guard.plant = broken
    step = PlantStep.of(machine)
    hold = machine.mechanism.holding_forces(broken.q)
    problems = [step.advance(hold).problem for _ in range(3)]
    assert problems[:2] == [None, None] and problems[2] is not None and message in problems[2], problems


@pytest.mark.slow
def test_the_launcher_refuses_an_unknown_plant_or_one_that_cannot_be_built_before_any_node(tmp_path):
    import subprocess
    import sys

    def launcher(*arguments):
        return subprocess.run([sys.executable, "-m", "pm5dof_bringup.launch", "--duration", "0.5", *arguments],
                              capture_output=True, text=True, timeout=120)

    unknown = launcher("--plant", "mujoko", "--out", str(tmp_path / "a"))
    assert unknown.returncode == 2 and "unknown plant 'mujoko'" in unknown.stderr
    assert "did you mean 'mujoco'?" in unknown.stderr
    unbuilt = launcher("--plant", "mujoco", "-p", "plant:physics.timestep:=0.0003", "--out", str(tmp_path / "b"))
    errors = [line for line in unbuilt.stderr.splitlines() if line.startswith("error: ")]
    assert unbuilt.returncode == 2 and len(errors) == 1, unbuilt.stderr
    assert "plant 'mujoco' could not be built: ValueError: the sample period 0.001 s is not a whole number of " \
           "engine steps of 0.0003 s" in errors[0]
    assert not (tmp_path / "b" / "logs").exists()


def test_the_paper_plant_through_the_door_gives_the_bags_of_the_tree_before_it(tmp_path):
    """Five plain-loop runs (the graph's lockstep computation, its bags the graph's bytes: tests/system) give, on
    every topic the tree before the door recorded, the same messages to the byte (tests/data/README.md)."""
    import hashlib
    from pathlib import Path

    from pm5dof_bag.loop_bag import LoopRecorder

    stored = json.loads((Path(__file__).resolve().parents[1] / "data" / "plant_door_digests.json").read_text())
    cases = {"case1_pd_plain": ("case1", "pd", None), "case2_computed_torque_plain": ("case2", "computed_torque", None),
             "case2_pd_sw": ("case2", "pd", [(0.3, "feedforward"), (0.6, "computed_torque")]),
             "machine_computed_torque_plain": ("machine", "computed_torque", None),
             "pocket_feedforward_plain": ("pocket", "feedforward", None)}
    assert set(cases) == set(stored)
    # the tree before the door timed the pocket's waypoints at the constant feed (signal.timing's feed since)
    constant_feed = tmp_path / "constant_feed.yaml"
    constant_feed.write_text("/**:\n  ros__parameters:\n    signal:\n      timing: feed\n")
    for name, (case, law, switches) in cases.items():
        folder = tmp_path / name
        simulate_scenario(case, law, duration=1.0, seed=3, switches=switches,
                          params_files=[constant_feed] if case == "pocket" else (),
                          recorder=LoopRecorder(folder, {"scenario": case}))
        run = read_run(folder, keep_raw=True)
        for topic, (count, digest) in stored[name].items():
            data = run[topic]
            h = hashlib.sha256()
            for raw, stamp in zip(data.raw, data.stamps, strict=True):
                h.update(int(stamp).to_bytes(8, "little", signed=True))
                h.update(bytes(raw))
            assert (len(data), h.hexdigest()) == (count, digest), (name, topic)
        assert len(run["/pm5dof/joint_states"]) == 1000  # and the topic the door added


@pytest.mark.ros
def test_an_external_plant_whose_legs_are_not_finite_stops_the_controller_in_one_line(tmp_path):
    """The test process is the external plant (a machine's driver that breaks): three good samples, then legs that
    are not numbers. The controller refuses to answer them, in one line naming the sample; the run stops naming
    the controller; the bag is kept."""
    import os
    import subprocess
    import sys
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from pm5dof_graph import codec, messages, topics

    domain = free_domain()
    out = tmp_path / "run"
    launcher = subprocess.Popen([sys.executable, "-m", "pm5dof_bringup.launch", "--plant", "external", "--duration",
                                 "1", "--controller", "pd", "--start-timeout", "60", "--quiet", "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "ROS_DOMAIN_ID": domain})
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(domain))
    commands = []
    try:
        node = rclpy.create_node("plant", namespace=topics.DEFAULT_NAMESPACE, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        publish = {name: node.create_publisher(topics.message_class(topics.type_name(name)), topics.topic_name(name),
                                               topics.qos_for(name))
                   for name in ("leg_state", "truth", "plant_input", "joint_states", "diagnostics", "clock")}
        node.create_subscription(topics.message_class(topics.type_name("command")), topics.topic_name("command"),
                                 lambda data: commands.append(codec.decode(topics.type_name("command"), data)),
                                 topics.qos_for("command"), raw=True)
        mechanism = Mechanism.from_config()
        q0 = np.array([0.0, 0.1, -0.55, 0.0, 0.0])  # case 2's initial pose
        lengths = mechanism.leg_lengths(q0)
        deadline = time.monotonic() + 120
        while node.count_subscribers(publish["leg_state"].topic_name) < 3:  # the fk node, the controller, the recorder
            assert launcher.poll() is None and time.monotonic() < deadline, launcher.communicate()
            executor.spin_once(timeout_sec=0.05)
        time.sleep(1.0)  # the other gates: the subscriptions of each node to the others
        for k in range(4):
            legs = lengths if k < 3 else np.full(5, np.nan)
            publish["leg_state"].publish(codec.encode(topics.type_name("leg_state"),
                                                      messages.leg_state(k, 1_000_000, legs, np.zeros(5))))
            publish["clock"].publish(codec.encode(topics.type_name("clock"), messages.clock(k, 1_000_000)))
            publish["truth"].publish(codec.encode(topics.type_name("truth"),
                                                  messages.truth(k, 1_000_000, q0, np.zeros(5), 0.0)))
            while len(commands) <= k and launcher.poll() is None and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
        output, errors = launcher.communicate(timeout=120)
    finally:
        if launcher.poll() is None:
            launcher.kill()
        rclpy.shutdown(context=context)
    assert [command["sample"] for command in commands] == [0, 1, 2]  # the good samples answered, the bad one not
    assert launcher.returncode == 1, errors
    failure = [line for line in errors.splitlines() if line.startswith("error: ")]
    assert len(failure) == 1 and "node 'controller' failed" in failure[0], errors
    assert "leg_state of sample 3 from the plant is not finite" in failure[0]
    assert (out / "bag").exists()


@pytest.mark.ros
def test_an_external_plant_on_another_namespace_is_a_plant_that_never_answered(tmp_path):
    """external_plant.sh's plant on another namespace: the run's nodes never see it; the run stops in one line
    naming the namespace they waited on; the stray plant gives up by its own start timeout."""
    import os
    import subprocess

    out = tmp_path / "run"
    launcher, script = external_run(out, "8")
    try:
        elsewhere = tmp_path / "elsewhere.sh"  # the same plant, its namespace remapped (rcl keeps a first remap)
        elsewhere.write_text(script.read_text().replace("__ns:=/pm5dof", "__ns:=/elsewhere"))
        elsewhere.chmod(0o755)
        stray = subprocess.run([str(elsewhere)], capture_output=True, text=True, timeout=120,
                               env={"HOME": os.environ["HOME"], "PATH": "/usr/bin:/bin"})
        output, errors = launcher.communicate(timeout=120)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert launcher.returncode == 1
    failure = [line for line in errors.splitlines() if line.startswith("error: ")]
    assert len(failure) == 1 and "no plant answered within" in failure[0] and "namespace /pm5dof" in failure[0]
    assert stray.returncode != 0 and "still waiting for" in stray.stdout + stray.stderr  # it heard no graph either


def test_the_euler_rates_from_an_angular_velocity_are_those_that_turn_the_rotation_so():
    """R = Rz(beta) Ry(gamma) Rx(alpha) turning at given rates: its angular velocity in the world frame from the
    difference quotient of R (vee of dR/dt R^T), and the MuJoCo plant's solution gives the rates back."""
    from pm5dof_mujoco.plant import euler_rates

    def rotation(alpha, beta, gamma):
        ca, sa, cb, sb, cg, sg = (f(angle) for angle in (alpha, beta, gamma) for f in (math.cos, math.sin))
        about_z = np.array([[cb, -sb, 0], [sb, cb, 0], [0, 0, 1]])
        about_y = np.array([[cg, 0, sg], [0, 1, 0], [-sg, 0, cg]])
        about_x = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        return about_z @ about_y @ about_x

    angles, rates, step = np.array([0.3, -0.2, 0.15]), np.array([0.7, -1.1, 0.4]), 1e-6
    turning = (rotation(*(angles + step * rates)) - rotation(*(angles - step * rates))) / (2 * step)
    skew = turning @ rotation(*angles).T
    omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    alpha_dot, beta_dot = euler_rates(rotation(*angles), *angles, omega)
    assert alpha_dot == pytest.approx(0.7, abs=1e-8) and beta_dot == pytest.approx(-1.1, abs=1e-8)


# the MuJoCo plant's own settings: (lowest accepted, highest accepted, lowest refused, highest refused)
MUJOCO_BOUNDS = {"timestep": (1e-9, 1e-3, 0.0, 0.0015), "iterations": (1, 10000, 0, 10001)}


@pytest.mark.parametrize("name", sorted(MUJOCO_BOUNDS))
def test_each_mujoco_setting_is_accepted_at_its_bounds_and_refused_past_them(name):
    from pm5dof_mujoco.plant import MujocoPhysics

    assert_bounds(MujocoPhysics, "plant 'mujoco'", {}, name, *MUJOCO_BOUNDS[name])
