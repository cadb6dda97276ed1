"""GeneralDecoupledModel and the Panda's closed forms, against independent computations:
models.DecoupledModel for the URs, finite differences, numpy determinants, sympy."""

import math
from dataclasses import replace

import numpy as np
import pytest
import sympy as sp
from spherify.models import panda_singularities as ps
from spherify.models.arm import PANDA, ur_as_arm
from spherify.models.chain import ChainModel
from spherify.models.general_decoupled import GeneralDecoupledModel

from spherify import models
from tests.conftest import random_configs
from tests.models.test_chain import fd_twist_jacobian

A4, A5, D3, D5 = 0.0825, -0.0825, 0.316, 0.384  # Panda DH entries (rows of joints 4, 5, 3, 5)


def fd_grad(f, q, h=1e-6):
    return np.array([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(q.size)])


@pytest.fixture(scope="module")
def panda():
    return GeneralDecoupledModel(PANDA)


# -- UR arms: the general model is the paper's model of models.decoupled -------------------
def test_ur_reproduces_decoupled_model(robot, rng):
    Q = random_configs(rng, robot, 300)
    gen, dec = GeneralDecoupledModel(ur_as_arm(robot)), models.DecoupledModel(robot)
    assert np.abs(gen.wrist_point(Q) - dec.wrist_point(Q)).max() < 1e-12
    assert np.abs(gen.jacobian(Q) - dec.jacobian(Q)).max() < 1e-12
    assert np.abs(gen.j11(Q) - dec.j11(Q)).max() < 1e-12
    assert np.abs(gen.j21(Q) - dec.j21(Q)).max() < 1e-12
    assert np.abs(gen.j22(Q) - dec.j22(Q)).max() < 1e-12
    assert np.abs(gen.tcp_jacobian(Q) - dec.tcp_jacobian(Q)).max() < 1e-12
    assert np.abs(gen.arm_measure(Q) - dec.det_j11(Q)).max() < 1e-12
    assert np.abs(gen.wrist_measure(Q) - dec.det_j22(Q)).max() < 1e-12
    assert math.isclose(gen.r_be, robot.wrist_radius, abs_tol=1e-12)
    assert math.isclose(gen.r_fb, math.hypot(robot.a3, robot.d4), abs_tol=1e-12)
    assert math.isclose(gen.offset, robot.d4, abs_tol=1e-12)  # B = DH frame-3 origin + d4 z3


def test_ur_gradients_match_closed_form_and_finite_differences(rng):
    r = models.UR10E
    gen = GeneralDecoupledModel(ur_as_arm(r))
    Q = random_configs(rng, r, 20)
    q2, q3, q5 = Q[:, 1], Q[:, 2], Q[:, 4]
    # d/dq of -a2 a3 s3 (a2 c2 + a3 c23) and of -sin q5 (paper Eqs. 13, 17)
    k = -r.a2 * r.a3
    g2 = k * np.sin(q3) * (-r.a2 * np.sin(q2) - r.a3 * np.sin(q2 + q3))
    g3 = k * (np.cos(q3) * (r.a2 * np.cos(q2) + r.a3 * np.cos(q2 + q3))
              - np.sin(q3) * r.a3 * np.sin(q2 + q3))  # fmt: skip
    expected = np.zeros_like(Q)
    expected[:, 1], expected[:, 2] = g2, g3
    assert np.abs(gen.arm_measure_grad(Q) - expected).max() < 1e-12
    expected = np.zeros_like(Q)
    expected[:, 4] = -np.cos(q5)
    assert np.abs(gen.wrist_measure_grad(Q) - expected).max() < 1e-12
    for q in Q[:5]:
        assert np.abs(gen.arm_measure_grad(q) - fd_grad(gen.arm_measure, q)).max() < 1e-8


# -- the Panda's wrist geometry ------------------------------------------------------------
def _line_gap(p1, z1, p2, z2):
    n = np.cross(z1, z2)
    return abs(np.dot(p2 - p1, n)) / np.linalg.norm(n)


def test_panda_which_wrist_axes_meet(rng):
    chain = ChainModel(PANDA)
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
    F = ChainModel(PANDA).frames(Q)
    B = panda.wrist_point(Q)
    assert panda.offset == 0.0
    assert np.abs(B - F[:, 5, :3, 3]).max() < 1e-15  # B = origin of frames 5 and 6
    assert np.abs(B - F[:, 6, :3, 3]).max() < 1e-15
    be = np.linalg.norm(F[:, -1, :3, 3] - B, axis=-1)
    fb = np.linalg.norm(B - F[:, 4, :3, 3], axis=-1)
    assert np.ptp(be) < 1e-14 and math.isclose(panda.r_be, math.hypot(0.088, 0.107), rel_tol=1e-14)
    assert np.ptp(fb) < 1e-14 and math.isclose(panda.r_fb, math.hypot(A5, D5), rel_tol=1e-14)
    Q2 = Q.copy()
    Q2[:, 4:] = rng.uniform(-3, 3, size=(500, 3))  # B ignores the wrist joints
    assert np.abs(panda.wrist_point(Q2) - B).max() < 1e-15


def test_panda_block_jacobian_matches_finite_differences(panda, rng):
    def pose_b(x):
        T = panda.fk(x).copy()
        T[:3, 3] = panda.wrist_point(x)
        return T

    for q in random_configs(rng, PANDA, 10):
        J = panda.jacobian(q)
        assert J.shape == (6, 7) and panda.j11(q).shape == (3, 4)
        assert np.abs(J - fd_twist_jacobian(pose_b, q)).max() < 1e-8
        assert np.abs(J[:3, 4:]).max() == 0.0  # J12 = 0
        assert np.abs(panda.tcp_jacobian(q) - fd_twist_jacobian(panda.fk, q)).max() < 1e-8


def test_panda_measures_against_numpy(panda, rng):
    Q = random_configs(rng, PANDA, 300)
    J = panda.jacobian(Q)
    J11 = J[:, :3, :4]
    expected = np.sqrt(np.linalg.det(J11 @ np.swapaxes(J11, -1, -2)))
    assert np.abs(panda.arm_measure(Q) - expected).max() < 1e-12
    assert np.abs(panda.wrist_measure(Q) - np.linalg.det(J[:, 3:, 4:])).max() < 1e-12


def test_panda_gradients_match_finite_differences(panda, rng):
    for q in random_configs(rng, PANDA, 10):
        assert np.abs(panda.arm_measure_grad(q) - fd_grad(panda.arm_measure, q)).max() < 1e-8
        assert np.abs(panda.wrist_measure_grad(q) - fd_grad(panda.wrist_measure, q)).max() < 1e-8
    Q = random_configs(rng, PANDA, 4)
    assert np.allclose(panda.arm_measure_grad(Q), [panda.arm_measure_grad(q) for q in Q])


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
    ],
)  # fmt: skip
def test_rejects_structures_without_decoupling(arm, match):
    with pytest.raises(ValueError, match=match):
        GeneralDecoupledModel(arm)


def test_spherical_wrist_is_accepted():
    # Axes 5, 6, 7 through one point (a7 = 0, flange on axis 7): B is that point.
    arm = replace(PANDA, a=(0, 0, 0, 0.0825, -0.0825, 0, 0.0))
    model = GeneralDecoupledModel(arm)
    assert model.offset == 0.0 and math.isclose(model.r_be, 0.107, rel_tol=1e-14)


# -- the Panda's closed forms -------------------------------------------------------------------
def test_closed_forms_derived_with_sympy():
    """det J22 = sin q6 and det(J11 J11^T) = E^2 Sigma, exactly, for symbolic a4, a5, d3, d5."""
    s, c = sp.symbols("s1:8", real=True), sp.symbols("c1:8", real=True)
    a4, a5, d3, d5 = sp.symbols("a4 a5 d3 d5", real=True)
    h = sp.pi / 2
    alpha, a, d = [0, -h, h, h, -h, h, h], [0, 0, 0, a4, a5, 0, 0], [0, 0, d3, 0, d5, 0, 0]

    def T(i):
        ca, sa = sp.cos(alpha[i]), sp.sin(alpha[i])
        return sp.Matrix([[c[i], -s[i], 0, a[i]], [s[i] * ca, c[i] * ca, -sa, -sa * d[i]],
                          [s[i] * sa, c[i] * sa, ca, ca * d[i]], [0, 0, 0, 1]])  # fmt: skip

    F = [sp.eye(4)]  # frames 1..7 in frame-1 coordinates (measures ignore the q1 base turn)
    for i in range(1, 7):
        F.append((F[-1] * T(i)).applyfunc(sp.expand))
    z, p = [f[:3, 2] for f in F], [f[:3, 3] for f in F]
    B = p[4]
    r = B - p[0]
    cols = [z[i].cross(B - p[i]) for i in range(4)]
    basis = [s[k] ** 2 + c[k] ** 2 - 1 for k in range(7)]

    def zero(e):
        e = sp.expand(e)
        return e == 0 or sp.reduced(e, basis, *s, *c, a4, a5, d3, d5, order="lex")[1] == 0

    def det(*columns):
        return sp.Matrix.hstack(*columns).det()

    assert zero(det(z[4], z[5], z[6]) - s[5])
    s2, c2, s3, c3, s4, c4 = s[1], c[1], s[2], c[2], s[3], c[3]
    rx, rz = a4 + a5 * c4 - d5 * s4, d3 + a5 * s4 + d5 * c4
    E = (d3 * a5 - a4 * d5) * c4 - (a4 * a5 + d3 * d5) * s4
    sigma = rx**2 * (c3**2 + s2**2 * s3**2) + (c2 * c3 * rx + s2 * rz) ** 2
    assert zero(r.dot(r) - rx**2 - rz**2) and zero(cols[3].dot(r) - E)
    # Cauchy-Binet: det(J11 J11^T) = sum of the squared 3 x 3 minors of J11.
    assert zero(det(cols[0], cols[1], cols[2]))
    pairs = [(0, 1), (0, 2), (1, 2)]
    for i, j in pairs:
        assert zero(det(cols[i], cols[j], cols[3]) - E * det(z[i], z[j], r))
    assert zero(sum(det(z[i], z[j], r) ** 2 for i, j in pairs) - sigma)


def test_closed_forms_equal_the_general_model(panda, rng):
    Q = random_configs(rng, PANDA, 500)
    assert np.abs(ps.arm_measure(Q) - panda.arm_measure(Q)).max() < 1e-12
    assert np.abs(ps.margins(Q)["wrist"] - panda.wrist_measure(Q)).max() < 1e-12
    g_closed, g_gen = ps.arm_measure_grad(Q), panda.arm_measure_grad(Q)
    assert np.abs(g_closed - g_gen).max() < 1e-9 * max(1.0, np.abs(g_gen).max())
    assert np.abs(ps.margin_gradients(Q)["wrist"] - panda.wrist_measure_grad(Q)).max() < 1e-12


def test_elbow_angles_are_stretched_and_folded():
    stretched, folded = ps.elbow_angles()
    l1, l2 = math.hypot(A4, D3), math.hypot(A5, D5)
    assert math.isclose(stretched, -(math.atan(A4 / D3) + math.atan(-A5 / D5)), abs_tol=1e-15)
    assert math.isclose(folded, stretched + math.pi, abs_tol=1e-15)
    assert PANDA.q_min[3] < stretched < PANDA.q_max[3] and not (
        PANDA.q_min[3] < folded < PANDA.q_max[3]
    )
    # |S B| (shoulder point to decoupling point) is l1 + l2 when stretched, |l1 - l2| folded.
    dec = GeneralDecoupledModel(PANDA)
    for q4, length in ((stretched, l1 + l2), (folded, abs(l1 - l2))):
        q = np.array([0.3, -0.4, 0.5, q4, 0.1, 1.0, 0.2])
        S = np.array([0.0, 0.0, PANDA.d[0]])
        assert math.isclose(np.linalg.norm(dec.wrist_point(q) - S), length, abs_tol=1e-15)


def test_margins_vanish_on_the_singular_sets_and_gradients(rng):
    Q = random_configs(rng, PANDA, 100)
    m = ps.margins(Q)
    E = (D3 * A5 - A4 * D5) * np.cos(Q[:, 3]) - (A4 * A5 + D3 * D5) * np.sin(Q[:, 3])
    l1l2 = math.hypot(A4, D3) * math.hypot(A5, D5)
    assert np.abs(m["elbow"] + E / l1l2).max() < 1e-15
    Qs = Q.copy()
    Qs[:, 1], Qs[:, 2] = 0.0, np.pi / 2  # axes 1 and 3 aligned, axis 2 in the arm plane
    assert np.abs(ps.margins(Qs)["shoulder"]).max() < 1e-15
    assert np.abs(ps.arm_measure(Qs)).max() < 1e-15
    Qw = Q.copy()
    Qw[:, 5] = np.pi
    assert np.abs(ps.margins(Qw)["wrist"]).max() < 1e-15
    grads = ps.margin_gradients(Q[:10])
    for k, q in enumerate(Q[:10]):
        for name in ps.MARGIN_NAMES:
            fd = fd_grad(lambda x, name=name: ps.margins(x)[name], q)
            assert np.abs(grads[name][k] - fd).max() < 1e-8
        assert np.abs(ps.arm_measure_grad(q) - fd_grad(ps.arm_measure, q)).max() < 1e-8


def test_shoulder_factor_on_floats_is_sqrt_of_sigma_from_j11(panda, rng):
    """The control loop's float form against sqrt(det(J11 J11^T)) / |E| of the general
    model (numpy determinants), and its gradient against central differences."""
    shoulder = ps.ShoulderFactor(PANDA)
    Q = random_configs(rng, PANDA, 50)
    J11 = panda.j11(Q)
    E = (D3 * A5 - A4 * D5) * np.cos(Q[:, 3]) - (A4 * A5 + D3 * D5) * np.sin(Q[:, 3])
    ref = np.sqrt(np.linalg.det(J11 @ np.swapaxes(J11, -1, -2))) / np.abs(E)
    for q, r in zip(Q, ref):
        value, grad = shoulder(q.tolist())
        assert abs(value - r) < 1e-9 * r  # the determinant route rounds to ~1e-11
        fd = fd_grad(lambda x: shoulder(x.tolist())[0], q)
        assert np.abs(np.array(grad) - fd).max() < 1e-8
    assert shoulder([0.0, 0.0, np.pi / 2, -1.0, 0.0, 1.0, 0.0])[0] < 1e-15


def test_closed_forms_reject_other_structures():
    with pytest.raises(ValueError, match="Panda's structure"):
        ps.margins(np.zeros(7), ur_as_arm(models.UR10E))
    with pytest.raises(ValueError, match="Panda's structure"):
        ps.elbow_angles(replace(PANDA, d=(0.333, 0, 0.316, 0.01, 0.384, 0, 0)))
    with pytest.raises(ValueError, match="shape"):
        ps.margins(np.zeros(6))
    with pytest.raises(ValueError, match="Panda's structure"):
        ps.ShoulderFactor(ur_as_arm(models.UR10E))


def test_truncated_panda_has_skew_wrist_axes():
    six = replace(PANDA, d=PANDA.d[:6], a=PANDA.a[:6], alpha=PANDA.alpha[:6], q_min=-1, q_max=1,
                  qd_max=1, qdd_max=1, tau_max=1, masses=None, coms=None)  # fmt: skip
    with pytest.raises(ValueError, match=r"joints 4 and 5 are skew \(distance 0.0825 m\)"):
        GeneralDecoupledModel(six)
