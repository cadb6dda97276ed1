"""Panda-family behaviour: the null-space posture task (the TCP from the DH model holds
while the joints self-move), set_posture, and the arguments a 7-joint arm rejects."""

import math

import numpy as np
import pytest

from spherify import controller, models
from tests.controller.helpers import READY, fk, run_open_loop

PANDA = models.PANDA


def test_dh_model_is_the_panda_chain():
    """The reference the tests use: DHModel's (6, 7) Jacobian is the FK's central
    differences (position rows; the rotation rows by the skew part of dR R^T)."""
    dh = models.DHModel(PANDA)
    q, h = READY + 0.1, 1e-6
    J = dh.jacobian(q)
    assert J.shape == (6, 7)
    for j, e in enumerate(np.eye(7)):
        Tp, Tm = dh.fk(q + h * e), dh.fk(q - h * e)
        np.testing.assert_allclose(J[:3, j], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-8)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ dh.fk(q)[:3, :3].T
        np.testing.assert_allclose(J[3:, j], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)


def test_posture_task_moves_in_the_null_space_only():
    """Target = the current TCP pose, posture elsewhere on the self-motion: the joints move
    toward the posture while the TCP (DH FK) stays put."""
    target = fk(PANDA, READY)
    posture = READY + np.array([0.5, 0.0, -0.4, 0.0, 0.3, 0.0, 0.0])
    qs, qds, _, ctl = run_open_loop(
        PANDA, READY, target, 3.0, posture=posture, posture_gain=2.0, posture_weight=0.1
    )
    assert ctl.posture_task is not None
    # The command is a self-motion: the TCP twist it makes is a small fraction of it (the
    # rest corrects the drift of the Euler steps along the curved self-motion).
    J = models.DHModel(PANDA).jacobian(qs[:-1])
    twist = np.einsum("kij,kj->ki", J, qds)
    speed = np.linalg.norm(qds, axis=-1)
    moving = speed > 0.05
    assert moving.any()
    assert (np.linalg.norm(twist, axis=-1)[moving] < 0.01 * speed[moving]).all()
    drift = np.linalg.norm(fk(PANDA, qs)[:, :3, 3] - target[:3, 3], axis=-1).max()
    assert drift < 1e-4
    # The self-motion is one-dimensional: the posture is approached, not reached.
    assert np.linalg.norm(qs[-1] - posture) < np.linalg.norm(READY - posture) - 0.1
    # Without the posture task the joints stay where they are.
    qs0, _, _, _ = run_open_loop(PANDA, READY, target, 1.0, posture_weight=0.0)
    assert np.abs(qs0[-1] - READY).max() < 1e-6


def test_null_vector_spans_the_jacobians_null_space(rng):
    ctl = controller.SingularityAwareController(PANDA)
    for q in READY + rng.uniform(-0.5, 0.5, (20, 7)):
        J = models.DHModel(PANDA).jacobian(q)
        n = ctl.posture_task.null_vector(J)
        assert abs(np.linalg.norm(n) - 1.0) < 1e-12
        assert np.abs(J @ n).max() < 1e-12 * np.abs(J).max() * 10
        # The same line as the last right singular vector of J.
        v = np.linalg.svd(J)[2][-1]
        assert abs(abs(n @ v) - 1.0) < 1e-9


def test_set_posture_pulls_toward_the_new_rest():
    target = fk(PANDA, READY)
    posture = READY + np.array([0.5, 0.0, -0.4, 0.0, 0.3, 0.0, 0.0])
    ctl = controller.SingularityAwareController(PANDA, posture_weight=0.1)
    ctl.set_posture(posture)
    q = READY.copy()
    for _ in range(1000):
        q = q + ctl.step(q, target) * 0.002
    assert np.linalg.norm(q - posture) < np.linalg.norm(READY - posture) - 0.1
    assert np.linalg.norm(fk(PANDA, q)[:3, 3] - target[:3, 3]) < 1e-4
    ctl.reset()  # back to the posture of the first step after the reset: q stays
    q1 = q.copy()
    for _ in range(200):
        q1 = q1 + ctl.step(q1, fk(PANDA, q)) * 0.002
    assert np.abs(q1 - q).max() < 1e-6
    with pytest.raises(ValueError, match=r"posture must have shape \(7,\)"):
        ctl.set_posture(np.zeros(6))
    with pytest.raises(ValueError, match="posture is outside the joint limits"):
        ctl.set_posture(np.zeros(7))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"config": controller.ControllerConfig(task="decoupled")}, "config.task"),
        (
            {
                "config": controller.ControllerConfig(
                    barriers=controller.BarrierConfig(q2_model=True)
                )
            },
            "q2_model",
        ),
        ({"posture": np.zeros(6)}, r"posture must have shape \(7,\)"),
        ({"posture": np.zeros(7)}, "posture is outside the joint limits"),
        ({"posture_gain": -1.0}, "posture_gain"),
        ({"posture_weight": math.nan}, "posture_weight"),
    ],
)
def test_constructor_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        controller.SingularityAwareController(PANDA, 0.002, **kwargs)
