"""The mink adapters on the UR10e MJCF, through mink.solve_ik."""

import math

import mink
import mujoco
import numpy as np
import pytest

from spherify import controller, models
from spherify.controller.mink import (
    ElbowLimit,
    Q2ModelLimit,
    ShoulderLimit,
    SingularityLimit,
    WristLimit,
)
from spherify.models.mjcf import robot_mjcf
from tests.controller.helpers import fk, min_distances

R = models.UR10E
Q0 = np.array([0.3, -1.3, 1.6, -1.9, -1.57, 0.2])


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(robot_mjcf(R))


def _run(model, target_q, limits, seconds=3.0, dt=0.002):
    cfg = mink.Configuration(model)
    cfg.update(Q0.copy())
    data = mujoco.MjData(model)
    data.qpos[:6] = target_q
    mujoco.mj_kinematics(model, data)
    site = model.site("flange").id
    T = np.eye(4)
    T[:3, :3] = data.site_xmat[site].reshape(3, 3)
    T[:3, 3] = data.site_xpos[site]
    task = mink.FrameTask("flange", "site", position_cost=1.0, orientation_cost=1.0)
    task.set_target(mink.SE3.from_matrix(T))
    speeds = {name: R.qd_max[i] for i, name in enumerate(controller.mink.UR_JOINT_NAMES)}
    base = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, speeds)]
    qs = [cfg.q[:6].copy()]
    for _ in range(int(seconds / dt)):
        v = mink.solve_ik(cfg, [task], dt, "daqp", damping=1e-6, limits=base + limits)
        cfg.integrate_inplace(v, dt)
        qs.append(cfg.q[:6].copy())
    return np.array(qs)


def test_one_line_adds_wrist_avoidance(model):
    q_sing = Q0.copy()
    q_sing[4] = 0.0  # a wrist-singular target
    plain = min_distances(R, _run(model, q_sing, []))
    guarded = min_distances(R, _run(model, q_sing, [SingularityLimit(model, R)]))
    assert math.degrees(plain["wrist"]) < 1.0  # mink alone drives into the singularity
    assert math.degrees(guarded["wrist"]) >= 4.0 - 1e-3


def test_rows_equal_the_controllers_barrier_rows_times_dt(model):
    cfg = mink.Configuration(model)
    q = np.array([0.2, -1.0, 0.3, -1.0, 0.2, 0.0])  # near the elbow and wrist thresholds
    cfg.update(q)
    lim = SingularityLimit(model, R)
    con = lim.compute_qp_inequalities(cfg, 0.01)
    bs = controller.BarrierSet(R, controller.BarrierConfig(), 0.01, False)
    G, h, _, _ = bs.rows(q.tolist(), [0.0] * 6, lambda: np.zeros(6))
    on = np.array(h) < 1e19
    assert on.sum() >= 2  # the elbow and wrist rows
    assert np.allclose(con.G, G[on]) and np.allclose(con.h, np.array(h)[on] * 0.01)
    assert lim.names == ("elbow", "wrist", "shoulder")


def test_single_barrier_limits(model):
    assert ElbowLimit(model, R).names == ("elbow",)
    assert WristLimit(model, R).names == ("wrist",)
    assert ShoulderLimit(model, R).names == ("shoulder",)
    assert Q2ModelLimit(model, R).names == ("q2_model",)
    q_sing = Q0.copy()
    q_sing[2] = math.radians(1.0)  # nearly stretched elbow target
    d = min_distances(R, _run(model, q_sing, [ElbowLimit(model, R)], seconds=2.0))
    assert math.degrees(d["elbow"]) >= 4.0 - 1e-3


def test_bad_arguments(model):
    with pytest.raises(ValueError, match="joint"):
        SingularityLimit(model, R, joint_names=("a", "b", "c", "d", "e", "f"))
    with pytest.raises(ValueError, match="robot"):
        SingularityLimit(model, "ur10e")


def test_the_same_line_guards_the_panda():
    """On the Panda's MJCF, mink toward the TCP pose of a q6 = pi configuration: alone it
    reaches the wrist set, with SingularityLimit(model, PANDA) it stays 4 deg away (the
    distance from the DH geometry, tests/controller/helpers.py)."""
    arm = models.PANDA
    model = mujoco.MjModel.from_xml_string(robot_mjcf(arm))
    q0 = np.array([0.0, -0.5, 0.8, -1.8, 0.9, math.pi - 0.4, 0.3])
    q_sing = q0.copy()
    q_sing[5] = math.pi
    target = fk(arm, q_sing)

    def closest(limits):
        cfg = mink.Configuration(model)
        cfg.update(q0.copy())
        task = mink.FrameTask("flange", "site", position_cost=1.0, orientation_cost=1.0)
        task.set_target(mink.SE3.from_matrix(target))
        out = math.inf
        for _ in range(1500):
            v = mink.solve_ik(cfg, [task], 0.002, "daqp", damping=1e-6, limits=limits)
            cfg.integrate_inplace(v, 0.002)
            out = min(out, math.degrees(min_distances(arm, cfg.q[None, :7])["wrist"]))
        return out

    base = [mink.ConfigurationLimit(model)]
    assert closest(base) < 1.0
    assert closest(base + [SingularityLimit(model, arm)]) >= 4.0 - 1e-3
    with pytest.raises(ValueError, match="UR set"):
        Q2ModelLimit(model, arm)
