"""spherify.controller: the singularity-aware QP velocity controller (no MuJoCo import)."""

from .barriers import BARRIER_NAMES, BarrierSet
from .config import BarrierConfig, ControllerConfig
from .controller import SingularityAwareController, rotation_error
from .status import ControllerStatus
from .target import Target, as_target

__all__ = [
    "SingularityAwareController",
    "ControllerConfig",
    "BarrierConfig",
    "ControllerStatus",
    "Target",
    "as_target",
    "rotation_error",
    "BarrierSet",
    "BARRIER_NAMES",
]
