"""``BatchController``: N independent arms of one robot and configuration stepped in one
compiled call (N configurations and N targets in, N commands out), each arm with the state,
QP and status of its own :class:`SingularityAwareController`.

Each arm is a full controller on the compiled path whose arrays live in one row of the
batch's stacked arrays; :meth:`BatchController.step` runs the same per-arm kernel over the
rows, so arm ``i``'s commands and ``arms[i].status`` are those its controller would give
stepped alone.
"""

from __future__ import annotations

import numpy as np

from spherify._jit import jit

from ..config import ControllerConfig
from .daqp_c import DaqpBuffers
from .kernels_step import step_kernel
from .layout import O_CODE

__all__ = ["BatchController"]


@jit
def _batch_kernel(Q, T, S, P, JP, SP, O, W, QF, QI, WORK, out):
    """Step every arm; the first arm whose input was refused, or -1."""
    n, no_twist = Q.shape[1], np.zeros(6)
    for a in range(Q.shape[0]):
        qd = step_kernel(
            Q[a], T[a], no_twist, False, Q[a], False, S[a], P[a], JP[a], SP[a], O[a], W[a],
            QF[a], QI[a], WORK[a],
        )  # fmt: skip
        if qd.shape[0] != n:
            return a
        out[a] = qd
    return -1


class BatchController:
    """``n_arms`` controllers of ``robot`` with period ``dt`` (s) and ``config`` on the
    compiled path (the UR family, daqp, no smoothing), stepped together (no feed-forward
    twists, no measured speeds). ``arms[i]``: arm
    i's :class:`SingularityAwareController` (its ``status``, ``reset``, ``stop``, ...)."""

    def __init__(self, robot, n_arms: int, dt: float = 0.002, config=None):
        from ..controller import SingularityAwareController

        if isinstance(n_arms, bool) or not isinstance(n_arms, int) or n_arms < 1:
            raise ValueError(f"n_arms must be an integer >= 1, got {n_arms!r}")
        config = ControllerConfig() if config is None else config
        self.arms = [
            SingularityAwareController(robot, dt, config, hot_path="compiled")
            for _ in range(n_arms)
        ]
        steps = [arm._compiled for arm in self.arms]
        first = steps[0]
        if first._kernel is not step_kernel:
            raise ValueError(f"BatchController serves the UR family, not {robot.name}")
        self.n = first.n
        self._stack = {
            name: np.zeros((n_arms,) + getattr(first, name).shape) for name in first.ARRAYS
        }
        nq, mq = first.qp.n, first.qp.m
        self._qp = (
            np.zeros((n_arms, DaqpBuffers.float_size(nq, mq))),
            np.zeros((n_arms, DaqpBuffers.int_size(nq, mq)), dtype=np.int64),
            np.zeros((n_arms, DaqpBuffers.WORK_SIZE), dtype=np.int64),
        )
        for i, step in enumerate(steps):
            rows = {name: stack[i] for name, stack in self._stack.items()}
            step.move_to(rows, *(a[i] for a in self._qp))
        self._steps = steps
        self._arrays = tuple(self._stack[name] for name in first.ARRAYS)

    def step(self, Q, targets) -> np.ndarray:
        """Commands (N, n) rad/s for the configurations ``Q`` (N, n) rad and the TCP targets
        ``targets`` (N, 4, 4) in the base frame (one step of every arm)."""
        N, n = len(self.arms), self.n
        Q = np.ascontiguousarray(Q, dtype=float)
        T = np.ascontiguousarray(targets, dtype=float)
        if Q.shape != (N, n):
            raise ValueError(f"Q must have shape ({N}, {n}), got {Q.shape}")
        if T.shape != (N, 4, 4):
            raise ValueError(f"targets must have shape ({N}, 4, 4), got {T.shape}")
        out = np.empty((N, n))
        bad = _batch_kernel(Q, T, *self._arrays, *self._qp, out)
        for step in self._steps[: N if bad < 0 else bad]:
            step._stepped = True
        if bad >= 0:
            try:
                self.arms[bad].step(Q[bad], T[bad])  # the single arm's ValueError
            except ValueError as exc:
                raise ValueError(f"arm {bad}: {exc}") from None
        return out

    @property
    def codes(self) -> np.ndarray:
        """The raw outcome code of every arm's last step (``layout.CODE_*``)."""
        return self._stack["O"][:, 4 * self.n + O_CODE].astype(int)
