"""The compiled hot path of the controller (numba, the ``[fast]`` extra): the whole step
of a UR arm (both tasks) or a Panda (with its posture task): kinematics, task, bounds,
barrier rows, objective, daqp through its C API, the acceptance check and the fallback
chain, as one compiled call with the Python step's numbers (:mod:`controller.controller`,
the reference; the products go through numpy's own BLAS and LAPACK, :mod:`.blas`).

:func:`make_compiled_step` is what the controller asks; without numba, with
``SPHERIFY_NO_JIT=1`` or for a configuration the compiled step does not serve, the
controller runs its Python step. :mod:`.phases` has the phases as separate calls (for a
benchmark's breakdown), :mod:`.batch` many arms in one call.
"""

from __future__ import annotations

from spherify._jit import AVAILABLE

__all__ = ["make_compiled_step", "HOT_PATHS"]

HOT_PATHS = ("auto", "compiled", "python")


def make_compiled_step(ctl, hot_path: str = "auto"):
    """The :class:`.step.CompiledStep` of the controller ``ctl``, or None for the Python
    path: ``hot_path`` "auto" (compiled where possible), "compiled" (a ValueError where
    not), "python"."""
    if hot_path not in HOT_PATHS:
        raise ValueError(f"hot_path must be one of {HOT_PATHS}, got {hot_path!r}")
    if hot_path == "python":
        return None
    if not AVAILABLE:
        if hot_path == "compiled":
            raise ValueError(
                "hot_path='compiled' needs numba (the [fast] extra) and SPHERIFY_NO_JIT unset"
            )
        return None
    from .step import CompiledStep, unsupported

    reason = unsupported(ctl)
    if reason is None:
        try:
            return CompiledStep(ctl)
        except OSError as exc:  # e.g. no writable cache directory for a generated kernel
            reason = f"the compiled step could not be built ({exc})"
    if hot_path == "compiled":
        raise ValueError(f"hot_path='compiled' is not available: {reason}")
    return None
