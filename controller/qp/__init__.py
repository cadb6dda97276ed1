"""QP backends for ``min 1/2 x'Hx + f'x  s.t.  lb <= x <= ub,  G x <= h``.

One module per backend; each keeps its workspace between control steps where the solver
allows it. :func:`make_backend` picks one by name.
"""

from __future__ import annotations

from .base import QPBackend
from .daqp_backend import DaqpBackend
from .osqp_backend import OsqpBackend
from .proxqp_backend import ProxqpBackend, proxqp_available
from .qpsolvers_backend import QpsolversBackend

__all__ = [
    "QPBackend",
    "DaqpBackend",
    "OsqpBackend",
    "ProxqpBackend",
    "QpsolversBackend",
    "make_backend",
    "proxqp_available",
]


def make_backend(name: str, n: int, m: int, qpsolvers_solver: str = "daqp") -> QPBackend:
    """The backend called ``name`` for ``n`` variables and ``m`` inequality rows."""
    if name == "daqp":
        return DaqpBackend(n, m)
    if name == "osqp":
        return OsqpBackend(n, m)
    if name == "proxqp":
        return ProxqpBackend(n, m)
    if name == "qpsolvers":
        return QpsolversBackend(n, m, qpsolvers_solver)
    raise ValueError(f"unknown QP backend {name!r}; use daqp, osqp, proxqp or qpsolvers")
