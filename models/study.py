"""The paper's validation study, recomputed from our models (Rodriguez-Guerra et al., Sec. 4).

* Eq. 13 / Eq. 16: the coefficients of ``det J11`` on the basis {c2 s3, s2, c3^2 s2, c2 c3 s3}
  and of ``det J22`` on {c5 s6, s5}, fitted by least squares to ``numpy.linalg.det`` of the
  model's blocks over random configurations (so they are measured, not assumed);
* Tables 1-3: ``samples`` random configurations on each parametrised singular set
  (``q3_sing``: q3 in {-pi, 0, pi}; ``q5_sing``: q5 in {-pi, 0, pi}; ``q2_sing``: q2 = f(q3)
  on a random branch), every other joint uniform in its limits. Per model (Dec = the block
  Jacobian of :class:`DecoupledModel`, ROS, DH) the share with ``|det J| < DELTA0`` (the
  paper's threshold), the pairwise and all-model matches and det J statistics;
* Tables 5 / 6: the error of the ``q2 = f(q3)`` polynomials against the exact curve.

Definitions the paper does not give (it reports 0.00 % for both):

* boundary singularity: the flange within ``BOUNDARY_TOL`` (m) of the outer or inner
  sphere of its reach shell about the shoulder centre O1 (where the axes of joints 1 and 2
  meet): the arm outstretched or retracted with the wrist unable to add reach. See
  :func:`reach_limits`.
* shoulder singularity: the structural shoulder margin ``|S| < SHOULDER_TOL`` (m), with
  ``S = a2 c2 + a3 c23 + d5 s234`` (:mod:`models.singularities`); also reported at the
  evaluation band ``BANDS["shoulder"]`` (0.02 m).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .decoupled import DecoupledModel
from .dh import DHModel
from .q2_curve import q2_singular
from .robots import ROBOTS, UR10E, RobotParams
from .ros import RosModel
from .singularities import BANDS, margins

__all__ = [
    "DELTA0",
    "BOUNDARY_TOL",
    "SHOULDER_TOL",
    "POLY_TOL",
    "CASES",
    "MODELS",
    "PAPER",
    "StudyResult",
    "fit_det_j11",
    "fit_det_j22",
    "reach_limits",
    "boundary_mask",
    "singular_configs",
    "case_statistics",
    "poly_errors",
    "q2_methods",
    "run_study",
]

#: The paper's singularity threshold on |det J| (Sec. 4.2, "delta_0 < 1e-4").
DELTA0 = 1e-4
#: Distance (m) to the reach shell counted as a boundary singularity (0.1 mm, twice the
#: UR10e's +-0.05 mm repeatability).
BOUNDARY_TOL = 1e-4
#: |S| (m) counted as a structural shoulder singularity (DELTA0 read in metres).
SHOULDER_TOL = 1e-4
#: q2 error (rad) below which a fitted polynomial counts as valid (Tables 5 / 6).
POLY_TOL = 1e-3

CASES = ("q3_sing", "q5_sing", "q2_sing")
MODELS = ("dec", "ros", "dh")
_PAIRS = (("dec", "ros"), ("dec", "dh"), ("ros", "dh"))
_PI_SET = (-math.pi, 0.0, math.pi)


def _chunked(fn, Q: np.ndarray, chunk: int = 50_000) -> np.ndarray:
    """``fn`` over (N, 6) configurations in chunks (the models' frames take ~1 kB each)."""
    if Q.ndim == 1 or len(Q) <= chunk:
        return fn(Q)
    return np.concatenate([fn(Q[i : i + chunk]) for i in range(0, len(Q), chunk)])


def _pct(mask: np.ndarray) -> float:
    return 100.0 * float(np.mean(mask))


def _row(match, mean, std, mx, mn) -> dict:
    return {"match_pct": match, "mean": mean, "std": std, "max": mx, "min": mn}


#: The paper's numbers (UR10e): Eq. 13, Eq. 16 and Tables 1-3, in our result layout.
PAPER = {
    "eq13": (0.21, -0.19, 0.19, 0.19),
    "eq16": (4.5535e-17, -1.0),
    "tables": {
        "q3_sing": {
            "dec": _row(100.0, 3.33e-20, 1.30e-17, 1.35e-16, -1.05e-16),
            "ros": _row(100.0, 7.94e-20, 1.66e-17, 1.49e-16, -1.94e-16),
            "dh": _row(100.0, 2.61e-20, 1.31e-17, 1.15e-16, -1.05e-16),
            "pairs": {"dec_ros": 100.0, "dec_dh": 100.0, "ros_dh": 100.0},
            "all_pct": 100.0,
            "boundary_pct": 0.0,
        },
        "q5_sing": {
            "dec": _row(100.0, -4.08e-21, 6.43e-18, 4.66e-18, -5.30e-17),
            "ros": _row(100.0, -1.40e-20, 4.89e-18, 4.90e-17, -4.41e-17),
            "dh": _row(100.0, -3.96e-20, 4.84e-18, 3.99e-17, -4.72e-17),
            "pairs": {"dec_ros": 100.0, "dec_dh": 100.0, "ros_dh": 100.0},
            "all_pct": 100.0,
            "boundary_pct": 0.0,
        },
        "q2_sing": {
            "dec": _row(99.84, -5.08e-07, 3.51e-05, 1.01e-04, -1.01e-04),
            "ros": _row(2.71, -2.58e-04, 0.0149, 0.0418, -0.0419),
            "dh": _row(2.67, -2.57e-04, 0.0149, 0.0420, -0.0418),
            "pairs": {"dec_ros": 2.71, "dec_dh": 2.67, "ros_dh": 2.62},
            "all_pct": 2.62,
            "boundary_pct": 0.0,
            "shoulder_pct": 0.0,
        },
    },
}


@dataclass(frozen=True)
class StudyResult:
    """Everything :func:`run_study` computes; plain floats, lists and dicts (JSON-ready).

    ``determinants``: Eq. 13 / 16 fits and the Eq. 11 check; ``tables``: per case (keys of
    :data:`CASES`, plus ``q2_sing_<method>`` for the fitted curves) the output of
    :func:`case_statistics`; ``poly``: per branch ("+1", "-1") and fitted method the
    output of :func:`poly_errors`.
    """

    robot: str
    samples: int
    seed: int
    delta0: float
    determinants: dict
    tables: dict
    poly: dict

    def as_dict(self) -> dict:
        return asdict(self)


def _uniform(rng: np.random.Generator, robot: RobotParams, n: int) -> np.ndarray:
    return rng.uniform(robot.q_min, robot.q_max, size=(n, robot.dof))


def _fit(basis: np.ndarray, y: np.ndarray) -> tuple[list[float], float]:
    coef = np.linalg.lstsq(basis, y, rcond=None)[0]
    return coef.tolist(), float(np.abs(basis @ coef - y).max())


def fit_det_j11(robot: RobotParams, rng: np.random.Generator, samples: int = 2000) -> dict:
    """Eq. 13: coefficients (m^3) of ``det J11`` on {c2 s3, s2, c3^2 s2, c2 c3 s3}.

    Fitted to ``numpy.linalg.det(DecoupledModel.j11(q))`` over uniform random ``q``; the
    residual (m^3) shows the basis is complete. ``closed_form`` is the expansion of
    ``-a2 a3 s3 (a2 c2 + a3 c23)``: (-a2^2 a3, a2 a3^2, -a2 a3^2, -a2 a3^2).
    """
    Q = _uniform(rng, robot, samples)
    y = np.linalg.det(DecoupledModel(robot).j11(Q))
    s2, c2, s3, c3 = np.sin(Q[:, 1]), np.cos(Q[:, 1]), np.sin(Q[:, 2]), np.cos(Q[:, 2])
    coef, residual = _fit(np.stack([c2 * s3, s2, c3**2 * s2, c2 * c3 * s3], axis=1), y)
    a2, a3 = robot.a2, robot.a3
    return {
        "basis": ["cos q2 sin q3", "sin q2", "cos^2 q3 sin q2", "cos q2 cos q3 sin q3"],
        "fit": coef,
        "closed_form": [-a2 * a2 * a3, a2 * a3 * a3, -a2 * a3 * a3, -a2 * a3 * a3],
        "max_residual": residual,
    }


def fit_det_j22(robot: RobotParams, rng: np.random.Generator, samples: int = 2000) -> dict:
    """Eq. 16: coefficients of ``det J22`` on {c5 s6, s5} (the paper's Eq. 16 basis).

    The paper's 4.55e-17 on c5 s6 is symbolic-toolbox noise; ``closed_form`` is Eq. 17.
    """
    Q = _uniform(rng, robot, samples)
    y = np.linalg.det(DecoupledModel(robot).j22(Q))
    q5, q6 = Q[:, 4], Q[:, 5]
    coef, residual = _fit(np.stack([np.cos(q5) * np.sin(q6), np.sin(q5)], axis=1), y)
    return {
        "basis": ["cos q5 sin q6", "sin q5"],
        "fit": coef,
        "closed_form": [0.0, -1.0],
        "max_residual": residual,
    }


def _eq11_residual(robot: RobotParams, rng: np.random.Generator, samples: int = 2000) -> float:
    """max |det J - det J11 det J22| (m^3) of the block Jacobian (Eq. 11)."""
    dec = DecoupledModel(robot)
    Q = _uniform(rng, robot, samples)
    prod = np.linalg.det(dec.j11(Q)) * np.linalg.det(dec.j22(Q))
    return float(np.abs(np.linalg.det(dec.jacobian(Q)) - prod).max())


def reach_limits(robot: RobotParams, grid: int = 2**16 + 1) -> tuple[float, float]:
    """Inner and outer radius (m) of the flange's reach shell about the shoulder centre O1.

    ``|p_E - O1|`` depends on q3, q4, q5 only: with ``L = |a2 + a3 e^{i q3}|`` (elbow),
    ``m = sqrt(d5^2 + d6^2 s5^2)`` (wrist, in the arm plane, turned freely by q4) and
    ``h = d4 + d6 c5`` (normal to the arm plane), ``|p_E - O1|^2`` spans
    ``[(L - m)^2 + h^2, (L + m)^2 + h^2]``. Extremes over q3 in closed form, over q5 on a
    grid of ``grid`` points.
    """
    a2, a3, d5, d6 = abs(robot.a2), abs(robot.a3), robot.d5, robot.d6
    q5 = np.linspace(-math.pi, math.pi, grid)
    m = np.sqrt(d5 * d5 + (d6 * np.sin(q5)) ** 2)
    h = robot.d4 + d6 * np.cos(q5)
    l_min, l_max = abs(a2 - a3), a2 + a3
    inner = np.sqrt(((np.clip(m, l_min, l_max) - m) ** 2 + h * h).min())
    outer = np.sqrt(((l_max + m) ** 2 + h * h).max())
    return float(inner), float(outer)


def boundary_mask(Q: np.ndarray, robot: RobotParams, tol: float = BOUNDARY_TOL) -> np.ndarray:
    """True where the flange is within ``tol`` (m) of the reach shell (:func:`reach_limits`)."""
    inner, outer = reach_limits(robot)
    fk = DHModel(robot).fk
    p = _chunked(lambda q: fk(q)[..., :3, 3], np.asarray(Q, dtype=float))
    r = np.linalg.norm(p - np.array([0.0, 0.0, robot.d1]), axis=-1)
    return (r >= outer - tol) | (r <= inner + tol)


def singular_configs(
    case: str,
    n: int,
    rng: np.random.Generator,
    robot: RobotParams = UR10E,
    q2_method: str = "exact",
) -> np.ndarray:
    """``n`` random configurations (n, 6) on a parametrised singular set (Eqs. 14, 15, 18).

    The free joints are uniform in the joint limits. ``q2_sing`` draws the branch of
    ``q2 = f(q3)`` at random; the same ``rng`` state gives the same q3 and branches for
    every ``q2_method``, so the curves are compared on paired samples.
    """
    if case not in CASES:
        raise ValueError(f"case must be one of {CASES}, got {case!r}")
    Q = _uniform(rng, robot, n)
    if case == "q3_sing":
        Q[:, 2] = rng.choice(_PI_SET, n)
    elif case == "q5_sing":
        Q[:, 4] = rng.choice(_PI_SET, n)
    else:
        positive = rng.random(n) < 0.5
        q3 = Q[:, 2]
        Q[:, 1] = np.where(
            positive,
            q2_singular(q3, +1, q2_method, robot),
            q2_singular(q3, -1, q2_method, robot),
        )
    return Q


def case_statistics(Q: np.ndarray, robot: RobotParams, delta0: float = DELTA0) -> dict:
    """Table 1-3 entries for configurations ``Q`` (N, 6).

    Per model (``dec``, ``ros``, ``dh``): ``match_pct``, the share (%) with
    ``|det J| < delta0``, and ``mean``, ``std`` (population), ``max``, ``min`` of det J
    (Dec: the block Jacobian of (p_B, orientation), m^3; ROS, DH: the flange Jacobian, m^3).
    ``pairs``: both models singular (%); ``all_pct``: all three; ``boundary_pct``,
    ``shoulder_pct`` (|S| < SHOULDER_TOL) and ``shoulder_band_pct`` (|S| < 0.02 m): see the
    module docstring.
    """
    kinematics = {"dec": DecoupledModel(robot), "ros": RosModel(robot), "dh": DHModel(robot)}
    out: dict = {}
    singular = {}
    for key, model in kinematics.items():
        det = _chunked(lambda q, m=model: np.linalg.det(m.jacobian(q)), Q)
        singular[key] = np.abs(det) < delta0
        out[key] = _row(
            _pct(singular[key]),
            float(det.mean()),
            float(det.std()),
            float(det.max()),
            float(det.min()),
        )
    out["pairs"] = {f"{a}_{b}": _pct(singular[a] & singular[b]) for a, b in _PAIRS}
    out["all_pct"] = _pct(singular["dec"] & singular["ros"] & singular["dh"])
    out["boundary_pct"] = _pct(boundary_mask(Q, robot))
    shoulder = np.abs(margins(Q, robot)["shoulder"])
    out["shoulder_pct"] = _pct(shoulder < SHOULDER_TOL)
    out["shoulder_band_pct"] = _pct(shoulder < BANDS["shoulder"])
    return out


def poly_errors(
    robot: RobotParams,
    method: str,
    branch: int,
    grid: int = 2**16 + 1,
    tol: float = POLY_TOL,
) -> dict:
    """Error of a fitted ``q2 = f(q3)`` (Tables 5 / 6 or our refit) against the exact curve.

    Over ``grid`` points of q3 in [-pi, pi]: ``max_err_rad`` and where it occurs
    (``argmax_q3``, rad); ``valid_q3``, the interval around q3 = 0 where the error stays
    below ``tol`` (rad); ``valid_pct``, the share of [-pi, pi] where it does.
    """
    q3 = np.linspace(-math.pi, math.pi, grid)
    err = np.abs(q2_singular(q3, branch, method, robot) - q2_singular(q3, branch, "exact", robot))
    ok = err < tol
    centre = grid // 2
    bad_left = np.flatnonzero(~ok[:centre])
    bad_right = np.flatnonzero(~ok[centre:])
    lo = q3[bad_left[-1] + 1] if bad_left.size else q3[0]
    hi = q3[centre + bad_right[0] - 1] if bad_right.size else q3[-1]
    i = int(np.argmax(err))
    return {
        "max_err_rad": float(err[i]),
        "argmax_q3": float(q3[i]),
        "valid_q3": [float(lo), float(hi)],
        "valid_pct": _pct(ok),
    }


def q2_methods(robot: RobotParams) -> tuple[str, ...]:
    """The fitted q2 curves available for ``robot``: our refit (built-in robots) and the
    paper's polynomial (UR10e only)."""
    methods = ("refit",) if robot.name in ROBOTS else ()
    return methods + (("paper",) if robot.name == UR10E.name else ())


def run_study(robot: RobotParams = UR10E, samples: int = 10_000, seed: int = 0) -> StudyResult:
    """The whole study (Eqs. 11, 13, 16; Tables 1-3, 5, 6) for ``robot``.

    ``samples`` configurations per case; ``seed`` makes it reproducible. The q2 case is
    run with the exact curve (``tables["q2_sing"]``) and with each fitted curve of
    :func:`q2_methods` on the same samples (``tables["q2_sing_<method>"]``).
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples must be a positive integer, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    seeds = np.random.SeedSequence(seed).spawn(len(CASES) + 3)
    fits = [np.random.default_rng(s) for s in seeds[len(CASES) :]]
    determinants = {
        "eq13": fit_det_j11(robot, fits[0]),
        "eq16": fit_det_j22(robot, fits[1]),
        "eq11_max_residual": _eq11_residual(robot, fits[2]),
    }
    tables = {}
    for case, case_seed in zip(CASES, seeds):
        Q = singular_configs(case, samples, np.random.default_rng(case_seed), robot)
        tables[case] = case_statistics(Q, robot)
    methods = q2_methods(robot)
    for method in methods:
        rng = np.random.default_rng(seeds[CASES.index("q2_sing")])
        Q = singular_configs("q2_sing", samples, rng, robot, q2_method=method)
        tables[f"q2_sing_{method}"] = case_statistics(Q, robot)
    poly = {
        f"{branch:+d}": {m: poly_errors(robot, m, branch) for m in methods} for branch in (1, -1)
    }
    return StudyResult(robot.name, int(samples), int(seed), DELTA0, determinants, tables, poly)
