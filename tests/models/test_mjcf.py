"""The generated MJCF against the DH model, the closed-form determinant and UR's data."""

import mujoco
import numpy as np
import pytest
from spherify.models import mjcf

from spherify import models
from tests.conftest import random_configs


def _compile(robot, **kwargs):
    model = mujoco.MjModel.from_xml_string(mjcf.robot_mjcf(robot, **kwargs))
    return model, mujoco.MjData(model)


def _site(model, name):
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)


def _site_pose(data, site):
    T = np.eye(4)
    T[:3, :3] = data.site_xmat[site].reshape(3, 3)
    T[:3, 3] = data.site_xpos[site]
    return T


def _closed_form_det(robot, q):
    """det J = a2 a3 s3 s5 (a2 c2 + a3 c23 + d5 s234) (DESIGN.md)."""
    q2, q3, q4, q5 = q[1], q[2], q[3], q[4]
    shoulder = robot.a2 * np.cos(q2) + robot.a3 * np.cos(q2 + q3) + robot.d5 * np.sin(q2 + q3 + q4)
    return robot.a2 * robot.a3 * np.sin(q3) * np.sin(q5) * shoulder


def test_flange_site_matches_dh_fk(robot, rng):
    model, data = _compile(robot)
    site = _site(model, "flange")
    Q = random_configs(rng, robot, 250)
    T_dh = models.DHModel(robot).fk(Q)
    worst = 0.0
    for q, T in zip(Q, T_dh):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        worst = max(worst, np.abs(_site_pose(data, site) - T).max())
    assert worst < 1e-9


def test_tcp_site_is_the_flange_times_the_tool_offset(rng):
    robot = models.UR10E
    tool = np.eye(4)
    tool[:3, :3] = models.se3.rot_x(0.3) @ models.se3.rot_z(-1.1)
    tool[:3, 3] = (0.01, -0.02, 0.15)
    model, data = _compile(robot, tcp=tool)
    site = _site(model, "tcp")
    for q in random_configs(rng, robot, 50):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        expected = models.DHModel(robot).fk(q) @ tool
        assert np.abs(_site_pose(data, site) - expected).max() < 1e-9


def test_site_jacobian_matches_dh_and_closed_form_determinant(robot, rng):
    model, data = _compile(robot)
    site = _site(model, "flange")
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    dh = models.DHModel(robot)
    for q in random_configs(rng, robot, 200):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        J = np.vstack([jacp, jacr])
        assert np.abs(J - dh.jacobian(q)).max() < 1e-9
        assert np.linalg.det(J) == pytest.approx(_closed_form_det(robot, q), abs=1e-10)


def test_limits_masses_and_centres_of_mass_are_ur_data(robot, rng):
    model, data = _compile(robot)
    assert np.array_equal(model.jnt_range, np.column_stack([robot.q_min, robot.q_max]))
    assert np.array_equal(model.jnt_actfrcrange[:, 1], robot.tau_max)
    assert np.all(model.jnt_actfrclimited)
    assert np.allclose(model.body_mass[2:8], robot.masses, rtol=1e-12)
    # centre of mass of link i, in the world, against DH frame i times robot.coms[i]
    q = random_configs(rng, robot, 1)[0]
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    F = models.DHModel(robot).frames(q)
    for i in range(6):
        expected = F[i + 1, :3, :3] @ robot.coms[i] + F[i + 1, :3, 3]
        assert np.abs(data.xipos[i + 2] - expected).max() < 1e-12
    # ctrl limits are the speed limits; the servo's reference is held in the joint range
    assert np.array_equal(model.actuator_ctrlrange[0::2, 1], robot.qd_max)
    assert np.array_equal(model.actuator_actrange[0::2], model.jnt_range)


def test_link_inertias_are_physical(robot):
    model, _ = _compile(robot)
    inertia = model.body_inertia[2:8]
    assert np.all(inertia > 0.0)
    a, b, c = inertia.T
    assert np.all((a + b >= c) & (b + c >= a) & (a + c >= b))  # triangle inequality


def test_servo_is_critically_damped_on_the_largest_joint_inertia(robot, rng):
    model, data = _compile(robot)
    # the numpy estimate against MuJoCo's own joint-space inertia matrix
    largest = np.zeros(6)
    M = np.zeros((6, 6))
    for q in random_configs(rng, robot, 200):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, M)
        largest = np.maximum(largest, np.diag(M))
    inertia = mjcf.joint_inertia_bound(robot)
    assert np.all(largest <= 1.01 * inertia) and np.all(largest >= 0.9 * inertia)
    kp, kv = model.actuator_gainprm[0::2, 0], model.actuator_gainprm[1::2, 0]
    assert np.allclose(kv**2, 4.0 * kp * inertia, rtol=1e-9)
    assert np.allclose(np.sqrt(kp / inertia), mjcf.SERVO_BANDWIDTH, rtol=1e-9)


def test_committed_ur10e_asset_is_the_generated_one():
    assert mjcf.asset_path("ur10e").read_text() == mjcf.robot_mjcf(models.UR10E)


def test_bad_arguments_raise_value_error():
    with pytest.raises(ValueError, match="robot"):
        mjcf.robot_mjcf("ur10e")
    with pytest.raises(ValueError, match="tcp"):
        mjcf.robot_mjcf(models.UR10E, tcp=np.eye(3))
    with pytest.raises(ValueError, match="bandwidth"):
        mjcf.servo_gains(models.UR10E, bandwidth=float("nan"))
