"""The example plug-ins' own tests, as a user writes them: each law, the estimator and the signal checked against
an independent computation, without ROS (run: python -m pytest examples/pm5dof_example_laws/tests)."""
from __future__ import annotations

import numpy as np
import pytest

from pm5dof_control.laws import Sample, make_law
from pm5dof_fk import make_estimator
from pm5dof_plant import Mechanism

MECHANISM = Mechanism.from_config()
POSE = np.array([0.02, -0.03, -0.62, 0.05, -0.04])
RATE = np.array([0.1, 0.05, -0.02, 0.2, 0.1])


def on_reference():
    lengths, rates = MECHANISM.leg_state(POSE, RATE)
    return Sample(POSE, RATE, np.zeros(5), lengths, rates, t=0.0, k=0)


def test_gravity_compensation_holds_the_platform_at_the_reference():
    """On the reference the PD terms vanish: what is left must balance gravity, W^T F = G (eq. 16 at rest)."""
    law = make_law("pd_gravity", MECHANISM, 20000.0, 400.0, None)
    force = law.compute(on_reference())
    assert np.allclose(MECHANISM.jacobian(POSE).T @ force, MECHANISM.gravity(POSE), rtol=1e-12, atol=1e-9)
    plain = make_law("pd_gravity", MECHANISM, 20000.0, 400.0, None, params={"gravity_scale": 0.0})
    assert np.allclose(plain.compute(on_reference()), make_law("pd", MECHANISM, 20000.0, 400.0, None)
                       .compute(on_reference()), atol=1e-12)  # scale 0 is the paper's PD


def test_the_integral_accumulates_is_clamped_and_restarts_on_activation():
    law = make_law("pid", MECHANISM, 1.0, 0.0, None, sample_period=0.001,
                   params={"ki": 1000.0, "integral_limit": 0.05})
    lengths, rates = MECHANISM.leg_state(POSE, RATE)
    off = Sample(POSE, RATE, np.zeros(5), lengths - 0.01, rates, t=0.0, k=0)  # every leg 1 cm short
    law.on_activate(off)
    first = law.compute(off)
    assert np.allclose(first, 0.01 + 1000.0 * 0.01 * 0.001)  # Kp e + Ki e T after one sample
    for _ in range(20):
        law.compute(off)
    assert np.allclose(law.integral, 0.05)  # clamped
    law.on_deactivate()
    law.on_activate(off)
    assert np.array_equal(law.compute(off), first)  # a new activation starts from zero


def test_the_fixed_step_estimator_tracks_a_moving_pose_to_the_exact_solution():
    estimator = make_estimator("fixed_newton", MECHANISM, initial_guess=POSE, steps=2)
    for t in np.arange(1, 200) * 0.001:  # a pose moving at RATE, sampled at 1 kHz
        q = POSE + RATE * t
        answer = estimator.estimate(*MECHANISM.leg_state(q, RATE))
        assert answer.valid and answer.iterations == 2
    assert np.max(np.abs(answer.q - q)) < 1e-12 and np.allclose(answer.qd, RATE, atol=1e-9)
    with pytest.raises(ValueError, match="steps"):
        make_estimator("fixed_newton", MECHANISM, steps=0)


def test_the_circle_starts_at_rest_where_the_machine_is_and_its_derivatives_are_consistent():
    from pm5dof_trajectory.signals import SignalContext, signal_class

    circle = signal_class("circle").build(SignalContext("ring", POSE), {"radius": 0.03, "feed": 0.05, "ramp": 0.5})
    q, qd, qdd = circle.evaluate(0.0)
    assert np.array_equal(q, POSE) and not qd.any() and not qdd.any()
    step = 1e-6
    for t in (0.1, 0.5, 0.9, 3.0):  # in the ramp, at its end, after it
        (q0, qd0, _), (q1, qd1, _) = circle.evaluate(t - step), circle.evaluate(t + step)
        _, qd, qdd = circle.evaluate(t)
        assert np.allclose((q1 - q0) / (2 * step), qd, atol=1e-8)
        assert np.allclose((qd1 - qd0) / (2 * step), qdd, atol=1e-6)
    assert np.linalg.norm(circle.evaluate(3.0)[1][:2]) == pytest.approx(0.05, rel=1e-12)  # at the feed
