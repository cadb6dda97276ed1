"""models.families: each arm's family chosen once from its DH table, and what each family
provides against independent computations (DHModel, the closed-form margins)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from spherify import models
from spherify.models.families import FAMILIES, PandaFamily, UrFamily, family_of
from spherify.models.robots import PANDA
from tests.conftest import fd_twist_jacobian, random_configs

#: A UR-structure arm of made-up lengths (m).
MADE_UP = models.ur_robot(
    "made_up", 0.2, -0.5, -0.4, 0.15, 0.1, 0.09, qd_max=2.0, tau_max=(100, 100, 50, 20, 20, 20)
)

#: Neither structure: the Panda's table in the standard convention.
NEITHER = replace(PANDA, name="neither", modified=False)


def test_builtin_robots_get_their_family(robot):
    expected = PandaFamily if robot.name == "panda" else UrFamily
    assert type(robot.family) is expected and robot.family is family_of(robot)
    assert robot.family is robot.family  # looked up once
    assert robot.family.tasks[0] == "tcp"
    assert ("decoupled" in robot.family.tasks) == (robot.family.name == "ur")
    assert [type(f) for f in FAMILIES] == [UrFamily, PandaFamily]


def test_a_ur_structure_of_made_up_lengths_is_a_ur(rng):
    r = MADE_UP
    assert type(r.family) is UrFamily
    assert (r.d1, r.a2, r.a3, r.d4, r.d5, r.d6) == (0.2, -0.5, -0.4, 0.15, 0.1, 0.09)
    # the family's analytic IK and closed forms work on it
    dh = models.DHModel(r)
    for q0 in random_configs(rng, r, 5):
        T = dh.fk(q0)
        q = models.ik.nearest(T, r, q0 + 1e-4)
        assert q is not None and np.abs(dh.fk(q) - T).max() < 1e-9
    Q = random_configs(rng, r, 100)
    det = np.linalg.det(dh.jacobian(Q))
    m = models.singularities.margins(Q, r)
    assert np.abs(r.a2 * r.a3 * m["elbow"] * m["wrist"] * m["shoulder"] - det).max() < 1e-12


@pytest.mark.parametrize(
    "changes",
    [
        {"alpha": (math.pi / 2, 0.0, 0.0, math.pi / 2, math.pi / 2, 0.0)},  # a twist's sign
        {"a": (0.0, -0.4, -0.5, 0.0, 0.0, 0.0)},  # |a3| >= |a2|
        {"d": (0.2, 0.01, 0.0, 0.15, 0.1, 0.09)},  # a shoulder offset d2
        {"modified": True},  # the modified convention
        {"flange": np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.02], [0, 0, 0, 1.0]])},
    ],
)
def test_other_structures_have_no_family(changes):
    arm = replace(MADE_UP, **changes)
    with pytest.raises(ValueError, match="no kinematic family matches"):
        _ = arm.family


def test_a_table_of_no_family_still_has_dh_kinematics(rng):
    with pytest.raises(ValueError, match="no kinematic family matches"):
        _ = NEITHER.family
    with pytest.raises(ValueError, match="no kinematic family"):
        _ = NEITHER.d4  # the UR lengths need the UR family
    dh = models.DHModel(NEITHER)
    for q in random_configs(rng, NEITHER, 5):
        assert dh.fk(q).shape == (4, 4)
        assert np.abs(dh.jacobian(q) - fd_twist_jacobian(dh.fk, q)).max() < 1e-8


def test_family_of_rejects_other_types():
    with pytest.raises(ValueError, match="RobotParams"):
        family_of("ur10e")


def test_singular_sets_and_margins(robot, rng):
    family = robot.family
    sets = family.singular_sets(robot)
    names = [s.name for s in sets]
    assert names[:3] == ["elbow", "wrist", "shoulder"]
    assert names[3:] == (["q2_model"] if family.name == "ur" else [])
    assert all(s.band is not None for s in sets[:3]) and all(s.band is None for s in sets[3:])
    Q = random_configs(rng, robot, 50)
    m = family.margins(Q, robot)
    ref = models.singularities if family.name == "ur" else models.panda_singularities
    expected = ref.margins(Q, robot)
    assert set(m) == set(expected) and all(np.array_equal(m[k], expected[k]) for k in m)
    # the angle sets are the asin of the sin margins
    for s in sets[:2]:
        assert np.abs(s.distances(Q) - np.arcsin(m[s.name])).max() < 1e-12


def test_float_kinematics_equal_the_dh_model(robot, rng):
    tcp = np.eye(4)
    tcp[:3, :3] = models.se3.rot_x(0.2) @ models.se3.rot_z(0.5)
    tcp[:3, 3] = (0.01, 0.02, 0.1)
    kin = robot.family.float_kinematics(robot, tcp)
    dh = models.DHModel(robot)
    for q in random_configs(rng, robot, 20):
        p, R, J = kin.pose_jacobian(q.tolist())
        T, J_ref = dh.fk_and_jacobian(q, tcp)
        assert np.abs(np.array(p) - T[:3, 3]).max() < 1e-12
        assert np.abs(np.array(R).reshape(3, 3) - T[:3, :3]).max() < 1e-12
        assert np.abs(np.array(J).reshape(6, robot.dof) - J_ref).max() < 1e-12


def test_reach(robot):
    r = robot
    if r.family.name == "ur":
        assert r.reach == abs(r.a2) + abs(r.a3) + math.hypot(r.d4, r.d5) + r.d6
    else:
        links = sum(math.hypot(a, d) for a, d in zip(r.a[1:], r.d[1:]))
        assert r.reach == pytest.approx(links + 0.107, abs=1e-15)
