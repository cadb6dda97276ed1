"""A user's own MJCF as a :class:`sim.Plant`, and the DH parameters of its arm.

:func:`plant_from_mjcf` (``Plant.from_mjcf``) wraps an existing MJCF (a file, or its
text) with its own actuators: one ``position``, ``velocity`` or ``motor`` actuator on each
arm joint (detected from the model: gain and bias parameters), driven by the plant's
``step(qd)`` as a user would (:mod:`sim.plant_drives`): position -> ``ctrl`` the
integrated command, velocity -> ``ctrl`` the command, motor -> a joint PD with velocity
feed-forward and bias-force (gravity) compensation computed by the plant.

:func:`identify_dh` finds the lengths of a UR-structure arm (``d1 a2 a3 d4 d5 d6``) from
the model's forward kinematics: least squares over random configurations of the pose of
a site, with the unknown base frame (rotation, and its offset across the joint-1 axis:
along the axis it is ``d1``) and the unknown site-to-flange frame (rotation, and its
offset across the joint-6 axis: along it, ``d6``) fitted with them. It assumes that the
model's joint angles are the DH angles (same zero, same sense), which is the case for the
UR e-Series MJCFs (mujoco_menagerie's and ours); a model where they are not leaves a large
fit residual (``fit_mm``, ``fit_deg``), which is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
from scipy.optimize import least_squares

from spherify.models.robots import PANDA, UR10E, RobotParams

from .plant_kinds import as_plant_kind

__all__ = ["DHIdentification", "identify_dh", "plant_from_mjcf", "actuator_kind"]

_UR_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
_LENGTHS = ("d1", "a2", "a3", "d4", "d5", "d6")
_MAX_BANDWIDTH_STEP = 0.125  # as sim.plant: largest bandwidth * timestep of a servo


def _rotvec_matrix(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    th = float(np.linalg.norm(v))
    if th < 1e-12:
        return np.eye(3)
    k = v / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K


def _matrix_rotvec(R) -> np.ndarray:
    c = max(-1.0, min(1.0, 0.5 * (np.trace(R) - 1.0)))
    th = math.acos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-9:
        return 0.5 * w
    if math.pi - th < 1e-6:  # near a half turn: the axis from (R + I) / 2 = k k^T
        B = (R + np.eye(3)) / 2.0
        i = int(np.argmax(np.diag(B)))
        k = B[:, i] / math.sqrt(B[i, i])
        return th * k / np.linalg.norm(k)
    return th / (2 * math.sin(th)) * w


def _ur_fk(lengths, Q: np.ndarray) -> np.ndarray:
    """Flange poses (m, 4, 4) of a UR-structure arm (standard DH) at configurations Q (m, 6)."""
    d1, a2, a3, d4, d5, d6 = lengths
    d = (d1, 0.0, 0.0, d4, d5, d6)
    a = (0.0, a2, a3, 0.0, 0.0, 0.0)
    m = Q.shape[0]
    T = np.repeat(np.eye(4)[None], m, axis=0)
    for i in range(6):
        ct, st = np.cos(Q[:, i]), np.sin(Q[:, i])
        ca, sa = math.cos(_UR_ALPHA[i]), math.sin(_UR_ALPHA[i])
        A = np.zeros((m, 4, 4))
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a[i] * ct
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a[i] * st
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d[i]
        A[:, 3, 3] = 1.0
        T = T @ A
    return T


def _pose(R, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


@dataclass(frozen=True)
class DHIdentification:
    """What :func:`identify_dh` found.

    ``lengths``: ``{"d1", "a2", "a3", "d4", "d5", "d6"}`` (m; the paper's notation, a2 and
    a3 negative as UR's); ``robot``: a :class:`~models.RobotParams` with these lengths and
    the reference's limits and dynamics; ``base``: pose (4, 4) of DH frame 0 in the world
    frame of the model; ``flange_in_site``: pose (4, 4) of the DH flange (tool0) in the
    site's frame; ``fit_mm``, ``fit_deg``: the largest position (mm) and orientation (deg)
    error of the fitted model against the MJCF over the samples (rounding-level for a
    UR-structure MJCF); ``reference``: the robot compared with; ``vs_reference_mm``,
    ``vs_reference_deg``: the largest TCP (site) error of the reference's DH table against
    the MJCF, in the identified base and site frames, over the samples.
    """

    lengths: dict
    robot: RobotParams
    base: np.ndarray
    flange_in_site: np.ndarray
    fit_mm: float
    fit_deg: float
    reference: str
    vs_reference_mm: float
    vs_reference_deg: float
    samples: int

    def summary(self) -> str:
        """One line: the lengths (mm) and the residuals."""
        lengths = " ".join(f"{k}={1000 * v:.3f}" for k, v in self.lengths.items())
        return (
            f"{lengths} mm; fit {self.fit_mm:.2g} mm / {self.fit_deg:.2g} deg; vs"
            f" {self.reference}: {self.vs_reference_mm:.2f} mm / {self.vs_reference_deg:.3f} deg"
        )


def _joint_ids(model, names) -> list[int]:
    ids = []
    for name in names:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise ValueError(f"no joint {name!r} in the model")
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ValueError(f"joint {name!r} is not a hinge")
        ids.append(j)
    return ids


def _site_id(model, site: str) -> int:
    s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if s < 0:
        names = [model.site(i).name for i in range(model.nsite)]
        raise ValueError(f"no site {site!r} in the model; its sites: {', '.join(names) or 'none'}")
    return s


def _site_poses(model, jids, site: int, Q: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    qadr = model.jnt_qposadr[jids]
    out = np.empty((len(Q), 4, 4))
    for k, q in enumerate(Q):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        out[k] = _pose(data.site_xmat[site].reshape(3, 3), data.site_xpos[site])
    return out


def _frames(x: np.ndarray, parent: np.ndarray):
    base = parent @ _pose(_rotvec_matrix(x[6:9]), [x[9], x[10], 0.0])
    flange_in_site = _pose(_rotvec_matrix(x[11:14]), [x[14], x[15], 0.0])
    return base, flange_in_site


def _errors(pred: np.ndarray, meas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dp = pred[:, :3, 3] - meas[:, :3, 3]
    dR = np.einsum("kij,kil->kjl", meas[:, :3, :3], pred[:, :3, :3])
    dr = np.array([_matrix_rotvec(R) for R in dR])
    return dp, dr


def _predict(lengths, base, flange_in_site, Q) -> np.ndarray:
    return base @ _ur_fk(lengths, Q) @ np.linalg.inv(flange_in_site)


def identify_dh(
    model,
    joint_names,
    site: str,
    reference: RobotParams = UR10E,
    *,
    samples: int = 40,
    seed: int = 0,
) -> DHIdentification:
    """The UR-structure DH lengths of the arm of ``model`` (an ``MjModel``) whose joints
    are ``joint_names`` (six hinges, base to tool) with the site ``site`` on its last link;
    least squares on the site's pose at ``samples`` random configurations (module
    docstring). ``reference``: a UR-structure robot (the initial guess, the limits and
    dynamics of ``result.robot``, and the robot the residual ``vs_reference_*`` is of)."""
    if not isinstance(model, mujoco.MjModel):
        raise ValueError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
    names = list(joint_names)
    if len(names) != 6:
        raise ValueError(f"identify_dh fits a 6-joint UR-structure arm, got {len(names)} joints")
    if reference.family.name != "ur":
        raise ValueError(f"reference must be a UR-structure robot, got {reference.name}")
    jids, sid = _joint_ids(model, names), _site_id(model, site)
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-math.pi, math.pi, (samples, 6))
    Q[0] = 0.0
    meas = _site_poses(model, jids, sid, Q)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    parent_body = model.body_parentid[model.jnt_bodyid[jids[0]]]
    parent = _pose(data.xmat[parent_body].reshape(3, 3), data.xpos[parent_body])
    ref = np.array(
        [reference.d1, reference.a2, reference.a3, reference.d4, reference.d5, reference.d6]
    )

    def residual(x):
        base, fis = _frames(x, parent)
        dp, dr = _errors(_predict(x[:6], base, fis, Q), meas)
        return np.concatenate([dp.ravel(), dr.ravel()])

    best = None
    for yaw in (0.0, math.pi / 2, math.pi, -math.pi / 2):
        x0 = np.zeros(16)
        x0[:6] = ref
        x0[8] = yaw
        base0, _ = _frames(x0, parent)
        T0 = base0 @ _ur_fk(ref, Q[:1])[0]
        x0[11:14] = _matrix_rotvec((np.linalg.inv(meas[0]) @ T0)[:3, :3])
        sol = least_squares(residual, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
        if best is None or sol.cost < best.cost:
            best = sol
    x = best.x
    lengths = dict(zip(_LENGTHS, (float(v) for v in x[:6])))
    base, fis = _frames(x, parent)
    dp, dr = _errors(_predict(x[:6], base, fis, Q), meas)
    rp, rr = _errors(_predict(ref, base, fis, Q), meas)
    robot = replace(
        reference,
        name=f"{reference.name}-identified",
        d=(lengths["d1"], 0.0, 0.0, lengths["d4"], lengths["d5"], lengths["d6"]),
        a=(0.0, lengths["a2"], lengths["a3"], 0.0, 0.0, 0.0),
    )
    return DHIdentification(
        lengths=lengths,
        robot=robot,
        base=base,
        flange_in_site=fis,
        fit_mm=1000 * float(np.linalg.norm(dp, axis=1).max()),
        fit_deg=math.degrees(float(np.linalg.norm(dr, axis=1).max())),
        reference=reference.name,
        vs_reference_mm=1000 * float(np.linalg.norm(rp, axis=1).max()),
        vs_reference_deg=math.degrees(float(np.linalg.norm(rr, axis=1).max())),
        samples=samples,
    )


def actuator_kind(model, actuator: int) -> str:
    """``"position"``, ``"velocity"`` or ``"motor"``: what MuJoCo actuator ``actuator`` of
    ``model`` is, from its dynamics, gain and bias types and parameters; a ValueError for
    any other (e.g. ``intvelocity``, a muscle)."""
    name = model.actuator(actuator).name or f"#{actuator}"
    dyn, gain, bias = (
        model.actuator_dyntype[actuator],
        model.actuator_gaintype[actuator],
        model.actuator_biastype[actuator],
    )
    g, b = model.actuator_gainprm[actuator], model.actuator_biasprm[actuator]
    if dyn == mujoco.mjtDyn.mjDYN_NONE and gain == mujoco.mjtGain.mjGAIN_FIXED:
        if bias == mujoco.mjtBias.mjBIAS_NONE:
            return "motor"
        if bias == mujoco.mjtBias.mjBIAS_AFFINE and b[0] == 0.0:
            if b[1] < 0.0 and abs(b[1] + g[0]) <= 1e-9 * g[0]:
                return "position"
            if b[1] == 0.0 and b[2] < 0.0 and abs(b[2] + g[0]) <= 1e-9 * g[0]:
                return "velocity"
    raise ValueError(
        f"actuator {name!r} is neither a position, a velocity nor a motor actuator"
        " (dyntype none, gaintype fixed, biastype affine or none)"
    )


def _actuators_of(model, jids) -> list[int]:
    acts = []
    for j in jids:
        found = [
            a
            for a in range(model.nu)
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[a, 0] == j
        ]
        if len(found) != 1:
            raise ValueError(
                f"joint {model.joint(j).name!r} has {len(found)} actuators; from_mjcf needs"
                " exactly one on each arm joint"
            )
        acts.append(found[0])
    return acts


def _load_spec(source):
    if isinstance(source, Path) or (
        isinstance(source, str) and not source.lstrip().startswith("<")
    ):
        path = Path(source)
        if not path.is_file():
            raise ValueError(f"no MJCF file {str(path)!r}")
        return mujoco.MjSpec.from_file(str(path))
    if isinstance(source, str):
        return mujoco.MjSpec.from_string(source)
    raise ValueError(f"source must be an MJCF path or its XML text, got {type(source).__name__}")


def _actuated_hinges(model) -> list[str]:
    out = []
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
            j = model.actuator_trnid[a, 0]
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and model.joint(j).name not in out:
                out.append(model.joint(j).name)
    return out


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
    from . import plant_drives as drives
    from .plant import _pose as pose_of
    from .plant import _substeps
    from .scene import empty_cell

    kind = as_plant_kind(kind)
    spec = _load_spec(source)
    model0 = spec.compile()
    names = list(joint_names) if joint_names is not None else _actuated_hinges(model0)
    if robot is None:
        defaults = {6: UR10E, 7: PANDA}
        if len(names) not in defaults:
            raise ValueError(f"found {len(names)} actuated hinges; give robot= and joint_names=")
        robot = defaults[len(names)]
    if not isinstance(robot, RobotParams):
        raise ValueError(f"robot must be a RobotParams, got {type(robot).__name__}")
    if len(names) != robot.dof:
        raise ValueError(f"{robot.name} has {robot.dof} joints, joint_names {len(names)}")
    jids = _joint_ids(model0, names)
    acts = _actuators_of(model0, jids)
    kinds = {actuator_kind(model0, a) for a in acts}
    if len(kinds) != 1:
        raise ValueError(f"the arm's actuators are of several kinds ({', '.join(sorted(kinds))})")
    servo = kinds.pop()
    if kind.servo == "position" and servo != "position":
        raise ValueError(f"kind {kind.spec!r} asks for position actuators; the model's are {servo}")
    site = "tcp" if site is None else site
    sid = _site_id(model0, site)
    ident = None
    if robot.family.name == "ur":
        ident = identify_dh(model0, names, site, robot)
        data0 = mujoco.MjData(model0)
        mujoco.mj_kinematics(model0, data0)
        body = model0.site_bodyid[sid]
        B = pose_of(data0.xmat[body].reshape(3, 3), data0.xpos[body])
        S = pose_of(data0.site_xmat[sid].reshape(3, 3), data0.site_xpos[sid])
        flange_in_body = np.linalg.inv(B) @ S @ ident.flange_in_site
        base = ident.base
    else:
        body = model0.site_bodyid[sid]
        flange_in_body = pose_of(
            _quat_matrix(model0.site_quat[sid]), np.array(model0.site_pos[sid])
        )
        data0 = mujoco.MjData(model0)
        mujoco.mj_kinematics(model0, data0)
        parent = model0.body_parentid[model0.jnt_bodyid[jids[0]]]
        base = pose_of(data0.xmat[parent].reshape(3, 3), data0.xpos[parent])
    body_spec = spec.body(model0.body(body).name)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(flange_in_body[:3, :3]).reshape(-1))
    for name in ("spherify_flange", "spherify_tcp"):
        body_spec.add_site(name=name, pos=flange_in_body[:3, 3], quat=quat)
    model = spec.compile()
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
    plant._index_arm(jids)
    plant._index_sites("spherify_tcp", "spherify_flange", base)
    plant._index_cell()
    if servo == "position":
        plant._drive = drives.PositionDrive(plant, acts)
    elif servo == "velocity":
        plant._drive = drives.VelocityDrive(plant, acts)
    else:
        from .plant import home_configuration

        w = min(250.0, _MAX_BANDWIDTH_STEP / ts) if motor_bandwidth is None else motor_bandwidth
        if not (math.isfinite(w) and w > 0):
            raise ValueError(f"motor_bandwidth must be positive (rad/s), got {w!r}")
        d = plant.data
        d.qpos[model.jnt_qposadr[jids]] = home_configuration(robot)
        mujoco.mj_forward(model, d)
        M = np.zeros((model.nv, model.nv))
        try:  # MuJoCo >= 3.3: (m, d, dst); before: (m, dst, d.qM)
            mujoco.mj_fullM(model, d, M)
        except TypeError:
            mujoco.mj_fullM(model, M, d.qM)
        inertia = np.diag(M)[plant._dofs]
        plant._drive = drives.MotorDrive(plant, acts, w * w * inertia, 2.0 * w * inertia)
        plant.motor_gains = (w * w * inertia, 2.0 * w * inertia)
    plant._setup_kind()
    rest = kind.spec if not kind.ideal else ""
    rest = rest.replace("position,", "").replace("velocity,", "")
    plant.description = f"mjcf-{servo}" + (f",{rest}" if rest else "")
    from .plant import home_configuration

    plant.home = home_configuration(robot)
    plant.reset(plant.home)
    return plant


def _quat_matrix(quat) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)
