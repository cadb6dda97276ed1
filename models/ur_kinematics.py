"""Closed-form UR kinematics on Python floats, for the control loop's hot path.

One call gives what a control step needs: the TCP pose, the TCP Jacobian or the paper's
block Jacobian ``[[J11, 0], [J21, J22]]`` of (B, orientation) (Eq. 10), the decoupling
point B and the joint-5 axis, all in DH frame 0 and as flat tuples of floats. The axes and
origins are written out from UR's DH table (``alpha = (pi/2, 0, 0, pi/2, -pi/2, 0)``),
which avoids the generic 4x4 chain of ``models.DHModel`` and its numpy overhead on (4, 4)
matrices. Tests compare every output with ``models``.
"""

from __future__ import annotations

import math
import struct
from math import cos, sin

import numpy as np

from .robots import RobotParams

__all__ = ["UrKinematics", "KinematicState"]

_PACK_3 = struct.Struct("3d").pack_into


class KinematicState:
    """Kinematic quantities at one configuration as arrays (base frame; m, rad).

    ``p`` (3,) and ``R`` (3, 3): TCP pose; ``J`` (6, 6): TCP Jacobian rows [v; w];
    ``B`` (3,): decoupling point; ``J_dec`` (6, 6): block Jacobian of (B, orientation);
    ``z3``: joint-4 axis (horizontal, normal to the arm plane).
    """

    __slots__ = ("p", "R", "J", "B", "J_dec", "z3")

    def __init__(self, p, R, J, B, J_dec, z3):
        self.p, self.R, self.J, self.B, self.J_dec, self.z3 = p, R, J, B, J_dec, z3


class UrKinematics:
    """Closed-form kinematics of a UR arm with a fixed tool offset (flange -> TCP)."""

    def __init__(self, robot: RobotParams, tcp_offset: np.ndarray | None = None):
        self.robot = robot
        T = np.eye(4) if tcp_offset is None else np.asarray(tcp_offset, dtype=float)
        self.tool_R = T[:3, :3].copy()
        self.tool_p = tuple(float(v) for v in T[:3, 3])
        self._tool_rotated = bool(np.abs(self.tool_R - np.eye(3)).max() > 0.0)
        self._tool = T if self._tool_rotated or any(self.tool_p) else None
        # The dimensions in DH order, read once per call.
        self._dh = (robot.a2, robot.a3, robot.d1, robot.d4, robot.d5, robot.d6)
        self._c = np.empty(3)  # n x z6 of decoupling_point

    def evaluate(self, q, with_decoupled: bool = True) -> KinematicState:
        """Kinematic quantities at ``q`` (6 joint angles, rad; a sequence or (6,) array).

        ``with_decoupled=False`` skips ``J_dec`` (left ``None``) when the caller needs the
        TCP Jacobian only.
        """
        q = q.tolist() if isinstance(q, np.ndarray) else list(q)
        p, R, J, B, _ = self.floats(q, False)
        J_dec = np.array(self.floats(q, True)[2]).reshape(6, 6) if with_decoupled else None
        n = (math.sin(q[0]), -math.cos(q[0]), 0.0)
        R, J = np.array(R).reshape(3, 3), np.array(J).reshape(6, 6)
        return KinematicState(np.array(p), R, J, np.array(B), J_dec, n)

    def pose_jacobian(self, q: list) -> tuple:
        """``(p, R, J)`` of :meth:`floats` at ``q`` (6 floats, rad), TCP Jacobian."""
        return self.floats(q, False)[:3]

    def floats(self, q: list, decoupled: bool) -> tuple:
        """``(p, R, J, B, z4)`` at ``q`` (6 floats, rad), each a flat tuple of floats.

        ``p`` (3) m and ``R`` (9, row-major): TCP pose; ``J`` (36, row-major, rows [v; w]):
        the TCP Jacobian, or with ``decoupled`` the block Jacobian of (B, orientation);
        ``B`` (3) m: decoupling point; ``z4`` (3): the joint-5 axis (DH numbering z4).
        """
        a2, a3, d1, d4, d5, d6 = self._dh
        q1, q2, q3, q4, q5, q6 = q
        c1, s1 = cos(q1), sin(q1)
        c2, s2 = cos(q2), sin(q2)
        q23 = q2 + q3
        c23, s23 = cos(q23), sin(q23)
        q234 = q23 + q4
        c234, s234 = cos(q234), sin(q234)
        c5, s5 = cos(q5), sin(q5)
        c6, s6 = cos(q6), sin(q6)

        # Joint axes z0..z5 (z1 = z2 = z3 = n is the normal of the arm plane).
        nx, ny = s1, -c1
        z4x, z4y, z4z = c1 * s234, s1 * s234, -c234
        x4x, x4y, x4z = c1 * c234, s1 * c234, s234
        z5x, z5y, z5z = c5 * s1 - s5 * x4x, -c5 * c1 - s5 * x4y, -s5 * x4z
        # Origins: p2 (elbow), p3 (wrist 1), B = p4, p5; the flange p6 = p5 + d6 z5.
        r2 = a2 * c2
        r3 = r2 + a3 * c23
        p2x, p2y, p2z = r2 * c1, r2 * s1, d1 + a2 * s2
        p3z = p2z + a3 * s23
        bx, by = r3 * c1 + d4 * s1, r3 * s1 - d4 * c1
        p5x, p5y, p5z = bx + d5 * z4x, by + d5 * z4y, p3z + d5 * z4z
        # Flange axes: x6 = c6 x5 + s6 y5, y6 = -s6 x5 + c6 y5, z6 = z5; x5 = c5 x4 + s5 n,
        # y5 = -z4.
        x5x, x5y, x5z = c5 * x4x + s5 * nx, c5 * x4y + s5 * ny, c5 * x4z
        x6x, x6y, x6z = c6 * x5x - s6 * z4x, c6 * x5y - s6 * z4y, c6 * x5z - s6 * z4z
        ns6 = -s6
        y6x, y6y, y6z = ns6 * x5x - c6 * z4x, ns6 * x5y - c6 * z4y, ns6 * x5z - c6 * z4z
        tx, ty, tz = self.tool_p
        tx6 = d6 + tz  # the tool offset along z6 adds to d6
        if tx or ty:
            px = p5x + x6x * tx + y6x * ty + z5x * tx6
            py = p5y + x6y * tx + y6y * ty + z5y * tx6
            pz = p5z + x6z * tx + y6z * ty + z5z * tx6
        else:  # the same sums without their zero terms
            px, py, pz = p5x + z5x * tx6, p5y + z5y * tx6, p5z + z5z * tx6
        R = (x6x, y6x, z5x, x6y, y6y, z5y, x6z, y6z, z5z)
        if self._tool_rotated:
            R = tuple((np.array(R).reshape(3, 3) @ self.tool_R).ravel().tolist())
        B = (bx, by, p3z)

        if decoupled:
            # Block Jacobian of (B, orientation): B moves with joints 1..3 only (Eq. 10).
            h1, h2 = p3z - d1, p3z - p2z
            J = (
                -by, ny * h1, ny * h2, 0.0, 0.0, 0.0,
                bx, -nx * h1, -nx * h2, 0.0, 0.0, 0.0,
                0.0, nx * by - ny * bx, nx * (by - p2y) - ny * (bx - p2x), 0.0, 0.0, 0.0,
                0.0, nx, nx, nx, z4x, z5x,
                0.0, ny, ny, ny, z4y, z5y,
                1.0, 0.0, 0.0, 0.0, z4z, z5z,
            )  # fmt: skip
            return (px, py, pz), R, J, B, (z4x, z4y, z4z)
        # TCP Jacobian, column i = [z_{i-1} x (p - o_{i-1}); z_{i-1}]. Joints 2..4 turn about
        # the horizontal n through p1 = (0, 0, d1), p2 and p3 (n has no z component).
        e1, e2, e3 = pz - d1, pz - p2z, pz - p3z
        dx, dy, dz = px - bx, py - by, pz - p3z
        ex, ey, ez = px - p5x, py - p5y, pz - p5z
        J = (
            -py, ny * e1, ny * e2, ny * e3, z4y * dz - z4z * dy, z5y * ez - z5z * ey,
            px, -nx * e1, -nx * e2, -nx * e3, z4z * dx - z4x * dz, z5z * ex - z5x * ez,
            0.0, nx * py - ny * px, nx * (py - p2y) - ny * (px - p2x),
            nx * (py - r3 * s1) - ny * (px - r3 * c1), z4x * dy - z4y * dx, z5x * ey - z5y * ex,
            0.0, nx, nx, nx, z4x, z5x,
            0.0, ny, ny, ny, z4y, z5y,
            1.0, 0.0, 0.0, 0.0, z4z, z5z,
        )  # fmt: skip
        return (px, py, pz), R, J, B, (z4x, z4y, z4z)

    def decoupling_point(self, p, R, q1: float, q5: float, z4: tuple) -> tuple:
        """Decoupling point B (3 floats, m) of the TCP pose ``(p, R)`` (3 floats, m; 9
        floats, row-major) on the shoulder branch nearest ``q1`` and the wrist side of
        ``q5`` (rad); ``z4`` (3 floats): the current joint-5 axis, kept when the pose is
        wrist-singular.

        The flange target gives ``p5 = p_E - d6 z6``; q1 follows from ``p5 . n = d4`` (the
        branch nearest the current q1), then ``z4 = sign(sin q5) n x z6 / |n x z6|`` and
        ``B = p5 - d5 z4`` (the flange is ``B + d5 z4 + d6 z5``, docs/mathematics.md).
        """
        d4, d5, d6 = self._dh[3:]
        if self._tool is None:  # flange = TCP: z6 is the last column of R
            z6x, z6y, z6z = R[2], R[5], R[8]
            p5x, p5y, p5z = p[0] - d6 * z6x, p[1] - d6 * z6y, p[2] - d6 * z6z
        else:  # the flange pose R tool_R^T, p - R_f tool_p (with numpy's matrix products)
            T = self._tool
            R_f = np.array(R).reshape(3, 3) @ T[:3, :3].T
            z6x, z6y, z6z = R_f[:, 2].tolist()
            p5x, p5y, p5z = (np.array(p) - R_f @ T[:3, 3] - d6 * R_f[:, 2]).tolist()
        rho = math.hypot(p5x, p5y)
        if rho > d4:
            phi = math.atan2(p5y, p5x)
            alpha = math.asin(d4 / rho)
            first, second = phi + alpha, phi + math.pi - alpha
            turn = 2 * math.pi
            near = abs(math.remainder(second - q1, turn)) < abs(math.remainder(first - q1, turn))
            q1 = second if near else first
        nx, ny = math.sin(q1), -math.cos(q1)
        c = ny * z6z, -nx * z6z, nx * z6y - ny * z6x  # n x z6, n = (nx, ny, 0)
        _PACK_3(self._c, 0, *c)
        cn = math.sqrt(float(self._c.dot(self._c)))  # numpy's dot: BLAS fuses multiply-adds
        if cn > 1e-6:
            k = 1.0 if math.sin(q5) >= 0.0 else -1.0
            z4 = (k * c[0] / cn, k * c[1] / cn, k * c[2] / cn)
        return p5x - d5 * z4[0], p5y - d5 * z4[1], p5z - d5 * z4[2]
