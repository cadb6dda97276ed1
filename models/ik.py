"""Analytic inverse kinematics of UR arms through the decoupled model (paper Sec. 3 and 5).

The paper's decoupling splits the problem (Sec. 5: "allows the computation of a full set of
inverse kinematics solutions"): the flange pose fixes the DH frame-5 origin
``p5 = p - d6 z6``; ``p5 . z1 = d4`` gives q1; the flange axes seen from ``z1`` give q5 and
q6; the wrist frame then gives ``q2 + q3 + q4`` and the decoupling point ``B = p5 - d5 z4``
(DH frame-4 origin, :meth:`models.DecoupledModel.wrist_point`); B is a planar 2R problem
(lengths a2, a3) for q2, q3; q4 closes the sum.

Branches. A solution is labelled by three signs, those of the structural margins of
:mod:`models.singularities`, so that a path that crosses no singular set stays in one branch:

* ``shoulder = sign(S)``, ``S = a2 c2 + a3 c23 + d5 s234 = p5 . x1`` (m), ``x1`` the
  horizontal DH frame-1 axis in the arm plane: which side of the base axis the frame-5
  origin is on (UR's "shoulder left/right");
* ``elbow = sign(sin q3)``: when B is on the ``-x1`` side (``a2 c2 + a3 c23 < 0``, as in
  UR's usual poses) ``+1`` is elbow up and ``-1`` elbow down; the other way round otherwise;
* ``wrist = sign(sin q5)`` ("wrist flip").

Singular poses. A pose within ``tol`` (m) of a workspace boundary is solved on it, and its
solution reproduces the pose to about ``tol``: elbow stretched or folded (``q3 = 0`` or
``pi``, both elbow branches coincide), frame-5 origin on the cylinder of radius d4 around the
base axis (``S = 0``, both shoulder branches coincide), flange axis parallel to the arm's
axes (``|sin q5| <= tol``, both wrist branches coincide). At the wrist singularity q6 is free
(only ``q2 + q3 + q4 +- q6`` is fixed, and B runs on a circle about the frame-5 origin): we
take ``q6 = q6_free`` (default 0), or, if that puts B out of the arm's reach, the value
closest to it that does not (B then on the reach boundary), and solve the rest for it. Near
the singularity q6 is ill-conditioned (rounding moves it by ~1e-16 / |sin q5|); it is moved
the same way whenever that turns the flange by at most ``tol`` (``|dq6 sin q5| <= tol``),
which keeps poses near both the wrist and the elbow singularities solvable.

Joint angles are returned wrapped to (-pi, pi] (rad); :func:`nearest` maps a solution into
the robot's joint limits instead, next to a reference configuration.

:func:`nearest` is the one IK entry point for every robot: a UR's analytic solution from
here, another family's from ``robot.family.ik_nearest`` (the Panda's numerical one,
:func:`models.numerical_ik.solve_nearest`). The rest of the module is the UR family's and
raises ``ValueError`` for another arm.

Compiled path. With numba (the ``[fast]`` extra) :func:`solve`, :func:`solve_labelled`,
:func:`solve_branch` and :func:`solve_batch` run the kernels of
:mod:`models.compiled_kinematics` (one compiled call per public call, pose check included);
the numpy code here is the reference implementation and the path without numba (or with
``SPHERIFY_NO_JIT=1``). Both give the same solutions to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import compiled_kinematics as _kernels
from .robots import UR10E, RobotParams
from .validation import as_config, as_pose

__all__ = [
    "BRANCHES",
    "DEFAULT_TOL",
    "IKSolution",
    "solve",
    "solve_labelled",
    "solve_branch",
    "solve_batch",
    "nearest",
    "analytic_nearest",
]

#: (shoulder, elbow, wrist) of the 8 rows of :func:`solve_batch`, in order.
BRANCHES: tuple[tuple[int, int, int], ...] = tuple(
    (s, e, w) for s in (1, -1) for e in (1, -1) for w in (1, -1)
)

#: Default distance (m) to a workspace boundary, or |sin q5|, within which a pose is solved
#: on the boundary (the singular set).
DEFAULT_TOL = 1e-10

#: Tolerance of the pose checks (that of :func:`models.validation.as_pose`).
_POSE_TOL = 1e-6

#: Solutions closer than this (rad, every joint, modulo 2 pi) are one solution.
_SAME_TOL = 1e-9

_TWO_PI = 2.0 * math.pi
_SIGNS = np.array([1.0, -1.0])

#: True when the public functions run the compiled kernels (numba available, not switched off).
_COMPILED = _kernels.AVAILABLE


@dataclass(frozen=True)
class IKSolution:
    """One IK solution: joint angles ``q`` (6,) in (-pi, pi] (rad) and its branch signs."""

    q: np.ndarray
    shoulder: int
    elbow: int
    wrist: int

    @property
    def branch(self) -> tuple[int, int, int]:
        """(shoulder, elbow, wrist), each +1 or -1."""
        return (self.shoulder, self.elbow, self.wrist)


def _wrap(x):
    """Angles wrapped to (-pi, pi], up to rounding (``ceil``: numpy's float ``%`` is slow)."""
    return x - _TWO_PI * np.ceil((x - math.pi) / _TWO_PI)


def _pose_stack(poses) -> np.ndarray:
    """``poses`` as a C-contiguous float (N, 4, 4) array (its shape checked, not its poses)."""
    arr = np.ascontiguousarray(poses, dtype=float)
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise ValueError(f"poses must have shape (N, 4, 4), got {arr.shape}")
    return arr


def _first_bad_pose(arr: np.ndarray) -> int:
    """Index of the first of the transforms ``arr`` (N, 4, 4) failing :func:`as_pose`, or -1
    (vectorised)."""
    c = np.ascontiguousarray(arr.transpose(2, 1, 0))  # c[j, i] = arr[:, i, j]
    R = c[:3, :3]  # columns of the rotations
    with np.errstate(invalid="ignore", over="ignore"):
        orth = np.abs((R[:, None] * R[None, :]).sum(axis=2) - np.eye(3)[..., None]).max((0, 1))
        last = np.abs(c[:, 3] - np.array([[0.0], [0.0], [0.0], [1.0]])).max(axis=0)
        det = (R[0] * np.cross(R[1], R[2], axis=0)).sum(axis=0)
        bad = ~(orth <= _POSE_TOL) | ~(last <= _POSE_TOL) | ~(det >= 0.0)
        bad |= ~np.isfinite(c).all(axis=(0, 1))
    return int(np.argmax(bad)) if bad.any() else -1


def _q6_in_reach(q6, a, b, p, robot: RobotParams) -> np.ndarray:
    """``q6`` (rad) if it keeps B within the arm's reach, else the closest value that does.

    ``B = p + d5 (s6 a + c6 b)`` in arm-plane coordinates, with ``p`` the frame-5 origin and
    ``a``, ``b`` the flange x, y axes; near the wrist singularity those lie in the plane and
    B runs on a circle of radius d5 about ``p``. |B| must lie in ``[|a2| - |a3|, |a2| + |a3|]``.
    """
    r = robot
    pa = p[0] * a[0] + p[1] * a[1]
    pb = p[0] * b[0] + p[1] * b[1]
    pn = np.maximum(np.sqrt(pa * pa + pb * pb), 1e-300)
    theta = np.arctan2(pa, pb)  # |B|^2 = |p|^2 + d5^2 + 2 d5 |p| cos(q6 - theta)
    d_min, d_max = (
        np.arccos(np.clip((length**2 - pn * pn - r.d5 * r.d5) / (2.0 * r.d5 * pn), -1.0, 1.0))
        for length in (abs(r.a2) + abs(r.a3), abs(r.a2) - abs(r.a3))
    )
    delta = _wrap(q6 - theta)
    inside = (np.abs(delta) >= d_min) & (np.abs(delta) <= d_max)
    moved = _wrap(theta + np.copysign(np.clip(np.abs(delta), d_min, d_max), delta))
    return np.where(inside, q6, moved)


def _solve(T: np.ndarray, robot: RobotParams, q6_free: float, tol: float):
    """All 8 branches for valid poses ``T`` (N, 4, 4): ``(q (N, 8, 6), valid (N, 8))``.

    Arrays are laid out (N, shoulder, elbow, wrist) and broadcast as the unknowns appear.
    Angle sums and differences are formed inside one ``arctan2`` (cheaper, and in
    [-pi, pi] without wrapping).
    """
    r = robot
    n = T.shape[0]
    sh = _SIGNS.reshape(2, 1, 1)
    el = _SIGNS.reshape(1, 2, 1)
    wr = _SIGNS.reshape(1, 1, 2)
    col = T[:, :3, :].transpose(2, 1, 0).reshape(4, 3, n, 1, 1, 1)
    x6, y6, z6, p6 = col
    # q1 from p5 . z1 = d4 with z1 = (s1, -c1, 0); then S = p5 . x1 is the shoulder margin,
    # and q1 = atan2(p5) + atan2(d4, S).
    p5 = p6 - r.d6 * z6
    rho = np.sqrt(p5[0] * p5[0] + p5[1] * p5[1])
    reach_1 = rho >= r.d4 - tol
    S = sh * np.sqrt(np.maximum(rho * rho - r.d4 * r.d4, 0.0))
    S = np.where(np.abs(rho - r.d4) <= tol, 0.0, S)
    q1 = np.arctan2(p5[1] * S + p5[0] * r.d4, p5[0] * S - p5[1] * r.d4)
    c1, s1 = np.cos(q1), np.sin(q1)
    # z1 in flange coordinates is (s5 c6, -s5 s6, c5).
    xz = x6[0] * s1 - x6[1] * c1
    yz = y6[0] * s1 - y6[1] * c1
    c5 = z6[0] * s1 - z6[1] * c1
    s5_abs = np.sqrt(xz * xz + yz * yz)
    singular_5 = s5_abs <= tol
    s5 = np.where(singular_5, 0.0, wr * s5_abs)
    q5 = np.arctan2(s5, c5)
    # Arm-plane coordinates: along x1 = (c1, s1, 0) and along the base z, from the shoulder.
    x6_x1, y6_x1, z6_x1 = (a[0] * c1 + a[1] * s1 for a in (x6, y6, z6))
    p5_u, p5_v = p5[0] * c1 + p5[1] * s1, p5[2] - r.d1
    # q6 from the flange axes (q6_free at the singularity), moved if B is then out of reach
    # and the move turns the flange by at most tol (|dq6 sin q5| <= tol).
    q6 = np.where(singular_5, _wrap(q6_free), np.arctan2(-wr * yz, wr * xz))
    q6_r = _q6_in_reach(q6, (x6_x1, x6[2]), (y6_x1, y6[2]), (p5_u, p5_v), r)
    q6 = np.where(np.abs(_wrap(q6_r - q6) * s5) <= tol, q6_r, q6)
    c6, s6 = np.cos(q6), np.sin(q6)
    # Frame 4: x4 = c5 (c6 x6 - s6 y6) - s5 z6 is (c234, s234, 0) in frame 1;
    # B = p5 - d5 z4 with z4 = -(s6 x6 + c6 y6).
    q234 = np.arctan2(
        c5 * (c6 * x6[2] - s6 * y6[2]) - s5 * z6[2],
        c5 * (c6 * x6_x1 - s6 * y6_x1) - s5 * z6_x1,
    )
    u = p5_u + r.d5 * (s6 * x6_x1 + c6 * y6_x1)
    v = p5_v + r.d5 * (s6 * x6[2] + c6 * y6[2])
    # Planar 2R: u + i v = exp(i q2) (a2 + a3 exp(i q3)).
    length = np.sqrt(u * u + v * v)
    l_max, l_min = abs(r.a2) + abs(r.a3), abs(r.a2) - abs(r.a3)
    reach_3 = (length <= l_max + tol) & (length >= l_min - tol)
    c3 = np.clip((u * u + v * v - r.a2 * r.a2 - r.a3 * r.a3) / (2.0 * r.a2 * r.a3), -1.0, 1.0)
    c3 = np.where(np.abs(length - l_max) <= tol, 1.0, c3)
    c3 = np.where(np.abs(length - l_min) <= tol, -1.0, c3)
    s3 = el * np.sqrt(1.0 - c3 * c3)
    q3 = np.arctan2(s3, c3)
    k_c, k_s = r.a2 + r.a3 * c3, r.a3 * s3
    q2 = np.arctan2(v * k_c - u * k_s, u * k_c + v * k_s)
    q = np.empty((n, 2, 2, 2, 6))
    for i, qi in enumerate((q1, q2, q3, q234 - q2 - q3, q5, q6)):
        q[..., i] = qi
    q[..., 3] = _wrap(q[..., 3])
    q[q <= -math.pi] += _TWO_PI  # arctan2(-0.0, x < 0) is -pi
    q = q.reshape(n, 8, 6)
    valid = np.broadcast_to(reach_1 & reach_3, (n, 2, 2, 2)).reshape(n, 8)
    q[~valid] = np.nan
    return q, valid


def _lengths(robot: RobotParams) -> np.ndarray:
    """d1, a2, a3, d4, d5, d6 (m) of a UR-family ``robot``, the kernels' ``lengths``."""
    d, a = robot.d, robot.a
    return np.array((d[0], a[1], a[2], d[3], d[4], d[5]))


def _solve_checked(T: np.ndarray, robot: RobotParams, q6_free: float, tol: float, name):
    """:func:`_solve` of the transforms ``T`` (N, 4, 4), C-contiguous, each checked as
    :func:`as_pose` does (compiled: in the same kernel call); ``name(i)`` names transform i
    in the ValueError of the first that is not a pose."""
    if _COMPILED:
        q, valid, bad = _kernels.ur_ik_batch(T, _lengths(robot), q6_free, tol, _POSE_TOL)
    else:
        bad = _first_bad_pose(T)
        q, valid = _solve(T, robot, q6_free, tol) if bad < 0 else (None, None)
    if bad >= 0:
        as_pose(T[bad], name=name(bad), tol=_POSE_TOL)
        raise ValueError(f"{name(bad)} is not a valid pose")
    return q, valid


def _family_name(robot) -> str:
    if not isinstance(robot, RobotParams):
        raise ValueError(f"robot must be a RobotParams, got {type(robot).__name__}")
    return robot.family.name


def _check(robot: RobotParams, q6_free: float, tol: float) -> None:
    family = _family_name(robot)
    if family != "ur":
        raise ValueError(
            f"the analytic IK is the UR family's; {robot.name} is of family {family!r} "
            "(models.ik.nearest serves every robot)"
        )
    if not (isinstance(q6_free, (int, float)) and math.isfinite(q6_free)):
        raise ValueError(f"q6_free must be a finite number (rad), got {q6_free!r}")
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol >= 0.0):
        raise ValueError(f"tol must be a finite number >= 0 (m), got {tol!r}")


def solve_batch(
    poses, robot: RobotParams = UR10E, *, q6_free: float = 0.0, tol: float = DEFAULT_TOL
) -> tuple[np.ndarray, np.ndarray]:
    """IK of flange poses (N, 4, 4) in DH frame 0: ``(q (N, 8, 6), valid (N, 8))``.

    Row ``j`` is branch :data:`BRANCHES` ``[j]``; unreachable branches are NaN with
    ``valid`` False. Coinciding branches (singular poses) are all kept.
    """
    _check(robot, q6_free, tol)
    T = _pose_stack(poses)
    return _solve_checked(T, robot, float(q6_free), float(tol), lambda i: f"poses[{i}]")


def _distinct(pose, robot: RobotParams, q6_free: float, tol: float):
    """Distinct solutions of one pose, (k, 6), and their rows in :data:`BRANCHES`."""
    _check(robot, q6_free, tol)
    if _COMPILED:
        T = np.asarray(pose, dtype=float)
        if T.shape == (4, 4):
            T = np.ascontiguousarray(T)
            qs, rows = _kernels.ur_ik_distinct(
                T, _lengths(robot), float(q6_free), float(tol), _POSE_TOL, _SAME_TOL
            )
            if not (rows.shape[0] and rows[0] < 0):
                return qs, rows.tolist()
        as_pose(T, tol=_POSE_TOL)
        raise ValueError("pose is not a valid pose")
    q, valid = _solve(as_pose(pose, tol=_POSE_TOL)[None], robot, float(q6_free), float(tol))
    rows = np.flatnonzero(valid[0]).tolist()
    qs = q[0, rows]
    same = (np.abs(_wrap(qs[:, None] - qs[None])) <= _SAME_TOL).all(axis=-1).tolist()
    keep = [i for i in range(len(rows)) if not any(same[i][:i])]
    return qs[keep], [rows[i] for i in keep]


def solve_labelled(
    pose, robot: RobotParams = UR10E, *, q6_free: float = 0.0, tol: float = DEFAULT_TOL
) -> list[IKSolution]:
    """The distinct IK solutions of one flange pose (4, 4), with their branch labels.

    At most 8; empty if the pose is unreachable. Where branches coincide (a singular pose)
    the first in :data:`BRANCHES` order is kept.
    """
    qs, rows = _distinct(pose, robot, q6_free, tol)
    return [IKSolution(q, *BRANCHES[j]) for q, j in zip(qs, rows)]


def solve(
    pose, robot: RobotParams = UR10E, *, q6_free: float = 0.0, tol: float = DEFAULT_TOL
) -> np.ndarray:
    """The distinct IK solutions of one flange pose (4, 4) in DH frame 0, (k, 6), k <= 8.

    (0, 6) if the pose is unreachable. Angles in (-pi, pi] (rad); order of :data:`BRANCHES`.
    """
    return _distinct(pose, robot, q6_free, tol)[0]


def solve_branch(
    pose,
    robot: RobotParams = UR10E,
    shoulder: int = 1,
    elbow: int = 1,
    wrist: int = 1,
    *,
    q6_free: float = 0.0,
    tol: float = DEFAULT_TOL,
) -> np.ndarray | None:
    """The solution (6,) of one branch (each sign +1 or -1), or None if it is unreachable."""
    branch = (shoulder, elbow, wrist)
    if branch not in BRANCHES:
        raise ValueError(f"shoulder, elbow and wrist must each be +1 or -1, got {branch}")
    _check(robot, q6_free, tol)
    T = np.asarray(pose, dtype=float)
    if T.shape != (4, 4):
        as_pose(T, tol=_POSE_TOL)  # raises, naming the shape
    T = np.ascontiguousarray(T)[None]
    q, valid = _solve_checked(T, robot, float(q6_free), float(tol), lambda i: "pose")
    j = BRANCHES.index(branch)
    return q[0, j] if valid[0, j] else None


def nearest(pose, robot: RobotParams, q_ref, **options) -> np.ndarray | None:
    """An IK solution (n,) rad of the flange ``pose`` (4, 4) inside the joint limits, near
    ``q_ref`` (n,) rad, or None; for every robot.

    UR family: :func:`analytic_nearest` (``tol``); another family: its ``ik_nearest`` with
    ``options`` (the Panda: :func:`models.numerical_ik.solve_nearest`).
    """
    _family_name(robot)
    return robot.family.ik_nearest(pose, robot, q_ref, **options)


def analytic_nearest(
    pose, robot: RobotParams, q_ref, *, tol: float = DEFAULT_TOL
) -> np.ndarray | None:
    """The analytic IK solution closest to ``q_ref`` (6,) (rad), inside the joint limits, or
    None (UR family).

    Each joint of each solution is moved by multiples of 2 pi to the value within
    ``[q_min, q_max]`` closest to ``q_ref``; the solution with the smallest Euclidean
    distance to ``q_ref`` wins. At the wrist singularity ``q6_free = q_ref[5]``.
    """
    _check(robot, 0.0, tol)
    q_ref = as_config(q_ref, robot.dof, name="q_ref")
    if q_ref.ndim != 1:
        raise ValueError(f"q_ref must have shape (6,), got {q_ref.shape}")
    sols = solve(pose, robot, q6_free=float(q_ref[5]), tol=tol)
    lo, hi = np.array(robot.q_min), np.array(robot.q_max)
    cand = sols + _TWO_PI * np.round((q_ref - sols) / _TWO_PI)
    cand = np.where(cand > hi, cand - _TWO_PI, cand)
    cand = np.where(cand < lo, cand + _TWO_PI, cand)
    cand = cand[((cand >= lo) & (cand <= hi)).all(axis=1)]
    if cand.shape[0] == 0:
        return None
    return cand[np.argmin(np.linalg.norm(cand - q_ref, axis=1))]
