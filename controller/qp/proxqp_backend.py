"""ProxQP (proxsuite, dense, with box constraints), used when proxsuite is installed."""

from __future__ import annotations

import numpy as np
from proxsuite import proxqp

from .base import INF, QPBackend

__all__ = ["ProxqpBackend"]


class ProxqpBackend(QPBackend):
    """ProxQP dense solver with a persistent workspace (``init`` once, ``update`` after)."""

    name = "proxqp"

    def __init__(self, n: int, m: int, eps: float = 1e-9):
        super().__init__(n, m)
        self._proxqp = proxqp
        self._qp = proxqp.dense.QP(n, 0, m, True)
        self._qp.settings.eps_abs = eps
        self._qp.settings.eps_rel = 0.0
        self._qp.settings.verbose = False
        self._qp.settings.check_duality_gap = True
        self._qp.settings.eps_duality_gap_abs = eps
        self._qp.settings.eps_duality_gap_rel = 0.0
        self._l = np.full(m, -INF)
        self._ready = False

    def solve(self, H, f, G, h, lb, ub, same_G=False):
        h, lb, ub = (np.asarray(v, dtype=float) for v in (h, lb, ub))
        guess = self._proxqp.InitialGuess
        if not self._ready:
            self._qp.init(H, f, None, None, G, self._l, h, lb, ub)
            self._ready = True
        else:
            self._qp.settings.initial_guess = guess.WARM_START_WITH_PREVIOUS_RESULT
            self._qp.update(H, f, None, None, G, self._l, h, lb, ub)
        self._qp.solve()
        if self._qp.results.info.status != self._proxqp.QPSolverOutput.PROXQP_SOLVED:
            # A warm start from a distant previous problem can stall: retry cold once.
            self._qp.settings.initial_guess = guess.NO_INITIAL_GUESS
            self._qp.update(H, f, None, None, G, self._l, h, lb, ub)
            self._qp.solve()
        info = self._qp.results.info
        self.iterations = int(info.iter)
        if info.status != self._proxqp.QPSolverOutput.PROXQP_SOLVED:
            return None
        return np.array(self._qp.results.x, dtype=float)
