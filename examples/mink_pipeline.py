"""Singularity avoidance in a mink pipeline: one more limit in ``mink.solve_ik``.

Drives the UR10e MJCF toward a wrist-singular target twice, with mink alone and with
``controller.mink.SingularityLimit`` added, and prints how close each came to q5 = 0.

    python examples/mink_pipeline.py
"""

from __future__ import annotations

import math

import mink
import mujoco
import numpy as np

from spherify import models
from spherify.controller.mink import UR_JOINT_NAMES, SingularityLimit
from spherify.models.mjcf import robot_mjcf

DT = 0.002


def run(model, target: np.ndarray, extra_limits) -> float:
    cfg = mink.Configuration(model)
    cfg.update(np.array([0.3, -1.3, 1.6, -1.9, -1.57, 0.2]))
    task = mink.FrameTask("flange", "site", position_cost=1.0, orientation_cost=1.0)
    task.set_target(mink.SE3.from_matrix(target))
    speeds = {n: v for n, v in zip(UR_JOINT_NAMES, models.UR10E.qd_max)}
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, speeds)] + extra_limits
    closest = math.inf
    for _ in range(int(3.0 / DT)):
        v = mink.solve_ik(cfg, [task], DT, "daqp", damping=1e-6, limits=limits)
        cfg.integrate_inplace(v, DT)
        closest = min(closest, abs(math.degrees(math.asin(math.sin(cfg.q[4])))))
    return closest


def main() -> None:
    robot = models.UR10E
    model = mujoco.MjModel.from_xml_string(robot_mjcf(robot))
    q_singular = np.array([0.3, -1.3, 1.6, -1.9, 0.0, 0.2])  # q5 = 0
    target = models.DHModel(robot).fk(q_singular)
    plain = run(model, target, [])
    guarded = run(model, target, [SingularityLimit(model, robot)])  # <- the one line
    print(
        f"closest approach to the wrist singularity: mink alone {plain:.2f} deg, "
        f"with SingularityLimit {guarded:.2f} deg (threshold 4 deg)"
    )


if __name__ == "__main__":
    main()
