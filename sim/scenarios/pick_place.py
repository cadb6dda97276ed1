"""Headless pick-and-place: a seeded cell, Cartesian ruckig moves, any controller, metrics.

A run (:func:`run_pick_place`) builds a cell (:func:`generate_tasks`) whose boxes and
targets are placed at random (seeded) on the table, then for each box: approach above it,
descend to contact, grasp (vacuum), lift, transfer, place, release, retreat. Every motion is
a jerk-limited Cartesian move (:mod:`sim.scenarios.cartesian_motion`) from the previous
waypoint, tracked by the controller at the plant's rate (500 Hz). The tasks are chosen to
include the transfers that Jacobian controllers fail on:

* ``opposite``: box and target on opposite sides of the base, the straight transfer line
  passing 0.05-0.3 m (UR10e; scaled by reach) from the base axis (the structural shoulder
  singularity), but no closer than the carried box clears the robot's own shoulder and
  upper arm (on the UR3e, with this gripper and these boxes, 0.145-0.215 m: it cannot carry
  them over its shoulder);
* ``reach``: target at 90-96 % of the horizontal reach at table height (elbow stretched);
* ``scan``: on the way, the part is shown to a side scanner with the tool nearly
  horizontal, 6-10 deg from the wrist-singular orientation (joint-6 axis along the joint-4
  axis), where Jacobian controllers turn q4 and q6 fast (on an arm too small to hold the
  tool down at that point, the UR3e, with the elbow folded a little further);
* ``plain``: anywhere else on the table.

Every task is feasible for the robot at hand (:func:`_feasible`): footprints clear of the
pedestal, and the carried box clear of the robot's own links (1.5 cm, in the plant's MuJoCo
geometry) all along the straight moves that carry it. The table, pedestal, gripper and boxes
have fixed sizes; positions scale with the reach, and so do the Cartesian speeds,
accelerations and jerks for an arm smaller than the UR10e (:func:`_motion_limits`), so that
its joints move as the UR10e's do. On the UR10e these rules change nothing.

Success of a box: after release and 0.4 s of settling, its centre within 1 cm (horizontal)
of the target's, its yaw within 5 deg (modulo its footprint's symmetry), resting on the table.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
from scipy.optimize import brentq
from spherify.models.arm import ArmParams
from spherify.models.mjcf import link_names
from spherify.models.robots import UR10E, RobotParams

from ..controllers import make_controller, resolve_names
from ..metrics import RunRecorder
from ..plant import Plant
from ..scene import TOOL_BODY, Box, Cell, Target, VacuumGripper
from .cartesian_motion import CartesianLimits, CartesianMove
from .joint_motion import JointMove
from .reference import axis_angle_matrix, tool_down
from .task_kinematics import task_kinematics

__all__ = ["PickTask", "generate_tasks", "run_pick_place", "KINDS"]

KINDS = ("opposite", "reach", "scan", "plain")
_SIZES = ((0.05, 0.05, 0.05), (0.08, 0.08, 0.06), (0.12, 0.08, 0.1), (0.07, 0.05, 0.08))
_MASSES = (0.2, 0.6, 1.5, 0.4)
_COLORS = ((0.9, 0.3, 0.2, 1), (0.95, 0.7, 0.2, 1), (0.3, 0.5, 0.9, 1), (0.4, 0.8, 0.4, 1))
_LIFT = 0.2  # m above the table top for transfers
_APPROACH = 0.12  # m above the grasp / place pose
_SETTLE_S = 0.4
_TRACK_TOL = 0.003  # m: a move ends once the reference is done and the TCP is this close
_TRACK_ROT = math.radians(1.0)  # ... and turned this close
_MOVE_TIMEOUT_S = 2.0  # s after the reference ends
_SUCCESS_M, _SUCCESS_DEG = 0.01, 5.0
#: Limits of the last centimetres down to a box or to the table (and of moves at the edge of
#: the reach, where the joint accelerations a Cartesian motion needs grow without bound).
_SLOW = CartesianLimits(v=0.25, a=0.8, j=8.0, w=0.8, alpha=2.0, jerk_rot=15.0)
_TOOL = VacuumGripper().tcp_pose()  # flange -> TCP of the cell's default gripper
#: Least distance (m) between a carried box and the robot's own links, and between a box's
#: or target's footprint and the pedestal, that the generator accepts.
_CLEARANCE = 0.015
#: A straight transfer that passes within ``_S_NEAR`` (m, |S|) of the shoulder singularity,
#: or through the cylinder |p5_xy| < d4 it bounds (out of reach), is not followed exactly by a
#: controller that keeps out of the shoulder band (|S| < 0.02 m): it goes round at about
#: ``_S_DETOUR`` (m), the TCP up to ``_DETOUR_DIP`` (m) below the reference (measured with
#: spherify-tcp on ``opposite`` transfers: under 1 mm on the UR5e, UR10e and UR16e, up to
#: 29 mm on the UR3e).
_S_NEAR, _S_DETOUR, _DETOUR_DIP = 0.06, 0.03, 0.03
_SCAN_ELBOW_DEG = 15.0  # least elbow angle from stretched with the tool down at the scanner
_GRID = 0.005  # m: step of the clearance look-up (radius and height, rounded inwards/down)

_kinematics = functools.lru_cache(maxsize=16)(task_kinematics)


@dataclass
class PickTask:
    """One box to move: where it starts, where it goes, and why this transfer is hard."""

    box: Box
    target: Target
    kind: str
    scan_pose: np.ndarray | None = None


@dataclass
class PickPlaceResult:
    """One run: per-box outcomes, the metrics, and (``trace=True``) the time series."""

    seed: int
    controller: str
    objects: list[dict]
    metrics: dict
    cycle_time_s: float
    trace: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return all(o["success"] for o in self.objects)

    def as_dict(self) -> dict:
        return {
            "seed": self.seed,
            "controller": self.controller,
            "success": self.success,
            "objects": self.objects,
            "cycle_time_s": self.cycle_time_s,
            **self.metrics,
        }


def _top_of_table(cell: Cell) -> float:
    """z (m, base frame) of the table top."""
    return -cell.pedestal_height


def _horizontal_reach(robot, z: float, elbow_deg: float = 6.0) -> float:
    """Largest radius (m) at which a tool-down flange pose at height ``z`` has an IK
    solution with the elbow at least ``elbow_deg`` from stretched: the edge of the reach
    a controller that keeps out of the elbow band can use."""
    kin = _kinematics(robot)
    lo, hi = 0.2, robot.reach
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if kin.reachable(tool_down([mid, 0.0, z]), elbow_deg) else (lo, mid)
    return lo


def generate_tasks(
    seed: int,
    robot: RobotParams | ArmParams = UR10E,
    n_objects: int = 3,
    tool_length: float = 0.095,
) -> tuple[Cell, list[PickTask]]:
    """A cell with ``n_objects`` boxes and targets for ``seed``; the first three tasks are
    one ``opposite``, one ``reach`` and one ``scan`` (in random order), then ``plain``."""
    if not (1 <= n_objects <= len(_SIZES)):
        raise ValueError(f"n_objects must be in 1..{len(_SIZES)}, got {n_objects}")
    rng = np.random.default_rng(seed)
    cell = Cell()
    z_table = _top_of_table(cell)
    half = cell.table_half_for(robot) - 0.08
    reach = _horizontal_reach(robot, z_table + 0.05 + tool_length)
    kinds = list(rng.permutation(["opposite", "reach", "scan"]))[:n_objects]
    kinds += ["plain"] * (n_objects - len(kinds))
    tasks, used = [], []
    top = _kinematics(robot).max_azimuth  # pi for a UR; the Panda's q1 is limited

    def free(xy, clearance=0.16) -> bool:
        return all(np.hypot(xy[0] - u[0], xy[1] - u[1]) > clearance for u in used) and (
            abs(xy[0]) < half and abs(xy[1]) < half
        )

    def polar(r, a):
        return (r * math.cos(a), r * math.sin(a))

    for i, kind in enumerate(kinds):
        size = _SIZES[i]
        # A box that does not clear the robot's shoulder when carried over it (a small arm
        # with this gripper and box) passes no closer to the base axis than it clears.
        z_lift = _transfer_height(robot, size[2], z_table)
        d_clear = _clear_radius(robot, size, z_lift)
        for _ in range(200):
            a_box = rng.uniform(-top, top)
            r_box = rng.uniform(0.45, 0.7) * reach
            if kind == "opposite":
                r_tgt = rng.uniform(0.45, 0.7) * reach
                # closest approach of the transfer line to the base axis (m), scaled by reach
                d = rng.uniform(0.05, 0.3) * robot.reach / UR10E.reach
                d = max(d, d_clear)
                if d >= _widest_gap(r_box, r_tgt):
                    continue
                a_tgt = a_box + math.pi + rng.choice([-1.0, 1.0]) * _gap(r_box, r_tgt, d)
            elif kind == "reach":
                r_tgt, a_tgt = rng.uniform(0.90, 0.96) * reach, rng.uniform(-top, top)
            else:
                r_tgt, a_tgt = rng.uniform(0.4, 0.75) * reach, rng.uniform(-top, top)
            box_xy, tgt_xy = polar(r_box, a_box), polar(r_tgt, a_tgt)
            if top < math.pi and not _faces_within(box_xy, tgt_xy, top):
                continue
            if (
                free(box_xy)
                and free(tgt_xy)
                and np.hypot(*np.subtract(box_xy, tgt_xy)) > 0.2
                and _feasible(robot, cell, size, box_xy, tgt_xy, kind)
            ):
                break
        else:
            raise ValueError(f"seed {seed}: no free place for object {i} on the table")
        used += [box_xy, tgt_xy]
        box = Box(f"box_{i}", size, _MASSES[i], box_xy, rng.uniform(-math.pi, math.pi), _COLORS[i])
        target = Target(
            f"target_{i}", tgt_xy, rng.uniform(-math.pi, math.pi), (size[0] + 0.03, size[1] + 0.03)
        )
        scan = _scan_pose(robot, rng, box_xy, tgt_xy) if kind == "scan" else None
        tasks.append(PickTask(box, target, kind, scan))
    return cell.with_objects(boxes=[t.box for t in tasks], targets=[t.target for t in tasks]), tasks


def _faces_within(a_xy, b_xy, top: float) -> bool:
    """Whether the straight line from ``a_xy`` to ``b_xy`` (m) keeps its azimuth within
    ``[-top, top]`` (rad) all along, so that an arm whose q1 cannot turn round follows it."""
    for u in np.linspace(0.0, 1.0, 41):
        x, y = (1 - u) * np.asarray(a_xy) + u * np.asarray(b_xy)
        if abs(math.atan2(y, x)) > top:
            return False
    return True


def _widest_gap(r1: float, r2: float) -> float:
    """Largest distance (m) from the base axis of a segment between points at radii ``r1``,
    ``r2`` (m) that lie on opposite sides of it (at right angles: :func:`_gap` = pi / 2)."""
    return r1 * r2 / math.hypot(r1, r2)


def _gap(r1: float, r2: float, d: float) -> float:
    """Angle (rad) off the diametral line that puts the segment between points at radii
    ``r1``, ``r2`` (m) at distance ``d`` (m) from the base axis."""

    def dist(g: float) -> float:
        return r1 * r2 * math.sin(g) / math.sqrt(r1 * r1 + r2 * r2 + 2 * r1 * r2 * math.cos(g))

    return brentq(lambda g: dist(g) - d, 0.0, math.pi / 2)


def _scan_pose(robot, rng, box_xy, tgt_xy) -> np.ndarray:
    """The TCP pose of a configuration facing between box and target with q5 6-10 deg from
    zero: the tool's axis 6-10 deg off the joint-4 axis, next to the wrist singularity (on
    the Panda: q6 6-10 deg from pi, axis 7 near axis 5)."""
    return _scan_tcp(robot, box_xy, tgt_xy, math.radians(rng.uniform(6.0, 10.0)))


def _scan_tcp(robot, box_xy, tgt_xy, tilt: float) -> np.ndarray:
    """The scan pose of :func:`_scan_pose` ``tilt`` (rad) from the wrist-singular set.

    The part is turned to the scanner and back at the scan pose's position, so the tool
    down there must be within reach too (with the elbow ``_SCAN_ELBOW_DEG`` from
    stretched): on an arm too small for that with this gripper (the UR3e; the Panda) the
    elbow is folded further, in steps of 0.05 rad, the tool's orientation kept."""
    mid = 0.5 * (np.asarray(box_xy) + np.asarray(tgt_xy))
    kin = _kinematics(robot)
    for fold in np.arange(0.0, 1.0, 0.05):
        q = kin.scan_configuration(math.atan2(mid[1], mid[0]), tilt, fold)
        T = kin.fk(q) @ _TOOL
        if kin.reachable(tool_down(T[:3, 3]) @ np.linalg.inv(_TOOL), _SCAN_ELBOW_DEG):
            return T
    raise ValueError(f"{robot.name}: no scan pose with the tool down within reach")


def _scan_position(robot, box_xy, tgt_xy, tilt: float) -> np.ndarray:
    """TCP position (3,) (m) of the scan pose for q5 = ``-tilt`` (rad)."""
    return _scan_tcp(robot, box_xy, tgt_xy, tilt)[:3, 3]


def _grasp_pose(xy, yaw: float, z: float) -> np.ndarray:
    """Tool down at ``(x, y, z)``, turned by ``yaw`` about the vertical."""
    T = tool_down([xy[0], xy[1], z])
    T[:3, :3] = axis_angle_matrix([0.0, 0.0, yaw]) @ T[:3, :3]
    return T


def _reachable_height(
    robot, pose: np.ndarray, z_max: float, tcp: np.ndarray, elbow_deg: float = 8.0
) -> float:
    """Highest TCP height (m) in [pose z, z_max] above ``pose`` that the arm reaches with the
    elbow at least ``elbow_deg`` from stretched (transfers to the edge of reach run lower)."""
    kin = _kinematics(robot)

    def ok(z: float) -> bool:
        T = pose.copy()
        T[2, 3] = z
        return kin.reachable(T @ np.linalg.inv(tcp), elbow_deg)

    if ok(z_max):
        return z_max
    lo, hi = float(pose[2, 3]), z_max
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _transfer_height(robot, height: float, z_table: float) -> float:
    """TCP height (m) of the transfers of a box ``height`` (m) tall: ``_LIFT`` above the
    table, and above the robot's shoulder housing."""
    shoulder = _kinematics(robot).shoulder_height
    return max(z_table + _LIFT + height, shoulder + 0.3 * robot.reach / 1.6)


def _carried_path(robot, z_table: float, size, box_xy, tgt_xy, scan_xy=None) -> np.ndarray:
    """TCP positions (n, 3) (m) between which the TCP moves in straight lines while it
    holds a box of ``size`` from ``box_xy`` to ``tgt_xy`` (as :func:`run_pick_place` moves
    it; ``scan_xy``: the scanner's TCP position, x, y, z, on the way)."""
    z_grasp = z_table + size[2] + 0.001
    z_place = z_table + size[2] + 0.002
    z_lift = _transfer_height(robot, size[2], z_table)
    z_above = _reachable_height(robot, tool_down([tgt_xy[0], tgt_xy[1], z_place]), z_lift, _TOOL)
    points = [[box_xy[0], box_xy[1], z_grasp], [box_xy[0], box_xy[1], z_lift]]
    if scan_xy is not None:
        points.append(list(scan_xy))
    points += [[tgt_xy[0], tgt_xy[1], z_above], [tgt_xy[0], tgt_xy[1], z_place]]
    return np.array(points)


class _Probe:
    """Distance from a box carried by the gripper to the robot's own links, in the MuJoCo
    model of the cell (the same geometry as the run's plant).

    The box is a square prism that covers the box turned to any yaw (side: the box's
    diagonal), hanging from the TCP; the TCP is tool down at radius ``rho`` from the base
    axis, the arm on the home branch (elbow up, wrist down) facing it."""

    def __init__(self, robot):
        sides = [(math.hypot(s[0], s[1]),) * 2 + (s[2],) for s in _SIZES]
        probes = [Box(f"probe_{i}", side) for i, side in enumerate(sides)]
        self.robot = robot
        self.plant = Plant.from_robot(robot, Cell(boxes=probes))
        m = self.plant.model
        body = mujoco.mjtObj.mjOBJ_BODY
        self._geom = [m.body_geomadr[mujoco.mj_name2id(m, body, b.name)] for b in probes]
        links = {mujoco.mj_name2id(m, body, n) for n in ("base", *link_names(robot))}
        links.discard(mujoco.mj_name2id(m, body, TOOL_BODY))
        self._links = [g for g in range(m.ngeom) if m.geom_bodyid[g] in links]
        self._base_z = self.plant.cell.base_height()

    def distance(self, size, rho: float, z: float) -> float:
        """Least distance (m, at most 0.1) from the carried box to a link; -inf if the pose
        is out of reach."""
        i = _SIZES.index(tuple(size))
        T = tool_down([rho, 0.0, z])
        kin = _kinematics(self.robot)
        q = kin.nearest(T @ np.linalg.inv(_TOOL), kin.facing(0.0))
        if q is None:
            return -math.inf
        m, d = self.plant.model, self.plant.data
        d.qpos[: q.size] = q
        adr = m.jnt_qposadr[m.body_jntadr[m.geom_bodyid[self._geom[i]]]]
        d.qpos[adr : adr + 3] = (rho, 0.0, self._base_z + z - 0.001 - size[2] / 2)
        d.qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(m, d)
        g = self._geom[i]
        return min(mujoco.mj_geomDistance(m, d, g, link, 0.1, None) for link in self._links)


@functools.lru_cache(maxsize=16)
def _probe(robot) -> _Probe:
    return _Probe(robot)


@functools.lru_cache(maxsize=65536)
def _box_clearance(robot, size, i_rho: int, i_z: int) -> float:
    return _probe(robot).distance(size, i_rho * _GRID, i_z * _GRID)


def _clearance(robot, size, rho: float, z: float) -> float:
    """Least distance (m) from a box of ``size`` carried with the reference TCP at radius
    ``rho`` (m) from the base axis and height ``z`` (m) to the robot's links (looked up on
    a grid, rounded towards the base axis and down). Near the shoulder singularity
    (``|S| < _S_NEAR``) the TCP is where a controller that keeps out of the band goes
    instead: round the cylinder ``|S| = 0`` at ``|S| = _S_DETOUR``, ``_DETOUR_DIP`` lower."""
    d4 = _kinematics(robot).shoulder_radius
    if rho < math.hypot(d4, _S_NEAR):
        z -= _DETOUR_DIP
    i_rho = max(math.floor(rho / _GRID), math.ceil(math.hypot(d4, _S_DETOUR) / _GRID))
    return _box_clearance(robot, tuple(size), i_rho, math.floor(z / _GRID))


@functools.lru_cache(maxsize=256)
def _clear_radius(robot, size, z: float) -> float:
    """Least distance (m) from the base axis at which a box of ``size`` carried at TCP
    height ``z`` (m) clears the robot's links by ``_CLEARANCE``; 0 if it clears them right
    next to the shoulder singularity."""
    rho = math.hypot(_kinematics(robot).shoulder_radius, _S_DETOUR)
    if _clearance(robot, size, rho, z) >= _CLEARANCE:
        return 0.0
    rho = _GRID * math.ceil(rho / _GRID)
    while rho < robot.reach:
        rho += _GRID
        if _clearance(robot, size, rho, z) >= _CLEARANCE:
            return rho
    return math.inf


def _feasible(robot, cell: Cell, size, box_xy, tgt_xy, kind: str) -> bool:
    """Whether a box of ``size`` can be moved from ``box_xy`` to ``tgt_xy`` at all: both
    footprints clear of the pedestal, and the box clear of the robot's own links all along
    the straight moves that carry it (sampled every 1 cm)."""
    half_diagonal = 0.5 * math.hypot(size[0], size[1])
    for xy in (box_xy, tgt_xy):
        if math.hypot(*xy) - half_diagonal < cell.pedestal_radius + _CLEARANCE:
            return False
    scan = None
    if kind == "scan":  # the scanner's position (the tilt of 6-10 deg taken as 8 deg)
        scan = _scan_position(robot, box_xy, tgt_xy, math.radians(8.0))
    path = _carried_path(robot, _top_of_table(cell), size, box_xy, tgt_xy, scan)
    for a, b in zip(path[:-1], path[1:]):
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / 0.01)) + 1)
        for p in np.linspace(a, b, n):
            if _clearance(robot, size, math.hypot(p[0], p[1]), p[2]) < _CLEARANCE:
                return False
    return True


def _motion_limits(robot) -> tuple[CartesianLimits, CartesianLimits]:
    """The cell's Cartesian limits (normal, slow) for ``robot``: the UR10e's, with the linear
    ones scaled down by reach for a smaller arm. The cell's distances scale by reach, and
    so must the speeds, accelerations and jerks of the TCP for the joints to move as they
    do on the UR10e (a smaller arm turns its joints faster for the same TCP speed)."""
    k = min(1.0, robot.reach / UR10E.reach)
    return tuple(
        replace(lim, v=k * lim.v, a=k * lim.a, j=k * lim.j) for lim in (CartesianLimits(), _SLOW)
    )


def _wrap_half(angle: float) -> float:
    """``angle`` (rad) wrapped to [-pi/2, pi/2)."""
    return (angle + math.pi / 2) % math.pi - math.pi / 2


def _natural_yaw(robot, xy) -> float:
    """Tool yaw (rad) of a tool-down pose above ``xy`` in the home posture facing the point
    (UR: q6 = 0), so the yaw turns with the azimuth."""
    return _kinematics(robot).natural_yaw(math.atan2(xy[1], xy[0]))


def _turning_waypoints(kin, start: np.ndarray, goal: np.ndarray) -> list[np.ndarray]:
    """Intermediate poses of a transfer for an arm whose q1 cannot turn round (the Panda).

    A straight move turns the tool by the shortest rotation; when the arm's azimuth sweeps
    the other way round (more than pi), the last joint would unwind by a full turn against
    its limits. For such arms the transfer is split in thirds along the same line, the
    tool's yaw turning with the azimuth; a UR (q1 and q6 turn +-2 pi) gets none."""
    if kin.max_azimuth >= math.pi:
        return []
    a, b = start[:3, 3], goal[:3, 3]
    points = [a + u * (b - a) for u in np.linspace(0.0, 1.0, 41)]
    azimuths = np.unwrap([math.atan2(p[1], p[0]) for p in points])
    sweep = float(azimuths[-1] - azimuths[0])
    yaw = lambda T: math.atan2(T[1, 0], T[0, 0])  # noqa: E731
    turn = yaw(goal) - yaw(start)
    turn += 2.0 * math.pi * round((sweep - turn) / (2.0 * math.pi))  # the way the arm turns
    if abs(turn) <= 0.5 * math.pi:
        return []
    out = []
    for u in (1.0 / 3.0, 2.0 / 3.0):
        T = start.copy()
        T[:3, 3] = a + u * (b - a)
        T[:3, :3] = axis_angle_matrix([0.0, 0.0, u * turn]) @ start[:3, :3]
        out.append(T)
    return out


def _yaw_error_deg(yaw: float, goal: float, square: bool) -> float:
    period = math.pi / 2 if square else math.pi
    e = (yaw - goal) % period
    return math.degrees(min(e, period - e))


class _Runner:
    """Drives one controller on one plant through the moves, recording every step."""

    def __init__(
        self,
        plant: Plant,
        ctl,
        rec: RunRecorder,
        limits: CartesianLimits,
        trace: bool,
        on_step=None,
        slow_limits: CartesianLimits = _SLOW,
    ):
        self.plant, self.ctl, self.rec, self.limits = plant, ctl, rec, limits
        self.slow_limits = slow_limits
        self.on_step = on_step
        self.reference = plant.tcp_pose
        self.trace = {"t": [], "q": [], "qd": [], "err": []} if trace else None
        self._clock = time.perf_counter_ns

    def _step(self, target: np.ndarray, twist: np.ndarray) -> float:
        plant = self.plant
        q = plant.q
        err = float(np.linalg.norm(plant.tcp_pose[:3, 3] - target[:3, 3]))
        t0 = self._clock()
        qd = self.ctl.step(q, target, twist=twist)
        latency = self._clock() - t0
        self.rec.record(q, qd, plant.sigma_min(), latency, err)
        if self.trace is not None:
            self.trace["t"].append(plant.time)
            self.trace["q"].append(q)
            self.trace["qd"].append(np.array(qd))
            self.trace["err"].append(err)
        plant.step(qd)
        if self.on_step is not None:
            self.on_step(plant)
        return err

    def move_to(self, goal: np.ndarray, tol: float = _TRACK_TOL, slow: bool = False) -> bool:
        """Track a Cartesian move from the current reference to ``goal``; True if the TCP
        came within ``tol`` of it before the timeout. ``slow``: the gentle limits used to
        touch down on a box or the table."""
        limits = self.slow_limits if slow else self.limits
        return self._track(CartesianMove(self.reference, goal, limits), goal, tol)

    def move_joints_to(self, q_goal: np.ndarray, tol: float = 0.01) -> bool:
        """Track the TCP along a joint-space move from the measured q to ``q_goal``; a
        redundant arm's controller (``set_posture``) takes ``q_goal`` as its rest posture
        from here on, so its self-motion settles where the move ends."""
        move = JointMove(self.plant.robot, self.plant.q, q_goal, self.plant.tcp_offset)
        if hasattr(self.ctl, "set_posture"):
            self.ctl.set_posture(q_goal)
        return self._track(move, move.sample(move.duration)[0], tol)

    def _track(self, move, goal: np.ndarray, tol: float) -> bool:
        self.reference = goal
        dt = self.plant.dt
        steps = int(math.ceil((move.duration + _MOVE_TIMEOUT_S) / dt))
        for k in range(steps):
            target, twist = move.sample(k * dt)
            err = self._step(target, twist)
            if k * dt >= move.duration and err < tol and self._rotation_error() < _TRACK_ROT:
                return True
        return False

    def _rotation_error(self) -> float:
        """Angle (rad) between the TCP's orientation and the reference's."""
        R = self.plant.tcp_pose[:3, :3] @ self.reference[:3, :3].T
        return math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(R) - 1.0))))

    def hold(self, seconds: float) -> None:
        zero = np.zeros(6)
        for _ in range(int(round(seconds / self.plant.dt))):
            self._step(self.reference, zero)


def run_pick_place(
    seed: int,
    controller: str = "spherify",
    robot: RobotParams | ArmParams = UR10E,
    n_objects: int = 3,
    trace: bool = False,
    on_step=None,
) -> PickPlaceResult:
    """One seeded pick-and-place run of ``controller`` on the MuJoCo plant.

    ``trace``: keep the time series (t, q, qd, err) for plots; ``on_step(plant)``: called
    after every control period (e.g. to render frames).
    """
    (controller,) = resolve_names([controller])
    cell, tasks = generate_tasks(seed, robot, n_objects)
    plant = Plant.from_robot(robot, cell)
    kin = _kinematics(robot)
    q0 = kin.nearest(_grasp_pose((0.5 * robot.reach, 0.0), 0.0, 0.4), kin.facing(0.0))
    plant.reset(q0)
    tcp = plant.tcp_offset
    ctl = make_controller(controller, robot, plant.dt, tcp_offset=tcp)
    rec = RunRecorder(robot, plant.dt)
    rec.start(np.zeros(robot.dof))
    fast, slow = _motion_limits(robot)
    run = _Runner(plant, ctl, rec, fast, trace, on_step, slow)
    z_table = _top_of_table(cell)
    objects = []
    for task in tasks:
        box, tgt = task.box, task.target
        top = z_table + box.size[2]
        # The cup is round and the footprint symmetric under a half turn: grasp with the
        # tool's natural yaw at the box, place with the equivalent of the target yaw nearest
        # the natural yaw there, so that q6 does not wind up over the run.
        grasp_yaw = _natural_yaw(robot, box.xy)
        place_yaw = grasp_yaw + (tgt.yaw - box.yaw)
        natural = _natural_yaw(robot, tgt.xy)
        place_yaw = natural + _wrap_half(place_yaw - natural)
        grasp = _grasp_pose(box.xy, grasp_yaw, top + 0.001)  # within the cup's seal distance
        place_z = z_table + box.size[2] + 0.002
        place = _grasp_pose(tgt.xy, place_yaw, place_z)
        lifted = grasp.copy()
        # Transfers run above the robot's shoulder housing (the generator has checked that
        # the box clears the robot's links on the way).
        lifted[2, 3] = _transfer_height(robot, box.size[2], z_table)
        above_place = place.copy()
        above_place[2, 3] = _reachable_height(robot, place, lifted[2, 3], tcp)
        above_grasp = grasp.copy()
        above_grasp[2, 3] = top + _APPROACH
        # Approach in joint space from the home posture's branch, unwound: a moveJ keeps
        # the joints away from their +-2 pi limits over many transfers.
        q_ref = kin.facing(math.atan2(box.xy[1], box.xy[0]))
        q_above = kin.nearest(above_grasp @ np.linalg.inv(tcp), q_ref)
        reached = q_above is not None and run.move_joints_to(q_above)
        # Arrive within 0.8 mm: the reference is 1 mm above the box and the cup seals
        # within 2 mm, so a controller that lags there gets no grasp.
        reached &= run.move_to(grasp, tol=0.0008, slow=True)
        held = plant.grasp() == box.name
        run.hold(0.05)
        run.move_to(lifted, tol=0.01)
        if task.scan_pose is not None:
            # Show the part to the scanner and turn back at the same place (a pure turn
            # about the same axis), then transfer with the tool down.
            shown = task.scan_pose.copy()
            back = lifted.copy()
            back[:3, 3] = shown[:3, 3]
            run.move_to(back, tol=0.01)
            run.move_to(shown, tol=0.02)
            run.move_to(back, tol=0.01)
        for waypoint in _turning_waypoints(kin, run.reference, above_place):
            run.move_to(waypoint, tol=0.01)
        run.move_to(above_place, tol=0.01, slow=task.kind == "reach")
        placed = run.move_to(place, slow=True)
        plant.release()
        run.hold(_SETTLE_S)
        after = above_place.copy()
        after[2, 3] = place_z + _APPROACH
        run.move_to(after, tol=0.01)
        pose = plant.object_pose(box.name)
        dxy = float(np.hypot(*(pose[:2, 3] - np.asarray(tgt.xy))))
        yaw = math.atan2(pose[1, 0], pose[0, 0])
        square = abs(box.size[0] - box.size[1]) < 1e-9
        dyaw = _yaw_error_deg(yaw, tgt.yaw, square)
        resting = abs(pose[2, 3] - (z_table + box.size[2] / 2)) < 0.005 and pose[2, 2] > 0.99
        objects.append(
            {
                "box": box.name,
                "kind": task.kind,
                "grasped": bool(held and reached),
                "placed": bool(placed),
                "error_m": dxy,
                "yaw_error_deg": dyaw,
                "success": bool(dxy < _SUCCESS_M and dyaw < _SUCCESS_DEG and resting),
            }
        )
    trace_out = {}
    if run.trace is not None:
        trace_out = {k: np.array(v) for k, v in run.trace.items()}
    return PickPlaceResult(seed, controller, objects, rec.summary(), plant.time, trace_out)
