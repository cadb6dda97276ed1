"""MJCF (MuJoCo XML) of a UR e-Series arm, generated from its :class:`~models.RobotParams`,
or of a general arm from its :class:`~models.ArmParams` (last section).

Generating needs no MuJoCo (only :mod:`xml.etree`); ``python -m spherify.models.mjcf`` rewrites the
committed ``models/mjcf/ur10e.xml`` and ``models/mjcf/panda.xml``.

Kinematics. Body ``i`` (``shoulder_link`` ... ``wrist_3_link``) has the frame
``F_{i-1} Rz(q_i)`` (DH frame ``i - 1`` turned by its joint), so every joint is a hinge about
the body's z axis through its origin, ``qpos`` equals the DH angles, and the child body
sits at ``Tz(d_i) Tx(a_i) Rx(alpha_i)``. The ``flange`` site is tool0 = DH frame 6; the
``tcp`` site, in the same body, is where a tool puts it (``tcp`` argument). The ``base``
body is DH frame 0.

Geometry (collision = visual): a cylinder on every joint axis (the joint housing) and a
cylinder tube along the upper arm and the forearm, sized from the UR10e's (housing radii
75 / 62.5 / 47.5 mm, tubes 54 / 43 mm) and scaled by ``d4 / d4_UR10e``; the tubes lie in the
planes of the real links (UR10e shoulder offset 176 mm, elbow offset -137 mm), which are
fixed by ``d4`` as on the real arms. Links never collide with each other (the real arm
avoids that in software); they collide with the environment and with objects.

Dynamics. UR's link masses and centres of mass (DH link frames); inertias of solid
cylinders of the links' size about the centre of mass; armature (reflected rotor inertia,
an estimate: 1e-3 s^2 times the joint's torque, kg m^2) and viscous damping (0.02 s times
the torque, N m s/rad).

Actuation: the joint-velocity servo of UR's ``speedj``. Each joint has two actuators
driven by the same command ``qd_ref`` (rad/s), so that the joint torque is::

    tau = clamp(kp (q_ref - q) + kv (qd_ref - qd) + g(q), -tau_max, tau_max)

``q_ref`` is the integral of ``qd_ref`` (the activation of an integrator actuator, as
``intvelocity`` but with ``actearly``, limited to the joint range), ``kv (qd_ref - qd)`` a
``velocity`` actuator, ``g(q)`` MuJoCo's gravity compensation of the arm's own links counted
as actuator force (``actuatorgravcomp``), and the joint's ``actuatorfrcrange`` clamps the
sum to ``robot.tau_max``. Gains: a critically damped loop of natural frequency
:data:`SERVO_BANDWIDTH` on an upper estimate of each joint's inertia.

Why this form: a PD on the integrated reference with velocity feed-forward tracks a
constant velocity with zero steady-state velocity error (a constant load, e.g. joint
damping, leaves only a constant position lag ``load / kp``), where a pure velocity servo
(``velocity`` actuator alone) keeps a velocity error ``load / kv`` and drifts in position,
and a ``position`` actuator on the integral alone lags by ``kv qd / kp``. Measured on the
UR10e (``examples/plant_benchmark.py``), a 1 rad/s step settles to within 0.01 rad/s in
26-80 ms on one joint, 70-110 ms on all six together (torque-limited), and the error is
then below 3e-4 rad/s (1e-6 rad/s on one joint).

General arms (:class:`~models.ArmParams`, e.g. the Panda, either DH convention): the same
servo, dynamics rules, sites and collision classes, with primitive geometry; ``joint1`` ...
``jointn`` move ``link1`` ... ``linkn``. Body i turns with joint i about its z axis, so
``qpos`` equals the DH angles: in the modified convention body i is DH frame i, placed in
body i - 1 at ``Rx(alpha_i) Tx(a_i) Tz(d_i)``; in the standard one it is ``F_{i-1} Rz(q_i)``
as for the URs. Each link offset is a cylinder: its ``d`` part along the joint axis, its
``a`` part along the common normal, each in the body it is fixed to. A joint housing is a
cylinder on the axis, of radius 60 mm (tau_max / 87 N m)^(1/4) (about the Panda's 60 mm at
its 87 N m joints; within 15 % of the UR10e's 75 / 62.5 / 47.5 mm); tubes are 0.8 times the
housing of their body. Joint 1 is taken to turn about the base's z axis: the base is a
cylinder up to half of ``d_1``, where link 1 starts. Inertias: those of the link's
cylinders (solid, of uniform density) about the published centre of mass. Measured on the
Panda (``examples/plant_benchmark.py --robot panda``), a 1 rad/s step settles to within
0.01 rad/s in 24-64 ms on one joint, 52-76 ms on all seven together, the error then below
6e-4 rad/s (3e-6 rad/s on one joint).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .arm import PANDA, ArmParams
from .chain import ChainModel
from .dh import DHModel
from .robots import UR10E, RobotParams
from .se3 import rot_x
from .validation import as_pose

__all__ = [
    "JOINT_NAMES",
    "LINK_NAMES",
    "SERVO_BANDWIDTH",
    "COLLISION_BITS",
    "ASSET_DIR",
    "robot_tree",
    "robot_mjcf",
    "joint_names",
    "link_names",
    "flange_offset",
    "servo_gains",
    "joint_inertia_bound",
    "asset_path",
    "write_assets",
    "fmt_number",
    "fmt_vector",
    "sub_element",
    "pose_attrib",
]

#: Joint names (as in ur_description); joint i moves body ``LINK_NAMES[i]``.
JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
LINK_NAMES = (
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)

#: Natural frequency (rad/s) of the joint servo, critically damped.
SERVO_BANDWIDTH = 250.0

#: contype bits: a geom of kind k collides with the kinds in ``COLLISION_BITS[k][1]``.
COLLISION_BITS = {
    "environment": (1, 2 | 4),
    "robot": (2, 1 | 4),
    "object": (4, 1 | 2 | 4),
}

#: Folder of the committed MJCF files.
ASSET_DIR = Path(__file__).resolve().parent / "mjcf"

_D4_UR10E = 0.17415
_FLANGE_RADIUS = 0.0315  # m, ISO 9409-1-50-4-M6 tool flange (63 mm)
_FLANGE_THICKNESS = 0.008  # m
_ARMATURE_PER_TORQUE = 1e-3  # s^2
_DAMPING_PER_TORQUE = 0.02  # s


def fmt_number(v: float, digits: int = 12) -> str:
    """MJCF text of a float rounded to ``digits`` significant digits (17: exact)."""
    v = float(format(float(v), f".{digits}g"))
    if v == 0.0:
        return "0"
    text = repr(v)
    return text[:-2] if text.endswith(".0") else text


def fmt_vector(*values, digits: int = 12) -> str:
    """MJCF text of numbers and arrays, flattened and joined by spaces."""
    flat = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in values])
    return " ".join(fmt_number(v, digits) for v in flat)


def _rx_quat(alpha: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of Rx(alpha)."""
    return (math.cos(alpha / 2.0), math.sin(alpha / 2.0), 0.0, 0.0)


class _Dims:
    """Link dimensions (m) of a UR arm, scaled from the UR10e by ``d4``."""

    def __init__(self, robot: RobotParams):
        s = robot.d4 / _D4_UR10E
        self.r_shoulder = 0.075 * s  # joints 1 and 2
        self.r_elbow = 0.0625 * s  # joint 3
        self.r_wrist = 0.0475 * s  # joints 4, 5, 6
        self.r_upper = 0.054 * s  # upper-arm tube
        self.r_fore = 0.043 * s  # forearm tube
        self.r_base = 0.095 * s
        self.z_base = robot.d1 - 1.07 * self.r_shoulder  # top of the fixed base
        # Offsets of the tubes along the joint-2/3 axes (z1 = z2 = z3): UR10e 176 / 39 mm.
        self.o_upper = robot.d4 * (0.176 / _D4_UR10E)
        self.o_fore = robot.d4 * (0.039 / _D4_UR10E)


def _cylinder_inertia(mass: float, radius: float, length: float, axis: int) -> np.ndarray:
    """Principal inertia (kg m^2) of a solid cylinder along body axis ``axis`` (0, 1, 2)."""
    perp = mass * (3.0 * radius**2 + length**2) / 12.0
    inertia = np.full(3, perp)
    inertia[axis] = 0.5 * mass * radius**2
    return inertia


def _link_inertias(robot: RobotParams, dims: _Dims) -> list[np.ndarray]:
    """Diagonal inertias of the six links in their body frames (kg m^2)."""
    m = robot.masses
    return [
        _cylinder_inertia(m[0], dims.r_shoulder, robot.d1 - dims.z_base + dims.r_shoulder, 2),
        _cylinder_inertia(m[1], dims.r_upper, abs(robot.a2), 0),
        _cylinder_inertia(m[2], dims.r_fore, abs(robot.a3), 0),
        _cylinder_inertia(m[3], dims.r_wrist, robot.d5 + dims.r_wrist, 1),
        _cylinder_inertia(m[4], dims.r_wrist, robot.d6 + dims.r_wrist, 1),
        _cylinder_inertia(m[5], dims.r_wrist, 2.0 * dims.r_wrist, 2),
    ]


def _dh_offsets(robot: RobotParams) -> list[tuple[np.ndarray, float]]:
    """``(translation, alpha)`` of DH frame i in body i: ``Tz(d_i) Tx(a_i) Rx(alpha_i)``."""
    return [
        (np.array([a, 0.0, d]), alpha)
        for a, d, alpha in zip(robot.dh_a, robot.dh_d, robot.dh_alpha)
    ]


def _com_in_body(robot: RobotParams) -> np.ndarray:
    """Centres of mass in the body frames (m), from the DH link frames of ``robot.coms``."""
    return np.array(
        [t + rot_x(alpha) @ np.array(c) for (t, alpha), c in zip(_dh_offsets(robot), robot.coms)]
    )


def _ur_inertia_bound(robot: RobotParams) -> np.ndarray:
    dims = _Dims(robot)
    grid = np.arange(-4, 4) * (math.pi / 4.0)
    mesh = np.meshgrid(grid, grid, grid, grid, indexing="ij")
    Q = np.zeros((grid.size**4, 6))
    for j, g in enumerate(mesh, start=1):
        Q[:, j] = g.ravel()
    F = DHModel(robot).frames(Q)  # (N, 7, 4, 4)
    com_local = [np.array(c) for c in robot.coms]
    inertias = _link_inertias(robot, dims)
    M = np.zeros((Q.shape[0], 6))
    for k in range(6):
        R_k = F[:, k + 1, :3, :3]
        com = np.einsum("nij,j->ni", R_k, com_local[k]) + F[:, k + 1, :3, 3]
        # Body k's axes are F_{k} Rx(alpha_k)^T; its inertia in the base frame:
        R_body = R_k @ rot_x(robot.dh_alpha[k]).T
        I_base = np.einsum("nij,j,nkj->nik", R_body, inertias[k], R_body)
        for i in range(k + 1):
            z = F[:, i, :3, 2]
            r = np.cross(z, com - F[:, i, :3, 3])
            M[:, i] += robot.masses[k] * np.sum(r * r, axis=1)
            M[:, i] += np.einsum("ni,nij,nj->n", z, I_base, z)
    armature = _ARMATURE_PER_TORQUE * np.array(robot.tau_max)
    return M.max(axis=0) + armature


def _arm_inertia_diagonal(arm: ArmParams, layout: _ArmLayout, Q: np.ndarray) -> np.ndarray:
    """Diagonal (N, n) of the links' joint-space inertia matrix at configurations ``Q``."""
    chain = ChainModel(arm)
    F = chain.frames(Q)
    axes = chain.select_axes(F)
    Z, P = axes[..., :3, 2], axes[..., :3, 3]  # (N, n, 3): joint axes and points on them
    M = np.zeros(Q.shape)
    for k in range(arm.dof):
        B = F[:, k + 1] @ np.linalg.inv(layout.link[k])  # body k + 1 in the base frame
        R = B[:, :3, :3]
        com = R @ layout.com[k] + B[:, :3, 3]
        z_body = Z[:, : k + 1] @ R  # the axes of joints 1 .. k + 1 in body k + 1
        r = np.cross(Z[:, : k + 1], com[:, None, :] - P[:, : k + 1])
        M[:, : k + 1] += arm.masses[k] * np.sum(r * r, axis=-1)
        M[:, : k + 1] += np.sum((z_body @ layout.inertia[k]) * z_body, axis=-1)
    return M


def _arm_inertia_bound(arm: ArmParams) -> np.ndarray:
    layout, n = _ArmLayout(arm), arm.dof
    lo, hi = np.array(arm.q_min), np.array(arm.q_max)
    # A grid over q_2 .. q_{n-1} (q_1 does not change M), steps of at most pi/4 ...
    grids = [np.zeros(1)]
    for a, b in zip(lo[1 : n - 1], hi[1 : n - 1]):
        span = min(b - a, 2.0 * math.pi)
        grids.append(np.linspace(a, a + span, math.ceil(span / (math.pi / 4.0)) + 1))
    if n > 1:
        grids.append(np.clip(np.zeros(1), lo[-1], hi[-1]))
    Q = np.stack([g.ravel() for g in np.meshgrid(*grids, indexing="ij")], axis=1)
    best = Q[_arm_inertia_diagonal(arm, layout, Q).argmax(axis=0)]  # (n joints, n)
    # ... then, per joint, a pattern search over q_2 .. q_n around the grid's maximum.
    pattern = np.stack(np.meshgrid(*[[0.0]] + [[-1.0, 0.0, 1.0]] * (n - 1), indexing="ij"))
    pattern = pattern.reshape(n, -1).T  # (3^(n-1), n)
    step, joints = math.pi / 4.0, np.arange(n)
    for _ in range(4):
        step /= 2.0
        candidates = np.clip(best[:, None, :] + step * pattern, lo, hi)  # (n, K, n)
        M = _arm_inertia_diagonal(arm, layout, candidates.reshape(-1, n))
        M = M.reshape(candidates.shape)[joints, :, joints]  # (n, K): joint j's own M_jj
        best = candidates[joints, M.argmax(axis=1)]
    return M.max(axis=1) + _ARMATURE_PER_TORQUE * np.array(arm.tau_max)


def joint_inertia_bound(robot: RobotParams | ArmParams) -> np.ndarray:
    """Largest inertia ``M_ii`` (kg m^2) of each joint over the joint space, armature included.

    The maximum over a grid of configurations (UR: q2..q5 in steps of pi/4; an
    :class:`~models.ArmParams`: q2..q(n-1) in steps of at most pi/4 within the joint limits,
    then a pattern search down to pi/64 around each joint's maximum) of the diagonal of the
    joint-space inertia matrix of the links (masses at their centres of mass plus their
    cylinder inertias); within 1 % of MuJoCo's ``M`` of the generated model.
    """
    if isinstance(robot, ArmParams):
        return _arm_inertia_bound(robot)
    _check_robot(robot)
    return _ur_inertia_bound(robot)


def servo_gains(
    robot: RobotParams | ArmParams, bandwidth: float = SERVO_BANDWIDTH
) -> tuple[np.ndarray, np.ndarray]:
    """Servo gains ``(kp (N m/rad), kv (N m s/rad))``, (n,) each: critically damped at
    ``bandwidth`` (rad/s) on :func:`joint_inertia_bound`."""
    if not (math.isfinite(bandwidth) and bandwidth > 0.0):
        raise ValueError(f"bandwidth must be a positive number (rad/s), got {bandwidth!r}")
    inertia = joint_inertia_bound(robot)
    return bandwidth * bandwidth * inertia, 2.0 * bandwidth * inertia


def _check_robot(robot) -> None:
    if not isinstance(robot, (RobotParams, ArmParams)):
        raise ValueError(f"robot must be a RobotParams or an ArmParams, got {type(robot).__name__}")


def joint_names(robot: RobotParams | ArmParams) -> tuple[str, ...]:
    """Joint names of ``robot``'s MJCF, in chain order: :data:`JOINT_NAMES` for a UR,
    ``joint1`` ... ``jointn`` for an :class:`~models.ArmParams` (as mujoco_menagerie's Panda)."""
    _check_robot(robot)
    if isinstance(robot, RobotParams):
        return JOINT_NAMES
    return tuple(f"joint{i}" for i in range(1, robot.dof + 1))


def link_names(robot: RobotParams | ArmParams) -> tuple[str, ...]:
    """Names of the moving bodies (joint i moves body i): :data:`LINK_NAMES` for a UR,
    ``link1`` ... ``linkn`` for an :class:`~models.ArmParams`."""
    _check_robot(robot)
    if isinstance(robot, RobotParams):
        return LINK_NAMES
    return tuple(f"link{i}" for i in range(1, robot.dof + 1))


def flange_offset(robot: RobotParams | ArmParams) -> np.ndarray:
    """Pose (4, 4) of the flange in the frame of the last body (m): ``Tz(d6)`` for a UR."""
    _check_robot(robot)
    if isinstance(robot, ArmParams):  # frame n is body n (modified) or its DH row away
        row = (robot.a[-1], robot.d[-1], robot.alpha[-1], False)
        return (np.eye(4) if robot.modified else _dh_row(*row)) @ robot.flange_matrix
    T = np.eye(4)
    T[2, 3] = robot.d6
    return T


def _dh_row(a: float, d: float, alpha: float, modified: bool) -> np.ndarray:
    """The constant part (4, 4) of a DH row: ``Rx(alpha) Tx(a) Tz(d)`` (modified) or
    ``Tz(d) Tx(a) Rx(alpha)`` (standard)."""
    T = np.eye(4)
    T[:3, :3] = rot_x(alpha)
    T[:3, 3] = (a, -math.sin(alpha) * d, math.cos(alpha) * d) if modified else (a, 0.0, d)
    return T


def _solid_cylinders_inertia(mass: float, cylinders, point: np.ndarray) -> np.ndarray:
    """Inertia (3, 3) about ``point`` of solid cylinders ``(start, end, radius)`` (m) of
    uniform density and total ``mass`` (kg)."""
    volumes = [math.pi * r**2 * np.linalg.norm(np.subtract(b, a)) for a, b, r in cylinders]
    inertia = np.zeros((3, 3))
    for (a, b, r), volume in zip(cylinders, volumes):
        m = mass * volume / sum(volumes)
        a, b = np.asarray(a, float), np.asarray(b, float)
        length = np.linalg.norm(b - a)
        u = (b - a) / length
        perp = m * (3.0 * r**2 + length**2) / 12.0
        inertia += perp * np.eye(3) + (0.5 * m * r**2 - perp) * np.outer(u, u)
        s = (a + b) / 2.0 - point
        inertia += m * (s @ s * np.eye(3) - np.outer(s, s))
    return inertia


class _ArmLayout:
    """Bodies and geometry of an :class:`~models.ArmParams` (module docstring), lists over
    the links: ``body`` pose (4, 4) of body i in body i - 1 (the base for i = 1), ``link``
    DH link frame i in body i, ``com`` (m) and ``inertia`` (kg m^2, about the com) in body i,
    ``geoms`` ``(suffix, start, end, radius, material)``, the base's in ``base_geoms``;
    ``flange``: the flange in body n."""

    def __init__(self, arm: ArmParams):
        if arm.masses is None or arm.coms is None:
            raise ValueError(f"robot {arm.name!r} needs masses and coms for its MJCF")
        n = arm.dof
        rows = [_dh_row(*row, arm.modified) for row in zip(arm.a, arm.d, arm.alpha)]
        eye = np.eye(4)
        self.body = rows if arm.modified else [eye, *rows[:-1]]
        self.link = [eye] * n if arm.modified else rows
        self.flange = flange_offset(arm)
        housing = 0.06 * (np.array(arm.tau_max) / 87.0) ** 0.25
        tube = 0.8 * housing
        d, a = arm.d, arm.a
        base_top = 0.5 * abs(d[0])
        body1_z = d[0] if arm.modified else 0.0  # height of body 1's origin above the base
        self.base_geoms = [("foot", (0, 0, 0), (0, 0, base_top), 1.25 * housing[0], "arm_joint")]
        self.geoms = [[] for _ in range(n)]
        for i in range(n):
            lo = base_top if i == 0 else 0.0  # link 1 starts on the base
            if arm.modified:  # a along x of body i - 1, then d along the axis of body i
                holder = self.base_geoms if i == 0 else self.geoms[i - 1]
                holder.append(("a", (0, 0, 0), (a[i], 0, 0), tube[max(i - 1, 0)], "arm_link"))
                self.geoms[i].append(("d", (0, 0, lo - d[i]), (0, 0, 0), tube[i], "arm_link"))
            else:  # d along the axis of body i, then a along x of frame i
                self.geoms[i].append(("d", (0, 0, lo), (0, 0, d[i]), tube[i], "arm_link"))
                self.geoms[i].append(("a", (0, 0, d[i]), (a[i], 0, d[i]), tube[i], "arm_link"))
            c = max(0.0, base_top + housing[0] - body1_z) if i == 0 else 0.0
            r = housing[i]
            self.geoms[i].append(("housing", (0, 0, c - r), (0, 0, c + r), r, "arm_joint"))
        tip, z = self.flange[:3, 3], self.flange[:3, 2]
        self.geoms[-1].append(("tube", self.link[-1][:3, 3], tip, tube[-1], "arm_link"))
        disc = tip - _FLANGE_THICKNESS * z
        self.geoms[-1].append(("flange", disc, tip, _FLANGE_RADIUS, "arm_flange"))
        self.base_geoms = [g for g in self.base_geoms if _length(g) > 1e-9]
        self.geoms = [[g for g in geoms if _length(g) > 1e-9] for geoms in self.geoms]
        self.com = [L[:3, :3] @ c + L[:3, 3] for L, c in zip(self.link, np.array(arm.coms))]
        self.inertia = [
            _solid_cylinders_inertia(m, [g[1:4] for g in geoms], com)
            for m, geoms, com in zip(arm.masses, self.geoms, self.com)
        ]


def _length(geom) -> float:
    return float(np.linalg.norm(np.subtract(geom[2], geom[1])))


def sub_element(parent: ET.Element, tag: str, **attrib) -> ET.Element:
    """``ET.SubElement`` dropping the attributes that are ``None``."""
    return ET.SubElement(parent, tag, {k: v for k, v in attrib.items() if v is not None})


def _cylinder(body: ET.Element, name: str, start, end, radius: float, material: str) -> None:
    sub_element(
        body,
        "geom",
        name=name,
        type="cylinder",
        fromto=fmt_vector(start, end),
        size=fmt_number(radius),
        material=material,
    )


def _tcp_attrib(tcp, d6: float) -> dict[str, str]:
    """``pos`` and ``quat`` of the tcp site in the wrist-3 body (the flange is at z = d6),
    ``tcp`` = pose (4, 4) of the TCP in the flange frame."""
    T = np.eye(4) if tcp is None else as_pose(tcp, name="tcp")
    pos = T[:3, 3] + (0.0, 0.0, d6)
    return {
        "pos": fmt_vector(pos, digits=17),
        "quat": fmt_vector(_matrix_quat(T[:3, :3]), digits=17),
    }


def pose_attrib(T: np.ndarray) -> dict[str, str | None]:
    """MJCF ``pos`` and ``quat`` (None for no rotation) of the pose ``T`` (4, 4), exact."""
    identity = np.array_equal(T[:3, :3], np.eye(3))
    return {
        "pos": fmt_vector(T[:3, 3], digits=17),
        "quat": None if identity else fmt_vector(_matrix_quat(T[:3, :3]), digits=17),
    }


def _matrix_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    candidates = [t, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(candidates))
    if k == 0:
        w = math.sqrt(1.0 + t) / 2.0
        q = [
            w,
            (R[2, 1] - R[1, 2]) / (4 * w),
            (R[0, 2] - R[2, 0]) / (4 * w),
            (R[1, 0] - R[0, 1]) / (4 * w),
        ]
    else:
        i, j, l = [(0, 1, 2), (1, 2, 0), (2, 0, 1)][k - 1]
        v = math.sqrt(1.0 + 2.0 * R[i, i] - t) / 2.0
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (R[l, j] - R[j, l]) / (4 * v)
        q[1 + i] = v
        q[1 + j] = (R[j, i] + R[i, j]) / (4 * v)
        q[1 + l] = (R[l, i] + R[i, l]) / (4 * v)
    q = np.array(q)
    return q if q[0] >= 0.0 else -q


def _model_root(robot: RobotParams | ArmParams, materials) -> ET.Element:
    """``<mujoco>`` with the compiler, option, the robot's default class and ``materials``
    ``(name, attributes)``."""
    root = ET.Element("mujoco", model=robot.name)
    sub_element(root, "compiler", angle="radian", autolimits="true")
    sub_element(root, "option", timestep="0.0005", integrator="implicitfast")

    default = sub_element(sub_element(root, "default"), "default", **{"class": robot.name})
    contype, conaffinity = COLLISION_BITS["robot"]
    sub_element(default, "geom", contype=str(contype), conaffinity=str(conaffinity), group="2")
    sub_element(default, "joint", type="hinge", axis="0 0 1", actuatorgravcomp="true")
    sub_element(default, "site", group="4", size="0.005")

    asset = sub_element(root, "asset")
    for name, attrib in materials:
        sub_element(asset, "material", name=name, **attrib)
    return root


def _joint(body: ET.Element, robot: RobotParams | ArmParams, i: int, name: str) -> None:
    """Hinge ``name`` of joint ``i`` (0-based): range, torque limit, armature, damping."""
    sub_element(
        body,
        "joint",
        name=name,
        range=fmt_vector(robot.q_min[i], robot.q_max[i], digits=17),
        actuatorfrcrange=fmt_vector(-robot.tau_max[i], robot.tau_max[i], digits=17),
        armature=fmt_number(_ARMATURE_PER_TORQUE * robot.tau_max[i]),
        damping=fmt_number(_DAMPING_PER_TORQUE * robot.tau_max[i]),
    )


def _servo(root: ET.Element, robot: RobotParams | ArmParams, servo_bandwidth: float) -> None:
    """The ``actuator`` element: ``{joint}_ref`` and ``{joint}_vel`` per joint."""
    kp, kv = servo_gains(robot, servo_bandwidth)
    actuator = sub_element(root, "actuator")
    for i, joint in enumerate(joint_names(robot)):
        qd = fmt_vector(-robot.qd_max[i], robot.qd_max[i], digits=17)
        sub_element(  # intvelocity with actearly: q_ref integrates qd_ref, force kp (q_ref - q)
            actuator,
            "general",
            name=f"{joint}_ref",
            joint=joint,
            dyntype="integrator",
            gaintype="fixed",
            biastype="affine",
            gainprm=fmt_number(kp[i]),
            biasprm=fmt_vector(0.0, -kp[i], 0.0),
            actrange=fmt_vector(robot.q_min[i], robot.q_max[i], digits=17),
            actearly="true",
            ctrlrange=qd,
        )
        sub_element(
            actuator,
            "velocity",
            name=f"{joint}_vel",
            joint=joint,
            kv=fmt_number(kv[i]),
            ctrlrange=qd,
        )


_UR_MATERIALS = (
    ("ur_link", {"rgba": "0.78 0.80 0.82 1", "specular": "0.5"}),
    ("ur_joint", {"rgba": "0.36 0.52 0.66 1", "specular": "0.5"}),
    ("ur_flange", {"rgba": "0.15 0.15 0.16 1"}),
)
_ARM_MATERIALS = (
    ("arm_link", {"rgba": "0.92 0.92 0.93 1", "specular": "0.5"}),
    ("arm_joint", {"rgba": "0.3 0.3 0.32 1", "specular": "0.5"}),
    ("arm_flange", {"rgba": "0.15 0.15 0.16 1"}),
)


def _ur_tree(robot: RobotParams, tcp, servo_bandwidth: float) -> ET.Element:
    dims = _Dims(robot)
    root = _model_root(robot, _UR_MATERIALS)
    worldbody = sub_element(root, "worldbody")
    base = sub_element(worldbody, "body", name="base", childclass=robot.name)
    _cylinder(base, "base", (0, 0, 0), (0, 0, dims.z_base), dims.r_base, "ur_joint")
    sub_element(base, "site", name="base")

    offsets = _dh_offsets(robot)
    coms = _com_in_body(robot)
    inertias = _link_inertias(robot, dims)
    a2, a3, d1, d4, d5, d6 = robot.a2, robot.a3, robot.d1, robot.d4, robot.d5, robot.d6
    rs, rw = dims.r_shoulder, dims.r_wrist
    ou, of = dims.o_upper, dims.o_fore
    # Geoms of each link in its body frame (see the module docstring).
    geoms = [
        [("j1", (0, 0, dims.z_base), (0, 0, d1), rs, "ur_joint"),
         ("j2", (0, rs, d1), (0, -(ou + dims.r_upper), d1), rs, "ur_joint")],
        [("tube", (0, 0, ou), (a2, 0, ou), dims.r_upper, "ur_link"),
         ("j3", (a2, 0, of - dims.r_fore), (a2, 0, ou + dims.r_upper), dims.r_elbow,
          "ur_joint")],
        [("tube", (0, 0, of), (a3, 0, of), dims.r_fore, "ur_link"),
         ("j4", (a3, 0, of - dims.r_fore), (a3, 0, d4), rw, "ur_joint")],
        [("j5", (0, rw, d4), (0, -d5, d4), rw, "ur_joint")],
        [("j6", (0, -rw, d5), (0, d6 - _FLANGE_THICKNESS, d5), rw, "ur_joint")],
        [("flange", (0, 0, d6 - _FLANGE_THICKNESS), (0, 0, d6), _FLANGE_RADIUS, "ur_flange")],
    ]  # fmt: skip

    parent, pos, alpha = base, np.zeros(3), 0.0
    for i in range(6):
        body = sub_element(
            parent,
            "body",
            name=LINK_NAMES[i],
            pos=fmt_vector(pos, digits=17),
            quat=None if alpha == 0.0 else fmt_vector(_rx_quat(alpha), digits=17),
            gravcomp="1",
        )
        sub_element(
            body,
            "inertial",
            pos=fmt_vector(coms[i]),
            mass=fmt_number(robot.masses[i]),
            diaginertia=fmt_vector(inertias[i]),
        )
        _joint(body, robot, i, JOINT_NAMES[i])
        for suffix, start, end, radius, material in geoms[i]:
            _cylinder(body, f"{LINK_NAMES[i]}_{suffix}", start, end, radius, material)
        parent, (pos, alpha) = body, offsets[i]
    sub_element(parent, "site", name="flange", pos=fmt_vector(0, 0, d6, digits=17))
    sub_element(parent, "site", name="tcp", **_tcp_attrib(tcp, d6))
    _servo(root, robot, servo_bandwidth)
    return root


def _arm_tree(arm: ArmParams, tcp, servo_bandwidth: float) -> ET.Element:
    layout = _ArmLayout(arm)
    tool = np.eye(4) if tcp is None else as_pose(tcp, name="tcp")
    root = _model_root(arm, _ARM_MATERIALS)
    worldbody = sub_element(root, "worldbody")
    base = sub_element(worldbody, "body", name="base", childclass=arm.name)
    for suffix, start, end, radius, material in layout.base_geoms:
        _cylinder(base, f"base_{suffix}", start, end, radius, material)
    sub_element(base, "site", name="base")

    parent = base
    for i, (name, joint) in enumerate(zip(link_names(arm), joint_names(arm))):
        body = sub_element(parent, "body", name=name, **pose_attrib(layout.body[i]), gravcomp="1")
        I = layout.inertia[i]
        sub_element(
            body,
            "inertial",
            pos=fmt_vector(layout.com[i], digits=17),
            mass=fmt_number(arm.masses[i], digits=17),
            fullinertia=fmt_vector(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]),
        )
        _joint(body, arm, i, joint)
        for suffix, start, end, radius, material in layout.geoms[i]:
            _cylinder(body, f"{name}_{suffix}", start, end, radius, material)
        parent = body
    sub_element(parent, "site", name="flange", **pose_attrib(layout.flange))
    sub_element(parent, "site", name="tcp", **pose_attrib(layout.flange @ tool))
    _servo(root, arm, servo_bandwidth)
    return root


def robot_tree(
    robot: RobotParams | ArmParams = UR10E,
    *,
    tcp=None,
    servo_bandwidth: float = SERVO_BANDWIDTH,
) -> ET.Element:
    """The robot's ``<mujoco>`` element: arm on a fixed base at the world origin.

    ``robot``: a UR (:class:`~models.RobotParams`) or a general arm
    (:class:`~models.ArmParams`); ``tcp``: pose (4, 4) of the ``tcp`` site in the flange
    frame (default: the flange); ``servo_bandwidth``: see :func:`servo_gains`. The scene
    builders (:mod:`sim.scene`) graft its ``default``, ``asset``, ``base`` body and
    ``actuator`` into a work cell.
    """
    _check_robot(robot)
    if isinstance(robot, ArmParams):
        return _arm_tree(robot, tcp, servo_bandwidth)
    return _ur_tree(robot, tcp, servo_bandwidth)


def robot_mjcf(
    robot: RobotParams | ArmParams = UR10E,
    *,
    tcp=None,
    servo_bandwidth: float = SERVO_BANDWIDTH,
) -> str:
    """MJCF text of ``robot`` alone (see :func:`robot_tree`), with a light to view it."""
    root = robot_tree(robot, tcp=tcp, servo_bandwidth=servo_bandwidth)
    worldbody = root.find("worldbody")
    worldbody.insert(0, ET.Element("light", pos="0 0 3", dir="0 0 -1", directional="true"))
    return _to_text(root)


def _to_text(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def asset_path(name: str) -> Path:
    """Path of the committed MJCF file ``models/mjcf/<name>.xml``."""
    return ASSET_DIR / f"{name}.xml"


def write_assets(robots=(UR10E, PANDA)) -> list[Path]:
    """Write ``models/mjcf/<robot>.xml`` for each robot; returns the paths."""
    paths = []
    for robot in robots:
        path = asset_path(robot.name)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(robot_mjcf(robot))
        paths.append(path)
    return paths


if __name__ == "__main__":
    for written in write_assets():
        print(written)
