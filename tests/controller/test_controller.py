"""The controller's public behaviour: input checks, hard bounds under fuzzing, stop, backends."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from spherify.controller.target import quat_to_matrix

from spherify import controller, models
from tests.controller.helpers import assert_hard_limits, run_open_loop, tcp_error

R = models.UR10E
DH = models.DHModel(R)
Q0 = np.array([0.3, -1.3, 1.6, -1.9, -1.57, 0.2])
T_GOAL = DH.fk(np.array([0.9, -1.0, 1.2, -1.4, 1.1, 0.8]))


def _ctl(**kw):
    return controller.SingularityAwareController(R, 0.002, controller.ControllerConfig(**kw))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"dt": -1}, "dt"),
        ({"config": "fast"}, "config"),
    ],
)
def test_constructor_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        controller.SingularityAwareController(R, **{"dt": 0.002, **kwargs})
    with pytest.raises(ValueError, match="robot"):
        controller.SingularityAwareController("ur10e")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"task": "joint"}, "task"),
        ({"solver": "cplex"}, "solver"),
        ({"kp_pos": -1.0}, "kp_pos"),
        ({"speed_scale": 0.0}, "speed_scale"),
        ({"tcp_offset": np.ones((4, 4))}, "tcp_offset"),
    ],
)
def test_config_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        controller.ControllerConfig(**kwargs)
    with pytest.raises(ValueError, match="wrist_deg"):
        controller.BarrierConfig(wrist_deg=0.0)
    with pytest.raises(ValueError, match="q2_method"):
        controller.BarrierConfig(q2_method="spline")


def test_step_rejects_bad_input():
    ctl = _ctl()
    bad_T = T_GOAL.copy()
    bad_T[0, 0] += 0.1
    cases = [
        ((np.zeros(5), T_GOAL), "q"),
        (([np.nan] * 6, T_GOAL), "q"),
        ((Q0 + [0, 0, 4.0, 0, 0, 0], T_GOAL), "joint limits"),
        ((Q0, np.eye(3)), "target"),
        ((Q0, bad_T), "orthonormal"),
        ((Q0, T_GOAL * np.nan), "finite"),
        ((Q0, (np.zeros(3), [1.0, 0.1, 0.0, 0.0])), "unit norm"),
        ((Q0, (np.zeros(2), [1.0, 0.0, 0.0, 0.0])), "position"),
        ((Q0, "home"), "target"),
    ]
    for args, match in cases:
        with pytest.raises(ValueError, match=match):
            ctl.step(*args)
    with pytest.raises(ValueError, match="qd_measured"):
        ctl.step(Q0, T_GOAL, qd_measured=[np.inf] * 6)
    with pytest.raises(ValueError, match="twist"):
        ctl.step(Q0, T_GOAL, twist=np.zeros(3))


def test_target_forms_are_equivalent():
    quat = np.array([0.8, 0.2, -0.4, 0.4])
    quat /= np.linalg.norm(quat)
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(quat)
    T[:3, 3] = [0.5, -0.4, 0.6]
    a, b, c = _ctl(), _ctl(), _ctl()
    qa = a.step(Q0, T)
    qb = b.step(Q0, (T[:3, 3], quat))
    qc = c.step(Q0, controller.Target.from_pose(T))
    assert np.allclose(qa, qb, atol=1e-12) and np.allclose(qa, qc, atol=1e-12)


def test_decoupled_goal_is_the_targets_decoupling_point():
    dec = models.DecoupledModel(R)
    ctl = _ctl(task="decoupled")
    rng = np.random.default_rng(2)
    for q_goal in rng.uniform(-2.5, 2.5, (50, 6)):
        if abs(math.sin(q_goal[4])) < 0.05:
            continue
        target = controller.as_target(DH.fk(q_goal))
        q_near = q_goal + rng.uniform(-0.05, 0.05, 6)
        state = ctl.kinematics.evaluate(q_near)
        B = ctl._decoupled_goal(target, q_near, state)
        assert np.abs(B - dec.wrist_point(q_goal)).max() < 1e-12


@pytest.mark.parametrize("solver", ["daqp", "osqp", "qpsolvers"])
def test_backends_give_the_same_closed_loop(solver):
    qs_ref, qds_ref, _ = run_open_loop(R, Q0, T_GOAL, 1.0, controller.ControllerConfig())
    qs, qds, codes = run_open_loop(R, Q0, T_GOAL, 1.0, controller.ControllerConfig(solver=solver))
    assert "fallback" not in codes
    assert np.abs(qds - qds_ref).max() < 1e-6
    assert_hard_limits(R, qs, qds)


def test_stop_brakes_to_rest_within_limits():
    ctl = _ctl()
    q = Q0.copy()
    qds = []
    for _ in range(300):
        qds.append(ctl.step(q, T_GOAL))
        q = q + qds[-1] * 0.002
    assert np.abs(qds[-1]).max() > 0.3
    ctl.stop()
    for _ in range(400):
        qds.append(ctl.step(q, None))
        q = q + qds[-1] * 0.002
    qds = np.array(qds)
    assert_hard_limits(R, np.array([q]), qds)
    assert ctl.status.code == "stopped" and not qds[-1].any()
    ctl.resume()
    ctl.step(q, T_GOAL)
    assert ctl.status.code in ("tracking", "limited")


def _jerk(qds):
    acc = np.diff(np.vstack([np.zeros(6), qds]), axis=0) / 0.002
    return np.abs(np.diff(acc, axis=0) / 0.002).max(axis=1)


def test_smoothing_limits_jerk_and_keeps_bounds():
    q_goal = np.array([0.9, -1.0, 1.2, -1.4, -1.1, 0.8])  # same wrist side: no barrier on
    cfg = controller.ControllerConfig(smoothing=True, max_jerk=1000.0)
    qs, qds, _ = run_open_loop(R, Q0, DH.fk(q_goal), 4.0, cfg)
    assert_hard_limits(R, qs, qds)
    assert _jerk(qds).max() <= 1000.0 * (1 + 1e-6)
    assert tcp_error(R, qs[-1], DH.fk(q_goal)) < 1e-4


def test_smoothing_gives_way_to_barriers_only():
    # Toward the other wrist side: the wrist barrier cuts ruckig's output on some steps;
    # there, and only there, the hard constraint wins over the jerk limit.
    ctl = _ctl(smoothing=True, max_jerk=100.0)
    q, qds, barrier_steps = Q0.copy(), [], []
    for _ in range(1500):
        qds.append(ctl.step(q, T_GOAL))
        barrier_steps.append(bool(ctl.status.active_barriers))
        q = q + qds[-1] * 0.002
    qds = np.array(qds)
    assert_hard_limits(R, np.array([q]), qds)
    spikes = np.where(_jerk(qds) > 100.0 * (1 + 1e-6))[0] + 1
    assert len(spikes) > 0 and all(barrier_steps[i] or barrier_steps[i - 1] for i in spikes)


def test_status_reports_limits_and_barriers():
    ctl = _ctl()
    ctl.step(Q0, T_GOAL)
    st0 = ctl.status
    assert st0.code == "limited" and "acceleration" in st0.limited_by
    assert set(st0.margins) >= {"elbow", "wrist", "shoulder", "q2_model"}
    assert st0.position_error_m == pytest.approx(tcp_error(R, Q0, T_GOAL), rel=1e-9)


# -- fuzzing -----------------------------------------------------------------------------

_angles = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    q=st.lists(_angles, min_size=6, max_size=6),
    q_goal=st.lists(_angles, min_size=6, max_size=6),
    qd0=st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
    offset=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    scale=st.floats(0.1, 1.0),
    task=st.sampled_from(["tcp", "decoupled"]),
)
def test_fuzz_never_nan_never_beyond_bounds(q, q_goal, qd0, offset, scale, task):
    q = np.clip(np.array(q), np.array(R.q_min) + 0.05, np.array(R.q_max) - 0.05)
    robot = R.with_limits(qd_max=np.array(R.qd_max) * scale)
    qd0 = np.clip(np.array(qd0), -np.array(robot.qd_max), np.array(robot.qd_max))
    T = DH.fk(np.array(q_goal))
    T[:3, 3] += offset  # possibly unreachable
    cfg = controller.ControllerConfig(task=task)
    ctl = controller.SingularityAwareController(robot, 0.002, cfg)
    ctl.reset(qd0)
    prev = qd0
    for _ in range(5):
        qd = ctl.step(q, T)
        assert np.isfinite(qd).all()
        assert np.all(np.abs(qd) <= np.array(robot.qd_max) * (1 + 1e-9))
        assert np.all(np.abs(qd - prev) <= np.array(robot.qdd_max) * 0.002 * (1 + 1e-9) + 1e-12)
        prev = qd
        q = np.clip(q + qd * 0.002, robot.q_min, robot.q_max)
