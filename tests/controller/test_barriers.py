"""Barrier rows against finite differences, and targets deep inside each band."""

import math

import numpy as np
import pytest
from spherify.models import singularities as S
from spherify.models.q2_curve import q2_singular

from spherify import controller, models
from tests.controller.helpers import (
    angle_to_pi_multiple,
    assert_hard_limits,
    min_distances,
    run_open_loop,
    tcp_error,
)

R = models.UR10E
DH = models.DHModel(R)
Q0 = np.array([0.3, -1.3, 1.6, -1.9, -1.57, 0.2])


def _fd(fun, q, h=1e-7):
    return np.array([(fun(q + h * e) - fun(q - h * e)) / (2 * h) for e in np.eye(6)])


def _distance_functions(robot):
    return {
        "elbow": lambda q: float(np.arcsin(np.sin(q[2]))),
        "wrist": lambda q: float(np.arcsin(np.sin(q[4]))),
        "shoulder": lambda q: float(S.margins(q, robot)["shoulder"]),
        "q2_model": lambda q: float(S.margins(q, robot)["q2_model"]),
    }


@pytest.mark.parametrize("robot", [models.UR10E, models.UR5E, models.UR3E], ids=lambda r: r.name)
def test_rows_are_finite_difference_linearisations(robot):
    rng = np.random.default_rng(3)
    barriers = controller.BarrierSet(robot, controller.BarrierConfig(q2_model=True), 0.002, True)
    G, h = np.zeros((4, 6)), np.zeros(4)
    funcs = _distance_functions(robot)
    checked = 0
    for q in rng.uniform(-3, 3, (200, 6)):
        barriers.reset()
        values, grads = barriers.margins(q)
        barriers.rows_at(q.tolist(), values, grads, [0.0] * 6, lambda: np.zeros(6), G, h)
        for k, name in enumerate(barriers.names):
            if h[k] >= 1e19 or abs(abs(funcs[name](q)) - math.pi / 2) < 1e-3:
                continue
            side = -np.sign(G[k] @ _fd(funcs[name], q)) if G[k].any() else 1.0
            assert np.allclose(G[k], -side * _fd(funcs[name], q), atol=1e-6)
            checked += 1
    assert checked > 500


def _pose_of(q):
    return DH.fk(np.asarray(q, dtype=float))


def _assert_kept_out(qs, robot=R, elbow=4.0, wrist=4.0, shoulder=0.045, q2=None):
    d = min_distances(robot, qs)
    assert d["elbow_deg"] >= elbow - 1e-6, d
    assert d["wrist_deg"] >= wrist - 1e-6, d
    assert d["shoulder_m"] >= shoulder - 1e-6, d
    if q2 is not None:
        assert d["q2_deg"] >= q2 - 1e-6, d
    return d


@pytest.mark.parametrize("task", ["tcp", "decoupled"])
def test_elbow_target_beyond_full_stretch(task):
    T = _pose_of(Q0)
    T[:3, 3] += [0.0, 0.0, 1.2]  # far above: beyond full stretch
    cfg = controller.ControllerConfig(task=task)
    qs, qds, _ = run_open_loop(R, Q0, T, 5.0, cfg)
    assert_hard_limits(R, qs, qds)
    _assert_kept_out(qs)
    assert math.degrees(angle_to_pi_multiple(qs[-1, 2])) < 4.5  # it did go to the boundary


@pytest.mark.parametrize("task", ["tcp", "decoupled"])
def test_wrist_target_with_q5_zero(task):
    q_sing = Q0.copy()
    q_sing[4] = 0.0  # every IK solution of this pose has sin q5 = 0
    T = _pose_of(q_sing)
    qs, qds, _ = run_open_loop(R, Q0, T, 5.0, controller.ControllerConfig(task=task))
    assert_hard_limits(R, qs, qds)
    _assert_kept_out(qs)
    assert tcp_error(R, qs[-1], T) < 0.05  # slid along the boundary to near the target


@pytest.mark.parametrize("task", ["tcp", "decoupled"])
def test_shoulder_target_across_the_base_axis(task):
    # A pose with S = 0 (the flange's wrist point over the base axis).
    q_sing = Q0.copy()
    q3, q4 = q_sing[2], q_sing[3]
    from scipy.optimize import brentq

    f = lambda q2: S.margins(np.r_[q_sing[0], q2, q3, q4, q_sing[4:]], R)["shoulder"]  # noqa: E731
    q_sing[1] = brentq(f, -2.5, -0.5)
    T = _pose_of(q_sing)
    assert abs(S.margins(q_sing, R)["shoulder"]) < 1e-9
    qs, qds, _ = run_open_loop(R, Q0, T, 5.0, controller.ControllerConfig(task=task))
    assert_hard_limits(R, qs, qds)
    _assert_kept_out(qs)


def test_q2_model_set_with_decoupled_task():
    q3 = 1.2
    q_sing = np.array([0.4, float(q2_singular(q3, -1)), q3, -1.0, 1.0, 0.0])
    assert abs(S.margins(q_sing, R)["shoulder_decoupled"]) < 1e-12
    T = _pose_of(q_sing)
    q0 = q_sing.copy()
    q0[1] -= 0.5
    cfg = controller.ControllerConfig(task="decoupled")
    qs, qds, _ = run_open_loop(R, q0, T, 5.0, cfg)
    assert_hard_limits(R, qs, qds)
    _assert_kept_out(qs, q2=3.0)


@pytest.mark.parametrize("task", ["tcp", "decoupled"])
def test_error_converges_away_from_the_bands(task):
    q_goal = np.array([0.9, -1.0, 1.2, -1.4, 1.1, 0.8])
    q0 = np.array([0.2, -1.5, 1.8, -1.8, 1.4, 0.1])
    T = _pose_of(q_goal)
    qs, qds, codes = run_open_loop(R, q0, T, 4.0, controller.ControllerConfig(task=task))
    assert_hard_limits(R, qs, qds)
    assert tcp_error(R, qs[-1], T) < 1e-6
    assert np.abs(DH.fk(qs[-1])[:3, :3] - T[:3, :3]).max() < 1e-6
    assert "fallback" not in codes


def test_start_inside_a_band_moves_out():
    q0 = Q0.copy()
    q0[4] = math.radians(0.5)  # inside the wrist band
    T = _pose_of(np.r_[Q0[:4], 0.6, Q0[5]])  # the target is on the q5 > 0 side
    qs, qds, _ = run_open_loop(R, q0, T, 3.0, controller.ControllerConfig())
    assert_hard_limits(R, qs, qds)
    assert qs[-1, 4] > math.radians(4.0) - 1e-9
    in_band = qs[:-1, 4] < math.radians(4.0)
    assert in_band[:5].all() and np.all(np.diff(qs[:, 4])[in_band] > 0.0)  # straight out


def test_moving_start_toward_the_band_brakes_in_time():
    # 0.5 rad from q5 = 0 at 1.5 rad/s: stopping takes 0.225 rad at 5 rad/s^2, so it can.
    q0 = Q0.copy()
    q0[4] = 0.5
    qd0 = np.zeros(6)
    qd0[4] = -1.5
    q_target = Q0.copy()
    q_target[4] = -0.5  # on the other side of the wrist singularity
    qs, qds, _ = run_open_loop(R, q0, _pose_of(q_target), 2.0, qd0=qd0)
    assert_hard_limits(R, qs, qds, qd0=qd0)
    assert qs[:, 4].min() >= math.radians(4.0) - 1e-6


@pytest.mark.parametrize("task", ["tcp", "decoupled"])
def test_full_speed_approach_does_not_enter(task):
    # A wrist move of 5 rad through q5 = 0: the controller reaches full wrist speed
    # (3.14 rad/s) long before the band and must brake on its own.
    q0 = Q0.copy()
    q0[4] = 2.6
    q_target = Q0.copy()
    q_target[4] = -2.6
    cfg = controller.ControllerConfig(task=task, kp_rot=50.0, w_max=10.0)
    qs, qds, _ = run_open_loop(R, q0, _pose_of(q_target), 3.0, cfg)
    assert_hard_limits(R, qs, qds)
    assert np.abs(qds[:, 4]).max() > 0.8 * R.qd_max[4] or np.abs(qds).max() > 2.0
    _assert_kept_out(qs)
