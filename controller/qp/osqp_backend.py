"""OSQP (ADMM) with a persistent workspace: set up once, ``update`` + warm start each step."""

from __future__ import annotations

import math
import struct

import numpy as np
import osqp
import scipy.sparse as sp

from .base import INF, QPBackend

__all__ = ["OsqpBackend"]


class OsqpBackend(QPBackend):
    """OSQP on ``A = [I; G]`` with dense sparsity patterns kept fixed across updates.

    Tolerances 1e-9 (absolute and relative): the solution meets the bounds to ~1e-8 before
    the controller's own check and clip. (Polishing would be exact, but OSQP prints a line
    on stdout whenever no constraint is active, i.e. on most control steps.)
    """

    name = "osqp"

    def __init__(self, n: int, m: int, eps: float = 1e-9):
        super().__init__(n, m)
        # Upper triangle of H, column by column (CSC order), and its flat indices in H.
        self._p_rows, self._p_cols = np.array([(i, j) for j in range(n) for i in range(j + 1)]).T
        self._p_flat = self._p_rows * n + self._p_cols
        # A = [I; G]: column j holds row j (identity) then rows n..n+m-1 (G).
        self._a_indices = np.concatenate([[j, *range(n, n + m)] for j in range(n)])
        self._a_indptr = np.arange(0, n * (m + 1) + 1, m + 1)
        self._ax = np.empty(n * (m + 1))
        self._ax[0 :: m + 1] = 1.0
        self._ax_G = self._ax.reshape(n, m + 1)[:, 1:]  # column j of A below the identity
        self._l = np.empty(n + m)
        self._u = np.empty(n + m)
        self._l[n:] = -np.inf
        # Floats into the bound buffers: the first n of [lb; -inf] and [ub; h].
        self._pack_lower = struct.Struct(f"{n}d").pack_into
        self._pack_upper = struct.Struct(f"{n + m}d").pack_into
        self._eps = eps
        self._solver: osqp.OSQP | None = None
        self._warm = False

    def solve(self, H, f, G, h, lb, ub, same_G=False):
        x = self._solve(H, f, G, h, lb, ub)
        if x is None and self._warm:
            # A workspace warm-started (and rho-adapted) on earlier problems can stall on a
            # very different one: set it up afresh once.
            self._solver = None
            x = self._solve(H, f, G, h, lb, ub)
        return x

    def _solve(self, H, f, G, h, lb, ub):
        n, m = self.n, self.m
        px = H.take(self._p_flat)
        self._pack_lower(self._l, 0, *lb)
        # OSQP scales a finite 1e20 badly: the rows that are off get +inf.
        self._pack_upper(self._u, 0, *ub, *(math.inf if v >= INF else v for v in h))
        self._ax_G[:] = G.T
        self._warm = self._solver is not None
        if self._solver is None:
            P = sp.csc_matrix(
                (px, self._p_rows, np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])),
                shape=(n, n),
            )
            A = sp.csc_matrix((self._ax.copy(), self._a_indices, self._a_indptr), shape=(n + m, n))
            self._solver = osqp.OSQP()
            self._solver.setup(
                P=P,
                q=f,
                A=A,
                l=self._l,
                u=self._u,
                verbose=False,
                eps_abs=self._eps,
                eps_rel=self._eps,
                polishing=False,
                warm_starting=True,
                max_iter=4000,
            )
        else:
            # Ax goes in even when G is unchanged: OSQP's results depend on it (to rounding).
            self._solver.update(q=f, l=self._l, u=self._u, Px=px, Ax=self._ax)
        res = self._solver.solve(raise_error=False)
        self.iterations = int(res.info.iter)
        if res.info.status_val != osqp.SolverStatus.OSQP_SOLVED:
            return None
        return np.array(res.x, dtype=float)
