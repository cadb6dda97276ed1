"""``DecoupledModel``: the paper's kinematic decoupling ("wrist spherification").

Rodriguez-Guerra et al. (2023), Sec. 3 and Appendix A. The decoupling point B is the origin
of DH frame 4, where the axes of joints 4 and 5 meet. It is fixed in link 3, so it moves
with q1..q3 only. The paper places the three wrist frames O4, O5, O6 at B, and reaches the
flange (the TCP, "E") through a constant offset of length ``r = sqrt(d5^2 + d6^2)``
(Eq. 1b) along the y axis of an auxiliary frame O_beta. The Jacobian of
``(p_B, orientation)`` is block lower-triangular (Eq. 10)::

    J = [[J11, 0  ],     J11 = [z_{i-1} x (p_B - p_{i-1})]_{i=1..3}   (3 x 3)
         [J21, J22]]     J21 = [z0 z1 z2],  J22 = [z3 z4 z5]          (DH axes)

so ``det J = det J11 det J22`` (Eq. 11) with the closed forms ``det J11 =
-a2 a3 sin q3 (a2 cos q2 + a3 cos(q2 + q3))`` (Eq. 13) and ``det J22 = -sin q5`` (Eq. 17).

Where this module differs from the paper, and why (each checked numerically in tests):

* Eq. 1a reads ``beta = tan(h / l)``; the angle of the offset is an arctangent. In DH
  frame 5 the offset B -> flange is the constant vector ``(0, -d5, d6)``: the flange is
  d5 along the joint-5 axis and then d6 along the joint-6 axis. So ``O_beta = O5 Rx(beta)``
  with ``beta = atan2(d6, -d5)`` and the flange at ``B + r * y_beta``.
* Table 4 attaches ``O_beta`` after the q6 rotation (frame n). The offset is not constant
  in frame 6 (the joint-5 axis turns with q6 when seen from link 6), so that placement
  moves the TCP with q6. The offset is constant in frame 5 (n-1), which is also the frame
  whose y-z plane the paper says O_beta shares; we attach it there. The TCP orientation
  is that of frame 6, as the paper states.
* Table 4 writes the joint rotations as theta_y with +pi/2 offsets in the paper's own
  frame layout; we use UR's DH angles directly (same zero configuration as UR's
  controller and the URDF), so that every model shares ``q``.
* Eq. 13 prints coefficients 0.21 / 0.19; the exact values for the UR10e are
  ``-a2^2 a3 = 0.2146`` and ``-a2 a3^2 = 0.2002``. The paper's numbers follow from its
  3-digit lengths (0.613, 0.571, as in Eqs. A3-A5) truncated to two digits.
"""

from __future__ import annotations

import math

import numpy as np

from .dh import dh_frames
from .kinematic_model import KinematicModel
from .robots import RobotParams
from .se3 import homogeneous, rot_x, skew

__all__ = ["DecoupledModel", "DEC_FRAME_NAMES"]

#: Names of the frames returned by :meth:`DecoupledModel.frames`.
DEC_FRAME_NAMES = ("O0", "O1", "O2", "O3", "O4", "O5", "O6", "O_beta", "tcp")


class DecoupledModel(KinematicModel):
    """The paper's decoupled model of a UR arm (base = DH frame 0, flange = tool0).

    ``jacobian(q)`` is the paper's block Jacobian of (p_B, orientation), Eq. 9-10;
    ``tcp_jacobian(q)`` is the exact flange Jacobian assembled from the same blocks.
    """

    def __init__(self, robot: RobotParams):
        super().__init__(robot)
        #: beta (rad): angle of the B -> flange offset about x of frame 5 (Eq. 1a, corrected).
        self.beta = math.atan2(robot.d6, -robot.d5)
        #: r (m): |B - flange| (Eq. 1b).
        self.r = robot.wrist_radius
        self._R_beta = rot_x(self.beta)
        self._offset5 = np.array([0.0, -robot.d5, robot.d6])  # B -> flange in frame 5

    # -- positions -------------------------------------------------------------------------
    def wrist_point(self, q) -> np.ndarray:
        """Decoupling point B (m) in the base frame, (..., 3); depends on q1..q3 only."""
        q = self._q(q)
        r = self.robot
        c1, s1 = np.cos(q[..., 0]), np.sin(q[..., 0])
        q2, q23 = q[..., 1], q[..., 1] + q[..., 2]
        radial = r.a2 * np.cos(q2) + r.a3 * np.cos(q23)
        z = r.d1 + r.a2 * np.sin(q2) + r.a3 * np.sin(q23)
        return np.stack([radial * c1 + r.d4 * s1, radial * s1 - r.d4 * c1, z], axis=-1)

    def _dh(self, q: np.ndarray) -> np.ndarray:
        r = self.robot
        return dh_frames(q, r.dh_d, r.dh_a, r.dh_alpha)

    def frames(self, q) -> np.ndarray:
        """Frames of :data:`DEC_FRAME_NAMES` in the base frame, (..., 9, 4, 4).

        O0..O3 are DH frames; O4, O5, O6 sit at B with the DH orientations; O_beta is
        O5 Rx(beta); ``tcp`` is at B + r y_beta with the orientation of O6 (Eq. 5).
        """
        q = self._q(q)
        dh = self._dh(q)
        B = self.wrist_point(q)
        F = np.empty(q.shape[:-1] + (9, 4, 4))
        F[..., :4, :, :] = dh[..., :4, :, :]
        for i in (4, 5, 6):
            F[..., i, :, :] = homogeneous(dh[..., i, :3, :3], B)
        R_beta = dh[..., 5, :3, :3] @ self._R_beta
        F[..., 7, :, :] = homogeneous(R_beta, B)
        F[..., 8, :, :] = homogeneous(dh[..., 6, :3, :3], B + self.r * R_beta[..., :, 1])
        return F

    # -- Jacobian blocks ---------------------------------------------------------------------
    def _blocks(self, q: np.ndarray):
        dh = self._dh(q)
        z = dh[..., :6, :3, 2]  # axes z0..z5
        p = dh[..., :3, :3, 3]  # origins of frames 0..2
        B = dh[..., 4, :3, 3]
        j11 = np.swapaxes(np.cross(z[..., :3, :], B[..., None, :] - p), -1, -2)
        return dh, z, j11

    def j11(self, q) -> np.ndarray:
        """J11 (3 x 3): d p_B / d(q1, q2, q3) (m/rad), Eq. 10."""
        return self._blocks(self._q(q))[2]

    def j21(self, q) -> np.ndarray:
        """J21 (3 x 3): the angular-velocity columns of joints 1..3, [z0 z1 z2]."""
        return np.swapaxes(self._blocks(self._q(q))[1][..., :3, :], -1, -2)

    def j22(self, q) -> np.ndarray:
        """J22 (3 x 3): the wrist axes [z3 z4 z5] (DH numbering), Eq. 10."""
        return np.swapaxes(self._blocks(self._q(q))[1][..., 3:, :], -1, -2)

    def jacobian(self, q) -> np.ndarray:
        """Block Jacobian of (p_B, orientation), rows [v_B; w], (..., 6, 6), Eq. 10."""
        _, z, j11 = self._blocks(self._q(q))
        J = np.zeros(j11.shape[:-2] + (6, 6))
        J[..., :3, :3] = j11
        J[..., 3:, :] = np.swapaxes(z, -1, -2)
        return J

    def tcp_jacobian(self, q) -> np.ndarray:
        """Exact flange Jacobian from the decoupled blocks, rows [v; w], (..., 6, 6).

        ``v_E = v_B + w_5 x (p_E - p_B)``: the offset is fixed in link 5, so it turns with
        the angular velocity of link 5 (joints 1..5), not with that of the flange.
        """
        dh, z, j11 = self._blocks(self._q(q))
        J = np.zeros(j11.shape[:-2] + (6, 6))
        w = np.swapaxes(z, -1, -2)
        offset = dh[..., 6, :3, 3] - dh[..., 4, :3, 3]
        J[..., :3, :3] = j11
        J[..., :3, :5] -= skew(offset) @ w[..., :, :5]
        J[..., 3:, :] = w
        return J

    # -- determinants, closed form ------------------------------------------------------------
    def det_j11(self, q) -> np.ndarray:
        """det J11 = -a2 a3 sin q3 (a2 cos q2 + a3 cos(q2 + q3)) (m^3), Eq. 13."""
        q = self._q(q)
        r = self.robot
        q2, q3 = q[..., 1], q[..., 2]
        return -r.a2 * r.a3 * np.sin(q3) * (r.a2 * np.cos(q2) + r.a3 * np.cos(q2 + q3))

    def det_j22(self, q) -> np.ndarray:
        """det J22 = -sin q5, Eq. 17."""
        return -np.sin(self._q(q)[..., 4])

    def det(self, q) -> np.ndarray:
        """det J = det J11 det J22 (m^3), Eq. 11."""
        return self.det_j11(q) * self.det_j22(q)
