"""spherify.sim: MuJoCo plant, scenarios, baselines, metrics, plots and the CLI."""

import importlib.util

from spherify.errors import MissingExtraError

if importlib.util.find_spec("mujoco") is None:
    raise MissingExtraError("spherify.sim needs MuJoCo: pip install 'spherify[sim]'")

# render first: it checks MUJOCO_GL before anything imports MuJoCo (see sim.render).
from . import render
from .plant import Plant, StepInfo

__all__ = ["Plant", "StepInfo", "render"]
