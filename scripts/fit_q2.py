"""Fit the degree-33 ``q2 = f(q3)`` polynomials (our "refit") and store them.

Least squares on 20,001 uniform samples of the exact curve over q3 in [-pi, pi], in the
Chebyshev basis of ``x = q3 / pi`` (double precision; a monomial basis of degree 33 over
[-pi, pi] has a condition number near 1e16). Writes ``models/data/q2_refit.json``.

    python scripts/fit_q2.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from spherify.models.q2_curve import q2_singular
from spherify.models.robots import ROBOTS

DEGREE = 33
SAMPLES = 20_001
OUT = Path(__file__).resolve().parents[1] / "models" / "data" / "q2_refit.json"


def fit(robot, branch: int) -> np.ndarray:
    q3 = np.linspace(-math.pi, math.pi, SAMPLES)
    target = q2_singular(q3, branch, "exact", robot)
    return np.polynomial.chebyshev.chebfit(q3 / math.pi, target, DEGREE)


def main() -> None:
    table = {
        "degree": DEGREE,
        "samples": SAMPLES,
        "basis": "chebyshev, x = q3 / pi",
        "robots": {
            name: {str(b): fit(robot, b).tolist() for b in (1, -1)}
            for name, robot in ROBOTS.items()
        },
    }
    OUT.write_text(json.dumps(table, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
