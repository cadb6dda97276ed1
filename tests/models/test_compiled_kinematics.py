"""The compiled DHModel and UR analytic IK against their numpy reference implementation, on
every arm: large random corpora inside the joint limits, the joint limits themselves, the
singular configurations of each family, the IK's special cases (wrist, elbow and shoulder
singular poses, q6 free, near-singular and unreachable poses) and bad input."""

import numpy as np
import pytest

from spherify import models
from spherify.models import compiled_kinematics as ck
from spherify.models import dh, ik
from spherify.models.panda_singularities import elbow_angles
from spherify.models.q2_curve import q2_singular
from tests.conftest import random_configs

pytestmark = pytest.mark.skipif(
    not ck.AVAILABLE, reason="numba (the [fast] extra) missing or SPHERIFY_NO_JIT set"
)

#: Largest |compiled - reference| (m, rad, dimensionless entries) of well-conditioned results.
TOL = 1e-12

#: At most this, a sine or the shoulder distance of a solution is rounding: the IK snapped it
#: onto its singular set (it does within ``tol``), where the solution is well conditioned.
SNAPPED = 1e-13


@pytest.fixture
def reference(monkeypatch):
    """``reference(fn, *args)``: ``fn(*args)`` with the compiled paths off (numpy reference)."""

    def call(fn, *args, **kwargs):
        with monkeypatch.context() as m:
            m.setattr(dh, "_COMPILED", False)
            m.setattr(ik, "_COMPILED", False)
            return fn(*args, **kwargs)

    return call


def _corpus(robot, rng, n=4000):
    """Random configurations, joint limits (every joint at each limit, all at q_min, all at
    q_max, zeros) and the family's singular configurations (n + ~2000, dof)."""
    lo, hi = np.array(robot.q_min), np.array(robot.q_max)
    dof = robot.dof
    limits = [lo, hi, np.zeros(dof), np.where(np.arange(dof) % 2, lo, hi)]
    for i in range(dof):
        for bound in (lo, hi):
            q = random_configs(rng, robot, 1)[0]
            q[i] = bound[i]
            limits.append(q)
    singular = random_configs(rng, robot, 2000)
    if robot.family.name == "ur":
        singular[:500, 2] = rng.choice([0.0, np.pi, -np.pi], 500)  # elbow
        singular[500:1000, 4] = rng.choice([0.0, np.pi, -np.pi], 500)  # wrist
        singular[1000:1500] = _shoulder_singular(robot, singular[1000:1500], rng)
        singular[1500:, 2] = 0.0  # elbow and wrist
        singular[1500:, 4] = 0.0
    else:
        stretched, folded = elbow_angles(robot)
        singular[:700, 3] = rng.choice([stretched, folded], 700)  # elbow (q4)
        singular[700:1400, 5] = 0.0  # wrist (q6)
        singular[1400:, 3], singular[1400:, 5] = stretched, 0.0
    return np.concatenate([random_configs(rng, robot, n), np.array(limits), singular])


def _shoulder_singular(robot, Q, rng):
    """``Q`` moved onto the UR shoulder set S = 0: a2 c2 + a3 c23 = 0 and s234 = 0."""
    Q = Q.copy()
    for q in Q:
        q[1] = q2_singular(q[2], int(rng.choice([1, -1])), "exact", robot)
        q[3] = -q[1] - q[2]
    return Q


def _ik_tolerance(q, robot):
    """Allowed |compiled - reference| (rad) of IK solutions ``q`` (..., 6): :data:`TOL`, or
    rounding (1e-14) over the conditioning m where a solution is near, but not snapped onto,
    singular sets: m the product of |sin q3|, |sin q5| and |S| / rho (each at most 1; S the
    shoulder distance, rho = hypot(S, d4) the frame-5 origin's distance from the base axis).
    Where m < 1e-8 (near two sets at once) the solution is not a well-posed function of the
    pose and only its pose is compared (inf)."""
    r = robot
    q2, q3, q4, q5 = (q[..., i] for i in (1, 2, 3, 4))
    S = r.a2 * np.cos(q2) + r.a3 * np.cos(q2 + q3) + r.d5 * np.sin(q2 + q3 + q4)
    conditioning = [np.abs(np.sin(q3)), np.abs(np.sin(q5)), np.abs(S) / np.hypot(S, r.d4)]
    m = np.prod([np.where(c > SNAPPED, np.minimum(c, 1.0), 1.0) for c in conditioning], axis=0)
    return np.where(m < 1e-8, np.inf, np.maximum(TOL, 1e-14 / m))


def _assert_same_solutions(q, q_ref, robot, T, pose_tol=1e-9):
    """Same NaN pattern, every solution within :func:`_ik_tolerance` of the reference (of
    either, the larger), and every solution of both reproducing its pose ``T`` (..., 4, 4)
    (broadcast over the solutions) to ``pose_tol`` (the IK's ``tol`` solves a pose within it
    of a singular set on the set, reproducing the pose to about ``tol``)."""
    assert q.shape == q_ref.shape and q.dtype == q_ref.dtype == np.float64
    assert np.array_equal(np.isnan(q), np.isnan(q_ref))
    ok = ~np.isnan(q_ref[..., 0])
    gap = np.abs(ik._wrap(q[ok] - q_ref[ok])).max(axis=-1)
    allowed = np.maximum(_ik_tolerance(q[ok], robot), _ik_tolerance(q_ref[ok], robot))
    assert np.all(gap <= allowed)
    poses = np.broadcast_to(T, q.shape[:-1] + (4, 4))[ok]
    model = models.DHModel(robot)
    for sols in (q[ok], q_ref[ok]):
        assert sols.size == 0 or np.abs(model.fk(sols) - poses).max() < pose_tol


def test_the_public_paths_are_compiled():
    assert dh._COMPILED and ik._COMPILED
    for kernel in (ck.dh_frames, ck.dh_poses, ck.dh_poses_jacobians, ck.ur_ik_distinct):
        assert callable(kernel.py_func)  # a numba dispatcher, not the plain function


# -- DHModel --------------------------------------------------------------------------------
def test_dh_model_matches_reference(robot, rng, reference):
    model = models.DHModel(robot)
    Q = _corpus(robot, rng)
    for name in ("fk", "jacobian", "frames"):
        fn = getattr(model, name)
        assert np.abs(fn(Q) - reference(fn, Q)).max() <= TOL
        for q in Q[::50]:  # the single-configuration path
            out, ref = fn(q), reference(fn, q)
            assert out.shape == ref.shape and np.abs(out - ref).max() <= TOL
    tcp = np.eye(4)
    tcp[:3, :3] = models.se3.rot_x(0.3) @ models.se3.rot_z(-1.1)
    tcp[:3, 3] = (0.01, -0.02, 0.15)
    for q in (Q, Q[7]):
        (T, J), (T_ref, J_ref) = (
            model.fk_and_jacobian(q, tcp),
            reference(model.fk_and_jacobian, q, tcp),
        )
        assert np.abs(T - T_ref).max() <= TOL and np.abs(J - J_ref).max() <= TOL


def test_dh_model_bad_input_raises_like_reference(robot, reference):
    model = models.DHModel(robot)
    for bad in (np.zeros(robot.dof + 1), np.full(robot.dof, np.nan), np.zeros((2, 3, 4))):
        with pytest.raises(ValueError) as compiled:
            model.fk(bad)
        with pytest.raises(ValueError) as ref:
            reference(model.fk, bad)
        assert str(compiled.value) == str(ref.value) and "q must" in str(ref.value)
    with pytest.raises(ValueError, match=r"tcp must have shape \(4, 4\)"):
        model.fk_and_jacobian(np.zeros(robot.dof), np.eye(3))


def test_dh_float_kinematics_keeps_the_reference_numbers(robot, rng, reference):
    tcp = np.eye(4)
    tcp[:3, 3] = (0.0, 0.0, 0.12)
    float_kin = dh.DHFloatKinematics(robot, tcp)
    model = models.DHModel(robot)
    for q in random_configs(rng, robot, 20):
        p, R, J = float_kin.pose_jacobian(q)
        T_ref, J_ref = reference(model.fk_and_jacobian, q, tcp)
        assert p == tuple(T_ref[:3, 3].tolist()) and R == tuple(T_ref[:3, :3].ravel().tolist())
        assert J == J_ref.ravel().tolist()


# -- UR analytic IK -------------------------------------------------------------------------
def test_ik_batch_matches_reference(ur_robot, rng, reference):
    T = models.DHModel(ur_robot).fk(_corpus(ur_robot, rng))
    q, valid = ik.solve_batch(T, ur_robot)
    q_ref, valid_ref = reference(ik.solve_batch, T, ur_robot)
    assert np.array_equal(valid, valid_ref) and valid.dtype == valid_ref.dtype
    _assert_same_solutions(q, q_ref, ur_robot, T[:, None])


def test_single_pose_functions_match_reference(ur_robot, rng, reference):
    Q = _corpus(ur_robot, rng, n=300)[::5]
    for q0, T in zip(Q, models.DHModel(ur_robot).fk(Q)):
        sols = ik.solve(T, ur_robot)
        _assert_same_solutions(sols, reference(ik.solve, T, ur_robot), ur_robot, T)
        labels = [s.branch for s in ik.solve_labelled(T, ur_robot)]
        assert labels == [s.branch for s in reference(ik.solve_labelled, T, ur_robot)]
        for branch in ik.BRANCHES:
            one, one_ref = (
                ik.solve_branch(T, ur_robot, *branch),
                reference(ik.solve_branch, T, ur_robot, *branch),
            )
            assert (one is None) == (one_ref is None)
            if one is not None:
                _assert_same_solutions(one[None], one_ref[None], ur_robot, T)
        near = ik.analytic_nearest(T, ur_robot, q0 + 0.01)
        near_ref = reference(ik.analytic_nearest, T, ur_robot, q0 + 0.01)
        assert (near is None) == (near_ref is None)
        if near is not None:
            _assert_same_solutions(near[None], near_ref[None], ur_robot, T)


@pytest.mark.parametrize("q6_free", [0.0, 1.0, -2.5, 7.0])
def test_wrist_singular_poses_with_q6_free(ur_robot, rng, reference, q6_free):
    Q = random_configs(rng, ur_robot, 200)
    Q[:, 4] = rng.choice([0.0, np.pi], 200)
    Q[100:, 2] = 0.0  # and the elbow stretched
    T = models.DHModel(ur_robot).fk(Q)
    q, valid = ik.solve_batch(T, ur_robot, q6_free=q6_free)
    q_ref, valid_ref = reference(ik.solve_batch, T, ur_robot, q6_free=q6_free)
    assert np.array_equal(valid, valid_ref)
    _assert_same_solutions(q, q_ref, ur_robot, T[:, None])
    for pose in T[::20]:
        sols = ik.solve(pose, ur_robot, q6_free=q6_free)
        ref = reference(ik.solve, pose, ur_robot, q6_free=q6_free)
        _assert_same_solutions(sols, ref, ur_robot, pose)


@pytest.mark.parametrize("eps", [3e-10, 1e-9, 1e-8, 1e-6, 1e-4])
def test_near_singular_poses(ur_robot, rng, reference, eps):
    # eps is never within a factor 2 of tol: a pose exactly at a decision boundary
    # (|sin q5| = tol) lands on either side of it by rounding, in any two implementations.
    Q = random_configs(rng, ur_robot, 300)
    Q[:100, 4] = eps
    Q[100:200, 2] = -eps
    Q[200:, 2], Q[200:, 4] = eps, -0.7 * eps
    T = models.DHModel(ur_robot).fk(Q)
    for tol in (ik.DEFAULT_TOL, 1e-7):
        q, valid = ik.solve_batch(T, ur_robot, q6_free=1.0, tol=tol)
        q_ref, valid_ref = reference(ik.solve_batch, T, ur_robot, q6_free=1.0, tol=tol)
        assert np.array_equal(valid, valid_ref)
        _assert_same_solutions(q, q_ref, ur_robot, T[:, None], pose_tol=max(1e-9, 10 * tol))


def test_unreachable_poses(ur_robot, rng, reference):
    T = models.DHModel(ur_robot).fk(random_configs(rng, ur_robot, 100))
    far = T.copy()
    far[:, :3, 3] *= 3.0 * ur_robot.reach / np.linalg.norm(T[:, :3, 3], axis=1, keepdims=True)
    axis = T.copy()  # frame-5 origin on the base axis: inside the cylinder of radius d4
    axis[:, :2, 3] = ur_robot.d6 * T[:, :2, 2]
    for poses in (far, axis):
        q, valid = ik.solve_batch(poses, ur_robot)
        assert not valid.any() and np.isnan(q).all()
        assert np.array_equal(valid, reference(ik.solve_batch, poses, ur_robot)[1])
        for pose in poses[::10]:
            assert ik.solve(pose, ur_robot).shape == (0, 6)
            assert reference(ik.solve, pose, ur_robot).shape == (0, 6)
            assert ik.solve_labelled(pose, ur_robot) == []


def _bad_poses():
    nan, rotation, reflection, last_row = np.eye(4), np.eye(4), np.eye(4), np.eye(4)
    nan[0, 3] = np.nan
    rotation[0, 1] = 1e-3
    reflection[2, 2] = -1.0
    last_row[3, 0] = 0.5
    return [np.eye(3), np.zeros((4, 5)), nan, rotation, reflection, last_row]


@pytest.mark.parametrize("index", range(6))
def test_bad_poses_raise_like_reference(reference, index):
    pose = _bad_poses()[index]
    batch = np.stack([np.eye(4)] * 3 + [pose]) if pose.shape == (4, 4) else pose[None]
    single = (ik.solve, ik.solve_labelled, ik.solve_branch)
    for fn, arg in [*((fn, pose) for fn in single), (ik.solve_batch, batch)]:
        with pytest.raises(ValueError) as compiled:
            fn(arg)
        with pytest.raises(ValueError) as ref:
            reference(fn, arg)
        assert str(compiled.value) == str(ref.value)
    if pose.shape == (4, 4):
        with pytest.raises(ValueError, match=r"poses\[3\]"):
            ik.solve_batch(batch)


def test_panda_keeps_its_answer(reference, rng):
    T = models.DHModel(models.PANDA).fk(random_configs(rng, models.PANDA, 1)[0])
    for fn in (ik.solve, ik.solve_batch):
        arg = T if fn is ik.solve else T[None]
        with pytest.raises(ValueError, match="analytic IK is the UR family's") as compiled:
            fn(arg, models.PANDA)
        with pytest.raises(ValueError) as ref:
            reference(fn, arg, models.PANDA)
        assert str(compiled.value) == str(ref.value)


def test_kernels_as_python_match_the_compiled_kernels(rng):
    # The same kernel source run as plain Python (numba's py_func) gives the same numbers.
    robot = models.UR10E
    T = models.DHModel(robot).fk(random_configs(rng, robot, 30))
    lengths = ik._lengths(robot)
    q, valid, bad = ck.ur_ik_batch(T, lengths, 0.0, ik.DEFAULT_TOL, 1e-6)
    q_py, valid_py, bad_py = ck.ur_ik_batch.py_func(T, lengths, 0.0, ik.DEFAULT_TOL, 1e-6)
    assert bad == bad_py == -1 and np.array_equal(valid, valid_py)
    _assert_same_solutions(q, q_py, robot, T[:, None])
