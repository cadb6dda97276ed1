"""sim.Plant against the DH model, the closed-form determinant and physical expectations."""

import math
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from spherify import models, sim
from spherify.models import mjcf
from spherify.models.se3 import rot_z, rotation_error
from spherify.sim import render, scene
from spherify.sim.plant import HOME as PLANT_HOME
from spherify.sim.plant import PANDA_READY, home_configuration
from tests.conftest import random_configs

HOME = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
# Poses from which 0.5 s of motion at 1 rad/s, on any joints, touches nothing.
FREE_POSES = [HOME, np.array([0.4, -1.9, 1.2, -2.0, -1.2, 0.3])]


@pytest.fixture(scope="module")
def plant():
    return sim.Plant.ur10e()


def _tcp_in_base(robot, q, tool_length):
    T = models.DHModel(robot).fk(q)
    return T @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, tool_length], [0, 0, 0, 1.0]])


def test_tcp_pose_is_dh_flange_plus_tool_in_the_base_frame(plant, rng):
    robot, length = plant.robot, plant.cell.tool.length
    assert plant.base_pose[2, 3] == pytest.approx(plant.cell.base_height())  # on the pedestal
    for q in random_configs(rng, robot, 50):
        plant.reset(q)
        assert np.abs(plant.tcp_pose - _tcp_in_base(robot, q, length)).max() < 1e-9
        assert np.abs(plant.flange_pose - models.DHModel(robot).fk(q)).max() < 1e-9


def test_tcp_offset_can_be_moved(rng):
    plant = sim.Plant.ur10e(scene.empty_cell())
    assert np.allclose(plant.tcp_offset[:3, 3], (0, 0, plant.cell.tool.length), atol=1e-15)
    offset = np.eye(4)
    offset[:3, :3] = rot_z(0.7)
    offset[:3, 3] = (0.02, 0.0, 0.2)
    plant.set_tcp_offset(offset)
    assert np.abs(plant.tcp_offset - offset).max() < 1e-12
    for q in random_configs(rng, plant.robot, 10):
        plant.reset(q)
        expected = models.DHModel(plant.robot).fk(q) @ offset
        assert np.abs(plant.tcp_pose - expected).max() < 1e-9


def test_every_robot_has_a_plant_matching_dh(robot, rng):
    """Flange and TCP poses and the TCP Jacobian of the plant of every built-in arm (UR
    e-Series, Panda) against its DH model (central differences for the Jacobian)."""
    plant = sim.Plant.from_robot(robot)
    dh, n, length = models.DHModel(robot), robot.dof, plant.cell.tool.length
    assert plant.dof == n and np.array_equal(plant.q, home_configuration(robot))
    assert np.allclose(plant.tcp_offset[:3, 3], (0, 0, length), atol=1e-15)
    for q in random_configs(rng, robot, 10):
        plant.reset(q)
        assert np.abs(plant.flange_pose - dh.fk(q)).max() < 1e-9
        assert np.abs(plant.tcp_pose - _tcp_in_base(robot, q, length)).max() < 1e-9
        J, h, J_fd = plant.jacobian_tcp(), 1e-6, np.zeros((6, n))
        assert J.shape == (6, n)
        for j, e in enumerate(np.eye(n) * h):
            Tp, Tm = _tcp_in_base(robot, q + e, length), _tcp_in_base(robot, q - e, length)
            J_fd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            J_fd[3:, j] = rotation_error(Tp[:3, :3], Tm[:3, :3]) / (2 * h)
        assert np.abs(J - J_fd).max() < 1e-7
        assert plant.sigma_min() == pytest.approx(np.linalg.svd(J_fd)[1][-1], abs=1e-7)


def test_tcp_jacobian_determinant_and_sigma_min(plant, rng):
    robot, length = plant.robot, plant.cell.tool.length
    a2, a3, d5 = robot.a2, robot.a3, robot.d5
    for q in random_configs(rng, robot, 50):
        plant.reset(q)
        J = plant.jacobian_tcp()
        # moving the point from flange to TCP is a unimodular transform: same determinant
        S = a2 * np.cos(q[1]) + a3 * np.cos(q[1] + q[2]) + d5 * np.sin(q[1] + q[2] + q[3])
        closed = a2 * a3 * np.sin(q[2]) * np.sin(q[4]) * S
        assert np.linalg.det(J) == pytest.approx(closed, abs=1e-10)
        # against central differences of the DH TCP pose
        h = 1e-6
        J_fd = np.zeros((6, 6))
        for j in range(6):
            e = np.zeros(6)
            e[j] = h
            Tp, Tm = _tcp_in_base(robot, q + e, length), _tcp_in_base(robot, q - e, length)
            J_fd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            J_fd[3:, j] = rotation_error(Tp[:3, :3], Tm[:3, :3]) / (2 * h)
        assert np.abs(J - J_fd).max() < 1e-7
        assert plant.sigma_min() == pytest.approx(np.linalg.svd(J_fd)[1][-1], abs=1e-7)


@pytest.mark.parametrize("q0", FREE_POSES, ids=["home", "reaching"])
def test_constant_joint_velocity_is_tracked(plant, q0):
    # Stated tolerance: within 1e-3 rad/s of the command 0.15 s after a 1 rad/s step.
    cmd = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    plant.reset(q0)
    errors = []
    for _ in range(round(0.5 / plant.dt)):
        info = plant.step(cmd)
        assert not info.velocity_saturated
        errors.append(np.abs(plant.qd - cmd).max())
    settled = np.array(errors[round(0.15 / plant.dt) :])
    assert settled.max() < 1e-3
    # single joint: settles within 0.1 s to 1e-3 rad/s
    for joint in range(6):
        cmd = np.zeros(6)
        cmd[joint] = 1.0
        plant.reset(q0)
        for _ in range(round(0.1 / plant.dt)):
            plant.step(cmd)
        assert np.abs(plant.qd - cmd).max() < 1e-3


def test_zero_command_holds_the_arm_against_gravity(plant):
    q0 = np.array([0.3, -0.4, 0.3, -1.2, 1.0, 0.0])  # stretched forward, no contact
    plant.reset(q0)
    for _ in range(round(1.0 / plant.dt)):
        plant.step(np.zeros(6))
    assert np.abs(plant.q - q0).max() < 1e-4
    assert np.abs(plant.qd).max() < 1e-4


def test_torques_never_exceed_the_limits(plant):
    tau_max = np.array(plant.robot.tau_max)
    plant.reset(FREE_POSES[1])
    saturated = False
    for k in range(round(0.4 / plant.dt)):
        cmd = np.array(plant.robot.qd_max) * (1.0 if (k // 50) % 2 == 0 else -1.0)
        info = plant.step(cmd)
        assert np.all(np.abs(plant.tau) <= tau_max * (1 + 1e-9))
        saturated |= bool(info.torque_saturated.any())
    assert saturated  # full-speed reversals are torque-limited


def test_speed_limit_scales_the_command_as_a_whole(plant):
    qd_max = np.array(plant.robot.qd_max)
    cmd = np.array([0.5, -2.0, 0.0, 0.3, 0.0, 0.0]) * qd_max  # joint 2 at twice its limit
    plant.reset(HOME)
    before = plant.n_velocity_saturated
    for _ in range(round(0.3 / plant.dt)):
        info = plant.step(cmd)
    assert info.velocity_saturated and info.speed_scale == pytest.approx(0.5)
    assert np.allclose(info.qd_applied, cmd / 2)
    assert np.array_equal(info.qd_cmd, cmd)
    assert plant.n_velocity_saturated - before == round(0.3 / plant.dt)
    assert np.abs(plant.qd - cmd / 2).max() < 1e-3  # same direction, within the limits
    info = plant.step(cmd / 4)
    assert not info.velocity_saturated and info.speed_scale == 1.0


@pytest.mark.parametrize(
    "bad",
    [[0.0] * 5, np.zeros((6, 1)), [0, 0, np.nan, 0, 0, 0], [0, 0, 0, np.inf, 0, 0], "fast", None],
)
def test_bad_commands_raise_value_error_naming_the_argument(plant, bad):
    with pytest.raises(ValueError, match="qd_cmd"):
        plant.step(bad)


def test_bad_reset_and_construction_raise_value_error(plant):
    with pytest.raises(ValueError, match="q0"):
        plant.reset([0, 0, 4.0, 0, 0, 0])  # elbow beyond +-pi
    with pytest.raises(ValueError, match="qd0"):
        plant.reset(HOME, [0, 0, 0, 0, 0, np.nan])
    with pytest.raises(ValueError, match="multiple"):
        sim.Plant.ur10e(dt=0.0015, timestep=0.001)
    with pytest.raises(ValueError, match="scene"):
        sim.Plant.ur10e("pick_place")
    with pytest.raises(ValueError, match="unknown object"):
        plant.object_pose("no_such_box")
    with pytest.raises(ValueError, match="unknown target"):
        plant.set_target_pose("no_such_target", np.eye(4))
    with pytest.raises(ValueError, match="unique"):
        scene.Cell(boxes=[scene.Box("a"), scene.Box("a")])


def test_control_period_and_timestep_are_configurable():
    plant = sim.Plant.ur10e(scene.empty_cell(), dt=0.004, timestep=0.001)
    assert (plant.dt, plant.timestep, plant.n_substeps) == (0.004, 0.001, 4)
    plant.reset(HOME)
    for _ in range(75):
        plant.step(np.full(6, 0.2))
    assert plant.time == pytest.approx(0.3)
    assert np.abs(plant.qd - 0.2).max() < 1e-3  # a slower servo (coarser timestep), tracking


def test_object_and_target_poses_are_settable_on_both_sides_and_at_the_edge_of_reach(plant):
    plant.reset(HOME)
    box = plant.cell.boxes[0]
    table = plant.target_pose("target_a")[2, 3]
    edge = 0.85 * plant.robot.reach  # of the shoulder axis; the table reaches further
    for x, y, yaw in ((-0.6, 0.4, 0.3), (edge, 0.0, 0.0), (0.0, -edge, 1.0)):
        T = np.eye(4)
        T[:3, :3] = rot_z(yaw)
        T[:3, 3] = (x, y, table + box.size[2] / 2 + 0.002)
        plant.set_object_pose(box.name, T)
        assert np.abs(plant.object_pose(box.name) - T).max() < 1e-12
        for _ in range(round(0.3 / plant.dt)):
            plant.step(np.zeros(6))
        rest = plant.object_pose(box.name)  # it landed on the table, where it was put
        assert rest[2, 3] == pytest.approx(table + box.size[2] / 2, abs=1e-3)
        assert np.abs(rest[:2, 3] - (x, y)).max() < 1e-3
        plant.set_target_pose("target_a", T)
        assert np.abs(plant.target_pose("target_a") - T).max() < 1e-12
        site = plant.model.site("target_a").id  # the marker is drawn there too
        assert np.abs(plant.data.site_xmat[site].reshape(3, 3) - T[:3, :3]).max() < 1e-12


def _tool_down(x, y, z, yaw):
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw) @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x, y, z)
    return T


def _ik(plant, T_goal, q):
    """Damped least squares on the DH model (an independent kinematic path), from ``q``
    with the base first turned towards the goal."""
    dh, length = models.DHModel(plant.robot), plant.cell.tool.length
    q = np.array(q, dtype=float)
    p = _tcp_in_base(plant.robot, q, length)[:3, 3]
    turn = math.atan2(T_goal[1, 3], T_goal[0, 3]) - math.atan2(p[1], p[0])
    q[0] += (turn + math.pi) % (2 * math.pi) - math.pi
    for _ in range(300):
        F = dh.fk(q)
        T = _tcp_in_base(plant.robot, q, length)
        err = np.concatenate([T_goal[:3, 3] - T[:3, 3], rotation_error(T_goal[:3, :3], T[:3, :3])])
        if np.linalg.norm(err) < 1e-10:
            return q
        J = dh.jacobian(q)
        J[:3] += np.cross(J[3:].T, T[:3, 3] - F[:3, 3]).T
        dq = np.linalg.solve(J.T @ J + 1e-6 * np.eye(6), J.T @ err)
        q += dq * min(1.0, 0.2 / np.abs(dq).max())
    raise AssertionError("IK did not converge")


def _move(plant, q_goal, duration):
    """Minimum-jerk joint move as velocity commands (feed-forward + position correction)."""
    q0 = plant.q
    n = round(duration / plant.dt)
    for k in range(1, n + 1):
        s = k / n
        ref = q0 + (q_goal - q0) * s**3 * (10 - 15 * s + 6 * s**2)
        ff = (q_goal - q0) * 30 * s**2 * (1 - s) ** 2 / duration
        info = plant.step(ff + 10.0 * (ref - plant.q))
    for _ in range(round(0.2 / plant.dt)):
        info = plant.step(10.0 * (q_goal - plant.q))
    return info


def _pick(plant, name, mass_scale=1.0):
    box = next(b for b in plant.cell.boxes if b.name == name)
    T = plant.object_pose(name)
    yaw = math.atan2(T[1, 0], T[0, 0])
    top = T[2, 3] + box.size[2] / 2
    q_above = _ik(plant, _tool_down(T[0, 3], T[1, 3], top + 0.15, yaw), HOME)
    q_touch = _ik(plant, _tool_down(T[0, 3], T[1, 3], top + 0.001, yaw), q_above)
    plant.reset(q_above)
    _move(plant, q_touch, 1.0)
    return box, q_above, yaw


def test_grasp_carry_release_puts_the_box_where_the_tcp_left_it():
    plant = sim.Plant.ur10e()
    box, q_above, yaw = _pick(plant, "box_medium")
    assert plant.cup_distance(box.name) < plant.cell.tool.seal_distance
    assert plant.grasp() == box.name and plant.holding == box.name
    start = plant.object_pose(box.name)
    _move(plant, q_above, 0.8)
    lifted = plant.object_pose(box.name)
    assert lifted[2, 3] - start[2, 3] == pytest.approx(0.15 - 0.001, abs=2e-3)  # carried
    # to the far side of the base (the base turns by pi at up to 2 rad/s), down on target_b
    target = plant.target_pose("target_b")
    place = _tool_down(target[0, 3], target[1, 3], target[2, 3] + box.size[2] + 0.001, yaw)
    over = place.copy()
    over[2, 3] += 0.15
    q_over = _ik(plant, over, q_above)
    _move(plant, q_over, 3.0)
    _place_and_release(plant, box, _ik(plant, place, q_over), q_over, target)


def _place_and_release(plant, box, q_place, q_over, target):
    """Down to ``q_place`` holding ``box``, release, back up to ``q_over``: the box rests
    where the TCP let it go, on ``target`` (pose (4, 4))."""
    info = _move(plant, q_place, 1.0)
    assert plant.holding == box.name and info.dropped is None
    released_at = plant.tcp_pose
    plant.release()
    assert plant.holding is None
    _move(plant, q_over, 0.5)
    placed = plant.object_pose(box.name)
    expected = released_at[:3, 3] - (0.0, 0.0, box.size[2] / 2 + 0.001)
    assert np.linalg.norm(placed[:3, 3] - expected) < 0.01
    assert np.linalg.norm(placed[:2, 3] - target[:2, 3]) < 0.01


def test_no_grasp_without_contact_and_a_heavy_box_drops():
    plant = sim.Plant.ur10e()
    plant.reset(HOME)
    assert plant.grasp() is None and plant.holding is None
    heavy = scene.Box("heavy", (0.1, 0.1, 0.1), mass=20.0, xy=(0.7, 0.0))  # 196 N > 75 N
    plant = sim.Plant.ur10e(scene.pick_place_cell().with_objects(boxes=[heavy]))
    assert plant.object_names == ("heavy",) and len(plant.target_names) == 3
    assert plant.cell.tool.holding_force < heavy.mass * 9.81
    _, q_above, _ = _pick(plant, "heavy")
    assert plant.grasp() == "heavy"
    dropped = None
    for info in iter(lambda: plant.step(10.0 * (q_above - plant.q)), None):
        dropped = dropped or info.dropped
        if plant.time > 2.0 or dropped:
            break
    assert dropped == "heavy" and plant.holding is None


_RENDER_SCRIPT = textwrap.dedent(
    """
    import sys
    import numpy as np
    {patch}
    from spherify import sim
    from spherify.sim import render
    plant = sim.Plant.ur10e()
    plant.step(np.zeros(6))  # the physics works whatever the GL backend
    try:
        renderer = render.Renderer(plant.model, 64, 48, camera="cell")
    except render.RenderError as exc:
        print("RenderError:", exc)
        sys.exit(3)
    frame = renderer.render(plant.data)
    renderer.close()
    print("backend", renderer.backend, frame.shape, frame.dtype, frame.std())
    """
)


def _run_render_script(patch="", env=None):
    code = _RENDER_SCRIPT.format(patch=patch)
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, **(env or {})},
    )


def test_rendering_works_or_fails_with_a_clear_error(tmp_path):
    # Where a backend works, the frame is a real image; where none does, the clear error.
    proc = _run_render_script()
    if proc.returncode == 3:
        assert "no working OpenGL backend" in proc.stdout and "libosmesa6" in proc.stdout
        return
    assert proc.returncode == 0, proc.stderr
    backend, shape = proc.stdout.split()[1], proc.stdout.split("(")[1].split(")")[0]
    assert backend in render.BACKENDS and shape == "48, 64, 3"
    assert float(proc.stdout.split()[-1]) > 5.0  # not a blank frame
    frames = [np.full((8, 10, 3), v, np.uint8) for v in (0, 128, 255)]
    assert render.write_png(tmp_path / "a.png", frames[1]).stat().st_size > 0
    assert render.write_gif(tmp_path / "a.gif", frames, fps=10).stat().st_size > 0
    with pytest.raises(ValueError, match="gif or .mp4"):
        render.write_video(tmp_path / "a.avi", frames)
    if shutil.which("ffmpeg"):
        assert render.write_video(tmp_path / "a.mp4", frames).stat().st_size > 0
    else:
        with pytest.raises(render.RenderError, match="ffmpeg"):
            render.write_video(tmp_path / "a.mp4", frames)


def test_missing_gl_libraries_give_a_clear_error_not_a_crash():
    # No OSMesa and no EGL library on this "machine", and MUJOCO_GL asking for OSMesa:
    # importing works, the physics runs, and the Renderer says what is missing.
    patch = "import ctypes.util; ctypes.util.find_library = lambda name: None"
    proc = _run_render_script(patch, env={"MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": ""})
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "MUJOCO_GL=osmesa was requested but libOSMesa not found" in proc.stdout
    assert "apt-get install libosmesa6" in proc.stdout
    proc = _run_render_script(patch, env={"MUJOCO_GL": "", "PYOPENGL_PLATFORM": ""})
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "egl: libEGL not found" in proc.stdout and "osmesa: libOSMesa not found" in proc.stdout


def test_committed_scene_asset_is_the_generated_one():
    assert mjcf.asset_path("scene_pick_place").read_text() == scene.cell_mjcf()


# ------------------------------------------------------------- the 7-DoF Panda

PANDA = models.PANDA
PANDA_DH = models.DHModel(PANDA)


@pytest.fixture(scope="module")
def panda_plant():
    return sim.Plant(PANDA)


def _panda_tcp(q, length):
    T = np.eye(4)
    T[2, 3] = length
    return PANDA_DH.fk(q) @ T


def test_panda_starts_at_the_ready_pose_on_the_pedestal(panda_plant):
    plant = panda_plant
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
    assert np.array_equal(home_configuration(models.UR10E), PLANT_HOME)
    assert np.array_equal(home_configuration(models.UR3E), PLANT_HOME)
    assert np.array_equal(home_configuration(PANDA), PANDA_READY)
    limits = {"q_min": (-1.0, 0.5), "q_max": (1.0, 2.5), "qd_max": 1.0, "tau_max": 10.0}
    other = models.RobotParams("other", False, (0.2, 0.0), (0.0, 0.3), (1.0, 0.0), **limits)
    assert np.array_equal(home_configuration(other), (0.0, 1.5))  # middle of the range


def test_a_panda_velocity_step_on_each_joint_settles_within_0_1_s(panda_plant):
    plant = panda_plant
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
    of the DH model's centres of mass."""

    def energy(q):
        F = PANDA_DH.frames(q)
        z = [F[k + 1, 2, :3] @ PANDA.coms[k] + F[k + 1, 2, 3] for k in range(7)]
        return 9.81 * float(np.dot(PANDA.masses, z))

    return np.array([(energy(q + e) - energy(q - e)) / (2 * h) for e in np.eye(7) * h])


def test_zero_command_holds_the_panda_against_gravity():
    plant = sim.Plant(PANDA, scene.Cell(tool=None))
    stretched = np.array([0.3, 1.2, -0.4, -0.3, 0.5, 1.5, 0.0])  # forward, over the table
    for q0 in (np.array(PANDA_READY), stretched):
        plant.reset(q0)
        for _ in range(round(0.5 / plant.dt)):
            plant.step(np.zeros(7))
        assert np.abs(plant.q - q0).max() < 1e-4
        assert np.abs(plant.qd).max() < 1e-4
        # the servo holds it
        assert np.abs(plant.tau - _gravity_torque(plant.q)).max() < 1e-6


def _panda_tool_down(x, y, z, yaw):
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw) @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x, y, z)
    return T


def _panda_ik(plant, T_goal, seed):
    """Damped least squares on the DH model's TCP pose (an independent kinematic path), with a
    null-space pull towards ``seed`` until close, inside the joint limits."""
    length = plant.cell.tool.length
    lo, hi = np.array(PANDA.q_min) + 1e-3, np.array(PANDA.q_max) - 1e-3
    q, rest = np.array(seed, dtype=float), np.array(seed, dtype=float)
    for _ in range(500):
        T = _panda_tcp(q, length)
        err = np.concatenate([T_goal[:3, 3] - T[:3, 3], rotation_error(T_goal[:3, :3], T[:3, :3])])
        if np.linalg.norm(err) < 1e-10:
            return q
        J = PANDA_DH.jacobian(q)
        J[:3] += np.cross(J[3:].T, T[:3, 3] - PANDA_DH.fk(q)[:3, 3]).T
        J_pinv = J.T @ np.linalg.inv(J @ J.T + 1e-6 * np.eye(6))
        dq = J_pinv @ err
        if np.linalg.norm(err) > 1e-4:
            dq += (np.eye(7) - J_pinv @ J) @ (0.1 * (rest - q))
        q = np.clip(q + dq * min(1.0, 0.2 / np.abs(dq).max()), lo, hi)
    raise AssertionError("IK did not converge")


def test_panda_grasp_carry_release_puts_the_box_where_the_tcp_left_it():
    plant = sim.Plant(PANDA)
    box = next(b for b in plant.cell.boxes if b.name == "box_medium")
    T = plant.object_pose(box.name)
    yaw = math.atan2(T[1, 0], T[0, 0])
    top = T[2, 3] + box.size[2] / 2
    seed = np.array(PANDA_READY)  # turned towards the box; the tool's yaw is q1 - q7 here
    seed[0] = math.atan2(T[1, 3], T[0, 3])
    seed[6] = seed[0] - yaw
    q_above = _panda_ik(plant, _panda_tool_down(T[0, 3], T[1, 3], top + 0.15, yaw), seed)
    q_touch = _panda_ik(plant, _panda_tool_down(T[0, 3], T[1, 3], top + 0.001, yaw), q_above)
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
    place = _panda_tool_down(target[0, 3], target[1, 3], target[2, 3] + box.size[2] + 0.001, yaw)
    over = place.copy()
    over[2, 3] += 0.15
    seed = np.array(PANDA_READY)
    seed[0] = math.atan2(target[1, 3], target[0, 3])
    seed[6] = seed[0] - yaw
    q_over = _panda_ik(plant, over, seed)
    _move(plant, q_over, 2.5)
    _place_and_release(plant, box, _panda_ik(plant, place, q_over), q_over, target)


@pytest.mark.parametrize(
    "bad", [[0.0] * 6, [0.0] * 8, np.zeros((7, 1)), [0, 0, np.nan, 0, 0, 0, 0]]
)
def test_bad_panda_commands_and_poses_raise_value_error_naming_the_argument(panda_plant, bad):
    plant = panda_plant
    with pytest.raises(ValueError, match="qd_cmd"):
        plant.step(bad)
    with pytest.raises(ValueError, match="q0"):
        plant.reset(bad)
    with pytest.raises(ValueError, match="qd0"):
        plant.reset(PANDA_READY, bad)


def test_bad_panda_reset_and_construction_raise_value_error(panda_plant):
    plant = panda_plant
    with pytest.raises(ValueError, match="q0"):
        plant.reset(PLANT_HOME)  # a UR pose: six entries
    with pytest.raises(ValueError, match="q0"):
        plant.reset([0, 0, 0, 0, 0, 0, 0])  # joint 4 must stay below -0.0698 rad
    with pytest.raises(ValueError, match="robot"):
        sim.Plant.from_robot("panda")
    with pytest.raises(ValueError, match="robot"):
        home_configuration(None)
