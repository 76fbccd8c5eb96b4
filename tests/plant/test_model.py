"""The mechanism model against reference values, an independent numeric model, and physical invariants."""
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from pm5dof_plant import ForwardKinematicsError, Mechanism, WorkspaceError, compiled, symbolic
from pm5dof_plant.numeric_model import NumericModel

VECTORS = Path(__file__).resolve().parents[1] / "data" / "model_vectors.json"  # origin: tests/data/README.md


def reference_cases():
    return json.loads(VECTORS.read_text())["cases"]  # a missing file fails loudly


def region_poses(mechanism, count, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(mechanism.limits.lower, mechanism.limits.upper, size=(count, 5))


def close(actual, expected, rtol):
    expected = np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(expected))))
    return float(np.max(np.abs(np.asarray(actual) - expected))) <= rtol * scale


@pytest.fixture(scope="module")
def mechanism():
    return Mechanism.from_config()


def test_reference_vectors(mechanism):
    """Every quantity at the ten shared reference states, to 1e-9 relative (model.md)."""
    for case in reference_cases():
        q, qd = np.array(case["q"]), np.array(case["qd"])
        checks = {
            "gamma": (mechanism.gamma(q), case["gamma"]),
            "leg_lengths": (mechanism.leg_lengths(q), case["leg_lengths"]),
            "jacobian": (mechanism.jacobian(q), case["jacobian"]),
            "mass_matrix": (mechanism.mass_matrix(q), case["mass_matrix"]),
            "coriolis": (mechanism.coriolis(q, qd), case["coriolis"]),
            "gravity": (mechanism.gravity(q), case["gravity"]),
            "kinetic_energy": (mechanism.kinetic_energy(q, qd), case["kinetic_energy"]),
            "potential_energy": (mechanism.potential_energy(q), case["potential_energy"]),
            "holding_forces": (mechanism.holding_forces(q), case["holding_forces"]),
        }
        for name, (actual, expected) in checks.items():
            assert close(actual, expected, 1e-9), f"{name} at q = {q}: {actual} != {expected}"


@pytest.mark.parametrize("e3", [0.0, 0.4])
def test_agrees_with_independent_finite_difference_model(mechanism, e3):
    """The CasADi model (velocity-Jacobian form) against the paper's energy formulas differentiated numerically."""
    parameters = dataclasses.replace(mechanism.parameters, e3=e3)
    fast = Mechanism(parameters, mechanism.limits)
    slow = NumericModel(parameters)
    rng = np.random.default_rng(7)
    for q in region_poses(fast, 6, seed=11 + int(10 * e3)):
        qd = rng.normal(scale=0.5, size=5)
        force = rng.normal(scale=100.0, size=5)
        assert close(fast.leg_lengths(q), slow.leg_lengths(q), 1e-14)
        assert close(fast.kinetic_energy(q, qd), slow.kinetic_energy(q, qd), 1e-8)
        assert close(fast.potential_energy(q), slow.potential_energy(q), 1e-12)
        assert close(fast.mass_matrix(q), slow.mass_matrix(q), 1e-8)
        assert close(fast.coriolis(q, qd), slow.coriolis(q, qd), 1e-6)
        assert close(fast.gravity(q), slow.gravity(q), 1e-8)
        assert close(fast.forward_dynamics(q, qd, force), slow.forward_dynamics(q, qd, force), 1e-6)


def test_gamma_satisfies_the_spr_plane_constraint(mechanism):
    """Eq. 4: z sin(g) + R1 cos(g) sin(b) - x cos(g) cos(b) - y cos(g) sin(b) = 0, to 1e-12."""
    r1 = mechanism.parameters.R1
    for q in region_poses(mechanism, 200, seed=1):
        x, y, z, _, beta = q
        g = mechanism.gamma(q)
        residual = (z * np.sin(g) + r1 * np.cos(g) * np.sin(beta) - x * np.cos(g) * np.cos(beta)
                    - y * np.cos(g) * np.sin(beta))
        assert abs(residual) <= 1e-12
        # eq. 2: B1, P1, o', p' coplanar
        rotation = mechanism.rotation(q)
        axis = rotation @ np.array([0, 0, mechanism.parameters.H])
        arm = rotation @ np.array([0, mechanism.parameters.R2, mechanism.parameters.H])
        to_base = np.array([0.0, r1, 0.0]) - q[:3]
        assert abs(np.cross(axis, arm) @ to_base) <= 1e-12


def test_rotation_is_a_rotation(mechanism):
    for q in region_poses(mechanism, 50, seed=2):
        rotation = mechanism.rotation(q)
        assert np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-14)
        assert np.isclose(np.linalg.det(rotation), 1.0, atol=1e-14)


def test_jacobian_matches_finite_differences(mechanism):
    step = 1e-6
    for q in region_poses(mechanism, 30, seed=3):
        numeric = np.column_stack([(mechanism.leg_lengths(q + step * e) - mechanism.leg_lengths(q - step * e))
                                   / (2 * step) for e in np.eye(5)])
        assert np.max(np.abs(mechanism.jacobian(q) - numeric)) <= 1e-8


def test_leg_rates_are_jacobian_times_velocity(mechanism):
    rng = np.random.default_rng(4)
    for q in region_poses(mechanism, 10, seed=4):
        qd = rng.normal(size=5)
        lengths, rates = mechanism.leg_state(q, qd)
        assert np.allclose(lengths, mechanism.leg_lengths(q), atol=0, rtol=0)
        assert np.allclose(rates, mechanism.jacobian(q) @ qd, atol=1e-14)


def test_mass_matrix_symmetric_positive_definite_over_region(mechanism):
    poses = np.vstack([region_poses(mechanism, 300, seed=5),
                       np.array(np.meshgrid(*zip(mechanism.limits.lower, mechanism.limits.upper, strict=True)))
                       .reshape(5, -1).T])
    for q in poses:
        mass = mechanism.mass_matrix(q)
        assert np.max(np.abs(mass - mass.T)) <= 1e-12 * np.max(np.abs(mass))
        assert np.linalg.eigvalsh(mass).min() > 0.05, f"M not positive definite at {q}"


def test_kinetic_energy_is_the_quadratic_form_of_the_mass_matrix(mechanism):
    rng = np.random.default_rng(6)
    for q in region_poses(mechanism, 10, seed=6):
        qd = rng.normal(size=5)
        assert np.isclose(mechanism.kinetic_energy(q, qd), 0.5 * qd @ mechanism.mass_matrix(q) @ qd, rtol=1e-13)


def test_mdot_minus_2c_is_skew_symmetric(mechanism):
    """Mdot by finite differences of M along qd, C the Christoffel matrix: N = Mdot - 2C is skew."""
    rng = np.random.default_rng(8)
    step = 1e-6
    for q in region_poses(mechanism, 10, seed=8):
        qd = rng.normal(scale=0.5, size=5)
        mass_rate = (mechanism.mass_matrix(q + step * qd) - mechanism.mass_matrix(q - step * qd)) / (2 * step)
        coriolis_matrix = mechanism.coriolis_matrix(q, qd)
        skew = mass_rate - 2 * coriolis_matrix
        scale = np.max(np.abs(mass_rate)) + np.max(np.abs(coriolis_matrix))
        assert np.max(np.abs(skew + skew.T)) <= 1e-7 * scale
        assert np.max(np.abs(skew)) > 1e-3 * scale  # not trivially zero
        # the compiled vector C(q, qd) qd is that matrix times qd
        assert np.allclose(coriolis_matrix @ qd, mechanism.coriolis(q, qd), rtol=1e-10, atol=1e-12)


def test_gravity_is_the_gradient_of_potential_energy(mechanism):
    step = 1e-6
    for q in region_poses(mechanism, 10, seed=9):
        numeric = [(mechanism.potential_energy(q + step * e) - mechanism.potential_energy(q - step * e)) / (2 * step)
                   for e in np.eye(5)]
        assert np.allclose(mechanism.gravity(q), numeric, rtol=1e-7, atol=1e-7)


def test_forward_inverse_dynamics_round_trip(mechanism):
    rng = np.random.default_rng(10)
    for q in region_poses(mechanism, 20, seed=10):
        qd, qdd, disturbance = rng.normal(size=5), rng.normal(scale=3.0, size=5), rng.uniform(-500, 500, size=5)
        force = mechanism.inverse_dynamics(q, qd, qdd, disturbance)
        assert np.allclose(mechanism.forward_dynamics(q, qd, force, disturbance), qdd, rtol=1e-10, atol=1e-10)
        # friction enters as W^T (F - Ff): the same acceleration with F + Ff and friction Ff
        friction = rng.normal(scale=30.0, size=5)
        assert np.allclose(mechanism.forward_dynamics(q, qd, force + friction, disturbance, friction), qdd, atol=1e-10)


def test_holding_forces_balance_gravity(mechanism):
    for q in region_poses(mechanism, 20, seed=12):
        force = mechanism.holding_forces(q)
        assert np.allclose(mechanism.jacobian(q).T @ force, mechanism.gravity(q), atol=1e-10)
        assert np.max(np.abs(mechanism.forward_dynamics(q, np.zeros(5), force))) <= 1e-11
        # and without them the platform falls: z accelerates downwards
        assert mechanism.forward_dynamics(q, np.zeros(5), np.zeros(5))[2] < -1.0


def test_newton_forward_kinematics_round_trip(mechanism):
    home = np.array([0.0, 0.0, -0.65, 0.0, 0.0])
    for q in region_poses(mechanism, 50, seed=13):
        solution, iterations = mechanism.forward_kinematics(mechanism.leg_lengths(q), home)
        assert np.max(np.abs(solution - q)) <= 1e-11
        assert 1 <= iterations <= 12


def test_range_checks(mechanism):
    inside = np.array([0.0, 0.0, -0.65, 0.0, 0.0])
    mechanism.check_pose(inside)
    assert mechanism.region_violation(inside) is None
    outside = inside.copy()
    outside[3] = 0.5
    assert "alpha" in mechanism.region_violation(outside)
    with pytest.raises(WorkspaceError, match="alpha = 0.5 is outside"):
        mechanism.check_pose(outside)
    assert "exceeds the screw length" in mechanism.stroke_violation([0.7, 0.7, 1.6, 0.7, 0.7])
    assert "leg 3" in mechanism.stroke_violation([0.7, 0.7, 1.6, 0.7, 0.7])
    assert mechanism.stroke_violation(mechanism.leg_lengths(inside)) is None
    # cond(W) over the region stays in the band model.md states (about 6 to 80)
    conditions = [mechanism.condition_number(q) for q in region_poses(mechanism, 200, seed=14)]
    assert 5 < min(conditions) and max(conditions) < 100
    # the eq. 5 branch (gamma + pi/2) would be nearly singular; the working branch is far from it
    assert mechanism.condition_number(inside) < 10
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        mechanism.leg_lengths([0.0, 0.0, -0.6])


def test_compiled_and_casadi_backends_agree(mechanism):
    """The generated C and CasADi's own evaluation of the same functions give the same numbers."""
    if not isinstance(compiled.functions()["forward_dynamics"], compiled.CompiledFunction):
        pytest.skip(f"the compiled backend is not in use: {compiled.backend()}")
    reference = {f.name().removeprefix("pm5dof_"): compiled.VirtualMachineFunction(f)
                 for f in symbolic.build_functions()}
    rng = np.random.default_rng(15)
    p = mechanism.parameters.vector()
    for q in region_poses(mechanism, 5, seed=15):
        qd, force = rng.normal(size=5), rng.normal(scale=100, size=5)
        args = (q, qd, force, np.zeros(5), np.zeros(5), p)
        assert np.allclose(compiled.functions()["forward_dynamics"](*args)[0], reference["forward_dynamics"](*args)[0],
                           rtol=1e-12, atol=1e-12)
        step_args = (q, qd, force, np.zeros(5), p, np.array([30.0, 200.0, 0.01]), np.array([2.5e-4]))
        for a, b in zip(compiled.functions()["rk4_step"](*step_args), reference["rk4_step"](*step_args), strict=True):
            assert np.allclose(a, b, rtol=1e-13, atol=1e-15)
        terms_compiled = compiled.functions()["dynamics_terms"](q, qd, p)
        terms_reference = reference["dynamics_terms"](q, qd, p)
        for a, b in zip(terms_compiled, terms_reference, strict=True):
            assert np.allclose(a, b, rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------- the edges (mutation testing found)
def test_a_mechanism_is_built_from_explicit_parameters_and_read_from_files_by_the_loader(mechanism, tmp_path):
    """``Mechanism(parameters, limits)`` reads no file (both parts are needed); ``Mechanism.from_config(file)``
    reads them through the one loader."""
    heavier = dataclasses.replace(mechanism.parameters, m3=20.0)
    with pytest.raises(TypeError):
        Mechanism(heavier)
    explicit = Mechanism(heavier, mechanism.limits)
    assert explicit.parameters.m3 == 20.0 and explicit.limits == mechanism.limits
    home = np.array([0.0, 0.0, -0.65, 0.0, 0.0])
    assert explicit.mass_matrix(home)[2, 2] > mechanism.mass_matrix(home)[2, 2]  # the heavier tool, in the model
    from pm5dof_graph.params import config_dir

    text = (config_dir() / "mechanism.yaml").read_text().replace("m3: 15.0", "m3: 16.5")
    (tmp_path / "mechanism.yaml").write_text(text)
    from_file = Mechanism.from_config(tmp_path / "mechanism.yaml")
    assert from_file.parameters.m3 == 16.5 and from_file.limits == mechanism.limits


def test_the_ranges_include_their_bounds_and_name_the_leg(mechanism):
    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    for corner in (lower, upper):
        assert mechanism.region_violation(corner) is None  # the bounds themselves are inside
    l_total, shortest = mechanism.parameters.l_total, mechanism.limits.leg_length_min
    assert mechanism.stroke_violation([0.7, l_total, 0.7, shortest, 0.7]) is None
    assert mechanism.stroke_violation([0.7, 0.7, np.nan, 0.7, 0.7]) == "leg 3 length nan is not finite"
    assert mechanism.stroke_violation([0.7, 0.3, 0.7, 0.7, 0.7]).startswith("leg 2 length 0.3 m is below")
    assert mechanism.stroke_violation([0.7, 0.7, 0.7, 0.7, 1.6]).startswith("leg 5 length 1.6 m exceeds")
    pose = np.array([0.0123456789, 0.0, -0.65, 0.0, 0.0])
    condition = mechanism.condition_number(pose)
    at_the_limit = Mechanism(mechanism.parameters, dataclasses.replace(mechanism.limits, max_condition=condition))
    assert at_the_limit.conditioning_violation(pose) is None
    below = Mechanism(mechanism.parameters, dataclasses.replace(mechanism.limits, max_condition=condition * 0.999))
    assert below.conditioning_violation(pose).startswith(f"cond(W) = {condition:.4g} exceeds")
    with pytest.raises(WorkspaceError) as error:
        below.check_pose(pose)
    assert str(error.value).startswith("pose [ 0.01235  0.      -0.65     0.       0.     ]: cond(W) = ")


def test_newton_takes_exactly_the_iterations_it_reports(mechanism):
    """The iteration count is the number of Newton steps taken: allowed exactly that many it converges to the
    same answer, allowed one fewer it raises."""
    q = np.array([0.1, -0.05, -0.6, 0.2, -0.1])
    home = np.array([0.0, 0.0, -0.65, 0.0, 0.0])
    solution, iterations = mechanism.forward_kinematics(mechanism.leg_lengths(q), home)
    again, same = mechanism.forward_kinematics(mechanism.leg_lengths(q), home, max_iterations=iterations)
    assert same == iterations and np.array_equal(again, solution)
    with pytest.raises(ForwardKinematicsError, match=f"did not converge in {iterations - 1} iterations"):
        mechanism.forward_kinematics(mechanism.leg_lengths(q), home, max_iterations=iterations - 1)
    # a looser tolerance stops earlier, a tighter one (below what a step reaches) never converges
    _, loose = mechanism.forward_kinematics(mechanism.leg_lengths(q), home, tolerance=1e-3)
    assert loose < iterations
    with pytest.raises(ForwardKinematicsError):
        mechanism.forward_kinematics(mechanism.leg_lengths(q), home, tolerance=0.0, max_iterations=60)


def test_path_terms_of_a_batch_that_does_not_fill_its_chunk_equal_each_poses(mechanism):
    rng = np.random.default_rng(5)
    count = symbolic.PATH_BATCH + 7
    poses = region_poses(mechanism, count, seed=6)
    rates, accelerations = rng.normal(0, 0.1, (count, 5)), rng.normal(0, 1.0, (count, 5))
    batched = mechanism.path_terms(poses, rates, accelerations)
    for i in (0, count - 8, count - 1):  # the first chunk's start, the second's padded end
        single = mechanism.path_terms(poses[i:i + 1], rates[i:i + 1], accelerations[i:i + 1])
        for whole, one in zip(batched, single, strict=True):
            assert np.allclose(whole[i], one[0], rtol=1e-13, atol=1e-12)


def test_newton_counts_its_first_step_as_one_and_reports_angles_in_minus_pi_to_pi(mechanism):
    q = np.array([0.05, 0.02, -0.62, 0.1, -0.15])
    solution, iterations = mechanism.forward_kinematics(mechanism.leg_lengths(q), q)  # from the answer itself
    assert iterations == 1 and np.max(np.abs(solution - q)) <= 1e-12
    turned = q + np.array([0.0, 0.0, 0.0, 2 * np.pi, -2 * np.pi])  # L(q) is 2 pi periodic in alpha and beta
    solution, _ = mechanism.forward_kinematics(mechanism.leg_lengths(q), turned)
    assert np.max(np.abs(solution - q)) <= 1e-11
