"""``GeneralDecoupledModel``: the paper's decoupled model for n = 6 and n = 7, from a DH table.

Rodriguez-Guerra et al. (2023), Sec. 3. The decoupling point B is the point where the axes
of joints n-2 and n-1 meet. It lies on axis n-2, so it is fixed in link n-3 and moves with
q1..q_{n-3} only; it lies on axis n-1, so it is also fixed in link n-1, which carries the
flange E when E lies on axis n. Then |F B| (F: the origin of joint n-3's axis frame, the
paper's elbow) and |B E| are constant (Fig. 1), and the Jacobian of ``(p_B, orientation)``
is block lower-triangular (Eq. 10)::

    J = [[J11, 0  ],     J11 = [z_i x (p_B - p_i)]_{i=1..n-3}    (3 x (n-3))
         [J21, J22]]     J21 = [z_1 .. z_{n-3}],  J22 = [z_{n-2} z_{n-1} z_n]

with z_i, p_i the axis and a point of joint i. Measures (Eqs. 11-12): the arm measure is
``det J11`` for n = 6 and ``sqrt(det(J11 J11^T))`` for n = 7 (the arm part is redundant);
the wrist measure is ``det J22``. For n = 6, ``det J = det J11 det J22`` (Eq. 11). For n = 7
the arm measure vanishing makes J rank-deficient, but ``det J22 = 0`` alone does not: the
self-motion of joints 1..4 (null space of J11, B fixed) turns the wrist and generically
supplies the lost angular direction, so J keeps rank 6 unless that rotation is also
orthogonal to the left null vector of J22.

Gradients are exact: ``d z_i / d q_j = z_j x z_i`` and ``d c_i / d q_j = z_j x c_i``
(j <= i) or ``z_i x c_j`` (j > i) for the columns ``c_i`` of J11, with the determinants
differentiated through their adjugates.
"""

from __future__ import annotations

import numpy as np

from .arm import ArmParams
from .chain import ChainModel
from .se3 import skew

__all__ = ["GeneralDecoupledModel"]

#: Tolerance (m) of the structural checks (axes meeting, constant distances).
STRUCTURE_TOL = 1e-9


def _cofactors(M: np.ndarray) -> np.ndarray:
    """Rows k: the cofactor vectors of the columns of (..., 3, 3) ``M``, so that
    ``d det M = sum_k dM[:, k] . K[k]``; for symmetric M this is adj(M)."""
    c = np.swapaxes(M, -1, -2)
    return np.cross(np.roll(c, -1, axis=-2), np.roll(c, -2, axis=-2))


class GeneralDecoupledModel:
    """The decoupled model of a 6- or 7-DoF :class:`ArmParams` arm (base = DH frame 0).

    Raises ``ValueError`` when the axes of joints n-2 and n-1 do not meet, or when |F B| or
    |B E| is not constant (e.g. a flange off the last joint's axis).
    """

    def __init__(self, arm: ArmParams):
        self.chain = ChainModel(arm)
        self.arm = arm
        self.dof = n = arm.dof
        if n not in (6, 7):
            raise ValueError(f"the decoupled model is defined for 6 or 7 joints, got {n}")
        #: number of arm joints, n - 3 (columns of J11)
        self.n_arm = n - 3
        rng = np.random.default_rng(0)
        Q = rng.uniform(arm.q_min, arm.q_max, size=(32, n))
        F = self.chain.frames(Q)
        A = self.chain.select_axes(F)
        t = self._meeting_offset(A)
        #: B = p_{n-2} + offset * z_{n-2} (m): B on joint n-2's axis, in its axis frame.
        self.offset = float(t[0])
        B = A[:, n - 3, :3, 3] + self.offset * A[:, n - 3, :3, 2]
        fb = np.linalg.norm(B - A[:, n - 4, :3, 3], axis=-1)
        be = np.linalg.norm(F[:, -1, :3, 3] - B, axis=-1)
        for name, dist in (("|F B|", fb), ("|B E|", be)):
            if np.ptp(dist) > STRUCTURE_TOL:
                raise ValueError(
                    f"{arm.name}: {name} varies by {np.ptp(dist):.3g} m over configurations, "
                    "so the wrist cannot be spherified (the flange must lie on joint n's axis)"
                )
        #: |F B| (m): elbow (joint n-3's axis-frame origin) to the decoupling point.
        self.r_fb = float(fb[0])
        #: |B E| = r (m): decoupling point to the flange, paper Eq. 1b.
        self.r_be = float(be[0])

    def _meeting_offset(self, A: np.ndarray) -> np.ndarray:
        """Offsets t along axis n-2 of its meeting point with axis n-1, per configuration."""
        n, name = self.dof, self.arm.name
        p1, z1 = A[:, n - 3, :3, 3], A[:, n - 3, :3, 2]
        p2, z2 = A[:, n - 2, :3, 3], A[:, n - 2, :3, 2]
        normal = np.cross(z1, z2)
        sin2 = np.sum(normal * normal, axis=-1)
        if np.any(sin2 < 1e-12):
            raise ValueError(f"{name}: the axes of joints {n - 2} and {n - 1} are parallel")
        gap = np.abs(np.sum((p2 - p1) * normal, axis=-1)) / np.sqrt(sin2)
        if gap.max() > STRUCTURE_TOL:
            raise ValueError(
                f"{name}: the axes of joints {n - 2} and {n - 1} are skew (distance "
                f"{gap.max():.4g} m); they must meet for the decoupled model"
            )
        t = np.sum(np.cross(p2 - p1, z2) * normal, axis=-1) / sin2
        if np.ptp(t) > STRUCTURE_TOL:
            raise ValueError(f"{name}: the meeting point of axes {n - 2}, {n - 1} is not fixed")
        return t

    # -- geometry ----------------------------------------------------------------------------
    def _axes(self, q):
        F = self.chain.frames(q)
        A = self.chain.select_axes(F)
        z, p = A[..., :3, 2], A[..., :3, 3]
        m = self.n_arm
        B = p[..., m, :] + self.offset * z[..., m, :]
        return F, z, p, B

    def fk(self, q) -> np.ndarray:
        """Flange pose in the base frame, (..., 4, 4)."""
        return self.chain.fk(q)

    def wrist_point(self, q) -> np.ndarray:
        """Decoupling point B (m), (..., 3); depends on q1..q_{n-3} only."""
        return self._axes(q)[3]

    @staticmethod
    def _j11_cols(z, p, B, m):
        return np.cross(z[..., :m, :], B[..., None, :] - p[..., :m, :])  # (..., m, 3)

    def j11(self, q) -> np.ndarray:
        """J11 = d p_B / d(q1..q_{n-3}) (m/rad), (..., 3, n-3), Eq. 10."""
        _, z, p, B = self._axes(q)
        return np.swapaxes(self._j11_cols(z, p, B, self.n_arm), -1, -2)

    def j21(self, q) -> np.ndarray:
        """J21 = [z_1 .. z_{n-3}], (..., 3, n-3)."""
        return np.swapaxes(self._axes(q)[1][..., : self.n_arm, :], -1, -2)

    def j22(self, q) -> np.ndarray:
        """J22 = [z_{n-2} z_{n-1} z_n], the wrist axes, (..., 3, 3), Eq. 10."""
        return np.swapaxes(self._axes(q)[1][..., self.n_arm :, :], -1, -2)

    def jacobian(self, q) -> np.ndarray:
        """Block Jacobian of (p_B, orientation), rows [v_B; w], (..., 6, n), Eq. 10."""
        _, z, p, B = self._axes(q)
        return self._block(z, p, B)

    def _block(self, z, p, B):
        m = self.n_arm
        J = np.zeros(z.shape[:-2] + (6, self.dof))
        J[..., :3, :m] = np.swapaxes(self._j11_cols(z, p, B, m), -1, -2)
        J[..., 3:, :] = np.swapaxes(z, -1, -2)
        return J

    def tcp_jacobian(self, q) -> np.ndarray:
        """Exact flange Jacobian from the blocks, rows [v; w], (..., 6, n).

        B and E are both fixed in link n-1, so ``v_E = v_B + w_{n-1} x (p_E - p_B)`` with
        ``w_{n-1}`` the angular velocity of link n-1 (joints 1..n-1).
        """
        F, z, p, B = self._axes(q)
        J = self._block(z, p, B)
        offset = F[..., -1, :3, 3] - B
        J[..., :3, :-1] -= skew(offset) @ J[..., 3:, :-1]
        return J

    # -- measures and gradients ---------------------------------------------------------------
    def _arm_terms(self, q):
        _, z, p, B = self._axes(q)
        m = self.n_arm
        C = self._j11_cols(z, p, B, m)  # (..., m, 3): column i of J11
        zj = z[..., :m, None, :]
        # H[..., j, i, :] = d c_i / d q_j for the arm joints j (wrist joints do not move B).
        below = np.cross(zj, C[..., None, :, :])  # z_j x c_i
        above = np.cross(z[..., None, :m, :], C[..., :, None, :])  # z_i x c_j
        jj, ii = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
        H = np.where((jj <= ii)[..., None], below, above)
        return np.swapaxes(C, -1, -2), H

    def arm_measure(self, q) -> np.ndarray:
        """det J11 (n = 6, m^3) or sqrt(det(J11 J11^T)) (n = 7, m^3), Eqs. 11-13."""
        J11 = self.j11(q)
        if self.dof == 6:
            return np.linalg.det(J11)
        return np.sqrt(np.maximum(np.linalg.det(J11 @ np.swapaxes(J11, -1, -2)), 0.0))

    def arm_measure_grad(self, q) -> np.ndarray:
        """Gradient of :meth:`arm_measure` (m^3/rad), (..., n); zero in the wrist columns.

        For n = 7 the measure is not differentiable where it vanishes; 0 is returned there.
        """
        J11, H = self._arm_terms(q)
        g = np.zeros(J11.shape[:-2] + (self.dof,))
        m = self.n_arm
        if self.dof == 6:
            K = _cofactors(J11)  # (..., i, 3)
            g[..., :m] = np.einsum("...jik,...ik->...j", H, K)
            return g
        G = J11 @ np.swapaxes(J11, -1, -2)
        P = _cofactors(G) @ J11  # adj(G) J11, (..., 3, m)
        ddet = 2.0 * np.einsum("...ki,...jik->...j", P, H)
        meas = np.sqrt(np.maximum(np.linalg.det(G), 0.0))
        safe = np.where(meas > 0.0, meas, 1.0)
        g[..., :m] = np.where((meas > 0.0)[..., None], ddet / (2.0 * safe[..., None]), 0.0)
        return g

    def wrist_measure(self, q) -> np.ndarray:
        """det J22 = z_{n-2} . (z_{n-1} x z_n) (dimensionless), Eqs. 11, 17."""
        return np.linalg.det(self.j22(q))

    def wrist_measure_grad(self, q) -> np.ndarray:
        """Gradient of :meth:`wrist_measure` (1/rad), (..., n)."""
        z = self._axes(q)[1]
        m = self.n_arm
        W = z[..., m:, :]  # wrist axes, (..., 3, 3) as rows
        K = _cofactors(np.swapaxes(W, -1, -2))  # (..., k, 3)
        # d z_k / d q_j = z_j x z_k for j <= k (zero for j = k).
        dW = np.cross(z[..., :, None, :], W[..., None, :, :])  # (..., j, k, 3)
        jj, kk = np.meshgrid(np.arange(self.dof), np.arange(m, self.dof), indexing="ij")
        dW = np.where((jj <= kk)[..., None], dW, 0.0)
        return np.einsum("...jkc,...kc->...j", dW, K)

    def __repr__(self) -> str:
        return f"GeneralDecoupledModel({self.arm.name})"
