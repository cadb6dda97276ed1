"""DAQP (dual active-set, exact) through its persistent ``daqp.Model`` workspace."""

from __future__ import annotations

import struct

import daqp
import numpy as np

from .base import INF, QPBackend

__all__ = ["DaqpBackend"]


class DaqpBackend(QPBackend):
    """DAQP: the fastest backend on these small dense problems (set up once, updated).

    The bounds go into two persistent arrays; every step passes the same buffers, so
    nothing is reallocated, and ``G`` only when it changed.
    """

    name = "daqp"

    def __init__(self, n: int, m: int):
        super().__init__(n, m)
        self._model = daqp.Model()
        self._bu = np.empty(n + m)
        self._bl = np.empty(n + m)
        self._bl[n:] = -INF
        # Floats into the bound buffers: [ub; h] and the first n of [lb; -INF].
        self._pack_upper = struct.Struct(f"{n + m}d").pack_into
        self._pack_lower = struct.Struct(f"{n}d").pack_into
        self._ready = False

    def solve(self, H, f, G, h, lb, ub, same_G=False):
        bu, bl = self._bu, self._bl
        self._pack_upper(bu, 0, *ub, *h)
        self._pack_lower(bl, 0, *lb)
        if not self._ready:
            sense = np.zeros(self.n + self.m, dtype=np.int32)
            self._model.setup(H, f, G, bu, bl, sense)
            self._ready = True
        else:
            # An update of H re-forms daqp's constraint data from the G it holds: passing an
            # unchanged G again would only copy it.
            self._model.update(H, f, None if same_G else G, bu, bl)
        x, _, exitflag, info = self._model.solve()
        self.iterations = int(info["iterations"]) if isinstance(info, dict) else 0
        if exitflag != 1:
            return None
        return x  # a fresh array: daqp copies its solution out
