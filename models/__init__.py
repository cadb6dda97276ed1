"""spherify.models: robot parameters, kinematic models, singularity sets, analytic IK."""

from . import ik, singularities
from .decoupled import DecoupledModel
from .dh import DHModel
from .robots import ROBOTS, UR3E, UR5E, UR10E, UR16E, UR20, UR30, RobotParams, get_robot
from .ros import RosModel

__all__ = [
    "RobotParams",
    "get_robot",
    "ROBOTS",
    "UR3E",
    "UR5E",
    "UR10E",
    "UR16E",
    "UR20",
    "UR30",
    "DHModel",
    "RosModel",
    "DecoupledModel",
    "singularities",
    "ik",
]
