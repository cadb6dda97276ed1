"""What the Jacobian baselines share: the task twist law and speed-limit scaling."""

from __future__ import annotations

import math

import numpy as np

from controller.controller import rotation_error
from controller.ur_kinematics import UrKinematics
from models.robots import RobotParams

__all__ = ["TwistLaw", "scale_to_speed_limits"]


class TwistLaw:
    """The same task law as our controller's: ``v = twist_ff + kp e``, capped at ``v_max``
    (m/s) and ``w_max`` (rad/s), with the TCP Jacobian from the closed-form kinematics
    (``tcp_offset``: 4x4 flange -> TCP)."""

    def __init__(
        self,
        robot: RobotParams,
        kp: float = 10.0,
        v_max: float = 1.5,
        w_max: float = 3.0,
        tcp_offset=None,
    ):
        self.kin = UrKinematics(robot, tcp_offset)
        self.kp, self.v_max, self.w_max = kp, v_max, w_max

    def __call__(self, q, target_pose, twist=None):
        """``(v_des (6,), J (6, 6))`` at ``q`` for the target pose (4, 4)."""
        s = self.kin.evaluate(np.asarray(q, dtype=float), with_decoupled=False)
        T = np.asarray(target_pose, dtype=float)
        e = np.concatenate([T[:3, 3] - s.p, rotation_error(T[:3, :3], s.R)]) * self.kp
        for sl, cap in ((slice(0, 3), self.v_max), (slice(3, 6), self.w_max)):
            n = math.sqrt(float(e[sl] @ e[sl]))
            if n > cap:
                e[sl] *= cap / n
        if twist is not None:
            e += np.asarray(twist, dtype=float)
        return e, s.J


def scale_to_speed_limits(qd: np.ndarray, qd_max: np.ndarray) -> np.ndarray:
    """``qd`` scaled as a whole so that no joint exceeds its speed limit."""
    ratio = float((np.abs(qd) / qd_max).max())
    return qd / ratio if ratio > 1.0 else qd
