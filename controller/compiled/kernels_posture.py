"""The compiled null-space posture task of a 7-joint arm: :class:`controller.tasks.PostureTask`
with the same operations (numpy's LAPACK for its solve and determinants, CPython's
``math.hypot`` algorithm for the norm), on arrays.

State ``systems`` (2, n, n): the two systems ``[J; n_prev]`` taking turns; ``flags``:
``F_SYSTEM`` (which is current), ``F_WARM`` (its last row holds the previous null vector).
"""

from __future__ import annotations

import math

import numpy as np

from spherify._jit import jit

from . import layout as L
from .blas import ddot, dgesv, dgetrf, fma

__all__ = ["posture_add", "null_vector", "hypot"]


@jit
def _two_product(x, y):
    z = x * y
    return z, fma(x, y, -z)


@jit
def _fast_two_sum(a, b):
    x = a + b
    return x, (a - x) + b


@jit
def _inverse_power_of_two(x):
    """``2^-e`` with ``frexp(x) = (m, e)``, 0.5 <= m < 1 (``x`` > 0 normal); numba's frexp
    would keep the kernel out of the on-disk cache."""
    e = int(math.floor(math.log2(x))) + 1
    scale = 2.0 ** (-e)
    while x * scale >= 1.0:
        e += 1
        scale = 2.0 ** (-e)
    while x * scale < 0.5:
        e -= 1
        scale = 2.0 ** (-e)
    return scale


@jit
def hypot(x):
    """``math.hypot(*x)`` (CPython's vector_norm: scaled, compensated, corrected)."""
    n, big, nan = x.shape[0], 0.0, False
    for v in x:
        a = abs(v)
        nan |= a != a
        if a > big:
            big = a
    if math.isinf(big):
        return big
    if nan:
        return math.nan
    if big == 0.0 or n <= 1:
        return big
    scale = _inverse_power_of_two(big)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in x:
        hi, lo = _two_product(abs(v) * scale, abs(v) * scale)
        csum, sm_lo = _fast_two_sum(csum, hi)
        frac1 += lo
        frac2 += sm_lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_product(-h, h)
    csum, sm_lo = _fast_two_sum(csum, hi)
    frac1 += lo
    frac2 += sm_lo
    r = csum - 1.0 + (frac1 + frac2)
    h += r / (2.0 * h)
    return h / scale


@jit
def _solve(M, b, out):
    """numpy's ``solve1(M, b, out=out)``: LAPACK dgesv on M in Fortran order; NaN where M is
    singular."""
    n = b.shape[0]
    A, B, ipiv = np.empty(n * n), b.copy(), np.empty(n, np.int64)
    for i in range(n):
        for j in range(n):
            A[j * n + i] = M[i, j]
    ints = np.array([n, 1, n, n, 0], np.int64)  # n, nrhs, lda, ldb, info
    p = ints.ctypes.data
    dgesv(p, p + 8, A.ctypes.data, p + 16, ipiv.ctypes.data, B.ctypes.data, p + 24, p + 32)
    if ints[4] != 0:
        out[:] = math.nan
    else:
        out[:] = B


@jit
def _det(A):
    """numpy's ``det`` of a square ``A``: LAPACK dgetrf in Fortran order, sign * exp of the
    summed logs of the pivots."""
    n = A.shape[0]
    F, ipiv = np.empty(n * n), np.empty(n, np.int64)
    for i in range(n):
        for j in range(n):
            F[j * n + i] = A[i, j]
    ints = np.array([n, n, n, 0], np.int64)
    p = ints.ctypes.data
    dgetrf(p, p + 8, F.ctypes.data, p + 16, ipiv.ctypes.data, p + 24)
    if ints[3] != 0:
        return 0.0
    sign = 1.0
    for i in range(n):
        if ipiv[i] != i + 1:
            sign = -sign
    logdet = 0.0
    for i in range(n):
        d = F[i * n + i]
        if d < 0.0:
            sign, d = -sign, -d
        logdet += math.log(d)
    return sign * math.exp(logdet)


@jit
def null_vector(J, systems, flags, out):
    """``PostureTask._null``: the unit null vector of the (6, n) ``J`` into ``out`` (n),
    warm-started from the previous one (a solve of ``[J; n_prev] x = e_n``), else the
    determinant formula ``n_i = (-1)^i det(J without column i)``."""
    n = J.shape[1]
    cur = int(flags[L.F_SYSTEM])
    M, other = systems[cur], systems[1 - cur]
    x = other[n - 1]
    if flags[L.F_WARM] != 0.0:
        M[: n - 1] = J
        e = np.zeros(n)
        e[n - 1] = 1.0
        _solve(M, e, x)
        norm = hypot(x)
        if norm < 2.0:  # MAX_WARM_NORM; NaN fails
            for i in range(n):
                x[i] /= norm
            flags[L.F_SYSTEM] = 1 - cur
            out[:] = x
            return
    minor = np.empty((n - 1, n - 1))
    v = np.empty(n)
    for i in range(n):
        for r in range(n - 1):
            c = 0
            for k in range(n):
                if k != i:
                    minor[r, c] = J[r, k]
                    c += 1
        v[i] = _det(minor) * (1.0 if i % 2 == 0 else -1.0)
    norm = math.sqrt(ddot(n, v.ctypes.data, 1, v.ctypes.data, 1))
    warm = norm > 0.0
    flags[L.F_WARM] = 1.0 if warm else 0.0
    if not warm:
        out[:] = v
        return
    for i in range(n):
        x[i] = v[i] / norm
    flags[L.F_SYSTEM] = 1 - cur
    out[:] = x


@jit
def _speed(q, v, posture, qd_prev, JP, gain):
    """``PostureTask._speed``: the self-motion speed (rad/s) toward the posture."""
    n = q.shape[0]
    pull = 0.0
    s_prev = 0.0
    for i in range(n):
        pull += v[i] * (posture[i] - q[i])
    for i in range(n):
        s_prev += v[i] * qd_prev[i]
    s_max = ds_max = math.inf
    for i in range(n):
        if v[i] != 0.0:
            a = abs(v[i])
            hv, ha = JP[L.JP_HALF_V, i] / a, JP[L.JP_HALF_A_DT, i] / a
            if hv < s_max:
                s_max = hv
            if ha < ds_max:
                ds_max = ha
    s = gain * pull
    s = s_max if s_max < s else s
    s = -s_max if -s_max > s else s
    ds = s - s_prev
    ds = ds_max if ds_max < ds else ds
    ds = -ds_max if -ds_max > ds else ds
    return s_prev + ds


@jit
def posture_add(H, f, J, q, posture, qd_prev, systems, flags, JP, P, v):
    """``PostureTask.add``: the posture task added to ``H`` and ``f`` in place (``v``: (n)
    scratch for the null vector)."""
    n = q.shape[0]
    null_vector(J, systems, flags, v)
    s = _speed(q, v, posture, qd_prev, JP, P[L.P_POSTURE_GAIN])
    w = P[L.P_POSTURE_WEIGHT]
    for i in range(n):
        for j in range(n):
            H[i, j] += (v[i] * v[j]) * w
    ws = w * s
    for i in range(n):
        f[i] -= v[i] * ws
