"""The controller inside your own fixed-rate 500 Hz loop, shaped like a ur_rtde speedJ loop.

On a real UR you would replace ``SimulatedArm`` by ur_rtde's interfaces::

    rtde_c = RTDEControlInterface(ip); rtde_r = RTDEReceiveInterface(ip)
    q = rtde_r.getActualQ(); qd = rtde_r.getActualQd()
    rtde_c.speedJ(command, acceleration, dt); rtde_c.waitPeriod(t_start)

Here the arm is the MuJoCo plant (so the script runs anywhere). The timing code is the part
to keep: a deadline-based period (no drift), overrun counting, and the controller's own
latency measured every cycle.

    python examples/embed_loop.py [--seconds 4] [--realtime]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from spherify import controller, models
from spherify.sim import Plant

DT = 0.002  # s: 500 Hz, UR's control rate


class SimulatedArm:
    """Stand-in for ur_rtde: measured q / qd and a speedJ command, on the MuJoCo plant."""

    def __init__(self, q0):
        self.plant = Plant.ur10e(dt=DT)
        self.plant.reset(q0)

    def get_actual_q(self) -> np.ndarray:
        return self.plant.q

    def get_actual_qd(self) -> np.ndarray:
        return self.plant.qd

    def speed_j(self, qd: np.ndarray) -> None:
        self.plant.step(qd)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--realtime", action="store_true", help="sleep to hold the 2 ms period")
    args = parser.parse_args()

    robot = models.UR10E
    q0 = np.array([np.pi, -1.9, 1.9, -1.57, -1.57, 0.0])
    arm = SimulatedArm(q0)
    ctl = controller.SingularityAwareController(
        robot, DT, controller.ControllerConfig(tcp_offset=arm.plant.tcp_offset)
    )
    # A target 0.38 m away, reached along a 2 s ramp with its feed-forward twist.
    start = arm.plant.tcp_pose
    goal = start.copy()
    goal[:3, 3] += [-0.3, 0.2, 0.1]

    latencies, overruns = [], 0
    next_tick = time.perf_counter()
    for k in range(int(args.seconds / DT)):
        q, qd_meas = arm.get_actual_q(), arm.get_actual_qd()
        s = min(1.0, k * DT / 2.0)  # a 2 s ramp of the target, with its feed-forward twist
        target = start.copy()
        target[:3, 3] = start[:3, 3] + s * (goal[:3, 3] - start[:3, 3])
        twist = np.zeros(6)
        if s < 1.0:
            twist[:3] = (goal[:3, 3] - start[:3, 3]) / 2.0
        t0 = time.perf_counter_ns()
        command = ctl.step(q, target, qd_measured=qd_meas, twist=twist)
        latencies.append(time.perf_counter_ns() - t0)
        arm.speed_j(command)
        if ctl.status.code == controller.StatusCode.FALLBACK:
            print(f"t={k * DT:.3f} s: fallback (decelerating), status {ctl.status}")
        next_tick += DT
        if args.realtime:
            remaining = next_tick - time.perf_counter()
            if remaining > 0:
                time.sleep(remaining)
            else:
                overruns += 1
    us = np.array(latencies) / 1e3
    err = np.linalg.norm(arm.plant.tcp_pose[:3, 3] - goal[:3, 3])
    print(
        f"{len(us)} cycles; controller step p50 {np.percentile(us, 50):.0f} us, "
        f"p99 {np.percentile(us, 99):.0f} us, max {us.max():.0f} us; "
        f"overruns {overruns}; final TCP error {1000 * err:.2f} mm; status {ctl.status.code}"
    )


if __name__ == "__main__":
    main()
