"""The phases of the compiled step as separate compiled calls, for a benchmark's breakdown:
task (kinematics, pose error, desired twist), objective, bounds and barrier rows, the QP
solve, the acceptance check. They run on a detached copy of a controller's compiled state
(the controller itself is not changed), in the order of a step::

    phases = Phases(ctl)              # ctl: a SingularityAwareController, compiled path
    phases.task(q, T)                 # q (n,) rad, T (4, 4) target -> (-v_des (6,), J (6, n))
    phases.objective()                # -> (H (n, n), f (n,))
    phases.rows(q)                    # -> (lo (n,), hi (n,), G (m, n), h (m,)) rad/s
    phases.qp()                       # -> daqp's exit flag (1: optimal); solution phases.x
    phases.check()                    # -> whether the solution passes the acceptance check

Each call costs its kernel plus numba's dispatch of its arguments (about 0.3-0.6 us).
"""

from __future__ import annotations

import numpy as np

from spherify._jit import jit

from .daqp_c import qp_solve, qp_views
from .kernels_rows import barrier_rows, joint_bounds, needs_task_velocity, task_velocity
from .kernels_step import _task, accept, kinematics, kinematics_views, objective
from .layout import P_DECOUPLED
from .step import CompiledStep

__all__ = ["Phases"]

_NO_TWIST = np.zeros(6)


@jit
def _task_phase(q, T, S, P, W, ms):
    n = q.shape[0]
    J, p, R, B, z4 = kinematics_views(W, n)
    kinematics(q, P, P[P_DECOUPLED] != 0.0, p, R, J, B, z4)
    _task(q, T, _NO_TWIST, False, S[2 * n + 2 * ms :], P, W, n)


@jit
def _objective_phase(P, W, qp_f, n, m, ms):
    H, f = qp_views(qp_f, n, m)[:2]
    at = 6 * n + 51
    objective(W[: 6 * n], W[6 * n : 6 * n + 6], P, H, f, W[at + 4 * n + 4 * ms + n * (n + 1) : -n])


@jit
def _rows_phase(q, S, P, JP, SP, O, W, qp_f, m):
    n, ms = q.shape[0], SP.shape[0]
    H, f, G, bu, bl = qp_views(qp_f, n, m)[:5]
    lo, hi = bl[:n], bu[:n]
    qd_prev, sides, rows_on = S[:n], S[2 * n : 2 * n + ms], S[2 * n + ms : 2 * n + 2 * ms]
    joint_bounds(q, q, qd_prev, JP, P, lo, hi, O[:n], O[n : 2 * n])
    at = 6 * n + 51
    tv, scratch = W[at : at + n], W[at + n : at + 4 * n].reshape((3, n))
    on = W[at + 4 * n : at + 4 * n + 4 * ms].reshape((ms, 4))
    if needs_task_velocity(q, SP, sides):
        lu = W[at + 4 * n + 4 * ms : at + 4 * n + 4 * ms + n * (n + 1)].reshape((n, n + 1))
        task_velocity(H, f, tv, lu)
    barrier_rows(q, qd_prev, lo, hi, q, SP, P, JP, sides, rows_on, G, bu[n:], tv, scratch, on)


@jit
def _check_phase(SP, W, qp_f, n, m):
    H, f, G, bu, bl, x = qp_views(qp_f, n, m)[:6]
    ms = SP.shape[0]
    at = 6 * n + 51
    on = W[at + 4 * n : at + 4 * n + 4 * ms].reshape((ms, 4))
    return accept(x.copy(), bl[:n], bu[:n], G, bu[n:], on, SP)


class Phases:
    """The phases of ``ctl``'s compiled step (see the module docstring), on a copy of its
    state."""

    def __init__(self, ctl):
        if ctl.hot_path != "compiled" or ctl.robot.family.name != "ur":
            raise ValueError("Phases needs a UR controller on the compiled path (ctl.hot_path)")
        self._step = step = CompiledStep(ctl, attach=False)
        step.S[:] = ctl._compiled.S
        self.n, self.m, self.ms = step.n, step.qp.m, step.ms
        self._views = step.qp.views()
        self.x = self._views[5]
        self._ctl = ctl

    def sync(self) -> None:
        """Take the controller's present state (previous command, integrated command,
        barrier sides), e.g. after each of its steps, so the phases time that state."""
        self._step.S[:] = self._ctl._compiled.S

    def task(self, q, T):
        s = self._step
        _task_phase(q, T, s.S, s.P, s.W, self.ms)
        n = self.n
        return s.W[6 * n : 6 * n + 6], s.W[: 6 * n].reshape(6, n)

    def objective(self):
        s = self._step
        _objective_phase(s.P, s.W, s.qp.floats, self.n, self.m, self.ms)
        return self._views[0], self._views[1]

    def rows(self, q):
        s = self._step
        _rows_phase(q, s.S, s.P, s.JP, s.SP, s.O, s.W, s.qp.floats, self.m)
        H, f, G, bu, bl = self._views[:5]
        return bl[: self.n], bu[: self.n], G, bu[self.n :]

    def qp(self) -> int:
        return int(qp_solve(False, self._step.qp.ints, self._step.qp.work))

    def check(self) -> bool:
        s = self._step
        return bool(_check_phase(s.SP, s.W, s.qp.floats, self.n, self.m))
