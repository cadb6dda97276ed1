import numpy as np
import pytest

from spherify import models

#: The built-in UR-family arms (the ``ur_robot`` fixture's).
UR_NAMES = sorted(name for name, r in models.ROBOTS.items() if r.family.name == "ur")


@pytest.fixture(params=sorted(models.ROBOTS), ids=str)
def robot(request):
    """Every built-in arm: ur3e ur5e ur10e ur16e ur20 ur30 panda."""
    return models.ROBOTS[request.param]


@pytest.fixture(params=UR_NAMES, ids=str)
def ur_robot(request):
    """Every built-in UR-family arm, for the tests of UR-only closed forms."""
    return models.ROBOTS[request.param]


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_configs(rng, robot, n):
    """Uniform configurations inside the joint limits."""
    lo, hi = np.array(robot.q_min), np.array(robot.q_max)
    return rng.uniform(lo, hi, size=(n, robot.dof))


def fd_twist_jacobian(pose_fn, q, h=1e-6):
    """Central differences of a pose map: columns [dp; w] with w from dR R^T."""
    J = np.zeros((6, q.size))
    R0 = pose_fn(q)[:3, :3]
    for j in range(q.size):
        e = np.zeros_like(q)
        e[j] = h
        Tp, Tm = pose_fn(q + e), pose_fn(q - e)
        J[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ R0.T
        J[3:, j] = [W[2, 1], W[0, 2], W[1, 0]]
    return J


def fd_grad(f, q, h=1e-6):
    """Central differences of a scalar function of q."""
    return np.array([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(q.size)])
