"""DAQP (dual active-set, exact) through its persistent ``daqp.Model`` workspace."""

from __future__ import annotations

import daqp
import numpy as np

from .base import INF, QPBackend

__all__ = ["DaqpBackend"]


class DaqpBackend(QPBackend):
    """DAQP: the fastest backend on these small dense problems (set up once, updated)."""

    name = "daqp"

    def __init__(self, n: int, m: int):
        super().__init__(n, m)
        self._model = daqp.Model()
        self._bu = np.empty(n + m)
        self._bl = np.empty(n + m)
        self._bl[n:] = -INF
        self._ready = False

    def solve(self, H, f, G, h, lb, ub):
        n = self.n
        self._bu[:n] = ub
        self._bu[n:] = h
        self._bl[:n] = lb
        if not self._ready:
            sense = np.zeros(n + self.m, dtype=np.int32)
            self._model.setup(H, f, G, self._bu, self._bl, sense)
            self._ready = True
        else:
            self._model.update(H=H, f=f, A=G, bupper=self._bu, blower=self._bl)
        x, _, exitflag, info = self._model.solve()
        self.iterations = int(info["iterations"]) if isinstance(info, dict) else 0
        if exitflag != 1:
            return None
        return np.array(x, dtype=float)
