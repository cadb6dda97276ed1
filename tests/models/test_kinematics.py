"""DHModel for every arm (both DH conventions) and RosModel for the URs, against explicit
products of the DH matrices, central finite differences of FK and each other."""

import numpy as np
import pytest

from spherify import models
from spherify.models.robots import PANDA, RobotParams
from spherify.models.se3 import rot_x, rot_z
from tests.conftest import fd_twist_jacobian, random_configs


def _hom(R=None, p=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3] = np.eye(3) if R is None else R
    T[:3, 3] = p
    return T


def _explicit_fk(robot, q):
    """The flange by explicit products of 4 x 4 matrices, row by row of the DH table:
    Rz(q) Tz(d) Tx(a) Rx(alpha) (standard) or Rx(alpha) Tx(a) Rz(q) Tz(d) (modified)."""
    T = np.eye(4)
    for qi, a, d, al in zip(q, robot.a, robot.d, robot.alpha):
        if robot.modified:
            T = T @ _hom(rot_x(al)) @ _hom(p=(a, 0, 0)) @ _hom(rot_z(qi)) @ _hom(p=(0, 0, d))
        else:
            T = T @ _hom(rot_z(qi)) @ _hom(p=(0, 0, d)) @ _hom(p=(a, 0, 0)) @ _hom(rot_x(al))
    return T @ robot.flange_matrix


#: A standard-DH table of no built-in family: the UR5e's with a 20 mm flange adapter.
_ADAPTER = _hom(rot_z(0.4), (0.0, 0.01, 0.02))
NO_FAMILY = RobotParams(
    name="ur5e_adapter", modified=False, d=models.UR5E.d, a=models.UR5E.a,
    alpha=models.UR5E.alpha, q_min=models.UR5E.q_min, q_max=models.UR5E.q_max,
    qd_max=models.UR5E.qd_max, tau_max=models.UR5E.tau_max, flange=_ADAPTER,
    masses=models.UR5E.masses, coms=models.UR5E.coms,
)  # fmt: skip


@pytest.fixture(params=[*sorted(models.ROBOTS), NO_FAMILY.name], ids=str)
def any_arm(request):
    """Every built-in arm and :data:`NO_FAMILY`."""
    return models.ROBOTS.get(request.param, NO_FAMILY)


def test_fk_matches_explicit_products(any_arm, rng):
    dh = models.DHModel(any_arm)
    Q = random_configs(rng, any_arm, 50)
    T = dh.fk(Q)
    assert np.abs(T - np.array([_explicit_fk(any_arm, q) for q in Q])).max() < 1e-14
    F = dh.frames(Q)
    assert F.shape == (50, any_arm.dof + 2, 4, 4) and np.array_equal(F[:, -1], T)
    assert np.array_equal(F[:, -1], F[:, -2] @ any_arm.flange_matrix)


def test_jacobian_matches_finite_differences(any_arm, rng):
    dh = models.DHModel(any_arm)
    for q in random_configs(rng, any_arm, 20):
        J = dh.jacobian(q)
        assert J.shape == (6, any_arm.dof)
        assert np.abs(J - fd_twist_jacobian(dh.fk, q)).max() < 1e-8


def test_fk_and_jacobian_with_a_tcp_offset(robot, rng):
    tool = _hom(rot_x(0.3) @ rot_z(-1.1), (0.01, -0.02, 0.15))
    dh = models.DHModel(robot)
    Q = random_configs(rng, robot, 10)
    T, J = dh.fk_and_jacobian(Q, tool)
    assert np.abs(T - dh.fk(Q) @ tool).max() < 1e-15
    for q, Jq in zip(Q, J):
        assert np.abs(Jq - fd_twist_jacobian(lambda x: dh.fk(x) @ tool, q)).max() < 1e-8


def test_axis_frames_carry_the_joint_axes(robot, rng):
    # Joint i turns about z of its axis frame, so rotating q_i leaves that axis fixed.
    dh = models.DHModel(robot)
    q = random_configs(rng, robot, 1)[0]
    A0 = dh.axis_frames(q)
    assert A0.shape == (robot.dof, 4, 4)
    assert np.array_equal(A0, dh.select_axes(dh.frames(q)))
    for i in range(robot.dof):
        dq = np.zeros(robot.dof)
        dq[i] = 0.3
        A1 = dh.axis_frames(q + dq)[i]
        assert np.allclose(A0[i, :3, 2:], A1[:3, 2:], atol=1e-14)


def test_batch_equals_single(robot, rng):
    dh = models.DHModel(robot)
    Q = random_configs(rng, robot, 5)
    J, T = dh.jacobian(Q), dh.fk(Q)
    for q, Jq, Tq in zip(Q, J, T):
        assert np.array_equal(dh.jacobian(q), Jq) and np.array_equal(dh.fk(q), Tq)


def test_panda_zero_pose():
    # Franka's zero pose: arm straight up, flange at x = 0.088 (a7), z = 0.333 + 0.316 + 0.384
    # - 0.107 = 0.926 m, flange z pointing down.
    T = models.DHModel(PANDA).fk(np.zeros(7))
    assert np.allclose(T[:3, 3], [0.088, 0.0, 0.926], atol=1e-15)
    assert np.allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-15)


def test_ur10e_zero_pose_matches_datasheet_geometry():
    # q = 0: arm stretched along -x of DH frame 0, flange pointing along -y (UR convention).
    r = models.UR10E
    T = models.DHModel(r).fk(np.zeros(6))
    assert np.allclose(T[:3, 3], [r.a2 + r.a3, -(r.d4 + r.d6), r.d1 - r.d5], atol=1e-15)


def test_ur_models_agree_on_tcp_pose(ur_robot, rng):
    Q = random_configs(rng, ur_robot, 500)
    dh, ros = models.DHModel(ur_robot), models.RosModel(ur_robot)
    dec = models.DecoupledModel(ur_robot)
    T_dh = dh.fk(Q)
    Rz = np.eye(4)
    Rz[:3, :3] = rot_z(np.pi)
    assert np.abs(dec.fk(Q) - T_dh).max() < 1e-12
    assert np.abs(ros.fk(Q) - Rz @ T_dh).max() < 1e-12
    for q, T in zip(Q[:20], T_dh[:20]):  # the single-configuration path too
        assert np.abs(dec.fk(q) - T).max() < 1e-12


def test_ros_jacobian_matches_finite_differences_and_is_rotated_dh(ur_robot, rng):
    ros = models.RosModel(ur_robot)
    for q in random_configs(rng, ur_robot, 25):
        assert np.abs(ros.jacobian(q) - fd_twist_jacobian(ros.fk, q)).max() < 1e-8
    Q = random_configs(rng, ur_robot, 200)
    B = np.kron(np.eye(2), rot_z(np.pi))
    assert np.abs(ros.jacobian(Q) - B @ models.DHModel(ur_robot).jacobian(Q)).max() < 1e-12


def test_ur_determinant_closed_form(ur_robot, rng):
    Q = random_configs(rng, ur_robot, 1000)
    q2, q3, q4, q5 = Q[:, 1], Q[:, 2], Q[:, 3], Q[:, 4]
    r = ur_robot
    shoulder = r.a2 * np.cos(q2) + r.a3 * np.cos(q2 + q3) + r.d5 * np.sin(q2 + q3 + q4)
    det_full = r.a2 * r.a3 * np.sin(q3) * np.sin(q5) * shoulder
    assert np.abs(np.linalg.det(models.DHModel(r).jacobian(Q)) - det_full).max() < 1e-12
    assert np.abs(np.linalg.det(models.RosModel(r).jacobian(Q)) - det_full).max() < 1e-12


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(5),
        np.zeros((3, 7)),
        [np.nan] * 6,
        [0, 0, np.inf, 0, 0, 0],
        "abc",
        np.zeros((2, 2, 6)),
    ],
)
def test_bad_configuration_raises(bad):
    for model in (models.DHModel, models.RosModel, models.DecoupledModel):
        with pytest.raises(ValueError, match="q"):
            model(models.UR10E).fk(bad)


def test_bad_robot_and_panda_configuration_raise():
    with pytest.raises(ValueError, match="robot"):
        models.DHModel("ur10e")
    dh = models.DHModel(PANDA)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        dh.fk(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        dh.jacobian(np.full(7, np.nan))
