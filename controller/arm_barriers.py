"""Barrier rows ``G qd <= h`` for a Panda-type 7-DoF arm (``models.panda_singularities``).

The decoupled model's sets of the arm (paper Eq. 12 for n = 7), each as a distance ``m(q)``:

* elbow: the angle from q4 to the stretched-elbow angle q4s (mod pi), ``m = asin(sin(q4 -
  q4s))`` (rad; gradient +-1 on q4);
* wrist: the angle from q6 to the nearest multiple of pi, ``m = asin(sin q6)`` (rad);
* shoulder: ``sqrt(Sigma(q2, q3, q4))`` (m, >= 0), the factor of ``det(J11 J11^T) = E^2
  Sigma`` that vanishes where axes 1 and 3 align with B on them or with axis 2 normal.

Together these are every configuration where the flange Jacobian can lose rank: B and the
flange are rigidly linked, so rank J = rank [[J11, 0], [J21, J22]] = 6 whenever J11 has
rank 3 (elbow and shoulder factors nonzero) and J22 rank 3 (wrist).

The rows follow :class:`controller.barriers.BarrierSet` (same braking-curve approach law,
sides and relaxation to the acceleration bound), with ``n`` columns and the Panda's
unequal joint accelerations: along a gradient ``g`` the box can change ``g . qd`` by at most
``sum_j |g_j| qdd_max_j`` per second, so a row's braking deceleration is ``brake_fraction``
and its relaxation ``0.95`` of ``a_g = sum_j |g_j| qdd_max_j / |g|`` (rad/s^2 along g).
"""

from __future__ import annotations

import math

import numpy as np
from spherify.models import panda_singularities
from spherify.models.arm import ArmParams

from .config import BarrierConfig

__all__ = ["ArmBarrierSet", "ARM_BARRIER_NAMES"]

#: Barrier names, as ``models.panda_singularities.MARGIN_NAMES``.
ARM_BARRIER_NAMES = panda_singularities.MARGIN_NAMES
_ANGULAR = {"elbow": 3, "wrist": 5}  # margins measured as an angle, on this joint (0-based)
_ESCAPE = 0.2  # rad/s: joint-space speed of the way out of a threshold
_LOOKAHEAD = 0.2  # s: horizon of the task motion that picks a side from inside a threshold
_CURVATURE_STEP = 1e-3  # s: finite-difference step of the shoulder curvature along qd


class ArmBarrierSet:
    """The enabled barriers of a :class:`BarrierConfig` for a Panda-type ``arm``, period
    ``dt`` (s). Raises ``ValueError`` (from ``models.panda_singularities``) for an arm
    without the Panda's structure."""

    def __init__(self, arm: ArmParams, config: BarrierConfig, dt: float):
        stretched, _ = panda_singularities.elbow_angles(arm)  # checks the structure
        self.arm, self.dt, self.n = arm, dt, arm.dof
        self.gain = config.gain
        self.brake_fraction = config.brake_fraction
        self._offset = {"elbow": stretched, "wrist": 0.0}
        self._shoulder = panda_singularities.ShoulderFactor(arm)
        on = {"elbow": config.elbow, "wrist": config.wrist, "shoulder": config.shoulder}
        thresholds = {
            "elbow": math.radians(config.elbow_deg),
            "wrist": math.radians(config.wrist_deg),
            "shoulder": config.shoulder_m,
        }
        self.names = tuple(n for n in ARM_BARRIER_NAMES if on[n])
        self.thresholds = {n: thresholds[n] for n in self.names}
        self.m = len(ARM_BARRIER_NAMES)  # fixed row count: QP workspaces keep their sizes
        self._v_max, self._a_max = arm.qd_max, arm.qdd_max
        self.reset()

    def reset(self) -> None:
        """Forget the sides held so far."""
        self.sides: dict[str, float] = {}

    def margins(self, q) -> tuple[dict[str, float], dict[str, list]]:
        """Distances ``m`` (rad or m) and their gradients (n floats, per rad) at ``q`` (n
        joint angles, rad: floats or an array)."""
        q = q.tolist() if isinstance(q, np.ndarray) else q
        values, grads = {}, {}
        for name, joint in _ANGULAR.items():
            x = q[joint] - self._offset[name]
            values[name] = math.asin(max(-1.0, min(1.0, math.sin(x))))
            g = [0.0] * self.n
            g[joint] = 1.0 if math.cos(x) >= 0.0 else -1.0
            grads[name] = g
        values["shoulder"], grads["shoulder"] = self._shoulder(q)
        return values, grads

    def _shoulder_curvature(self, q: list, qd: list, g: list) -> float:
        """``qd^T Hess(m) qd`` (m/s^2) of the shoulder distance, by a difference of its
        closed-form gradient along ``qd``."""
        h = _CURVATURE_STEP
        ahead = self._shoulder([x + h * v for x, v in zip(q, qd)])[1]
        return sum((a - b) * v for a, b, v in zip(ahead, g, qd)) / h

    def rows(self, q: np.ndarray, qd_prev: np.ndarray, task_velocity):
        """Barrier rows for this step: ``(G, h, inside, values)``.

        ``q`` (n,) rad; ``qd_prev`` (n,) rad/s: the previous command; ``task_velocity``: a
        callable giving the unconstrained task velocity (rad/s), called only to pick the
        side of a threshold the state starts inside. ``G`` (m, n) and ``h`` (m,): rows that
        are off are zero with ``h = +inf``; ``inside``: names within their threshold;
        ``values``: the distances by name.
        """
        G = np.zeros((self.m, self.n))
        h = np.full(self.m, np.inf)
        q, qd_prev = q.tolist(), qd_prev.tolist()
        values, grads = self.margins(q)
        inside = []
        for k, name in enumerate(self.names):
            m, g, m_min = values[name], grads[name], self.thresholds[name]
            gn = math.sqrt(sum(x * x for x in g))
            if gn < 1e-9:
                continue  # the distance is at an extremum: nothing to guard this step
            if abs(m) >= m_min:
                side = self.sides[name] = 1.0 if m > 0.0 else -1.0
            else:
                inside.append(name)
                side = self.sides.get(name)
                if side is None:
                    ahead = m + _LOOKAHEAD * float(np.dot(g, task_velocity()))
                    side = self.sides[name] = 1.0 if (ahead if ahead != 0.0 else m) >= 0 else -1.0
            d = (side * m - m_min) / gn  # joint-space distance to the threshold (rad)
            # The box's deceleration along g (rad/s^2) and the fastest approach along g.
            a_g = sum(abs(x) * a for x, a in zip(g, self._a_max)) / gn
            if d >= 0.0:
                a = self.brake_fraction * a_g * gn  # braking deceleration of m (rad/s^2, m/s^2)
                reach = sum(abs(x) * v for x, v in zip(g, self._v_max))
                floor = 0.1 * a if name == "shoulder" else a  # the least a after curvature
                if gn * min(self.gain * d, math.sqrt(2.0 * floor * d / gn)) >= reach:
                    continue  # no command within the speed limits can reach the bound
                if name == "shoulder":  # the distance's own curvature eats into a
                    toward = -side * self._shoulder_curvature(q, qd_prev, g)
                    a = max(a - max(toward, 0.0), floor)
                brake = math.sqrt(2.0 * a * d / gn)  # sqrt(2 brake_fraction a_g d) w/o curvature
                allowed = gn * min(self.gain * d, brake)
                if allowed >= reach:
                    continue
            else:
                allowed = -gn * min(_ESCAPE, -self.gain * d)
            # Relaxed to what the acceleration bound allows from the previous command.
            row = [-side * x for x in g]
            braked = sum(r * v for r, v in zip(row, qd_prev)) - gn * 0.95 * a_g * self.dt
            G[k] = row
            h[k] = max(braked, allowed)
        return G, h, inside, values
