"""Singularity distances as discrete-time control-barrier rows ``G qd <= h``.

Each guarded margin of ``models.singularities`` is turned into a distance ``m(q)``:

* elbow, wrist: the angle from q3 (q5) to the nearest multiple of pi, signed,
  ``m = asin(sin q)`` (rad; gradient +-1 on that joint), so that the band
  ``|sin q| < sin(2 deg)`` is ``|m| < 2 deg``;
* shoulder: ``S = a2 c2 + a3 c23 + d5 s234`` (m); q2_model: ``q2 - f(q3)`` (rad).

Kept on side ``s`` above the threshold ``m_min``, the barrier is ``b = s m - m_min >= 0``.
With ``g = grad m`` and the joint-space distance ``d = b / |g|`` (rad), the command may
approach the threshold at most at

    rate(d) = min(gain d, sqrt(2 a_b d))        (rad/s, along -s g / |g|)

i.e. ``-s g . qd <= |g| rate(d)``: near the threshold the linearised discrete-time barrier
``b(q + qd dt) >= (1 - gamma) b(q)`` with ``gamma = gain dt``, further out a braking curve,
so the approach speed can be shed at ``a_b`` (below the joint acceleration limit) before the
threshold is reached. Inside the threshold (``d < 0``) the row asks to move out at
``min(gain |d|, escape)``. Both are relaxed to what the acceleration bound allows from the
previous command, ``u <= u_prev - |g| a_r dt`` with ``u`` the approach speed and
``a_r = 0.95 min(qdd_max)``: a barrier row alone can never make the QP infeasible, and
where the braking curve was overrun the row demands near-full deceleration.

The side ``s`` of each surface is the sign of ``m`` whenever the state is outside the
threshold; inside it (a start inside a band) the side already held is kept, and without
one the side is where the unconstrained task motion leads within 0.2 s.
"""

from __future__ import annotations

import math

import numpy as np

from models import singularities
from models.robots import RobotParams

from .config import BarrierConfig

__all__ = ["BarrierSet", "BARRIER_NAMES"]

#: Barrier names and the row of ``models.singularities.margins_with_gradients`` each uses.
BARRIER_NAMES = ("elbow", "wrist", "shoulder", "q2_model")
_ROW = {"elbow": 0, "wrist": 1, "shoulder": 2, "q2_model": 4}
#: Joints each margin depends on (its gradient is zero elsewhere).
_COLS = {"elbow": (2,), "wrist": (4,), "shoulder": (1, 2, 3), "q2_model": (1, 2)}
_ANGULAR = {"elbow": 2, "wrist": 4}  # margins measured as an angle to a multiple of pi
_ESCAPE = 0.2  # rad/s: joint-space speed of the way out of a threshold
_LOOKAHEAD = 0.2  # s: horizon of the task motion that picks a side from inside a threshold


class BarrierSet:
    """The enabled barriers of a :class:`BarrierConfig` for one robot and period ``dt``."""

    def __init__(self, robot: RobotParams, config: BarrierConfig, dt: float, q2_on: bool):
        self.robot = robot
        self.dt = dt
        self.method = config.q2_method
        self.gain = config.gain
        self.a_b = config.brake_fraction * min(robot.qdd_max)
        self.a_r = 0.95 * min(robot.qdd_max)
        on = {
            "elbow": config.elbow,
            "wrist": config.wrist,
            "shoulder": config.shoulder,
            "q2_model": q2_on,
        }
        thresholds = {
            "elbow": math.radians(config.elbow_deg),
            "wrist": math.radians(config.wrist_deg),
            "shoulder": config.shoulder_m,
            "q2_model": math.radians(config.q2_model_deg),
        }
        self.names = tuple(n for n in BARRIER_NAMES if on[n])
        self._spec = [(n, _ROW[n], _COLS[n], thresholds[n], _ANGULAR.get(n)) for n in self.names]
        self.m = len(BARRIER_NAMES)  # fixed row count: QP workspaces keep their sizes
        # The fastest approach along a margin's gradient g is sum |g_c| qd_max_c: a row whose
        # bound exceeds it cannot be active and is left out.
        self._v_max = robot.qd_max
        self.reset()

    def reset(self) -> None:
        """Forget the sides held so far."""
        self.sides: dict[str, float] = {}

    def margins(self, q: np.ndarray):
        """Values (5 floats) and gradients (5 rows of 6 floats) of every margin at ``q``."""
        if self.method == "exact":
            return singularities.margins_with_gradients_floats(q.tolist(), self.robot)
        values, grads = singularities.margins_with_gradients(q, self.robot, self.method)
        return values.tolist(), grads.tolist()

    def rows_at(self, q: list, values, grads, qd_prev: list, task_velocity, G, h):
        """Fill ``G`` (m, 6) and ``h`` (m,) in place; return the names inside a threshold.

        ``q``: joint angles (6 floats, rad); ``values``, ``grads``: from :meth:`margins`;
        ``qd_prev``: the previous command (6 floats, rad/s); ``task_velocity``: a callable
        giving the unconstrained task velocity (rad/s), called only when needed.
        """
        rows = [[0.0] * 6 for _ in range(self.m)]
        rhs = [1e20] * self.m
        inside = []
        dt, gain, a_b, a_r = self.dt, self.gain, self.a_b, self.a_r
        for k, (name, row, cols, m_min, joint) in enumerate(self._spec):
            if joint is None:
                m, g = values[row], grads[row]
            else:  # signed angle to the nearest multiple of pi
                m = math.asin(max(-1.0, min(1.0, values[row])))
                g = [0.0] * 6
                g[joint] = 1.0 if math.cos(q[joint]) >= 0.0 else -1.0
            gn = math.sqrt(sum(g[c] * g[c] for c in cols))
            if gn < 1e-9:
                continue  # the margin is at an extremum: nothing to guard this step
            if abs(m) >= m_min:
                side = self.sides[name] = 1.0 if m > 0.0 else -1.0
            else:
                inside.append(name)
                side = self.sides.get(name)
                if side is None:
                    qd_task = task_velocity().tolist()
                    ahead = m + _LOOKAHEAD * sum(g[c] * qd_task[c] for c in cols)
                    side = self.sides[name] = 1.0 if (ahead if ahead != 0.0 else m) >= 0 else -1.0
            d = (side * m - m_min) / gn
            if d >= 0.0:
                allowed = gn * min(gain * d, math.sqrt(2.0 * a_b * d))
                if allowed >= sum(abs(g[c]) * self._v_max[c] for c in cols):
                    continue  # no command within the speed limits can reach the bound
            else:
                allowed = -gn * min(-gain * d, _ESCAPE)
            u_prev = -side * sum(g[c] * qd_prev[c] for c in cols)
            rows[k] = [-side * x for x in g]
            rhs[k] = max(allowed, u_prev - gn * a_r * dt)
        G[:] = rows
        h[:] = rhs
        return inside
