"""``DHModel``: forward kinematics and geometric Jacobian of any :class:`RobotParams` DH table.

Both conventions of :mod:`models.robots` (standard DH, UR's tables; modified DH, the
Panda's), then the fixed ``robot.flange``. Vectorised over configurations of shape (n,) or
(N, n) (rad). For a UR the model is UR's official DH model: base = DH frame 0, flange = DH
frame 6 (== ROS tool0).

With numba (the ``[fast]`` extra) ``DHModel.frames``, ``fk``, ``jacobian`` and
``fk_and_jacobian`` run the kernels of :mod:`models.compiled_kinematics`, one compiled call per
public call; the numpy chain here (``dh_frames``, ``mdh_frames``, ``reference_frames``) is the
reference implementation and the path without numba (or with ``SPHERIFY_NO_JIT=1``). Both
agree to rounding.
"""

from __future__ import annotations

import numpy as np

from . import compiled_kinematics as _kernels
from .kinematic_model import KinematicModel

__all__ = [
    "DHFloatKinematics",
    "DHModel",
    "dh_frames",
    "mdh_frames",
    "chain_transforms",
    "geometric_jacobian",
]

#: True when DHModel runs the compiled kernels (numba available, not switched off).
_COMPILED = _kernels.AVAILABLE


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
    return _axes_jacobian(F[..., :-1, :, :], point)


def _axes_jacobian(A: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Jacobian of revolute joints about the z axes of the frames ``A`` (..., n, 4, 4) (each
    origin on its axis), at ``point`` (..., 3). Returns (..., 6, n), rows [v; w]."""
    z = A[..., :3, 2]
    p = A[..., :3, 3]
    v = np.cross(z, point[..., None, :] - p)
    return np.concatenate([np.swapaxes(v, -1, -2), np.swapaxes(z, -1, -2)], axis=-2)


class DHModel(KinematicModel):
    """Kinematics of ``robot``'s DH table: base = DH frame 0, flange = frame n ``@ flange``."""

    def __init__(self, robot):
        super().__init__(robot)
        self._flange = robot.flange_matrix
        self._plain_flange = bool(np.array_equal(self._flange, np.eye(4)))
        self._frames_fn = mdh_frames if robot.modified else dh_frames
        alpha = np.asarray(robot.alpha)
        #: The kernels' DH table (n, 4): d, a (m), cos alpha, sin alpha.
        self._table = np.ascontiguousarray(
            np.stack([robot.d, robot.a, np.cos(alpha), np.sin(alpha)], axis=1)
        )
        self._flange_point = np.ascontiguousarray(self._flange[:3, 3])  # in frame n (m)

    def frames(self, q) -> np.ndarray:
        """DH frames 0..n and the flange, (..., n + 2, 4, 4)."""
        if not _COMPILED:
            return self.reference_frames(q)
        q = self._q(q)
        F = _kernels.dh_frames(_rows(q), self._table, self.robot.modified)
        if not self._plain_flange:
            F[:, -1] = F[:, -2] @ self._flange
        return F[0] if q.ndim == 1 else F

    def reference_frames(self, q) -> np.ndarray:
        """:meth:`frames` through the numpy chain (the reference implementation)."""
        r = self.robot
        F = self._frames_fn(self._q(q), r.d, r.a, r.alpha)
        last = F[..., -1:, :, :]
        flange = last if self._plain_flange else last @ self._flange
        return np.concatenate([F, flange], axis=-3)

    def axis_frames(self, q) -> np.ndarray:
        """Per joint i, a frame whose z axis is joint i's axis and whose origin lies on it.

        Standard DH: frames 0..n-1; modified DH: frames 1..n. Returns (..., n, 4, 4).
        """
        return self.select_axes(self.frames(q))

    def select_axes(self, F: np.ndarray) -> np.ndarray:
        """The joint-axis frames out of :meth:`frames` output ``F``, (..., n, 4, 4)."""
        n = self.robot.dof
        return F[..., 1 : n + 1, :, :] if self.robot.modified else F[..., :n, :, :]

    def fk(self, q) -> np.ndarray:
        """Flange pose in DH frame 0, (..., 4, 4) (m)."""
        if not _COMPILED:
            return self.reference_frames(q)[..., -1, :, :]
        q = self._q(q)
        T = _kernels.dh_poses(_rows(q), self._table, self.robot.modified)
        T = T[0] if q.ndim == 1 else T
        return T if self._plain_flange else _times(T, self._flange)

    def jacobian(self, q) -> np.ndarray:
        """Flange geometric Jacobian, rows [v (m/s); w (rad/s)] in DH frame 0, (..., 6, n)."""
        return self.fk_and_jacobian(q)[1]

    def fk_and_jacobian(self, q, tcp=None) -> tuple[np.ndarray, np.ndarray]:
        """Pose (..., 4, 4) and geometric Jacobian (..., 6, n) of the flange, or of the point
        and frame ``flange @ tcp`` when a (4, 4) ``tcp`` offset (m) is given; one FK pass."""
        if not _COMPILED:
            return self.reference_fk_and_jacobian(q, tcp)
        q = self._q(q)
        if tcp is None:
            point = self._flange_point
        else:
            tcp = _as_tcp(tcp)
            point = np.ascontiguousarray((self._flange @ tcp)[:3, 3])
        T, J = _kernels.dh_poses_jacobians(_rows(q), self._table, self.robot.modified, point)
        T, J = (T[0], J[0]) if q.ndim == 1 else (T, J)
        T = T if self._plain_flange else _times(T, self._flange)
        return (T, J) if tcp is None else (_times(T, tcp), J)

    def reference_fk_and_jacobian(self, q, tcp=None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`fk_and_jacobian` through the numpy chain (the reference implementation)."""
        F = self.reference_frames(q)
        T = F[..., -1, :, :] if tcp is None else F[..., -1, :, :] @ tcp
        return T, _axes_jacobian(self.select_axes(F), T[..., :3, 3])


def _as_tcp(tcp) -> np.ndarray:
    """``tcp`` as a (4, 4) float array (m); ValueError otherwise."""
    arr = np.asarray(tcp, dtype=float)
    if arr.shape != (4, 4):
        raise ValueError(f"tcp must have shape (4, 4), got {arr.shape}")
    return arr


def _times(T: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``T @ M`` of poses (..., 4, 4) and a fixed (4, 4) transform, the reference's numpy
    product (``ndarray.dot`` for one pose: the same BLAS result at a third of the cost)."""
    return T.dot(M) if T.ndim == 2 else T @ M


def _rows(q: np.ndarray) -> np.ndarray:
    """Checked configurations (n,) or (N, n) as the kernels' C-contiguous (N, n) rows."""
    return np.ascontiguousarray(q.reshape(-1, q.shape[-1]))


class DHFloatKinematics:
    """``pose_jacobian(q) -> (p, R, J)`` as floats (3, 9 row-major, 6 n row-major) of any DH
    table with the flange -> TCP offset ``tcp`` (4, 4), through :class:`DHModel`'s numpy
    reference: the fallback where no family's closed form applies (a calibrated table)."""

    def __init__(self, robot, tcp=None):
        self._dh = DHModel(robot)
        self._tcp = np.eye(4) if tcp is None else np.asarray(tcp, dtype=float)

    def pose_jacobian(self, q):
        T, J = self._dh.reference_fk_and_jacobian(np.asarray(q, dtype=float), self._tcp)
        return tuple(T[:3, 3].tolist()), tuple(T[:3, :3].ravel().tolist()), J.ravel().tolist()
