"""Headless pick-and-place: a seeded cell, Cartesian ruckig moves, any controller, metrics.

A run (:func:`run_pick_place`) builds a cell (:func:`generate_tasks`) whose boxes and
targets are placed at random (seeded) on the table, then for each box: approach above it,
descend to contact, grasp (vacuum), lift, transfer, place, release, retreat. Every motion is
a jerk-limited Cartesian move (:mod:`sim.scenarios.cartesian_motion`) from the previous
waypoint, tracked by the controller at the plant's rate (500 Hz). The tasks are chosen to
include the transfers that Jacobian controllers fail on:

* ``opposite``: box and target on opposite sides of the base, the straight transfer line
  passing 0.05-0.3 m (UR10e; scaled by reach) from the base axis (the structural shoulder
  singularity);
* ``reach``: target at 90-96 % of the horizontal reach at table height (elbow stretched);
* ``scan``: on the way, the part is shown to a side scanner with the tool nearly
  horizontal, 6-10 deg from the wrist-singular orientation (joint-6 axis along the joint-4
  axis), where Jacobian controllers turn q4 and q6 fast;
* ``plain``: anywhere else on the table.

Success of a box: after release and 0.4 s of settling, its centre within 1 cm (horizontal)
of the target's, its yaw within 5 deg (modulo its footprint's symmetry), resting on the table.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from models import DHModel, ik
from models.robots import UR10E, RobotParams

from ..controllers import make_controller, resolve_names
from ..metrics import RunRecorder
from ..plant import Plant
from ..scene import Box, Cell, Target, VacuumGripper
from .cartesian_motion import CartesianLimits, CartesianMove
from .joint_motion import JointMove
from .reference import axis_angle_matrix, tool_down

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
_Q_HOME = np.array([math.pi, -1.9, 1.9, -1.57, -1.57, 0.0])  # arm over +x, elbow up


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


def _horizontal_reach(robot: RobotParams, z: float, elbow_deg: float = 6.0) -> float:
    """Largest radius (m) at which a tool-down flange pose at height ``z`` has an IK
    solution with the elbow at least ``elbow_deg`` from stretched: the edge of the reach
    a controller that keeps out of the elbow band can use."""
    lo, hi = 0.2, robot.reach
    min_sin = math.sin(math.radians(elbow_deg))
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        sols = ik.solve(tool_down([mid, 0.0, z]), robot)
        if len(sols) and np.abs(np.sin(sols[:, 2])).max() >= min_sin:
            lo = mid
        else:
            hi = mid
    return lo


def generate_tasks(
    seed: int, robot: RobotParams = UR10E, n_objects: int = 3, tool_length: float = 0.095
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

    def free(xy, clearance=0.16) -> bool:
        return all(np.hypot(xy[0] - u[0], xy[1] - u[1]) > clearance for u in used) and (
            abs(xy[0]) < half and abs(xy[1]) < half
        )

    def polar(r, a):
        return (r * math.cos(a), r * math.sin(a))

    for i, kind in enumerate(kinds):
        for _ in range(200):
            a_box = rng.uniform(-math.pi, math.pi)
            r_box = rng.uniform(0.45, 0.7) * reach
            if kind == "opposite":
                r_tgt = rng.uniform(0.45, 0.7) * reach
                # closest approach of the transfer line to the base axis (m), scaled by reach
                d = rng.uniform(0.05, 0.3) * robot.reach / UR10E.reach
                a_tgt = a_box + math.pi + rng.choice([-1.0, 1.0]) * _gap(r_box, r_tgt, d)
            elif kind == "reach":
                r_tgt, a_tgt = rng.uniform(0.90, 0.96) * reach, rng.uniform(-math.pi, math.pi)
            else:
                r_tgt, a_tgt = rng.uniform(0.4, 0.75) * reach, rng.uniform(-math.pi, math.pi)
            box_xy, tgt_xy = polar(r_box, a_box), polar(r_tgt, a_tgt)
            if free(box_xy) and free(tgt_xy) and np.hypot(*np.subtract(box_xy, tgt_xy)) > 0.2:
                break
        else:
            raise ValueError(f"seed {seed}: no free place for object {i} on the table")
        used += [box_xy, tgt_xy]
        size = _SIZES[i]
        box = Box(f"box_{i}", size, _MASSES[i], box_xy, rng.uniform(-math.pi, math.pi), _COLORS[i])
        target = Target(
            f"target_{i}", tgt_xy, rng.uniform(-math.pi, math.pi), (size[0] + 0.03, size[1] + 0.03)
        )
        scan = _scan_pose(robot, rng, box_xy, tgt_xy) if kind == "scan" else None
        tasks.append(PickTask(box, target, kind, scan))
    return cell.with_objects(boxes=[t.box for t in tasks], targets=[t.target for t in tasks]), tasks


def _gap(r1: float, r2: float, d: float) -> float:
    """Angle (rad) off the diametral line that puts the segment between points at radii
    ``r1``, ``r2`` (m) at distance ``d`` (m) from the base axis."""

    def dist(g: float) -> float:
        return r1 * r2 * math.sin(g) / math.sqrt(r1 * r1 + r2 * r2 + 2 * r1 * r2 * math.cos(g))

    return brentq(lambda g: dist(g) - d, 0.0, math.pi / 2)


def _scan_pose(robot, rng, box_xy, tgt_xy) -> np.ndarray:
    """The TCP pose of a configuration facing between box and target with q5 6-10 deg from
    zero: the tool's axis 6-10 deg off the joint-4 axis, next to the wrist singularity."""
    mid = 0.5 * (np.asarray(box_xy) + np.asarray(tgt_xy))
    q = np.array([math.atan2(-mid[1], -mid[0]), -1.7, 1.7, -1.57, 0.0, 0.0])
    q[4] = -math.radians(rng.uniform(6.0, 10.0))
    return DHModel(robot).fk(q) @ _TOOL


def _grasp_pose(xy, yaw: float, z: float) -> np.ndarray:
    """Tool down at ``(x, y, z)``, turned by ``yaw`` about the vertical."""
    T = tool_down([xy[0], xy[1], z])
    T[:3, :3] = axis_angle_matrix([0.0, 0.0, yaw]) @ T[:3, :3]
    return T


def _reachable_height(
    robot: RobotParams, pose: np.ndarray, z_max: float, tcp: np.ndarray, elbow_deg: float = 8.0
) -> float:
    """Highest TCP height (m) in [pose z, z_max] above ``pose`` that the arm reaches with the
    elbow at least ``elbow_deg`` from stretched (transfers to the edge of reach run lower)."""
    min_sin = math.sin(math.radians(elbow_deg))

    def ok(z: float) -> bool:
        T = pose.copy()
        T[2, 3] = z
        sols = ik.solve(T @ np.linalg.inv(tcp), robot)
        return bool(len(sols)) and np.abs(np.sin(sols[:, 2])).max() >= min_sin

    if ok(z_max):
        return z_max
    lo, hi = float(pose[2, 3]), z_max
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _wrap_half(angle: float) -> float:
    """``angle`` (rad) wrapped to [-pi/2, pi/2)."""
    return (angle + math.pi / 2) % math.pi - math.pi / 2


def _natural_yaw(robot: RobotParams, xy) -> float:
    """Tool yaw (rad) of a tool-down pose above ``xy`` with q6 = 0: the arm faces the point
    (q1 about its azimuth plus pi), so the yaw turns with the azimuth."""
    q = np.array([math.atan2(xy[1], xy[0]) + math.pi, -1.9, 1.9, -1.57, -1.57, 0.0])
    T = DHModel(robot).fk(q)
    return math.atan2(T[1, 0], T[0, 0])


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
    ):
        self.plant, self.ctl, self.rec, self.limits = plant, ctl, rec, limits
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
        limits = _SLOW if slow else self.limits
        return self._track(CartesianMove(self.reference, goal, limits), goal, tol)

    def move_joints_to(self, q_goal: np.ndarray, tol: float = 0.01) -> bool:
        """Track the TCP along a joint-space move from the measured q to ``q_goal``."""
        move = JointMove(self.plant.robot, self.plant.q, q_goal, self.plant.tcp_offset)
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
    robot: RobotParams = UR10E,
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
    q0 = ik.nearest(_grasp_pose((0.5 * robot.reach, 0.0), 0.0, 0.4), robot, _Q_HOME)
    plant.reset(q0)
    tcp = plant.tcp_offset
    ctl = make_controller(controller, robot, plant.dt, tcp_offset=tcp)
    rec = RunRecorder(robot, plant.dt)
    rec.start(np.zeros(6))
    run = _Runner(plant, ctl, rec, CartesianLimits(), trace, on_step)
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
        # Transfers run above the robot's shoulder housing, so that a box carried near the
        # base axis clears the robot itself.
        lifted[2, 3] = max(z_table + _LIFT + box.size[2], robot.d1 + 0.3 * robot.reach / 1.6)
        above_place = place.copy()
        above_place[2, 3] = _reachable_height(robot, place, lifted[2, 3], tcp)
        above_grasp = grasp.copy()
        above_grasp[2, 3] = top + _APPROACH
        # Approach in joint space from the home posture's branch, unwound: a moveJ keeps
        # the joints away from their +-2 pi limits over many transfers.
        q_ref = _Q_HOME.copy()
        q_ref[0] = math.atan2(-box.xy[1], -box.xy[0])  # facing the box, in (-pi, pi]
        q_above = ik.nearest(above_grasp @ np.linalg.inv(tcp), robot, q_ref)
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
