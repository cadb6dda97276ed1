"""Any solver known to qpsolvers (no persistent workspace: a fresh problem each step)."""

from __future__ import annotations

import numpy as np
import qpsolvers

from .base import INF, QPBackend

__all__ = ["QpsolversBackend"]


class QpsolversBackend(QPBackend):
    """``qpsolvers.solve_qp`` with the solver named ``solver`` (e.g. daqp, osqp, proxqp)."""

    name = "qpsolvers"

    def __init__(self, n: int, m: int, solver: str = "daqp"):
        super().__init__(n, m)
        if solver not in qpsolvers.available_solvers:
            raise ValueError(
                f"qpsolvers has no solver {solver!r}; available: {qpsolvers.available_solvers}"
            )
        self.solver = solver
        self.name = f"qpsolvers:{solver}"

    def solve(self, H, f, G, h, lb, ub, same_G=False):
        h = np.asarray(h, dtype=float)
        on = h < INF
        try:
            x = qpsolvers.solve_qp(
                H,
                f,
                G[on] if on.any() else None,
                h[on] if on.any() else None,
                lb=np.asarray(lb, dtype=float),
                ub=np.asarray(ub, dtype=float),
                solver=self.solver,
            )
        except Exception:  # a solver error is a failed solve: the caller falls back
            return None
        return None if x is None else np.asarray(x, dtype=float)
