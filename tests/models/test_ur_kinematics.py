"""The hot-path closed-form kinematics against models (DH chain and decoupled model)."""

import numpy as np

from spherify import models
from spherify.models.se3 import rot_x, rot_z
from spherify.models.ur_kinematics import UrKinematics
from tests.conftest import random_configs


def test_matches_models_for_every_robot(ur_robot, rng):
    robot = ur_robot
    tool = np.eye(4)
    tool[:3, :3] = rot_x(0.3) @ rot_z(-0.7)
    tool[:3, 3] = [0.01, -0.02, 0.17]
    dh, dec = models.DHModel(robot), models.DecoupledModel(robot)
    for T_tool in (np.eye(4), tool):
        kin = UrKinematics(robot, T_tool)
        for q in random_configs(rng, robot, 100):
            s = kin.evaluate(q)
            T = dh.fk(q) @ T_tool
            assert np.abs(s.p - T[:3, 3]).max() < 1e-12
            assert np.abs(s.R - T[:3, :3]).max() < 1e-12
            Jf = dh.jacobian(q)
            offset = T[:3, 3] - dh.fk(q)[:3, 3]
            J_tcp = Jf.copy()
            J_tcp[:3] = Jf[:3] + np.cross(Jf[3:].T, offset).T
            assert np.abs(s.J - J_tcp).max() < 1e-12
            assert np.abs(s.B - dec.wrist_point(q)).max() < 1e-12
            assert np.abs(s.J_dec - dec.jacobian(q)).max() < 1e-12
            assert kin.evaluate(q, with_decoupled=False).J_dec is None
