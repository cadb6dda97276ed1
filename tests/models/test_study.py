"""The paper's study (models.study) against the paper's tables and independent computations."""

import math

import numpy as np
import pytest
import sympy as sp

from spherify import models
from spherify.models import study
from spherify.models.q2_curve import PAPER_COEFFS
from tests.conftest import random_configs

N = 10_000
UR10E = models.UR10E
# Paper, Table 3 (q2_sing), values we must reproduce where the paper is right.
PAPER_T3_ROS_PCT = 2.71
PAPER_T3_ROS_STD = 0.0149
PAPER_T3_ROS_MAX = 0.0418
PAPER_T3_ROS_MIN = -0.0419
PAPER_T3_DEC_STD = 3.51e-05


@pytest.fixture(scope="module")
def result():
    return study.run_study(UR10E, samples=N, seed=0)


def _binomial_tol_pct(p_pct: float, n: int, sigmas: float = 4.0) -> float:
    p = p_pct / 100.0
    return 100.0 * sigmas * math.sqrt(max(p * (1.0 - p), 1.0 / n) / n)


def _wrap(x):
    return (x + math.pi) % (2.0 * math.pi) - math.pi


# -- Eq. 13, Eq. 16, Eq. 11 ---------------------------------------------------------------


def test_eq13_fit_is_the_closed_form_for_every_robot(ur_robot, rng):
    robot = ur_robot
    fit = study.fit_det_j11(robot, rng)
    a2, a3 = robot.a2, robot.a3
    expected = [-(a2**2) * a3, a2 * a3**2, -a2 * a3**2, -a2 * a3**2]
    assert np.abs(np.array(fit["fit"]) - expected).max() < 1e-9
    assert fit["max_residual"] < 1e-14


def test_eq13_fit_matches_sympy_derivation(rng):
    # det J11 from symbolic DH matrices, reduced to the basis {c2 s3, s2, c3^2 s2, c2 c3 s3}.
    q1, q2, q3 = sp.symbols("q1 q2 q3", real=True)
    r = UR10E
    a2, a3 = sp.Rational(str(r.a2)), sp.Rational(str(r.a3))
    d1, d4 = sp.Rational(str(r.d1)), sp.Rational(str(r.d4))

    def T(q, d, a, alpha):
        c, s, ca, sa = sp.cos(q), sp.sin(q), sp.cos(alpha), sp.sin(alpha)
        return sp.Matrix(
            [[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s], [0, sa, ca, d], [0, 0, 0, 1]]
        )

    F = [sp.eye(4)]
    for q, d, a, alpha in ((q1, d1, 0, sp.pi / 2), (q2, 0, a2, 0), (q3, 0, a3, 0), (0, d4, 0, 0)):
        F.append(F[-1] * T(q, d, a, alpha))
    B = F[4][:3, 3]
    J11 = sp.Matrix.hstack(*[F[i][:3, 2].cross(B - F[i][:3, 3]) for i in range(3)])
    c1, s1, c2, s2, c3, s3 = sp.symbols("c1 s1 c2 s2 c3 s3")
    trig = {sp.cos(q1): c1, sp.sin(q1): s1, sp.cos(q2): c2, sp.sin(q2): s2}
    trig.update({sp.cos(q3): c3, sp.sin(q3): s3})
    det = sp.expand(sp.expand_trig(J11.det()).subs(trig))
    # Normal form modulo c^2 + s^2 = 1 (a Groebner basis: leading terms s1^2, c2^2, s3^2).
    unit = [s1**2 + c1**2 - 1, c2**2 + s2**2 - 1, s3**2 + c3**2 - 1]
    _, det = sp.reduced(det, unit, s1, c2, s3, c1, s2, c3, order="lex")
    basis = [c2 * s3, s2, c3**2 * s2, c2 * c3 * s3]
    terms = sp.expand(det).as_coefficients_dict()
    assert set(terms) == set(basis)
    fit = study.fit_det_j11(UR10E, rng)["fit"]
    assert np.abs(np.array([float(terms[b]) for b in basis]) - fit).max() < 1e-9


def test_eq16_has_no_cos_q5_sin_q6_term(ur_robot, rng):
    robot = ur_robot
    fit = study.fit_det_j22(robot, rng)
    c5s6, s5 = fit["fit"]
    assert abs(c5s6) < 1e-15  # the paper's Eq. 16 prints 4.55e-17: symbolic noise
    assert abs(s5 + 1.0) < 1e-12  # Eq. 17
    assert fit["max_residual"] < 1e-14


def test_eq11_block_determinant(result):
    assert result.determinants["eq11_max_residual"] < 1e-14


# -- Tables 1 and 2 -----------------------------------------------------------------------


@pytest.mark.parametrize("case", ["q3_sing", "q5_sing"])
def test_q3_and_q5_cases_are_singular_for_every_model(result, case):
    t = result.tables[case]
    for key in ("dec", "ros", "dh"):
        assert t[key]["match_pct"] == 100.0
        # Paper Tables 1, 2: |det J| of order 1e-16; ours is rounding noise as well.
        assert max(abs(t[key]["max"]), abs(t[key]["min"])) < 1e-14
        assert t[key]["std"] < 1e-15
    assert t["pairs"] == {"dec_ros": 100.0, "dec_dh": 100.0, "ros_dh": 100.0}
    assert t["all_pct"] == 100.0
    assert t["boundary_pct"] <= 0.1  # the paper: 0.00 %


def test_other_robots_have_no_paper_polynomial():
    r = study.run_study(models.UR5E, samples=300, seed=3)
    assert "q2_sing_paper" not in r.tables and "q2_sing_refit" in r.tables
    assert set(r.poly["+1"]) == {"refit"}
    assert r.tables["q3_sing"]["all_pct"] == 100.0 and r.tables["q5_sing"]["all_pct"] == 100.0


# -- Table 3 ------------------------------------------------------------------------------


def test_q2_exact_case_against_independent_monte_carlo(result):
    t = result.tables["q2_sing"]
    assert t["dec"]["match_pct"] == 100.0
    # On the exact curve a2 c2 + a3 c23 = 0, so det J = a2 a3 d5 s3 s5 s234
    # (docs/mathematics.md) with
    # q3 ~ U(-pi, pi) and q4, q5 ~ U(-2 pi, 2 pi) independent of q2 + q3.
    rng = np.random.default_rng(99)
    M = 2_000_000
    k = UR10E.a2 * UR10E.a3 * UR10E.d5
    q3, q4, q5 = rng.uniform(-math.pi, math.pi, M), *rng.uniform(-2 * math.pi, 2 * math.pi, (2, M))
    q2 = rng.uniform(-math.pi, math.pi, M)  # s234 is uniform in angle whatever q2 + q3 is
    det = k * np.sin(q3) * np.sin(q5) * np.sin(q2 + q3 + q4)
    expected = 100.0 * np.mean(np.abs(det) < 1e-4)
    for key in ("ros", "dh"):
        assert abs(t[key]["match_pct"] - expected) < _binomial_tol_pct(expected, N)
        assert abs(t[key]["match_pct"] - PAPER_T3_ROS_PCT) < _binomial_tol_pct(2.7, N)
        assert abs(t[key]["std"] - abs(k) / math.sqrt(8.0)) < 0.03 * abs(k) / math.sqrt(8.0)
        assert abs(t[key]["std"] - PAPER_T3_ROS_STD) < 0.03 * PAPER_T3_ROS_STD
        assert abs(t[key]["max"] - PAPER_T3_ROS_MAX) < 0.002 and t[key]["max"] <= abs(k)
        assert abs(t[key]["min"] - PAPER_T3_ROS_MIN) < 0.002 and t[key]["min"] >= -abs(k)
        assert abs(t[key]["mean"]) < 4.0 * PAPER_T3_ROS_STD / math.sqrt(N)
    # ROS and DH Jacobians differ by a rotation: identical singular sets.
    assert t["pairs"]["ros_dh"] == t["ros"]["match_pct"] == t["dh"]["match_pct"]
    assert t["all_pct"] == t["ros"]["match_pct"]
    assert t["boundary_pct"] == 0.0
    # |S| = d5 |s234| < tol: a share 2/pi asin(tol / d5) of the samples.
    for tol, key in ((study.SHOULDER_TOL, "shoulder_pct"), (0.02, "shoulder_band_pct")):
        share = 200.0 / math.pi * math.asin(tol / UR10E.d5)
        assert abs(t[key] - share) < _binomial_tol_pct(share, N)


def test_q2_paper_polynomial_explains_a_low_dec_match(result):
    # Independent: q2 from Tables 5/6 evaluated directly, det J_dec in closed form (Eq. 13, 17).
    rng = np.random.default_rng(7)
    M = 400_000
    q3 = rng.uniform(-math.pi, math.pi, M)
    q5 = rng.uniform(-2 * math.pi, 2 * math.pi, M)
    branch = np.where(rng.random(M) < 0.5, 1, -1)
    q2 = np.where(
        branch > 0, np.polyval(PAPER_COEFFS[1], _wrap(q3)), np.polyval(PAPER_COEFFS[-1], _wrap(q3))
    )
    a2, a3 = UR10E.a2, UR10E.a3
    det = a2 * a3 * np.sin(q3) * np.sin(q5) * (a2 * np.cos(q2) + a3 * np.cos(q2 + q3))
    expected = 100.0 * np.mean(np.abs(det) < 1e-4)
    got = result.tables["q2_sing_paper"]["dec"]["match_pct"]
    assert abs(got - expected) < _binomial_tol_pct(expected, N)
    assert got < 50.0  # far from the paper's 99.84 %: the published coefficients diverge


def test_q2_refit_reproduces_the_papers_dec_statistics(result):
    # The paper's Dec row (99.84 %, std 3.51e-5) is the residual of a degree-33 fit.
    dec = result.tables["q2_sing_refit"]["dec"]
    assert dec["match_pct"] >= 99.8
    assert PAPER_T3_DEC_STD / 3.0 < dec["std"] < 3.0 * PAPER_T3_DEC_STD


# -- Tables 5 and 6 -----------------------------------------------------------------------


def _exact_q2(q3, branch):
    # docs/mathematics.md: tan q2 = (a2 + a3 cos q3) / (a3 sin q3);
    # branch +1 in (0, pi), -1 in (-pi, 0).
    a2, a3 = UR10E.a2, UR10E.a3
    q2 = np.arctan2(a2 + a3 * np.cos(q3), a3 * np.sin(q3))
    return np.where(q2 * branch > 0, q2, q2 + branch * math.pi)


@pytest.mark.parametrize("branch", [1, -1])
def test_paper_polynomial_error(result, branch):
    q3 = np.linspace(-math.pi, math.pi, 2**16 + 1)
    err = np.abs(np.polyval(PAPER_COEFFS[branch], _wrap(q3)) - _exact_q2(q3, branch))
    p = result.poly[f"{branch:+d}"]["paper"]
    assert p["max_err_rad"] == pytest.approx(err.max(), rel=1e-9)
    assert p["max_err_rad"] > 1e5  # useless beyond |q3| ~ 1.1 rad
    lo, hi = p["valid_q3"]
    inside = (q3 >= lo) & (q3 <= hi)
    assert err[inside].max() < 1e-3
    step = q3[1] - q3[0]
    for edge in (lo - step, hi + step):
        i = int(np.argmin(np.abs(q3 - edge)))
        assert err[i] >= 1e-3
    assert 1.0 < -lo < 1.2 and 1.0 < hi < 1.2


@pytest.mark.parametrize("branch", [1, -1])
def test_refit_error(result, branch):
    p = result.poly[f"{branch:+d}"]["refit"]
    assert 1e-4 < p["max_err_rad"] < 5e-3  # worst at q3 = +-pi, where the curve is steepest
    assert abs(p["argmax_q3"]) > 3.1
    assert p["valid_q3"][0] < -3.0 and p["valid_q3"][1] > 3.0


# -- Definitions: samples, boundary -------------------------------------------------------


def test_singular_configs_lie_on_their_sets(rng):
    lo, hi = np.array(UR10E.q_min), np.array(UR10E.q_max)
    Q = study.singular_configs("q3_sing", 500, rng)
    assert set(np.unique(Q[:, 2])) == {-math.pi, 0.0, math.pi}
    Q = study.singular_configs("q5_sing", 500, rng)
    assert set(np.unique(Q[:, 4])) == {-math.pi, 0.0, math.pi}
    Q = study.singular_configs("q2_sing", 500, rng)
    a2, a3 = UR10E.a2, UR10E.a3
    assert np.abs(a2 * np.cos(Q[:, 1]) + a3 * np.cos(Q[:, 1] + Q[:, 2])).max() < 1e-12
    assert (Q[:, 1] > 0).any() and (Q[:, 1] < 0).any()
    assert ((Q >= lo) & (Q <= hi)).all()
    with pytest.raises(ValueError, match="case"):
        study.singular_configs("q4_sing", 10, rng)


def _hill_climb(robot, sign, rng, starts=2000, iters=300):
    """Extreme flange distance to O1 by random search over (q3, q4, q5) (m)."""
    dh = models.DHModel(robot)

    def radius(x):
        q = np.zeros((len(x), 6))
        q[:, 2:5] = x
        return np.linalg.norm(dh.fk(q)[:, :3, 3] - [0.0, 0.0, robot.d1], axis=1)

    x = rng.uniform(-math.pi, math.pi, (starts, 3))
    best = x[np.argmax(sign * radius(x))]
    step = 0.3
    for _ in range(iters):
        cand = best + step * rng.standard_normal((64, 3))
        r = sign * radius(cand)
        if r.max() > sign * radius(best[None])[0]:
            best = cand[np.argmax(r)]
        else:
            step *= 0.8
    return float(radius(best[None])[0]), best


def test_reach_limits_against_search(ur_robot, rng):
    robot = ur_robot
    inner, outer = study.reach_limits(robot)
    r_out, x_out = _hill_climb(robot, +1.0, rng)
    r_in, _ = _hill_climb(robot, -1.0, rng)
    assert abs(outer - r_out) < 1e-7 and abs(inner - r_in) < 1e-7
    Q = random_configs(rng, robot, 2000)
    r = np.linalg.norm(models.DHModel(robot).fk(Q)[:, :3, 3] - [0, 0, robot.d1], axis=1)
    assert inner - 1e-12 <= r.min() and r.max() <= outer + 1e-12
    q = np.zeros(6)
    q[2:5] = x_out
    assert study.boundary_mask(q, robot)  # outstretched: on the boundary
    assert study.boundary_mask(Q, robot).mean() < 0.01


@pytest.mark.parametrize(
    "kwargs", [{"samples": 0}, {"samples": -3}, {"samples": 2.5}, {"samples": True}, {"seed": -1}]
)
def test_run_study_rejects_bad_input(kwargs):
    with pytest.raises(ValueError, match="samples|seed"):
        study.run_study(UR10E, **kwargs)
