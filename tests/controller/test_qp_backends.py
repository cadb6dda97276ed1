"""Every QP backend against an independent solver (scipy's SLSQP) on random problems, and
failure reported as None."""

import numpy as np
import pytest
from scipy.optimize import minimize

from spherify.controller.qp import backend_available, make_backend
from spherify.controller.qp.base import INF

BACKENDS = ["daqp", "osqp", "qpsolvers"] + (["proxqp"] if backend_available("proxqp") else [])


def _slsqp(H, f, G, h, lb, ub):
    on = h < INF
    cons = [{"type": "ineq", "fun": lambda x: h[on] - G[on] @ x, "jac": lambda x: -G[on]}]
    res = minimize(
        lambda x: 0.5 * x @ H @ x + f @ x,
        np.zeros(len(f)),
        jac=lambda x: H @ x + f,
        bounds=list(zip(lb, ub)),
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    return res.x


@pytest.mark.parametrize("name", BACKENDS)
def test_backends_solve_random_qps(name):
    rng = np.random.default_rng(7)
    backend = make_backend(name, 6, 4)
    for _ in range(100):
        J = rng.standard_normal((6, 6))
        H = J.T @ J + 1e-3 * np.eye(6)
        f = rng.standard_normal(6)
        G = rng.standard_normal((4, 6))
        h = np.abs(rng.standard_normal(4))
        h[rng.integers(4)] = INF
        lb, ub = -np.ones(6), np.ones(6)
        x = backend.solve(H, f, G, h, lb, ub)
        assert x is not None
        on = h < INF
        assert (G[on] @ x - h[on]).max() < 1e-6 and (lb - x).max() < 1e-6 and (x - ub).max() < 1e-6
        ref = _slsqp(H, f, G, h, lb, ub)
        obj_x, obj_ref = 0.5 * x @ H @ x + f @ x, 0.5 * ref @ H @ ref + f @ ref
        assert obj_x <= obj_ref + 1e-6 * (1 + abs(obj_ref))


@pytest.mark.parametrize("name", BACKENDS)
def test_infeasible_problem_returns_none(name):
    backend = make_backend(name, 6, 4)
    G = np.zeros((4, 6))
    G[0, 0], G[1, 0] = 1.0, -1.0
    h = np.array([-0.5, -0.5, INF, INF])  # x0 <= -0.5 and x0 >= 0.5
    x = backend.solve(np.eye(6), np.zeros(6), G, h, -np.ones(6), np.ones(6))
    assert x is None


def test_unknown_backend():
    with pytest.raises(ValueError, match="daqp"):
        make_backend("cplex", 6, 4)
    with pytest.raises(ValueError, match="qpsolvers"):
        make_backend("qpsolvers", 6, 4, qpsolvers_solver="nonexistent")
