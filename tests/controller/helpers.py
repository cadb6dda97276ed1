"""Shared helpers of the controller tests: open-loop runs and limit checks."""

import math

import numpy as np
from spherify.models import singularities as S

from spherify import controller, models


def angle_to_pi_multiple(x):
    """Angular distance (rad) of x to the nearest multiple of pi."""
    return np.abs(np.arcsin(np.clip(np.sin(x), -1, 1)))


def run_open_loop(robot, q0, target, seconds=5.0, config=None, dt=0.002, qd0=None):
    """Integrate q += qd dt; return (q trajectory, qd trajectory, statuses)."""
    ctl = controller.SingularityAwareController(robot, dt, config)
    if qd0 is not None:
        ctl.reset(qd0)
    q = np.array(q0, dtype=float)
    qs, qds, codes = [q.copy()], [], []
    for _ in range(int(round(seconds / dt))):
        qd = ctl.step(q, target)
        q = q + qd * dt
        qs.append(q.copy())
        qds.append(qd)
        codes.append(ctl.status.code)
    return np.array(qs), np.array(qds), codes


def assert_hard_limits(robot, qs, qds, dt=0.002, qd0=None, rel=1e-9):
    """Velocity, acceleration (command differences) and position limits, exactly."""
    vmax = np.array(robot.qd_max)
    amax = np.array(robot.qdd_max)
    assert np.all(np.abs(qds) <= vmax * (1 + rel)), np.abs(qds / vmax).max()
    prev = np.vstack([np.zeros((1, qds.shape[1])) if qd0 is None else qd0[None], qds[:-1]])
    acc = np.abs(qds - prev) / dt
    assert np.all(acc <= amax * (1 + rel) + 1e-9), (acc / amax).max()
    assert np.all(qs >= np.array(robot.q_min) - 1e-9) and np.all(qs <= np.array(robot.q_max) + 1e-9)


def min_distances(robot, qs):
    """Minimum over the trajectory of each structural distance (deg, deg, m) and q2 (deg)."""
    m = S.margins(qs, robot)
    return {
        "elbow_deg": math.degrees(angle_to_pi_multiple(qs[:, 2]).min()),
        "wrist_deg": math.degrees(angle_to_pi_multiple(qs[:, 4]).min()),
        "shoulder_m": float(np.abs(m["shoulder"]).min()),
        "q2_deg": math.degrees(float(np.abs(m["q2_model"]).min())),
    }


def tcp_error(robot, q, target):
    T = models.DHModel(robot).fk(q)
    return float(np.linalg.norm(T[:3, 3] - target[:3, 3]))
