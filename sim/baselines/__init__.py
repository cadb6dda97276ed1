"""Baseline velocity controllers, run in the same harness as ours (docs/evaluation.md, "Baselines").

Each has ``name``, ``reset(qd0=None)`` and ``step(q, target_pose, twist=None) -> qd``.
"""

from .dls import DlsBaseline
from .mink_ik import MinkBaseline
from .servo import ServoBaseline

__all__ = ["DlsBaseline", "MinkBaseline", "ServoBaseline"]
