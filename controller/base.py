"""What the UR and the 7-DoF controllers share: argument checks, stop / resume, the last
command and the status of a step."""

from __future__ import annotations

import math

import numpy as np

from .config import ControllerConfig
from .status import ControllerStatus

__all__ = ["VelocityController"]


class VelocityController:
    """Base of :class:`SingularityAwareController` and :class:`ArmController`.

    Subclasses set ``bounds`` (:class:`JointBounds`), ``barriers`` (with ``names``), ``qp``
    (a QP backend), ``_qd_prev`` (the last command), ``_seeded`` and ``_stopping``, and
    define ``_check_vec(x, name)``.
    """

    @staticmethod
    def _checked_settings(dt, config) -> tuple[float, ControllerConfig]:
        """``dt`` (s) as a float and ``config`` (default: a new ControllerConfig), checked."""
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a finite number > 0 (s), got {dt!r}")
        config = ControllerConfig() if config is None else config
        if not isinstance(config, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {type(config).__name__}")
        return float(dt), config

    def _seed(self, qd_measured) -> None:
        """On the first step after a reset, the measured joint speeds (checked by the
        subclass's ``_check_vec``) become the previous command of the acceleration bound."""
        if qd_measured is not None:
            qd_meas = self._check_vec(qd_measured, "qd_measured")
            if not self._seeded:
                self._qd_prev = qd_meas
        self._seeded = True

    def stop(self) -> None:
        """From the next ``step`` on, decelerate to rest at the acceleration limits."""
        self._stopping = True

    def resume(self) -> None:
        """Leave the stop mode of :meth:`stop`; tracking restarts from the current command."""
        self._stopping = False

    @property
    def last_command(self) -> np.ndarray:
        """The last command returned by ``step`` (rad/s)."""
        return np.array(self._qd_prev, dtype=float)

    def _make_status(self, qd, lo, hi, code, errors, rows, inside, margins) -> ControllerStatus:
        """The :class:`ControllerStatus` of a step: command ``qd`` and box ``lo``, ``hi``
        (rad/s), its ``code``, TCP ``errors`` (position vector, rotation angle) or None, the
        barrier rows ``(G, h)`` of a solved step or None, the names ``inside`` a threshold
        and the ``margins`` by name."""
        limited = self.bounds.active(qd, lo, hi)
        active = ()
        if rows is not None:
            G, h = rows
            slack = G @ np.asarray(qd, dtype=float) - np.asarray(h, dtype=float)
            active = tuple(n for n, s in zip(self.barriers.names, slack) if s >= -1e-9)
        if code == "tracking" and (limited or active):
            code = "limited"
        e_pos, e_rot = 0.0, 0.0
        if errors is not None:
            e_pos, e_rot = math.sqrt(sum(v * v for v in errors[0])), errors[1]
        return ControllerStatus(
            code=code,
            limited_by=limited,
            active_barriers=active,
            inside=tuple(inside),
            solver=self.qp.name,
            iterations=self.qp.iterations,
            position_error_m=float(e_pos),
            rotation_error_rad=float(e_rot),
            margins={n: float(v) for n, v in margins.items()},
        )
