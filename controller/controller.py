"""``SingularityAwareController``: QP differential IK with closed-form singularity barriers,
one implementation for every arm (n joints; the arm's family supplies the mathematics).

Each ``step(q, target)`` solves, for the joint velocity command ``qd`` (rad/s),

    min  1/2 |J qd - v_des|^2_W + 1/2 damping |qd|^2  [+ the posture task, n = 7]
    s.t. lo <= qd <= hi                 (joint position / velocity / acceleration, joint_bounds)
         G qd <= h                      (singularity barriers, barriers)

where ``J`` and ``v_des`` come from the task (:mod:`controller.tasks`: "tcp" for every
family, "decoupled" for the UR family, paper Eq. 10). The solution is checked against every
bound and row; a failed solve or check gives the maximal deceleration within the bounds.

The step works on Python floats and builds numpy arrays only for the QP (a numpy call costs
about a microsecond, a float operation tens of nanoseconds).
"""

from __future__ import annotations

import math
import struct

import numpy as np

from spherify.models.dh import DHFloatKinematics
from spherify.models.robots import RobotParams

from .barriers import BarrierSet
from .compiled import make_compiled_step
from .config import ControllerConfig
from .joint_bounds import JointBounds
from .qp import make_backend
from .smoothing import JerkLimiter
from .status import ControllerStatus, StatusCode
from .target import parse_target
from .tasks import PostureTask, make_task

__all__ = ["SingularityAwareController"]

_Q_TOL = 1e-6  # rad: q may sit this far outside the limits as it is
_Q_CLIP = 0.02  # rad: a measured q this far outside the limits is clipped, farther an error
_BOX_TOL = 1e-6  # rad/s: the solvers' primal tolerance, accepted on the box before clipping
_ROW_TOL = 1e-6  # rad/s (the rows are scaled as joint-space speeds times |grad|)
# The codes as module constants: an Enum member lookup costs more than a global's.
_TRACKING, _FALLBACK = StatusCode.TRACKING, StatusCode.FALLBACK
_STOPPED, _STOPPING = StatusCode.STOPPED, StatusCode.STOPPING


def _number(value, name: str, *, minimum: float = 0.0, strict: bool = False) -> float:
    """``value`` as a finite float >= ``minimum`` (> with ``strict``), or a ValueError."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if ok and math.isfinite(value) and (value > minimum if strict else value >= minimum):
        return float(value)
    relation = ">" if strict else ">="
    raise ValueError(f"{name} must be a finite number {relation} {minimum:g}, got {value!r}")


class SingularityAwareController:
    """Velocity controller that tracks a TCP target and never enters a singular band.

    ``robot``: a :class:`models.RobotParams` of a known family; ``dt`` (s): the control
    period; ``config``: a :class:`ControllerConfig` (its task must be one of
    ``robot.family.tasks``). For a 7-joint arm a posture task resolves the redundancy:
    ``posture`` (n,) rad, the rest posture (default: the configuration of the first step
    after :meth:`reset`); ``posture_gain`` (1/s) and ``posture_weight`` (m^2/rad^2, against
    the TCP task's unit weight) shape its pull. ``calibration``: the arm's calibrated DH
    table (same joints), used for tracking while the singular sets stay ``robot``'s nominal
    closed forms. ``hot_path``: "auto" (the compiled step where it serves this
    configuration, see :attr:`hot_path`), "compiled" (an error where it cannot) or
    "python" (the reference implementation). Call :meth:`step` once per period.
    """

    def __init__(
        self,
        robot: RobotParams,
        dt: float = 0.002,
        config: ControllerConfig | None = None,
        *,
        posture=None,
        posture_gain: float = 2.0,
        posture_weight: float = 0.05,
        calibration: RobotParams | None = None,
        hot_path: str = "auto",
    ):
        if not isinstance(robot, RobotParams):
            raise ValueError(f"robot must be a models.RobotParams, got {type(robot).__name__}")
        dt = _number(dt, "dt (s)", strict=True)
        config = ControllerConfig() if config is None else config
        if not isinstance(config, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {type(config).__name__}")
        family = robot.family
        if config.task not in family.tasks:
            raise ValueError(
                f"config.task must be one of {family.tasks} for {robot.name}, got {config.task!r}"
            )
        self.robot, self.dt, self.config, self.n = robot, dt, config, robot.dof
        n = self.n
        self.kinematics = self._tracking_kinematics(robot, calibration, config)
        self.task = make_task(config.task, self.kinematics, config, robot)
        self.bounds = JointBounds(
            robot, dt, math.radians(config.joint_margin_deg), config.speed_scale
        )
        self._speed_scale = config.speed_scale
        self.barriers = BarrierSet(robot, config.barriers, dt, config.guards_q2_model)
        self.qp = make_backend(config.solver, n, self.barriers.m, config.qpsolvers_solver)
        self.posture_task = None
        if n > 6:
            self.posture_task = PostureTask(
                n,
                self.bounds.v_max,
                robot.qdd_max,
                dt,
                _number(posture_gain, "posture_gain"),
                _number(posture_weight, "posture_weight"),
            )
        rho2 = config.rot_weight_m**2
        # The task weight W = diag(1, 1, 1, rho2, rho2, rho2), as a full (6, n) factor for J.
        self._w = np.repeat([[1.0], [1.0], [1.0], [rho2], [rho2], [rho2]], n, axis=1)
        self._reg = config.damping * np.eye(n)
        # QP data, rewritten in place each step: the task Jacobian J (6, n) and -v_des (6,)
        # share one buffer (one copy from Python floats); H = J^T W J + reg, f = -(W J)^T v.
        # The transposed views are made once (a view costs as much as a small product).
        self._Jv = np.empty(6 * n + 6)
        self._J, self._neg_v = self._Jv[: 6 * n].reshape(6, n), self._Jv[6 * n :]
        self._pack_Jv = struct.Struct(f"{6 * n + 6}d").pack_into
        self._WJ = np.empty((6, n))
        self._JT, self._WJT = self._J.T, self._WJ.T
        self._H, self._f = np.empty((n, n)), np.empty(n)
        self._q_min = tuple(v - _Q_TOL for v in robot.q_min)
        self._q_max = tuple(v + _Q_TOL for v in robot.q_max)
        self._posture_fixed = None if posture is None else self._check_q(posture, "posture")
        self._max_lead, self._lookahead = config.max_command_lead_rad, config.task_lookahead_s
        self._brake_H, self._zeros = np.eye(n), np.zeros(n)
        self._events: list = []
        self._smoother = (
            JerkLimiter(n, dt, robot.qdd_max, config.max_jerk) if config.smoothing else None
        )
        self._compiled = None
        self.reset()
        self._compiled = make_compiled_step(self, hot_path)
        if self._compiled is not None:
            self.step = self._compiled.step  # the instance's step: no dispatch per call

    @property
    def hot_path(self) -> str:
        """ "compiled" where the step is one compiled call (numba, no ``SPHERIFY_NO_JIT=1``;
        the UR and Panda families, daqp, no smoothing: :mod:`controller.compiled`), else
        "python"."""
        return "python" if self._compiled is None else "compiled"

    @property
    def qp(self):
        """The Python step's QP backend; setting one moves onto the Python path, state kept."""
        return self._qp

    @qp.setter
    def qp(self, backend) -> None:
        if getattr(self, "_compiled", None) is not None:
            self._compiled.hand_over()
            self._compiled = None
            del self.step
        self._qp = backend

    @staticmethod
    def _tracking_kinematics(robot: RobotParams, calibration, config: ControllerConfig):
        """The float kinematics the task tracks with: the family's of ``robot``, or of its
        ``calibration`` (the generic DH chain where the calibrated table has lost the
        family's structure, for the "tcp" task)."""
        tcp = config.tcp_offset_matrix()
        if calibration is None:
            return robot.family.float_kinematics(robot, tcp)
        if not isinstance(calibration, RobotParams) or calibration.dof != robot.dof:
            raise ValueError(f"calibration must be a RobotParams with {robot.dof} joints")
        try:
            return calibration.family.float_kinematics(calibration, tcp)
        except ValueError:
            if config.task != "tcp":
                raise ValueError(
                    "a calibration without the family's structure takes the 'tcp' task only"
                ) from None
            return DHFloatKinematics(calibration, tcp)

    # -- state ---------------------------------------------------------------------------
    def reset(self, qd0=None) -> None:
        """Forget the previous command; ``qd0`` (rad/s) seeds the acceleration bound."""
        self._qd_prev = [0.0] * self.n if qd0 is None else self._check_vec(qd0, "qd0")
        self._seeded = qd0 is not None
        self._stopping = False
        self._info = None
        self._q_ref = None
        self.task.unwinding = False
        self.posture = self._posture_fixed
        self.barriers.reset()
        if self._smoother is not None:
            self._smoother.reset(self._qd_prev)
        if self._compiled is not None:
            self._compiled.reset(None if qd0 is None else self._qd_prev)

    def seed_command(self, qd, q=None) -> None:
        """Make ``qd`` (n,) rad/s, e.g. what was really sent or measured, the previous
        command of the acceleration bound (clipped into the speed limits), keeping the
        barriers' sides (unlike :meth:`reset`); ``q`` (n,) rad re-anchors the integrated
        command the barriers guard (to the measured angles after a pause)."""
        qd = self._check_vec(qd, "qd")
        self._qd_prev = [max(-v, min(v, x)) for x, v in zip(qd, self.bounds.v_max)]
        if q is not None:
            self._q_ref = self._check_vec(q, "q")
        if self._smoother is not None:
            self._smoother.reset(self._qd_prev)
        if self._compiled is not None:
            self._compiled.seed_command(self._qd_prev, None if q is None else self._q_ref)

    def set_speed_scale(self, scale: float) -> None:
        """Use ``scale`` (0, 1] of the robot's speed limits from the next step on (a UR's
        speed slider or safety scaling); the acceleration limits stay."""
        scale = _number(scale, "scale", strict=True)
        if scale > 1.0:
            raise ValueError(f"scale must be in (0, 1], got {scale!r}")
        if scale != self._speed_scale:
            margin = math.radians(self.config.joint_margin_deg)
            self.bounds = JointBounds(self.robot, self.dt, margin, scale)
            self._speed_scale = scale
            if self._compiled is not None:
                self._compiled.update_parameters()

    def set_posture(self, q) -> None:
        """Rest posture (n,) rad of the null-space task from now on (until :meth:`reset`)."""
        if self.posture_task is None:
            raise ValueError(f"{self.robot.name} has no null space: set_posture needs n = 7")
        self.posture = self._check_q(q, "posture")
        if self._compiled is not None:
            self._compiled.set_posture(self.posture)

    def stop(self) -> None:
        """From the next ``step`` on, decelerate to rest at the acceleration limits."""
        self._stopping = True
        if self._compiled is not None:
            self._compiled.set_stopping(True)

    def resume(self) -> None:
        """Leave the stop mode of :meth:`stop`; tracking restarts from the current command."""
        self._stopping = False
        if self._compiled is not None:
            self._compiled.set_stopping(False)

    @property
    def last_command(self) -> np.ndarray:
        """The last command returned by ``step`` (rad/s)."""
        if self._compiled is not None:
            return self._compiled.last_command
        return np.array(self._qd_prev, dtype=float)

    # -- input checks --------------------------------------------------------------------
    def _check_vec(self, x, name: str) -> list:
        """``x`` as n finite floats, or a ValueError naming ``name``."""
        n = self.n
        try:
            arr = np.asarray(x, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be {n} numbers, got {type(x).__name__}") from exc
        if arr.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
        values = arr.tolist()
        # A finite sum means finite entries; an overflowing one is checked entry by entry.
        if not math.isfinite(sum(values)) and not np.isfinite(arr).all():
            raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
        return values

    def _check_q(self, q, name: str = "q", clip: bool = False) -> list:
        """``q`` as n floats inside the joint limits (to 1e-6 rad), or a ValueError. With
        ``clip`` (a measurement), angles up to ``_Q_CLIP`` outside the limits (noise, a
        joint's overshoot) are clipped into them (event "q_outside_limits")."""
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is not None and arr.shape == (self.n,):
            values = arr.tolist()
            for x, a, b in zip(values, self._q_min, self._q_max):
                if not a <= x <= b:  # NaN fails too
                    break
            else:
                return values  # inside the limits, so finite
        values = self._check_vec(q, name)  # the shape and finiteness errors come first
        lo, hi = self.robot.q_min, self.robot.q_max
        if clip and all(a - _Q_CLIP <= x <= b + _Q_CLIP for x, a, b in zip(values, lo, hi)):
            self._events.append("q_outside_limits")
            return [min(max(x, a), b) for x, a, b in zip(values, lo, hi)]
        raise ValueError(
            f"{name} is outside the joint limits of {self.robot.name}: "
            f"{np.round(np.array(values), 6).tolist()}"
        )

    def _seed(self, qd_measured) -> None:
        """After a reset, the measured joint speeds clipped into the speed limits (event
        "qd_measured_clipped") become the previous command of the acceleration bound."""
        if qd_measured is not None:
            qd_meas = self._check_vec(qd_measured, "qd_measured")
            if not self._seeded:
                clipped = [max(-v, min(v, x)) for x, v in zip(qd_meas, self.bounds.v_max)]
                if clipped != qd_meas:
                    self._events.append("qd_measured_clipped")
                self._qd_prev = clipped
        self._seeded = True

    def step(self, q, target, qd_measured=None, twist=None) -> np.ndarray:
        """Joint velocity command (n,) rad/s for the next period.

        ``q`` (n,) rad: measured joint angles. ``target``: TCP pose in the base frame, a
        4x4 matrix, a ``(position, quaternion_wxyz)`` pair or a :class:`Target`; ``twist``
        (6,) [m/s; rad/s]: optional feed-forward of the reference. ``qd_measured`` (n,)
        rad/s: seeds the acceleration bound on the first step after :meth:`reset`, clipped
        into the speed limits; afterwards the previous command is the reference (the limit
        applies to the command sequence the robot receives).

        The barriers guard both ``q`` and the integrated command (where a lagging plant is
        going; kept within ``config.max_command_lead_rad`` of ``q``). A failed solve (no
        answer, an exception, a malformed or out-of-bounds answer) gives, in order: the same
        QP with the ways out of the thresholds relaxed, the least-speed command that keeps
        every row, and the previous command scaled down within the box.
        """
        self._events = []
        q = self._check_q(q, clip=True)
        self._seed(qd_measured)
        if self.posture is None and self.posture_task is not None:
            self.posture = q
        goal = None if self._stopping else parse_target(target, twist)
        qd_prev = self._qd_prev
        q_ref = self._lead(q)
        lo, hi = self.bounds.compute(q, qd_prev, q_ref)

        if goal is None:
            qd = [min(max(0.0, a), b) for a, b in zip(lo, hi)]
            code = _STOPPED if not any(qd) else _STOPPING
            self._finish(q, qd, lo, hi, code, None, False, ())
            return np.array(qd)

        la = self._lookahead  # the task where a lagging plant heads (config.task_lookahead_s)
        q_task = q if la == 0.0 else [x + la * v for x, v in zip(q, qd_prev)]
        neg_v, J, errors = self.task.evaluate(q_task, goal)
        if self.task.unwinding:
            self._events.append("unwinding")
        H, f = self._objective(J, neg_v, q)
        G, h, inside, same_G = self.barriers.rows(q, qd_prev, self._task_velocity, lo, hi, q_ref)
        x = self._solve(H, f, G, h, lo, hi, same_G)
        code = _TRACKING
        if x is None:
            code = _FALLBACK
            x = self._fallback(H, f, G, h, lo, hi)
        qd = x.tolist()
        if self._smoother is not None:
            x = self._smoother.step_within(
                x, np.array(lo), np.array(hi), G, np.array(h), self._qd_prev, _ROW_TOL
            )
            qd = x.tolist()
        self._finish(q, qd, lo, hi, code, errors, True, inside)
        return x

    def _lead(self, q: list) -> list:
        """The integrated command (rad) before this step, advanced by the last command and
        kept within ``max_command_lead_rad`` of the measured ``q``; ``q`` after a reset."""
        ref, lead, dt = self._q_ref, self._max_lead, self.dt
        if ref is None:
            ref = list(q)
        else:
            ref = [r + v * dt for r, v in zip(ref, self._qd_prev)]
            ref = [x + (lead if r - x > lead else (-lead if x - r > lead else r - x))
                   for r, x in zip(ref, q)]  # fmt: skip
        self._q_ref = ref
        return ref

    def _solve(self, H, f, G, h, lo, hi, same_G) -> np.ndarray | None:
        """The backend's answer accepted by :meth:`_accept`, or None (with the reason in the
        step's events) when it gave none, raised, or gave a malformed one."""
        try:
            x = self.qp.solve(H, f, G, h, lo, hi, same_G)
        except Exception:  # a backend fault is a failed solve, never an exception of step
            self._events.append("solver_error")
            return None
        if x is None:
            return None
        if not isinstance(x, np.ndarray) or x.shape != (self.n,):
            self._events.append("solver_malformed")
            return None
        return x if self._accept(x, lo, hi) is not None else None

    def _fallback(self, H, f, G, h, lo, hi) -> np.ndarray:
        """The command of a step whose QP failed (see :meth:`step`)."""
        for alpha in (0.5, 0.25, 0.0):  # two thresholds whose ways out conflict
            if not self.barriers.relax_escapes(alpha):
                break
            self._events.append(f"escape_relaxed_{alpha:g}")
            x = self._solve(H, f, G, h, lo, hi, True)
            if x is not None:
                return x
        # The stop that keeps every row: the least-speed command within the box and rows.
        x = self._solve(self._brake_H, self._zeros, G, h, lo, hi, True)
        if x is not None:
            self._events.append("brake_qp")
            return x
        self._events.append("brake_scaled")
        return np.array(self._scaled_stop(lo, hi))

    def _scaled_stop(self, lo: list, hi: list) -> list:
        """The previous command scaled down as far as the box allows (its direction, and so
        the rates of every distance, kept), or each joint braked within the box where no
        common scale fits."""
        a, b = 0.0, 1.0
        for p, lo_j, hi_j in zip(self._qd_prev, lo, hi):
            if p > 0.0:
                a, b = max(a, lo_j / p), min(b, hi_j / p)
            elif p < 0.0:
                a, b = max(a, hi_j / p), min(b, lo_j / p)
            elif not lo_j <= 0.0 <= hi_j:
                a, b = 1.0, 0.0
        if a <= b:
            return [a * p for p in self._qd_prev]
        return [min(max(0.0, x), y) for x, y in zip(lo, hi)]

    def _objective(self, J: list, neg_v: tuple, q: list):
        """``H = J^T W J + damping I`` (n, n) and ``f = -(W J)^T v_des`` (n,), from the task
        Jacobian (6 n floats, row-major) and ``-v_des`` (6 floats), in the reused buffers;
        plus the posture task of a 7-joint arm."""
        self._pack_Jv(self._Jv, 0, *J, *neg_v)
        WJ, H, f = self._WJ, self._H, self._f
        np.multiply(self._J, self._w, out=WJ)
        self._JT.dot(WJ, out=H)  # ndarray.dot: the same BLAS product as @, less overhead
        H += self._reg
        self._WJT.dot(self._neg_v, out=f)
        if self.posture_task is not None and self.posture_task.weight > 0.0:
            self.posture_task.add(H, f, self._J, q, self.posture, self._qd_prev)
        return H, f

    def _task_velocity(self) -> np.ndarray:
        """The unconstrained task velocity (rad/s) of this step's ``H`` and ``f``."""
        return np.linalg.solve(self._H, -self._f)

    def _accept(self, x: np.ndarray, lo: list, hi: list) -> list | None:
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
        # Rows that are off hold for any x inside the box. An angle set's row has one entry,
        # +-1: its product is exact in floats; the others take numpy's, as the solvers' do.
        Gx = None
        for k, row, bound, joint in self.barriers.on:
            if joint is not None:
                gx = row[joint] * xs[joint]
            else:
                if Gx is None:
                    Gx = self.barriers.G.dot(x).tolist()
                gx = Gx[k]
            if not gx - bound <= _ROW_TOL:
                return None
        if qd != xs:
            x[:] = qd
        return qd

    def _finish(self, q, qd, lo, hi, code, errors, solved, inside) -> None:
        self._qd_prev = qd
        self._info = (q, qd, lo, hi, code, errors, solved, inside, tuple(self._events))

    # -- what happened -------------------------------------------------------------------
    @property
    def status(self) -> ControllerStatus:
        """What limited the last step (computed on demand, off the hot path)."""
        if self._compiled is not None:
            self._compiled.sync()
        if self._info is None:
            return ControllerStatus()
        q, qd, lo, hi, code, errors, solved, inside, events = self._info
        limited = self.bounds.active(qd, lo, hi)
        active = ()
        if solved:  # the last step's rows are still in the barrier set
            b = self.barriers
            slack = b.G @ np.asarray(qd, dtype=float) - np.asarray(b.h, dtype=float)
            active = tuple(b.names[i] for i, s in enumerate(slack[: len(b.names)]) if s >= -1e-9)
        if code == StatusCode.TRACKING and (limited or active):
            code = StatusCode.LIMITED
        e_pos, e_rot = 0.0, 0.0
        if errors is not None:
            e_pos, e_rot = math.sqrt(sum(v * v for v in errors[0])), errors[1]
        return ControllerStatus(
            code=code,
            limited_by=limited,
            active_barriers=active,
            inside=tuple(inside),
            solver=self.qp.name,
            iterations=self.qp.iterations,
            position_error_m=float(e_pos),
            rotation_error_rad=float(e_rot),
            margins=self.barriers.distances(q),
            events=events,
        )
