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

__all__ = ["dgemv", "ddot", "fma", "ROW_MAJOR", "NO_TRANS", "TRANS", "SOURCE"]

ROW_MAJOR, NO_TRANS, TRANS = 101, 111, 112
_i32, _i64, _f64, _vp = types.int32, types.int64, types.float64, types.voidptr
_GEMV = types.void(_i32, _i32, _i64, _i64, _f64, _vp, _i64, _vp, _i64, _f64, _vp, _i64)
_DOT = _f64(_i64, _vp, _i64, _vp, _i64)
#: y = alpha op(A) x + beta y (CBLAS, 64-bit integers), and x . y.
dgemv = types.ExternalFunction("spherify_dgemv", _GEMV)
ddot = types.ExternalFunction("spherify_ddot", _DOT)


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
    """``(dgemv, ddot)`` addresses of the BLAS numpy loaded, or None."""
    libs = glob.glob(os.path.join(os.path.dirname(np.__file__) + ".libs", "*openblas*.so*"))
    for path in libs:
        lib = ctypes.CDLL(path)
        for prefix, suffix in (("scipy_cblas_", "64_"), ("cblas_", "64_")):
            try:
                gemv, dot = (
                    getattr(lib, f"{prefix}dgemv{suffix}"),
                    getattr(lib, f"{prefix}ddot{suffix}"),
                )
            except AttributeError:
                continue
            address = ctypes.cast
            return address(gemv, ctypes.c_void_p).value, address(dot, ctypes.c_void_p).value
    return None


_found = _numpy_blas()
#: Where the products come from: "numpy's OpenBLAS" or "compiled loops".
SOURCE = "numpy's OpenBLAS" if _found else "compiled loops"
if _found is None:
    _found = _loops()
llvm.add_symbol("spherify_dgemv", _found[0])
llvm.add_symbol("spherify_ddot", _found[1])
