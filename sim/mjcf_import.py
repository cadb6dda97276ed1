"""A user's own MJCF as a :class:`sim.Plant`, and the DH parameters of its arm.

:func:`plant_from_mjcf` (``Plant.from_mjcf``) wraps an existing MJCF (a file, or its
text) with its own actuators: one ``position``, ``velocity`` or ``motor`` actuator on each
arm joint (detected from the model: gain and bias parameters), driven by the plant's
``step(qd)`` as a user would (:mod:`sim.plant_drives`): position -> ``ctrl`` the
integrated command, velocity -> ``ctrl`` the command, motor -> a joint PD with velocity
feed-forward and bias-force (gravity) compensation computed by the plant.

The arm's joints and actuators are found by :mod:`sim.mjcf_detect`, the DH lengths of a
UR-structure arm by :func:`identify_dh` (:mod:`sim.dh_identify`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np

from spherify.models.robots import RobotParams

from . import plant_drives as drives
from .dh_identify import DHIdentification, identify_dh
from .mjcf_detect import DetectedArm, _load_spec, _site_id, actuator_kind, detect_arm
from .plant import _substeps, home_configuration
from .plant_frames import _matrix_of, _pose
from .plant_kinds import as_plant_kind
from .scene import empty_cell

__all__ = ["DHIdentification", "identify_dh", "plant_from_mjcf", "actuator_kind"]

_MAX_BANDWIDTH_STEP = 0.125  # as sim.plant: largest bandwidth * timestep of a servo


def plant_from_mjcf(
    cls,
    source,
    robot: RobotParams | None = None,
    *,
    joint_names=None,
    site: str | None = None,
    kind=None,
    dt: float = 0.002,
    timestep: float | None = None,
    motor_bandwidth: float | None = None,
):
    """A :class:`sim.Plant` (``cls``) of a user's MJCF ``source`` (a path or the XML text).

    ``joint_names``: the arm's joints, base to tool (default: every hinge an actuator
    drives, in the model's order); ``robot``: its :class:`~models.RobotParams` for the
    limits, the speed scaling and the metrics (default: ``models.UR10E`` for 6 joints,
    ``models.PANDA`` for 7); ``site``: the model's site on the last link (its flange or
    tool; default ``"tcp"``). For a UR-structure ``robot`` the plant's base frame (DH frame
    0) and its flange come from :func:`identify_dh` (``plant.identification``); for another
    arm the base is the frame of the first joint's parent body and the flange the site.
    ``kind``: its lag, delays and noise apply (:mod:`sim.plant_kinds`); the servo is the
    model's own (``plant.servo``: "position", "velocity" or "motor"; a kind asking for the
    position servo needs position actuators). ``timestep``: the physics step (default the
    model's; ``dt`` must be a whole multiple of it). ``motor_bandwidth``: the motor PD's
    natural frequency (rad/s; default ``min(250, 0.125 / timestep)``, as the generated
    servo's).
    """
    kind = as_plant_kind(kind)
    spec = _load_spec(source)
    model0 = spec.compile()
    arm = detect_arm(model0, joint_names, robot, kind)
    robot, servo = arm.robot, arm.servo
    site = "tcp" if site is None else site
    sid = _site_id(model0, site)
    ident, base, flange_in_body, body = _arm_frames(model0, arm, site, sid)
    model = _with_sites(spec, model0.body(body).name, flange_in_body)
    if timestep is not None:
        model.opt.timestep = float(timestep)
    ts = float(model.opt.timestep)

    plant = cls.__new__(cls)
    plant.kind, plant.servo = kind, servo
    plant.robot, plant.dof = robot, robot.dof
    plant.cell = replace(empty_cell(), tool=None)
    plant.dt, plant.timestep = float(dt), ts
    plant.n_substeps = _substeps(float(dt), ts)
    plant.model, plant.data = model, mujoco.MjData(model)
    plant.identification = ident
    plant._index_arm(arm.jids)
    plant._index_sites("spherify_tcp", "spherify_flange", base)
    plant._index_cell()
    if servo == "position":
        plant._drive = drives.PositionDrive(plant, arm.acts)
    elif servo == "velocity":
        plant._drive = drives.VelocityDrive(plant, arm.acts)
    else:
        plant._drive = _motor_drive(plant, arm, motor_bandwidth)
    plant._setup_kind()
    rest = kind.spec if not kind.ideal else ""
    rest = rest.replace("position,", "").replace("velocity,", "")
    plant.description = f"mjcf-{servo}" + (f",{rest}" if rest else "")
    plant.home = home_configuration(robot)
    plant.reset(plant.home)
    return plant


def _arm_frames(model0, arm: DetectedArm, site: str, sid: int):
    """``(identification, base, flange_in_body, body)``: the :func:`identify_dh` result (None
    for an arm not of UR structure), the pose (4, 4) of the plant's base frame in the world,
    the flange's pose (4, 4) in the frame of ``body``, the body the site ``sid`` is on."""
    body = model0.site_bodyid[sid]
    data0 = mujoco.MjData(model0)
    if arm.robot.family.name == "ur":
        ident = identify_dh(model0, arm.names, site, arm.robot)
        mujoco.mj_kinematics(model0, data0)
        B = _pose(data0.xmat[body].reshape(3, 3), data0.xpos[body])
        S = _pose(data0.site_xmat[sid].reshape(3, 3), data0.site_xpos[sid])
        return ident, ident.base, np.linalg.inv(B) @ S @ ident.flange_in_site, body
    flange_in_body = _pose(_matrix_of(model0.site_quat[sid]), np.array(model0.site_pos[sid]))
    mujoco.mj_kinematics(model0, data0)
    parent = model0.body_parentid[model0.jnt_bodyid[arm.jids[0]]]
    base = _pose(data0.xmat[parent].reshape(3, 3), data0.xpos[parent])
    return None, base, flange_in_body, body


def _with_sites(spec, body_name: str, flange_in_body: np.ndarray):
    """The model of ``spec`` with the plant's ``spherify_flange`` and ``spherify_tcp``
    sites at ``flange_in_body`` (4, 4) on the body ``body_name``."""
    body_spec = spec.body(body_name)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(flange_in_body[:3, :3]).reshape(-1))
    for name in ("spherify_flange", "spherify_tcp"):
        body_spec.add_site(name=name, pos=flange_in_body[:3, 3], quat=quat)
    return spec.compile()


def _motor_drive(plant, arm: DetectedArm, motor_bandwidth):
    """The joint PD of the model's motors (:class:`sim.plant_drives.MotorDrive`), critically
    damped at ``motor_bandwidth`` on the joint-space inertia at the home pose; its gains
    are also ``plant.motor_gains``."""
    model, ts = plant.model, plant.timestep
    w = min(250.0, _MAX_BANDWIDTH_STEP / ts) if motor_bandwidth is None else motor_bandwidth
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"motor_bandwidth must be positive (rad/s), got {w!r}")
    d = plant.data
    d.qpos[model.jnt_qposadr[arm.jids]] = home_configuration(arm.robot)
    mujoco.mj_forward(model, d)
    M = np.zeros((model.nv, model.nv))
    try:  # MuJoCo >= 3.3: (m, d, dst); before: (m, dst, d.qM)
        mujoco.mj_fullM(model, d, M)
    except TypeError:
        mujoco.mj_fullM(model, M, d.qM)
    inertia = np.diag(M)[plant._dofs]
    plant.motor_gains = (w * w * inertia, 2.0 * w * inertia)
    return drives.MotorDrive(plant, arm.acts, w * w * inertia, 2.0 * w * inertia)
