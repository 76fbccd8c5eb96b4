"""Control laws (eqs. 32-34), the ROS-free closed loop, and the leading signals."""
import math

import numpy as np
import pytest

from pm5dof_control import Sample, make_law
from pm5dof_fk import make_estimator
from pm5dof_loop.simulation import simulate_scenario
from pm5dof_plant import Mechanism, WorkspaceError, limb_friction, load_plant
from pm5dof_trajectory import check_trajectory, load_signal


@pytest.fixture(scope="module")
def mechanism():
    return Mechanism.from_config()


def test_laws_reduce_to_their_model_terms(mechanism):
    friction, _, _ = load_plant()
    signal = load_signal("control")
    q_d, qd_d, qdd_d = signal.evaluate(0.3)
    lengths, rates = mechanism.leg_state(q_d, qd_d)
    perfect = Sample(q_d, qd_d, qdd_d, lengths, rates, q_hat=q_d, qd_hat=qd_d)
    pd = make_law("pd", mechanism, 20000, 400, friction)
    feedforward = make_law("feedforward", mechanism, 20000, 400, friction)
    computed_torque = make_law("computed_torque", mechanism, 20000, 400, friction)
    model_force = mechanism.inverse_dynamics(q_d, qd_d, qdd_d)
    # on the reference, PD has nothing to correct and the model-based laws give model + friction compensation
    assert np.allclose(pd.compute(perfect), 0.0, atol=1e-9)
    assert np.allclose(feedforward.compute(perfect), model_force + limb_friction(rates, friction), atol=1e-9)
    assert np.allclose(computed_torque.compute(perfect), feedforward.compute(perfect), atol=1e-9)
    # off the reference: eq. 32 by hand, eq. 33 with the task-space correction
    offset = np.array([1e-3, -2e-3, 5e-4, 1e-3, -1e-3])
    off_lengths, off_rates = mechanism.leg_state(q_d + offset, qd_d)
    off = Sample(q_d, qd_d, qdd_d, off_lengths, off_rates, q_hat=q_d + offset, qd_hat=qd_d)
    assert np.allclose(pd.compute(off), 20000 * (lengths - off_lengths) + 400 * (rates - off_rates), atol=1e-9)
    expected = (mechanism.inverse_dynamics(q_d + offset, qd_d, qdd_d - 20000 * offset)
                + limb_friction(off_rates, friction))
    assert np.allclose(computed_torque.compute(off), expected, atol=1e-9)
    with pytest.raises(ValueError, match="needs the forward-kinematics estimate"):
        computed_torque.compute(Sample(q_d, qd_d, qdd_d, lengths, rates))
    with pytest.raises(ValueError, match="unknown control law 'lqr'; the registered ones are: computed_torque, "
                                         "feedforward, pd"):
        make_law("lqr", mechanism, 1, 1, None)


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_controllers_order_as_in_the_paper(case):
    """RMS position error over 2 s of section 5.3: PD > feedforward > computed torque, in both cases."""
    rms = {}
    for controller in ("pd", "feedforward", "computed_torque"):
        error = simulate_scenario(case, controller, 2.0).position_error[:, :3]
        rms[controller] = math.sqrt(np.mean(np.sum(error ** 2, axis=1)))
    assert rms["pd"] > 2 * rms["feedforward"] > 4 * rms["computed_torque"]
    assert rms["computed_torque"] < 1e-3


def test_computed_torque_error_decays_to_the_sampling_floor_without_disturbance(mechanism):
    """Case 1 has friction only and the law compensates the same friction model: after the start-up transient
    only the zero-order hold of the 1 ms samples (and the FK tolerance) is left, micrometres and 1e-5 rad."""
    error = np.abs(simulate_scenario("case1", "computed_torque", 2.0).position_error)
    assert np.max(error[1500:, :3]) < 1e-5 and np.max(error[1500:, 3:]) < 3e-5
    assert np.max(error[1500:]) < 1e-2 * np.max(error[:100])


def test_newton_estimator_tracks_a_trajectory(mechanism):
    signal = load_signal("fk_motion")
    poses, _, _ = signal.evaluate_many(np.arange(200) * 1e-3)
    lengths = np.array([mechanism.leg_lengths(q) for q in poses])
    estimator = make_estimator("newton", mechanism, initial_guess=poses[0])
    estimates = estimator.solve_batch(lengths)
    assert estimates.shape == (200, 5)
    assert np.max(np.abs(estimates - poses)) < 1e-9
    assert estimator.iterations <= 3 and estimator.valid
    with pytest.raises(ValueError, match="unknown forward-kinematics estimator 'magic'; the registered ones are: "
                                         "dnn, hybrid, newton"):
        make_estimator("magic", mechanism)


def test_signal_derivatives_are_exact():
    signal = load_signal("control")
    step = 1e-6
    for t in (0.0, 0.37, 1.9):
        q, qd, qdd = signal.evaluate(t)
        q_plus, qd_plus, _ = signal.evaluate(t + step)
        q_minus, qd_minus, _ = signal.evaluate(t - step)
        assert np.allclose(qd, (q_plus - q_minus) / (2 * step), atol=1e-8)
        assert np.allclose(qdd, (qd_plus - qd_minus) / (2 * step), atol=1e-6)
    q0, _, _ = signal.evaluate(0.0)
    assert np.allclose(q0, [0.0, 0.1, -0.55, 0.0, 0.0], atol=1e-15)  # section 5.3 at t = 0
    q, _, _ = signal.evaluate(0.25)                                   # a quarter period later
    assert np.allclose(q, [0.1, 0.0, -0.65, math.pi / 10, math.pi / 10], atol=1e-12)
    assert signal.with_omega(6 * math.pi).omega == 6 * math.pi


def test_trajectories_are_refused_before_a_run(mechanism):
    _, _, integrator = load_plant()
    check_trajectory(load_signal("control"), mechanism, 10.0, 1e-3, integrator.force_limit)
    with pytest.raises(WorkspaceError,
                       match=r"at t = 0\.\d+ s needs .* N on leg \d just to follow it, beyond the force limit"):
        check_trajectory(load_signal("control", omega=1000.0), mechanism, 10.0, 1e-3, integrator.force_limit)
    # the Fig. 8 signal leaves the Table 2 box (x, y up to 0.14 are inside; z down to -0.77 inside) -> fine
    check_trajectory(load_signal("fk_motion"), mechanism, 1.0, 1e-3)
    wide = load_signal("control")
    wide = type(wide)("wide", wide.offset, wide.amplitude * 2, wide.phase, wide.omega)
    with pytest.raises(WorkspaceError, match=r"leaves the configured region at t = 0\.000 s: y = 0\.2 outside"):
        check_trajectory(wide, mechanism, 1.0, 1e-3)


def test_stroke_and_conditioning_limits_refuse_a_trajectory(mechanism):
    import dataclasses

    signal = load_signal("control")
    tight = Mechanism(mechanism.parameters, dataclasses.replace(mechanism.limits, max_condition=8.0))
    with pytest.raises(WorkspaceError, match=r"at t = \d\.\d{3} s: cond\(W\) = .* exceeds limits.max_condition = 8"):
        check_trajectory(signal, tight, 1.0, 1e-3)
    short = Mechanism(dataclasses.replace(mechanism.parameters, l_total=0.8), mechanism.limits)
    with pytest.raises(WorkspaceError,
                       match=r"at t = 0\.000 s: leg \d length .* exceeds the screw length l_total = 0.8 m"):
        check_trajectory(signal, short, 1.0, 1e-3)


def test_switch_schedules_parse_and_land_on_their_samples():
    from pm5dof_control.laws import LawSchedule, parse_switches

    assert parse_switches("") == ()
    assert parse_switches("5:feedforward, 6.5:pd") == ((5.0, "feedforward"), (6.5, "pd"))
    for text, problem in (("5feedforward", "write TIME:LAW"), ("-1:pd", "write TIME:LAW"), ("nan:pd", "TIME:LAW"),
                          ("5:lqr", "unknown control law 'lqr'; the registered ones are"),
                          ("5:pd,4:feedforward", "must increase")):
        with pytest.raises(ValueError, match=problem):
            parse_switches(text)
    schedule = LawSchedule(((0.25, "computed_torque"), (0.6, "pd")), 0.001)
    due = {k: schedule.due(k) for k in range(1000)}
    assert {k: law for k, law in due.items() if law} == {250: "computed_torque", 600: "pd"}
    skipping = LawSchedule(((0.25, "computed_torque"), (0.26, "pd")), 0.001)  # realtime: samples skipped
    assert skipping.due(100) is None and skipping.due(300) == "pd" and skipping.due(301) is None
    with pytest.raises(ValueError, match="same sample"):
        LawSchedule(((0.2501, "pd"), (0.2502, "feedforward")), 0.001)


def test_a_switched_plain_loop_runs_each_law_on_its_samples():
    """The plain loop with a switch equals, sample for sample, the runs of each law from the same state: the law
    changes exactly at sample round(T / period) and nothing else does."""
    switched = simulate_scenario("case1", "pd", 0.2, switches=[(0.1, "feedforward")])
    pd = simulate_scenario("case1", "pd", 0.2, switches=[])
    assert np.array_equal(switched.force[:100], pd.force[:100])
    assert not np.array_equal(switched.force[100], pd.force[100])
    assert np.array_equal(switched.truth[:101], pd.truth[:101])  # the state at 100 is pd's; the force there is not


def test_run_folder_names_every_scheduled_law():
    import datetime

    from pm5dof_bringup.launch import default_out
    from pm5dof_control.laws import ControlSettings

    when = datetime.datetime(2026, 12, 16, 14, 0, 0)
    switched = ControlSettings("pd", 1.0, 1.0, True, ((5.0, "feedforward"), (6.0, "pd")))
    assert default_out(switched, "case2", when).name == "20261216-140000_pd+feedforward_case2"
    assert default_out(ControlSettings("pd", 1.0, 1.0, True), "case1", when).name == "20261216-140000_pd_case1"


PAPER_SIGNALS = {  # the leading signals as the paper writes them: q(t) and its derivative, by hand
    "control": (lambda t: [0.1 * math.sin(2 * math.pi * t), 0.1 * math.cos(2 * math.pi * t),
                           -0.65 + 0.1 * math.cos(2 * math.pi * t), math.pi / 10 * math.sin(2 * math.pi * t),
                           math.pi / 10 * math.sin(2 * math.pi * t)],
                lambda t: [0.2 * math.pi * math.cos(2 * math.pi * t), -0.2 * math.pi * math.sin(2 * math.pi * t),
                           -0.2 * math.pi * math.sin(2 * math.pi * t), math.pi ** 2 / 5 * math.cos(2 * math.pi * t),
                           math.pi ** 2 / 5 * math.cos(2 * math.pi * t)]),                    # section 5.3
    "fk_motion": (lambda t: [0.14 * math.sin(2 * math.pi * t), 0.14 * math.cos(2 * math.pi * t),
                             -0.65 + 0.12 * math.cos(2 * math.pi * t), 0.0, 0.0],
                  lambda t: [0.28 * math.pi * math.cos(2 * math.pi * t), -0.28 * math.pi * math.sin(2 * math.pi * t),
                             -0.24 * math.pi * math.sin(2 * math.pi * t), 0.0, 0.0]),          # Fig. 8
    "validation_periodic": (lambda t: [0.0, 0.0, -0.6 + 0.05 * math.sin(math.pi * t / 2), 0.0, 0.0],
                            lambda t: [0.0, 0.0, 0.025 * math.pi * math.cos(math.pi * t / 2), 0.0, 0.0]),  # Fig. 4b
    "validation_positioning": (lambda t: [0.0, 0.0, -0.55, 0.0, 0.0], lambda t: [0.0] * 5),       # Fig. 4a
}


@pytest.mark.parametrize("name", sorted(PAPER_SIGNALS))
@pytest.mark.parametrize("t", [0.137, 1.9])
def test_every_shipped_signal_is_the_papers_at_two_instants(name, t):
    from pm5dof_trajectory.signals import load_signals

    sinusoids = {name for name, signal in load_signals().items() if signal.kind == "sinusoid"}
    assert sinusoids == set(PAPER_SIGNALS), "a new sinusoid of config/signals/ needs its pin here"
    q, qd, qdd = load_signal(name).evaluate(t)
    position, rate = PAPER_SIGNALS[name]
    assert np.allclose(q, position(t), rtol=0, atol=1e-15) and np.allclose(qd, rate(t), rtol=0, atol=1e-14)
    omega, centre = {"control": (2 * math.pi, -0.65), "fk_motion": (2 * math.pi, -0.65),
                     "validation_periodic": (math.pi / 2, -0.6), "validation_positioning": (0.0, -0.55)}[name]
    offset = np.array([0.0, 0.0, centre, 0.0, 0.0])
    assert np.allclose(qdd, -omega ** 2 * (np.array(position(t)) - offset), rtol=0, atol=1e-13)  # a sinusoid's


def test_a_signal_is_frozen_and_its_speed_changes_only_as_allowed():
    import dataclasses

    from pm5dof_graph.params import named
    from pm5dof_loop.graph import GRAPH

    signal = load_signal("control")
    with pytest.raises(dataclasses.FrozenInstanceError):
        signal.omega = 1.0
    assert signal.with_omega(0.0).omega == 0.0 and signal.with_omega(0.5).omega == 0.5  # at rest, and slow
    assert signal.omega == 2 * math.pi  # with_omega makes a new signal
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match=rf"^omega must be a finite number >= 0, got {bad}$"):
            signal.with_omega(bad)
    omega = named(GRAPH.parameter_tables()["trajectory"], "signal.omega")
    assert omega.read_only and omega.descriptor().read_only  # a run's speed is fixed once it starts


def test_the_closed_loop_gives_its_pinned_numbers():
    """The plain loop's tracking errors over 0.5 s for each controller and case, and where it ends, against the
    numbers tests/data/pin_closed_loop.py stored (the loop is deterministic: a wrong gain, signal, tolerance or
    model moves them; orderings alone did not catch a Newton tolerance of 1e-2 or a wrong alpha amplitude)."""
    import importlib.util
    import json
    from pathlib import Path

    data = Path(__file__).resolve().parents[1] / "data"
    stored = json.loads((data / "closed_loop.json").read_text())
    spec = importlib.util.spec_from_file_location("pin_closed_loop", data / "pin_closed_loop.py")
    pin = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(pin)
    assert stored["duration"] == pin.DURATION
    computed = pin.pins()
    assert set(computed) == set(stored["runs"]) and len(computed) == 8
    for name, values in stored["runs"].items():
        for key in ("rms", "max", "final_q"):
            assert np.allclose(computed[name][key], values[key], rtol=1e-9, atol=1e-12), (name, key)


def reference_first_failure(signal, mechanism, duration, period, force_limit):
    """The pre-flight check as it was, one sample at a time: the first failing sample, or None."""
    for k in range(int(round(duration / period)) + 1):
        q, qd, qdd = signal.evaluate(k * period)
        if (mechanism.stroke_violation(mechanism.leg_lengths(q)) or mechanism.conditioning_violation(q)
                or not np.max(np.abs(mechanism.inverse_dynamics(q, qd, qdd))) <= force_limit):
            return k
    return None


@pytest.mark.parametrize("change", ["fast", "short screws", "strict conditioning", "none"])
def test_the_batched_preflight_check_finds_the_sample_a_per_sample_one_finds(mechanism, change):
    """The pre-flight check runs over all samples in generated-C batches (Mechanism.path_terms): it names the
    same first failing sample as the per-sample check it replaced, across batch boundaries."""
    import dataclasses

    signal, checked = load_signal("control"), mechanism
    limit = 20000.0
    if change == "fast":  # the force limit, in the first batch
        signal, limit = signal.with_omega(20.0), 1585.0
    elif change == "short screws":  # a slow signal whose legs grow: the stroke fails in the second batch
        signal = signal.with_omega(1.0)
        checked = Mechanism(dataclasses.replace(mechanism.parameters, l_total=0.89), mechanism.limits)
    elif change == "strict conditioning":
        signal = signal.with_omega(1.0)
        checked = Mechanism(mechanism.parameters, dataclasses.replace(mechanism.limits, max_condition=6.8))
    expected = reference_first_failure(signal, checked, 2.5, 0.001, limit)
    assert (expected is None) == (change == "none"), expected
    assert expected is None or expected > (1000 if change != "fast" else 100)
    if expected is None:
        check_trajectory(signal, checked, 2.5, 0.001, limit)
        return
    with pytest.raises(WorkspaceError, match=f"at t = {expected * 0.001:.3f} s"):
        check_trajectory(signal, checked, 2.5, 0.001, limit)


def test_the_preflight_check_includes_its_ends_and_its_limits(mechanism):
    """The check covers samples 0..N (the run's last state too), and a value exactly at a limit is allowed: the
    region's bounds, the stroke, the conditioning and the force limit are inclusive."""
    import dataclasses

    from pm5dof_trajectory.signals import SinusoidalSignal

    fast = load_signal("control").with_omega(20.0)
    forces = mechanism.path_terms(*fast.evaluate_many(np.arange(253) * 0.001))[2]
    first = int(np.argmax(np.abs(forces).max(axis=1) > 1585.0))
    assert first == 252
    leg = int(np.argmax(np.abs(forces[first])))
    with pytest.raises(WorkspaceError, match=rf"at t = 0.252 s needs -?[\d.]+ N on leg {leg + 1} just to follow it"):
        check_trajectory(fast, mechanism, 0.252, 0.001, 1585.0)  # the failing sample is the last one
    check_trajectory(fast, mechanism, 0.251, 0.001, 1585.0)      # one sample short of it: nothing to refuse

    still = SinusoidalSignal("still", np.array([0.0, 0.0, -0.5, 0.0, 0.0]), np.zeros(5), np.zeros(5), 0.0)
    check_trajectory(still, mechanism, 0.01, 0.001)              # z on the region's upper bound
    low = dataclasses.replace(still, offset=np.array([0.0, 0.0, -0.8, 0.0, 0.0]))
    check_trajectory(low, mechanism, 0.01, 0.001)                # and on its lower bound
    legs, jacobians, _ = mechanism.path_terms(still.offset[None], np.zeros((1, 5)), np.zeros((1, 5)))
    exact = Mechanism(dataclasses.replace(mechanism.parameters, l_total=float(legs.max())),
                      dataclasses.replace(mechanism.limits, leg_length_min=float(legs.min()),
                                          max_condition=float(np.linalg.cond(jacobians)[0])))
    holding = exact.path_terms(still.offset[None], np.zeros((1, 5)), np.zeros((1, 5)))[2]  # its own masses
    check_trajectory(still, exact, 0.01, 0.001, float(np.abs(holding).max()))  # every limit met exactly


def test_the_laws_declarations_and_their_edges(mechanism):
    """What each law needs, its parameters' rules, a law without friction compensation, a half-given estimate,
    and the switch syntax's edges (the mutation survivors of laws.py)."""
    import dataclasses

    from pm5dof_control.laws import CONTROL, ControlSettings, parse_switches
    from pm5dof_graph.params import ConfigError

    assert [make_law(name, mechanism, 1.0, 1.0, None).needs_estimate for name in ("pd", "feedforward",
                                                                                 "computed_torque")] == [
        False, False, True]
    params = {param.name: param for param in CONTROL}
    assert not params["controller"].read_only and not params["controller"].descriptor().read_only  # live switch
    assert not params["kp"].read_only and not params["kv"].read_only  # the gains: live
    assert params["switches"].read_only and params["friction_compensation"].read_only
    with pytest.raises(ConfigError, match="must be > 0"):
        params["kp"].check(0.0)
    assert params["kv"].check(0.0) == 0.0 and params["kv"].check(0.5) == 0.5
    with pytest.raises(ConfigError, match="must be >= 0.0"):
        params["kv"].check(-1.0)
    settings = ControlSettings("pd", 1.0, 1.0, True, ((1.0, "feedforward"),))
    assert settings.laws == ("pd", "feedforward")
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.kp = 2.0
    # feedforward without friction compensation: the model's terms alone, five of them
    q_d, qd_d, qdd_d = load_signal("control").evaluate(0.3)
    lengths, rates = mechanism.leg_state(q_d, qd_d)
    bare = make_law("feedforward", mechanism, 20000.0, 400.0, None)
    force = bare.compute(Sample(q_d, qd_d, qdd_d, lengths, rates))
    assert force.shape == (5,) and np.allclose(force, mechanism.inverse_dynamics(q_d, qd_d, qdd_d), atol=1e-9)
    for half in (dict(q_hat=q_d), dict(qd_hat=qd_d)):  # an estimate given in half is no estimate
        with pytest.raises(ValueError, match="needs the forward-kinematics estimate"):
            make_law("computed_torque", mechanism, 1.0, 1.0, None).compute(Sample(q_d, qd_d, qdd_d, lengths, rates,
                                                                                   **half))
    assert parse_switches("0:pd, 0.5:feedforward") == ((0.0, "pd"), (0.5, "feedforward"))  # from the start
    for text in ("x:pd", "five:pd"):
        with pytest.raises(ValueError, match="write TIME:LAW with TIME in seconds >= 0"):
            parse_switches(text)
    with pytest.raises(ValueError, match="must increase"):
        parse_switches("5:pd,5:feedforward")


def test_live_gains_and_a_laws_own_live_parameter_reach_the_laws_they_are_for(mechanism):
    """``Laws.apply``: the gains go to every law built and to the laws built later; ``laws.<name>.<param>`` to
    that law alone, and to its values if it is built later; the next command computed is the new gains' (eq. 32
    recomputed), and a law built from the same values before and after gives the same command (nothing else
    changed)."""
    from pm5dof_control.laws import ControlLaw, LawContext, Laws
    from pm5dof_graph.params import Param

    class Scaled(ControlLaw):
        name = "scaled"
        parameters = (Param("scale", default=1.0, positive=True, read_only=False, description="a factor"),)

        def compute(self, sample):
            return self.params["scale"] * np.full(5, self.kp)

    context = LawContext(mechanism, 20000.0, 400.0, None, 0.001)
    laws = Laws(context, {"controller": "pd"})
    pd = laws["pd"]
    q_d, qd_d = np.array([0.01, 0.1, -0.55, 0.02, -0.01]), np.array([0.02, 0.0, 0.01, 0.0, 0.1])
    lengths, rates = mechanism.leg_state(np.array([0.0, 0.1, -0.55, 0.0, 0.0]), np.zeros(5))
    sample = Sample(q_d, qd_d, np.zeros(5), lengths, rates)
    desired, desired_rates = mechanism.leg_state(q_d, qd_d)
    before = pd.compute(sample)
    assert np.array_equal(before, 20000.0 * (desired - lengths) + 400.0 * (desired_rates - rates))
    assert laws.apply({"kp": 15000.0, "kv": 300.0, "controller": "pd"}) == ["kp", "kv"]
    assert np.array_equal(pd.compute(sample), 15000.0 * (desired - lengths) + 300.0 * (desired_rates - rates))
    assert (laws["feedforward"].kp, laws["feedforward"].kv) == (15000.0, 300.0)  # built after: the new gains
    # a law's own live parameter, by its node's name
    scaled = Scaled.build(laws.context, {})
    laws.built["scaled"] = scaled
    laws.apply({"laws.scaled.scale": 2.0})
    assert np.array_equal(scaled.compute(sample), np.full(5, 30000.0)) and scaled.params == {"scale": 2.0}
    assert laws.values["laws.scaled.scale"] == 2.0 and pd.params == {}


def test_the_three_kinds_build_a_plug_in_from_its_nodes_values_through_one_door(mechanism):
    """``Kind.build(name, context, node values)`` for a law, an estimator and a signal: each gets its own
    parameters from its section of its node's values (defaults where none), the paper's as a user's."""
    from pm5dof_control.laws import LAWS, LawContext
    from pm5dof_fk.estimators import ESTIMATORS, EstimatorContext, NewtonEstimator
    from pm5dof_trajectory.signals import SIGNALS, SignalContext, SinusoidalSignal

    law = LAWS.build("pd", LawContext(mechanism, 1.0, 2.0), {"laws.pd.nothing": 1})
    assert (law.name, law.kp, law.kv, law.params) == ("pd", 1.0, 2.0, {})
    estimator = ESTIMATORS.build("newton", EstimatorContext.around(mechanism, {"tolerance": 1e-9}), {})
    assert isinstance(estimator, NewtonEstimator) and estimator.tolerance == 1e-9
    assert estimator.context.settings["fallback"] is True  # the shipped config/fk.yaml where none was given
    values = {"signal.offset": [0.0, 0.1, -0.55, 0.0, 0.0], "signal.amplitude": [0.01] * 5, "signal.phase": [0.0] * 5,
              "signal.omega": 3.0, "signal.kind": "sinusoid", "signal.name": "s"}
    signal = SIGNALS.build("sinusoid", SignalContext("s"), values)
    assert isinstance(signal, SinusoidalSignal) and signal.omega == 3.0
    assert [p.name for p in SIGNALS.own_parameters(SinusoidalSignal)] == [
        "signal.offset", "signal.amplitude", "signal.phase", "signal.omega"]
    assert [p.name for p in LAWS.own_parameters(LAWS.load("computed_torque"))] == []
    assert LAWS.section(type(law)) == "laws.pd." and ESTIMATORS.section(NewtonEstimator) == "estimators.newton."


def test_a_runs_configuration_is_read_once_and_each_part_built_from_its_nodes_values(tmp_path):
    """``RunConfig``: the files read once, every node's values; each part as its node builds it (the same
    signal, settings and mechanism a node's own factory gives), each node on its own mechanism (a model mismatch
    in the controller's section acts on its laws alone), the mechanism built once per node."""
    import yaml

    from pm5dof_control.laws import ControlSettings
    from pm5dof_loop.choices import RunChoices
    from pm5dof_loop.graph import CONTROLLER, ESTIMATOR, PLANT, TRAJECTORY
    from pm5dof_loop.run import RunConfig
    from pm5dof_trajectory.signals import signal_from_values

    heavier = tmp_path / "mismatch.yaml"
    heavier.write_text(yaml.safe_dump({f"/**/{CONTROLLER}": {"ros__parameters": {"mechanism": {"m3": 18.0}}}}))
    config = RunConfig.of_scenario("case2", [heavier], RunChoices(controller="pd", duration=0.5, seed=4))
    assert (config.control, config.samples, config.sample_period) == (
        ControlSettings.from_values(config.node(CONTROLLER)), 500, 0.001)
    assert config.control.controller == "pd" and config.node(PLANT)["disturbance.seed"] == 4
    signal, same = config.signal, signal_from_values(config.node(TRAJECTORY))
    assert all(np.array_equal(a, b) for a, b in zip(signal.evaluate(0.123), same.evaluate(0.123), strict=True))
    assert config.signal is signal  # built once
    assert config.mechanism(CONTROLLER).parameters.m3 == 18.0 and config.mechanism(PLANT).parameters.m3 == 15.0
    assert config.mechanism(CONTROLLER) is config.mechanism(CONTROLLER)  # built once
    assert config.laws()["pd"].mechanism.parameters.m3 == 18.0
    assert config.estimator().mechanism.parameters.m3 == config.mechanism(ESTIMATOR).parameters.m3 == 15.0
    assert config.estimator() is not config.estimator()  # a new one per use: an estimator has state
    assert config.machine().mechanism.parameters.m3 == 15.0


def test_the_law_pages_template_runs_and_its_tables_name_what_the_code_has(mechanism):
    """docs/laws.md: its template law, executed as written, computes eq. 32 with its damping scale, takes a live
    value of its own parameter, and every Sample field, law attribute and mechanism method its tables name
    exists."""
    import re
    from pathlib import Path

    from pm5dof_control.laws import LAWS, LawContext, Laws, Sample

    page = (Path(__file__).resolve().parents[2] / "docs" / "laws.md").read_text()
    code = re.search(r"```python\n(.*?)```", page, re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "docs/laws.md", "exec"), namespace)
    law_class = namespace["DampedPD"]
    context = LawContext(mechanism, 20000.0, 400.0, None, 0.001)
    law = law_class.build(context, LAWS.own_values(law_class, {}))
    pose, rate = np.array([0.01, 0.1, -0.55, 0.02, -0.01]), np.array([0.02, 0.0, 0.01, 0.0, 0.1])
    lengths, rates = mechanism.leg_state(np.array([0.0, 0.1, -0.55, 0.0, 0.0]), np.zeros(5))
    sample = Sample(pose, rate, np.zeros(5), lengths, rates)
    desired, desired_rates = mechanism.leg_state(pose, rate)
    assert np.array_equal(law.compute(sample), 20000.0 * (desired - lengths) + 400.0 * (desired_rates - rates))
    laws = Laws(context, {})
    laws.built[law.name] = law
    laws.apply({"laws.damped_pd.damping_scale": 2.0})
    assert np.array_equal(law.compute(sample), 20000.0 * (desired - lengths) + 2.0 * 400.0 * (desired_rates - rates))
    assert [param.name for param in LAWS.own_parameters(law_class)] == ["laws.damped_pd.damping_scale"]
    assert not LAWS.own_parameters(law_class)[0].read_only
    # the tables name what the code has
    sample_fields = {name for row in re.findall(r"^\| `([a-z_]+)`(?:, `([a-z_]+)`)?(?:, `([a-z_]+)`)? \|",
                                                 page.split("## What a law sees")[1].split("## What a law")[0], re.M)
                     for name in row if name}
    assert sample_fields == set(Sample.__dataclass_fields__), sample_fields  # every field, and no other
    methods = set(re.findall(r"^\| `([a-z_]+)\(", page, re.M)) | set(re.findall(r"`, `([a-z_]+)\(", page))
    assert len(methods) >= 12 and all(callable(getattr(mechanism, name, None)) for name in methods), methods
    for attribute in ("kp", "kv", "params", "mechanism", "friction", "context"):
        assert hasattr(law, attribute), attribute
    assert callable(law.friction_compensation) and callable(law.on_parameters) and callable(law.on_activate)
