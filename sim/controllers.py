"""The controllers the evaluation runs, by name: ours and the baselines."""

from __future__ import annotations

from spherify.models.arm import ArmParams
from spherify.models.robots import RobotParams

from spherify import controller

from .baselines import DlsBaseline, MinkBaseline, ServoBaseline

__all__ = ["CONTROLLERS", "make_controller", "resolve_names", "check_available"]

#: Every controller name the CLI accepts ("spherify" is the default task formulation).
CONTROLLERS = ("spherify", "spherify-decoupled", "spherify-tcp", "mink", "dls", "servo")
DEFAULT_TASK = "tcp"


def resolve_names(names) -> list[str]:
    """Validate controller names; "spherify" becomes ``spherify-<default task>``."""
    out = []
    for name in names:
        if name not in CONTROLLERS:
            raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
        out.append(f"spherify-{DEFAULT_TASK}" if name == "spherify" else name)
    return list(dict.fromkeys(out))


def check_available(names, robot: RobotParams | ArmParams) -> None:
    """ValueError unless every resolved controller name runs on ``robot`` (the 7-DoF
    controller has the "tcp" task only)."""
    for name in names:
        if isinstance(robot, ArmParams) and name == "spherify-decoupled":
            raise ValueError(
                f"controller {name} is not available for {robot.name}: the 7-DoF controller "
                "has the 'tcp' task only"
            )


def make_controller(name: str, robot: RobotParams | ArmParams, dt: float, tcp_offset=None):
    """A controller with ``step(q, target_pose, twist=None) -> qd`` and ``reset(qd0=None)``.

    ``robot``: a UR (:class:`SingularityAwareController`) or a 7-DoF ``ArmParams``
    (:class:`ArmController`, task "tcp" only). ``tcp_offset`` (4, 4): flange -> TCP, given
    to every controller that tracks the TCP.
    """
    (name,) = resolve_names([name])
    if name.startswith("spherify-"):
        task = name.split("-", 1)[1]
        cfg = controller.ControllerConfig(task=task, tcp_offset=tcp_offset)
        check_available([name], robot)
        if isinstance(robot, ArmParams):
            return controller.ArmController(robot, dt, cfg)
        return controller.SingularityAwareController(robot, dt, cfg)
    if name == "mink":
        return MinkBaseline(robot, dt, solver="daqp", tcp_offset=tcp_offset)
    if name == "dls":
        return DlsBaseline(robot, dt, tcp_offset=tcp_offset)
    return ServoBaseline(robot, dt, tcp_offset=tcp_offset)
