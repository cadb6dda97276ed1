"""spherify.controller: the singularity-aware QP velocity controller (no MuJoCo import).

One controller for every arm (:class:`SingularityAwareController`); its barrier rows come
from the singular sets of the arm's family (:mod:`controller.barriers`), its objective from
task objects (:mod:`controller.tasks`). ``spherify.controller.mink`` (the barriers as mink
limits) needs the ``[mink]`` extra and is not imported here.
"""

from .barriers import BarrierSet, Constraint
from .config import BarrierConfig, ControllerConfig
from .controller import SingularityAwareController
from .status import ControllerStatus, StatusCode
from .target import Target, as_target

__all__ = [
    "SingularityAwareController",
    "ControllerConfig",
    "BarrierConfig",
    "ControllerStatus",
    "StatusCode",
    "Target",
    "as_target",
    "BarrierSet",
    "Constraint",
]
