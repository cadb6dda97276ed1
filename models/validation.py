"""Input checks at the API boundary: clear ``ValueError`` messages, never silent NaN."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["as_config", "as_pose", "as_rotation"]


def as_config(q, dof: int = 6, name: str = "q") -> np.ndarray:
    """``q`` as a float array of shape ``(dof,)`` or ``(N, dof)`` (rad), finite."""
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {type(q).__name__}") from exc
    if arr.ndim not in (1, 2) or arr.shape[-1] != dof:
        raise ValueError(f"{name} must have shape ({dof},) or (N, {dof}), got {arr.shape}")
    finite = all(map(math.isfinite, arr.tolist())) if arr.ndim == 1 else np.isfinite(arr).all()
    if not finite:
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
    return arr


def as_rotation(R, name: str = "R", tol: float = 1e-6) -> np.ndarray:
    """``R`` as a (3, 3) proper rotation matrix (orthonormal to ``tol``, det +1)."""
    arr = np.asarray(R, dtype=float)
    if arr.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    err = np.abs(arr.T @ arr - np.eye(3)).max()
    if err > tol or np.linalg.det(arr) < 0.0:
        raise ValueError(
            f"{name} must be a proper rotation (R^T R = I, det R = +1); "
            f"orthonormality error {err:.2e} > {tol:.0e}"
        )
    return arr


def as_pose(T, name: str = "pose", tol: float = 1e-6) -> np.ndarray:
    """``T`` as a (4, 4) homogeneous transform with a proper rotation block."""
    arr = np.asarray(T, dtype=float)
    if arr.shape != (4, 4):
        raise ValueError(f"{name} must have shape (4, 4), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    if np.abs(arr[3] - (0.0, 0.0, 0.0, 1.0)).max() > tol:
        raise ValueError(f"{name} must have last row (0, 0, 0, 1), got {arr[3]}")
    as_rotation(arr[:3, :3], name=f"{name}[:3, :3]", tol=tol)
    return arr
