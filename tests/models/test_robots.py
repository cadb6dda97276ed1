import math

import numpy as np
import pytest

from spherify import models


def test_get_robot_by_name_and_constants():
    assert models.get_robot("ur10e") is models.UR10E
    assert models.get_robot("UR5e") is models.UR5E
    assert models.get_robot("ur-16e") is models.UR16E
    assert set(models.ROBOTS) == {"ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30"}


def test_unknown_robot_lists_known_ones():
    with pytest.raises(ValueError, match="ur10e"):
        models.get_robot("ur11")
    with pytest.raises(ValueError):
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


def test_limits_are_overridable_and_validated():
    r = models.UR10E.with_limits(qdd_max=10.0, qd_max=[1, 1, 1, 2, 2, 2])
    assert r.qdd_max == (10.0,) * 6 and r.qd_max[3] == 2.0
    assert models.UR10E.qdd_max == (5.0,) * 6  # the original is untouched (frozen)
    with pytest.raises(ValueError, match="qdd_max"):
        models.UR10E.with_limits(qdd_max=-1.0)
    with pytest.raises(ValueError, match="q_min"):
        models.UR10E.with_limits(q_min=[0] * 6, q_max=[0] * 6)
