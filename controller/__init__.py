"""spherify.controller: the singularity-aware QP velocity controller (no MuJoCo import)."""

from .arm_barriers import ARM_BARRIER_NAMES, ArmBarrierSet
from .arm_controller import ArmController
from .barriers import BARRIER_NAMES, BarrierSet
from .config import BarrierConfig, ControllerConfig
from .controller import SingularityAwareController, rotation_error
from .status import ControllerStatus
from .target import Target, as_target

__all__ = [
    "SingularityAwareController",
    "ArmController",
    "ArmBarrierSet",
    "ARM_BARRIER_NAMES",
    "ControllerConfig",
    "BarrierConfig",
    "ControllerStatus",
    "Target",
    "as_target",
    "rotation_error",
    "BarrierSet",
    "BARRIER_NAMES",
]
