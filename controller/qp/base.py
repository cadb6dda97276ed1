"""The QP backend interface."""

from __future__ import annotations

import numpy as np

__all__ = ["QPBackend", "INF"]

#: Stands for +infinity in the bounds of rows that are switched off.
INF = 1e20


class QPBackend:
    """Solves ``min 1/2 x'Hx + f'x  s.t.  lb <= x <= ub,  G x <= h`` with fixed sizes.

    ``H`` (n, n) symmetric positive definite, ``G`` (m, n); rows that are off carry
    ``h = INF``. ``solve`` returns the solution, or ``None`` when the solver reports
    anything but optimality (the caller then falls back to a safe command).
    """

    name = "base"

    def __init__(self, n: int, m: int):
        self.n, self.m = n, m
        self.iterations = 0

    def solve(
        self,
        H: np.ndarray,
        f: np.ndarray,
        G: np.ndarray,
        h: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
    ) -> np.ndarray | None:
        raise NotImplementedError
