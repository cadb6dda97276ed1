"""The paper's ``q2 = f(q3)`` singular curve (``a2 cos q2 + a3 cos(q2 + q3) = 0``).

Three evaluations of the same curve, selected by ``method``:

* ``"exact"``: closed form. With ``psi(q3) = atan2(-a3 sin q3, -a2 - a3 cos q3)``, which is
  smooth on the whole circle because ``|a3| < |a2|``, the set is ``q2 = +pi/2 - psi``
  (branch +1, ``q2 > 0``) and ``q2 = -pi/2 - psi`` (branch -1, ``q2 < 0``), i.e. the
  closed form (docs/mathematics.md) ``tan q2 = (a2 + a3 cos q3) / (a3 sin q3)``.
* ``"paper"``: the 33rd-order polynomials of the paper's Tables 5 (q2 < 0) and 6
  (q2 > 0), coefficients verbatim (four significant figures), UR10e only.
* ``"refit"``: our own degree-33 least-squares fits for every built-in robot, made by
  ``scripts/fit_q2.py`` and stored in ``models/data/q2_refit.json`` as Chebyshev
  coefficients in ``x = q3 / pi`` (the monomial basis at degree 33 is too ill-conditioned
  to fit or evaluate in double precision over [-pi, pi]).
"""

from __future__ import annotations

import functools
import json
import math
from importlib import resources

import numpy as np

from .robots import UR10E, RobotParams

__all__ = [
    "METHODS",
    "PAPER_COEFFS",
    "q2_singular",
    "q2_singular_derivative",
    "psi",
    "psi_derivative",
]

METHODS = ("exact", "paper", "refit")

# Paper, Appendix B, Tables 5 and 6: coefficients a, b, ..., z, aa, ..., ee, gg, hh, ii
# (the paper has no "ff") of q3^33 ... q3^0.
PAPER_COEFFS: dict[int, tuple[float, ...]] = {
    -1: (
        -1.393e-10, -2.804e-13, 1.079e-08, 2.131e-11, -3.797e-07, -7.331e-10, 8.020e-06,
        1.508e-08, -1.134e-04, -2.069e-07, 1.133e-03, 1.995e-06, -8.245e-03, -1.391e-05,
        4.420e-02, 7.096e-05, -0.1752, -2.649e-4, 0.5103, 7.177e-04, -1.074, -1.383e-03,
        1.593, 1.835e-03, -1.595, -1.593e-03, 1.009, 8.327e-04, -0.3627, -2.275e-04,
        6.242e-02, 2.447e-05, -0.4853, -math.pi / 2,
    ),
    +1: (
        -1.393e-10, 2.800e-13, 1.080e-08, -2.128e-11, -3.797e-07, 7.321e-10, 8.020e-06,
        -1.506e-08, -1.134e-04, 2.066e-07, 1.1340e-03, -1.992e-06, -8.245e-03, 1.389e-05,
        0.04421, -7.083e-05, -0.1752, 2.644e-04, 0.5103, -7.163e-04, -1.075, 1.380e-03,
        1.593, -1.831e-03, -1.595, 1.589e-03, 1.009, -8.304e-04, -0.3627, 2.269e-04,
        0.06242, -2.439e-05, -0.4853, math.pi / 2,
    ),
}  # fmt: skip

_PAPER_DERIV = {b: np.polyder(np.array(c)) for b, c in PAPER_COEFFS.items()}


def _wrap(q3: np.ndarray) -> np.ndarray:
    """q3 wrapped to [-pi, pi): the fits cover one period of the (2 pi periodic) curve."""
    return (q3 + math.pi) % (2.0 * math.pi) - math.pi


def _check(branch: int, method: str, robot: RobotParams) -> None:
    if branch not in (1, -1):
        raise ValueError(f"branch must be +1 (q2 > 0) or -1 (q2 < 0), got {branch!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method == "paper" and robot.name != UR10E.name:
        raise ValueError(f"method 'paper' has coefficients for the ur10e only, not {robot.name}")


def psi(q3, robot: RobotParams = UR10E):
    """``psi(q3) = atan2(-a3 sin q3, -a2 - a3 cos q3)`` (rad), in (-pi/2, pi/2)."""
    return np.arctan2(-robot.a3 * np.sin(q3), -robot.a2 - robot.a3 * np.cos(q3))


def psi_derivative(q3, robot: RobotParams = UR10E):
    """``d psi / d q3 = a3 (a3 + a2 cos q3) / (a2^2 + a3^2 + 2 a2 a3 cos q3)``."""
    a2, a3 = robot.a2, robot.a3
    c3 = np.cos(q3)
    return a3 * (a3 + a2 * c3) / (a2 * a2 + a3 * a3 + 2.0 * a2 * a3 * c3)


@functools.lru_cache(maxsize=1)
def _refit_table() -> dict:
    text = resources.files("spherify.models").joinpath("data/q2_refit.json").read_text()
    return json.loads(text)


def refit_coefficients(robot: RobotParams, branch: int) -> np.ndarray:
    """Chebyshev coefficients (in x = q3 / pi) of our degree-33 refit."""
    table = _refit_table()
    if robot.name not in table["robots"]:
        raise ValueError(f"no q2 refit stored for {robot.name}; run scripts/fit_q2.py")
    return np.array(table["robots"][robot.name][str(branch)])


def q2_singular(q3, branch: int = +1, method: str = "exact", robot: RobotParams = UR10E):
    """q2 (rad) on the paper's singular curve for the given q3 (rad), Eq. 15.

    The polynomial methods evaluate at q3 wrapped to [-pi, pi), the range they were fit on.

    ``branch=+1`` is the ``q2 > 0`` curve (Table 6), ``-1`` the ``q2 < 0`` one (Table 5).
    """
    _check(branch, method, robot)
    q3 = np.asarray(q3, dtype=float)
    if method == "exact":
        return branch * (math.pi / 2.0) - psi(q3, robot)
    x = _wrap(q3)
    if method == "paper":
        return np.polyval(PAPER_COEFFS[branch], x)
    return np.polynomial.chebyshev.chebval(x / math.pi, refit_coefficients(robot, branch))


def q2_singular_derivative(q3, branch: int = +1, method: str = "exact", robot: RobotParams = UR10E):
    """d q2_singular / d q3 (dimensionless)."""
    _check(branch, method, robot)
    q3 = np.asarray(q3, dtype=float)
    if method == "exact":
        return -psi_derivative(q3, robot)
    x = _wrap(q3)
    if method == "paper":
        return np.polyval(_PAPER_DERIV[branch], x)
    c = np.polynomial.chebyshev.chebder(refit_coefficients(robot, branch))
    return np.polynomial.chebyshev.chebval(x / math.pi, c) / math.pi
