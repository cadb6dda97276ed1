"""spherify: singularity-aware real-time velocity control of collaborative arms.

``spherify.models`` (robot descriptions, kinematics, singular sets, IK) and
``spherify.controller`` (the QP velocity controller) need numpy, daqp and ruckig only;
``spherify.sim`` (the MuJoCo plant, scenarios, baselines and the ``spherify`` command)
comes with the ``[sim]`` extra. The sub-packages are imported on first use, so
``import spherify`` stays light.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version

from .errors import SpherifyError

try:
    __version__ = version("spherify")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0"

__all__ = ["SpherifyError", "__version__", "models", "controller", "sim"]


def __getattr__(name: str):
    if name in ("models", "controller", "sim"):
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
