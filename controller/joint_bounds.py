"""Hard box bounds on the joint velocity command: position, velocity, acceleration.

Per joint, for the next command ``qd`` (rad/s):

* velocity: ``|qd| <= speed_scale * qd_max``;
* acceleration: ``|qd - qd_prev| <= qdd_max dt`` (the command sequence is what UR checks);
* position, velocity-damper style: the distance ``D`` to ``[q_min + margin, q_max - margin]``
  must be shed before it is used up, ``qd <= min(sqrt(2 a_p D), D / dt)`` toward each limit
  with ``a_p = qdd_max / 2`` (a braking curve the acceleration bound can always follow).

Where the position bound and the acceleration bound disagree (the state jumped past the
braking curve), the acceleration bound wins and the joint brakes at full deceleration.
"""

from __future__ import annotations

import numpy as np

from models.robots import RobotParams

__all__ = ["JointBounds"]


class JointBounds:
    """Box bounds ``lo <= qd <= hi`` for one robot, period ``dt`` and joint margin (rad)."""

    def __init__(self, robot: RobotParams, dt: float, margin_rad: float, speed_scale: float):
        self.v_max = np.array(robot.qd_max) * speed_scale
        self.a_dt = np.array(robot.qdd_max) * dt
        self.q_lo = np.array(robot.q_min) + margin_rad
        self.q_hi = np.array(robot.q_max) - margin_rad
        self.two_a = np.array(robot.qdd_max)  # 2 a_p with a_p = qdd_max / 2
        self.inv_dt = 1.0 / dt
        # Beyond this distance (rad) the position bound exceeds every joint's speed limit.
        self.far = float((self.v_max**2 / self.two_a).max()) + float(self.v_max.max()) * dt

    def compute(self, q: np.ndarray, qd_prev: np.ndarray):
        """``(lo, hi)`` arrays (6,) for the next command; ``lo <= hi`` always."""
        acc_lo = qd_prev - self.a_dt
        acc_hi = qd_prev + self.a_dt
        lo = np.maximum(-self.v_max, acc_lo)
        hi = np.minimum(self.v_max, acc_hi)
        up = self.q_hi - q
        down = q - self.q_lo
        if min(up.min(), down.min()) > self.far:
            # Farther from every limit than full speed can cover while braking: no bound.
            self._last = (-np.inf, np.inf, acc_lo, acc_hi)
            return lo, hi
        pos_hi = np.minimum(np.sqrt(self.two_a * np.maximum(up, 0.0)), up * self.inv_dt)
        pos_lo = -np.minimum(np.sqrt(self.two_a * np.maximum(down, 0.0)), down * self.inv_dt)
        kin_lo, kin_hi = lo, hi
        lo = np.maximum(kin_lo, pos_lo)
        hi = np.minimum(kin_hi, pos_hi)
        if (lo > hi).any():
            # Position asks for more than the acceleration bound gives: brake at full rate.
            bad_hi = pos_hi < kin_lo
            bad_lo = pos_lo > kin_hi
            hi = np.where(bad_hi, kin_lo, hi)
            lo = np.where(bad_hi, kin_lo, lo)
            lo = np.where(bad_lo, kin_hi, lo)
            hi = np.where(bad_lo, kin_hi, hi)
        self._last = (pos_lo, pos_hi, acc_lo, acc_hi)
        return lo, hi

    def active(self, qd: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float = 1e-9):
        """Names of the bound types active at ``qd`` (from the last :meth:`compute`)."""
        pos_lo, pos_hi, acc_lo, acc_hi = self._last
        at_lo = qd <= lo + tol
        at_hi = qd >= hi - tol
        names = []
        if (at_hi & (hi >= self.v_max - tol)).any() or (at_lo & (lo <= -self.v_max + tol)).any():
            names.append("velocity")
        if (at_hi & (hi >= acc_hi - tol)).any() or (at_lo & (lo <= acc_lo + tol)).any():
            names.append("acceleration")
        if (at_hi & (hi >= pos_hi - tol)).any() or (at_lo & (lo <= pos_lo + tol)).any():
            names.append("joint_limit")
        return tuple(names)
