"""Jerk-limited output smoothing with ruckig's velocity interface."""

from __future__ import annotations

import numpy as np
import ruckig

__all__ = ["JerkLimiter"]


class JerkLimiter:
    """Moves the output velocity toward each new command with bounded acceleration and jerk.

    Each call runs one ruckig cycle (``ControlInterface.Velocity``, no synchronisation) from
    the previous output's velocity and acceleration to the commanded velocity. The caller
    clips the result back into the step's hard box, so the bounds hold exactly.
    """

    def __init__(self, dof: int, dt: float, max_acceleration, max_jerk: float):
        self._dt = dt
        self._otg = ruckig.Ruckig(dof, dt)
        self._inp = ruckig.InputParameter(dof)
        self._out = ruckig.OutputParameter(dof)
        self._inp.control_interface = ruckig.ControlInterface.Velocity
        self._inp.synchronization = ruckig.Synchronization.No
        self._inp.max_acceleration = list(np.asarray(max_acceleration, dtype=float))
        self._inp.max_jerk = [float(max_jerk)] * dof
        self._inp.max_velocity = [1e3] * dof  # unused by the velocity interface
        self.reset(np.zeros(dof))

    def reset(self, velocity: np.ndarray) -> None:
        self._inp.current_position = [0.0] * len(velocity)
        self._inp.current_velocity = [float(v) for v in velocity]
        self._inp.current_acceleration = [0.0] * len(velocity)

    def __call__(self, qd_command: np.ndarray) -> np.ndarray | None:
        """The smoothed velocity for this period, or ``None`` if ruckig reports an error."""
        self._inp.target_velocity = [float(v) for v in qd_command]
        self._inp.target_acceleration = [0.0] * len(qd_command)
        result = self._otg.update(self._inp, self._out)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            return None
        return np.array(self._out.new_velocity)

    def step_within(self, qd, lo, hi, G, h, qd_prev, row_tol: float) -> np.ndarray:
        """ruckig's jerk-limited step toward ``qd`` (rad/s), kept inside the box ``lo``,
        ``hi`` and the rows ``G x <= h`` (to ``row_tol``); where a hard bound cuts it, the
        bound wins and the jerk limit gives way for that step (from ``qd_prev``)."""
        y = self(qd)
        if y is not None:
            clipped = np.minimum(np.maximum(y, lo), hi)
            if (G @ clipped - h).max() <= row_tol:
                if np.array_equal(clipped, y):
                    self.accept()
                    return y
                qd = clipped
        self.accept(qd, (qd - np.asarray(qd_prev, dtype=float)) / self._dt)
        return qd

    def accept(self, velocity: np.ndarray | None = None, acceleration=None) -> None:
        """Start the next cycle from ruckig's own output (no argument), or from what was
        really sent when the caller had to change it (``velocity``, ``acceleration``)."""
        if velocity is None:
            self._out.pass_to_input(self._inp)
            return
        self._inp.current_velocity = [float(v) for v in velocity]
        self._inp.current_acceleration = [float(a) for a in acceleration]
