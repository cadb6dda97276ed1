"""models.singular_sets: every set of every arm, its distance against its own gradient
(central differences) and curvature (second differences along qd), the vectorised
distances against the per-configuration ones, and the evaluation bands."""

import math

import numpy as np
import pytest

from spherify.models.singular_sets import (
    EVALUATION_BAND_DEG,
    EVALUATION_BAND_M,
    JointAngleSet,
    SingularSet,
)
from tests.conftest import random_configs

H = 1e-6  # rad: central-difference step of the gradient


def _sets(robot):
    return robot.family.singular_sets(robot)


def _smooth(s, q, step) -> bool:
    """Whether the distance is smooth within ``step`` of ``q``: away from the kinks of the
    angle sets and the q2 wrap (|m| = pi/2), and from the zero of a non-negative set."""
    m = s.distance_and_gradient(q.tolist())[0]
    if s.unit == "rad":
        return abs(abs(m) - math.pi / 2) > 10 * step
    return abs(m) > 1e-3


def test_every_set_has_the_interface(robot):
    sets = _sets(robot)
    assert all(isinstance(s, SingularSet) for s in sets)
    assert len({s.name for s in sets}) == len(sets)
    for s in sets:
        assert s.unit in ("rad", "m") and s.n == robot.dof
        assert all(0 <= j < robot.dof for j in s.joints)
        if isinstance(s, JointAngleSet):
            assert s.joints == (s.joint,) and s.unit == "rad"
        else:
            assert s.joint is None


def test_bands(robot):
    for s in _sets(robot):
        if isinstance(s, JointAngleSet):
            assert s.band == math.radians(2.0) == math.radians(EVALUATION_BAND_DEG)
        elif s.band is not None:
            assert s.unit == "m" and s.band == 0.02 == EVALUATION_BAND_M
        else:
            assert s.name == "q2_model"  # the paper's model set is not evaluated


def test_gradient_is_the_central_difference_of_the_distance(robot, rng):
    for s in _sets(robot):
        checked = 0
        for q in random_configs(rng, robot, 40):
            if not _smooth(s, q, H):
                continue
            m, g = s.distance_and_gradient(q.tolist())
            assert len(g) == robot.dof and isinstance(m, float)
            fd = np.zeros(robot.dof)
            for j in range(robot.dof):
                e = np.zeros(robot.dof)
                e[j] = H
                fd[j] = (
                    s.distance_and_gradient((q + e).tolist())[0]
                    - s.distance_and_gradient((q - e).tolist())[0]
                ) / (2 * H)
            assert np.abs(np.array(g) - fd).max() < 1e-8, s.name
            others = [j for j in range(robot.dof) if j not in s.joints]
            assert all(g[j] == 0.0 for j in others)
            checked += 1
        assert checked >= 30


def test_curvature_is_the_second_difference_along_qd(robot, rng):
    h = 1e-4  # s
    for s in _sets(robot):
        for q in random_configs(rng, robot, 20):
            qd = rng.normal(0.0, 1.0, robot.dof)
            if not _smooth(s, q, 2 * h * np.abs(qd).max()):
                continue
            m, g = s.distance_and_gradient(q.tolist())
            c = s.curvature(q.tolist(), qd.tolist(), g)
            if c is None:  # not modelled: the barrier law brakes on the gradient alone
                continue
            ahead = s.distance_and_gradient((q + h * qd).tolist())[0]
            behind = s.distance_and_gradient((q - h * qd).tolist())[0]
            second = (ahead - 2.0 * m + behind) / h**2
            # the Panda's shoulder set differences its gradient over 1 ms itself
            tol = 1e-5 if s.name != "shoulder" or robot.name != "panda" else 5e-3
            assert abs(c - second) <= tol * max(1.0, abs(second)), (s.name, c, second)


def test_curvature_is_modelled_where_expected(robot):
    q, qd = [0.1] * robot.dof, [0.2] * robot.dof
    for s in _sets(robot):
        c = s.curvature(q, qd, s.distance_and_gradient(q)[1])
        assert (c is None) == (isinstance(s, JointAngleSet) or s.name == "q2_model"), s.name


@pytest.mark.parametrize("shape", [(30,), ()])
def test_distances_equal_the_single_configuration_ones(robot, rng, shape):
    Q = random_configs(rng, robot, math.prod(shape)).reshape(*shape, robot.dof)
    for s in _sets(robot):
        D = s.distances(Q)
        assert D.shape == shape
        expected = [s.distance_and_gradient(q)[0] for q in Q.reshape(-1, robot.dof).tolist()]
        assert np.abs(D.ravel() - expected).max() < 1e-12, s.name
