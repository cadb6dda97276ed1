"""``SingularityAwareController``: QP differential IK with closed-form singularity barriers.

Each ``step(q, target)`` solves, for the joint velocity command ``qd`` (rad/s),

    min  1/2 |J qd - v_des|^2_W + 1/2 damping |qd|^2
    s.t. lo <= qd <= hi                 (joint position / velocity / acceleration, joint_bounds)
         G qd <= h                      (singularity barriers, barriers)

where ``v_des`` is the target's feed-forward twist plus a proportional correction of the
pose error, and ``J`` is the TCP Jacobian (task "tcp") or the paper's block Jacobian of
(B, orientation) (task "decoupled", Eq. 10). The solution is checked against every bound
and row; a failed solve or check gives the maximal deceleration within the bounds instead.

The step works on Python floats and builds numpy arrays only for the QP (a numpy call costs
about a microsecond, a float operation tens of nanoseconds).
"""

from __future__ import annotations

import math
import struct

import numpy as np
from spherify.models.robots import RobotParams

from .barriers import BarrierSet
from .base import VelocityController
from .config import ControllerConfig
from .joint_bounds import JointBounds
from .qp import make_backend
from .qp.base import INF
from .smoothing import JerkLimiter
from .status import ControllerStatus
from .target import Target, parse_target
from .ur_kinematics import UrKinematics

__all__ = ["SingularityAwareController", "rotation_error"]

_Q_TOL = 1e-6  # rad: measured q may sit this far outside the limits before it is an error
_BOX_TOL = 1e-7  # rad/s: solver tolerance accepted on the box before clipping
_ROW_TOL = 1e-7  # rad/s (the rows are scaled as joint-space speeds times |grad|)
# Python floats into the reused float64 buffers (struct is the cheapest copy).
_PACK_18 = struct.Struct("18d").pack_into
_PACK_42 = struct.Struct("42d").pack_into


def rotation_error(R_target, R) -> tuple[float, float, float]:
    """Rotation vector (rad, base frame) of ``R_target R^T``: the angular error to close."""
    return _rotation_vector((R_target @ R.T).tolist())


def _rotation_vector(E: list) -> tuple[float, float, float]:
    """Rotation vector (rad) of the rotation ``E`` (3 rows of 3 floats)."""
    (e00, e01, e02), (e10, e11, e12), (e20, e21, e22) = E
    vx = 0.5 * (e21 - e12)
    vy = 0.5 * (e02 - e20)
    vz = 0.5 * (e10 - e01)
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (e00 + e11 + e22 - 1.0)
    angle = math.atan2(s, c)
    if s > 1e-6 or c > 0.0:
        k = angle / s if s > 1e-12 else 1.0
        return vx * k, vy * k, vz * k
    # Half a turn: the axis is the column of (E + I) / 2 with the largest norm.
    B = [
        [0.5 * (v + (1.0 if i == j else 0.0)) for j, v in enumerate(row)] for i, row in enumerate(E)
    ]
    i = max(range(3), key=lambda n: B[n][n])
    scale = math.sqrt(max(B[i][i], 1e-300))
    return tuple(B[n][i] / scale * angle for n in range(3))


def _clip_norm(x: float, y: float, z: float, limit: float):
    """``(x, y, z)`` scaled down to the norm ``limit`` if it is longer."""
    n = math.sqrt(x * x + y * y + z * z)
    if n > limit:
        k = limit / n
        return x * k, y * k, z * k
    return x, y, z


class SingularityAwareController(VelocityController):
    """Velocity controller that tracks a TCP target and never enters a singular band.

    ``robot``: a :class:`models.RobotParams`; ``dt`` (s): the control period;
    ``config``: a :class:`ControllerConfig`. Call :meth:`step` once per period.
    """

    def __init__(
        self, robot: RobotParams, dt: float = 0.002, config: ControllerConfig | None = None
    ):
        if not isinstance(robot, RobotParams):
            raise ValueError(f"robot must be a models.RobotParams, got {type(robot).__name__}")
        dt, config = self._checked_settings(dt, config)
        self.robot, self.dt, self.config = robot, dt, config
        self._decoupled = config.task == "decoupled"
        self.kinematics = UrKinematics(robot, config.tcp_offset_matrix())
        self.bounds = JointBounds(
            robot, self.dt, math.radians(config.joint_margin_deg), config.speed_scale
        )
        self.barriers = BarrierSet(robot, config.barriers, self.dt, config.guards_q2_model)
        m = self.barriers.m
        self.qp = make_backend(config.solver, 6, m, config.qpsolvers_solver)
        rho2 = config.rot_weight_m**2
        # The task weight W = diag(1, 1, 1, rho2, rho2, rho2), as a full (6, 6) factor for J.
        self._w = np.repeat([[1.0], [1.0], [1.0], [rho2], [rho2], [rho2]], 6, axis=1)
        self._reg = config.damping * np.eye(6)
        # QP data, rewritten in place each step: the task Jacobian J (6, 6) and -v_des (6,)
        # share one buffer (one copy from Python floats); H = J^T W J + reg, f = -(W J)^T v.
        # The transposed views are made once (a view costs as much as a small product).
        self._Jv = np.empty(42)
        self._J, self._neg_v = self._Jv[:36].reshape(6, 6), self._Jv[36:]
        self._WJ = np.empty((6, 6))
        self._JT, self._WJT = self._J.T, self._WJ.T
        self._H, self._f = np.empty((6, 6)), np.empty(6)
        # The target and the TCP rotations (row-major), for E = R_target R^T.
        self._rotations = np.empty(18)
        self._R_target = self._rotations[:9].reshape(3, 3)
        self._RT = self._rotations[9:].reshape(3, 3).T
        # The barrier rows G qd <= h (h: m floats); a row of G is written only when it
        # changes, and the QP backend is told when G is the same as in its last solve.
        self._G = np.zeros((m, 6))
        self._h = [INF] * m
        self._rows = [None] * m  # the row last written to G (6 floats), None when off
        self._G_changed = True
        self._q_min = tuple(v - _Q_TOL for v in robot.q_min)
        self._q_max = tuple(v + _Q_TOL for v in robot.q_max)
        self._smoother = (
            JerkLimiter(6, self.dt, robot.qdd_max, config.max_jerk) if config.smoothing else None
        )
        self.reset()

    # -- state ---------------------------------------------------------------------------
    def reset(self, qd0=None) -> None:
        """Forget the previous command; ``qd0`` (rad/s) seeds the acceleration bound."""
        self._qd_prev = [0.0] * 6 if qd0 is None else self._check_vec(qd0, "qd0")
        self._seeded = qd0 is not None
        self._stopping = False
        self._info = None
        self.barriers.reset()
        if self._smoother is not None:
            self._smoother.reset(self._qd_prev)

    # -- input checks --------------------------------------------------------------------
    @staticmethod
    def _check_vec(x, name: str) -> list:
        """``x`` as 6 finite floats, or a ValueError naming ``name``."""
        try:
            arr = np.asarray(x, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be 6 numbers, got {type(x).__name__}") from exc
        if arr.shape != (6,):
            raise ValueError(f"{name} must have shape (6,), got {arr.shape}")
        values = arr.tolist()
        # A finite sum means finite entries; an overflowing one is checked entry by entry.
        if not math.isfinite(sum(values)) and not np.isfinite(arr).all():
            raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
        return values

    def _check_q(self, q) -> list:
        """``q`` as 6 floats inside the joint limits (to 1e-6 rad), or a ValueError."""
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is not None and arr.shape == (6,):
            values = arr.tolist()
            for x, a, b in zip(values, self._q_min, self._q_max):
                if not a <= x <= b:  # NaN fails too
                    break
            else:
                return values  # inside the limits, so finite
        values = self._check_vec(q, "q")  # the shape and finiteness errors come first
        raise ValueError(
            f"q is outside the joint limits of {self.robot.name}: "
            f"{np.round(np.array(values), 6).tolist()}"
        )

    # -- the control step ----------------------------------------------------------------
    def step(self, q, target, qd_measured=None, twist=None) -> np.ndarray:
        """Joint velocity command (6,) rad/s for the next period.

        ``q`` (6,) rad: measured joint angles. ``target``: TCP pose in the base frame, a
        4x4 matrix, a ``(position, quaternion_wxyz)`` pair or a :class:`Target`; ``twist``
        (6,) [m/s; rad/s]: optional feed-forward of the reference. ``qd_measured`` (6,)
        rad/s: seeds the acceleration bound on the first step after :meth:`reset`;
        afterwards the previous command is the reference (the limit applies to the
        command sequence the robot receives).
        """
        q = self._check_q(q)
        self._seed(qd_measured)
        goal = None if self._stopping else parse_target(target, twist)
        qd_prev = self._qd_prev
        lo, hi = self.bounds.compute(q, qd_prev)
        values, grads = self.barriers.margins(q)

        if goal is None:
            qd = [min(max(0.0, a), b) for a, b in zip(lo, hi)]
            code = "stopped" if not any(qd) else "stopping"
            self._finish(qd, lo, hi, values, code, None, False, ())
            return np.array(qd)

        neg_v, J, errors = self._task(q, goal)
        H, f = self._objective(J, neg_v)
        on, inside = self.barriers.rows(q, values, grads, qd_prev, self._task_velocity)
        self._write_rows(on)
        G, h = self._G, self._h
        x = self.qp.solve(H, f, G, h, lo, hi, not self._G_changed)
        self._G_changed = False
        qd = None if x is None else self._accept(x, lo, hi, on)
        if qd is None:
            code = "fallback"
            qd = [min(max(0.0, a), b) for a, b in zip(lo, hi)]
            x = np.array(qd)
        else:
            code = "tracking"
        if self._smoother is not None:
            x = self._smoother.step_within(
                x, np.array(lo), np.array(hi), G, np.array(h), self._qd_prev, _ROW_TOL
            )
            qd = x.tolist()
        self._finish(qd, lo, hi, values, code, errors, True, inside)
        return x

    def _objective(self, J: tuple, neg_v: tuple):
        """``H = J^T W J + damping I`` (6, 6) and ``f = -(W J)^T v_des`` (6,), from the task
        Jacobian (36 floats, row-major) and ``-v_des`` (6 floats), in the reused buffers."""
        _PACK_42(self._Jv, 0, *J, *neg_v)
        WJ, H, f = self._WJ, self._H, self._f
        np.multiply(self._J, self._w, out=WJ)
        self._JT.dot(WJ, out=H)  # ndarray.dot: the same BLAS product as @, less overhead
        H += self._reg
        self._WJT.dot(self._neg_v, out=f)
        return H, f

    def _task_velocity(self) -> np.ndarray:
        """The unconstrained task velocity (rad/s) of this step's ``H`` and ``f``."""
        return np.linalg.solve(self._H, -self._f)

    def _write_rows(self, on: list) -> None:
        """Set the barrier rows ``G``, ``h`` to the rows of ``on``, every other one off."""
        G, h, rows = self._G, self._h, self._rows
        for k, row, bound, _ in on:
            if rows[k] != row:
                G[k] = rows[k] = row
                self._G_changed = True
            h[k] = bound
        if len(on) != len(rows) - rows.count(None):  # a row went off
            for k in set(range(len(rows))) - {k for k, _, _, _ in on}:
                if rows[k] is not None:
                    G[k], h[k], rows[k] = 0.0, INF, None
                    self._G_changed = True

    def _accept(self, x: np.ndarray, lo: list, hi: list, on: list) -> list | None:
        """The QP solution ``x`` clipped into the box (in place; also returned as floats), or
        ``None`` unless it is finite, inside the box to the solver's tolerance and meets
        every barrier row (NaN fails too)."""
        xs = x.tolist()
        qd = []
        for v, a, b in zip(xs, lo, hi):
            if not (a - v <= _BOX_TOL and v - b <= _BOX_TOL):
                return None
            v = a if a > v else v  # min(max(x, lo), hi)
            qd.append(b if b < v else v)
        # Rows that are off (h = 1e20) hold for any x inside the box. An elbow or wrist row
        # has one entry, +-1: its product is exact in floats; the others take numpy's, as
        # the solvers' rows do.
        Gx = None
        for k, row, bound, joint in on:
            if joint is not None:
                gx = row[joint] * xs[joint]
            else:
                if Gx is None:
                    Gx = self._G.dot(x).tolist()
                gx = Gx[k]
            if not gx - bound <= _ROW_TOL:
                return None
        if qd != xs:
            x[:] = qd
        return qd

    def _finish(self, qd, lo, hi, values, code, errors, solved, inside) -> None:
        self._qd_prev = qd
        self._info = (qd, lo, hi, values, code, errors, solved, inside)

    def _task(self, q: list, goal: tuple):
        """``-v_des`` (6 floats: the desired task twist, negated), the task Jacobian (36
        floats, row-major) and the TCP errors for the parsed target ``goal`` (see
        :func:`parse_target`)."""
        cfg = self.config
        p, R, J, B, z4 = self.kinematics.floats(q, self._decoupled)
        tp, tR, tw = goal
        # E = R_target R^T with numpy's product: BLAS fuses multiply-adds, which Python
        # floats cannot reproduce bit for bit (the same holds for H, f and |n x z6|).
        _PACK_18(self._rotations, 0, *tR, *R)
        ex, ey, ez = _rotation_vector(self._R_target.dot(self._RT).tolist())
        dx, dy, dz = tp[0] - p[0], tp[1] - p[1], tp[2] - p[2]
        errors = ((dx, dy, dz), math.sqrt(ex * ex + ey * ey + ez * ez))
        if self._decoupled:
            bx, by, bz = self.kinematics.decoupling_point(tp, tR, q[0], q[4], z4)
            dx, dy, dz = bx - B[0], by - B[1], bz - B[2]
        k = cfg.kp_pos
        vx, vy, vz = _clip_norm(k * dx, k * dy, k * dz, cfg.v_max)
        k = cfg.kp_rot
        wx, wy, wz = _clip_norm(k * ex, k * ey, k * ez, cfg.w_max)
        if tw is not None:  # feed-forward
            fx, fy, fz = tw[:3]
            if self._decoupled:
                # The feed-forward of B, to first order: the offset turns with the reference.
                rx, ry, rz = bx - tp[0], by - tp[1], bz - tp[2]
                ax, ay, az = tw[3:]
                fx, fy, fz = (
                    fx + (ay * rz - az * ry),
                    fy + (az * rx - ax * rz),
                    fz + (ax * ry - ay * rx),
                )
            vx, vy, vz, wx, wy, wz = vx + fx, vy + fy, vz + fz, wx + tw[3], wy + tw[4], wz + tw[5]
        return (-vx, -vy, -vz, -wx, -wy, -wz), J, errors

    def _decoupled_goal(self, tgt: Target, q: np.ndarray, state) -> tuple:
        """Decoupling point B (m) of the target ``tgt`` on the current shoulder and wrist
        branch of ``q``; ``state``: the :class:`KinematicState` at ``q`` (array form of the
        computation :meth:`step` runs on floats)."""
        p, R, _ = parse_target(tgt)
        return self.kinematics.decoupling_point(p, R, q[0], q[4], tuple(state.J[3:, 4]))

    # -- what happened -------------------------------------------------------------------
    @property
    def status(self) -> ControllerStatus:
        """What limited the last step (computed on demand, off the hot path)."""
        if self._info is None:
            return ControllerStatus()
        qd, lo, hi, values, code, errors, solved, inside = self._info
        from spherify.models.singularities import MARGIN_NAMES

        rows = (self._G, self._h) if solved else None  # the last step's rows are still there
        margins = dict(zip(MARGIN_NAMES, values))
        return self._make_status(qd, lo, hi, code, errors, rows, inside, margins)
