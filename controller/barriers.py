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
from spherify.models import singularities
from spherify.models.robots import RobotParams

from .config import BarrierConfig
from .qp.base import INF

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
        self._spec = [
            (k, n, _ROW[n], _COLS[n], thresholds[n], _ANGULAR.get(n))
            for k, n in enumerate(self.names)
        ]
        self.m = len(BARRIER_NAMES)  # fixed row count: QP workspaces keep their sizes
        # The fastest approach along a margin's gradient g is sum |g_c| qd_max_c: a row whose
        # bound exceeds it cannot be active and is left out.
        self._v_max = robot.qd_max
        self.reset()

    def reset(self) -> None:
        """Forget the sides held so far."""
        self.sides: dict[str, float] = {}

    def margins(self, q):
        """Values (5 floats) and gradients (5 rows of 6 floats) of every margin at ``q`` (6
        joint angles, rad: floats or an array)."""
        if self.method == "exact":
            q = q.tolist() if isinstance(q, np.ndarray) else q
            return singularities.margins_with_gradients_floats(q, self.robot)
        values, grads = singularities.margins_with_gradients(q, self.robot, self.method)
        return values.tolist(), grads.tolist()

    def rows_at(self, q: list, values, grads, qd_prev: list, task_velocity, G, h):
        """Fill ``G`` (m, 6) and ``h`` (m,) in place; return the names inside a threshold.

        Arguments as for :meth:`rows`; rows that cannot bind are zero with ``h = 1e20``.
        """
        on, inside = self.rows(q, values, grads, qd_prev, task_velocity)
        G.fill(0.0)
        h.fill(INF)
        for k, row, bound, _ in on:
            G[k] = row
            h[k] = bound
        return inside

    def _shoulder_brake(self, q: list, qd_prev: list, side: float, gn: float, d: float):
        """Braking speed (rad/s) toward the shoulder threshold, net of the curvature of S.

        Moving at ``v``, S also accelerates by ``v^T Hess(S) v = -a2 c2 v2^2 - a3 c23
        (v2 + v3)^2 - d5 s234 (v2 + v3 + v4)^2`` (m/s^2); the part toward the threshold is
        taken off the braking deceleration ``a_b |grad S|`` (down to a tenth of it), which
        matters for fast wrists (the UR3e's turn at 6.3 rad/s).
        """
        r = self.robot
        _, q2, q3, q4, _, _ = q
        v2, v23 = qd_prev[1], qd_prev[1] + qd_prev[2]
        v234 = v23 + qd_prev[3]
        curvature = (
            -r.a2 * math.cos(q2) * v2 * v2
            - r.a3 * math.cos(q2 + q3) * v23 * v23
            - r.d5 * math.sin(q2 + q3 + q4) * v234 * v234
        )
        toward = -side * curvature
        a = self.a_b * gn - (toward if toward > 0.0 else 0.0)
        floor = 0.1 * self.a_b * gn
        a = floor if floor > a else a
        return math.sqrt(2.0 * a * d / gn)  # sqrt(2 a b) in S units, over |grad S|

    def rows(self, q: list, values, grads, qd_prev: list, task_velocity):
        """The rows that can bind this step, and the names inside a threshold.

        ``q``: joint angles (6 floats, rad); ``values``, ``grads``: from :meth:`margins`;
        ``qd_prev``: the previous command (6 floats, rad/s); ``task_velocity``: a callable
        giving the unconstrained task velocity (rad/s), called only when needed. Returns
        ``(on, inside)``: ``on`` lists ``(k, row, bound, joint)`` for the rows ``row . qd <=
        bound`` (row k of ``G``: 6 floats; bound in rad/s times ``|grad|``; ``joint``: the
        only nonzero column of an elbow or wrist row, else ``None``).
        """
        on, inside = [], []
        sides = self.sides
        gain, two_a_b, v_max = self.gain, 2.0 * self.a_b, self._v_max
        a_r, a_r_dt = self.a_r, self.a_r * self.dt
        for k, name, row, cols, m_min, joint in self._spec:
            if joint is None:  # shoulder, q2_model: gradient in the q2..q4 columns only
                m, g = values[row], grads[row]
                g1, g2, g3 = g[1], g[2], g[3]
                gn = math.sqrt(g1 * g1 + g2 * g2 + g3 * g3)
                if gn < 1e-9:
                    continue  # the margin is at an extremum: nothing to guard this step
            else:  # signed angle to the nearest multiple of pi, gradient +-1 on its joint
                s = values[row]
                m = math.asin(s if -1.0 < s < 1.0 else (1.0 if s >= 1.0 else -1.0))
                g_joint = 1.0 if math.cos(q[joint]) >= 0.0 else -1.0
                gn = 1.0
            if m >= m_min or -m >= m_min:
                side = sides[name] = 1.0 if m > 0.0 else -1.0
            else:
                inside.append(name)
                side = sides.get(name)
                if side is None:
                    if joint is not None:
                        g = [0.0] * 6
                        g[joint] = g_joint
                    qd_task = task_velocity().tolist()
                    ahead = m + _LOOKAHEAD * sum(g[c] * qd_task[c] for c in cols)
                    side = sides[name] = 1.0 if (ahead if ahead != 0.0 else m) >= 0 else -1.0
            d = (side * m - m_min) / gn
            if d >= 0.0:
                rate, brake = gain * d, math.sqrt(two_a_b * d)
                if name == "shoulder":
                    brake = self._shoulder_brake(q, qd_prev, side, gn, d)
                allowed = gn * (brake if brake < rate else rate)
                if joint is None:
                    reach = abs(g1) * v_max[1] + abs(g2) * v_max[2] + abs(g3) * v_max[3]
                else:
                    reach = v_max[joint]
                if allowed >= reach:
                    continue  # no command within the speed limits can reach the bound
            else:
                rate = -gain * d
                allowed = -gn * (_ESCAPE if _ESCAPE < rate else rate)
            # Relaxed to what the acceleration bound allows from the previous command.
            if joint is None:
                u_prev = -side * (g1 * qd_prev[1] + g2 * qd_prev[2] + g3 * qd_prev[3])
                braked = u_prev - gn * a_r * self.dt
                G_row = [-side * x for x in g]
            else:
                u_prev = -side * (g_joint * qd_prev[joint])
                braked = u_prev - a_r_dt
                G_row = [0.0] * 6
                G_row[joint] = -side * g_joint
            on.append((k, G_row, braked if braked > allowed else allowed, joint))
        return on, inside
