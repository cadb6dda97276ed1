"""``ArmController``: the singularity-aware QP velocity controller for a redundant 7-DoF arm.

Each ``step(q, target)`` solves, for the joint velocity command ``qd`` (n,) rad/s,

    min  1/2 |J qd - v_des|^2_W + 1/2 w_p |N (qd - qd_p)|^2 + 1/2 damping |qd|^2
    s.t. lo <= qd <= hi          (joint position / velocity / acceleration, joint_bounds)
         G qd <= h               (the decoupled model's sets, arm_barriers)

with ``J`` (6, n) the TCP Jacobian, ``v_des`` the target's feed-forward twist plus a
proportional correction of the pose error (as :class:`SingularityAwareController`), and the
posture task in the null space of ``J``: ``N = I - J^+ J = n n^T`` (J has rank 6, so its
null space is the line of the unit vector ``n``) projects onto the self-motion, and
``qd_p = posture_gain (q_posture - q)``, rate-limited, pulls toward a rest posture without
disturbing the TCP (redundancy resolution inside the same QP). A failed solve or
a solution that breaks a bound gives the maximal deceleration within the bounds.
"""

from __future__ import annotations

import math

import numpy as np
from spherify.models.arm import ArmParams
from spherify.models.chain_kinematics import ChainKinematics

from .arm_barriers import ArmBarrierSet
from .base import VelocityController
from .config import ControllerConfig
from .controller import _clip_norm, _rotation_vector
from .joint_bounds import JointBounds
from .qp import make_backend
from .qp.base import INF
from .smoothing import JerkLimiter
from .status import ControllerStatus
from .target import parse_target

__all__ = ["ArmController"]

_Q_TOL = 1e-6  # rad: measured q may sit this far outside the limits before it is an error
_BOX_TOL = 1e-7  # rad/s: solver tolerance accepted on the box before clipping
_ROW_TOL = 1e-7


def _null_vector(J: np.ndarray, minors: np.ndarray) -> np.ndarray:
    """Unit vector spanning the null space of a rank-6 (6, 7) ``J``: the generalised cross
    product of its rows, ``n_i = (-1)^i det(J without column i)`` (zero if J lost rank)."""
    n = np.linalg.det(J[:, minors].transpose(1, 0, 2)) * _SIGNS
    norm = math.sqrt(float(n @ n))
    return n / norm if norm > 0.0 else n


_SIGNS = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0])


class ArmController(VelocityController):
    """Velocity controller of a Panda-type 7-DoF arm that tracks a TCP target, never enters
    a band of the decoupled sets and resolves the redundancy with a posture task.

    ``arm``: a :class:`models.ArmParams` with the Panda's structure (``models.PANDA``);
    ``dt`` (s): the control period; ``config``: a :class:`ControllerConfig` (task "tcp";
    the UR-only q2 barrier must stay off). ``posture`` (n,) rad: the rest posture (default:
    the configuration of the first step after :meth:`reset`); ``posture_gain`` (1/s) and
    ``posture_weight`` (m^2/rad^2, against the TCP task's unit weight) shape its pull.
    """

    def __init__(
        self,
        arm: ArmParams,
        dt: float = 0.002,
        config: ControllerConfig | None = None,
        *,
        posture=None,
        posture_gain: float = 2.0,
        posture_weight: float = 0.05,
    ):
        if not isinstance(arm, ArmParams):
            raise ValueError(f"arm must be a models.ArmParams, got {type(arm).__name__}")
        dt, config = self._checked_settings(dt, config)
        if config.task != "tcp":
            raise ValueError(f"config.task must be 'tcp' for a 7-DoF arm, got {config.task!r}")
        if config.barriers.q2_model:
            raise ValueError("config.barriers.q2_model is a UR set: leave it None or False")
        for name, value in (("posture_gain", posture_gain), ("posture_weight", posture_weight)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        self.robot = self.arm = arm
        self.dt, self.config, self.n = dt, config, arm.dof
        self.barriers = ArmBarrierSet(arm, config.barriers, self.dt)  # checks the structure
        self.kinematics = ChainKinematics(arm, config.tcp_offset_matrix())
        self.bounds = JointBounds(
            arm, self.dt, math.radians(config.joint_margin_deg), config.speed_scale
        )
        self.qp = make_backend(config.solver, self.n, self.barriers.m, config.qpsolvers_solver)
        self.posture_gain, self.posture_weight = float(posture_gain), float(posture_weight)
        self._half_v = 0.5 * np.array(self.bounds.v_max)
        self._half_a_dt = 0.5 * np.array(arm.qdd_max) * self.dt
        rho2 = config.rot_weight_m**2
        self._w = np.array([1.0, 1.0, 1.0, rho2, rho2, rho2])
        self._reg = config.damping * np.eye(self.n)
        # Column indices of the 6 x 6 minors of J (column i left out of row i).
        self._minors = np.array([[c for c in range(self.n) if c != i] for i in range(self.n)])
        self._q_min = np.array(arm.q_min) - _Q_TOL
        self._q_max = np.array(arm.q_max) + _Q_TOL
        self._posture_fixed = None if posture is None else self._check_q(posture, "posture")
        self._smoother = (
            JerkLimiter(self.n, self.dt, arm.qdd_max, config.max_jerk) if config.smoothing else None
        )
        self.reset()

    # -- state ---------------------------------------------------------------------------
    def reset(self, qd0=None) -> None:
        """Forget the previous command; ``qd0`` (rad/s) seeds the acceleration bound."""
        self._qd_prev = np.zeros(self.n) if qd0 is None else self._check_vec(qd0, "qd0")
        self._seeded = qd0 is not None
        self._stopping = False
        self._info = None
        self.posture = self._posture_fixed
        self.barriers.reset()
        if self._smoother is not None:
            self._smoother.reset(self._qd_prev)

    def set_posture(self, q) -> None:
        """Rest posture (n,) rad of the null-space task from now on (until :meth:`reset`)."""
        self.posture = self._check_q(q, "posture")

    # -- input checks --------------------------------------------------------------------
    def _check_vec(self, x, name: str) -> np.ndarray:
        try:
            arr = np.array(x, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be {self.n} numbers, got {type(x).__name__}") from exc
        if arr.shape != (self.n,):
            raise ValueError(f"{name} must have shape ({self.n},), got {arr.shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
        return arr

    def _check_q(self, q, name: str = "q") -> np.ndarray:
        q = self._check_vec(q, name)
        if ((q < self._q_min) | (q > self._q_max)).any():
            raise ValueError(
                f"{name} is outside the joint limits of {self.arm.name}: {np.round(q, 6).tolist()}"
            )
        return q

    # -- the control step ----------------------------------------------------------------
    def step(self, q, target, qd_measured=None, twist=None) -> np.ndarray:
        """Joint velocity command (n,) rad/s for the next period.

        ``q`` (n,) rad: measured joint angles; ``target``: TCP pose (4x4, a ``(position,
        quaternion_wxyz)`` pair or a :class:`Target`); ``twist`` (6,) [m/s; rad/s]: optional
        feed-forward; ``qd_measured`` (n,) rad/s seeds the acceleration bound on the first
        step after :meth:`reset`.
        """
        q = self._check_q(q)
        self._seed(qd_measured)
        if self.posture is None:
            self.posture = q.copy()
        goal = None if self._stopping else parse_target(target, twist)
        lo, hi = (np.array(b) for b in self.bounds.compute(q.tolist(), self._qd_prev.tolist()))
        if goal is None:
            qd = np.clip(0.0, lo, hi)
            code = "stopped" if not qd.any() else "stopping"
            values = self.barriers.margins(q)[0]
            self._finish(qd, lo, hi, values, code, None, None, ())
            return qd.copy()

        J, v_des, errors = self._task(q, goal)
        H, f = self._objective(q, J, v_des)
        G, h, inside, values = self.barriers.rows(q, self._qd_prev, lambda: np.linalg.solve(H, -f))
        x = self.qp.solve(H, f, G, np.minimum(h, INF), lo, hi)
        qd = None if x is None else self._accept(x, lo, hi, G, h)
        code = "tracking"
        if qd is None:
            code, qd = "fallback", np.clip(0.0, lo, hi)
        if self._smoother is not None:
            qd = self._smoother.step_within(qd, lo, hi, G, h, self._qd_prev, _ROW_TOL)
        self._finish(qd, lo, hi, values, code, errors, (G, h), inside)
        return qd.copy()

    def _task(self, q: np.ndarray, goal: tuple):
        """TCP Jacobian (6, n), desired twist (6,) and the TCP errors for ``goal``."""
        cfg = self.config
        p, R, J = self.kinematics.floats(q.tolist())
        tp, tR, tw = goal
        # E = R_target R^T: entry (i, j) = row i of R_target . row j of R.
        R_rows = (R[0:3], R[3:6], R[6:9])
        E = [
            [a[0] * b[0] + a[1] * b[1] + a[2] * b[2] for b in R_rows]
            for a in (tR[0:3], tR[3:6], tR[6:9])
        ]
        ex, ey, ez = _rotation_vector(E)  # of R_target R^T
        dx, dy, dz = tp[0] - p[0], tp[1] - p[1], tp[2] - p[2]
        errors = ((dx, dy, dz), math.sqrt(ex * ex + ey * ey + ez * ez))
        k = cfg.kp_pos
        v = _clip_norm(k * dx, k * dy, k * dz, cfg.v_max)
        k = cfg.kp_rot
        w = _clip_norm(k * ex, k * ey, k * ez, cfg.w_max)
        v_des = np.array([*v, *w])
        if tw is not None:
            v_des += tw
        return np.array(J), v_des, errors

    def _objective(self, q: np.ndarray, J: np.ndarray, v_des: np.ndarray):
        """``H`` (n, n) and ``f`` (n,) of the TCP task, the null-space posture task and the
        damping."""
        WJ = self._w[:, None] * J
        H = J.T @ WJ + self._reg
        f = -(WJ.T @ v_des)
        if self.posture_weight > 0.0:
            n = _null_vector(J, self._minors)
            s = self._posture_speed(q, n)
            w = self.posture_weight
            H += w * np.outer(n, n)  # N = n n^T: J has rank 6, its null space is a line
            f -= (w * s) * n
        return H, f

    def _posture_speed(self, q: np.ndarray, n: np.ndarray) -> float:
        """Speed (rad/s) of the self-motion ``s n`` toward the posture: ``n . posture_gain
        (q_p - q)``, cut so that ``s n`` stays within half the speed limits and changes
        from the previous command's self-motion by at most half the acceleration bound, so
        the box keeps it in the null space."""
        s = self.posture_gain * float(n @ (self.posture - q))
        an = np.abs(n)
        s_max = 1.0 / float(np.max(an / self._half_v))
        s = max(-s_max, min(s_max, s))
        s_prev = float(n @ self._qd_prev)
        ds_max = 1.0 / float(np.max(an / self._half_a_dt))
        return s_prev + max(-ds_max, min(ds_max, s - s_prev))

    def _accept(self, x, lo, hi, G, h) -> np.ndarray | None:
        """``x`` clipped into the box, or ``None`` unless it is finite, inside the box to the
        solver's tolerance and meets every barrier row."""
        if not np.isfinite(x).all():
            return None
        if (lo - x > _BOX_TOL).any() or (x - hi > _BOX_TOL).any():
            return None
        qd = np.clip(x, lo, hi)
        on = np.isfinite(h)
        if on.any() and (G[on] @ qd - h[on] > _ROW_TOL).any():
            return None
        return qd

    def _finish(self, qd, lo, hi, values, code, errors, rows, inside) -> None:
        self._qd_prev = np.asarray(qd, dtype=float)
        self._info = (self._qd_prev, lo, hi, values, code, errors, rows, inside)

    # -- what happened -------------------------------------------------------------------
    @property
    def status(self) -> ControllerStatus:
        """What limited the last step (computed on demand, off the hot path)."""
        if self._info is None:
            return ControllerStatus()
        qd, lo, hi, values, code, errors, rows, inside = self._info
        return self._make_status(qd, lo, hi, code, errors, rows, inside, values)
