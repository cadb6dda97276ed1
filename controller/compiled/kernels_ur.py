"""Compiled UR kinematics and pose tasks: the float operations of
:meth:`models.ur_kinematics.UrKinematics.floats`, ``decoupling_point`` and
:mod:`controller.tasks` in the same order, on arrays (m, rad, s).

``dh``: (a2, a3, d1, d4, d5, d6) m; ``tool`` (14,): the flange -> TCP offset (3, m), its
rotation (9, row-major), whether it rotates, whether there is one (1.0 / 0.0).
"""

from __future__ import annotations

import math

import numpy as np

from spherify._jit import jit

from .blas import NO_TRANS, ROW_MAJOR, ddot, dgemv, fma
from .daqp_c import remainder

__all__ = ["ur_floats", "decoupling_point", "rotation_vector", "unwind", "task_twist"]

TOOL_SIZE = 14


def tool_array(kinematics) -> np.ndarray:
    """The ``tool`` argument of the kernels for a :class:`models.UrKinematics`."""
    out = np.zeros(TOOL_SIZE)
    out[:3] = kinematics.tool_p
    out[3:12] = kinematics.tool_R.ravel()
    out[12] = float(kinematics._tool_rotated)
    out[13] = float(kinematics._tool is not None)
    return out


@jit
def ur_floats(dh, tool, q, decoupled, p, R, J, B, z4):
    """TCP position ``p`` (3), rotation ``R`` (9, row-major), the TCP Jacobian ``J`` (36,
    rows [v; w]) or with ``decoupled`` the block Jacobian of (B, orientation) (Eq. 10), the
    decoupling point ``B`` (3) and the joint-5 axis ``z4`` (3) at ``q`` (6, rad)."""
    a2, a3, d1, d4, d5, d6 = dh[0], dh[1], dh[2], dh[3], dh[4], dh[5]
    q1, q2, q3, q4, q5, q6 = q[0], q[1], q[2], q[3], q[4], q[5]
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    q23 = q2 + q3
    c23, s23 = math.cos(q23), math.sin(q23)
    q234 = q23 + q4
    c234, s234 = math.cos(q234), math.sin(q234)
    c5, s5 = math.cos(q5), math.sin(q5)
    c6, s6 = math.cos(q6), math.sin(q6)
    nx, ny = s1, -c1
    z4x, z4y, z4z = c1 * s234, s1 * s234, -c234
    x4x, x4y, x4z = c1 * c234, s1 * c234, s234
    z5x, z5y, z5z = c5 * s1 - s5 * x4x, -c5 * c1 - s5 * x4y, -s5 * x4z
    r2 = a2 * c2
    r3 = r2 + a3 * c23
    p2x, p2y, p2z = r2 * c1, r2 * s1, d1 + a2 * s2
    p3z = p2z + a3 * s23
    bx, by = r3 * c1 + d4 * s1, r3 * s1 - d4 * c1
    p5x, p5y, p5z = bx + d5 * z4x, by + d5 * z4y, p3z + d5 * z4z
    x5x, x5y, x5z = c5 * x4x + s5 * nx, c5 * x4y + s5 * ny, c5 * x4z
    x6x, x6y, x6z = c6 * x5x - s6 * z4x, c6 * x5y - s6 * z4y, c6 * x5z - s6 * z4z
    ns6 = -s6
    y6x, y6y, y6z = ns6 * x5x - c6 * z4x, ns6 * x5y - c6 * z4y, ns6 * x5z - c6 * z4z
    tx, ty, tz = tool[0], tool[1], tool[2]
    tx6 = d6 + tz
    if tx != 0.0 or ty != 0.0:
        px = p5x + x6x * tx + y6x * ty + z5x * tx6
        py = p5y + x6y * tx + y6y * ty + z5y * tx6
        pz = p5z + x6z * tx + y6z * ty + z5z * tx6
    else:
        px, py, pz = p5x + z5x * tx6, p5y + z5y * tx6, p5z + z5z * tx6
    p[0], p[1], p[2] = px, py, pz
    flange = (x6x, y6x, z5x, x6y, y6y, z5y, x6z, y6z, z5z)
    if tool[12] != 0.0:  # R = R_flange tool_R
        for i in range(3):
            for j in range(3):
                s = fma(flange[3 * i], tool[3 + j], 0.0)
                s = fma(flange[3 * i + 1], tool[6 + j], s)
                R[3 * i + j] = fma(flange[3 * i + 2], tool[9 + j], s)
    else:
        for i in range(9):
            R[i] = flange[i]
    B[0], B[1], B[2] = bx, by, p3z
    z4[0], z4[1], z4[2] = z4x, z4y, z4z
    J[:] = 0.0
    J[18], J[24], J[30] = 0.0, 0.0, 1.0
    for c in (1, 2, 3):
        J[18 + c], J[24 + c] = nx, ny
    J[22], J[28], J[34] = z4x, z4y, z4z
    J[23], J[29], J[35] = z5x, z5y, z5z
    if decoupled:
        h1, h2 = p3z - d1, p3z - p2z
        J[0], J[1], J[2] = -by, ny * h1, ny * h2
        J[6], J[7], J[8] = bx, -nx * h1, -nx * h2
        J[13], J[14] = nx * by - ny * bx, nx * (by - p2y) - ny * (bx - p2x)
        return
    e1, e2, e3 = pz - d1, pz - p2z, pz - p3z
    dx, dy, dz = px - bx, py - by, pz - p3z
    ex, ey, ez = px - p5x, py - p5y, pz - p5z
    J[0], J[1], J[2], J[3] = -py, ny * e1, ny * e2, ny * e3
    J[4], J[5] = z4y * dz - z4z * dy, z5y * ez - z5z * ey
    J[6], J[7], J[8], J[9] = px, -nx * e1, -nx * e2, -nx * e3
    J[10], J[11] = z4z * dx - z4x * dz, z5z * ex - z5x * ez
    J[13], J[14] = nx * py - ny * px, nx * (py - p2y) - ny * (px - p2x)
    J[15] = nx * (py - r3 * s1) - ny * (px - r3 * c1)
    J[16], J[17] = z4x * dy - z4y * dx, z5x * ey - z5y * ex


@jit
def decoupling_point(dh, tool, tp, tR, q1, q5, z4, out):
    """Decoupling point ``out`` (3, m) of the TCP pose ``(tp, tR)`` on the shoulder branch
    nearest ``q1`` and the wrist side of ``q5`` (rad); ``z4`` (3): the current joint-5 axis,
    kept where the pose is wrist-singular (``UrKinematics.decoupling_point``)."""
    d4, d5, d6 = dh[3], dh[4], dh[5]
    if tool[13] == 0.0:
        z6x, z6y, z6z = tR[2], tR[5], tR[8]
        p5x, p5y, p5z = tp[0] - d6 * z6x, tp[1] - d6 * z6y, tp[2] - d6 * z6z
    else:  # the flange pose: R_f = tR tool_R^T, p_f = tp - R_f tool_p
        Rf = np.empty(9)
        for i in range(3):
            for j in range(3):
                s = fma(tR[3 * i], tool[3 + 3 * j], 0.0)
                s = fma(tR[3 * i + 1], tool[4 + 3 * j], s)
                Rf[3 * i + j] = fma(tR[3 * i + 2], tool[5 + 3 * j], s)
        z6x, z6y, z6z = Rf[2], Rf[5], Rf[8]
        fp, tp_ = np.empty(3), tool[:3].copy()
        dgemv(
            ROW_MAJOR,
            NO_TRANS,
            3,
            3,
            1.0,
            Rf.ctypes.data,
            3,
            tp_.ctypes.data,
            1,
            0.0,
            fp.ctypes.data,
            1,
        )
        p5x = tp[0] - fp[0] - d6 * z6x
        p5y = tp[1] - fp[1] - d6 * z6y
        p5z = tp[2] - fp[2] - d6 * z6z
    rho = math.hypot(p5x, p5y)
    if rho > d4:
        phi = math.atan2(p5y, p5x)
        alpha = math.asin(d4 / rho)
        first, second = phi + alpha, phi + math.pi - alpha
        turn = 2 * math.pi
        near = abs(remainder(second - q1, turn)) < abs(remainder(first - q1, turn))
        q1 = second if near else first
    nx, ny = math.sin(q1), -math.cos(q1)
    c = np.empty(3)
    c[0], c[1], c[2] = ny * z6z, -nx * z6z, nx * z6y - ny * z6x
    cn = math.sqrt(ddot(3, c.ctypes.data, 1, c.ctypes.data, 1))
    cx, cy, cz = c[0], c[1], c[2]
    wx, wy, wz = z4[0], z4[1], z4[2]
    if cn > 1e-6:
        k = 1.0 if math.sin(q5) >= 0.0 else -1.0
        wx, wy, wz = k * cx / cn, k * cy / cn, k * cz / cn
    out[0], out[1], out[2] = p5x - d5 * wx, p5y - d5 * wy, p5z - d5 * wz


@jit
def rotation_vector(tR, R, out):
    """Rotation vector ``out`` (3, rad) of ``tR R^T`` (9 each, row-major;
    ``models.se3.rotation_vector``); its angle (rad)."""
    E = np.empty(9)
    for i in range(3):
        for j in range(3):
            s = fma(tR[3 * i], R[3 * j], 0.0)
            s = fma(tR[3 * i + 1], R[3 * j + 1], s)
            E[3 * i + j] = fma(tR[3 * i + 2], R[3 * j + 2], s)
    vx = 0.5 * (E[7] - E[5])
    vy = 0.5 * (E[2] - E[6])
    vz = 0.5 * (E[3] - E[1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (E[0] + E[4] + E[8] - 1.0)
    angle = math.atan2(s, c)
    if s > 1e-6 or c > 0.0:
        k = angle / s if s > 1e-12 else 1.0
        out[0], out[1], out[2] = vx * k, vy * k, vz * k
    else:  # half a turn: the column of (E + I) / 2 with the largest diagonal entry
        i = 0
        for r in (1, 2):
            if 0.5 * (E[4 * r] + 1.0) > 0.5 * (E[4 * i] + 1.0):
                i = r
        scale = math.sqrt(max(0.5 * (E[4 * i] + 1.0), 1e-300))
        for r in range(3):
            b = 0.5 * (E[3 * r + i] + (1.0 if r == i else 0.0))
            out[r] = b / scale * angle
    return math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])


@jit
def unwind(e, angle, q, J, n, last_lo, last_hi, unwinding):
    """``TcpTask.unwind``: turn the rotation error ``e`` (3, rad, in place) the other way
    round about the last joint's axis where the short way would pass its limit; the new
    unwinding flag."""
    qn = q[n - 1]
    if angle < 1e-6 or (last_lo + angle <= qn <= last_hi - angle and not unwinding):
        return False
    kx, ky, kz = e[0] / angle, e[1] / angle, e[2] / angle
    zx, zy, zz = J[4 * n - 1], J[5 * n - 1], J[6 * n - 1]
    c = kx * zx + ky * zy + kz * zz
    short = qn + angle * c
    long = short - (2.0 * math.pi if c > 0.0 else -2.0 * math.pi)
    if (
        last_lo <= short <= last_hi
        or not last_lo <= long <= last_hi
        or (not unwinding and -0.9 < c < 0.9)
    ):
        return False
    turn = 2.0 * math.pi if c > 0.0 else -2.0 * math.pi
    e[0], e[1], e[2] = e[0] - turn * zx, e[1] - turn * zy, e[2] - turn * zz
    return True


@jit
def _clip_norm(x, y, z, limit):
    n = math.sqrt(x * x + y * y + z * z)
    if n > limit:
        k = limit / n
        return x * k, y * k, z * k
    return x, y, z


@jit
def task_twist(d, e, tw, has_tw, kp_pos, kp_rot, v_max, w_max, neg_v):
    """``-v_des`` (6, written to ``neg_v``) from the position error ``d`` (m), the rotation
    error ``e`` (rad) and the feed-forward twist ``tw`` (6; used with ``has_tw``)."""
    vx, vy, vz = _clip_norm(kp_pos * d[0], kp_pos * d[1], kp_pos * d[2], v_max)
    wx, wy, wz = _clip_norm(kp_rot * e[0], kp_rot * e[1], kp_rot * e[2], w_max)
    if has_tw:
        vx, vy, vz = vx + tw[0], vy + tw[1], vz + tw[2]
        wx, wy, wz = wx + tw[3], wy + tw[4], wz + tw[5]
    neg_v[0], neg_v[1], neg_v[2] = -vx, -vy, -vz
    neg_v[3], neg_v[4], neg_v[5] = -wx, -wy, -wz
