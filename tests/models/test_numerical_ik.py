"""Numerical IK (models.numerical_ik) of the Panda and a UR: poses of random configurations,
solved back and checked by FK."""

import math

import numpy as np
import pytest

from spherify.models import PANDA, UR10E, panda_singularities
from spherify.models.dh import DHModel
from spherify.models.numerical_ik import solve_nearest

CHAIN = DHModel(PANDA)
READY = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])


def test_poses_of_random_configurations_are_solved_inside_the_limits():
    rng = np.random.default_rng(3)
    lo, hi = np.array(PANDA.q_min), np.array(PANDA.q_max)
    tcp = np.eye(4)
    tcp[2, 3] = 0.1
    for _ in range(20):
        # Goals 0.2 rad inside the limits (where every solution lies on a limit, the
        # projected iteration converges slowly and may give up).
        q_goal = np.clip(READY + rng.normal(0.0, 0.5, 7), lo + 0.2, hi - 0.2)
        T = CHAIN.fk(q_goal) @ tcp
        q = solve_nearest(T, PANDA, READY, tcp=tcp)
        assert q is not None
        assert np.abs(CHAIN.fk(q) @ tcp - T).max() < 1e-9
        assert np.all(q >= lo) and np.all(q <= hi)


def test_the_solution_stays_near_the_reference_on_the_self_motion():
    """The pose of the reference itself comes back as the reference; a pose reached by a
    small joint offset comes back within that offset's size."""
    T = CHAIN.fk(READY)
    assert np.abs(solve_nearest(T, PANDA, READY) - READY).max() < 1e-9
    q_goal = READY + np.array([0.05, -0.04, 0.03, 0.05, -0.02, 0.04, 0.03])
    q = solve_nearest(CHAIN.fk(q_goal), PANDA, READY)
    assert np.linalg.norm(q - READY) <= np.linalg.norm(q_goal - READY) + 1e-6


def test_accept_rejects_solutions_and_unreachable_poses_give_none():
    T = CHAIN.fk(READY)
    far = T.copy()
    far[:3, 3] = (2.0, 0.0, 0.5)  # beyond the reach (about 1.2 m from the shoulder)
    assert solve_nearest(far, PANDA, READY, seeds=2) is None
    # A wrist-singular goal (q6 = pi; off the planar postures, where the self-motion keeps
    # q6 = pi to first order): the accept test forces a solution off the set.
    q_sing = np.array([0.0, -0.5, 0.8, -1.8, 0.9, math.pi, 0.3])

    def off_the_wrist_set(q):
        return abs(panda_singularities.margins(q)["wrist"]) > math.sin(math.radians(5.0))

    q = solve_nearest(CHAIN.fk(q_sing), PANDA, q_sing, accept=off_the_wrist_set, seeds=20)
    assert q is not None and off_the_wrist_set(q)
    assert np.abs(CHAIN.fk(q) - CHAIN.fk(q_sing)).max() < 1e-9


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"arm": "panda"}, "arm must be a RobotParams"),
        ({"pose": np.eye(3)}, "pose"),
        ({"q_ref": np.zeros(6)}, "q_ref"),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    args = {"pose": CHAIN.fk(READY), "arm": PANDA, "q_ref": READY, **kwargs}
    with pytest.raises(ValueError, match=match):
        solve_nearest(args["pose"], args["arm"], args["q_ref"])


def test_standard_dh_arms_are_solved_too():
    """A UR through its family's float kinematics (numerical, not the analytic IK)."""
    dh = DHModel(UR10E)
    q_goal = np.array([0.3, -1.2, 1.5, -0.8, 1.1, 0.4])
    q = solve_nearest(dh.fk(q_goal), UR10E, q_goal + 0.05)
    assert q is not None and np.abs(dh.fk(q) - dh.fk(q_goal)).max() < 1e-9
