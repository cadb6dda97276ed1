"""numpy's own BLAS for the compiled kernels: the matrix-vector and dot products of the
Python step summed by the same kernels, so that both paths give the same bits.

The Python step forms ``f = (W J)^T (-v_des)`` with ``ndarray.dot`` (BLAS ``dgemv``) and
a norm with ``ndarray.dot`` (``ddot``); their kernels sum in an order plain loops cannot
reproduce. The BLAS library numpy loaded (the OpenBLAS of numpy's wheels) is found and its
``cblas_dgemv`` / ``cblas_ddot`` registered with LLVM as ``spherify_dgemv`` /
``spherify_ddot``; where numpy uses another BLAS, compiled loops of the same signature take
their place (the numbers then agree to rounding only). Matrix-matrix products are
reproduced with fused multiply-adds in order (:func:`fma`), as BLAS ``dgemm``
kernels sum.
"""

from __future__ import annotations

import ctypes
import glob
import os

import llvmlite.binding as llvm
import numpy as np
from numba import carray, cfunc, types
from numba.extending import intrinsic

__all__ = [
    "dgemv",
    "ddot",
    "dgesv",
    "dgetrf",
    "fma",
    "NUMPY_BLAS",
    "ROW_MAJOR",
    "NO_TRANS",
    "TRANS",
]

ROW_MAJOR, NO_TRANS, TRANS = 101, 111, 112
_i32, _i64, _f64, _vp = types.int32, types.int64, types.float64, types.voidptr
_GEMV = types.void(_i32, _i32, _i64, _i64, _f64, _vp, _i64, _vp, _i64, _f64, _vp, _i64)
_DOT = _f64(_i64, _vp, _i64, _vp, _i64)
#: y = alpha op(A) x + beta y (CBLAS, 64-bit integers), and x . y.
dgemv = types.ExternalFunction("spherify_dgemv", _GEMV)
ddot = types.ExternalFunction("spherify_ddot", _DOT)
# LAPACK (Fortran: every argument by pointer, 64-bit integers): dgesv(n, nrhs, A, lda, ipiv,
# B, ldb, info) and dgetrf(m, n, A, lda, ipiv, info), numpy's solve and det.
dgesv = types.ExternalFunction("spherify_dgesv", types.void(*([_vp] * 8)))
dgetrf = types.ExternalFunction("spherify_dgetrf", types.void(*([_vp] * 6)))


@intrinsic
def fma(typingctx, a, b, c):
    """``a b + c`` rounded once (as BLAS ``dgemm`` kernels accumulate)."""
    sig = types.float64(types.float64, types.float64, types.float64)
    return sig, lambda context, builder, signature, args: builder.fma(*args)


def _loops():
    """``(dgemv, ddot)`` addresses of compiled loops with the CBLAS signatures."""

    @cfunc(_GEMV, cache=True)
    def loop_dgemv(order, trans, m, n, alpha, a, lda, x, incx, beta, y, incy):
        A = carray(a, (m * lda,), np.float64)
        rows, cols = (m, n) if trans == NO_TRANS else (n, m)
        X, Y = carray(x, (cols,), np.float64), carray(y, (rows,), np.float64)
        for i in range(rows):
            s = 0.0
            for j in range(cols):
                s += (A[i * lda + j] if trans == NO_TRANS else A[j * lda + i]) * X[j]
            Y[i] = alpha * s + (beta * Y[i] if beta != 0.0 else 0.0)

    @cfunc(_DOT, cache=True)
    def loop_ddot(n, x, incx, y, incy):
        X, Y = carray(x, (n,), np.float64), carray(y, (n,), np.float64)
        s = 0.0
        for i in range(n):
            s += X[i] * Y[i]
        return s

    return loop_dgemv.address, loop_ddot.address


def _numpy_blas():
    """Addresses of ``(dgemv, ddot, dgesv, dgetrf)`` in the OpenBLAS numpy loaded (numpy's
    wheels: 64-bit integers, names prefixed ``scipy_``), or None."""
    libs = glob.glob(os.path.join(os.path.dirname(np.__file__) + ".libs", "*openblas*.so*"))
    names = ("scipy_cblas_dgemv64_", "scipy_cblas_ddot64_", "scipy_dgesv_64_", "scipy_dgetrf_64_")
    for path in libs:
        lib = ctypes.CDLL(path)
        try:
            functions = [getattr(lib, name) for name in names]
        except AttributeError:
            continue
        return tuple(ctypes.cast(f, ctypes.c_void_p).value for f in functions)
    return None


def _no_lapack():
    """A stub of dgesv / dgetrf that fails (info = -1): the kernels needing LAPACK (the
    posture task) are then not used (``NUMPY_BLAS`` is False)."""

    @cfunc(types.void(*([_vp] * 8)), cache=True)
    def fail_gesv(a, b, c, d, e, f, g, info):
        carray(info, (1,), np.int64)[0] = -1

    @cfunc(types.void(*([_vp] * 6)), cache=True)
    def fail_getrf(a, b, c, d, e, info):
        carray(info, (1,), np.int64)[0] = -1

    return fail_gesv.address, fail_getrf.address


_found = _numpy_blas()
#: Whether numpy's own BLAS and LAPACK are used (else compiled loops: rounding differs).
NUMPY_BLAS = _found is not None
if _found is None:
    _found = (*_loops(), *_no_lapack())
for _name, _address in zip(("dgemv", "ddot", "dgesv", "dgetrf"), _found):
    llvm.add_symbol(f"spherify_{_name}", _address)
