"""TCP pose and geometric Jacobian of a modified-DH arm on Python floats (the control loop's).

The same chain as ``models.DHModel`` of a modified table (``T_i = Rx(alpha_i) Tx(a_i) Rz(q_i)
Tz(d_i)``, joint i about z of frame i, then ``flange @ tcp``), written out joint by joint:
for n = 7 it costs a fifth of the numpy version's time on single configurations.
"""

from __future__ import annotations

import math

import numpy as np

from .robots import RobotParams

__all__ = ["ChainKinematics"]


class ChainKinematics:
    """Kinematics of the modified-DH ``arm`` with the flange -> TCP offset ``tcp`` (4, 4)."""

    def __init__(self, arm: RobotParams, tcp=None):
        if not arm.modified:
            raise ValueError(f"{arm.name}: the float kinematics take a modified-DH table")
        self._links = [
            (a, d, math.cos(alpha), math.sin(alpha)) for a, d, alpha in zip(arm.a, arm.d, arm.alpha)
        ]
        C = arm.flange_matrix @ (np.eye(4) if tcp is None else np.asarray(tcp, dtype=float))
        self._c_rot = C[:3, :3].T.tolist()  # columns of the constant rotation
        self._c_pos = C[:3, 3].tolist()

    def pose_jacobian(self, q) -> tuple[tuple, tuple, list]:
        """``(p, R, J)`` at ``q`` (n floats, rad): TCP position (3 floats, m), rotation (9
        floats, row-major) and Jacobian rows [v (m/s); w (rad/s)] (6 n floats, row-major)."""
        xx, xy, xz, yx, yy, yz, zx, zy, zz = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        px = py = pz = 0.0
        axes = []
        for (a, d, ca, sa), qi in zip(self._links, q):
            # R Rx(alpha): x stays, y' = ca y + sa z, z' = -sa y + ca z; the origin moves a x.
            px, py, pz = px + a * xx, py + a * xy, pz + a * xz
            y1x, y1y, y1z = ca * yx + sa * zx, ca * yy + sa * zy, ca * yz + sa * zz
            zx, zy, zz = ca * zx - sa * yx, ca * zy - sa * yy, ca * zz - sa * yz
            # ... Rz(q): x'' = c x + s y', y'' = -s x + c y'; then d along z.
            c, s = math.cos(qi), math.sin(qi)
            xx, xy, xz, yx, yy, yz = (
                c * xx + s * y1x,
                c * xy + s * y1y,
                c * xz + s * y1z,
                c * y1x - s * xx,
                c * y1y - s * xy,
                c * y1z - s * xz,
            )
            px, py, pz = px + d * zx, py + d * zy, pz + d * zz
            axes.append((zx, zy, zz, px, py, pz))
        t0, t1, t2 = self._c_pos  # TCP = frame n's origin + R_n t
        ex = px + t0 * xx + t1 * yx + t2 * zx
        ey = py + t0 * xy + t1 * yy + t2 * zy
        ez = pz + t0 * xz + t1 * yz + t2 * zz
        # Column k of R_n C_R is R_n (column k of C_R) = c0 x + c1 y + c2 z.
        cols = [
            (c0 * xx + c1 * yx + c2 * zx, c0 * xy + c1 * yy + c2 * zy, c0 * xz + c1 * yz + c2 * zz)
            for c0, c1, c2 in self._c_rot
        ]
        R = (
            cols[0][0], cols[1][0], cols[2][0],
            cols[0][1], cols[1][1], cols[2][1],
            cols[0][2], cols[1][2], cols[2][2],
        )  # fmt: skip
        # Column i = [z_i x (p - o_i); z_i], then transposed to rows.
        cols = [
            (zy * (ez - oz) - zz * (ey - oy), zz * (ex - ox) - zx * (ez - oz),
             zx * (ey - oy) - zy * (ex - ox), zx, zy, zz)
            for zx, zy, zz, ox, oy, oz in axes
        ]  # fmt: skip
        vx, vy, vz, wx, wy, wz = zip(*cols)
        return (ex, ey, ez), R, [*vx, *vy, *vz, *wx, *wy, *wz]
