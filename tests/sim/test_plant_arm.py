"""sim.Plant of a general arm (the 7-DoF Panda) against ChainModel and physical expectations."""

import math

import numpy as np
import pytest
from spherify.models.arm import PANDA, ur_as_arm
from spherify.models.se3 import rot_z, rotation_error
from spherify.sim import scene
from spherify.sim.plant import HOME, PANDA_READY, home_configuration

from spherify import models, sim
from tests.conftest import random_configs
from tests.sim.test_plant import _move, _place_and_release

CHAIN = models.ChainModel(PANDA)


@pytest.fixture(scope="module")
def plant():
    return sim.Plant.panda()


def _tcp(q, length):
    T = np.eye(4)
    T[2, 3] = length
    return CHAIN.fk(q) @ T


def test_starts_at_the_ready_pose_on_the_pedestal(plant):
    assert plant.dof == 7 and plant.robot is PANDA
    assert np.array_equal(plant.q, PANDA_READY) and np.array_equal(plant.home, PANDA_READY)
    assert np.array_equal(plant.qd, np.zeros(7))
    assert plant.base_pose[2, 3] == pytest.approx(plant.cell.base_height())
    assert plant.cell.table_half_for(PANDA) == pytest.approx(0.85 * PANDA.reach + 0.05)
    # the gripper hangs from the last link, the cup lip on the flange's z axis
    tool = plant.model.body(scene.TOOL_BODY)
    assert plant.model.body(tool.parentid[0]).name == "link7"
    assert np.allclose(plant.tcp_offset[:3, 3], (0, 0, plant.cell.tool.length), atol=1e-15)


def test_home_configuration_per_robot():
    assert np.array_equal(home_configuration(models.UR10E), HOME)
    assert np.array_equal(home_configuration(ur_as_arm(models.UR3E)), HOME)
    assert np.array_equal(home_configuration(PANDA), PANDA_READY)
    limits = {"q_min": (-1.0, 0.5), "q_max": (1.0, 2.5), "qd_max": 1.0, "tau_max": 10.0}
    other = models.ArmParams("other", False, (0.2, 0.0), (0.0, 0.3), (1.0, 0.0), **limits)
    assert np.array_equal(home_configuration(other), (0.0, 1.5))  # middle of the range


def test_tcp_and_flange_poses_and_jacobian_match_the_chain(plant, rng):
    length = plant.cell.tool.length
    for q in random_configs(rng, PANDA, 20):
        plant.reset(q)
        assert np.abs(plant.flange_pose - CHAIN.fk(q)).max() < 1e-12
        assert np.abs(plant.tcp_pose - _tcp(q, length)).max() < 1e-12
        J = plant.jacobian_tcp()
        assert J.shape == (6, 7)
        h = 1e-6  # central differences of the chain's TCP pose
        J_fd = np.zeros((6, 7))
        for j, e in enumerate(np.eye(7) * h):
            Tp, Tm = _tcp(q + e, length), _tcp(q - e, length)
            J_fd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            J_fd[3:, j] = rotation_error(Tp[:3, :3], Tm[:3, :3]) / (2 * h)
        assert np.abs(J - J_fd).max() < 1e-7
        assert plant.sigma_min() == pytest.approx(np.linalg.svd(J_fd)[1][-1], abs=1e-7)


def test_a_ur_as_a_standard_dh_arm_has_a_plant_matching_dh(rng):
    robot = models.UR5E
    plant = sim.Plant.from_robot(ur_as_arm(robot), scene.Cell(tool=None))
    assert plant.dof == 6 and np.array_equal(plant.q, HOME)
    for q in random_configs(rng, robot, 10):
        plant.reset(q)
        assert np.abs(plant.tcp_pose - models.DHModel(robot).fk(q)).max() < 1e-12


def test_a_velocity_step_on_each_joint_settles_within_0_1_s(plant):
    # Stated tolerance: within 1e-3 rad/s of a 1 rad/s step 0.1 s after it (one joint), and
    # 0.15 s after it on all seven joints together; torques within the limits throughout.
    tau_max = np.array(PANDA.tau_max) * (1 + 1e-9)
    for joint in [*range(7), "all"]:
        cmd = np.zeros(7)
        cmd[slice(None) if joint == "all" else joint] = 1.0
        if joint == "all":
            cmd[1::2] = -1.0
        plant.reset(PANDA_READY)
        errors = []
        for _ in range(round(0.25 / plant.dt)):
            info = plant.step(cmd)
            assert not info.velocity_saturated and np.all(np.abs(plant.tau) <= tau_max)
            errors.append(np.abs(plant.qd - cmd).max())
        settle = 0.15 if joint == "all" else 0.1
        assert max(errors[round(settle / plant.dt) - 1 :]) < 1e-3, joint


def _gravity_torque(q, h=1e-6):
    """dV/dq (N m) of the links' potential energy V = sum m_k g z_k, by central differences
    of the chain's centres of mass."""

    def energy(q):
        F = CHAIN.frames(q)
        z = [F[k + 1, 2, :3] @ PANDA.coms[k] + F[k + 1, 2, 3] for k in range(7)]
        return 9.81 * float(np.dot(PANDA.masses, z))

    return np.array([(energy(q + e) - energy(q - e)) / (2 * h) for e in np.eye(7) * h])


def test_zero_command_holds_the_arm_against_gravity():
    plant = sim.Plant.panda(scene.Cell(tool=None))
    stretched = np.array([0.3, 1.2, -0.4, -0.3, 0.5, 1.5, 0.0])  # forward, over the table
    for q0 in (np.array(PANDA_READY), stretched):
        plant.reset(q0)
        for _ in range(round(0.5 / plant.dt)):
            plant.step(np.zeros(7))
        assert np.abs(plant.q - q0).max() < 1e-4
        assert np.abs(plant.qd).max() < 1e-4
        assert np.abs(plant.tau - _gravity_torque(plant.q)).max() < 1e-6  # the servo holds it


def _tool_down(x, y, z, yaw):
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw) @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x, y, z)
    return T


def _ik(plant, T_goal, seed):
    """Damped least squares on the chain's TCP pose (an independent kinematic path), with a
    null-space pull towards ``seed`` until close, inside the joint limits."""
    length = plant.cell.tool.length
    lo, hi = np.array(PANDA.q_min) + 1e-3, np.array(PANDA.q_max) - 1e-3
    q, rest = np.array(seed, dtype=float), np.array(seed, dtype=float)
    for _ in range(500):
        T = _tcp(q, length)
        err = np.concatenate([T_goal[:3, 3] - T[:3, 3], rotation_error(T_goal[:3, :3], T[:3, :3])])
        if np.linalg.norm(err) < 1e-10:
            return q
        J = CHAIN.jacobian(q)
        J[:3] += np.cross(J[3:].T, T[:3, 3] - CHAIN.fk(q)[:3, 3]).T
        J_pinv = J.T @ np.linalg.inv(J @ J.T + 1e-6 * np.eye(6))
        dq = J_pinv @ err
        if np.linalg.norm(err) > 1e-4:
            dq += (np.eye(7) - J_pinv @ J) @ (0.1 * (rest - q))
        q = np.clip(q + dq * min(1.0, 0.2 / np.abs(dq).max()), lo, hi)
    raise AssertionError("IK did not converge")


def test_grasp_carry_release_puts_the_box_where_the_tcp_left_it():
    plant = sim.Plant.panda()
    box = next(b for b in plant.cell.boxes if b.name == "box_medium")
    T = plant.object_pose(box.name)
    yaw = math.atan2(T[1, 0], T[0, 0])
    top = T[2, 3] + box.size[2] / 2
    seed = np.array(PANDA_READY)  # turned towards the box; the tool's yaw is q1 - q7 here
    seed[0] = math.atan2(T[1, 3], T[0, 3])
    seed[6] = seed[0] - yaw
    q_above = _ik(plant, _tool_down(T[0, 3], T[1, 3], top + 0.15, yaw), seed)
    q_touch = _ik(plant, _tool_down(T[0, 3], T[1, 3], top + 0.001, yaw), q_above)
    plant.reset(q_above)
    _move(plant, q_touch, 1.0)
    assert plant.cup_distance(box.name) < plant.cell.tool.seal_distance
    assert plant.grasp() == box.name and plant.holding == box.name
    start = plant.object_pose(box.name)
    _move(plant, q_above, 0.8)
    lifted = plant.object_pose(box.name)
    assert lifted[2, 3] - start[2, 3] == pytest.approx(0.15 - 0.001, abs=2e-3)  # carried
    # to the far side (the base turns by 2.6 rad, within its +-2.9 rad), down on target_a
    target = plant.target_pose("target_a")
    place = _tool_down(target[0, 3], target[1, 3], target[2, 3] + box.size[2] + 0.001, yaw)
    over = place.copy()
    over[2, 3] += 0.15
    seed = np.array(PANDA_READY)
    seed[0] = math.atan2(target[1, 3], target[0, 3])
    seed[6] = seed[0] - yaw
    q_over = _ik(plant, over, seed)
    _move(plant, q_over, 2.5)
    _place_and_release(plant, box, _ik(plant, place, q_over), q_over, target)


@pytest.mark.parametrize(
    "bad", [[0.0] * 6, [0.0] * 8, np.zeros((7, 1)), [0, 0, np.nan, 0, 0, 0, 0]]
)
def test_bad_commands_and_poses_raise_value_error_naming_the_argument(plant, bad):
    with pytest.raises(ValueError, match="qd_cmd"):
        plant.step(bad)
    with pytest.raises(ValueError, match="q0"):
        plant.reset(bad)
    with pytest.raises(ValueError, match="qd0"):
        plant.reset(PANDA_READY, bad)


def test_bad_reset_and_construction_raise_value_error(plant):
    with pytest.raises(ValueError, match="q0"):
        plant.reset(HOME)  # a UR pose: six entries
    with pytest.raises(ValueError, match="q0"):
        plant.reset([0, 0, 0, 0, 0, 0, 0])  # joint 4 must stay below -0.0698 rad
    with pytest.raises(ValueError, match="robot"):
        sim.Plant.from_robot("panda")
    with pytest.raises(ValueError, match="robot"):
        home_configuration(None)
