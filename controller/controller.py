"""``SingularityAwareController``: QP differential IK with closed-form singularity barriers.

Each ``step(q, target)`` solves, for the joint velocity command ``qd`` (rad/s),

    min  1/2 |J qd - v_des|^2_W + 1/2 damping |qd|^2
    s.t. lo <= qd <= hi                 (joint position / velocity / acceleration, joint_bounds)
         G qd <= h                      (singularity barriers, barriers)

where ``v_des`` is the target's feed-forward twist plus a proportional correction of the
pose error, and ``J`` is the TCP Jacobian (task "tcp") or the paper's block Jacobian of
(B, orientation) (task "decoupled", Eq. 10). The solution is checked against every bound
and row; a failed solve or check gives the maximal deceleration within the bounds instead.
"""

from __future__ import annotations

import math

import numpy as np

from models.robots import RobotParams

from .barriers import BarrierSet
from .config import ControllerConfig
from .joint_bounds import JointBounds
from .qp import make_backend
from .smoothing import JerkLimiter
from .status import ControllerStatus
from .target import Target, as_target
from .ur_kinematics import UrKinematics

__all__ = ["SingularityAwareController", "rotation_error"]

_Q_TOL = 1e-6  # rad: measured q may sit this far outside the limits before it is an error
_BOX_TOL = 1e-7  # rad/s: solver tolerance accepted on the box before clipping
_ROW_TOL = 1e-7  # rad/s (the rows are scaled as joint-space speeds times |grad|)


def rotation_error(R_target: np.ndarray, R: np.ndarray) -> tuple[float, float, float]:
    """Rotation vector (rad, base frame) of ``R_target R^T``: the angular error to close."""
    E = R_target @ R.T
    vx = 0.5 * (E[2, 1] - E[1, 2])
    vy = 0.5 * (E[0, 2] - E[2, 0])
    vz = 0.5 * (E[1, 0] - E[0, 1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    angle = math.atan2(s, c)
    if s > 1e-6 or c > 0.0:
        k = angle / s if s > 1e-12 else 1.0
        return vx * k, vy * k, vz * k
    # Half a turn: the axis is the column of (E + I) / 2 with the largest norm.
    B = 0.5 * (E + np.eye(3))
    i = int(np.argmax(np.diag(B)))
    axis = B[:, i] / math.sqrt(max(B[i, i], 1e-300))
    return tuple(float(a) * angle for a in axis)


def _clip_norm(x: float, y: float, z: float, limit: float):
    n = math.sqrt(x * x + y * y + z * z)
    if n > limit:
        k = limit / n
        return x * k, y * k, z * k
    return x, y, z


class SingularityAwareController:
    """Velocity controller that tracks a TCP target and never enters a singular band.

    ``robot``: a :class:`models.RobotParams`; ``dt`` (s): the control period;
    ``config``: a :class:`ControllerConfig`. Call :meth:`step` once per period.
    """

    def __init__(
        self, robot: RobotParams, dt: float = 0.002, config: ControllerConfig | None = None
    ):
        if not isinstance(robot, RobotParams):
            raise ValueError(f"robot must be a models.RobotParams, got {type(robot).__name__}")
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a finite number > 0 (s), got {dt!r}")
        config = ControllerConfig() if config is None else config
        if not isinstance(config, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {type(config).__name__}")
        self.robot, self.dt, self.config = robot, float(dt), config
        self._decoupled = config.task == "decoupled"
        tool = config.tcp_offset_matrix()
        self._tool_R, self._tool_p = tool[:3, :3], tool[:3, 3]
        self.kinematics = UrKinematics(robot, tool)
        self.bounds = JointBounds(
            robot, self.dt, math.radians(config.joint_margin_deg), config.speed_scale
        )
        self.barriers = BarrierSet(robot, config.barriers, self.dt, config.guards_q2_model)
        m = self.barriers.m
        self.qp = make_backend(config.solver, 6, m, config.qpsolvers_solver)
        rho2 = config.rot_weight_m**2
        self._w = np.array([[1.0], [1.0], [1.0], [rho2], [rho2], [rho2]])
        self._reg = config.damping * np.eye(6)
        self._G = np.zeros((m, 6))
        self._h = np.empty(m)
        self._q_min = np.array(robot.q_min) - _Q_TOL
        self._q_max = np.array(robot.q_max) + _Q_TOL
        self._smoother = (
            JerkLimiter(6, self.dt, robot.qdd_max, config.max_jerk) if config.smoothing else None
        )
        self.reset()

    # -- state ---------------------------------------------------------------------------
    def reset(self, qd0=None) -> None:
        """Forget the previous command; ``qd0`` (rad/s) seeds the acceleration bound."""
        self._qd_prev = np.zeros(6) if qd0 is None else self._check_vec(qd0, "qd0")
        self._seeded = qd0 is not None
        self._stopping = False
        self._info = None
        self.barriers.reset()
        if self._smoother is not None:
            self._smoother.reset(self._qd_prev)

    def stop(self) -> None:
        """From the next :meth:`step` on, decelerate to rest at the acceleration limits."""
        self._stopping = True

    def resume(self) -> None:
        """Leave the stop mode of :meth:`stop`; tracking restarts from the current command."""
        self._stopping = False

    @property
    def last_command(self) -> np.ndarray:
        """The last command returned by :meth:`step` (rad/s)."""
        return self._qd_prev.copy()

    # -- input checks --------------------------------------------------------------------
    @staticmethod
    def _check_vec(x, name: str) -> np.ndarray:
        try:
            arr = np.asarray(x, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be 6 numbers, got {type(x).__name__}") from exc
        if arr.shape != (6,):
            raise ValueError(f"{name} must have shape (6,), got {arr.shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
        return arr

    def _check_q(self, q) -> np.ndarray:
        q = self._check_vec(q, "q")
        if (q < self._q_min).any() or (q > self._q_max).any():
            raise ValueError(
                f"q is outside the joint limits of {self.robot.name}: {np.round(q, 6).tolist()}"
            )
        return q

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
        if qd_measured is not None:
            qd_meas = self._check_vec(qd_measured, "qd_measured")
            if not self._seeded:
                self._qd_prev = qd_meas
        self._seeded = True
        tgt = None if self._stopping else as_target(target, twist)
        qd_prev = self._qd_prev
        state = self.kinematics.evaluate(q, self._decoupled)
        lo, hi = self.bounds.compute(q, qd_prev)
        values, grads = self.barriers.margins(q)

        if tgt is None:
            qd = np.minimum(np.maximum(0.0, lo), hi)
            code = "stopped" if not qd.any() else "stopping"
            self._finish(qd, lo, hi, values, code, None, False, ())
            return qd.copy()

        v_des, J, e_pos, e_rot = self._task(state, tgt, q)
        WJ = J * self._w
        H = J.T @ WJ + self._reg
        f = -(WJ.T @ v_des)
        G, h = self._G, self._h
        inside = self.barriers.rows_at(
            q.tolist(), values, grads, qd_prev.tolist(), lambda: np.linalg.solve(H, -f), G, h
        )
        x = self.qp.solve(H, f, G, h, lo, hi)
        code = "tracking"
        # Accept only a finite solution inside the box (to the solver's tolerance) that meets
        # every barrier row; NaN fails the comparisons and so falls back too.
        if (
            x is not None
            and np.maximum(lo - x, x - hi).max() <= _BOX_TOL
            and ((G @ x - h).max() <= _ROW_TOL)
        ):
            qd = np.minimum(np.maximum(x, lo), hi)
        else:
            qd = np.minimum(np.maximum(0.0, lo), hi)
            code = "fallback"
        if self._smoother is not None:
            qd = self._smooth(qd, lo, hi, G, h)
        self._finish(qd, lo, hi, values, code, (e_pos, e_rot), True, inside)
        return qd.copy()

    def _smooth(self, qd, lo, hi, G, h) -> np.ndarray:
        """ruckig's jerk-limited step toward ``qd``, kept inside the box and the rows; where
        a hard bound cuts it, the bound wins and the jerk limit gives way for that step."""
        y = self._smoother(qd)
        if y is not None:
            clipped = np.minimum(np.maximum(y, lo), hi)
            if (G @ clipped - h).max() <= _ROW_TOL:
                if np.array_equal(clipped, y):
                    self._smoother.accept()
                    return y
                qd = clipped
        self._smoother.accept(qd, (qd - self._qd_prev) / self.dt)
        return qd

    def _finish(self, qd, lo, hi, values, code, errors, solved, inside) -> None:
        self._qd_prev = qd
        self._info = (qd, lo, hi, values, code, errors, solved, inside)

    def _task(self, state, tgt: Target, q: np.ndarray):
        """Desired task twist, task Jacobian and the TCP errors (m, rad)."""
        cfg = self.config
        R = state.R
        ex, ey, ez = rotation_error(tgt.rotation, R)
        dp = tgt.position - state.p
        e_pos = math.sqrt(float(dp @ dp))
        e_rot = math.sqrt(ex * ex + ey * ey + ez * ez)
        tw = tgt.twist
        if self._decoupled:
            B_goal = self._decoupled_goal(tgt, q, state)
            dp = B_goal - state.B
            # Feed-forward of B, to first order: the offset turns with the reference.
            r = B_goal - tgt.position
            v_ff = tw[:3] + np.cross(tw[3:], r)
            J = state.J_dec
        else:
            v_ff = tw[:3]
            J = state.J
        vx, vy, vz = _clip_norm(*(cfg.kp_pos * dp).tolist(), cfg.v_max)
        wx, wy, wz = _clip_norm(cfg.kp_rot * ex, cfg.kp_rot * ey, cfg.kp_rot * ez, cfg.w_max)
        v_des = np.array(
            (vx + v_ff[0], vy + v_ff[1], vz + v_ff[2], wx + tw[3], wy + tw[4], wz + tw[5])
        )
        return v_des, J, e_pos, e_rot

    def _decoupled_goal(self, tgt: Target, q: np.ndarray, state) -> np.ndarray:
        """Decoupling point B of the target pose, on the current shoulder and wrist branch.

        The flange target gives ``p5 = p_E - d6 z6``; q1 follows from ``p5 . n = d4`` (the
        branch nearest the current q1), then ``z4 = sign(sin q5) n x z6 / |n x z6|`` and
        ``B = p5 - d5 z4`` (the flange is ``B + d5 z4 + d6 z5``, DESIGN.md).
        """
        r = self.robot
        R_f = tgt.rotation @ self._tool_R.T
        z6 = R_f[:, 2]
        p5 = tgt.position - R_f @ self._tool_p - r.d6 * z6
        rho = math.hypot(p5[0], p5[1])
        q1 = float(q[0])
        if rho > r.d4:
            phi = math.atan2(p5[1], p5[0])
            alpha = math.asin(r.d4 / rho)
            candidates = (phi + alpha, phi + math.pi - alpha)
            q1 = min(candidates, key=lambda c: abs(math.remainder(c - float(q[0]), 2 * math.pi)))
        n = np.array((math.sin(q1), -math.cos(q1), 0.0))
        c = np.cross(n, z6)
        cn = math.sqrt(float(c @ c))
        if cn > 1e-6:
            z4 = (1.0 if math.sin(q[4]) >= 0.0 else -1.0) * c / cn
        else:  # wrist-singular target: keep the current joint-5 axis
            z4 = state.J[3:, 4]
        return p5 - r.d5 * z4

    # -- what happened -------------------------------------------------------------------
    @property
    def status(self) -> ControllerStatus:
        """What limited the last step (computed on demand, off the hot path)."""
        if self._info is None:
            return ControllerStatus()
        qd, lo, hi, values, code, errors, solved, inside = self._info
        from models.singularities import MARGIN_NAMES

        limited = self.bounds.active(qd, lo, hi)
        active = ()
        if solved:  # the rows of the last step are still in self._G, self._h
            slack = self._G @ qd - self._h
            active = tuple(n for n, s in zip(self.barriers.names, slack) if s >= -1e-9)
        if code == "tracking" and (limited or active):
            code = "limited"
        e_pos, e_rot = errors if isinstance(errors, tuple) else (0.0, 0.0)
        return ControllerStatus(
            code=code,
            limited_by=limited,
            active_barriers=active,
            inside=tuple(inside),
            solver=self.qp.name,
            iterations=self.qp.iterations,
            position_error_m=float(e_pos),
            rotation_error_rad=float(e_rot),
            margins={n: float(v) for n, v in zip(MARGIN_NAMES, values)},
        )
