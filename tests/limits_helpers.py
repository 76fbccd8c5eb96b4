"""The planner's limits checked on a reference from the reference alone (tests/trajectory): the test's own
computation, not the planner's."""
import numpy as np

from pm5dof_plant.model import Mechanism

MECHANISM = Mechanism.from_config()


def sampled(signal, period=1e-3, end=None):
    end = signal.duration + 0.05 if end is None else end
    times = np.arange(int(round(end / period)) + 1) * period
    return (times, *signal.evaluate_many(times))


def assert_within(signal, limit, feed: float, period=1e-3):
    """Every limit on the signal sampled every ``period``, computed here: the tool's speed, each coordinate's
    acceleration and jerk (the difference quotient of the accelerations), each leg's speed and force."""
    times, q, qd, qdd = sampled(signal, period)
    slack = 1 + 1e-6
    assert np.max(np.linalg.norm(qd[:, :3], axis=1)) <= feed * slack
    assert np.max(np.abs(qd[:, 3:])) <= limit.angular_feed * slack
    assert np.all(np.max(np.abs(qdd), axis=0) <= limit.acceleration * slack)
    jerk = np.abs(np.diff(qdd, axis=0)) / period
    assert np.all(np.max(jerk, axis=0) <= limit.jerk * slack)
    _, jacobians, forces = MECHANISM.path_terms(q, qd, qdd)
    assert np.max(np.abs(np.einsum("nij,nj->ni", jacobians, qd))) <= limit.leg_speed * slack
    assert np.max(np.abs(forces)) <= limit.leg_force * slack
    return times, q, qd, qdd
