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
    kinematics (``pose_jacobian(q) -> (p, R, J)``); ``config``: gains and caps; ``robot``:
    the arm (its last joint's limits, for :meth:`unwind`)."""

    name = "tcp"

    def __init__(self, kinematics, config: ControllerConfig, robot):
        self.kinematics, self.config = kinematics, config
        n = self.n = robot.dof
        margin = math.radians(config.joint_margin_deg)
        self._last_range = (robot.q_min[n - 1] + margin, robot.q_max[n - 1] - margin)
        self.unwinding = False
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
        d, e, angle = self._pose_error(p, R, tp, tR)
        return self._twist(d, self.unwind(e, angle, q, J), tw), J, (d, angle)

    def _pose_error(self, p, R, tp, tR) -> tuple:
        """``(d, e, angle)``: the position error ``tp - p`` (m, 3 floats), the rotation
        vector ``e`` of ``R_target R^T`` (rad, 3 floats) and its angle ``|e|`` (rad)."""
        self._pack_18(self._rotations, 0, *tR, *R)
        e = rotation_vector(self._R_target.dot(self._RT).tolist())  # of R_target R^T
        d = (tp[0] - p[0], tp[1] - p[1], tp[2] - p[2])
        return d, e, math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])

    def unwind(self, e: tuple, angle: float, q: list, J: list) -> tuple:
        """The rotation error to close (rad): ``e``, the shortest rotation, unless it would
        turn the last joint past its limit while a full turn the other way round about that
        joint's axis ``z_n`` stays within it: then ``e -+ 2 pi z_n``, so a wound tool joint
        (a UR's q6 near 2 pi) unwinds instead of stalling at its limit. The other way
        starts only for an error mostly about the last joint's axis, and holds while the
        short way stays blocked (past half a turn the shortest rotation is the same way
        round and takes over)."""
        n = self.n
        lo, hi = self._last_range
        if angle < 1e-6 or (lo + angle <= q[n - 1] <= hi - angle and not self.unwinding):
            self.unwinding = False  # the joint cannot reach a limit by turning this far
            return e
        k = (e[0] / angle, e[1] / angle, e[2] / angle)
        c = k[0] * J[4 * n - 1] + k[1] * J[5 * n - 1] + k[2] * J[6 * n - 1]  # k . z_n
        short = q[n - 1] + angle * c
        long = short - (2.0 * math.pi if c > 0.0 else -2.0 * math.pi)
        if lo <= short <= hi or not lo <= long <= hi or (not self.unwinding and -0.9 < c < 0.9):
            self.unwinding = False
            return e
        self.unwinding = True
        # The other way round about the last joint's axis: a full turn about z_n taken off,
        # which that joint alone can make; the rest of the error is kept.
        turn = 2.0 * math.pi if c > 0.0 else -2.0 * math.pi
        return (
            e[0] - turn * J[4 * n - 1],
            e[1] - turn * J[5 * n - 1],
            e[2] - turn * J[6 * n - 1],
        )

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
        d, e, angle = self._pose_error(p, R, tp, tR)
        errors = (d, angle)
        e = self.unwind(e, angle, q, J)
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


def make_task(name: str, kinematics, config: ControllerConfig, robot) -> TcpTask:
    """The pose task called ``name`` ("tcp" or "decoupled") of ``robot``."""
    return _TASKS[name](kinematics, config, robot)


class PostureTask:
    """Null-space posture task of a 7-joint arm: ``w_p |N (qd - qd_p)|^2`` with ``qd_p =
    gain (q_posture - q)``, rate-limited so that the box keeps it in the null space.

    ``v_max`` (n,) rad/s and ``qdd_max`` (n,) rad/s^2: the joints' speed and acceleration
    bounds; ``dt`` (s); ``gain`` (1/s); ``weight`` (m^2/rad^2, against the TCP task's unit
    weight).

    The null vector of a step is the solution of one 7 x 7 system, ``[J; n_prev] x = e_7``
    with the previous step's ``n_prev`` (``x`` is then the null vector scaled by ``1 / (n_prev
    . n)``); the first step, and any step where ``|n_prev . n| < 1/2`` or the system is
    singular, takes the determinant formula instead (:meth:`null_vector`).
    """

    #: The warm-started solve is taken while |x| = 1 / |n_prev . n| stays below this.
    MAX_WARM_NORM = 2.0

    def __init__(self, n: int, v_max, qdd_max, dt: float, gain: float, weight: float):
        if n != 7:
            raise ValueError(f"the posture task needs a 7-joint arm (a null-space line), got {n}")
        self.gain, self.weight = float(gain), float(weight)
        self._half_v = [0.5 * v for v in v_max]
        self._half_a_dt = [0.5 * a * dt for a in qdd_max]
        # Column indices of the 6 x 6 minors of J (column i left out of row i).
        self._minors = np.array([[c for c in range(n) if c != i] for i in range(n)])
        self._signs = np.array([(-1.0) ** i for i in range(n)])
        # Two systems [J; n_prev] taking turns: one's solution is the other's last row.
        self._systems = [np.zeros((n, n)), np.zeros((n, n))]
        self._warm = False  # the current system's last row holds the previous null vector
        self._e = np.zeros(n)
        self._e[-1] = 1.0
        self._outer = np.empty((n, n))
        self._scaled = np.empty(n)

    def null_vector(self, J: np.ndarray) -> np.ndarray:
        """Unit vector (n,) spanning the null space of a rank-6 (6, 7) ``J``: the generalised
        cross product of its rows, ``n_i = (-1)^i det(J without column i)``, normalised (zero
        if J lost rank); up to its sign and rounding (its sign follows the previous call's)."""
        return self._null(J).copy()

    def _null(self, J: np.ndarray) -> np.ndarray:
        """:meth:`null_vector` as a view into the task's buffers (valid until the next call
        but one)."""
        M, out = self._systems
        if self._warm:
            M[:6] = J
            x = out[6]
            with np.errstate(all="ignore"):  # M singular: NaN (or inf), then the formula
                _solve1(M, self._e, out=x)
            norm = math.hypot(*x.tolist())
            if norm < self.MAX_WARM_NORM:  # NaN (M singular) fails too
                x /= norm
                self._systems.reverse()
                return x
        n = np.linalg.det(J[:, self._minors].transpose(1, 0, 2)) * self._signs
        norm = math.sqrt(float(n @ n))
        self._warm = norm > 0.0
        if not self._warm:
            return n
        out[6] = n
        out[6] /= norm
        self._systems.reverse()
        return out[6]

    def add(self, H: np.ndarray, f: np.ndarray, J: np.ndarray, q, posture, qd_prev) -> None:
        """Add the task to ``H`` (n, n) and ``f`` (n,) in place, at ``q`` (n floats, rad)
        with rest ``posture`` (rad) after the command ``qd_prev`` (n floats, rad/s)."""
        n = self._null(J)
        s = self._speed(q, n.tolist(), posture, qd_prev)
        w = self.weight
        outer = self._outer
        np.multiply.outer(n, n, out=outer)  # N = n n^T: J has rank 6, its null space is a line
        outer *= w
        H += outer
        scaled = self._scaled
        np.multiply(n, w * s, out=scaled)
        f -= scaled

    def _speed(self, q, n, posture, qd_prev) -> float:
        """Speed (rad/s) of the self-motion ``s n`` toward the posture: ``n . gain (q_p -
        q)``, cut so that ``s n`` stays within half the speed limits and changes from the
        previous command's self-motion by at most half the acceleration bound."""
        n0, n1, n2, n3, n4, n5, n6 = n
        q0, q1, q2, q3, q4, q5, q6 = q
        p0, p1, p2, p3, p4, p5, p6 = posture
        v0, v1, v2, v3, v4, v5, v6 = qd_prev
        pull = (
            n0 * (p0 - q0) + n1 * (p1 - q1) + n2 * (p2 - q2) + n3 * (p3 - q3)
            + n4 * (p4 - q4) + n5 * (p5 - q5) + n6 * (p6 - q6)
        )  # fmt: skip
        s_prev = n0 * v0 + n1 * v1 + n2 * v2 + n3 * v3 + n4 * v4 + n5 * v5 + n6 * v6
        s_max = ds_max = math.inf
        for ni, hv, ha in zip(n, self._half_v, self._half_a_dt):
            if ni:  # min(s_max, hv / |ni|), min(ds_max, ha / |ni|)
                a = abs(ni)
                hv /= a
                ha /= a
                if hv < s_max:
                    s_max = hv
                if ha < ds_max:
                    ds_max = ha
        s = max(-s_max, min(s_max, self.gain * pull))
        return s_prev + max(-ds_max, min(ds_max, s - s_prev))


try:  # numpy's LAPACK solve without np.linalg.solve's checks (a microsecond, not four)
    from numpy.linalg._umath_linalg import solve1 as _solve1
except ImportError:  # pragma: no cover

    def _solve1(a, b, out):
        out[...] = np.linalg.solve(a, b)
