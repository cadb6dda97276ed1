"""The generated MJCF of every arm (the UR tree; the general tree of the Panda, modified DH,
and of a standard-DH table of no family) against DHModel, MuJoCo's own Jacobians and
inertia matrix, the closed-form determinant and the arms' data."""

import functools

import mujoco
import numpy as np
import pytest

from spherify import models
from spherify.models import mjcf
from spherify.models.robots import PANDA, RobotParams
from spherify.models.se3 import rot_x, rot_z
from tests.conftest import random_configs
from tests.models.test_kinematics import NO_FAMILY

ARMS = {**models.ROBOTS, NO_FAMILY.name: NO_FAMILY}


@pytest.fixture(params=sorted(ARMS), ids=str)
def arm(request):
    """Every built-in arm and a standard-DH table of no family (the general tree)."""
    return ARMS[request.param]


def _tool():
    T = np.eye(4)
    T[:3, :3] = rot_x(0.3) @ rot_z(-1.1)
    T[:3, 3] = (0.01, -0.02, 0.15)
    return T


@functools.cache
def _model(name, with_tool=False):
    return mujoco.MjModel.from_xml_string(
        mjcf.robot_mjcf(ARMS[name], tcp=_tool() if with_tool else None)
    )


def _compile(arm, with_tool=False):
    model = _model(arm.name, with_tool)
    return model, mujoco.MjData(model)


def _pose(xpos, xmat):
    T = np.eye(4)
    T[:3, :3] = xmat.reshape(3, 3)
    T[:3, 3] = xpos
    return T


def _site_pose(model, data, name):
    site = model.site(name).id
    return _pose(data.site_xpos[site], data.site_xmat[site])


def _is_ur(arm):
    return arm.name in models.ROBOTS and arm.family.name == "ur"


def test_flange_and_tcp_sites_match_dh_fk(arm, rng):
    tool = _tool()
    model, data = _compile(arm, with_tool=True)
    dh = models.DHModel(arm)
    assert model.nq == model.nv == arm.dof
    for q in random_configs(rng, arm, 50):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        T = dh.fk(q)
        assert np.abs(_site_pose(model, data, "flange") - T).max() < 1e-12
        assert np.abs(_site_pose(model, data, "tcp") - T @ tool).max() < 1e-12
        assert np.abs(_site_pose(model, data, "base") - np.eye(4)).max() == 0.0


def test_site_jacobian_matches_dh_jacobian(arm, rng):
    model, data = _compile(arm)
    site = model.site("flange").id
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    dh = models.DHModel(arm)
    for q in random_configs(rng, arm, 50):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        assert np.abs(np.vstack([jacp, jacr]) - dh.jacobian(q)).max() < 1e-12


def test_ur_site_jacobian_determinant_is_the_closed_form(ur_robot, rng):
    """det J = a2 a3 s3 s5 (a2 c2 + a3 c23 + d5 s234) (docs/mathematics.md)."""
    model, data = _compile(ur_robot)
    site = model.site("flange").id
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    r = ur_robot
    for q in random_configs(rng, r, 200):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        q2, q3, q4, q5 = q[1], q[2], q[3], q[4]
        shoulder = r.a2 * np.cos(q2) + r.a3 * np.cos(q2 + q3) + r.d5 * np.sin(q2 + q3 + q4)
        expected = r.a2 * r.a3 * np.sin(q3) * np.sin(q5) * shoulder
        assert np.linalg.det(np.vstack([jacp, jacr])) == pytest.approx(expected, abs=1e-10)


def test_names_limits_masses_and_centres_of_mass_are_the_arm_data(arm, rng):
    model, data = _compile(arm)
    names = mjcf.joint_names(arm)
    if _is_ur(arm):
        assert names == mjcf.JOINT_NAMES and mjcf.link_names(arm) == mjcf.LINK_NAMES
    else:
        assert names == tuple(f"joint{i}" for i in range(1, arm.dof + 1))
        assert mjcf.link_names(arm) == tuple(f"link{i}" for i in range(1, arm.dof + 1))
    assert [model.joint(i).name for i in range(model.njnt)] == list(names)
    assert [model.body(i + 2).name for i in range(arm.dof)] == list(mjcf.link_names(arm))
    assert [model.actuator(i).name for i in range(model.nu)] == [
        f"{j}_{kind}" for j in names for kind in ("ref", "vel")
    ]
    assert np.array_equal(model.jnt_range, np.column_stack([arm.q_min, arm.q_max]))
    assert np.array_equal(model.jnt_actfrcrange[:, 1], arm.tau_max)
    assert np.all(model.jnt_actfrclimited) and np.all(model.body_gravcomp[2:] == 1.0)
    assert np.array_equal(model.actuator_ctrlrange[0::2, 1], arm.qd_max)
    assert np.array_equal(model.actuator_actrange[0::2], model.jnt_range)
    assert np.allclose(model.body_mass[2:], arm.masses, rtol=1e-12)
    # centre of mass of link i in the world: the DH link frame i (either convention) times
    # arm.coms[i], from the chain's frames
    dh = models.DHModel(arm)
    for q in random_configs(rng, arm, 5):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        F = dh.frames(q)
        for i in range(arm.dof):
            expected = F[i + 1, :3, :3] @ arm.coms[i] + F[i + 1, :3, 3]
            assert np.abs(data.xipos[i + 2] - expected).max() < 1e-12


def test_link_inertias_are_physical(arm):
    model, _ = _compile(arm)
    inertia = model.body_inertia[2:]
    assert np.all(inertia > 0.0)
    a, b, c = inertia.T
    assert np.all((a + b >= c) & (b + c >= a) & (a + c >= b))  # triangle inequality


def test_servo_is_critically_damped_on_the_largest_joint_inertia(arm, rng):
    model, data = _compile(arm)
    # the numpy estimate against MuJoCo's own joint-space inertia matrix
    largest = np.zeros(arm.dof)
    M = np.zeros((arm.dof, arm.dof))
    for q in random_configs(rng, arm, 200 if _is_ur(arm) else 1000):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, M)
        largest = np.maximum(largest, np.diag(M))
    inertia = mjcf.joint_inertia_bound(arm)
    assert inertia.shape == (arm.dof,)
    assert np.all(largest <= 1.01 * inertia) and np.all(largest >= 0.9 * inertia)
    kp, kv = model.actuator_gainprm[0::2, 0], model.actuator_gainprm[1::2, 0]
    assert np.allclose(kv**2, 4.0 * kp * inertia, rtol=1e-9)
    assert np.allclose(np.sqrt(kp / inertia), mjcf.SERVO_BANDWIDTH, rtol=1e-9)


def test_flange_offset_is_the_flange_in_the_last_link(arm, rng):
    model, data = _compile(arm)
    q = random_configs(rng, arm, 1)[0]
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    last = model.body(mjcf.link_names(arm)[-1]).id
    T_last = _pose(data.xpos[last], data.xmat[last])
    expected = models.DHModel(arm).fk(q)
    assert np.abs(T_last @ mjcf.flange_offset(arm) - expected).max() < 1e-12
    if _is_ur(arm):  # Tz(d6): DH frame 6 is d6 along the wrist-3 body's axis
        T = np.eye(4)
        T[2, 3] = arm.d6
        assert np.array_equal(mjcf.flange_offset(arm), T)


@pytest.mark.parametrize("name", ["ur10e", "panda"])
def test_committed_asset_is_the_generated_one(name):
    # python -m spherify.models.mjcf rewrites them
    assert mjcf.asset_path(name).read_text() == mjcf.robot_mjcf(models.get_robot(name))


def test_bad_arguments_raise_value_error():
    for fn in (mjcf.robot_mjcf, mjcf.joint_names, mjcf.link_names, mjcf.flange_offset):
        with pytest.raises(ValueError, match="robot"):
            fn("panda")
    for robot in (models.UR10E, PANDA):
        with pytest.raises(ValueError, match="tcp"):
            mjcf.robot_mjcf(robot, tcp=np.eye(3))
    with pytest.raises(ValueError, match="bandwidth"):
        mjcf.servo_gains(models.UR10E, bandwidth=float("nan"))
    with pytest.raises(ValueError, match="bandwidth"):
        mjcf.servo_gains(PANDA, bandwidth=0.0)
    limits = {"q_min": -2.0, "q_max": 2.0, "qd_max": 1.0, "tau_max": 10.0}
    bare = RobotParams("bare", True, (0.3, 0.0), (0.0, 0.2), (0.0, 1.5708), **limits)  # no masses
    with pytest.raises(ValueError, match="masses"):
        mjcf.robot_mjcf(bare)
    ur_bare = models.ur_robot("ur_bare", 0.18, -0.6, -0.57, 0.17, 0.12, 0.12, qd_max=1, tau_max=1)
    with pytest.raises(ValueError, match="masses"):
        mjcf.robot_mjcf(ur_bare)
