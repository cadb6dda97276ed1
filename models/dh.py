"""``DHModel``: UR's official Denavit-Hartenberg forward kinematics and geometric Jacobian."""

from __future__ import annotations

import numpy as np

from .kinematic_model import KinematicModel

__all__ = ["DHModel", "dh_frames", "chain_transforms"]


def dh_frames(q: np.ndarray, d, a, alpha) -> np.ndarray:
    """Frames 0..n of a standard DH chain ``T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.

    ``q``: (..., n) joint angles (rad). Returns (..., n + 1, 4, 4); frame 0 is the identity.
    """
    q = np.asarray(q, dtype=float)
    c, s = np.cos(q), np.sin(q)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(q.shape + (4, 4))
    T[..., 0, 0] = c
    T[..., 0, 1] = -s * ca
    T[..., 0, 2] = s * sa
    T[..., 0, 3] = c * a
    T[..., 1, 0] = s
    T[..., 1, 1] = c * ca
    T[..., 1, 2] = -c * sa
    T[..., 1, 3] = s * a
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return chain_transforms(T)


def chain_transforms(T: np.ndarray) -> np.ndarray:
    """Frames 0..n from the link transforms ``T`` (..., n, 4, 4): ``F_i = T_1 ... T_i``."""
    n = T.shape[-3]
    F = np.empty(T.shape[:-3] + (n + 1, 4, 4))
    F[..., 0, :, :] = np.eye(4)
    for i in range(n):
        F[..., i + 1, :, :] = F[..., i, :, :] @ T[..., i, :, :]
    return F


def geometric_jacobian(F: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Jacobian of revolute joints about the z axes of frames 0..n-1 of ``F``, at ``point``.

    ``F``: (..., n + 1, 4, 4) frames; ``point``: (..., 3). Returns (..., 6, n), rows [v; w].
    """
    z = F[..., :-1, :3, 2]
    p = F[..., :-1, :3, 3]
    v = np.cross(z, point[..., None, :] - p)
    return np.concatenate([np.swapaxes(v, -1, -2), np.swapaxes(z, -1, -2)], axis=-2)


class DHModel(KinematicModel):
    """UR's official DH model; base = DH frame 0, flange = DH frame 6 (== ROS tool0)."""

    def frames(self, q) -> np.ndarray:
        """DH frames 0..6, (..., 7, 4, 4)."""
        r = self.robot
        return dh_frames(self._q(q), r.dh_d, r.dh_a, r.dh_alpha)

    def jacobian(self, q) -> np.ndarray:
        """Flange geometric Jacobian, rows [v; w] in DH frame 0, (..., 6, 6)."""
        F = self.frames(q)
        return geometric_jacobian(F, F[..., -1, :3, 3])
