"""The 7-DoF Panda: hold a TCP pose while the posture task swings the elbow (self-motion),
then move the TCP to a wrist-singular pose; the barriers keep every decoupled set away.

    python examples/panda_redundancy.py [--seconds 3]

Prints the TCP error, how far the posture got, and the smallest distances to the Panda's
elbow, wrist and shoulder sets (``status.margins``, in rad or m) over the run.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from spherify import controller, models
from spherify.sim import Plant

DT = 0.002  # s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="length of each phase (s)")
    args = parser.parse_args()

    arm = models.PANDA
    plant = Plant.from_robot(arm, dt=DT)  # its pick-and-place cell, at the ready pose
    ctl = controller.SingularityAwareController(
        arm, DT, controller.ControllerConfig(tcp_offset=plant.tcp_offset), posture_weight=0.05
    )
    hold = plant.tcp_pose
    # Phase 1: the same TCP pose, a posture with the elbow swung out (q1, q3 turned).
    ctl.set_posture(plant.q + np.array([0.6, 0.0, -0.6, 0.0, 0.0, 0.0, 0.0]))
    # Phase 2: the TCP pose of a configuration with q6 = pi (axes 5 and 7 parallel).
    q_sing = plant.q.copy()
    q_sing[5] = math.pi
    wrist_singular = models.DHModel(arm).fk(q_sing) @ plant.tcp_offset

    # status.margins: the distance (rad or m) of every singular set of the arm's family.
    closest = {s.name: math.inf for s in arm.family.singular_sets(arm)}
    steps = int(args.seconds / DT)
    for phase, target in (("hold the pose, swing the elbow", hold), ("to q6 = pi", wrist_singular)):
        q_start = plant.q
        for _ in range(steps):
            qd = ctl.step(plant.q, target)
            plant.step(qd)
            for name, value in ctl.status.margins.items():
                closest[name] = min(closest[name], abs(value))
        err = np.linalg.norm(plant.tcp_pose[:3, 3] - target[:3, 3])
        moved = np.linalg.norm(plant.q - q_start)
        print(
            f"{phase}: TCP error {1000 * err:.2f} mm, joints moved {moved:.2f} rad, "
            f"status {ctl.status.code} {ctl.status.active_barriers}"
        )
    print(
        f"closest: elbow {math.degrees(closest['elbow']):.1f} deg, wrist "
        f"{math.degrees(closest['wrist']):.1f} deg (barriers at 4.0), shoulder "
        f"{closest['shoulder']:.3f} m (barrier at 0.045)"
    )


if __name__ == "__main__":
    main()
