"""The controller's tasks: what the QP's objective asks of the joint velocity ``qd``.

* :class:`TcpTask` (every family): ``1/2 |J qd - v_des|^2_W`` with ``J`` the TCP Jacobian
  (6, n) and ``v_des`` the target's feed-forward twist plus a proportional correction of the
  pose error, capped at ``v_max`` / ``w_max``;
* :class:`DecoupledTask` (UR family): the same with the paper's block Jacobian of (B,
  orientation) (Eq. 10) and B's target instead of the TCP's;
* :class:`PostureTask` (n = 7): ``1/2 w_p |N (qd - qd_p)|^2`` in the null space of ``J``
  (``N = n n^T``, ``n`` the unit vector spanning it), pulling toward a rest posture without
  disturbing the TCP.

The pose tasks work on Python floats (a numpy call costs about a microsecond, a float
operation tens of nanoseconds).
"""

from __future__ import annotations

import math
import struct

import numpy as np

from spherify.models.se3 import clip_norm, rotation_vector

from .config import ControllerConfig

__all__ = ["TcpTask", "DecoupledTask", "PostureTask", "make_task"]


class TcpTask:
    """Track the TCP pose with the TCP Jacobian. ``kinematics``: the family's float
    kinematics (``pose_jacobian(q) -> (p, R, J)``); ``config``: gains and caps."""

    name = "tcp"

    def __init__(self, kinematics, config: ControllerConfig):
        self.kinematics, self.config = kinematics, config
        # E = R_target R^T with numpy's product: BLAS fuses multiply-adds, which Python
        # floats cannot reproduce bit for bit (the same holds for H, f).
        self._rotations = np.empty(18)
        self._R_target = self._rotations[:9].reshape(3, 3)
        self._RT = self._rotations[9:].reshape(3, 3).T
        self._pack_18 = struct.Struct("18d").pack_into

    def evaluate(self, q: list, goal: tuple):
        """``(-v_des, J, errors)`` at ``q`` (n floats, rad) for the parsed ``goal``
        (position, row-major rotation, twist or None): ``-v_des`` 6 floats, ``J`` 6 n floats
        row-major, ``errors`` (TCP position error (m, 3 floats), rotation error (rad))."""
        p, R, J = self.kinematics.pose_jacobian(q)
        tp, tR, tw = goal
        self._pack_18(self._rotations, 0, *tR, *R)
        e = rotation_vector(self._R_target.dot(self._RT).tolist())  # of R_target R^T
        d = (tp[0] - p[0], tp[1] - p[1], tp[2] - p[2])
        errors = (d, math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]))
        return self._twist(d, e, tw), J, errors

    def _twist(self, d, e, tw) -> tuple:
        """``-v_des`` (6 floats) from the position error ``d`` (m), rotation error ``e``
        (rad) and the feed-forward twist ``tw`` (6 floats or None)."""
        cfg = self.config
        k = cfg.kp_pos
        vx, vy, vz = clip_norm(k * d[0], k * d[1], k * d[2], cfg.v_max)
        k = cfg.kp_rot
        wx, wy, wz = clip_norm(k * e[0], k * e[1], k * e[2], cfg.w_max)
        if tw is not None:  # feed-forward
            vx, vy, vz, wx, wy, wz = (
                vx + tw[0],
                vy + tw[1],
                vz + tw[2],
                wx + tw[3],
                wy + tw[4],
                wz + tw[5],
            )
        return (-vx, -vy, -vz, -wx, -wy, -wz)


class DecoupledTask(TcpTask):
    """Track the decoupling point B and the orientation with the paper's block Jacobian
    (Eq. 10; UR family: ``kinematics`` is a :class:`models.ur_kinematics.UrKinematics`)."""

    name = "decoupled"

    def evaluate(self, q: list, goal: tuple):
        p, R, J, B, z4 = self.kinematics.floats(q, True)
        tp, tR, tw = goal
        self._pack_18(self._rotations, 0, *tR, *R)
        e = rotation_vector(self._R_target.dot(self._RT).tolist())  # of R_target R^T
        d = (tp[0] - p[0], tp[1] - p[1], tp[2] - p[2])
        errors = (d, math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]))
        bx, by, bz = self.kinematics.decoupling_point(tp, tR, q[0], q[4], z4)
        if tw is not None:
            # The feed-forward of B, to first order: the offset turns with the reference.
            rx, ry, rz = bx - tp[0], by - tp[1], bz - tp[2]
            ax, ay, az = tw[3:]
            tw = (
                tw[0] + (ay * rz - az * ry),
                tw[1] + (az * rx - ax * rz),
                tw[2] + (ax * ry - ay * rx),
                *tw[3:],
            )
        return self._twist((bx - B[0], by - B[1], bz - B[2]), e, tw), J, errors


_TASKS = {"tcp": TcpTask, "decoupled": DecoupledTask}


def make_task(name: str, kinematics, config: ControllerConfig) -> TcpTask:
    """The pose task called ``name`` ("tcp" or "decoupled")."""
    return _TASKS[name](kinematics, config)


class PostureTask:
    """Null-space posture task of a 7-joint arm: ``w_p |N (qd - qd_p)|^2`` with ``qd_p =
    gain (q_posture - q)``, rate-limited so that the box keeps it in the null space.

    ``v_max`` (n,) rad/s and ``qdd_max`` (n,) rad/s^2: the joints' speed and acceleration
    bounds; ``dt`` (s); ``gain`` (1/s); ``weight`` (m^2/rad^2, against the TCP task's unit
    weight).
    """

    def __init__(self, n: int, v_max, qdd_max, dt: float, gain: float, weight: float):
        if n != 7:
            raise ValueError(f"the posture task needs a 7-joint arm (a null-space line), got {n}")
        self.gain, self.weight = float(gain), float(weight)
        self._half_v = [0.5 * v for v in v_max]
        self._half_a_dt = [0.5 * a * dt for a in qdd_max]
        # Column indices of the 6 x 6 minors of J (column i left out of row i).
        self._minors = np.array([[c for c in range(n) if c != i] for i in range(n)])
        self._signs = np.array([(-1.0) ** i for i in range(n)])

    def null_vector(self, J: np.ndarray) -> np.ndarray:
        """Unit vector spanning the null space of a rank-6 (6, 7) ``J``: the generalised
        cross product of its rows, ``n_i = (-1)^i det(J without column i)`` (zero if J
        lost rank)."""
        n = np.linalg.det(J[:, self._minors].transpose(1, 0, 2)) * self._signs
        norm = math.sqrt(float(n @ n))
        return n / norm if norm > 0.0 else n

    def add(self, H: np.ndarray, f: np.ndarray, J: np.ndarray, q, posture, qd_prev) -> None:
        """Add the task to ``H`` (n, n) and ``f`` (n,) in place, at ``q`` (n floats, rad)
        with rest ``posture`` (rad) after the command ``qd_prev`` (n floats, rad/s)."""
        n = self.null_vector(J)
        s = self._speed(q, n.tolist(), posture, qd_prev)
        w = self.weight
        H += w * np.outer(n, n)  # N = n n^T: J has rank 6, its null space is a line
        f -= (w * s) * n

    def _speed(self, q, n, posture, qd_prev) -> float:
        """Speed (rad/s) of the self-motion ``s n`` toward the posture: ``n . gain (q_p -
        q)``, cut so that ``s n`` stays within half the speed limits and changes from the
        previous command's self-motion by at most half the acceleration bound."""
        pull = s_prev = 0.0
        s_max = ds_max = math.inf
        for ni, qi, pi, vi, hv, ha in zip(n, q, posture, qd_prev, self._half_v, self._half_a_dt):
            pull += ni * (pi - qi)
            s_prev += ni * vi
            a = abs(ni)
            if a > 0.0:
                s_max = min(s_max, hv / a)
                ds_max = min(ds_max, ha / a)
        s = max(-s_max, min(s_max, self.gain * pull))
        return s_prev + max(-ds_max, min(ds_max, s - s_prev))
