"""Small rigid-body helpers, vectorised over leading axes (angles in rad, lengths in m)."""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "homogeneous",
    "skew",
    "rotation_error",
    "rotation_error_floats",
    "rotation_vector",
    "clip_norm",
    "rpy_matrix",
]


def rot_x(t) -> np.ndarray:
    """Rotation about x by ``t``; shape ``t.shape + (3, 3)``."""
    t = np.asarray(t, dtype=float)
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(t.shape + (3, 3))


def rot_y(t) -> np.ndarray:
    """Rotation about y by ``t``; shape ``t.shape + (3, 3)``."""
    t = np.asarray(t, dtype=float)
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(t.shape + (3, 3))


def rot_z(t) -> np.ndarray:
    """Rotation about z by ``t``; shape ``t.shape + (3, 3)``."""
    t = np.asarray(t, dtype=float)
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(t.shape + (3, 3))


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def homogeneous(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Stack rotations (..., 3, 3) and positions (..., 3) into transforms (..., 4, 4)."""
    R = np.asarray(R, dtype=float)
    p = np.asarray(p, dtype=float)
    T = np.zeros(np.broadcast_shapes(R.shape[:-2], p.shape[:-1]) + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def skew(v) -> np.ndarray:
    """Cross-product matrix ``[v]x`` of vectors (..., 3)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([z, -w, y, w, z, -x, -y, x, z], axis=-1).reshape(v.shape[:-1] + (3, 3))


def rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of ``R_target R^T`` (base frame): the angular error to close."""
    E = np.asarray(R_target) @ np.swapaxes(np.asarray(R), -1, -2)
    v = 0.5 * np.stack(
        [E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]],
        axis=-1,
    )
    s = np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(E, axis1=-2, axis2=-1) - 1.0)
    angle = np.arctan2(s, c)
    out = np.where((s > 1e-9)[..., None], v * (angle / np.where(s > 1e-9, s, 1.0))[..., None], v)
    near_pi = (c < -0.99) & (s < 1e-3)
    if np.any(near_pi):
        # Near pi the antisymmetric part vanishes: the axis is the eigenvector of the
        # symmetric part with eigenvalue +1, signed like the (small) antisymmetric part.
        sym = 0.5 * (E[near_pi] + np.swapaxes(E[near_pi], -1, -2))
        _, vecs = np.linalg.eigh(sym)
        axes = vecs[..., :, -1]
        sign = np.where(np.sum(axes * v[near_pi], axis=-1) < 0.0, -1.0, 1.0)
        out[near_pi] = axes * (sign * angle[near_pi])[..., None]
    return out


def rotation_error_floats(R_target, R) -> tuple[float, float, float]:
    """Rotation vector (rad, base frame) of ``R_target R^T`` ((3, 3) arrays) as floats: the
    angular error to close (the control loop's form of :func:`rotation_error`)."""
    return rotation_vector((R_target @ R.T).tolist())


def rotation_vector(E: list) -> tuple[float, float, float]:
    """Rotation vector (rad) of the rotation ``E`` (3 rows of 3 floats)."""
    (e00, e01, e02), (e10, e11, e12), (e20, e21, e22) = E
    vx = 0.5 * (e21 - e12)
    vy = 0.5 * (e02 - e20)
    vz = 0.5 * (e10 - e01)
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (e00 + e11 + e22 - 1.0)
    angle = math.atan2(s, c)
    if s > 1e-6 or c > 0.0:
        k = angle / s if s > 1e-12 else 1.0
        return vx * k, vy * k, vz * k
    # Half a turn: the axis is the column of (E + I) / 2 with the largest norm.
    B = [
        [0.5 * (v + (1.0 if i == j else 0.0)) for j, v in enumerate(row)] for i, row in enumerate(E)
    ]
    i = max(range(3), key=lambda n: B[n][n])
    scale = math.sqrt(max(B[i][i], 1e-300))
    return tuple(B[n][i] / scale * angle for n in range(3))


def clip_norm(x: float, y: float, z: float, limit: float):
    """``(x, y, z)`` scaled down to the norm ``limit`` if it is longer."""
    n = math.sqrt(x * x + y * y + z * z)
    if n > limit:
        k = limit / n
        return x * k, y * k, z * k
    return x, y, z
