"""Analytic IK: round trips through DHModel.fk, completeness against a numerical solver,
branch labels against the singularity margins, singular and unreachable poses, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spherify import models
from spherify.models import ik
from spherify.models.q2_curve import q2_singular
from spherify.models.se3 import rot_z, rotation_error
from tests.conftest import UR_NAMES, random_configs

POSE_TOL = 1e-9


def _wrapped_gap(qs, q):
    """Largest joint difference (rad, modulo 2 pi) between each row of ``qs`` and ``q``."""
    d = (np.asarray(qs) - q + np.pi) % (2 * np.pi) - np.pi
    return np.abs(d).max(axis=-1)


def _pose_error(robot, qs, T):
    """Largest entry of |fk(q) - T| over the rows of ``qs`` (m for the position column)."""
    return np.abs(models.DHModel(robot).fk(qs) - T).max()


def _newton_solutions(robot, T, rng, starts=300, iters=60):
    """Distinct converged solutions of damped Newton on DHModel.fk from random starts."""
    dh = models.DHModel(robot)
    q = rng.uniform(-np.pi, np.pi, (starts, 6))
    for _ in range(iters):
        F = dh.fk(q)
        e = np.concatenate([T[:3, 3] - F[:, :3, 3], rotation_error(T[:3, :3], F[:, :3, :3])], 1)
        J = dh.jacobian(q)
        Jt = np.swapaxes(J, 1, 2)
        dq = np.linalg.solve(Jt @ J + 1e-4 * np.eye(6), (Jt @ e[..., None]))[..., 0]
        norm = np.linalg.norm(dq, axis=1, keepdims=True)
        q = q + dq * np.minimum(1.0, 0.5 / np.maximum(norm, 1e-300))
    q = q[np.abs(dh.fk(q) - T).max(axis=(1, 2)) < 1e-10]
    distinct = []
    for x in q:
        if not distinct or _wrapped_gap(distinct, x).min() > 1e-6:
            distinct.append(x)
    return np.array(distinct).reshape(-1, 6)


def test_round_trip_every_solution_and_the_generating_one(ur_robot, rng):
    robot = ur_robot
    Q = random_configs(rng, robot, 500)
    T = models.DHModel(robot).fk(Q)
    q, valid = ik.solve_batch(T, robot)
    assert q.shape == (500, 8, 6) and valid.shape == (500, 8)
    assert np.isnan(q[~valid]).all() and not np.isnan(q[valid]).any()
    assert np.all(q[valid] > -np.pi) and np.all(q[valid] <= np.pi)
    fk = models.DHModel(robot).fk(np.where(valid[..., None], q, 0.0).reshape(-1, 6))
    err = np.abs(fk.reshape(500, 8, 4, 4) - T[:, None]).max(axis=(2, 3))
    assert err[valid].max() < POSE_TOL
    gaps = np.where(valid, _wrapped_gap(q, Q[:, None, :]), np.inf).min(axis=1)
    assert gaps.max() < 1e-7
    # The single-pose API returns the same solutions.
    for i in range(0, 500, 50):
        sols = ik.solve(T[i], robot)
        assert sols.shape[1] == 6 and 1 <= len(sols) <= 8
        assert _pose_error(robot, sols, T[i]) < POSE_TOL
        assert _wrapped_gap(sols, Q[i]).min() < 1e-7


def test_generic_poses_mostly_have_eight_solutions(ur_robot, rng):
    robot = ur_robot
    T = models.DHModel(robot).fk(random_configs(rng, robot, 500))
    counts = ik.solve_batch(T, robot)[1].sum(axis=1)
    # Wrist branches come in pairs away from the wrist singularity.
    assert set(np.unique(counts)) <= {2, 4, 6, 8}
    assert (counts == 8).mean() > 0.5


def test_eight_distinct_solutions_of_a_ur10e_pose():
    q0 = np.array([0.3, -1.2, 1.5, -0.8, 1.1, 0.4])
    T = models.DHModel(models.UR10E).fk(q0)
    sols = ik.solve(T, models.UR10E)
    assert sols.shape == (8, 6)
    assert _pose_error(models.UR10E, sols, T) < POSE_TOL
    gaps = [_wrapped_gap(np.delete(sols, i, 0), s).min() for i, s in enumerate(sols)]
    assert min(gaps) > 0.1
    assert _wrapped_gap(sols, q0).min() < 1e-12


def test_no_solution_missed_by_a_numerical_solver(ur_robot, rng):
    robot = ur_robot
    for q0 in random_configs(rng, robot, 6):
        T = models.DHModel(robot).fk(q0)
        ours = ik.solve(T, robot)
        newton = _newton_solutions(robot, T, rng)
        assert len(newton) >= 1
        assert len(newton) <= len(ours)
        for x in newton:
            assert _wrapped_gap(ours, x).min() < 1e-6


def test_branch_labels_are_signs_of_the_margins(ur_robot, rng):
    robot = ur_robot
    for q0 in random_configs(rng, robot, 20):
        T = models.DHModel(robot).fk(q0)
        for sol in ik.solve_labelled(T, robot):
            m = models.singularities.margins(sol.q, robot)
            signs = tuple(int(np.sign(m[k])) for k in ("shoulder", "elbow", "wrist"))
            assert sol.branch == signs == (sol.shoulder, sol.elbow, sol.wrist)
            assert np.array_equal(ik.solve_branch(T, robot, *sol.branch), sol.q)
    assert len(ik.BRANCHES) == 8 == len(set(ik.BRANCHES))


def test_unreachable_poses_give_empty_results():
    r = models.UR10E
    far = np.eye(4)
    far[:3, 3] = (3.0, 0.0, 0.5)
    # Frame-5 origin on the base axis: inside the cylinder of radius d4, never reachable.
    axis = np.eye(4)
    axis[:3, 3] = (0.0, 0.0, 0.4) + r.d6 * axis[:3, 2]
    for T in (far, axis):
        assert ik.solve(T, r).shape == (0, 6)
        assert ik.solve_labelled(T, r) == []
        assert ik.solve_branch(T, r, 1, -1, 1) is None
        assert ik.nearest(T, r, np.zeros(6)) is None
        q, valid = ik.solve_batch(T[None], r)
        assert not valid.any() and np.isnan(q).all()


def _shoulder_sign(q, robot):
    return int(np.sign(models.singularities.margins(q, robot)["shoulder"]))


def _arm_reach(robot, T, q6):
    """Distance (m) of B from the joint-2 axis if q6 (array) were chosen, for flange pose T.

    From the decoupled model's constant offset: flange = B + R5 (0, -d5, d6), R5 = R6 Rz(-q6).
    """
    offset = np.array([0.0, -robot.d5, robot.d6])
    B = T[:3, 3] - (T[:3, :3] @ rot_z(-np.asarray(q6)) @ offset)
    rel = B - (0.0, 0.0, robot.d1)
    return np.sqrt(np.einsum("...i,...i", rel, rel) - robot.d4**2)


@pytest.mark.parametrize("q5", [0.0, np.pi, -np.pi, 1e-13])
def test_wrist_singular_pose(ur_robot, rng, q5):
    robot = ur_robot
    lo, hi = abs(robot.a2) - abs(robot.a3), abs(robot.a2) + abs(robot.a3)
    grid = np.linspace(-np.pi, np.pi, 20001)
    for q0 in random_configs(rng, robot, 20):
        q0[4] = q5
        T = models.DHModel(robot).fk(q0)
        labelled = ik.solve_labelled(T, robot)
        assert _pose_error(robot, np.array([s.q for s in labelled]), T) < POSE_TOL
        # The pose is wrist-singular for the generating shoulder branch only: there both
        # wrist branches coincide and q5 is 0 or pi.
        same = [s.q for s in labelled if s.shoulder == _shoulder_sign(q0, robot)]
        assert 1 <= len(same) <= 2 and len(labelled) <= 6
        # q6 is q6_free = 0 if that keeps B in reach, else the closest value that does.
        reach = _arm_reach(robot, T, grid)
        ok = (reach >= lo - 1e-12) & (reach <= hi + 1e-12)
        q6_expected = (
            0.0 if lo <= _arm_reach(robot, T, 0.0) <= hi else grid[ok][np.argmin(abs(grid[ok]))]
        )
        for q in same:
            assert abs(q[4]) == (0.0 if abs(q5) < 1.0 else np.pi)
            assert q[5] == pytest.approx(q6_expected, abs=4 * np.pi / 20000)
        # With q6_free set to the generating q6, the generating configuration comes back.
        sols = ik.solve(T, robot, q6_free=q0[5])
        assert _pose_error(robot, sols, T) < POSE_TOL
        assert _wrapped_gap(sols, q0).min() < 1e-9


def test_near_wrist_singular_pose_keeps_q6(ur_robot, rng):
    robot = ur_robot
    for q0 in random_configs(rng, robot, 20):
        q0[4] = 1e-6
        T = models.DHModel(robot).fk(q0)
        sols = ik.solve(T, robot)
        assert _pose_error(robot, sols, T) < POSE_TOL
        assert _wrapped_gap(sols, q0).min() < 1e-6


@pytest.mark.parametrize("eps", [1e-10, 1e-9, 1e-8, 1e-7])
def test_near_elbow_and_wrist_singular_pose_is_solved(ur_robot, rng, eps):
    robot = ur_robot
    # q6 is then ill-conditioned and B must stay exactly within reach.
    for q0 in random_configs(rng, robot, 30):
        q0[2], q0[4] = eps, -0.7 * eps
        T = models.DHModel(robot).fk(q0)
        sols = ik.solve(T, robot, q6_free=1.0)
        assert len(sols) >= 1 and _pose_error(robot, sols, T) < POSE_TOL


@pytest.mark.parametrize("q3", [0.0, np.pi, -np.pi])
def test_elbow_stretched_or_folded_pose(ur_robot, rng, q3):
    robot = ur_robot
    for q0 in random_configs(rng, robot, 20):
        q0[2] = q3
        T = models.DHModel(robot).fk(q0)
        sols = ik.solve(T, robot)
        assert len(sols) <= 7 and _pose_error(robot, sols, T) < POSE_TOL
        # For the generating shoulder and wrist branches both elbow branches give one
        # configuration, the generating one.
        branch = (_shoulder_sign(q0, robot), int(np.sign(np.sin(q0[4]))))
        up = ik.solve_branch(T, robot, branch[0], 1, branch[1])
        down = ik.solve_branch(T, robot, branch[0], -1, branch[1])
        assert _wrapped_gap(up, q0) < 1e-9 and _wrapped_gap(down, q0) < 1e-9
        assert up[2] == (0.0 if q3 == 0.0 else np.pi)


def test_shoulder_singular_pose(ur_robot, rng):
    robot = ur_robot
    for branch in (1, -1):
        for q0 in random_configs(rng, robot, 10):
            q0[1] = q2_singular(q0[2], branch, "exact", robot)  # a2 c2 + a3 c23 = 0
            q0[3] = -q0[1] - q0[2]  # s234 = 0, so S = 0
            assert abs(models.singularities.margins(q0, robot)["shoulder"]) < 1e-14
            T = models.DHModel(robot).fk(q0)
            sols = ik.solve(T, robot)
            assert 1 <= len(sols) <= 4  # the shoulder branches coincide
            assert _pose_error(robot, sols, T) < POSE_TOL
            assert _wrapped_gap(sols, q0).min() < 1e-7


def test_nearest_returns_the_reference_branch_within_limits(rng):
    r = models.UR10E
    for q0 in random_configs(rng, r, 50):
        T = models.DHModel(r).fk(q0)
        q = ik.nearest(T, r, q0 + 1e-3)
        assert q is not None and np.abs(q - q0).max() < 1e-7  # not only modulo 2 pi
    narrow = r.with_limits(q_min=-1.0, q_max=1.0)
    q0 = np.array([0.2, -0.9, 0.8, -0.3, 0.6, 0.1])
    T = models.DHModel(narrow).fk(q0)
    assert np.abs(ik.nearest(T, narrow, q0 + 0.01) - q0).max() < 1e-9
    q = ik.nearest(T, narrow, np.full(6, 5.0))  # a reference outside the limits
    assert np.all(np.abs(q) <= 1.0) and _pose_error(narrow, q, T) < POSE_TOL
    # At the wrist singularity q6 follows the reference, here 2 pi away.
    q0[4] = 0.0
    q_ref = q0 - (0, 0, 0, 0, 0, 2 * np.pi)
    q = ik.nearest(models.DHModel(r).fk(q0), r, q_ref)
    assert np.abs(q - q_ref).max() < 1e-9


def _bad_rotation():
    T = np.eye(4)
    T[:3, :3] *= 1.01
    return T


def _reflection():
    T = np.eye(4)
    T[2, 2] = -1.0
    return T


def _nan_pose():
    T = np.eye(4)
    T[0, 3] = np.nan
    return T


def _bad_last_row():
    T = np.eye(4)
    T[3, 0] = 0.5
    return T


@pytest.mark.parametrize(
    ("pose", "message"),
    [
        (np.eye(3), "shape"),
        (_nan_pose(), "finite"),
        (_bad_rotation(), "proper rotation"),
        (_reflection(), "proper rotation"),
        (_bad_last_row(), "last row"),
    ],
)
def test_bad_pose_raises(pose, message):
    with pytest.raises(ValueError, match=message):
        ik.solve(pose)
    with pytest.raises(ValueError, match=message):
        ik.solve_branch(pose)
    batch = np.stack([np.eye(4), pose]) if pose.shape == (4, 4) else pose[None]
    with pytest.raises(ValueError, match=message):
        ik.solve_batch(batch)
    if pose.shape == (4, 4):
        with pytest.raises(ValueError, match=r"poses\[1\]"):
            ik.solve_batch(batch)


def test_bad_arguments_raise():
    T = models.DHModel(models.UR10E).fk(np.full(6, 0.5))
    with pytest.raises(ValueError, match=r"\+1 or -1"):
        ik.solve_branch(T, models.UR10E, 0, 1, 1)
    with pytest.raises(ValueError, match="RobotParams"):
        ik.solve(T, "ur10e")
    with pytest.raises(ValueError, match="tol"):
        ik.solve(T, models.UR10E, tol=-1.0)
    with pytest.raises(ValueError, match="q6_free"):
        ik.solve(T, models.UR10E, q6_free=np.nan)
    with pytest.raises(ValueError, match="q_ref"):
        ik.nearest(T, models.UR10E, np.zeros(5))
    with pytest.raises(ValueError, match="q_ref"):
        ik.nearest(T, models.UR10E, np.zeros((2, 6)))


_joint = st.floats(-2 * np.pi, 2 * np.pi, allow_nan=False)
_tiny = st.floats(-1e-3, 1e-3, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(
    name=st.sampled_from(UR_NAMES),
    q0=st.tuples(_joint, _joint, st.floats(-np.pi, np.pi), _joint, _joint, _joint),
)
def test_property_round_trip(name, q0):
    robot = models.ROBOTS[name]
    q0 = np.array(q0)
    T = models.DHModel(robot).fk(q0)
    sols = ik.solve(T, robot, q6_free=q0[5])
    assert 1 <= len(sols) <= 8
    assert _pose_error(robot, sols, T) < POSE_TOL
    m = models.singularities.margins(q0, robot)
    if min(abs(m["elbow"]), abs(m["wrist"]), abs(m["shoulder"])) > 1e-3:
        assert _wrapped_gap(sols, q0).min() < 1e-7


@settings(max_examples=300, deadline=None)
@given(
    name=st.sampled_from(UR_NAMES),
    q0=st.tuples(_joint, _joint, st.floats(-np.pi, np.pi), _joint, _joint, _joint),
    near=st.tuples(st.booleans(), st.booleans(), st.booleans()),
    offsets=st.tuples(_tiny, _tiny, _tiny),
    q6_free=st.floats(-np.pi, np.pi),
)
def test_property_round_trip_near_singular_sets(name, q0, near, offsets, q6_free):
    """Reachable poses near any combination of the elbow, wrist and shoulder sets."""
    robot = models.ROBOTS[name]
    q0 = np.array(q0)
    if near[0]:
        q0[2] = np.round(q0[2] / np.pi) * np.pi + offsets[0]
    if near[1]:
        q0[4] = np.round(q0[4] / np.pi) * np.pi + offsets[1]
    if near[2]:
        q0[1] = q2_singular(q0[2], 1, "exact", robot)
        q0[3] = -q0[1] - q0[2] + offsets[2]
    T = models.DHModel(robot).fk(q0)
    sols = ik.solve(T, robot, q6_free=q6_free)
    assert len(sols) >= 1
    assert _pose_error(robot, sols, T) < POSE_TOL


def test_nearest_serves_every_robot_through_its_family(robot, rng):
    """models.ik.nearest: the UR's analytic solution, the Panda's numerical one; both give
    back the pose, inside the joint limits, near the reference."""
    dh = models.DHModel(robot)
    lo, hi = np.array(robot.q_min), np.array(robot.q_max)
    for q0 in random_configs(rng, robot, 5):
        q0 = np.clip(q0, lo + 0.2, hi - 0.2)
        T = dh.fk(q0)
        q = ik.nearest(T, robot, q0 + 1e-3)
        assert q is not None and q.shape == (robot.dof,)
        assert _pose_error(robot, q, T) < POSE_TOL
        assert np.all(q >= lo) and np.all(q <= hi)
        assert np.array_equal(q, robot.family.ik_nearest(T, robot, q0 + 1e-3))
        if robot.family.name == "ur":
            assert np.array_equal(q, ik.analytic_nearest(T, robot, q0 + 1e-3))
        else:
            assert np.array_equal(q, models.numerical_ik.solve_nearest(T, robot, q0 + 1e-3))
            assert np.linalg.norm(q - q0) < 0.01


def test_analytic_solvers_refuse_another_family():
    T = models.DHModel(models.PANDA).fk(np.zeros(7))
    for call in (
        lambda: ik.solve(T, models.PANDA),
        lambda: ik.solve_batch(T[None], models.PANDA),
        lambda: ik.solve_labelled(T, models.PANDA),
        lambda: ik.solve_branch(T, models.PANDA),
        lambda: ik.analytic_nearest(T, models.PANDA, np.zeros(7)),
    ):
        with pytest.raises(ValueError, match="UR family"):
            call()
    with pytest.raises(ValueError, match="RobotParams"):
        ik.nearest(T, "panda", np.zeros(7))
