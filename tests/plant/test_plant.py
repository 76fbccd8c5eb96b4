"""The plant integrator: energy, dissipation, accuracy against a finer step, the disturbance generator."""
import dataclasses

import numpy as np
import pytest

from pm5dof_loop.simulation import simulate_scenario
from pm5dof_plant import CuttingDisturbance, Mechanism, Plant, limb_friction, load_plant
from pm5dof_plant.parameters import FrictionParameters

Q0 = np.array([0.02, -0.03, -0.62, 0.05, -0.04])
QD0 = np.array([0.05, -0.04, 0.06, 0.3, -0.25])


@pytest.fixture(scope="module")
def config():
    return load_plant()


def total_energy(mechanism, plant):
    return mechanism.kinetic_energy(plant.q, plant.qd) + mechanism.potential_energy(plant.q)


@pytest.mark.parametrize("g", [9.8, 0.0])
def test_energy_conserved_without_forces(config, g):
    """F = Ff = N = 0 for 1 s (with gravity the platform falls freely): |dE| <= 1e-6 J."""
    _, _, integrator = config
    base = Mechanism.from_config()
    mechanism = Mechanism(dataclasses.replace(base.parameters, g=g), base.limits)
    plant = Plant(mechanism, integrator, None, Q0, QD0)
    start = total_energy(mechanism, plant)
    drift = 0.0
    for _ in range(1000):
        plant.step(np.zeros(5))
        drift = max(drift, abs(total_energy(mechanism, plant) - start))
    assert drift <= 1e-6
    assert np.max(np.abs(plant.q - Q0)) > 0.05  # it really moved


def test_constant_leg_forces_do_work_friction_dissipates(config):
    """Constant F has potential -F.L: T + V - F.L is conserved without friction and decreases with it."""
    friction, _, integrator = config
    mechanism = Mechanism.from_config()
    force = mechanism.holding_forces(Q0) * 1.02
    for with_friction in (False, True):
        plant = Plant(mechanism, integrator, friction if with_friction else None, Q0, QD0)
        energies = []
        for _ in range(500):
            energies.append(total_energy(mechanism, plant) - force @ mechanism.leg_lengths(plant.q))
            plant.step(force)
        energies = np.array(energies)
        if with_friction:
            assert np.all(np.diff(energies) <= 1e-9)
            assert energies[-1] < energies[0] - 0.01
        else:
            assert np.max(np.abs(energies - energies[0])) <= 1e-8


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_integrator_accuracy_against_a_16_times_finer_step(config, case):
    """1 s of the section 5.3 trajectory under joint PD: max |dq| against 1/16 of the step <= 1e-8."""
    _, _, integrator = config
    coarse = simulate_scenario(case, "pd", 1.0)
    fine = simulate_scenario(case, "pd", 1.0, substeps=16 * integrator.substeps)
    assert np.max(np.abs(coarse.truth - fine.truth)) <= 1e-8
    # and the finer step is not the same computation: a 1-substep run is measurably worse
    rough = simulate_scenario(case, "pd", 1.0, substeps=1)
    assert np.max(np.abs(rough.truth - fine.truth)) > 3 * np.max(np.abs(coarse.truth - fine.truth))


def test_force_and_disturbance_are_held_over_the_sample(config):
    """One sample with F and N held equals the same sample driven through forward_dynamics by hand (RK4)."""
    friction, _, integrator = config
    mechanism = Mechanism.from_config()
    force, noise = np.array([-60.0, -50, -48, -30, -35]), np.array([200.0, -100, 50, 0, 0])
    plant = Plant(mechanism, integrator, friction, Q0, QD0, substeps=1)
    plant.step(force, noise)

    def rhs(q, qd):
        return mechanism.forward_dynamics(q, qd, force, noise, limb_friction(mechanism.jacobian(q) @ qd, friction))

    h, q, qd = integrator.sample_period, Q0, QD0
    k1 = rhs(q, qd)
    k2 = rhs(q + h / 2 * qd, qd + h / 2 * k1)
    k3 = rhs(q + h / 2 * (qd + h / 2 * k1), qd + h / 2 * k2)
    k4 = rhs(q + h * (qd + h / 2 * k2), qd + h * k3)
    q_next = q + h / 6 * (qd + 2 * (qd + h / 2 * k1) + 2 * (qd + h / 2 * k2) + (qd + h * k3))
    qd_next = qd + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.allclose(plant.q, q_next, rtol=0, atol=1e-15)
    assert np.allclose(plant.qd, qd_next, rtol=0, atol=1e-12)
    assert plant.k == 1 and plant.time == pytest.approx(1e-3)


def test_friction_model():
    parameters = FrictionParameters(coulomb=30.0, viscous=200.0, smoothing_velocity=0.01)
    rates = np.array([-1.0, -0.01, 0.0, 0.01, 0.2])
    expected = 30.0 * np.tanh(rates / 0.01) + 200.0 * rates
    assert np.array_equal(limb_friction(rates, parameters), expected)
    assert limb_friction(rates, parameters)[2] == 0.0
    assert np.all(np.sign(limb_friction(rates, parameters)) == np.sign(rates))


def test_disturbance_is_reproducible_bounded_and_indexed_by_sample():
    amplitude = [500.0, 500.0, 500.0, 0.0, 0.0]
    first = CuttingDisturbance(amplitude, seed=3)
    values = np.array([first.sample(k) for k in range(5000)])
    assert np.all(np.abs(values[:, :3]) <= 500.0) and np.all(values[:, 3:] == 0.0)
    assert np.all(np.abs(values[:, :3].mean(axis=0)) < 15.0)          # uniform on [-500, 500]: mean 0
    assert np.allclose(values[:, :3].std(axis=0), 500 / np.sqrt(3), rtol=0.05)
    assert len(np.unique(values[:, 0])) == 5000                       # drawn anew every sample
    second = CuttingDisturbance(amplitude, seed=3)
    assert np.array_equal(second.sample(4321), values[4321])          # random access gives the same value
    assert np.array_equal(np.array([second.sample(k) for k in range(5000)]), values)
    other = CuttingDisturbance(amplitude, seed=4)
    assert not np.array_equal(other.sample(0), values[0])
    with pytest.raises(ValueError, match="5 finite non-negative"):
        CuttingDisturbance([500.0, -1.0, 0, 0, 0], seed=1)


def test_the_disturbance_realisation_is_pinned():
    """Eq. 35's realisation for seed 1 (docs/model.md's amplitudes) at stored samples, on both sides of a block
    boundary: a change of the generator (its block size, its seeding) changes every case-2 result silently."""
    pinned = {0: [11.821624700256717, 450.4636963259353, -355.84038728036626, 0.0, 0.0],
              999: [-151.37958672568232, 76.98176329368734, 251.0713306790604, 0.0, 0.0],
              1000: [-168.12760813189954, 111.89597364565873, 7.632659892416571, 0.0, 0.0],
              2500: [-286.51676322846754, -343.65725463670213, -352.27720949790677, 0.0, 0.0]}
    amplitude = [500.0, 500.0, 500.0, 0.0, 0.0]
    for k, value in pinned.items():
        assert np.array_equal(CuttingDisturbance(amplitude, seed=1).sample(k), value), k  # each from a fresh one
    walked = CuttingDisturbance(amplitude, seed=1)
    assert [walked.sample(k).tolist() for k in sorted(pinned)] == [pinned[k] for k in sorted(pinned)]
    parameters = load_plant()[1]
    assert np.array_equal(CuttingDisturbance.from_parameters(parameters).sample(1000), pinned[1000])
    assert np.array_equal(CuttingDisturbance.from_parameters(parameters, enabled=False).sample(1000), np.zeros(5))
    with pytest.raises(ValueError, match=r"^disturbance amplitude must be 5 finite non-negative numbers, got \[1"):
        CuttingDisturbance([1.0, 2.0], seed=1)
    with pytest.raises(ValueError, match=r"^sample index must be >= 0, got -1$"):
        walked.sample(-1)


def test_the_disturbance_draws_a_block_once(monkeypatch):
    """Samples are drawn 1000 at a time: 2500 consecutive samples take three draws, not one per sample."""
    from pm5dof_plant import disturbance

    draws = []
    real = np.random.default_rng
    monkeypatch.setattr(disturbance.np.random, "default_rng", lambda seed: draws.append(seed) or real(seed))
    generator = CuttingDisturbance([500.0, 500.0, 500.0, 0.0, 0.0], seed=1)
    for k in range(2500):
        generator.sample(k)
    assert draws == [[1, 0], [1, 1], [1, 2]]


def test_the_plants_measurement_and_both_step_paths(config):
    """measure() is the legs, their rates, gamma and the friction at the state (what the plant node publishes);
    the generated-C step and the CasADi fallback (no compiler) integrate alike; a state of the wrong shape is
    refused whichever of q0 and qd0 it is."""
    friction, _, integrator = config
    mechanism = Mechanism.from_config()
    fast = Plant(mechanism, integrator, friction, Q0, QD0)
    lengths, rates, gamma, limb = fast.measure()
    expected_lengths, expected_rates = mechanism.leg_state(Q0, QD0)
    assert np.allclose(lengths, expected_lengths, rtol=0, atol=1e-14)
    assert np.allclose(rates, expected_rates, rtol=0, atol=1e-14)
    assert gamma == pytest.approx(mechanism.gamma(Q0), abs=1e-15)
    assert np.allclose(limb, limb_friction(expected_rates, friction), rtol=0, atol=1e-12)
    fallback = Plant(mechanism, integrator, friction, Q0, QD0)
    fallback._fast = False  # the path taken where no C compiler is found
    force = mechanism.holding_forces(Q0) + 5.0
    for _ in range(20):
        fast.step(force, [10.0, -5.0, 2.0, 0.0, 0.0])
        fallback.step(force, [10.0, -5.0, 2.0, 0.0, 0.0])
    assert fast.k == fallback.k == 20
    assert np.allclose(fast.q, fallback.q, rtol=0, atol=1e-13) and np.allclose(fast.qd, fallback.qd, rtol=0, atol=1e-11)
    assert not np.allclose(fast.q, Q0)  # it moved
    for q0, qd0 in ((np.zeros(4), np.zeros(5)), (np.zeros(5), np.zeros(6))):
        with pytest.raises(ValueError, match=r"^q0 and qd0 must have shape \(5,\)$"):
            Plant(mechanism, integrator, friction, q0, qd0)
