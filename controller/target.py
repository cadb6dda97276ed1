"""TCP targets: a pose (4x4, or position + unit quaternion) and an optional feed-forward twist."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Target", "as_target", "parse_target", "quat_to_matrix"]

_ORTHO_TOL = 1e-6
_QUAT_TOL = 1e-6


def quat_to_matrix(quat) -> np.ndarray:
    """Rotation matrix of a unit quaternion ``(w, x, y, z)`` (MuJoCo's order)."""
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class Target:
    """A TCP target in the robot base frame: ``position`` (3,) m, ``rotation`` (3, 3), and a
    feed-forward ``twist`` (6,) = [v (m/s); w (rad/s)] of the reference (zeros if static).
    Checked at construction (shapes, finiteness, a proper rotation): ``ValueError``."""

    position: np.ndarray
    rotation: np.ndarray
    twist: np.ndarray = None

    def __post_init__(self) -> None:
        p = _array(self.position, (3,), "target position")
        R = _array(self.rotation, (3, 3), "target rotation")
        _check_rotation(R.ravel().tolist(), "target rotation")
        tw = _NO_TWIST if self.twist is None or self.twist is _NO_TWIST else None
        if tw is None:
            tw = _array(self.twist, (6,), "twist")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "twist", tw)

    @classmethod
    def from_pose(cls, pose, twist=None) -> Target:
        return as_target(pose, twist)


_NO_TWIST = np.zeros(6)
_NO_TWIST.flags.writeable = False


def _array(x, shape: tuple, name: str) -> np.ndarray:
    """``x`` as a finite float array of ``shape``, or a ValueError naming ``name``."""
    try:
        arr = np.array(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{name} must be numbers of shape {shape}, got {type(x).__name__}"
        ) from exc
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    _finite(arr, name)
    return arr


def _finite(arr: np.ndarray, name: str) -> None:
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite (no NaN or inf)")


def _check_rotation(R, name: str) -> None:
    """Orthonormality (to 1e-6) and det +1 of a rotation given flat (9 floats, row-major)."""
    a, b, c, d, e, f, g, h, i = R
    err = max(
        abs(a * a + d * d + g * g - 1.0),
        abs(b * b + e * e + h * h - 1.0),
        abs(c * c + f * f + i * i - 1.0),
        abs(a * b + d * e + g * h),
        abs(a * c + d * f + g * i),
        abs(b * c + e * f + h * i),
    )
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if not err <= _ORTHO_TOL or det < 0.0:
        raise ValueError(f"{name} must be orthonormal with det +1 (error {err:.1e})")


def as_target(target, twist=None) -> Target:
    """Parse a 4x4 pose, a ``(position, quaternion_wxyz)`` pair or a :class:`Target`."""
    if isinstance(target, Target) and twist is None:
        return target
    p, R, tw = parse_target(target, twist)
    twist = _NO_TWIST if tw is None else np.array(tw)
    return Target(np.array(p), np.array(R).reshape(3, 3), twist)


def parse_target(target, twist=None) -> tuple:
    """``(position, rotation, twist)`` of a target as Python floats (the control loop's form).

    ``position``: 3 floats (m); ``rotation``: 9 floats, row-major; ``twist``: 6 floats
    [m/s; rad/s], or ``None`` when the target has none. Accepts what :func:`as_target`
    accepts and raises the same ``ValueError``; a :class:`Target` without a new ``twist``
    is taken as it is.
    """
    if isinstance(target, Target):
        if twist is None:
            tw = None if target.twist is _NO_TWIST else _floats(target.twist)
            return _floats(target.position), _floats(target.rotation), tw
        target = (target.position, target.rotation)
    if isinstance(target, tuple) and len(target) == 2:
        p, R = _parse_pair(target)
    else:
        try:
            T = np.asarray(target, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"target must be a 4x4 pose, got {type(target).__name__}") from exc
        if T.shape != (4, 4):
            raise ValueError(
                f"target must be a 4x4 pose, a (position, quaternion) pair or a Target, "
                f"got shape {T.shape}"
            )
        rows = T.tolist()
        if not math.isfinite(sum(map(sum, rows))):
            raise ValueError("target pose must be finite (no NaN or inf)")
        (a, b, c, x), (d, e, f, y), (g, h, i, z), last = rows
        if abs(last[0]) + abs(last[1]) + abs(last[2]) + abs(last[3] - 1.0) > _ORTHO_TOL:
            raise ValueError(f"target pose must have last row (0, 0, 0, 1), got {last}")
        p, R = (x, y, z), (a, b, c, d, e, f, g, h, i)
    _check_rotation(R, "target rotation")
    if twist is None:
        return p, R, None
    tw = np.asarray(twist, dtype=float)
    if tw.shape != (6,):
        raise ValueError(f"twist must have shape (6,) [v; w], got {tw.shape}")
    _finite(tw, "twist")
    return p, R, tw.tolist()


def _parse_pair(target: tuple) -> tuple:
    """Position (3 floats) and rotation (9 floats) of a ``(position, orientation)`` pair."""
    p = np.asarray(target[0], dtype=float)
    rot = np.asarray(target[1], dtype=float)
    if p.shape != (3,):
        raise ValueError(f"target position must have shape (3,), got {p.shape}")
    _finite(p, "target position")
    if rot.shape == (4,):
        _finite(rot, "target quaternion")
        norm = math.sqrt(float(rot @ rot))
        if abs(norm - 1.0) > _QUAT_TOL:
            raise ValueError(f"target quaternion must have unit norm, got norm {norm:.9f}")
        return p.tolist(), quat_to_matrix(rot).ravel().tolist()
    if rot.shape == (3, 3):
        _finite(rot, "target rotation")
        return p.tolist(), rot.ravel().tolist()
    raise ValueError(
        f"target orientation must be a quaternion (4,) or a matrix (3, 3), got {rot.shape}"
    )


def _floats(x) -> list:
    """The entries of an array-like as a flat list of floats."""
    return np.asarray(x, dtype=float).ravel().tolist()
