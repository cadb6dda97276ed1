import numpy as np
import pytest

from spherify import models


@pytest.fixture(params=sorted(models.ROBOTS), ids=str)
def robot(request):
    return models.ROBOTS[request.param]


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_configs(rng, robot, n):
    """Uniform configurations inside the joint limits."""
    lo, hi = np.array(robot.q_min), np.array(robot.q_max)
    return rng.uniform(lo, hi, size=(n, robot.dof))
