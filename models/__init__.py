"""spherify.models: robot parameters, kinematic models, singularity sets, analytic IK.

The 7-DoF groundwork (``ArmParams``, ``PANDA``, ``ChainModel``, ``GeneralDecoupledModel``)
is exported here; :mod:`models.mjcf` and ``sim.Plant`` take an ``ArmParams`` as well.
"""

from . import ik, panda_singularities, singularities, study
from .arm import ARMS, PANDA, ArmParams, get_arm
from .chain import ChainModel
from .decoupled import DecoupledModel
from .dh import DHModel
from .general_decoupled import GeneralDecoupledModel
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
    "study",
    "ArmParams",
    "ARMS",
    "PANDA",
    "get_arm",
    "ChainModel",
    "GeneralDecoupledModel",
    "panda_singularities",
]
