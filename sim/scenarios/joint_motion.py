"""Jerk-limited joint-space moves (a robot's ``moveJ``) generated with ruckig, given to the
controller as the TCP reference along the way (forward kinematics and ``J qd``)."""

from __future__ import annotations

import numpy as np
import ruckig

from controller.ur_kinematics import UrKinematics
from models.robots import RobotParams

__all__ = ["JointMove"]


class JointMove:
    """Rest-to-rest, time-synchronised joint move from ``q_start`` to ``q_goal`` (rad) at
    ``speed_fraction`` of the robot's speed and acceleration limits."""

    def __init__(
        self,
        robot: RobotParams,
        q_start,
        q_goal,
        tcp_offset=None,
        speed_fraction: float = 0.5,
        jerk: float = 20.0,
    ):
        self.kin = UrKinematics(robot, tcp_offset)
        inp = ruckig.InputParameter(6)
        inp.current_position = [float(v) for v in q_start]
        inp.target_position = [float(v) for v in q_goal]
        inp.max_velocity = [speed_fraction * v for v in robot.qd_max]
        inp.max_acceleration = [speed_fraction * a for a in robot.qdd_max]
        inp.max_jerk = [jerk] * 6
        self._trajectory = ruckig.Trajectory(6)
        result = ruckig.Ruckig(6).calculate(inp, self._trajectory)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise ValueError(f"ruckig could not plan the joint move: {result}")
        self.duration = float(self._trajectory.duration)

    def sample(self, t: float):
        """``(pose (4, 4), twist (6,))`` of the TCP at ``t`` (s) from the move's start."""
        pos, vel, _ = self._trajectory.at_time(min(max(t, 0.0), self.duration))
        s = self.kin.evaluate(np.array(pos), with_decoupled=False)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = s.R, s.p
        twist = s.J @ np.array(vel) if t < self.duration else np.zeros(6)
        return T, twist
