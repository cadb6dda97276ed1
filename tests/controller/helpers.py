"""Shared helpers of the controller tests: per-family test configurations, open-loop runs,
limit checks and the singularity distances computed independently of the library.

The independent distances (:func:`distances`) come from the DH frames of ``models.DHModel``
(plain geometry, no closed form of ``models.singularities`` / ``panda_singularities`` and no
``SingularSet``):

* UR: elbow ``asin(sin q3)``, wrist ``asin(sin q5)``; shoulder: the component of the wrist
  point O5 along the arm plane's horizontal axis x1 (``a2 c2 + a3 c23 + d5 s234``); q2 model
  set: the angle (rad) of the upper-arm chord O1 -> O3 from the nearer vertical;
* Panda: elbow ``asin(sin(q4 - q4s))`` with the stretched angle ``q4s`` where ``|B - S|`` is
  largest; wrist ``asin(sin q6)``; shoulder ``sqrt(sum_{i<j} det[z_i, z_j,
  B - S]^2)`` over the axes of joints 1..3 (S: where they meet, B: where joints 5 and 6 do).
"""

import functools
import math

import numpy as np
from scipy.optimize import brentq

from spherify import controller, models

DT = 0.002
UR_Q0 = np.array([0.3, -1.3, 1.6, -1.9, -1.57, 0.2])
READY = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])

#: Per family: the wrist joint and a singular value of it inside the joint limits, and the
#: side (+1 / -1) of that value the nominal configuration's test moves start on.
WRIST = {"ur": (4, 0.0, 1.0), "panda": (5, math.pi, -1.0)}

#: Default thresholds (BarrierConfig): rad for the angle sets, m for the shoulder.
THRESHOLDS = {"elbow": math.radians(4.0), "wrist": math.radians(4.0), "shoulder": 0.045}


def family(robot) -> str:
    return robot.family.name


def nominal(robot) -> np.ndarray:
    """A configuration away from every band: the tests' usual start."""
    return (UR_Q0 if family(robot) == "ur" else READY).copy()


def tracking_pair(robot):
    """(start, goal) configurations on the same side of every set, away from the bands."""
    if family(robot) == "ur":
        return np.array([0.2, -1.5, 1.8, -1.8, 1.4, 0.1]), np.array(
            [0.9, -1.0, 1.2, -1.4, 1.1, 0.8]
        )
    return READY.copy(), READY + np.array([0.3, 0.2, -0.2, 0.3, 0.2, -0.3, 0.1])


def with_joint(q, joint, value):
    q = np.array(q, dtype=float)
    q[joint] = value
    return q


def fk(robot, q, tcp=None):
    """Flange (or ``flange @ tcp``) pose from the DH table."""
    T = models.DHModel(robot).fk(np.asarray(q, dtype=float))
    return T if tcp is None else T @ tcp


def tcp_error(robot, q, target):
    return float(np.linalg.norm(fk(robot, q)[:3, 3] - target[:3, 3]))


def run_open_loop(robot, q0, target, seconds=5.0, config=None, dt=DT, qd0=None, **kwargs):
    """Integrate q += qd dt; return (q trajectory, qd trajectory, status codes, controller)."""
    ctl = controller.SingularityAwareController(robot, dt, config, **kwargs)
    if qd0 is not None:
        ctl.reset(qd0)
    q = np.array(q0, dtype=float)
    qs, qds, codes = [q.copy()], [], []
    for _ in range(int(round(seconds / dt))):
        qd = ctl.step(q, target)
        q = q + qd * dt
        qs.append(q.copy())
        qds.append(qd)
        codes.append(ctl.status.code)
    return np.array(qs), np.array(qds), codes, ctl


def assert_hard_limits(robot, qs, qds, dt=DT, qd0=None, rel=1e-9):
    """Velocity, acceleration (command differences) and position limits, exactly."""
    vmax = np.array(robot.qd_max)
    amax = np.array(robot.qdd_max)
    assert np.all(np.abs(qds) <= vmax * (1 + rel)), np.abs(qds / vmax).max()
    prev = np.vstack([np.zeros((1, qds.shape[1])) if qd0 is None else qd0[None], qds[:-1]])
    acc = np.abs(qds - prev) / dt
    assert np.all(acc <= amax * (1 + rel) + 1e-9), (acc / amax).max()
    assert np.all(qs >= np.array(robot.q_min) - 1e-9) and np.all(qs <= np.array(robot.q_max) + 1e-9)


# -- independent distances ------------------------------------------------------------------


def _angle(x):
    return np.arcsin(np.clip(np.sin(x), -1.0, 1.0))


def _panda_points(robot, Q):
    F = models.DHModel(robot).frames(Q)
    return F[..., 2, :3, 3], F[..., 5, :3, 3], F[..., 1:4, :3, 2]  # S, B, axes 1..3


@functools.cache
def panda_stretched_angle(robot) -> float:
    """q4 (rad) where |B - S| is largest (the stretched elbow). |B - S|^2 is a sinusoid
    ``A + P cos q4 + Q sin q4`` of q4 (S and B lie on two circles about the elbow axis):
    three samples give P and Q, its maximum is at ``atan2(Q, P)``."""
    x = np.array([0.0, math.pi / 2, math.pi])
    S, B, _ = _panda_points(robot, np.array([with_joint(READY, 3, v) for v in x]))
    L2 = np.sum((B - S) ** 2, axis=-1)
    P, Q = (L2[0] - L2[2]) / 2.0, L2[1] - (L2[0] + L2[2]) / 2.0
    return math.atan2(Q, P)


def distances(robot, Q) -> dict:
    """Signed distance (rad or m) of every set of ``robot``'s family, vectorised over
    configurations ``Q`` (..., n), from the DH frames (see the module docstring)."""
    Q = np.asarray(Q, dtype=float)
    if family(robot) == "ur":
        F = models.DHModel(robot).frames(Q)
        x1 = F[..., 1, :3, 0]  # horizontal axis of the arm plane
        chord = F[..., 3, :3, 3] - F[..., 1, :3, 3]
        radial = np.sum(chord * x1, axis=-1) / np.linalg.norm(chord, axis=-1)
        return {
            "elbow": _angle(Q[..., 2]),
            "wrist": _angle(Q[..., 4]),
            "shoulder": np.sum(F[..., 5, :3, 3] * x1, axis=-1),
            # Signed by the turn about z1 from the nearer vertical (the chord up or down).
            "q2_model": -np.arcsin(np.clip(radial, -1.0, 1.0)) * np.sign(chord[..., 2]),
        }
    S, B, z = _panda_points(robot, Q)
    r = B - S
    sigma = sum(
        np.linalg.det(np.stack([z[..., i, :], z[..., j, :], r], axis=-2)) ** 2
        for i, j in ((0, 1), (0, 2), (1, 2))
    )
    return {
        "elbow": _angle(Q[..., 3] - panda_stretched_angle(robot)),
        "wrist": _angle(Q[..., 5]),
        "shoulder": np.sqrt(sigma),
    }


def min_distances(robot, qs) -> dict:
    """Smallest |distance| of every set over a trajectory (rad or m)."""
    return {name: float(np.abs(d).min()) for name, d in distances(robot, qs).items()}


def assert_kept_out(robot, qs, thresholds=None, tol=1e-6):
    """No configuration of ``qs`` is within a threshold (default: every structural set at
    :data:`THRESHOLDS`); returns the smallest distances."""
    thresholds = THRESHOLDS if thresholds is None else thresholds
    d = min_distances(robot, qs)
    for name, m_min in thresholds.items():
        assert d[name] >= m_min - tol, (name, d)
    return d


def band_targets(robot):
    """(set name, a configuration on that set) per family: the TCP poses of these lie deep
    inside a band (for the UR every IK solution of the pose is on the set)."""
    q = nominal(robot)
    if family(robot) == "ur":
        # Shoulder: the wrist point over the base axis, q2 by root finding on the geometry.
        f = lambda q2: distances(robot, with_joint(q, 1, q2))["shoulder"]  # noqa: E731
        q_shoulder = with_joint(q, 1, brentq(f, -2.5, -0.5))
        return [
            ("wrist", with_joint(q, 4, 0.0)),
            ("elbow", with_joint(q, 2, 0.0)),
            ("shoulder", q_shoulder),
        ]
    return [
        ("wrist", with_joint(q, 5, math.pi)),
        ("wrist", with_joint(q, 5, 0.0)),
        ("elbow", with_joint(q, 3, panda_stretched_angle(robot))),
        ("shoulder", np.array([0.0, 0.0, math.pi / 2, -1.6, 0.0, 1.6, 0.8])),
    ]
