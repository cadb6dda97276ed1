"""``ChainModel``: forward kinematics and geometric Jacobian of an :class:`ArmParams` chain.

Vectorised over configurations of shape (n,) or (N, n) (rad), like :mod:`models.dh`.
"""

from __future__ import annotations

import numpy as np

from .arm import ArmParams
from .dh import chain_transforms, dh_frames, geometric_jacobian
from .validation import as_config

__all__ = ["ChainModel", "mdh_frames"]


def mdh_frames(q: np.ndarray, d, a, alpha) -> np.ndarray:
    """Frames 0..n of a modified (Craig) DH chain ``T_i = Rx(alpha_i) Tx(a_i) Rz(q_i) Tz(d_i)``.

    ``q``: (..., n) joint angles (rad). Returns (..., n + 1, 4, 4); frame 0 is the identity.
    """
    q = np.asarray(q, dtype=float)
    c, s = np.cos(q), np.sin(q)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(q.shape + (4, 4))
    T[..., 0, 0] = c
    T[..., 0, 1] = -s
    T[..., 0, 3] = a
    T[..., 1, 0] = s * ca
    T[..., 1, 1] = c * ca
    T[..., 1, 2] = -sa
    T[..., 1, 3] = -sa * d
    T[..., 2, 0] = s * sa
    T[..., 2, 1] = c * sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = ca * d
    T[..., 3, 3] = 1.0
    return chain_transforms(T)


class ChainModel:
    """Kinematics of an :class:`ArmParams` arm; base = DH frame 0, flange = ``arm.flange``."""

    def __init__(self, arm: ArmParams):
        if not isinstance(arm, ArmParams):
            raise ValueError(f"arm must be an ArmParams, got {type(arm).__name__}")
        self.arm = arm
        self.dof = arm.dof
        self._flange = arm.flange_matrix
        self._frames_fn = mdh_frames if arm.modified else dh_frames

    def _q(self, q) -> np.ndarray:
        return as_config(q, self.dof)

    def frames(self, q) -> np.ndarray:
        """DH frames 0..n and the flange, (..., n + 2, 4, 4)."""
        q = self._q(q)
        a = self.arm
        F = self._frames_fn(q, a.d, a.a, a.alpha)
        return np.concatenate([F, (F[..., -1, :, :] @ self._flange)[..., None, :, :]], axis=-3)

    def axis_frames(self, q) -> np.ndarray:
        """Per joint i, a frame whose z axis is joint i's axis and whose origin lies on it.

        Standard DH: frames 0..n-1; modified DH: frames 1..n. Returns (..., n, 4, 4).
        """
        return self.select_axes(self.frames(q))

    def select_axes(self, F: np.ndarray) -> np.ndarray:
        """The joint-axis frames out of :meth:`frames` output ``F``, (..., n, 4, 4)."""
        return F[..., 1 : self.dof + 1, :, :] if self.arm.modified else F[..., : self.dof, :, :]

    def fk(self, q) -> np.ndarray:
        """Flange pose in the base frame, (..., 4, 4)."""
        return self.frames(q)[..., -1, :, :]

    def jacobian(self, q) -> np.ndarray:
        """Flange geometric Jacobian, rows [v (m/s); w (rad/s)], base frame, (..., 6, n)."""
        return self.fk_and_jacobian(q)[1]

    def fk_and_jacobian(self, q, tcp=None) -> tuple[np.ndarray, np.ndarray]:
        """Pose (..., 4, 4) and geometric Jacobian (..., 6, n) of the flange, or of the point
        and frame ``flange @ tcp`` when a (4, 4) ``tcp`` offset (m) is given; one FK pass."""
        F = self.frames(q)
        T = F[..., -1, :, :] if tcp is None else F[..., -1, :, :] @ tcp
        A = np.concatenate([self.select_axes(F), F[..., -1:, :, :]], axis=-3)
        return T, geometric_jacobian(A, T[..., :3, 3])

    def __repr__(self) -> str:
        return f"ChainModel({self.arm.name})"
