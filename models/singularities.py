"""Singularity margins of every arm, and the closed forms of the UR family with gradients.

:func:`margins` and :func:`margin_gradients` serve every robot (dicts of arrays by name):
a UR's from this module, another family's from ``robot.family`` (the Panda's:
:mod:`models.panda_singularities`, keys ``elbow``, ``wrist``, ``shoulder``). The rest of
the module is the UR family's and raises ``ValueError`` for another arm.

With UR's DH angles the flange Jacobian has (docs/mathematics.md; paper Eqs. 11, 13, 17)::

    det J = a2 a3 sin q3 sin q5 (a2 c2 + a3 c23 + d5 s234)

Margins (signed, zero on the singular set), all accept ``q`` of shape (6,) or (N, 6):

* ``elbow``: ``sin q3`` (elbow stretched or folded), paper Eq. 14;
* ``wrist``: ``sin q5`` (axes of joints 4 and 6 parallel), paper Eq. 18;
* ``shoulder``: ``S = a2 c2 + a3 c23 + d5 s234`` (m), the structural shoulder singularity:
  the radial coordinate, in the arm plane, of the DH frame-5 origin (on the joint-6 axis);
  zero when that point lies on the plane through the base axis perpendicular to the arm plane;
* ``shoulder_decoupled``: ``a2 c2 + a3 c23`` (m), B on the base axis: the paper's
  ``q2 = f(q3)`` set in metric form (a model singularity, Sec. 5);
* ``q2_model``: ``q2 - f(q3)`` (rad) to the nearest branch of the paper's curve, wrapped to
  [-pi, pi), with ``f`` from :mod:`models.q2_curve` (``method`` "exact", "paper", "refit").
"""

from __future__ import annotations

import math

import numpy as np

from .q2_curve import METHODS, q2_singular, q2_singular_derivative
from .robots import UR10E, RobotParams
from .validation import as_config

__all__ = [
    "MARGIN_NAMES",
    "BANDS",
    "margins",
    "margin_gradients",
    "margins_with_gradients",
    "margins_with_gradients_floats",
    "q2_margin",
    "q2_singular",
    "classify",
    "in_band",
]

#: Order of the rows of :func:`margins_with_gradients`.
MARGIN_NAMES = ("elbow", "wrist", "shoulder", "shoulder_decoupled", "q2_model")

#: Evaluation bands of docs/evaluation.md ("never singular"): |margin| below these is inside.
BANDS = {
    "elbow": math.sin(math.radians(2.0)),
    "wrist": math.sin(math.radians(2.0)),
    "shoulder": 0.02,
}

_TWO_PI = 2.0 * math.pi


def _wrap(x):
    """Angle wrapped to [-pi, pi)."""
    return (np.asarray(x) + math.pi) % _TWO_PI - math.pi


def _family_name(robot) -> str:
    """``robot.family.name`` (``ValueError`` for a non-robot or a table of no family)."""
    if not isinstance(robot, RobotParams):
        raise ValueError(f"robot must be a RobotParams, got {type(robot).__name__}")
    return robot.family.name


def _require_ur(robot, what: str) -> None:
    name = _family_name(robot)
    if name != "ur":
        raise ValueError(
            f"{what} is defined for the UR family only; {robot.name} is of family {name!r} "
            "(use margins / margin_gradients, which serve every robot)"
        )


def q2_margin(q, robot: RobotParams = UR10E, branch: int | None = None, method: str = "exact"):
    """``wrap(q2 - f_branch(q3))`` (rad); ``branch=None`` takes the nearer branch (UR)."""
    _require_ur(robot, "q2_margin")
    q = as_config(q)
    return _q2_margin_and_slope(q[..., 1], q[..., 2], robot, branch, method)[0]


def _q2_margin_and_slope(q2, q3, robot, branch, method):
    """Signed q2 margin (rad) and ``d f / d q3`` of the branch it refers to."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if branch is not None:
        m = _wrap(q2 - q2_singular(q3, branch, method, robot))
        return m, q2_singular_derivative(q3, branch, method, robot)
    m_pos, s_pos = _q2_margin_and_slope(q2, q3, robot, +1, method)
    m_neg, s_neg = _q2_margin_and_slope(q2, q3, robot, -1, method)
    pick = np.abs(m_pos) <= np.abs(m_neg)
    return np.where(pick, m_pos, m_neg), np.where(pick, s_pos, s_neg)


def margins_with_gradients(q, robot: RobotParams = UR10E, method: str = "exact"):
    """Margins and their gradients, packed: ``(values (..., 5), grads (..., 5, 6))``.

    Rows follow :data:`MARGIN_NAMES`; units m for the shoulder rows, rad for q2_model,
    dimensionless for elbow and wrist. For a single configuration the "exact" method runs
    on Python floats (a few microseconds). UR family only.
    """
    _require_ur(robot, "margins_with_gradients")
    q = as_config(q)
    if q.ndim == 1 and method == "exact":
        return _scalar_exact(q, robot)
    a2, a3, d5 = robot.a2, robot.a3, robot.d5
    q2, q3 = q[..., 1], q[..., 2]
    # Eight transcendental calls; the sums of angles by the addition formulas (exact to
    # rounding), which keeps the batch above 10 M configurations per second.
    s2, c2, s3, c3 = np.sin(q2), np.cos(q2), np.sin(q3), np.cos(q3)
    s4, c4 = np.sin(q[..., 3]), np.cos(q[..., 3])
    s23 = s2 * c3 + c2 * s3
    c23 = c2 * c3 - s2 * s3
    s234 = s23 * c4 + c23 * s4
    c234 = c23 * c4 - s23 * s4
    arm = a2 * c2 + a3 * c23
    values = np.empty(q.shape[:-1] + (5,))
    grads = np.zeros(q.shape[:-1] + (5, 6))
    values[..., 0] = s3
    values[..., 1] = np.sin(q[..., 4])
    values[..., 2] = arm + d5 * s234
    values[..., 3] = arm
    if method == "exact":
        x = (q2 + np.arctan2(-a3 * s3, -a2 - a3 * c3)) * (1.0 / math.pi)
        values[..., 4] = math.pi * (x - np.floor(x)) - math.pi / 2.0
        grads[..., 4, 2] = a3 * (a3 + a2 * c3) / (a2 * a2 + a3 * a3 + 2.0 * a2 * a3 * c3)
    else:
        m2, slope = _q2_margin_and_slope(q2, q3, robot, None, method)
        values[..., 4] = m2
        grads[..., 4, 2] = -slope
    grads[..., 0, 2] = c3
    grads[..., 1, 4] = np.cos(q[..., 4])
    d_arm_2 = -a2 * s2 - a3 * s23
    d_arm_3 = -a3 * s23
    dc = d5 * c234
    grads[..., 2, 1] = d_arm_2 + dc
    grads[..., 2, 2] = d_arm_3 + dc
    grads[..., 2, 3] = dc
    grads[..., 3, 1] = d_arm_2
    grads[..., 3, 2] = d_arm_3
    grads[..., 4, 1] = 1.0
    return values, grads


def _scalar_exact(q: np.ndarray, robot: RobotParams):
    """:func:`margins_with_gradients` for one configuration, method "exact"."""
    values, grads = margins_with_gradients_floats(q.tolist(), robot)
    return np.array(values), np.array(grads)


def margins_with_gradients_floats(q: list, robot: RobotParams):
    """Exact-method margins and gradients of one configuration as Python floats.

    ``q``: six joint angles (rad), unchecked. Returns ``(values, grads)``: a list of 5 and
    a list of 5 rows of 6, ordered as :data:`MARGIN_NAMES` (the control loop's hot path).
    """
    a2, a3, d5 = robot.a2, robot.a3, robot.d5
    _, q2, q3, q4, q5, _ = q
    q23 = q2 + q3
    q234 = q23 + q4
    s2, c2 = math.sin(q2), math.cos(q2)
    s3, c3 = math.sin(q3), math.cos(q3)
    s23, c23 = math.sin(q23), math.cos(q23)
    s234, c234 = math.sin(q234), math.cos(q234)
    arm = a2 * c2 + a3 * c23
    # q2 margin to the nearer branch: the exact branches differ by pi, so wrap to [-pi/2, pi/2).
    psi = math.atan2(-a3 * s3, -a2 - a3 * c3)
    m2 = (q2 + psi) % math.pi - math.pi / 2.0
    dpsi = a3 * (a3 + a2 * c3) / (a2 * a2 + a3 * a3 + 2.0 * a2 * a3 * c3)
    d2 = -a2 * s2 - a3 * s23
    d3 = -a3 * s23
    dc = d5 * c234
    values = [s3, math.sin(q5), arm + d5 * s234, arm, m2]
    grads = [
        [0.0, 0.0, c3, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, math.cos(q5), 0.0],
        [0.0, d2 + dc, d3 + dc, dc, 0.0, 0.0],
        [0.0, d2, d3, 0.0, 0.0, 0.0],
        [0.0, 1.0, dpsi, 0.0, 0.0, 0.0],
    ]
    return values, grads


def margins(q, robot: RobotParams = UR10E, method: str = "exact") -> dict[str, np.ndarray]:
    """Signed distances to each singular set of ``robot``, by name, each (...,): the
    closed forms of its family (``robot.family.margins``; the UR's: :func:`ur_margins`,
    ``method`` picks the q2 curve; the Panda's: :func:`models.panda_singularities.margins`)."""
    _family_name(robot)
    return robot.family.margins(q, robot, method)


def margin_gradients(q, robot: RobotParams = UR10E, method: str = "exact"):
    """Gradient d margin / d q (..., n) of each margin of :func:`margins`, by name."""
    _family_name(robot)
    return robot.family.margin_gradients(q, robot, method)


def ur_margins(q, robot: RobotParams, method: str = "exact") -> dict[str, np.ndarray]:
    """The UR family's margins by name (module docstring), each (...,)."""
    values, _ = margins_with_gradients(q, robot, method)
    return {name: values[..., i] for i, name in enumerate(MARGIN_NAMES)}


def ur_margin_gradients(q, robot: RobotParams, method: str = "exact") -> dict[str, np.ndarray]:
    """The UR family's margin gradients by name, each (..., 6)."""
    _, grads = margins_with_gradients(q, robot, method)
    return {name: grads[..., i, :] for i, name in enumerate(MARGIN_NAMES)}


def classify(
    q,
    robot: RobotParams = UR10E,
    elbow_tol: float = BANDS["elbow"],
    wrist_tol: float = BANDS["wrist"],
    shoulder_tol: float = BANDS["shoulder"],
    model_tol: float = BANDS["shoulder"],
) -> dict[str, np.ndarray]:
    """Which singular sets ``q`` lies in, as booleans by name.

    ``elbow``: |sin q3| < elbow_tol; ``wrist``: |sin q5| < wrist_tol; ``shoulder``:
    |S| < shoulder_tol (m); ``model_only``: B within ``model_tol`` (m) of the base axis
    (the paper's q2 set) while none of the structural conditions holds; ``singular``: any
    structural one. UR family only.
    """
    _require_ur(robot, "classify")
    for name, tol in (
        ("elbow_tol", elbow_tol),
        ("wrist_tol", wrist_tol),
        ("shoulder_tol", shoulder_tol),
        ("model_tol", model_tol),
    ):
        if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0, got {tol!r}")
    m = margins(q, robot)
    out = {
        "elbow": np.abs(m["elbow"]) < elbow_tol,
        "wrist": np.abs(m["wrist"]) < wrist_tol,
        "shoulder": np.abs(m["shoulder"]) < shoulder_tol,
    }
    out["singular"] = out["elbow"] | out["wrist"] | out["shoulder"]
    out["model_only"] = (np.abs(m["shoulder_decoupled"]) < model_tol) & ~out["singular"]
    return out


def in_band(q, robot: RobotParams = UR10E) -> np.ndarray:
    """True where ``q`` is inside any evaluation band of :data:`BANDS` (UR family)."""
    return classify(q, robot)["singular"]
