"""The three models against each other and against central finite differences of FK."""

import numpy as np
import pytest
from spherify.models.se3 import rot_z

from spherify import models
from tests.conftest import random_configs


def _fd_twist_jacobian(pose_fn, q, h=1e-6):
    """Central differences of a pose map: columns [dp; w] with w from dR R^T."""
    J = np.zeros((6, q.size))
    for j in range(q.size):
        e = np.zeros_like(q)
        e[j] = h
        Tp, Tm = pose_fn(q + e), pose_fn(q - e)
        J[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ pose_fn(q)[:3, :3].T
        J[3:, j] = [W[2, 1], W[0, 2], W[1, 0]]
    return J


def test_all_models_agree_on_tcp_pose(robot, rng):
    Q = random_configs(rng, robot, 500)
    dh, ros, dec = models.DHModel(robot), models.RosModel(robot), models.DecoupledModel(robot)
    T_dh = dh.fk(Q)
    Rz = np.eye(4)
    Rz[:3, :3] = rot_z(np.pi)
    assert np.abs(dec.fk(Q) - T_dh).max() < 1e-12
    assert np.abs(ros.fk(Q) - Rz @ T_dh).max() < 1e-12
    for q, T in zip(Q[:20], T_dh[:20]):  # the single-configuration path too
        assert np.abs(dec.fk(q) - T).max() < 1e-12


def test_ur10e_zero_pose_matches_datasheet_geometry():
    # q = 0: arm stretched along -x of DH frame 0, flange pointing along -y (UR convention).
    r = models.UR10E
    T = models.DHModel(r).fk(np.zeros(6))
    assert np.allclose(T[:3, 3], [r.a2 + r.a3, -(r.d4 + r.d6), r.d1 - r.d5], atol=1e-15)


def test_jacobians_match_finite_differences(robot, rng):
    dh, ros, dec = models.DHModel(robot), models.RosModel(robot), models.DecoupledModel(robot)
    for q in random_configs(rng, robot, 25):
        for model in (dh, ros):
            assert np.abs(model.jacobian(q) - _fd_twist_jacobian(model.fk, q)).max() < 1e-8
        assert np.abs(dec.tcp_jacobian(q) - _fd_twist_jacobian(dec.fk, q)).max() < 1e-8

        def pose_b(x):
            T = dec.fk(x).copy()
            T[:3, 3] = dec.wrist_point(x)
            return T

        assert np.abs(dec.jacobian(q) - _fd_twist_jacobian(pose_b, q)).max() < 1e-8


def test_ros_jacobian_is_rotated_dh_jacobian(robot, rng):
    Q = random_configs(rng, robot, 200)
    B = np.kron(np.eye(2), rot_z(np.pi))
    J = models.RosModel(robot).jacobian(Q)
    assert np.abs(J - B @ models.DHModel(robot).jacobian(Q)).max() < 1e-12


def test_decoupled_structure(robot, rng):
    dec = models.DecoupledModel(robot)
    Q = random_configs(rng, robot, 300)
    J = dec.jacobian(Q)
    assert np.all(J[:, :3, 3:] == 0.0)  # the zero block of Eq. 10
    # B moves with q1..q3 only and sits at constant distance r from the flange.
    Q2 = Q.copy()
    Q2[:, 3:] = rng.uniform(-6, 6, (len(Q), 3))
    assert np.abs(dec.wrist_point(Q) - dec.wrist_point(Q2)).max() < 1e-15
    dist = np.linalg.norm(dec.fk(Q)[:, :3, 3] - dec.wrist_point(Q), axis=-1)
    assert np.abs(dist - robot.wrist_radius).max() < 1e-14
    # B is the DH frame-4 origin; the axes of joints 4 and 5 pass through it.
    F = models.DHModel(robot).frames(Q)
    assert np.abs(F[:, 4, :3, 3] - dec.wrist_point(Q)).max() < 1e-14


def test_closed_form_determinants_equal_numerical(robot, rng):
    Q = random_configs(rng, robot, 1000)
    dec = models.DecoupledModel(robot)
    q2, q3, q4, q5 = Q[:, 1], Q[:, 2], Q[:, 3], Q[:, 4]
    r = robot
    shoulder = r.a2 * np.cos(q2) + r.a3 * np.cos(q2 + q3) + r.d5 * np.sin(q2 + q3 + q4)
    det_full = r.a2 * r.a3 * np.sin(q3) * np.sin(q5) * shoulder
    assert np.abs(np.linalg.det(models.DHModel(r).jacobian(Q)) - det_full).max() < 1e-12
    assert np.abs(np.linalg.det(models.RosModel(r).jacobian(Q)) - det_full).max() < 1e-12
    assert np.abs(np.linalg.det(dec.j11(Q)) - dec.det_j11(Q)).max() < 1e-12
    assert np.abs(np.linalg.det(dec.j22(Q)) - dec.det_j22(Q)).max() < 1e-12
    assert np.abs(np.linalg.det(dec.jacobian(Q)) - dec.det(Q)).max() < 1e-12
    assert np.abs(np.linalg.det(dec.tcp_jacobian(Q)) - det_full).max() < 1e-12


def test_det_j22_is_minus_sin_q5_symbolically():
    sympy = pytest.importorskip("sympy")
    q4, q5 = sympy.symbols("q4 q5", real=True)

    def rz(t):
        return sympy.Matrix(
            [[sympy.cos(t), -sympy.sin(t), 0], [sympy.sin(t), sympy.cos(t), 0], [0, 0, 1]]
        )

    def rx(t):
        return sympy.Matrix(
            [[1, 0, 0], [0, sympy.cos(t), -sympy.sin(t)], [0, sympy.sin(t), sympy.cos(t)]]
        )

    # Wrist axes in frame 3: z3 = e_z, z4 = Rz(q4)Rx(pi/2) e_z, z5 = ... Rz(q5)Rx(-pi/2) e_z.
    R4 = rz(q4) * rx(sympy.pi / 2)
    R5 = R4 * rz(q5) * rx(-sympy.pi / 2)
    ez = sympy.Matrix([0, 0, 1])
    J22 = sympy.Matrix.hstack(ez, R4 * ez, R5 * ez)
    assert sympy.simplify(J22.det() + sympy.sin(q5)) == 0


def test_paper_eq13_coefficients_ur10e():
    # Paper: |J11| = 0.21 c2 s3 - 0.19 s2 + 0.19 c3^2 s2 + 0.19 c2 c3 s3. Expanding our closed
    # form gives a2^2 (-a3) c2 s3 + a2 a3^2 (c2 c3 s3 - s2 s3^2); with the 3-digit lengths of
    # the paper's Eqs. A3-A5 (0.613, 0.571) and truncation to 2 digits that is 0.21 / 0.19.
    r = models.UR10E
    dec = models.DecoupledModel(r)
    q = np.array([0.3, -0.7, 1.1, 0.2, 0.4, 0.5])
    c2, s2, c3, s3 = np.cos(q[1]), np.sin(q[1]), np.cos(q[2]), np.sin(q[2])
    k1, k2 = -(r.a2**2) * r.a3, -r.a2 * r.a3**2
    expanded = k1 * c2 * s3 - k2 * s2 + k2 * c3**2 * s2 + k2 * c2 * c3 * s3
    assert dec.det_j11(q) == pytest.approx(expanded, abs=1e-15)
    assert int(0.613**2 * 0.571 * 100) == 21 and int(0.613 * 0.571**2 * 100) == 19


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


def test_bad_robot_raises():
    with pytest.raises(ValueError, match="robot"):
        models.DHModel("ur10e")
