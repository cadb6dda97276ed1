"""spherify.sim: MuJoCo plant, scenarios, baselines, metrics, plots and the CLI."""

# render first: it checks MUJOCO_GL before anything imports MuJoCo (see sim.render).
from . import render
from .plant import Plant, StepInfo

__all__ = ["Plant", "StepInfo", "render"]
