"""daqp's C API, called from compiled code: the solver of the Python binding, without it.

The ``daqp`` extension module exports its C functions (``setup_daqp_main``,
``daqp_update_ldp``, ``daqp_solve``, ...; ``nm -D`` lists them). They are loaded into
LLVM's symbol table by name, so compiled kernels call them as external functions and
numba's on-disk cache stays valid in a new process (no address is baked into the code).

:class:`DaqpBuffers` holds one persistent workspace and the problem's arrays, laid out as
daqp 0.9-0.11's ``DAQPProblem`` and ``DAQPResult`` (``include/types.h``, ``include/api.h``);
:func:`qp_solve` makes the calls ``daqp.Model`` makes (``setup`` on the first solve, then
``update`` of H, f, the bounds and, when it changed, G; then ``solve``), so both solve the
same problem from the same working set and settings (daqp's defaults).
"""

from __future__ import annotations

import weakref

import daqp
import llvmlite.binding as llvm
import numpy as np
from numba import types

from spherify._jit import jit

__all__ = ["DaqpBuffers", "qp_solve", "qp_views", "qp_iterations", "remainder"]

llvm.load_library_permanently(daqp.__file__)
_vp = types.voidptr
_setup = types.ExternalFunction("setup_daqp_main", types.intc(_vp, _vp, _vp, types.intc))
_update = types.ExternalFunction("daqp_update_ldp", types.intc(types.intc, _vp, _vp))
_solve = types.ExternalFunction("daqp_solve", types.void(_vp, _vp))
_settings = types.ExternalFunction("allocate_daqp_settings", types.void(_vp))
#: IEEE remainder (libm; exact, as Python's math.remainder).
remainder = types.ExternalFunction("remainder", types.float64(types.float64, types.float64))

# daqp.Model.update's masks (include/constants.h).
_UPDATE_RINV, _UPDATE_M, _UPDATE_V, _UPDATE_D = 1, 2, 4, 8
# DAQPProblem: int n, m, ms; double *H, *f, *A, *bupper, *blower; int *sense,
# *break_points; int nh, problem_type (80 bytes). DAQPResult: double *x, *lam; double fval,
# soft_slack; int exitflag, iter, nodes; double solve_time, setup_time (64 bytes).
_PROBLEM_WORDS, _RESULT_WORDS = 10, 8
_WORKSPACE_WORDS = 512  # zeroed room for DAQPWorkspace (under 600 bytes in daqp 0.11)
_RES_EXITFLAG, _RES_ITER = 8, 9  # int32 slots of DAQPResult
_RESULT_AT = _PROBLEM_WORDS
_FLAGS_AT = _RESULT_AT + _RESULT_WORDS  # [ready, exitflag, iterations]
_INTS = _FLAGS_AT + 3


def _free(work: np.ndarray, ints: np.ndarray) -> None:
    """Free what daqp allocated inside ``work`` (after setup)."""
    if ints[_FLAGS_AT]:
        from ctypes import CDLL, c_void_p

        lib = CDLL(daqp.__file__)
        for name in ("free_daqp_workspace", "free_daqp_ldp"):
            getattr(lib, name).argtypes = [c_void_p]
            getattr(lib, name)(work.ctypes.data)


class DaqpBuffers:
    """One QP ``min 1/2 x'Hx + f'x s.t. bl <= [x; G x] <= bu`` of ``n`` variables and ``m``
    rows in two flat arrays, and daqp's workspace for it.

    ``floats``: H (n, n), f (n,), G (m, n), bu (n + m,), bl (n + m,), x (n,), lam (n + m,)
    one after the other (:func:`qp_views` slices them); ``ints``: the ``DAQPProblem``, the
    ``DAQPResult``, then [ready, exitflag, iterations] and the constraint senses (int32).
    """

    def __init__(self, n: int, m: int):
        self.n, self.m = n, m
        floats, ints = np.zeros(self.float_size(n, m)), np.zeros(self.int_size(n, m), np.int64)
        bu, bl = _views(floats, n, m)[3:5]
        bu[n:], bl[n:] = 1e20, -1e20  # rows off (controller.qp.base.INF)
        self._finalizer = None
        self._bind(floats, ints, np.zeros(_WORKSPACE_WORDS, dtype=np.int64))

    @staticmethod
    def float_size(n: int, m: int) -> int:
        return n * n + n + m * n + 2 * (n + m) + n + (n + m)

    @staticmethod
    def int_size(n: int, m: int) -> int:
        return _INTS + (n + m + 1) // 2

    WORK_SIZE = _WORKSPACE_WORDS

    def _bind(self, floats, ints, work) -> None:
        """Use ``floats``, ``ints``, ``work`` (contents in place) as the buffers."""
        n, m = self.n, self.m
        self.floats, self.ints, self.work = floats, ints, work
        H, f, G, bu, bl, x, lam = _views(floats, n, m)
        problem, result = ints[:_PROBLEM_WORDS], ints[_RESULT_AT:_FLAGS_AT]
        words = problem.view(np.int32)
        words[0], words[1], words[2] = n, n + m, n
        sense = ints[_INTS:].view(np.int32)
        for k, arr in enumerate((H, f, G, bu, bl, sense)):
            problem[2 + k] = arr.ctypes.data
        result[0], result[1] = x.ctypes.data, lam.ctypes.data
        self._finalizer = weakref.finalize(self, _free, work, ints)

    def move_to(self, floats, ints, work) -> None:
        """Copy the buffers into ``floats``, ``ints``, ``work`` (contiguous views of the
        same sizes, e.g. rows of a batch's arrays) and use those; before the first solve
        only (daqp's workspace keeps pointers)."""
        if self.ints[_FLAGS_AT]:
            raise ValueError("a QP that daqp has set up cannot move")
        floats[:], ints[:], work[:] = self.floats, self.ints, self.work
        self._finalizer.detach()
        self._bind(floats, ints, work)

    def views(self) -> tuple:
        """``(H, f, G, bu, bl, x, lam)``: views into :attr:`floats`."""
        return _views(self.floats, self.n, self.m)


def _views(floats, n, m):
    H = floats[: n * n].reshape((n, n))
    at = n * n
    f = floats[at : at + n]
    at += n
    G = floats[at : at + m * n].reshape((m, n))
    at += m * n
    bu, bl = floats[at : at + n + m], floats[at + n + m : at + 2 * (n + m)]
    at += 2 * (n + m)
    x, lam = floats[at : at + n], floats[at + n : at + 2 * n + m]
    return H, f, G, bu, bl, x, lam


#: :meth:`DaqpBuffers.views` for compiled code.
qp_views = jit(_views)


@jit
def qp_solve(same_G, ints, work):
    """Solve the QP of a :class:`DaqpBuffers` (its ``ints`` and ``work``; ``same_G``: G
    unchanged since the last solve) as ``daqp.Model`` does; the exit flag (1: optimal).
    ``ints`` gets [1, exitflag, iterations] at ``_FLAGS_AT``."""
    problem = ints.ctypes.data
    result = problem + 8 * _RESULT_AT
    if ints[_FLAGS_AT] == 0:
        setup_time = np.zeros(1)
        _settings(work.ctypes.data)
        _setup(problem, work.ctypes.data, setup_time.ctypes.data, 0)
        ints[_FLAGS_AT] = 1
    else:
        mask = _UPDATE_RINV | _UPDATE_V | _UPDATE_D
        if not same_G:
            mask |= _UPDATE_M
        _update(mask, work.ctypes.data, problem)
    _solve(result, work.ctypes.data)
    flags = ints[_RESULT_AT:_FLAGS_AT].view(np.int32)
    ints[_FLAGS_AT + 1], ints[_FLAGS_AT + 2] = flags[_RES_EXITFLAG], flags[_RES_ITER]
    return ints[_FLAGS_AT + 1]


@jit
def qp_iterations(ints):
    """The iterations of the last solve."""
    return ints[_FLAGS_AT + 2]
