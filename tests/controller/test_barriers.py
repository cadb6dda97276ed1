"""BarrierSet rows for every arm: the distances against the DH geometry, the rows against
central finite differences of each SingularSet's distance, the shoulder curvature against
second differences, the braking bound, feasibility (scipy's linprog) and the side logic."""

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from spherify import controller
from spherify.controller.qp.base import INF
from tests.conftest import random_configs
from tests.controller.helpers import DT, distances, family, nominal, with_joint


def _barriers(robot, dt=DT, **kw):
    q2_on = family(robot) == "ur"  # every set of the family
    cfg = controller.BarrierConfig(q2_model=q2_on or None, **kw)
    return controller.BarrierSet(robot, cfg, dt, q2_on)


def _fd(s, q, h=1e-6):
    """Central differences of the set's distance at ``q`` (n,)."""
    m = lambda x: s.distance_and_gradient(x.tolist())[0]  # noqa: E731
    return np.array([(m(q + h * e) - m(q - h * e)) / (2 * h) for e in np.eye(len(q))])


def _zero(robot):
    return lambda: np.zeros(robot.dof)


def test_distances_are_the_geometry_of_the_dh_frames(robot, rng):
    b = _barriers(robot)
    Q = random_configs(rng, robot, 200)
    ref = distances(robot, Q)
    assert set(b.names) == set(ref) == {s.name for s in robot.family.singular_sets(robot)}
    for s in b.sets:
        got = np.array([s.distance_and_gradient(q)[0] for q in Q.tolist()])
        np.testing.assert_allclose(got, ref[s.name], atol=1e-12, err_msg=s.name)
        np.testing.assert_allclose(s.distances(Q), ref[s.name], atol=1e-12, err_msg=s.name)
    for q in Q[:5]:
        assert b.distances(q.tolist()) == pytest.approx(
            {k: float(v) for k, v in distances(robot, q).items()}, abs=1e-12
        )


def test_rows_are_central_differences_of_the_distances(robot, rng):
    """Every row that can bind is ``-side * grad m`` (grad by central differences), written
    to ``G`` with its bound in ``h``; every other row is zero with ``h = INF``."""
    b = _barriers(robot)
    checked = {name: 0 for name in b.names}
    for q in random_configs(rng, robot, 300):
        b.reset()
        G, h, inside, _ = b.rows(q.tolist(), [0.0] * robot.dof, _zero(robot))
        on = {k: (row, bound, joint) for k, row, bound, joint in b.on}
        for k, s in enumerate(b.sets):
            if k not in on:
                assert not G[k].any() and h[k] == INF
                continue
            row, bound, joint = on[k]
            assert np.array_equal(G[k], row) and h[k] == bound
            m, _ = s.distance_and_gradient(q.tolist())
            if abs(abs(m) - math.pi / 2) < 1e-3 or (s.unit == "m" and abs(m) < 1e-4):
                continue  # at an extremum (angle) or a kink of sqrt (Panda): no gradient
            side = 1.0 if m > 0 else -1.0
            if s.name in inside:
                side = b.sides[s.name]
            np.testing.assert_allclose(row, -side * _fd(s, q), atol=1e-6, err_msg=s.name)
            if joint is not None:
                assert [j for j, v in enumerate(row) if v] == [joint]
            checked[s.name] += 1
    # Every set binds somewhere in the joint box at rest (the angle sets near their values).
    assert all(c >= 10 for c in checked.values()), checked


def test_shoulder_curvature_is_the_second_difference(robot, rng):
    (s,) = [s for s in robot.family.singular_sets(robot) if s.name == "shoulder"]
    hstep = 1e-4
    for q in random_configs(rng, robot, 100):
        qd = rng.uniform(-1.0, 1.0, robot.dof)
        m = lambda x: s.distance_and_gradient(x.tolist())[0]  # noqa: E731
        m0, g = s.distance_and_gradient(q.tolist())
        if m0 < 0.02 and family(robot) == "panda":
            continue  # sqrt(Sigma) is not smooth at its zeros
        fd = (m(q + hstep * qd) - 2 * m0 + m(q - hstep * qd)) / hstep**2
        got = s.curvature(q.tolist(), qd.tolist(), g)
        # The UR's is in closed form; the Panda's a forward difference of the gradient
        # (step 1e-3 s), first-order accurate: its error is 1e-3 D^3 m [qd, qd, qd] / 2.
        tol = 1e-5 if family(robot) == "ur" else 2e-3 + 0.03 * abs(fd)
        assert abs(got - fd) <= tol, (q, qd, got, fd)
    for angle in [s for s in robot.family.singular_sets(robot) if s.unit == "rad"]:
        assert angle.curvature(nominal(robot).tolist(), [1.0] * robot.dof, None) is None


def _single(robot, name, dt=DT):
    flags = {n: n == name for n in ("elbow", "wrist", "shoulder")}
    return controller.BarrierSet(robot, controller.BarrierConfig(**flags), dt, False)


def test_braking_bound_stops_at_the_threshold(robot):
    """At rest, far enough out that the braking curve is below the linear one, the allowed
    approach speed v along the unit gradient is the speed a constant deceleration ``a_b =
    brake_fraction |g o qdd_max| / |g|`` sheds exactly at the threshold: v^2 / (2 a_b) = d."""
    joint, value, sign = {"ur": (4, 0.0, 1.0), "panda": (5, math.pi, -1.0)}[family(robot)]
    m_min = math.radians(4.0)
    b = _single(robot, "wrist")
    d = 0.3  # rad beyond the threshold: sqrt(2 a_b d) < gain d for these accelerations
    q = with_joint(nominal(robot), joint, value + sign * (m_min + d))
    b.rows(q.tolist(), [0.0] * robot.dof, _zero(robot))
    ((_, row, bound, j),) = b.on
    (s,) = b.sets
    assert j == joint and np.allclose(row, -_fd(s, q), atol=1e-9)  # m > 0 here
    a_b = 0.5 * robot.qdd_max[joint]
    assert bound > 0 and bound**2 / (2 * a_b) == pytest.approx(d, rel=1e-12)


def test_shoulder_brakes_at_the_two_norm_deceleration(robot, rng):
    """The metric shoulder row at rest (no curvature), on the braking curve: bound = |g|
    sqrt(2 a_b d) with d = (m - m_min) / |g| and a_b = 0.5 |g o qdd_max| / |g| (2-norm;
    the UR's equal accelerations make it qdd_max)."""
    b = _single(robot, "shoulder")
    (s,) = b.sets
    qdd = np.array(robot.qdd_max)
    checked = 0
    for q in random_configs(rng, robot, 300):
        b.reset()
        b.rows(q.tolist(), [0.0] * robot.dof, _zero(robot))
        m, _ = s.distance_and_gradient(q.tolist())
        if not b.on or abs(m) < 0.045 or abs(m) < 1e-3:
            continue
        g = _fd(s, q)
        gn = np.linalg.norm(g)
        d = (abs(m) - 0.045) / gn
        a_b = 0.5 * np.linalg.norm(g * qdd) / gn
        if math.sqrt(2 * a_b * d) >= 20.0 * d:
            continue  # on the linear part
        ((_, _, bound, _),) = b.on
        assert bound == pytest.approx(gn * math.sqrt(2 * a_b * d), rel=1e-5)
        checked += 1
    assert checked >= 10


def test_a_row_alone_never_makes_the_step_infeasible(robot, rng):
    """From any previous command inside the speed box (by one acceleration step), each row
    admits a command within the acceleration and speed boxes (scipy's linprog)."""
    b = _barriers(robot)
    v, a = np.array(robot.qd_max), np.array(robot.qdd_max) * DT
    rows = 0
    for q in random_configs(rng, robot, 60):
        qd_prev = rng.uniform(-(v - a), v - a)
        b.reset()
        b.rows(q.tolist(), qd_prev.tolist(), _zero(robot))
        for _, row, bound, _ in b.on:
            lo, hi = np.maximum(-v, qd_prev - a), np.minimum(v, qd_prev + a)
            res = linprog(row, bounds=list(zip(lo, hi)), method="highs")
            assert res.status == 0 and res.fun <= bound + 1e-9
            rows += 1
    assert rows > 40


def test_sides_outside_inside_and_held(robot):
    """Outside the threshold the side is the sign of the distance; a start inside keeps the
    side it is on (a restart next to a barrier never crosses the set), except within a
    quarter of the threshold of the set, where the side the task velocity reaches within
    0.2 s decides; a side held is kept inside the threshold; reset forgets it. The rows
    then ask to move out toward that side."""
    joint, value, _ = {"ur": (4, 0.0, 1.0), "panda": (5, math.pi, -1.0)}[family(robot)]
    b = _single(robot, "wrist")
    (s,) = b.sets
    slope = s.distance_and_gradient(with_joint(nominal(robot), joint, value + 0.1).tolist())[1]

    def q_of(m):
        """The nominal configuration with the wrist distance ``m`` (rad)."""
        return with_joint(nominal(robot), joint, value + m * slope[joint])

    zero = [0.0] * robot.dof

    def rate_of_m(q):
        """Rate of m of the command on the wrist row's boundary."""
        ((_, row, bound, _),) = b.on
        qd = np.zeros(robot.dof)
        qd[joint] = bound / row[joint]
        return float(_fd(s, q) @ qd)

    for m0, expected in ((0.2, 1.0), (-0.2, -1.0)):
        b.reset()
        q = q_of(m0)
        assert s.distance_and_gradient(q.tolist())[0] == pytest.approx(m0, abs=1e-12)
        b.rows(q.tolist(), zero, _zero(robot))
        assert b.sides == {"wrist": expected}
    for m_park in (math.radians(3.99), math.radians(1.5), -math.radians(3.99)):
        b.reset()  # parked inside the threshold, the task pulling across the set: stays
        q = q_of(m_park)
        qd_task = np.zeros(robot.dof)
        qd_task[joint] = -50.0 * math.copysign(1.0, m_park) * slope[joint]
        con = b.rows(q.tolist(), zero, lambda v=qd_task: v)
        side = math.copysign(1.0, m_park)
        assert b.sides == {"wrist": side} and side * rate_of_m(q) > 0
    m_in = math.radians(0.5)
    for task_rate, expected in ((0.0, 1.0), (-1.0, -1.0), (1.0, 1.0)):
        b.reset()
        q = q_of(m_in)
        qd_task = np.zeros(robot.dof)
        qd_task[joint] = task_rate * slope[joint]  # d m / dt = task_rate
        con = b.rows(q.tolist(), zero, lambda v=qd_task: v)
        assert b.sides == {"wrist": expected}
        assert con.inside == ("wrist",) and expected * rate_of_m(q) > 0  # out, to the side
    b.reset()
    b.rows(q_of(0.2).tolist(), zero, _zero(robot))  # side +1 held ...
    q = q_of(-m_in)  # ... then inside on the other sign: the held side wins
    b.rows(q.tolist(), zero, lambda: -5.0 * np.array(slope))
    assert b.sides == {"wrist": 1.0} and rate_of_m(q) > 0
    b.reset()
    assert b.sides == {} and b.on == []
