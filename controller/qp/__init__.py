"""QP backends for ``min 1/2 x'Hx + f'x  s.t.  lb <= x <= ub,  G x <= h``.

One module per backend; each keeps its workspace between control steps where the solver
allows it. :func:`make_backend` picks one by name.
"""

from __future__ import annotations

import importlib.util

from spherify.errors import MissingExtraError

from .base import QPBackend
from .daqp_backend import DaqpBackend

__all__ = ["QPBackend", "DaqpBackend", "make_backend", "backend_available"]

#: The optional backends: module, class and the package each needs (``spherify[solvers]``).
_OPTIONAL = {
    "osqp": ("osqp_backend", "OsqpBackend", "osqp"),
    "proxqp": ("proxqp_backend", "ProxqpBackend", "proxsuite"),
    "qpsolvers": ("qpsolvers_backend", "QpsolversBackend", "qpsolvers"),
}


def backend_available(name: str) -> bool:
    """Whether the backend ``name`` can be made here (its optional package is installed)."""
    if name == "daqp":
        return True
    if name not in _OPTIONAL:
        return False
    return importlib.util.find_spec(_OPTIONAL[name][2]) is not None


def _optional_class(name: str):
    module, cls, package = _OPTIONAL[name]
    if not backend_available(name):
        raise MissingExtraError(
            f"QP backend {name!r} needs the package {package}: pip install 'spherify[solvers]'"
        )
    return getattr(importlib.import_module(f"{__name__}.{module}"), cls)


def make_backend(name: str, n: int, m: int, qpsolvers_solver: str = "daqp") -> QPBackend:
    """The backend called ``name`` for ``n`` variables and ``m`` inequality rows."""
    if name == "daqp":
        return DaqpBackend(n, m)
    if name == "qpsolvers":
        return _optional_class(name)(n, m, qpsolvers_solver)
    if name in _OPTIONAL:
        return _optional_class(name)(n, m)
    raise ValueError(f"unknown QP backend {name!r}; use daqp, osqp, proxqp or qpsolvers")
