"""The legs' sensors and drives (issue 34, pm5dof_plant.hardware): quantisation, noise, differenced rates, delays
and the drives' lag, each against what it must be; off, nothing changes; on, the graph equals the plain loop."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from pm5dof_graph.params import ConfigError
from pm5dof_loop.graph import load_config
from pm5dof_plant.assembly import SimulatedPlant
from pm5dof_plant.hardware import HARDWARE, ActuatorParameters, LegDrives, LegSensors, SensorParameters
from pm5dof_plant.scenario import run_files

T = 0.001
TRUE_LENGTHS = np.array([0.81234567, 0.90000049, 1.00000051, 0.72345678, 0.6543210987])


DECLARED = {param.name: param.default for param in HARDWARE}  # every setting off


def sensor_parameters(**values) -> SensorParameters:
    return SensorParameters.from_values({**DECLARED, **{f"sensors.{name}": v for name, v in values.items()}})


def actuator_parameters(**values) -> ActuatorParameters:
    return ActuatorParameters.from_values({**DECLARED, **{f"actuators.{name}": v for name, v in values.items()}})


def sensors(**values) -> LegSensors:
    return LegSensors(sensor_parameters(**values), T)


def motion(count: int):
    """Leg lengths moving as L_i(t) = L0_i + A sin(w t + i) and their exact rates, at t_k = k T."""
    t = np.arange(count)[:, None] * T
    phase, amplitude, omega = np.arange(5), 0.01, 2 * math.pi
    return (TRUE_LENGTHS + amplitude * np.sin(omega * t + phase), amplitude * omega * np.cos(omega * t + phase),
            -amplitude * omega ** 2 * np.sin(omega * t + phase), t[:, 0])


def test_an_encoder_reports_whole_counts_within_half_a_count_of_the_truth():
    lengths, rates, _, _ = motion(2000)
    for resolution in (1e-6, 1e-5, 2.5e-7):
        encoder = sensors(resolution=resolution)
        measured = np.array([encoder.measure(L, Ld)[0] for L, Ld in zip(lengths, rates, strict=True)])
        counts = measured / resolution
        assert np.max(np.abs(counts - np.round(counts))) < 1e-6  # whole counts
        assert np.max(np.abs(measured - lengths)) <= resolution / 2 * (1 + 1e-9)
        assert np.max(np.abs(measured - lengths)) > resolution / 2 * 0.9  # and not finer


def test_the_length_noise_has_its_standard_deviation_and_its_seed():
    lengths, rates, _, _ = motion(1)
    draws = {}
    for seed in (3, 3, 4):
        noisy = sensors(noise=2e-6, seed=seed)
        draws.setdefault(seed, []).append(np.array([noisy.measure(lengths[0], rates[0])[0] - lengths[0]
                                                    for _ in range(20000)]))
    first, again = draws[3]
    assert np.array_equal(first, again)  # reproducible by its seed
    assert not np.array_equal(first, draws[4][0])
    assert abs(first.std() / 2e-6 - 1) < 0.02 and abs(first.mean()) < 3 * 2e-6 / math.sqrt(first.size)
    rate_sensor = sensors(rate="sensor", rate_noise=1e-3, seed=3)
    rate_error = np.array([rate_sensor.measure(lengths[0], rates[0])[1] - rates[0] for _ in range(20000)])
    assert abs(rate_error.std() / 1e-3 - 1) < 0.02
    assert abs(np.corrcoef(rate_error.ravel(), first.ravel())[0, 1]) < 0.03  # its own stream


def test_a_differenced_rate_is_the_derivative_at_the_half_sample_to_second_order():
    """(L_k - L_k-1) / T is L'(t_k - T/2) + O(T^2): against L'(t_k) it is off by T/2 L'' (first order)."""
    lengths, rates, accelerations, t = motion(3000)
    differencing = sensors(rate="difference")
    reported = np.array([differencing.measure(L, Ld)[1] for L, Ld in zip(lengths, rates, strict=True)])
    assert not reported[0].any()  # no reading before the first: the machine starts at rest
    midpoint = 0.01 * 2 * math.pi * np.cos(2 * math.pi * (t[1:, None] - T / 2) + np.arange(5))
    second_order = T ** 2 / 24 * 0.01 * (2 * math.pi) ** 3  # the central difference's T^2 / 24 * max |L'''|
    assert 0.99 * second_order < np.max(np.abs(reported[1:] - midpoint)) < 1.01 * second_order
    first_order = reported[1:] - rates[1:]
    assert np.allclose(first_order, -T / 2 * accelerations[1:], rtol=0, atol=4 * second_order * 1.01)  # T^2 / 6
    # the low-pass: a constant rate is reached as 1 - (1 - a)^n, a = 1 - exp(-2 pi f T)
    ramp = TRUE_LENGTHS + 0.02 * np.arange(400)[:, None] * T
    for cutoff in (0.5, 100.0):  # below 1 Hz too
        filtered = sensors(rate="difference", rate_filter=cutoff)
        out = np.array([filtered.measure(L, np.zeros(5))[1] for L in ramp])
        a = 1 - math.exp(-2 * math.pi * cutoff * T)
        n = np.arange(400)[1:]
        assert np.allclose(out[1:, 0], 0.02 * (1 - (1 - a) ** n), rtol=1e-9, atol=1e-12), cutoff


@pytest.mark.parametrize("setting", [dict(resolution=1e-6), dict(noise=1e-6), dict(delay=2),
                                     dict(resolution=1e-6, rate="exact", rate_noise=1e-3)])
def test_exact_rates_are_the_true_rates_whatever_the_lengths_setting(setting):
    """``sensors.rate: exact`` with a length setting on: the rates reported are the true ones (of the reading's
    sample), the rate noise unused."""
    lengths, rates, _, _ = motion(50)
    machine = sensors(**setting)
    reported = [machine.measure(L, Ld)[1] for L, Ld in zip(lengths, rates, strict=True)]
    delay = setting.get("delay", 0)
    for k, rate in enumerate(reported):
        assert np.array_equal(rate, rates[max(k - delay, 0)]), (setting, k)


@pytest.mark.parametrize("setting, words", [
    (dict(), "ideal (exact lengths and rates)"),
    (dict(resolution=1e-6), "encoder 1 um, rates exact"),
    (dict(noise=2e-6), "lengths exact, noise 2 um, rates exact, seed 11"),
    (dict(rate="sensor", rate_noise=3e-3), "lengths exact, rate sensor, noise 3 mm/s, seed 11"),
    (dict(rate="sensor"), "lengths exact, rate sensor, noise 0 mm/s"),
    (dict(rate="difference"), "lengths exact, rates by difference"),
    (dict(rate="difference", rate_filter=150.0), "lengths exact, rates by difference, 150 Hz low-pass"),
    (dict(rate_noise=3e-3, resolution=1e-6), "encoder 1 um, rates exact"),  # the rate noise of no rate sensor
    (dict(delay=1), "lengths exact, rates exact, delay 1 sample"),
    (dict(delay=2), "lengths exact, rates exact, delay 2 samples"),
    (dict(noise=1e-6, seed=4), "lengths exact, noise 1 um, rates exact, seed 4"),
])
def test_each_sensor_setting_alone_is_said_in_words(setting, words):
    """What run.json, the bag and the summary say of the sensors: each setting alone, the plural at 2."""
    assert sensor_parameters(**setting).describe() == words


@pytest.mark.parametrize("setting, words", [
    (dict(), "ideal (the force acts at once)"), (dict(delay=1), "delay 1 sample"), (dict(delay=2), "delay 2 samples"),
    (dict(bandwidth=40.0), "first-order lag 40 Hz"), (dict(delay=3, bandwidth=0.5), "delay 3 samples, first-order "
                                                                                  "lag 0.5 Hz")])
def test_each_drive_setting_alone_is_said_in_words(setting, words):
    assert actuator_parameters(**setting).describe() == words


@pytest.mark.parametrize("delay", [1, 3])
def test_a_measurement_delay_of_d_samples_shifts_the_report_by_exactly_d(delay):
    lengths, rates, _, _ = motion(500)
    options = dict(resolution=1e-6, noise=1e-6, rate="difference", rate_filter=300.0, seed=5)
    prompt, late = sensors(**options), sensors(**options, delay=delay)
    now = [prompt.measure(L, Ld) for L, Ld in zip(lengths, rates, strict=True)]
    later = [late.measure(L, Ld) for L, Ld in zip(lengths, rates, strict=True)]
    for k in range(500):
        source = now[max(k - delay, 0)]
        assert np.array_equal(later[k][0], source[0]) and np.array_equal(later[k][1], source[1])


def test_a_drive_of_bandwidth_f_reaches_63_percent_of_a_step_in_one_over_2_pi_f():
    for bandwidth in (0.5, 20.0, 50.0, 200.0):  # below 1 Hz too
        holding = np.full(5, 100.0)
        drives = LegDrives(actuator_parameters(bandwidth=bandwidth), T, holding)
        step = np.full(5, 1100.0)
        applied = np.array([drives.apply(step) for _ in range(2000)])
        tau = 1 / (2 * math.pi * bandwidth)
        # the mean force over sample k: the exact lag's average over [kT, (k+1)T]
        k = np.arange(2000)
        exact = 1100.0 - 1000.0 * tau / T * (np.exp(-k * T / tau) - np.exp(-(k + 1) * T / tau))
        assert np.allclose(applied[:, 0], exact, rtol=1e-12)
        state = 1100.0 - 1000.0 * np.exp(-(k + 1) * T / tau)  # the force at the end of each sample
        reached = (np.argmax(state >= 100.0 + 0.632 * 1000.0) + 1) * T
        assert abs(reached - tau) <= T
        assert abs(applied[:, 0].sum() * T - (1100.0 * 2.0 - 1000.0 * tau * (1 - math.exp(-2.0 / tau)))) < 1e-9


def test_an_actuator_delay_shifts_the_force_by_whole_samples_from_the_holding_force():
    holding = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    drives = LegDrives(actuator_parameters(delay=2), T, holding)
    commands = [np.full(5, float(k)) for k in range(10)]
    applied = [drives.apply(command) for command in commands]
    assert np.array_equal(applied[0], holding) and np.array_equal(applied[1], holding)
    assert all(np.array_equal(applied[k], commands[k - 2]) for k in range(2, 10))


def _files(tmp_path, plant: dict, scenario: str = "case2"):
    path = tmp_path / "hardware.yaml"
    path.write_text(yaml.safe_dump({"/**/plant": {"ros__parameters": plant}}))
    return run_files(scenario, [path])


def test_the_sections_are_checked_like_every_key_and_off_by_default(tmp_path):
    plant = load_config(run_files("case2"))["plant"]
    assert SensorParameters.from_values(plant).ideal and ActuatorParameters.from_values(plant).ideal
    with pytest.raises(ConfigError, match=r"unknown parameter 'sensors.resolutoin'; did you mean "
                                          r"'sensors.resolution'"):
        load_config(_files(tmp_path, {"sensors": {"resolutoin": 1e-6}}))
    with pytest.raises(ConfigError, match=r"sensors.rate: 'tachometer' is not one of exact, sensor, difference"):
        load_config(_files(tmp_path, {"sensors": {"rate": "tachometer"}}))
    with pytest.raises(ConfigError, match=r"actuators.delay: expected an integer"):
        load_config(_files(tmp_path, {"actuators": {"delay": 1.5}}))
    ideal = SimulatedPlant.from_values(plant)
    lengths, rates, _, _ = ideal.plant.measure()
    reported = ideal.sensors.measure(lengths, rates)
    assert reported[0] is lengths and reported[1] is rates  # passed through untouched
    force = np.ones(5)
    assert ideal.drives.apply(force) is force


# each setting's range as the docs give it: (lowest accepted, highest accepted; None: unbounded), and a step past
BOUNDS = {"sensors.resolution": (0.0, 1e-3), "sensors.noise": (0.0, 1e-3), "sensors.rate_noise": (0.0, 1.0),
          "sensors.rate_filter": (0.0, 1e5), "sensors.delay": (0, 100), "sensors.seed": (0, None),
          "actuators.delay": (0, 100), "actuators.bandwidth": (0.0, 1e6)}


def _section(name: str, value) -> dict:
    group, key = name.split(".")
    return {group: {key: value}}


@pytest.mark.parametrize("name", sorted(BOUNDS))
def test_each_setting_is_accepted_at_its_bounds_and_refused_past_them(tmp_path, name):
    """Each sensor and drive setting alone: its lowest and highest values load and reach the plant's parameters
    as given; a step below the lowest or above the highest is refused naming the setting and its bound."""
    low, high = BOUNDS[name]
    integer = isinstance(low, int)
    for value in (low, high) if high is not None else (low, 2**40):
        plant = load_config(_files(tmp_path, _section(name, value)))["plant"]
        assert plant[name] == value and type(plant[name]) is type(value), (name, value)
    step = 1 if integer else (high or 1.0) * 0.5
    with pytest.raises(ConfigError, match=rf"{name}: must be >= {low}, got {low - step}"):
        load_config(_files(tmp_path, _section(name, low - step)))
    if high is not None:
        with pytest.raises(ConfigError, match=rf"{name}: must be <= {high}, got {high + step}"):
            load_config(_files(tmp_path, _section(name, high + step)))


def test_a_noise_seed_changes_the_reported_legs_and_nothing_of_the_truth_at_the_first_sample(tmp_path):
    machines = [SimulatedPlant.from_values(load_config(_files(tmp_path, {"sensors": {"noise": 1e-6, "seed": seed}}))
                                           ["plant"]) for seed in (1, 2)]
    reports = [machine.sensors.measure(*machine.plant.measure()[:2]) for machine in machines]
    assert not np.array_equal(reports[0][0], reports[1][0])
    assert np.array_equal(machines[0].plant.q, machines[1].plant.q)
    assert np.array_equal(machines[0].plant.measure()[0], machines[1].plant.measure()[0])  # the true legs
    disturbances = [machine.disturbance.sample(0) for machine in machines]
    assert np.array_equal(*disturbances)  # the disturbance's own seed is not the sensors'


def test_the_machine_scenario_says_what_it_is_and_the_laws_keep_their_order():
    from pm5dof_loop.simulation import simulate_scenario
    from pm5dof_plant import hardware

    plant = load_config(run_files("machine"))["plant"]
    assert hardware.describe(plant) == {
        "sensors": "encoder 1 um, noise 0.5 um, rates by difference, 500 Hz low-pass, delay 1 sample, seed 11",
        "actuators": "delay 1 sample, first-order lag 200 Hz"}
    errors = {}
    for law in ("pd", "computed_torque"):
        result = simulate_scenario("machine", law, 1.0, fk_method="newton")
        ideal = simulate_scenario("case2", law, 1.0, fk_method="newton")
        errors[law] = [np.sqrt(np.mean(np.sum(r.position_error[500:, :3] ** 2, axis=1))) for r in (result, ideal)]
    assert errors["computed_torque"][0] < errors["pd"][0]  # computed torque still leads
    assert errors["computed_torque"][0] > 2 * errors["computed_torque"][1]  # but loses most to the machine


@pytest.mark.ros
def test_the_graph_equals_the_plain_loop_on_the_machine_and_says_which_it_was(tmp_path):
    from graph_helpers import launch
    from pm5dof_bag.reader import read_run
    from pm5dof_loop.simulation import simulate_scenario

    out = tmp_path / "machine"
    process = launch(out, "--scenario", "machine", "--controller", "computed_torque", "--fk", "newton",
                     "--duration", "0.5", "--seed", "3")
    assert process.returncode == 0, process.stderr
    expected = ("sensors: encoder 1 um, noise 0.5 um, rates by difference, 500 Hz low-pass, delay 1 sample, seed 11; "
                "actuators: delay 1 sample, first-order lag 200 Hz")
    assert expected in process.stdout
    assert ("legs: sensors encoder 1 um, noise 0.5 um, rates by difference, 500 Hz low-pass, delay 1 sample, "
            "seed 11; actuators delay 1 sample, first-order lag 200 Hz") in process.stderr
    run = read_run(out / "bag")
    info = json.loads((out / "run.json").read_text())
    assert info["sensors"] == run.custom_data["sensors"] and info["actuators"] == run.custom_data["actuators"]
    reference = simulate_scenario("machine", "computed_torque", 0.5, fk_method="newton", seed=3)
    order = np.argsort(run["/pm5dof/truth"].fields["sample"])
    assert np.array_equal(run["/pm5dof/truth"].fields["q"][order], reference.truth)
    applied = run["/pm5dof/plant_input"]
    assert np.array_equal(applied.fields["force"][np.argsort(applied.fields["sample"])], reference.force)
    legs = run["/pm5dof/leg_state"].fields["length"][np.argsort(run["/pm5dof/leg_state"].fields["sample"])]
    counts = legs / 1e-6
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6  # what the encoders report, recorded
