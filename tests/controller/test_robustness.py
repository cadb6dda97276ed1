"""The no-band promise on plants as robots are, at the controller's level: lagging servos
(simulated here by their own equations, independent of MuJoCo), restarts next to a barrier,
solver faults, two thresholds at once, a wound tool joint, bad measurements.

Bands are measured on the plant's true joint angles with the independent distances of
``helpers.distances`` (elbow and wrist angle 2 deg, shoulder 0.02 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from spherify import controller, models
from tests.controller.helpers import (
    DT,
    THRESHOLDS,
    band_targets,
    distances,
    fk,
    nominal,
    run_open_loop,
    tcp_error,
    with_joint,
)

BANDS = {"elbow": math.radians(2.0), "wrist": math.radians(2.0), "shoulder": 0.02}
UR, PANDA = models.UR10E, models.PANDA


class PositionServo:
    """A position-servo arm as most MuJoCo models are: per joint ``I q'' = kp (q_cmd - q) -
    kv q'`` (no feed-forward, no gravity), the command integrated by the user's loop
    (``q_cmd += qd dt``), 0.25 ms substeps."""

    def __init__(self, q0, kp=5000.0, kv=500.0, inertia=None):
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros_like(self.q)
        self.q_cmd = self.q.copy()
        self.kp, self.kv = kp, kv
        n = self.q.size
        self.inertia = np.array(
            inertia if inertia is not None else [3.0, 3.0, 1.0] + [0.1] * (n - 3)
        )

    def measure(self):
        return self.q.copy(), self.qd.copy()

    def step(self, qd_cmd):
        self.q_cmd += qd_cmd * DT
        h = DT / 8
        for _ in range(8):  # semi-implicit Euler
            acc = (self.kp * (self.q_cmd - self.q) - self.kv * self.qd) / self.inertia
            self.qd += acc * h
            self.q += self.qd * h


class LagDelayPlant:
    """A velocity servo behind a first-order lag ``tau`` (s), ``delay`` periods on the
    command and on the measurement, and Gaussian measurement noise ``noise`` (rad)."""

    def __init__(self, q0, tau=0.1, delay=2, noise=1e-3, seed=0):
        self.q = np.array(q0, dtype=float)
        self.v = np.zeros_like(self.q)
        self.tau, self.noise = tau, noise
        self.rng = np.random.default_rng(seed)
        self.commands = [np.zeros_like(self.q)] * delay
        self.measured = [(self.q.copy(), self.v.copy())] * (delay + 1)

    def measure(self):
        q, v = self.measured[0]
        return q + self.rng.normal(0.0, self.noise, q.size), v

    def step(self, qd_cmd):
        self.commands.append(np.array(qd_cmd))
        u = self.commands.pop(0)
        k = 1.0 - math.exp(-DT / 4 / self.tau)  # exact first-order step over DT / 4
        for _ in range(4):
            self.v += (u - self.v) * k
            self.q += self.v * DT / 4
        self.measured.append((self.q.copy(), self.v.copy()))
        self.measured.pop(0)


def run_plant(robot, plant, target, seconds, ctl=None):
    """Close the loop through ``plant``; the true joint angles of every period."""
    ctl = ctl or controller.SingularityAwareController(robot, DT)
    qs = [plant.q.copy()]
    q_min, q_max = np.array(robot.q_min), np.array(robot.q_max)
    for _ in range(int(round(seconds / DT))):
        q, qd = plant.measure()
        qd_cmd = ctl.step(np.clip(q, q_min, q_max), target)
        assert np.isfinite(qd_cmd).all()
        plant.step(qd_cmd)
        qs.append(plant.q.copy())
    return np.array(qs), ctl


def band_steps(robot, qs) -> dict:
    d = distances(robot, qs)
    return {name: int(np.sum(np.abs(d[name]) < BANDS[name])) for name in BANDS if name in d}


def _lagging_plants(robot, q0):
    return {
        "position": PositionServo(q0),
        "lag_delay_noise": LagDelayPlant(q0, tau=0.1, delay=2, noise=1e-3),
    }


@pytest.mark.parametrize("robot", [UR, PANDA], ids=lambda r: r.name)
@pytest.mark.parametrize("kind", ["position", "lag_delay_noise"])
def test_lagging_plants_stay_out_of_every_band(robot, kind):
    """Toward the TCP pose of a configuration on each singular set, through a position servo
    with no feed-forward and through a 100 ms lag with 2 periods of delay each way and
    1e-3 rad of noise: no true joint angle enters a band."""
    for name, q_on in band_targets(robot):
        plant = _lagging_plants(robot, nominal(robot))[kind]
        qs, _ = run_plant(robot, plant, fk(robot, q_on), 3.0)
        assert band_steps(robot, qs) == dict.fromkeys(band_steps(robot, qs), 0), name


@pytest.mark.parametrize("robot", [UR, PANDA], ids=lambda r: r.name)
def test_position_servo_tracks_a_reachable_target_to_a_millimetre(robot):
    q0 = nominal(robot)
    goal = q0 + np.r_[0.3, 0.2, -0.2, 0.2, 0.2, -0.3, np.zeros(robot.dof - 6)]
    plant = PositionServo(q0)
    qs, _ = run_plant(robot, plant, fk(robot, goal), 3.0)
    assert tcp_error(robot, qs[-1], fk(robot, goal)) <= 1e-3


def _parked(robot, name, rng):
    """A configuration just inside the threshold of ``name`` (3.9-3.99 deg or 0.044 m)
    with a target across the set: where the controller parks an arm whose target is out of
    reach."""
    for set_name, q_on in band_targets(robot):
        if set_name != name:
            continue
        q = q_on.copy()
        if name == "shoulder":
            # walk q2 off the set until S reaches 0.044-0.0449 m on the nominal side
            f = lambda x, q=q: distances(robot, with_joint(q, 1, x))["shoulder"]  # noqa: E731
            sign = math.copysign(1.0, f(nominal(robot)[1]))
            goal = sign * rng.uniform(0.044, 0.0449)
            x, step = q[1], math.copysign(1e-3, nominal(robot)[1] - q[1])
            while abs(f(x)) < abs(goal):
                x += step
            lo, hi = sorted((x - step, x))
            from scipy.optimize import brentq

            q = with_joint(q, 1, brentq(lambda y, f=f, goal=goal: f(y) - goal, lo, hi))
        else:
            joint = {"elbow": 2, "wrist": 4}[name] if robot.family.name == "ur" else None
            if joint is None:
                continue
            side = math.copysign(1.0, nominal(robot)[joint] - q_on[joint])
            q[joint] = q_on[joint] + side * math.radians(rng.uniform(3.9, 3.99))
        return q, fk(robot, q_on)
    raise AssertionError(name)


@pytest.mark.parametrize("name", ["elbow", "wrist", "shoulder"])
def test_restart_next_to_a_threshold_never_crosses_the_set(name):
    """20 seeded restarts (a new controller, and reset()) of an arm parked just inside each
    threshold with the target pulling across the set: the distance keeps its sign and never
    enters the band."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        q0, target = _parked(UR, name, rng)
        sign = math.copysign(1.0, distances(UR, q0)[name])
        qs, _, _, ctl = run_open_loop(UR, q0, target, 0.6)
        ctl.reset()
        q = qs[-1]
        for _ in range(150):
            q = q + ctl.step(q, target) * DT
            qs = np.vstack([qs, q])
        d = distances(UR, qs)[name]
        assert np.all(sign * d > BANDS[name]), (name, float(np.min(sign * d)))


class FaultyBackend:
    """Wraps the controller's QP backend and breaks its answer on the steps ``faults``
    selects, in turn: None, NaN, out of the box, breaking a row, an exception, the wrong
    length."""

    KINDS = ("none", "nan", "out_of_box", "row", "raise", "length")

    def __init__(self, inner, faults):
        self.inner, self.faults, self.k = inner, faults, 0
        self.name, self.iterations = inner.name, 0

    def solve(self, H, f, G, h, lb, ub, same_G=False):
        self.k += 1
        x = self.inner.solve(H, f, G, h, lb, ub, same_G)
        kind = self.faults(self.k)
        if kind is None:
            return x
        if kind == "none":
            return None
        if kind == "raise":
            raise RuntimeError("Model has not been set up")
        if kind == "length":
            return np.zeros(len(lb) + 1)
        x = np.zeros(len(lb)) if x is None else x.copy()
        if kind == "nan":
            x[0] = np.nan
        elif kind == "out_of_box":
            x = np.asarray(ub, dtype=float) + 0.5
        elif kind == "row":
            on = [k for k, v in enumerate(h) if v < 1e19]
            x = x + (5.0 * G[on[0]] if on else 1.0)
        return x


def test_solver_faults_never_break_a_band_or_a_limit():
    """2 % of steps plus bursts of 25-250 steps faulty (every kind in turn), toward every
    band target: no exception out of step, no band step, no speed or acceleration beyond
    the limits."""
    rng = np.random.default_rng(3)
    bursts = set()
    for start in rng.integers(0, 1400, 6):
        bursts.update(range(start, start + rng.integers(25, 251)))
    random_faults = set(np.flatnonzero(rng.random(1500) < 0.02).tolist())
    kinds = FaultyBackend.KINDS

    def faults(k):
        if k in bursts or k in random_faults:
            return kinds[k % len(kinds)]
        return None

    vmax, amax = np.array(UR.qd_max), np.array(UR.qdd_max)
    for name, q_on in band_targets(UR):
        ctl = controller.SingularityAwareController(UR, DT)
        ctl.qp = FaultyBackend(ctl.qp, faults)
        q, qd_prev, qs = nominal(UR), np.zeros(6), []
        for _ in range(1500):
            qd = ctl.step(q, fk(UR, q_on))
            assert np.all(np.abs(qd) <= vmax * (1 + 1e-9))
            assert np.all(np.abs(qd - qd_prev) <= amax * DT * (1 + 1e-9) + 1e-12)
            q, qd_prev = q + qd * DT, qd
            qs.append(q)
        assert band_steps(UR, np.array(qs)) == {"elbow": 0, "wrist": 0, "shoulder": 0}, name


def test_two_thresholds_at_once_are_left_within_half_a_second():
    """Pushed inside both the elbow and the shoulder thresholds (20 seeded cases), with a
    regular target: within 0.5 s the arm is out of both (to 1e-5 of the threshold: the way
    out slows as it nears the threshold, min(gain d, 0.2 rad/s))."""
    rng = np.random.default_rng(11)
    target = fk(UR, nominal(UR))
    from scipy.optimize import brentq

    for _ in range(20):
        q = nominal(UR).copy()
        q[2] = math.radians(rng.uniform(2.5, 3.9))
        s_goal = rng.uniform(0.025, 0.044)
        f = lambda x, q=q, s=s_goal: distances(UR, with_joint(q, 1, x))["shoulder"] - s  # noqa: E731
        grid = np.linspace(-3.0, 0.0, 301)
        vals = [f(x) for x in grid]
        i = next(i for i in range(300) if vals[i] * vals[i + 1] < 0)
        q[1] = brentq(f, grid[i], grid[i + 1])
        d0 = distances(UR, q)
        assert d0["elbow"] < THRESHOLDS["elbow"] and abs(d0["shoulder"]) < THRESHOLDS["shoulder"]
        qs, _, _, _ = run_open_loop(UR, q, target, 0.5)
        d = distances(UR, qs[-1:])
        assert abs(d["elbow"][0]) >= THRESHOLDS["elbow"] - 1e-5
        assert abs(d["shoulder"][0]) >= THRESHOLDS["shoulder"] - 1e-5


def test_wound_tool_joint_turns_the_other_way_to_the_pose():
    """q6 = 6.0 rad and a target a quarter turn further about the tool axis: q6 + pi/2 is
    past the 2 pi limit, q6 - 3 pi/2 is not: the arm unwinds and reaches the pose."""
    q0 = nominal(UR).copy()
    q0[5] = 6.0
    goal = q0.copy()
    goal[5] = 6.0 + math.pi / 2 - 2 * math.pi
    T = fk(UR, goal)
    qs, qds, _, ctl = run_open_loop(UR, q0, T, 8.0)
    assert tcp_error(UR, qs[-1], T) < 1e-4
    R = fk(UR, qs[-1])[:3, :3]
    angle = math.acos(max(-1.0, min(1.0, (np.trace(T[:3, :3] @ R.T) - 1) / 2)))
    assert angle < 1e-3
    assert np.all(qs[:, 5] <= UR.q_max[5]) and qs[-1, 5] < 6.0


@pytest.mark.parametrize("factor", [1.01, 10.0])
def test_a_measured_speed_above_the_limits_is_clipped(factor):
    """Seeding with qd_measured beyond qd_max (also with speed_scale 0.5): no exception, a
    command within the speed limits and one acceleration step of the clipped seed."""
    for scale in (1.0, 0.5):
        cfg = controller.ControllerConfig(speed_scale=scale)
        ctl = controller.SingularityAwareController(UR, DT, cfg)
        qd_meas = factor * np.array(UR.qd_max)
        q = nominal(UR)
        qd = ctl.step(q, fk(UR, q), qd_measured=qd_meas)
        v = scale * np.array(UR.qd_max)
        assert np.all(np.abs(qd) <= v * (1 + 1e-9))
        assert np.all(np.abs(qd - np.minimum(qd_meas, v)) <= np.array(UR.qdd_max) * DT + 1e-9)
        assert "qd_measured_clipped" in ctl.status.events


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(position=[0, 0, 0], rotation=np.eye(2)), "rotation"),
        (dict(position=[0, 0], rotation=np.eye(3)), "position"),
        (dict(position=[0, 0, np.nan], rotation=np.eye(3)), "position"),
        (dict(position=[0, 0, 0], rotation=2 * np.eye(3)), "rotation"),
        (dict(position=[0, 0, 0], rotation=np.eye(3), twist=[0] * 5), "twist"),
    ],
)
def test_a_target_built_directly_is_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        controller.Target(**kwargs)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: controller.ControllerConfig(smoothing="no"), "smoothing"),
        (lambda: controller.ControllerConfig(speed_scale="1"), "speed_scale"),
        (lambda: controller.ControllerConfig(speed_scale=True), "speed_scale"),
        (lambda: controller.BarrierConfig(elbow="yes"), "elbow"),
        (lambda: controller.SingularityAwareController(UR, dt=True), "dt"),
        (lambda: controller.SingularityAwareController(UR, dt="0.002"), "dt"),
    ],
)
def test_booleans_and_numbers_are_type_checked_by_name(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_speed_scale_and_seed_command_at_run_time():
    """set_speed_scale bounds every command by scale * qd_max from the next step on;
    seed_command makes a sent command the acceleration bound's reference, keeping the
    barriers' sides."""
    ctl = controller.SingularityAwareController(UR, DT)
    q, target = nominal(UR), fk(UR, nominal(UR) + 0.5)
    for _ in range(200):
        q = q + ctl.step(q, target) * DT
    sides = dict(ctl.barriers.sides)
    ctl.set_speed_scale(0.3)
    for _ in range(400):
        qd = ctl.step(q, target)
        q = q + qd * DT
    assert np.all(np.abs(qd) <= 0.3 * np.array(UR.qd_max) * (1 + 1e-9))
    ctl.seed_command(np.zeros(6), q)
    assert all(ctl.barriers.sides[k] == v for k, v in sides.items())
    qd = ctl.step(q, target)
    assert np.all(np.abs(qd) <= np.array(UR.qdd_max) * DT * (1 + 1e-9))
    for bad in (0.0, 1.5, "0.3", True):
        with pytest.raises(ValueError, match="scale"):
            ctl.set_speed_scale(bad)


def test_calibrated_tracking_with_nominal_barriers():
    """With a calibration (a2, a3, d4 off by 3 mm), the TCP converges on the calibrated
    arm's pose of the target to 0.01 mm; without it, it stays the model difference off."""
    cal = models.ur_robot(
        "ur10e_cal",
        UR.d1,
        UR.a2 - 0.003,
        UR.a3 + 0.003,
        UR.d4 + 0.003,
        UR.d5,
        UR.d6,
        qd_max=UR.qd_max,
        tau_max=UR.tau_max,
    )
    goal = nominal(UR) + np.array([0.3, 0.2, -0.2, 0.2, 0.2, -0.3])
    target = models.DHModel(cal).fk(goal)
    for calibration, expected in ((cal, 1e-5), (None, 2e-3)):
        qs, _, _, ctl = run_open_loop(UR, nominal(UR), target, 3.0, calibration=calibration)
        err = np.linalg.norm(models.DHModel(cal).fk(qs[-1])[:3, 3] - target[:3, 3])
        assert (err < expected) if calibration is not None else (err > expected)
        assert [s.robot if hasattr(s, "robot") else None for s in ctl.barriers.sets][2] is UR


def test_a_measured_angle_just_outside_a_limit_is_clipped_not_an_error():
    """Noise can put a measured angle past a joint limit: up to 0.02 rad it is clipped (the
    step goes on, with an event); farther it is an error naming q."""
    ctl = controller.SingularityAwareController(UR, DT)
    q = nominal(UR).copy()
    q[5] = UR.q_min[5] - 3e-4
    qd = ctl.step(q, fk(UR, nominal(UR)))
    assert np.isfinite(qd).all() and "q_outside_limits" in ctl.status.events
    q[5] = UR.q_min[5] - 0.1
    with pytest.raises(ValueError, match="q is outside the joint limits"):
        ctl.step(q, fk(UR, nominal(UR)))


def test_the_integrated_command_never_crosses_a_joint_limit():
    """A plant that lags far behind (its measurement frozen 0.2 rad short of the base's
    +2 pi limit) with the target past the limit: where a position servo is going, the
    integrated command, stays within the limit (the position bound guards it too)."""
    q = nominal(UR).copy()
    q[0] = UR.q_max[0] - 0.2
    goal = q.copy()
    goal[0] += 1.0
    ctl = controller.SingularityAwareController(UR, DT)
    q_cmd = q.copy()
    for _ in range(1500):
        q_cmd += ctl.step(q, fk(UR, goal)) * DT
        assert q_cmd[0] <= UR.q_max[0] + 1e-9
