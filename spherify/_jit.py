"""Optional compilation with numba: one switch for every compiled kernel of the project.

``jit(fn)`` is ``numba.njit(cache=True)(fn)`` where numba is installed (the ``[fast]``
extra) and ``fn`` itself otherwise, so every kernel is also its own pure-Python reference.
``SPHERIFY_NO_JIT=1`` in the environment turns compilation off (the Python path); numba
caches the machine code next to the sources (``__pycache__``), so only the first process
after an install pays for the compilation.
"""

from __future__ import annotations

import os

__all__ = ["AVAILABLE", "jit"]

try:
    if os.environ.get("SPHERIFY_NO_JIT", "") not in ("", "0"):
        raise ImportError("SPHERIFY_NO_JIT is set")
    import numba
except ImportError:
    numba = None

#: True when kernels are compiled (numba importable and not switched off).
AVAILABLE = numba is not None


def jit(fn=None, **options):
    """Compile ``fn`` in nopython mode with an on-disk cache (``@jit`` or ``@jit(...)``
    with numba options), or return it unchanged without numba."""
    if fn is None:
        return lambda f: jit(f, **options)
    if numba is None:
        return fn
    # Code generated at run time (exec) has no file to cache beside.
    options.setdefault("cache", not fn.__code__.co_filename.startswith("<"))
    return numba.njit(**options)(fn)
