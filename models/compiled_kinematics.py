"""Compiled kernels of the single-call model functions: DH frames, forward kinematics and
Jacobian (:class:`models.DHModel`), the pose check and the UR analytic IK (:mod:`models.ik`).

Each kernel computes, one configuration or pose at a time, what the vectorised numpy code of
:mod:`models.dh` and :mod:`models.ik` computes (the reference implementation, used when
numba is missing or ``SPHERIFY_NO_JIT=1``): same formulas, same branch order, same tolerances;
results agree to rounding. The fixed flange (and TCP) products stay with numpy in
:class:`models.DHModel`, so that its frames, poses and their products agree bit for bit.
Inputs are checked by the callers; the kernels take C-contiguous float64 arrays. Lengths in m,
angles in rad.
"""

from __future__ import annotations

import math

import numpy as np

from spherify._jit import AVAILABLE, jit

__all__ = [
    "AVAILABLE",
    "dh_frames",
    "dh_poses",
    "dh_poses_jacobians",
    "pose_error_index",
    "ur_ik_batch",
    "ur_ik_distinct",
]

_PI = math.pi
_TWO_PI = 2.0 * math.pi


# -- DH chains ------------------------------------------------------------------------------
@jit
def _chain(q, table, modified, frames):
    """DH frames 0..n (n + 1, 4, 4) of one configuration ``q`` (n,) into ``frames``;
    ``table`` (n, 4): d, a, cos alpha, sin alpha.

    Standard DH ``T_i = Rz Tz Tx Rx`` or modified DH ``T_i = Rx Tx Rz Tz``, as
    :func:`models.dh.dh_frames` and :func:`models.dh.mdh_frames`; ``F_i = F_{i-1} T_i``.
    """
    frames[0, :, :] = 0.0
    for k in range(4):
        frames[0, k, k] = 1.0
    for i in range(q.shape[0]):
        d, a, ca, sa = table[i, 0], table[i, 1], table[i, 2], table[i, 3]
        c, s = math.cos(q[i]), math.sin(q[i])
        F, G = frames[i], frames[i + 1]
        for r in range(3):
            f0, f1, f2, f3 = F[r, 0], F[r, 1], F[r, 2], F[r, 3]
            if modified:  # rows (c, -s, 0, a), (s ca, c ca, -sa, -sa d), (s sa, c sa, ca, ca d)
                G[r, 0] = f0 * c + f1 * (s * ca) + f2 * (s * sa)
                G[r, 1] = f0 * -s + f1 * (c * ca) + f2 * (c * sa)
                G[r, 2] = f0 * 0.0 + f1 * -sa + f2 * ca
                G[r, 3] = f0 * a + f1 * (-sa * d) + f2 * (ca * d) + f3
            else:  # rows (c, -s ca, s sa, c a), (s, c ca, -c sa, s a), (0, sa, ca, d)
                G[r, 0] = f0 * c + f1 * s + f2 * 0.0
                G[r, 1] = f0 * (-s * ca) + f1 * (c * ca) + f2 * sa
                G[r, 2] = f0 * (s * sa) + f1 * (-c * sa) + f2 * ca
                G[r, 3] = f0 * (c * a) + f1 * (s * a) + f2 * d + f3
        G[3, 0], G[3, 1], G[3, 2], G[3, 3] = 0.0, 0.0, 0.0, 1.0


@jit
def dh_frames(Q, table, modified):
    """DH frames 0..n of configurations ``Q`` (N, n), and frame n again in the last slot
    (for the caller's flange), (N, n + 2, 4, 4)."""
    N, n = Q.shape
    out = np.empty((N, n + 2, 4, 4))
    for j in range(N):
        _chain(Q[j], table, modified, out[j])
        out[j, n + 1] = out[j, n]
    return out


@jit
def dh_poses(Q, table, modified):
    """DH frame n (N, 4, 4) of configurations ``Q`` (N, n)."""
    N, n = Q.shape
    out = np.empty((N, 4, 4))
    frames = np.empty((n + 1, 4, 4))
    for j in range(N):
        _chain(Q[j], table, modified, frames)
        out[j] = frames[n]
    return out


@jit
def dh_poses_jacobians(Q, table, modified, offset):
    """DH frame n (N, 4, 4) and the geometric Jacobians (N, 6, n), rows [v; w], at the point
    ``offset`` (3,) of frame n: column i is ``[z_i x (p - p_i); z_i]`` with z_i, p_i the axis
    and origin of DH frame i - 1 (standard) or i (modified) (``DHModel.select_axes``)."""
    N, n = Q.shape
    poses = np.empty((N, 4, 4))
    J = np.empty((N, 6, n))
    frames = np.empty((n + 1, 4, 4))
    first = 1 if modified else 0
    for j in range(N):
        _chain(Q[j], table, modified, frames)
        F = frames[n]
        poses[j] = F
        p = np.empty(3)
        for r in range(3):
            p[r] = F[r, 0] * offset[0] + F[r, 1] * offset[1] + F[r, 2] * offset[2] + F[r, 3]
        for i in range(n):
            A = frames[first + i]
            zx, zy, zz = A[0, 2], A[1, 2], A[2, 2]
            rx, ry, rz = p[0] - A[0, 3], p[1] - A[1, 3], p[2] - A[2, 3]
            J[j, 0, i] = zy * rz - zz * ry
            J[j, 1, i] = zz * rx - zx * rz
            J[j, 2, i] = zx * ry - zy * rx
            J[j, 3, i] = zx
            J[j, 4, i] = zy
            J[j, 5, i] = zz
    return poses, J


# -- pose check -----------------------------------------------------------------------------
@jit
def pose_error_index(T, tol):
    """Index of the first of the transforms ``T`` (N, 4, 4) that is not a pose, or -1.

    A pose (:func:`models.validation.as_pose`): finite, last row (0, 0, 0, 1) within ``tol``,
    ``|R^T R - I| <= tol`` entrywise and ``det R >= 0``.
    """
    for j in range(T.shape[0]):
        P = T[j]
        ok = True
        for r in range(4):
            for c in range(4):
                ok = ok and math.isfinite(P[r, c])
        for c in range(4):
            ok = ok and abs(P[3, c] - (1.0 if c == 3 else 0.0)) <= tol
        for a in range(3):
            for b in range(3):
                dot = P[0, a] * P[0, b] + P[1, a] * P[1, b] + P[2, a] * P[2, b]
                ok = ok and abs(dot - (1.0 if a == b else 0.0)) <= tol
        det = (
            P[0, 0] * (P[1, 1] * P[2, 2] - P[2, 1] * P[1, 2])
            - P[0, 1] * (P[1, 0] * P[2, 2] - P[2, 0] * P[1, 2])
            + P[0, 2] * (P[1, 0] * P[2, 1] - P[2, 0] * P[1, 1])
        )
        if not (ok and det >= 0.0):
            return j
    return -1


# -- UR analytic IK -------------------------------------------------------------------------
@jit
def _wrap(x):
    """``x`` wrapped to (-pi, pi], up to rounding (``ik._wrap``)."""
    return x - _TWO_PI * math.ceil((x - _PI) / _TWO_PI)


@jit
def _clip(x, lo, hi):
    """``np.clip(x, lo, hi)``: ``min(max(x, lo), hi)``."""
    return min(max(x, lo), hi)


@jit
def _q6_in_reach(q6, ax, ay, bx, by, px, py, a2, a3, d5):
    """``q6`` or the closest value that keeps B within the arm's reach (``ik._q6_in_reach``):
    ``B = p + d5 (s6 a + c6 b)`` in arm-plane coordinates, |B| in [|a2| - |a3|, |a2| + |a3|]."""
    pa = px * ax + py * ay
    pb = px * bx + py * by
    pn = max(math.sqrt(pa * pa + pb * pb), 1e-300)
    theta = math.atan2(pa, pb)
    far, near = abs(a2) + abs(a3), abs(a2) - abs(a3)
    d_min = math.acos(_clip((far * far - pn * pn - d5 * d5) / (2.0 * d5 * pn), -1.0, 1.0))
    d_max = math.acos(_clip((near * near - pn * pn - d5 * d5) / (2.0 * d5 * pn), -1.0, 1.0))
    delta = _wrap(q6 - theta)
    if abs(delta) >= d_min and abs(delta) <= d_max:
        return q6
    return _wrap(theta + math.copysign(_clip(abs(delta), d_min, d_max), delta))


@jit
def _ur_ik_pose(T, lengths, q6_free, tol, q, valid):
    """All 8 branches of one flange pose ``T`` (4, 4) into ``q`` (8, 6) and ``valid`` (8,),
    row ``4 i_shoulder + 2 i_elbow + i_wrist`` (sign +1 first): ``ik._solve`` per pose (the
    decoupled IK of the paper's Sec. 5: q1, then q5 and q6, then the planar 2R for q2, q3).

    ``lengths``: d1, a2, a3, d4, d5, d6. Unreachable rows are NaN with ``valid`` False.
    """
    d1, a2, a3, d4, d5, d6 = lengths[0], lengths[1], lengths[2], lengths[3], lengths[4], lengths[5]
    p5x, p5y, p5z = T[0, 3] - d6 * T[0, 2], T[1, 3] - d6 * T[1, 2], T[2, 3] - d6 * T[2, 2]
    rho = math.sqrt(p5x * p5x + p5y * p5y)
    reach_1 = rho >= d4 - tol
    l_max, l_min = abs(a2) + abs(a3), abs(a2) - abs(a3)
    for i_s in range(2):
        sh = 1.0 - 2.0 * i_s
        S = 0.0 if abs(rho - d4) <= tol else sh * math.sqrt(max(rho * rho - d4 * d4, 0.0))
        q1 = math.atan2(p5y * S + p5x * d4, p5x * S - p5y * d4)
        c1, s1 = math.cos(q1), math.sin(q1)
        xz = T[0, 0] * s1 - T[1, 0] * c1
        yz = T[0, 1] * s1 - T[1, 1] * c1
        c5 = T[0, 2] * s1 - T[1, 2] * c1
        s5_abs = math.sqrt(xz * xz + yz * yz)
        x6_x1 = T[0, 0] * c1 + T[1, 0] * s1
        y6_x1 = T[0, 1] * c1 + T[1, 1] * s1
        z6_x1 = T[0, 2] * c1 + T[1, 2] * s1
        p5_u, p5_v = p5x * c1 + p5y * s1, p5z - d1
        for i_w in range(2):
            wr = 1.0 - 2.0 * i_w
            singular_5 = s5_abs <= tol
            s5 = 0.0 if singular_5 else wr * s5_abs
            q5 = math.atan2(s5, c5)
            q6 = _wrap(q6_free) if singular_5 else math.atan2(-wr * yz, wr * xz)
            q6_r = _q6_in_reach(q6, x6_x1, T[2, 0], y6_x1, T[2, 1], p5_u, p5_v, a2, a3, d5)
            if abs(_wrap(q6_r - q6) * s5) <= tol:
                q6 = q6_r
            c6, s6 = math.cos(q6), math.sin(q6)
            q234 = math.atan2(
                c5 * (c6 * T[2, 0] - s6 * T[2, 1]) - s5 * T[2, 2],
                c5 * (c6 * x6_x1 - s6 * y6_x1) - s5 * z6_x1,
            )
            u = p5_u + d5 * (s6 * x6_x1 + c6 * y6_x1)
            v = p5_v + d5 * (s6 * T[2, 0] + c6 * T[2, 1])
            length = math.sqrt(u * u + v * v)
            reach_3 = length <= l_max + tol and length >= l_min - tol
            c3 = _clip((u * u + v * v - a2 * a2 - a3 * a3) / (2.0 * a2 * a3), -1.0, 1.0)
            if abs(length - l_max) <= tol:
                c3 = 1.0
            if abs(length - l_min) <= tol:
                c3 = -1.0
            for i_e in range(2):
                row = 4 * i_s + 2 * i_e + i_w
                valid[row] = reach_1 and reach_3
                if not valid[row]:
                    q[row, :] = np.nan
                    continue
                s3 = (1.0 - 2.0 * i_e) * math.sqrt(1.0 - c3 * c3)
                q3 = math.atan2(s3, c3)
                k_c, k_s = a2 + a3 * c3, a3 * s3
                q2 = math.atan2(v * k_c - u * k_s, u * k_c + v * k_s)
                q[row, 0], q[row, 1], q[row, 2] = q1, q2, q3
                q[row, 3], q[row, 4], q[row, 5] = _wrap(q234 - q2 - q3), q5, q6
                for k in range(6):
                    if q[row, k] <= -_PI:  # atan2(-0.0, x < 0) is -pi
                        q[row, k] += _TWO_PI


@jit
def ur_ik_batch(T, lengths, q6_free, tol, pose_tol):
    """``ik.solve_batch`` of the transforms ``T`` (N, 4, 4): ``(q (N, 8, 6), valid (N, 8),
    bad)``, ``bad`` the index of the first that is not a pose within ``pose_tol`` (then
    nothing is solved) or -1."""
    N = T.shape[0]
    q = np.empty((N, 8, 6))
    valid = np.empty((N, 8), dtype=np.bool_)
    bad = pose_error_index(T, pose_tol)
    if bad >= 0:
        return q, valid, bad
    for j in range(N):
        _ur_ik_pose(T[j], lengths, q6_free, tol, q[j], valid[j])
    return q, valid, bad


@jit
def ur_ik_distinct(T, lengths, q6_free, tol, pose_tol, same_tol):
    """The distinct solutions of one pose ``T`` (4, 4), (k, 6), and their branch rows (k,);
    row -1 alone (and no solution) when ``T`` is not a pose within ``pose_tol``.

    Valid rows in branch order; a row within ``same_tol`` (rad) of an earlier valid row
    (every joint, modulo 2 pi) is dropped, as in ``ik._distinct``.
    """
    out = np.empty((8, 6))
    rows = np.empty(8, dtype=np.int64)
    if pose_error_index(T.reshape(1, 4, 4), pose_tol) >= 0:
        rows[0] = -1
        return out[:0], rows[:1]
    q = np.empty((8, 6))
    valid = np.empty(8, dtype=np.bool_)
    _ur_ik_pose(T, lengths, q6_free, tol, q, valid)
    k = 0
    for i in range(8):
        if not valid[i]:
            continue
        fresh = True
        for j in range(i):
            if fresh and valid[j]:
                same = True
                for m in range(6):
                    same = same and abs(_wrap(q[i, m] - q[j, m])) <= same_tol
                fresh = not same
        if fresh:
            out[k] = q[i]
            rows[k] = i
            k += 1
    return out[:k], rows[:k]
