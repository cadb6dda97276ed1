"""ArmParams: the published Panda numbers, the UR conversion and input validation."""

import math

import numpy as np
import pytest
from spherify.models.arm import ARMS, PANDA, ArmParams, get_arm, ur_as_arm

from spherify import models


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


def test_ur_as_arm_copies_every_field(robot):
    arm = ur_as_arm(robot)
    assert arm.name == robot.name and not arm.modified and arm.dof == 6
    assert (arm.d, arm.a, arm.alpha) == (robot.dh_d, robot.dh_a, robot.dh_alpha)
    for key in ("q_min", "q_max", "qd_max", "qdd_max", "tau_max", "masses", "coms"):
        assert getattr(arm, key) == getattr(robot, key)
    assert np.array_equal(arm.flange_matrix, np.eye(4))


def test_get_arm_by_name():
    assert get_arm("Panda") is PANDA and ARMS == {"panda": PANDA}
    assert get_arm("ur10e") == ur_as_arm(models.UR10E)
    with pytest.raises(ValueError, match="panda"):
        get_arm("iiwa")
    with pytest.raises(ValueError, match="string"):
        get_arm(7)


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
    return ArmParams(**kwargs)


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


def test_ur_as_arm_rejects_other_types():
    with pytest.raises(ValueError, match="RobotParams"):
        ur_as_arm(PANDA)


def test_frozen():
    with pytest.raises(AttributeError):
        PANDA.d = (0.0,) * 7


@pytest.mark.parametrize("arm", [PANDA, ur_as_arm(models.UR10E)], ids=lambda a: a.name)
def test_reach_bounds_the_shoulder_to_flange_distance(arm, rng):
    # sampled distances from DH frame 1 to the flange stay below it; the Panda's largest
    # is Franka's published 855 mm reach, the bound 0.986 m
    F = models.ChainModel(arm).frames(rng.uniform(arm.q_min, arm.q_max, (20000, arm.dof)))
    distance = np.linalg.norm(F[:, -1, :3, 3] - F[:, 1, :3, 3], axis=1)
    assert distance.max() <= arm.reach < 1.25 * distance.max()
    if arm is PANDA:
        assert arm.reach == pytest.approx(0.316 + 0.0825 + math.hypot(0.0825, 0.384) + 0.195)
        assert distance.max() == pytest.approx(0.855, abs=0.01)
