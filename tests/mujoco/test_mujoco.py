"""The Lagrangian model against MuJoCo (issue 7): an independent engine, its model generated from the config."""
import dataclasses

import numpy as np
import pytest

from pm5dof_mujoco import EngineSettings, MujocoPlant, build_mjcf
from pm5dof_mujoco.validation import holding_poses, validate
from pm5dof_plant import Mechanism


@pytest.fixture(scope="module")
def mechanism():
    return Mechanism.from_config()


@pytest.fixture(scope="module")
def short_report(mechanism):
    report, _ = validate(mechanism, short=True)
    return report


def test_holding_forces_agree_with_mujoco_statics(short_report):
    for pose, row in short_report["holding"].items():
        assert row["max_difference_N"] < 1e-6, pose
        assert row["statics_residual_N"] < 1e-6, pose  # MuJoCo's equilibrium exists exactly
        assert np.max(np.abs(row["ours_N"])) > 10  # a real load, not a trivially small one


def test_section4_runs_and_free_motion_agree_in_leg_length(short_report):
    for name, run in short_report["runs"].items():
        assert run["max_leg_travel_m"] > 0.01, name  # the legs really moved
        assert run["max_leg_length_difference_m"] < 1e-8, name
        assert run["max_constraint_violation_m"] < 1e-8, name
        assert run["max_angle_difference_rad"] < 1e-7, name
    # the free motion leaves the symmetry plane, so limb 1's revolute carries load; the section 4 runs (in the
    # plane x = 0) hardly any
    assert short_report["runs"]["free_motion"]["max_revolute_constraint_force_N"] > 10.0
    assert short_report["runs"]["validation_periodic"]["max_revolute_constraint_force_N"] < 0.1


def test_the_mjcf_follows_the_parameters_and_the_check_has_teeth(mechanism):
    """Other parameters (heavier, taller end-effector with its CoM off o') -> MuJoCo still agrees with our
    model of the same parameters, and disagrees with the default one by newtons."""
    changed = Mechanism(dataclasses.replace(mechanism.parameters, m3=21.0, H=0.34, e3=0.3, e1=0.08),
                        mechanism.limits)
    assert build_mjcf(changed.parameters) != build_mjcf(mechanism.parameters)
    q = holding_poses(mechanism)["skewed [0.05, -0.04, -0.62, 0.15, -0.2]"]
    engine = MujocoPlant(changed, q)
    theirs, residual = engine.holding_forces(q)
    assert residual < 1e-6
    assert np.max(np.abs(theirs - changed.holding_forces(q))) < 1e-6
    assert np.max(np.abs(theirs - mechanism.holding_forces(q))) > 1.0


def test_the_assembled_state_reads_back_the_pose(mechanism):
    q = np.array([0.1, -0.12, -0.7, -0.3, 0.25])
    engine = MujocoPlant(mechanism, q)
    assert np.allclose(engine.q, q, rtol=0, atol=1e-14)
    assert engine.gamma == pytest.approx(mechanism.gamma(q), abs=1e-14)
    lengths, rates = engine.measure()
    assert np.allclose(lengths, mechanism.leg_lengths(q), rtol=0, atol=1e-14) and not rates.any()
    assert engine.constraint_violation() < 1e-14 and engine.revolute_violation() < 1e-14


def test_bad_use_is_refused(mechanism):
    q = holding_poses(mechanism)["home [0, 0, -0.6, 0, 0]"]
    with pytest.raises(ValueError, match="whole number of engine steps"):
        MujocoPlant(mechanism, q, sample_period=1.5e-4)
    engine = MujocoPlant(mechanism, q, settings=EngineSettings(timestep=5e-4, solref=(1e-3, 1.0)))
    with pytest.raises(ValueError, match="no cutting disturbance"):
        engine.step(np.zeros(5), np.ones(5))


def test_the_mjcf_command_writes_a_file_mujoco_loads(tmp_path):
    import mujoco

    from pm5dof_mujoco.mjcf import main

    path = tmp_path / "pm5dof.xml"
    assert main(["--out", str(path)]) == 0
    model = mujoco.MjModel.from_xml_path(str(path))
    # free body (7 qpos, 6 dof) + five ball (4, 3) + slide (1, 1) limbs; six connects; five slide motors
    assert (model.nq, model.nv, model.neq, model.nu) == (32, 26, 6, 5)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert abs(model.body_mass.sum() - (5 * (34.443 + 5.756) + 15.0)) < 1e-9  # Table 1 masses
