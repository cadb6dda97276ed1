"""Singularity margins of every arm against the Jacobian determinant, finite differences,
the paper and the Panda's closed forms; the UR-only helpers refuse another family."""

import math

import numpy as np
import pytest

from spherify import models
from spherify.models import panda_singularities as ps
from spherify.models import singularities as S
from spherify.models.q2_curve import PAPER_COEFFS, q2_singular, q2_singular_derivative
from spherify.models.robots import PANDA
from tests.conftest import random_configs


def test_margin_product_is_the_jacobian_determinant(ur_robot, rng):
    robot = ur_robot
    Q = random_configs(rng, robot, 1000)
    m = S.margins(Q, robot)
    det = np.linalg.det(models.DHModel(robot).jacobian(Q))
    assert np.abs(robot.a2 * robot.a3 * m["elbow"] * m["wrist"] * m["shoulder"] - det).max() < 1e-12
    det11 = np.linalg.det(models.DecoupledModel(robot).j11(Q))
    assert np.abs(-robot.a2 * robot.a3 * m["elbow"] * m["shoulder_decoupled"] - det11).max() < 1e-12


def test_shoulder_decoupled_is_radial_distance_of_b(ur_robot, rng):
    robot = ur_robot
    # a2 c2 + a3 c23 is the coordinate of B along the arm plane's radial direction.
    Q = random_configs(rng, robot, 300)
    B = models.DecoupledModel(robot).wrist_point(Q)
    radial = B[:, 0] * np.cos(Q[:, 0]) + B[:, 1] * np.sin(Q[:, 0])
    assert np.abs(S.margins(Q, robot)["shoulder_decoupled"] - radial).max() < 1e-14


@pytest.mark.parametrize("method", ["exact", "refit"])
def test_gradients_match_finite_differences(ur_robot, rng, method):
    robot = ur_robot
    Q = random_configs(rng, robot, 300)
    v, g = S.margins_with_gradients(Q, robot, method)
    far = np.abs(np.abs(v[:, 4]) - math.pi / 2) > 1e-3  # away from the wrap of q2_model
    h = 1e-6
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        fd = (
            S.margins_with_gradients(Q + e, robot, method)[0]
            - S.margins_with_gradients(Q - e, robot, method)[0]
        ) / (2 * h)
        assert np.abs(fd[:, :4] - g[:, :4, j]).max() < 1e-8
        assert np.abs(fd[far, 4] - g[far, 4, j]).max() < 1e-6


def test_scalar_path_equals_batch(ur_robot, rng):
    robot = ur_robot
    Q = random_configs(rng, robot, 100)
    v, g = S.margins_with_gradients(Q, robot)
    for q, vi, gi in zip(Q, v, g):
        vs, gs = S.margins_with_gradients(q, robot)
        assert np.abs(vs - vi).max() < 1e-12 and np.abs(gs - gi).max() < 1e-12
    assert set(S.margins(Q[0], robot)) == set(S.MARGIN_NAMES)
    assert set(S.margin_gradients(Q, robot)) == set(S.MARGIN_NAMES)


def test_exact_q2_curve_is_on_the_decoupled_shoulder_set(ur_robot):
    robot = ur_robot
    q3 = np.linspace(-math.pi, math.pi, 4001)
    for branch in (1, -1):
        q2 = q2_singular(q3, branch, "exact", robot)
        assert np.all(np.sign(q2) == branch)
        assert np.abs(robot.a2 * np.cos(q2) + robot.a3 * np.cos(q2 + q3)).max() < 1e-15
        # tan q2 = (a2 + a3 c3) / (a3 s3), the closed form of docs/mathematics.md, cross-multiplied
        lhs = np.sin(q2) * robot.a3 * np.sin(q3)
        assert np.abs(lhs - np.cos(q2) * (robot.a2 + robot.a3 * np.cos(q3))).max() < 1e-15
        h = 1e-6
        fd = q2_singular(q3 + h, branch, "exact", robot) - q2_singular(
            q3 - h, branch, "exact", robot
        )
        assert np.allclose(
            fd / (2 * h), q2_singular_derivative(q3, branch, "exact", robot), atol=1e-7
        )


def test_paper_polynomial_is_verbatim_and_good_near_zero_only():
    assert len(PAPER_COEFFS[1]) == len(PAPER_COEFFS[-1]) == 34
    assert PAPER_COEFFS[1][-1] == pytest.approx(math.pi / 2) and PAPER_COEFFS[-1][0] == -1.393e-10
    q3 = np.linspace(-0.9, 0.9, 901)
    for branch in (1, -1):
        err = np.abs(q2_singular(q3, branch, "paper") - q2_singular(q3, branch, "exact"))
        assert err.max() < 1e-3
    # ... and far off near the elbow limits (4-significant-figure coefficients of q3^33).
    assert abs(q2_singular(3.0, 1, "paper") - q2_singular(3.0, 1, "exact")) > 1.0


def test_refit_is_regenerated_by_the_script_and_accurate(ur_robot):
    robot = ur_robot
    import importlib.util
    import pathlib

    script = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "fit_q2.py"
    spec = importlib.util.spec_from_file_location("fit_q2", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for branch in (1, -1):
        stored = models.q2_curve.refit_coefficients(robot, branch)
        assert np.allclose(mod.fit(robot, branch), stored, atol=1e-12)
        q3 = np.linspace(-2.8, 2.8, 2001)
        err = np.abs(
            q2_singular(q3, branch, "refit", robot) - q2_singular(q3, branch, "exact", robot)
        )
        assert err.max() < 1e-3


def test_q2_margin_branches():
    q3 = 0.7
    for branch in (1, -1):
        q2 = float(q2_singular(q3, branch))
        q = np.array([0.0, q2 + 0.01, q3, 0.0, 1.0, 0.0])
        assert S.q2_margin(q, branch=branch) == pytest.approx(0.01, abs=1e-12)
        assert S.margins(q)["q2_model"] == pytest.approx(0.01, abs=1e-12)


def test_bad_method_and_branch():
    with pytest.raises(ValueError, match="method"):
        S.margins(np.zeros(6), method="poly")
    with pytest.raises(ValueError, match="branch"):
        q2_singular(0.1, branch=0)
    with pytest.raises(ValueError, match="ur10e"):
        q2_singular(0.1, method="paper", robot=models.UR5E)
    with pytest.raises(ValueError, match="q"):
        S.margins(np.zeros(4))
    with pytest.raises(ValueError, match="elbow_tol"):
        S.classify(np.zeros(6), elbow_tol=-1)


def test_classify():
    r = models.UR10E
    q = np.array([0.0, -1.0, 1.5, 0.3, 1.2, 0.0])
    assert not any(S.classify(q, r)[k] for k in ("elbow", "wrist", "shoulder", "model_only"))
    assert S.classify(q * [1, 1, 0, 1, 1, 1], r)["elbow"]
    assert S.classify(q * [1, 1, 1, 1, 0, 1], r)["wrist"]
    # B on the base axis with the wrist offset pointing away: model-only singular.
    q3 = 1.5
    q_model = np.array([0.0, float(q2_singular(q3, 1)), q3, 0.0, 1.2, 0.0])
    m = S.margins(q_model, r)
    assert abs(m["shoulder_decoupled"]) < 1e-12 and abs(m["shoulder"]) > 0.02
    c = S.classify(q_model, r)
    assert c["model_only"] and not c["singular"]
    # Choose q4 so that d5 s234 = 0 as well: now structurally singular (shoulder).
    q_struct = q_model.copy()
    q_struct[3] = -q_model[1] - q3
    assert S.classify(q_struct, r)["shoulder"] and not S.classify(q_struct, r)["model_only"]
    batch = S.classify(np.stack([q, q_model, q_struct]), r)
    assert batch["singular"].tolist() == [False, False, True]
    assert S.in_band(np.stack([q, q_struct]), r).tolist() == [False, True]


def test_margins_serve_every_robot(robot, rng):
    """One entry point: a UR's closed forms, another family's through robot.family."""
    Q = random_configs(rng, robot, 50)
    m, g = S.margins(Q, robot), S.margin_gradients(Q, robot)
    assert set(m) == set(g) == set(S.MARGIN_NAMES if robot is not PANDA else ps.MARGIN_NAMES)
    assert set(m) >= {"elbow", "wrist", "shoulder"}
    for name in m:
        assert m[name].shape == (50,) and g[name].shape == (50, robot.dof)
    family = robot.family.margins(Q, robot)
    assert all(np.array_equal(m[name], family[name]) for name in m)
    if robot is PANDA:  # the Panda's closed forms (checked against sympy and J11 elsewhere)
        for name in m:
            assert np.array_equal(m[name], ps.margins(Q, PANDA)[name])
            assert np.array_equal(g[name], ps.margin_gradients(Q, PANDA)[name])
    h = 1e-6
    for j in range(robot.dof):
        e = np.zeros(robot.dof)
        e[j] = h
        mp, mm = S.margins(Q + e, robot), S.margins(Q - e, robot)
        for name in ("elbow", "wrist", "shoulder"):
            fd = (mp[name] - mm[name]) / (2 * h)
            assert np.abs(fd - g[name][:, j]).max() < 1e-8


def test_ur_only_helpers_refuse_another_family():
    q = np.zeros(7)
    for call in (
        lambda: S.classify(q, PANDA),
        lambda: S.in_band(q, PANDA),
        lambda: S.q2_margin(q, PANDA),
        lambda: S.margins_with_gradients(q, PANDA),
    ):
        with pytest.raises(ValueError, match="UR family only"):
            call()
    with pytest.raises(ValueError, match="only 'exact'"):
        S.margins(q, PANDA, method="refit")
    with pytest.raises(ValueError, match="RobotParams"):
        S.margins(np.zeros(6), "ur10e")
