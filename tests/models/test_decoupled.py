"""DecoupledModel (n = 6 and 7) against independent computations: the UR closed forms and
sympy, central finite differences, numpy determinants and the chain's own frames."""

import math
from dataclasses import replace

import numpy as np
import pytest

from spherify import models
from spherify.models import panda_singularities as ps
from spherify.models.robots import PANDA
from tests.conftest import fd_grad, fd_twist_jacobian, random_configs


@pytest.fixture(scope="module")
def panda():
    return models.DecoupledModel(PANDA)


# -- every arm -------------------------------------------------------------------------------
def test_block_jacobian_matches_finite_differences(robot, rng):
    dec = models.DecoupledModel(robot)
    m = robot.dof - 3

    def pose_b(x):
        T = dec.fk(x).copy()
        T[:3, 3] = dec.wrist_point(x)
        return T

    for q in random_configs(rng, robot, 10):
        J = dec.jacobian(q)
        assert J.shape == (6, robot.dof) and dec.j11(q).shape == (3, m)
        assert np.abs(J - fd_twist_jacobian(pose_b, q)).max() < 1e-8
        assert np.abs(J[:3, m:]).max() == 0.0  # J12 = 0, Eq. 10
        assert np.abs(dec.tcp_jacobian(q) - fd_twist_jacobian(dec.fk, q)).max() < 1e-8
        assert np.array_equal(J[:3, :m], dec.j11(q))
        assert np.array_equal(J[3:, :m], dec.j21(q)) and np.array_equal(J[3:, m:], dec.j22(q))


def test_flange_jacobian_and_pose_equal_the_dh_model(robot, rng):
    Q = random_configs(rng, robot, 300)
    dec, dh = models.DecoupledModel(robot), models.DHModel(robot)
    assert np.abs(dec.fk(Q) - dh.fk(Q)).max() < 1e-12
    assert np.abs(dec.tcp_jacobian(Q) - dh.jacobian(Q)).max() < 1e-12


def test_b_moves_with_the_arm_joints_only_at_constant_distances(robot, rng):
    dec = models.DecoupledModel(robot)
    m = robot.dof - 3
    Q = random_configs(rng, robot, 300)
    B = dec.wrist_point(Q)
    Q2 = Q.copy()
    Q2[:, m:] = rng.uniform(-6, 6, (len(Q), 3))
    assert np.abs(dec.wrist_point(Q2) - B).max() < 1e-15
    F = models.DHModel(robot).frames(Q)
    A = models.DHModel(robot).axis_frames(Q)
    assert np.abs(np.linalg.norm(F[:, -1, :3, 3] - B, axis=-1) - dec.r_be).max() < 1e-14
    assert np.abs(np.linalg.norm(B - A[:, m - 1, :3, 3], axis=-1) - dec.r_fb).max() < 1e-14
    # B lies on the axes of joints n-2 and n-1
    for k in (m, m + 1):
        rel = B - A[:, k, :3, 3]
        assert np.abs(np.cross(rel, A[:, k, :3, 2])).max() < 1e-14


def test_measures_against_numpy_and_gradients_against_finite_differences(robot, rng):
    dec = models.DecoupledModel(robot)
    m = robot.dof - 3
    Q = random_configs(rng, robot, 300)
    J11 = models.DecoupledModel(robot).jacobian(Q)[:, :3, :m]
    if robot.dof == 6:
        expected = np.linalg.det(J11)
    else:
        expected = np.sqrt(np.linalg.det(J11 @ np.swapaxes(J11, -1, -2)))
    assert np.abs(dec.arm_measure(Q) - expected).max() < 1e-12
    assert np.abs(dec.wrist_measure(Q) - np.linalg.det(dec.jacobian(Q)[:, 3:, m:])).max() < 1e-12
    for q in Q[:8]:
        assert np.abs(dec.arm_measure_grad(q) - fd_grad(dec.arm_measure, q)).max() < 1e-8
        assert np.abs(dec.wrist_measure_grad(q) - fd_grad(dec.wrist_measure, q)).max() < 1e-8
    assert np.allclose(dec.arm_measure_grad(Q[:4]), [dec.arm_measure_grad(q) for q in Q[:4]])


# -- the UR family: closed forms --------------------------------------------------------------
def test_ur_closed_forms_equal_the_numerical_blocks(ur_robot, rng):
    r, dec = ur_robot, models.DecoupledModel(ur_robot)
    Q = random_configs(rng, r, 1000)
    assert np.abs(np.linalg.det(dec.j11(Q)) - dec.det_j11(Q)).max() < 1e-12
    assert np.abs(np.linalg.det(dec.j22(Q)) - dec.det_j22(Q)).max() < 1e-12
    assert np.abs(np.linalg.det(dec.jacobian(Q)) - dec.det(Q)).max() < 1e-12
    assert np.abs(dec.arm_measure(Q) - dec.det_j11(Q)).max() < 1e-12
    assert np.abs(dec.wrist_measure(Q) - dec.det_j22(Q)).max() < 1e-12
    # B is the DH frame-4 origin, |B E| = r = sqrt(d5^2 + d6^2) (Eq. 1b), |F B| = |(a3, d4)|
    F = models.DHModel(r).frames(Q)
    assert np.abs(F[:, 4, :3, 3] - dec.wrist_point(Q)).max() < 1e-14
    assert dec.r == r.wrist_radius and math.isclose(dec.r_be, r.wrist_radius, abs_tol=1e-12)
    assert math.isclose(dec.r_fb, math.hypot(r.a3, r.d4), abs_tol=1e-12)
    assert math.isclose(dec.offset, r.d4, abs_tol=1e-12)  # B = DH frame-3 origin + d4 z3


def test_ur_frames_are_the_papers(ur_robot, rng):
    r, dec = ur_robot, models.DecoupledModel(ur_robot)
    Q = random_configs(rng, r, 200)
    F, dh = dec.frames(Q), models.DHModel(r).frames(Q)
    assert F.shape == (200, len(models.decoupled.DEC_FRAME_NAMES), 4, 4)
    assert np.array_equal(F[:, :4], dh[:, :4])
    B = dec.wrist_point(Q)
    for i in (4, 5, 6, 7):  # O4, O5, O6, O_beta at B; orientations of the DH frames
        assert np.array_equal(F[:, i, :3, 3], B)
    assert np.abs(F[:, 4:7, :3, :3] - dh[:, 4:7, :3, :3]).max() == 0.0
    beta = math.atan2(r.d6, -r.d5)
    assert np.abs(F[:, 7, :3, :3] - dh[:, 5, :3, :3] @ models.se3.rot_x(beta)).max() < 1e-15
    assert np.abs(F[:, 8] - dh[:, -1]).max() < 1e-12  # the tcp frame is the flange


def test_ur_gradients_match_closed_form(rng):
    r = models.UR10E
    dec = models.DecoupledModel(r)
    Q = random_configs(rng, r, 20)
    q2, q3, q5 = Q[:, 1], Q[:, 2], Q[:, 4]
    # d/dq of -a2 a3 s3 (a2 c2 + a3 c23) and of -sin q5 (paper Eqs. 13, 17)
    k = -r.a2 * r.a3
    g2 = k * np.sin(q3) * (-r.a2 * np.sin(q2) - r.a3 * np.sin(q2 + q3))
    g3 = k * (np.cos(q3) * (r.a2 * np.cos(q2) + r.a3 * np.cos(q2 + q3))
              - np.sin(q3) * r.a3 * np.sin(q2 + q3))  # fmt: skip
    expected = np.zeros_like(Q)
    expected[:, 1], expected[:, 2] = g2, g3
    assert np.abs(dec.arm_measure_grad(Q) - expected).max() < 1e-12
    expected = np.zeros_like(Q)
    expected[:, 4] = -np.cos(q5)
    assert np.abs(dec.wrist_measure_grad(Q) - expected).max() < 1e-12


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


def test_ur_closed_forms_raise_for_another_family(panda):
    for method in ("det_j11", "det_j22", "det", "frames"):
        with pytest.raises(ValueError, match="UR family only"):
            getattr(panda, method)(np.zeros(7))


# -- the Panda's wrist geometry ------------------------------------------------------------
def _line_gap(p1, z1, p2, z2):
    n = np.cross(z1, z2)
    return abs(np.dot(p2 - p1, n)) / np.linalg.norm(n)


def test_panda_which_wrist_axes_meet(rng):
    chain = models.DHModel(PANDA)
    for q in random_configs(rng, PANDA, 20):
        A = chain.axis_frames(q)
        gap = {
            (i + 1, j + 1): _line_gap(A[i, :3, 3], A[i, :3, 2], A[j, :3, 3], A[j, :3, 2])
            for i, j in ((3, 4), (4, 5), (5, 6))
        }
        assert gap[(5, 6)] < 1e-15  # axes 5 and 6 meet (at the frame-5 origin)
        assert math.isclose(gap[(4, 5)], 0.0825, abs_tol=1e-14)  # skew
        assert math.isclose(gap[(6, 7)], 0.088, abs_tol=1e-14)  # skew: not a spherical wrist


def test_panda_decoupling_point_and_constant_distances(panda, rng):
    Q = random_configs(rng, PANDA, 500)
    F = models.DHModel(PANDA).frames(Q)
    B = panda.wrist_point(Q)
    assert panda.offset == 0.0
    assert np.abs(B - F[:, 5, :3, 3]).max() < 1e-15  # B = origin of frames 5 and 6
    assert np.abs(B - F[:, 6, :3, 3]).max() < 1e-15
    assert math.isclose(panda.r_be, math.hypot(0.088, 0.107), rel_tol=1e-14)
    assert math.isclose(panda.r_fb, math.hypot(-0.0825, 0.384), rel_tol=1e-14)


def test_seven_dof_measures_versus_flange_jacobian_rank(panda, rng):
    # n = 7: a zero arm measure makes the B Jacobian singular; a zero wrist measure does not
    # (self-motion of joints 1-4). The flange Jacobian keeps rank 6 on all three sets.
    def sigma_min(J):
        return np.linalg.svd(J, compute_uv=False)[..., -1]

    Q = random_configs(rng, PANDA, 200)
    Qe, Qw, Qs = Q.copy(), Q.copy(), Q.copy()
    Qe[:, 3] = ps.elbow_angles()[0]
    Qw[:, 5] = 0.0
    Qs[:, 1], Qs[:, 2] = 0.0, np.pi / 2
    assert sigma_min(panda.jacobian(Qs)).max() < 1e-12
    assert np.median(sigma_min(panda.tcp_jacobian(Qs))) > 1e-3
    assert sigma_min(panda.jacobian(Qe)).max() < 1e-12
    assert np.median(sigma_min(panda.tcp_jacobian(Qe))) > 1e-3
    assert np.median(sigma_min(panda.jacobian(Qw))) > 1e-3
    assert np.median(sigma_min(panda.tcp_jacobian(Qw))) > 1e-3


# -- structures the decoupled model must reject ----------------------------------------------
@pytest.mark.parametrize(
    ("arm", "match"),
    [
        (replace(PANDA, a=(0, 0, 0, 0.0825, -0.0825, 0.01, 0.088)), "skew"),
        (replace(PANDA, alpha=(0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, 0, np.pi / 2)),
         "parallel"),
        (replace(PANDA, flange=np.array([[1, 0, 0, 0.02], [0, 1, 0, 0], [0, 0, 1, 0.107],
                                         [0, 0, 0, 1.0]])), r"\|B E\| varies"),
        (replace(PANDA, d=PANDA.d[:5], a=PANDA.a[:5], alpha=PANDA.alpha[:5], q_min=-1, q_max=1,
                 qd_max=1, qdd_max=1, tau_max=1, masses=None, coms=None), "6 or 7 joints"),
        (replace(PANDA, d=PANDA.d[:6], a=PANDA.a[:6], alpha=PANDA.alpha[:6], q_min=-1, q_max=1,
                 qd_max=1, qdd_max=1, tau_max=1, masses=None, coms=None),
         r"joints 4 and 5 are skew \(distance 0.0825 m\)"),
    ],
)  # fmt: skip
def test_rejects_structures_without_decoupling(arm, match):
    with pytest.raises(ValueError, match=match):
        models.DecoupledModel(arm)


def test_spherical_wrist_is_accepted(rng):
    # Axes 5, 6, 7 through one point (a7 = 0, flange on axis 7): B is that point.
    arm = replace(PANDA, name="spherical", a=(0, 0, 0, 0.0825, -0.0825, 0, 0.0))
    model = models.DecoupledModel(arm)
    assert model.offset == 0.0 and math.isclose(model.r_be, 0.107, rel_tol=1e-14)
    q = random_configs(rng, arm, 1)[0]
    assert np.abs(model.tcp_jacobian(q) - fd_twist_jacobian(model.fk, q)).max() < 1e-8
