"""ChainModel: equal to models.DHModel for the URs; the Panda against independent checks."""

import numpy as np
import pytest
from spherify.models.arm import PANDA, ur_as_arm
from spherify.models.chain import ChainModel
from spherify.models.se3 import rot_x, rot_z

from spherify import models
from tests.conftest import random_configs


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


def _craig_fk(q):
    """Panda flange by explicit products Rx(alpha) Tx(a) Rz(q) Tz(d) of 4 x 4 matrices."""

    def hom(R=None, p=(0, 0, 0)):
        T = np.eye(4)
        T[:3, :3] = np.eye(3) if R is None else R
        T[:3, 3] = p
        return T

    T = np.eye(4)
    for qi, a, d, al in zip(q, PANDA.a, PANDA.d, PANDA.alpha):
        T = T @ hom(rot_x(al)) @ hom(p=(a, 0, 0)) @ hom(rot_z(qi)) @ hom(p=(0, 0, d))
    return T @ hom(p=(0, 0, 0.107))


def test_ur_chain_equals_dh_model(robot, rng):
    Q = random_configs(rng, robot, 300)
    chain, dh = ChainModel(ur_as_arm(robot)), models.DHModel(robot)
    assert np.abs(chain.fk(Q) - dh.fk(Q)).max() < 1e-12
    assert np.abs(chain.jacobian(Q) - dh.jacobian(Q)).max() < 1e-12
    assert np.abs(chain.frames(Q)[:, :-1] - dh.frames(Q)).max() < 1e-12


def test_panda_zero_pose():
    # Franka's zero pose: arm straight up, flange at x = 0.088 (a7), z = 0.333 + 0.316 + 0.384
    # - 0.107 = 0.926 m, flange z pointing down.
    T = ChainModel(PANDA).fk(np.zeros(7))
    assert np.allclose(T[:3, 3], [0.088, 0.0, 0.926], atol=1e-15)
    assert np.allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-15)


def test_panda_fk_matches_explicit_products(rng):
    Q = random_configs(rng, PANDA, 50)
    T = ChainModel(PANDA).fk(Q)
    assert np.abs(T - np.array([_craig_fk(q) for q in Q])).max() < 1e-14


def test_panda_jacobian_matches_finite_differences(rng):
    chain = ChainModel(PANDA)
    for q in random_configs(rng, PANDA, 20):
        assert np.abs(chain.jacobian(q) - fd_twist_jacobian(chain.fk, q)).max() < 1e-8


def test_panda_axis_frames_carry_the_joint_axes(rng):
    # Modified DH: joint i turns about z of frame i, so rotating q_i leaves that frame's z fixed.
    chain = ChainModel(PANDA)
    q = random_configs(rng, PANDA, 1)[0]
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = 0.3
        A0, A1 = chain.axis_frames(q)[i], chain.axis_frames(q + dq)[i]
        assert np.allclose(A0[:3, 2:], A1[:3, 2:], atol=1e-14)


def test_batch_equals_single(rng):
    chain = ChainModel(PANDA)
    Q = random_configs(rng, PANDA, 5)
    J = chain.jacobian(Q)
    for q, Jq in zip(Q, J):
        assert np.array_equal(chain.jacobian(q), Jq)


def test_input_validation():
    with pytest.raises(ValueError, match="ArmParams"):
        ChainModel(models.UR10E)
    chain = ChainModel(PANDA)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        chain.fk(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        chain.jacobian(np.full(7, np.nan))
