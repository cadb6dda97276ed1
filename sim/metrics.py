"""Per-run metrics of the evaluation protocol (DESIGN.md, "Evaluation protocol").

Measured on the plant's true state each control step: band entries (steps inside
``models.singularities.BANDS``), minimum margins (elbow and wrist as the angle to the
nearest multiple of pi, shoulder ``|S|`` in m; for a 7-DoF ``models.ArmParams`` the
decoupled sets of ``models.panda_singularities`` with the same bands: elbow ``|sin(q4 -
q4s)|``, wrist ``|sin q6|`` below sin 2 deg, shoulder ``sqrt(Sigma)`` below 0.02 m),
minimum ``sigma_min`` of MuJoCo's TCP Jacobian, peak joint speed over the limit, limit
violations of the *commands* (speed or acceleration beyond the limit by more than 1e-9
relative) and of the joint positions, TCP tracking error and the controller's latency.
"""

from __future__ import annotations

import math

import numpy as np
from spherify.models import panda_singularities, singularities
from spherify.models.arm import ArmParams
from spherify.models.robots import RobotParams

__all__ = ["RunRecorder", "REL_TOL"]

#: A command "violates" a limit if it exceeds it by more than this, relative.
REL_TOL = 1e-9
_BAND_ELBOW = math.asin(singularities.BANDS["elbow"])
_BAND_WRIST = math.asin(singularities.BANDS["wrist"])
_BAND_SHOULDER = singularities.BANDS["shoulder"]


def _angle_to_pi_multiple(x: float) -> float:
    return abs(math.asin(max(-1.0, min(1.0, math.sin(x)))))


class RunRecorder:
    """Accumulates the metrics of one run, one control step at a time."""

    def __init__(self, robot: RobotParams | ArmParams, dt: float):
        self.robot, self.dt = robot, dt
        self._distances = self._ur_distances
        if isinstance(robot, ArmParams):
            self._distances = self._arm_distances
            self._stretched = panda_singularities.elbow_angles(robot)[0]
            self._shoulder = panda_singularities.ShoulderFactor(robot)
        self._v_max = np.array(robot.qd_max)
        self._a_max = np.array(robot.qdd_max)
        self._q_lo, self._q_hi = np.array(robot.q_min), np.array(robot.q_max)
        self.steps = 0
        self.band_entries = 0
        self.band_steps = {"elbow": 0, "wrist": 0, "shoulder": 0}
        self.min_margins = {"elbow_deg": math.inf, "wrist_deg": math.inf, "shoulder_m": math.inf}
        self.min_sigma = math.inf
        self.peak_speed_ratio = 0.0
        self.violations = {"velocity": 0, "acceleration": 0, "position": 0}
        self._qd_prev: np.ndarray | None = None
        self._err2 = 0.0
        self._err_n = 0
        self.final_error_m = math.nan
        self.latencies_ns: list[int] = []

    def start(self, qd0) -> None:
        """The command in force before the first step (rad/s), for the acceleration check."""
        self._qd_prev = np.array(qd0, dtype=float)

    def record(self, q, qd_cmd, sigma_min: float, latency_ns: int, tcp_error_m=None) -> None:
        """One control step: measured ``q`` (rad), the command sent (rad/s), the plant's
        ``sigma_min``, the controller's latency (ns) and, if tracked, the TCP error (m)."""
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd_cmd, dtype=float)
        self.steps += 1
        elbow, wrist, shoulder = self._distances(q)
        inside = {
            "elbow": elbow < _BAND_ELBOW,
            "wrist": wrist < _BAND_WRIST,
            "shoulder": shoulder < _BAND_SHOULDER,
        }
        for k, v in inside.items():
            self.band_steps[k] += v
        self.band_entries += any(inside.values())
        mm = self.min_margins
        mm["elbow_deg"] = min(mm["elbow_deg"], math.degrees(elbow))
        mm["wrist_deg"] = min(mm["wrist_deg"], math.degrees(wrist))
        mm["shoulder_m"] = min(mm["shoulder_m"], shoulder)
        self.min_sigma = min(self.min_sigma, float(sigma_min))
        ratio = np.abs(qd) / self._v_max
        self.peak_speed_ratio = max(self.peak_speed_ratio, float(ratio.max()))
        self.violations["velocity"] += bool((ratio > 1.0 + REL_TOL).any())
        if self._qd_prev is not None:
            acc = np.abs(qd - self._qd_prev) / self.dt
            self.violations["acceleration"] += bool((acc > self._a_max * (1.0 + REL_TOL)).any())
        self._qd_prev = qd.copy()
        self.violations["position"] += bool(((q < self._q_lo) | (q > self._q_hi)).any())
        self.latencies_ns.append(int(latency_ns))
        if tcp_error_m is not None:
            self._err2 += float(tcp_error_m) ** 2
            self._err_n += 1
            self.final_error_m = float(tcp_error_m)

    def _ur_distances(self, q: np.ndarray) -> tuple[float, float, float]:
        """Elbow and wrist angles to the singular sets (rad) and ``|S|`` (m) of a UR."""
        shoulder = singularities.margins_with_gradients_floats(q.tolist(), self.robot)[0][2]
        return _angle_to_pi_multiple(q[2]), _angle_to_pi_multiple(q[4]), abs(shoulder)

    def _arm_distances(self, q: np.ndarray) -> tuple[float, float, float]:
        """The same for the Panda's decoupled sets: elbow and wrist angles (rad), the
        shoulder factor ``sqrt(Sigma)`` (m)."""
        elbow = _angle_to_pi_multiple(q[3] - self._stretched)
        return elbow, _angle_to_pi_multiple(q[5]), self._shoulder(q.tolist())[0]

    @property
    def limit_violations(self) -> int:
        """Control steps with any limit violated."""
        return sum(self.violations.values())

    @property
    def rms_error_m(self) -> float:
        return math.sqrt(self._err2 / self._err_n) if self._err_n else math.nan

    def latency_us(self) -> dict[str, float]:
        if not self.latencies_ns:
            return {"p50": math.nan, "p99": math.nan, "max": math.nan}
        us = np.array(self.latencies_ns) / 1e3
        return {
            "p50": float(np.percentile(us, 50)),
            "p99": float(np.percentile(us, 99)),
            "max": float(us.max()),
        }

    def summary(self) -> dict:
        """The metrics as a JSON-ready dict."""
        return {
            "steps": self.steps,
            "band_entries": self.band_entries,
            "band_steps": dict(self.band_steps),
            "limit_violations": self.limit_violations,
            "violations": dict(self.violations),
            "min_margins": {k: float(v) for k, v in self.min_margins.items()},
            "min_sigma": float(self.min_sigma),
            "peak_speed_ratio": float(self.peak_speed_ratio),
            "rms_err_m": self.rms_error_m,
            "final_err_m": self.final_error_m,
            "latency_us": self.latency_us(),
        }
