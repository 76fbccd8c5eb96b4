"""The graph's messages, built in one place: the field dicts ``codec.encode`` takes, for every topic of the table.

The nodes publish them and the plain loop's bag (``pm5dof_bag.loop_bag``) writes them, so the two cannot drift
apart: a sample's messages are the same bytes whichever wrote them. Every per-sample message of sample k is
stamped t_k = k * period (ns) in the frame ``FRAME``.
"""
from __future__ import annotations

import numpy as np

FRAME = "base"
DIAGNOSTICS_EVERY = 100  # samples between the plant's progress reports on diagnostics (10 Hz of simulated time)


def header(k: int, period_ns: int) -> tuple[int, str]:
    return (k * period_ns, FRAME)


def reference(k: int, period_ns: int, q, qd, qdd) -> dict:
    return dict(header=header(k, period_ns), sample=k, q=q, qd=qd, qdd=qdd)


def leg_state(k: int, period_ns: int, lengths, rates) -> dict:
    return dict(header=header(k, period_ns), sample=k, length=lengths, velocity=rates)


def clock(k: int, period_ns: int) -> dict:
    return dict(clock=k * period_ns)


def truth(k: int, period_ns: int, q, qd, gamma: float) -> dict:
    return dict(header=header(k, period_ns), sample=k, q=q, qd=qd, gamma=gamma, source="truth", valid=True,
                iterations=0)


def estimate(k: int, period_ns: int, answer) -> dict:
    """``answer``: a ``pm5dof_fk.estimators.Estimate`` (or anything with its fields)."""
    return dict(header=header(k, period_ns), sample=k, q=answer.q, qd=answer.qd, gamma=answer.gamma,
                source=answer.source, valid=bool(answer.valid), iterations=int(answer.iterations))


def command(k: int, period_ns: int, force, controller: str) -> dict:
    return dict(header=header(k, period_ns), sample=k, force=np.asarray(force, dtype=float), controller=controller)


def plant_input(k: int, period_ns: int, force, friction, disturbance, rejected: bool) -> dict:
    return dict(header=header(k, period_ns), sample=k, force=force, friction=friction, disturbance=disturbance,
                command_rejected=bool(rejected))


LEGS = ("leg1", "leg2", "leg3", "leg4", "leg5")  # the joint names of joint_states


def joint_states(k: int, period_ns: int, lengths, rates, force) -> dict:
    """sensor_msgs/JointState of sample k, as ros2_control's joint state broadcaster publishes a robot's joints:
    the legs as the sensors reported them at t_k (position: length, m; velocity: rate, m/s) and the force applied
    over the sample after the drives (effort, N)."""
    return dict(header=header(k, period_ns), name=LEGS, position=lengths, velocity=rates, effort=force)


def diagnostics(samples: int, period_ns: int, mode: str, late: int, missing: int, rejected: int, status: int,
                reason: str) -> dict:
    """The plant's report after ``samples`` samples (stamped with the next one's time)."""
    return dict(header=header(samples, period_ns), sample=samples, mode=mode, samples=samples, late_commands=late,
                missing_commands=missing, rejected_commands=rejected, status=status, reason=reason)


def job_event(k: int, period_ns: int, number: int, job: str, event: str, source: str = "", program: str = "",
              format: str = "", settings: str = "", start_pose=(0.0,) * 5, time: float = 0.0,
              cycle_time: float = 0.0, rms_error: float = 0.0, max_error: float = 0.0, message: str = "") -> dict:
    return dict(header=header(k, period_ns), sample=k, number=number, job=job, event=event, source=source,
                program=program, format=format, settings=settings, start_pose=start_pose, time=time,
                cycle_time=cycle_time, rms_error=rms_error, max_error=max_error, message=message)
