"""Singularity distances as discrete-time control-barrier rows ``G qd <= h``: one law for
every arm, over the singular sets of its family (:class:`models.singular_sets.SingularSet`).

Each guarded set gives a distance ``m(q)`` (rad or m) with gradient ``g``. Kept on side
``s`` above the threshold ``m_min``, the barrier is ``b = s m - m_min >= 0``. With the
joint-space distance ``d = b / |g|`` (rad), the command may approach the threshold at most at

    rate(d) = min(gain d, sqrt(2 a_b d))        (rad/s, along -s g / |g|)

i.e. ``-s g . qd <= |g| rate(d)``: near the threshold the linearised discrete-time barrier
``b(q + qd dt) >= (1 - gamma) b(q)`` with ``gamma = gain dt``, further out a braking curve,
so the approach speed can be shed at ``a_b`` before the threshold is reached. ``a_b =
brake_fraction a_g`` with ``a_g = |g o qdd_max| / |g|`` the deceleration the joint
acceleration box gives along ``g`` (rad/s^2; ``min(qdd_max)`` would let a fast joint of an
arm with unequal accelerations overshoot). Where the family models the set's curvature
(``v^T Hess(m) v``, the shoulder sets), its part toward the threshold is taken off the
braking deceleration, down to a tenth of it. Inside the threshold (``d < 0``) the row asks
to move out at ``min(gain |d|, escape)``. Both are relaxed to what the acceleration bound
allows from the previous command, ``u <= u_prev - |g| 0.95 a_g dt`` with ``u`` the approach
speed, and never below the least ``u`` the step's box allows: a barrier row alone can never
make the QP infeasible, and where the braking curve was overrun the row demands near-full
deceleration.

A lagging plant (a position servo, a velocity lag, delays) goes where the integrated command
points, ahead of the measured angles: each set's row guards whichever of the measured ``q``
and the integrated command ``q_ref`` is nearer its threshold.

The side ``s`` of each set is the sign of ``m`` whenever the state is outside the
threshold; inside it the side already held is kept, and without one (a restart) the side the
state is on, unless it is within a quarter of the threshold of the set, where the side the
unconstrained task motion leads to within 0.2 s decides. Where the rows together are
infeasible (two thresholds whose ways out conflict), :meth:`BarrierSet.relax_escapes` asks
for less of the ways out, down to "no deeper".
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from spherify.models.robots import RobotParams
from spherify.models.singular_sets import SingularSet

from .config import BarrierConfig
from .qp.base import INF

__all__ = ["BarrierSet", "Constraint", "threshold"]

_ESCAPE = 0.2  # rad/s: joint-space speed of the way out of a threshold
_LOOKAHEAD = 0.2  # s: horizon of the task motion that picks a side from inside a threshold
_RELAX = 0.95  # share of the box's deceleration a relaxed row asks for
_LINEAR_LEAD = 1e-3  # rad: a lead of the integrated command below this is taken to first order
_BOX_SLACK = 1e-6  # rad/s (times |grad|): a relaxed row's room above its least value in the box


class Constraint(NamedTuple):
    """Barrier rows ``G qd <= h`` of one step: ``G`` (m, n), ``h`` (m floats, rad/s times
    |grad|; :data:`INF` where a row is off and its row of ``G`` zero), ``inside``: the
    names of the sets whose threshold the state is within, ``same_G``: ``G`` holds the
    values of the previous step (a QP backend may skip reading it)."""

    G: np.ndarray
    h: list
    inside: tuple
    same_G: bool


def threshold(config: BarrierConfig, name: str) -> float:
    """The threshold of the set ``name`` in its own unit (rad or m)."""
    return {
        "elbow": math.radians(config.elbow_deg),
        "wrist": math.radians(config.wrist_deg),
        "shoulder": config.shoulder_m,
        "q2_model": math.radians(config.q2_model_deg),
    }[name]


class BarrierSet:
    """The barriers of ``robot``'s family that ``config`` enables, for period ``dt`` (s).
    ``q2_on``: guard the paper's q2 model set (UR family)."""

    def __init__(self, robot: RobotParams, config: BarrierConfig, dt: float, q2_on: bool):
        self.robot, self.dt, self.n = robot, dt, robot.dof
        self.gain = config.gain
        self.all_sets = robot.family.singular_sets(robot, config.q2_method)
        on = {"elbow": config.elbow, "wrist": config.wrist, "shoulder": config.shoulder}
        on["q2_model"] = q2_on
        if q2_on and "q2_model" not in {s.name for s in self.all_sets}:
            raise ValueError(f"q2_model is a UR set: {robot.name} has none; leave it off")
        self.sets: tuple[SingularSet, ...] = tuple(s for s in self.all_sets if on[s.name])
        self.names = tuple(s.name for s in self.sets)
        self.thresholds = {s.name: threshold(config, s.name) for s in self.sets}
        self.m = len(self.all_sets)  # fixed row count: QP workspaces keep their sizes
        qdd, self._v_max = robot.qdd_max, robot.qd_max
        # The box's deceleration along the gradient, a_g = |g o qdd_max| / |g| (rad/s^2), is
        # fixed where it does not depend on g: equal accelerations, or one joint.
        uniform = len(set(qdd)) == 1
        self._spec = [
            (
                k,
                s,
                self.thresholds[s.name],
                s.joints,
                s.joint,
                qdd[0] if uniform else (None if s.joint is None else qdd[s.joint]),
            )
            for k, s in enumerate(self.sets)
        ]
        self._qdd = qdd
        self._brake_fraction = config.brake_fraction
        self.G = np.zeros((self.m, self.n))
        self.h = [INF] * self.m
        self._rows: list = [None] * self.m  # the row last written to G, None when off
        self.held = None  # where the sides are kept instead (the compiled step's state)
        self.reset()

    def reset(self) -> None:
        """Forget the sides held so far."""
        self._sides: dict[str, float] = {}
        self.on: list = []
        self.escapes: list = []

    @property
    def sides(self) -> dict[str, float]:
        """The side (+-1) held of each set, by name."""
        return self._sides if self.held is None else self.held()

    def distances(self, q) -> dict[str, float]:
        """The distance (rad or m) of every set of the family at ``q`` (n floats, rad)."""
        return {s.name: s.distance_and_gradient(q)[0] for s in self.all_sets}

    def _deceleration(self, g: list, joints: tuple, gn: float) -> float:
        """``a_g = |g o qdd_max| / |g|`` (rad/s^2), the box's deceleration along ``g``."""
        qdd = self._qdd
        gq = 0.0
        for j in joints:
            x = g[j] * qdd[j]
            gq += x * x
        return math.sqrt(gq) / gn

    def rows(
        self,
        q: list,
        qd_prev: list,
        task_velocity,
        lo: list | None = None,
        hi: list | None = None,
        q_ref: list | None = None,
    ) -> Constraint:
        """The rows of this step at ``q`` (n floats, rad) after the command ``qd_prev`` (n
        floats, rad/s), within the box ``lo``, ``hi`` (n floats, rad/s) of this step.

        ``q_ref`` (n floats, rad): the integrated command, where a lagging plant is going
        (a position servo settles there); each set's row guards whichever of ``q`` and
        ``q_ref`` is nearer its threshold. ``task_velocity``: a callable giving the
        unconstrained task velocity (rad/s), called only to pick the side of a threshold the
        state starts inside. Each row is relaxed to what the box allows: never below its
        least value in the box (plus 1e-6 |g| rad/s), so one row alone is always feasible.

        ``self.on`` lists ``(k, row, bound, joint)`` for the rows ``row . qd <= bound`` that
        can bind (``joint``: the only nonzero column of an angle set's row, else None);
        ``self.escapes`` lists ``(k, floor, allowed)`` of the rows asking to move out of a
        threshold, for :meth:`relax_escapes`.
        """
        on, inside, escapes = [], [], []
        if lo is None:
            lo, hi = [-INF] * self.n, [INF] * self.n
        angle_row, general_row = self._angle_row, self._row
        for spec in self._spec:
            if spec[4] is not None:
                row = angle_row(spec, q, qd_prev, task_velocity, lo, hi, q_ref, inside)
            else:
                row = general_row(spec, q, qd_prev, task_velocity, lo, hi, q_ref, inside)
            if row is not None:
                on.append(row[:4])
                if row[4] is not None:
                    escapes.append(row[4])
        self.on, self.escapes = on, escapes
        return Constraint(self.G, self.h, tuple(inside), not self._write(on))

    def _side(self, name: str, m: float, m_min: float, inside: list, ahead) -> float:
        """The side (+-1) of the set ``name`` this step, from the distance ``m`` (the
        measured state's) and the threshold ``m_min``: the sign of ``m`` outside the
        threshold; inside it (``name`` goes into ``inside``), the side already held, else
        the side the state is on, unless it is within a quarter of the threshold of the set,
        where ``ahead()`` (the distance the unconstrained task motion leads to within 0.2 s)
        decides. A restart next to a barrier so stays on its side: no side is ever chosen
        across the set."""
        sides = self._sides
        if m >= m_min or -m >= m_min:
            side = sides[name] = 1.0 if m > 0.0 else -1.0
            return side
        inside.append(name)
        side = sides.get(name)
        if side is None:
            if m >= 0.25 * m_min or -m >= 0.25 * m_min:
                x = m
            else:
                x = ahead()
                x = x if x != 0.0 else m
            side = sides[name] = 1.0 if x >= 0.0 else -1.0
        return side

    def _angle_row(self, spec, q, qd_prev, task_velocity, lo, hi, q_ref, inside):
        """The row of an angle set (gradient +-1 on one joint, |g| = 1), as
        ``(k, row, bound, joint, escape)``, or None where it cannot bind."""
        k, s, m_min, _, joint, a_fixed = spec
        m, g_joint = s.angle(q)
        side = self._side(
            s.name,
            m,
            m_min,
            inside,
            lambda: m + _LOOKAHEAD * (g_joint * float(task_velocity()[joint])),
        )
        if q_ref is not None:  # linear in the joint angle (within 90 deg of the set)
            m_ref = m + g_joint * (q_ref[joint] - q[joint])
            if side * m_ref < side * m:
                m = m_ref
        d = side * m - m_min
        if d >= 0.0:
            rate, brake = self.gain * d, math.sqrt(2.0 * (self._brake_fraction * a_fixed) * d)
            allowed = brake if brake < rate else rate
            if allowed >= self._v_max[joint]:
                return None  # no command within the speed limits can reach the bound
        else:
            rate = -self.gain * d
            allowed = -(_ESCAPE if _ESCAPE < rate else rate)
        r = -side * g_joint
        row = [0.0] * self.n
        row[joint] = r
        # Relaxed to what the acceleration bound allows from the previous command, and
        # never below the least the box allows.
        braked = r * qd_prev[joint] - (_RELAX * a_fixed) * self.dt
        box = r * (lo[joint] if r > 0.0 else hi[joint]) + _BOX_SLACK
        floor = braked if braked > box else box
        escape = (k, floor, allowed) if d < 0.0 else None
        return k, row, floor if floor > allowed else allowed, joint, escape

    def _row(self, spec, q, qd_prev, task_velocity, lo, hi, q_ref, inside):
        """The row of a set with a general gradient, as ``(k, row, bound, None, escape)``,
        or None where it cannot bind."""
        k, s, m_min, joints, _, a_fixed = spec
        m, g = s.distance_and_gradient(q)
        gn = 0.0
        for j in joints:
            gn += g[j] * g[j]
        gn = math.sqrt(gn)
        if gn < 1e-9:
            return None  # the distance is at an extremum: nothing to guard this step

        def ahead():
            qd_task = task_velocity().tolist()
            return m + _LOOKAHEAD * sum(g[j] * qd_task[j] for j in joints)

        side = self._side(s.name, m, m_min, inside, ahead)
        q_row = q
        if q_ref is not None:
            lead = change = 0.0
            for j in joints:
                x = q_ref[j] - q[j]
                change += g[j] * x
                ax = x if x > 0.0 else -x
                if ax > lead:
                    lead = ax
            if lead < _LINEAR_LEAD:  # to first order (error below |Hess m| lead^2 / 2)
                if side * change < 0.0:
                    m += change
            else:
                m_ref, g_ref = s.distance_and_gradient(q_ref)
                gn_ref = math.sqrt(sum(g_ref[j] * g_ref[j] for j in joints))
                if side * m_ref < side * m and gn_ref >= 1e-9:
                    m, g, gn, q_row = m_ref, g_ref, gn_ref, q_ref
        a_g = a_fixed if a_fixed is not None else self._deceleration(g, joints, gn)
        d = (side * m - m_min) / gn
        if d >= 0.0:
            reach = 0.0
            for j in joints:
                reach += abs(g[j]) * self._v_max[j]
            a_b, rate = self._brake_fraction * a_g, self.gain * d
            if s.has_curvature:
                allowed = self._curved(s, q_row, qd_prev, g, side, gn, d, a_b, rate, reach)
                if allowed is None:
                    return None  # no command within the speed limits can reach the bound
            else:
                brake = math.sqrt(2.0 * a_b * d)
                allowed = gn * (brake if brake < rate else rate)
                if allowed >= reach:
                    return None
        else:
            rate = -self.gain * d
            allowed = -gn * (_ESCAPE if _ESCAPE < rate else rate)
        row = [0.0] * self.n
        u = box = 0.0
        for j in joints:
            r = row[j] = -side * g[j]
            u += g[j] * qd_prev[j]
            box += r * (lo[j] if r > 0.0 else hi[j])
        braked = -side * u - gn * (_RELAX * a_g) * self.dt
        box += _BOX_SLACK * gn
        floor = braked if braked > box else box
        escape = (k, floor, allowed) if d < 0.0 else None
        return k, row, floor if floor > allowed else allowed, None, escape

    def relax_escapes(self, alpha: float) -> bool:
        """Ask the rows inside a threshold for ``alpha`` (0..1) of their way out (0: only not
        to go deeper), for a step where the rows together are infeasible (two thresholds
        whose ways out conflict); whether there was any such row. ``G`` is unchanged."""
        if not self.escapes:
            return False
        bounds = {k: (f if f > alpha * a else alpha * a) for k, f, a in self.escapes}
        self.on = [(k, row, bounds.get(k, b), j) for k, row, b, j in self.on]
        for k, b in bounds.items():
            self.h[k] = b
        return True

    def _curved(self, s, q, qd_prev, g, side, gn, d, a_b, rate, reach):
        """The allowed approach speed (|g| rad/s) of a set with curvature at the joint-space
        distance ``d`` (rad) outside the threshold, or None when no command within the speed
        limits can reach it (``reach``): the part of ``v^T Hess(m) v`` toward the threshold
        comes off the braking deceleration, down to a tenth of it, and its second-order drop
        over one period (``toward dt^2 / 2``) off the allowed speed, so the discrete step does
        not cross the threshold. The curvature is asked for only where the row can bind."""
        floor = 0.1 * a_b * gn
        if gn * min(rate, math.sqrt(2.0 * floor * d / gn)) >= reach:
            return None
        toward = -side * s.curvature(q, qd_prev, g)
        a = a_b * gn - (toward if toward > 0.0 else 0.0)
        a = floor if floor > a else a
        brake = math.sqrt(2.0 * a * d / gn)  # sqrt(2 a b) in m units, over |grad|
        allowed = gn * (brake if brake < rate else rate)
        if toward > 0.0:
            allowed -= 0.5 * toward * self.dt
        return None if allowed >= reach else allowed

    def _write(self, on: list) -> bool:
        """Set ``G``, ``h`` to the rows of ``on``, every other one off; whether G changed."""
        G, h, rows = self.G, self.h, self._rows
        changed = False
        for k, row, bound, _ in on:
            if rows[k] != row:
                G[k] = rows[k] = row
                changed = True
            h[k] = bound
        if len(on) != len(rows) - rows.count(None):  # a row went off
            for k in set(range(len(rows))) - {k for k, _, _, _ in on}:
                if rows[k] is not None:
                    G[k], h[k], rows[k] = 0.0, INF, None
                    changed = True
        return changed
