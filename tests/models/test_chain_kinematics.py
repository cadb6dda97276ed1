"""The float kinematics of the control loop against ChainModel's numpy chain (itself checked
against MuJoCo in test_mjcf_arm.py), with a general TCP offset."""

import numpy as np
import pytest
from spherify.models import PANDA, UR10E
from spherify.models.arm import ur_as_arm
from spherify.models.chain import ChainModel
from spherify.models.chain_kinematics import ChainKinematics
from spherify.models.se3 import rpy_matrix


def test_pose_and_jacobian_equal_the_chain_model(rng):
    tcp = np.eye(4)
    tcp[:3, :3] = rpy_matrix(0.3, -0.2, 0.9)
    tcp[:3, 3] = (0.01, -0.02, 0.12)
    fast, ref = ChainKinematics(PANDA, tcp), ChainModel(PANDA)
    for q in rng.uniform(PANDA.q_min, PANDA.q_max, size=(100, 7)):
        p, R, J = fast.floats(q.tolist())
        T, J_ref = ref.fk_and_jacobian(q, tcp)
        assert np.abs(np.array(p) - T[:3, 3]).max() < 1e-14
        assert np.abs(np.array(R).reshape(3, 3) - T[:3, :3]).max() < 1e-14
        assert np.abs(np.array(J) - J_ref).max() < 1e-14


def test_standard_dh_tables_are_refused():
    with pytest.raises(ValueError, match="modified-DH"):
        ChainKinematics(ur_as_arm(UR10E))
