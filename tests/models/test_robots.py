"""RobotParams: the published numbers (UR's and Franka's), ur_robot, limits and validation."""

import math

import numpy as np
import pytest

from spherify import models
from spherify.models.robots import PANDA, ROBOTS, UR_ALPHA, RobotParams, get_robot
from tests.conftest import random_configs


def test_get_robot_by_name_and_constants():
    assert models.get_robot("ur10e") is models.UR10E
    assert models.get_robot("UR5e") is models.UR5E
    assert models.get_robot("ur-16e") is models.UR16E
    assert get_robot("Panda") is PANDA
    assert set(ROBOTS) == {"ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30", "panda"}
    assert all(ROBOTS[name].name == name for name in ROBOTS)


def test_unknown_robot_lists_known_ones():
    with pytest.raises(ValueError, match="ur10e"):
        models.get_robot("ur11")
    with pytest.raises(ValueError, match="panda"):
        get_robot("iiwa")
    with pytest.raises(ValueError, match="string"):
        models.get_robot(10)


def test_ur10e_numbers_from_design():
    r = models.UR10E
    assert (r.d1, r.a2, r.a3, r.d4, r.d5, r.d6) == (
        0.1807,
        -0.6127,
        -0.57155,
        0.17415,
        0.11985,
        0.11655,
    )
    assert np.allclose(np.degrees(r.qd_max), [120, 120, 180, 180, 180, 180])
    assert r.tau_max == (330, 330, 150, 54, 54, 54)
    assert r.masses == (7.369, 13.051, 3.989, 2.1, 1.98, 0.615)
    assert math.isclose(r.wrist_radius, 0.16718, abs_tol=1e-5)
    assert r.q_max[2] == pytest.approx(math.pi) and r.q_max[0] == pytest.approx(2 * math.pi)


def test_panda_numbers_from_franka_docs():
    h = math.pi / 2
    assert PANDA.dof == 7 and PANDA.modified
    assert PANDA.a == (0, 0, 0, 0.0825, -0.0825, 0, 0.088)
    assert PANDA.d == (0.333, 0, 0.316, 0, 0.384, 0, 0)
    assert PANDA.alpha == (0, -h, h, h, -h, h, h)
    assert np.array_equal(PANDA.flange_matrix[:3, 3], [0, 0, 0.107])
    assert np.array_equal(PANDA.flange_matrix[:3, :3], np.eye(3))
    assert PANDA.q_max == (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
    assert PANDA.q_min == (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
    assert PANDA.qd_max == (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
    assert PANDA.qdd_max == (15, 7.5, 10, 12.5, 15, 20, 20)
    assert PANDA.tau_max == (87, 87, 87, 87, 12, 12, 12)
    assert len(PANDA.masses) == 7 and np.shape(PANDA.coms) == (7, 3)
    assert math.isclose(sum(PANDA.masses), 16.06, abs_tol=0.01)  # Gaz et al. 2019, links 1-7


def test_ur_robot_builds_the_ur_dh_table(ur_robot):
    r = ur_robot
    assert not r.modified and r.dof == 6
    assert r.d == (r.d1, 0.0, 0.0, r.d4, r.d5, r.d6)
    assert r.a == (0.0, r.a2, r.a3, 0.0, 0.0, 0.0)
    assert r.alpha == UR_ALPHA == (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
    assert np.array_equal(r.flange_matrix, np.eye(4))
    assert r.q_min == tuple(-v for v in r.q_max) and len(r.masses) == 6
    copy = models.ur_robot(
        r.name, r.d1, r.a2, r.a3, r.d4, r.d5, r.d6, qd_max=r.qd_max, tau_max=r.tau_max,
        masses=r.masses, coms=r.coms,
    )  # fmt: skip
    assert copy == r


def test_ur_lengths_exist_for_the_ur_family_only():
    for key in ("d1", "a2", "a3", "d4", "d5", "d6", "wrist_radius"):
        with pytest.raises(ValueError, match="not a UR-structure arm"):
            getattr(PANDA, key)


def test_limits_are_overridable_and_validated():
    r = models.UR10E.with_limits(qdd_max=10.0, qd_max=[1, 1, 1, 2, 2, 2])
    assert r.qdd_max == (10.0,) * 6 and r.qd_max[3] == 2.0
    assert models.UR10E.qdd_max == (5.0,) * 6  # the original is untouched (frozen)
    with pytest.raises(ValueError, match="qdd_max"):
        models.UR10E.with_limits(qdd_max=-1.0)
    with pytest.raises(ValueError, match="q_min"):
        models.UR10E.with_limits(q_min=[0] * 6, q_max=[0] * 6)


def _table(**changes):
    kwargs = dict(
        name="toy",
        modified=False,
        d=(0.1, 0.0),
        a=(0.0, 0.2),
        alpha=(math.pi / 2, 0.0),
        q_min=-3.0,
        q_max=3.0,
        qd_max=(1.0, 2.0),
        tau_max=10.0,
    )
    kwargs.update(changes)
    return RobotParams(**kwargs)


def test_defaults_and_broadcast():
    arm = _table()
    assert arm.dof == 2 and arm.q_min == (-3.0, -3.0) and arm.tau_max == (10.0, 10.0)
    assert arm.qdd_max == (models.robots.DEFAULT_QDD_MAX,) * 2
    assert arm.masses is None and arm.coms is None


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"a": (0.0, 0.2, 0.3)}, "a must have 2 entries"),
        ({"d": (0.1, math.nan)}, "d must be finite"),
        ({"q_min": 3.0}, "q_min must be below q_max"),
        ({"qd_max": (1.0, 0.0)}, "qd_max must be positive"),
        ({"qdd_max": -1.0}, "qdd_max must be positive"),
        ({"modified": 1}, "modified must be a bool"),
        ({"name": ""}, "name"),
        ({"flange": np.diag([1.0, 1.0, -1.0, 1.0])}, "flange"),
        ({"flange": np.eye(3)}, "flange"),
        ({"masses": (1.0, -1.0)}, "masses must be positive"),
        ({"coms": ((0, 0, 0),)}, "coms must be finite with shape"),
    ],
)
def test_validation_errors(changes, match):
    with pytest.raises(ValueError, match=match):
        _table(**changes)


def test_frozen():
    with pytest.raises(AttributeError):
        PANDA.d = (0.0,) * 7


def test_reach_bounds_the_shoulder_to_flange_distance(robot, rng):
    # sampled distances from DH frame 1 to the flange stay below it; the Panda's largest
    # is Franka's published 855 mm reach, the bound 0.986 m
    F = models.DHModel(robot).frames(random_configs(rng, robot, 20000))
    distance = np.linalg.norm(F[:, -1, :3, 3] - F[:, 1, :3, 3], axis=1)
    assert distance.max() <= robot.reach < 1.25 * distance.max()
    if robot is PANDA:
        assert robot.reach == pytest.approx(0.316 + 0.0825 + math.hypot(0.0825, 0.384) + 0.195)
        assert distance.max() == pytest.approx(0.855, abs=0.01)
    else:
        r = robot
        assert r.reach == abs(r.a2) + abs(r.a3) + math.hypot(r.d4, r.d5) + r.d6
