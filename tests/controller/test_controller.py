"""The controller on every built-in arm (the ``robot`` fixture): tracking to the DH model's
FK, targets deep in each singular band, braking from full speed, leaving a threshold.

The band distances are the DH frames' geometry (tests/controller/helpers.py), not the
library's singular sets; the integrator is kinematic (q += qd dt).
"""

import math

import numpy as np
import pytest

from spherify import controller
from tests.controller.helpers import (
    DT,
    THRESHOLDS,
    WRIST,
    assert_hard_limits,
    assert_kept_out,
    band_targets,
    distances,
    family,
    fk,
    nominal,
    run_open_loop,
    tcp_error,
    tracking_pair,
    with_joint,
)


def test_tracks_a_pose_to_the_dh_fk(robot):
    q0, q_goal = tracking_pair(robot)
    T = fk(robot, q_goal)
    qs, qds, codes, ctl = run_open_loop(robot, q0, T, 3.0)
    assert_hard_limits(robot, qs, qds)
    T_end = fk(robot, qs[-1])
    assert np.linalg.norm(T_end[:3, 3] - T[:3, 3]) < 1e-6
    assert np.abs(T_end[:3, :3] - T[:3, :3]).max() < 1e-6
    assert "fallback" not in codes and ctl.status.code in ("tracking", "limited")
    assert ctl.status.position_error_m < 1e-6


def test_tcp_offset_is_tracked(robot):
    tcp = np.eye(4)
    tcp[:3, 3] = (0.0, 0.02, 0.1)
    q0, q_goal = tracking_pair(robot)
    target = fk(robot, q_goal, tcp)
    cfg = controller.ControllerConfig(tcp_offset=tcp)
    qs, _, _, _ = run_open_loop(robot, q0, target, 3.0, cfg)
    assert np.linalg.norm(fk(robot, qs[-1], tcp)[:3, 3] - target[:3, 3]) < 1e-5
    assert np.abs(fk(robot, qs[-1], tcp)[:3, :3] - target[:3, :3]).max() < 1e-5


def _run_band_target(robot, q_on, name):
    assert abs(distances(robot, q_on)[name]) < 1e-9, name
    T = fk(robot, q_on)
    qs, qds, _, _ = run_open_loop(robot, nominal(robot), T, 4.0)
    assert_hard_limits(robot, qs, qds)
    assert_kept_out(robot, qs)
    return qs, T


def test_angle_targets_deep_in_a_band_are_never_entered(robot):
    """Toward the TCP pose of a configuration on each angle set (elbow, wrist), for 4 s:
    every step stays outside every threshold and within every hard bound; where the pose is
    reachable only on the set (UR wrist), the TCP slides along the threshold near it."""
    for name, q_on in band_targets(robot):
        if name != "shoulder":
            qs, T = _run_band_target(robot, q_on, name)
            if name == "wrist":
                assert tcp_error(robot, qs[-1], T) < 0.05, name


def test_shoulder_target_is_never_entered(robot):
    """Toward the TCP pose of a configuration on the shoulder set: the kinematic integrator
    never enters the threshold (the row takes the set's curvature over a period off)."""
    for name, q_on in band_targets(robot):
        if name == "shoulder":
            _run_band_target(robot, q_on, name)


def _wrist_start(robot, distance):
    """The nominal configuration with the wrist joint ``distance`` (rad) from its singular
    value, on the family's start side; (q, joint, singular value, side)."""
    joint, value, side = WRIST[family(robot)]
    return with_joint(nominal(robot), joint, value + side * distance), joint, value, side


def test_full_speed_approach_does_not_enter(robot):
    """A wrist move through the singular value from far away: the controller reaches the
    wrist joint's speed limit long before the band and must brake on its own."""
    start = {"ur": 2.6, "panda": 1.5}[family(robot)]
    q0, joint, value, side = _wrist_start(robot, start)
    beyond = {"ur": 2.6, "panda": 0.3}[family(robot)]
    target = fk(robot, with_joint(q0, joint, value - side * beyond))
    cfg = controller.ControllerConfig(kp_rot=50.0, w_max=10.0)
    qs, qds, _, _ = run_open_loop(robot, q0, target, 2.0, cfg)
    assert_hard_limits(robot, qs, qds)
    assert np.abs(qds[:, joint]).max() > 0.8 * robot.qd_max[joint] or np.abs(qds).max() > 2.0
    assert_kept_out(robot, qs)


def test_moving_start_toward_the_band_brakes_in_time(robot):
    """0.5 rad from the wrist's singular value, moving toward it at the fastest speed the
    braking deceleration (half the joint's) can still shed before the threshold (capped at
    the speed limit)."""
    q0, joint, value, side = _wrist_start(robot, 0.5)
    room = 0.5 - THRESHOLDS["wrist"]
    speed = min(robot.qd_max[joint], math.sqrt(robot.qdd_max[joint] * room))
    qd0 = np.zeros(robot.dof)
    qd0[joint] = -side * speed
    target = fk(robot, with_joint(q0, joint, value - side * 0.5))  # the other side
    qs, qds, _, _ = run_open_loop(robot, q0, target, 1.5, qd0=qd0)
    assert_hard_limits(robot, qs, qds, qd0=qd0)
    assert_kept_out(robot, qs)


def test_start_inside_a_threshold_leaves_it_straight_out(robot):
    q0, joint, value, side = _wrist_start(robot, math.radians(0.5))
    target = fk(robot, with_joint(q0, joint, value + side * 0.6))  # on the start's side
    qs, qds, _, _ = run_open_loop(robot, q0, target, 3.0)
    assert_hard_limits(robot, qs, qds)
    wrist = distances(robot, qs)["wrist"]
    wrist = wrist * np.sign(wrist[0])  # > 0: the start's side
    assert wrist[-1] >= THRESHOLDS["wrist"] - 1e-9
    in_band = wrist[:-1] < THRESHOLDS["wrist"]
    assert in_band[:5].all() and np.all(np.diff(wrist)[in_band] > 0.0)


def test_status_reports_limits_and_margins(robot):
    q0, q_goal = tracking_pair(robot)
    T = fk(robot, q_goal)
    ctl = controller.SingularityAwareController(robot, DT)
    assert ctl.status.code == controller.StatusCode.IDLE
    ctl.step(q0, T)
    st = ctl.status
    assert st.code == "limited" and st.code == controller.StatusCode.LIMITED
    assert "acceleration" in st.limited_by and not st.fallback
    assert st.position_error_m == pytest.approx(tcp_error(robot, q0, T), rel=1e-9)
    R_err = T[:3, :3] @ fk(robot, q0)[:3, :3].T
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R_err) - 1) / 2)))
    assert st.rotation_error_rad == pytest.approx(angle, rel=1e-9)
    ref = distances(robot, q0)
    assert set(st.margins) == set(ref)
    for name, value in st.margins.items():
        assert value == pytest.approx(float(ref[name]), abs=1e-12), name
    assert st.solver == "daqp" and st.active_barriers == () and st.inside == ()
