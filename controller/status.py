"""What limited a control step: ``SingularityAwareController.status``."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["ControllerStatus"]


@dataclass
class ControllerStatus:
    """Outcome of the last ``step()``.

    ``code``: "tracking" (nothing limited the step), "limited" (a bound or barrier was
    active), "fallback" (the QP failed or its solution failed the check: the command is the
    maximal deceleration within the bounds), "stopping" / "stopped" (after ``stop()``).
    ``limited_by``: active hard bounds ("velocity", "acceleration", "joint_limit").
    ``active_barriers``: singularity barriers at their bound ("elbow", "wrist",
    "shoulder", "q2_model"). ``inside``: barriers whose threshold the state is within.
    ``position_error_m``, ``rotation_error_rad``: TCP error before the step.
    ``margins``: the current singularity margins by name.
    """

    code: str = "idle"
    limited_by: tuple[str, ...] = ()
    active_barriers: tuple[str, ...] = ()
    inside: tuple[str, ...] = ()
    solver: str = ""
    iterations: int = 0
    position_error_m: float = 0.0
    rotation_error_rad: float = 0.0
    margins: dict = field(default_factory=dict)

    @property
    def fallback(self) -> bool:
        return self.code == "fallback"
