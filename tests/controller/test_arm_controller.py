"""ArmController on the Panda: tracking, null-space posture, barriers, limits, bad input.

References: the TCP from ChainModel's DH chain, the band distances from the closed forms
of models.panda_singularities (sympy-checked), Jacobians by finite differences.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from spherify.models import PANDA, get_arm, panda_singularities
from spherify.models.chain import ChainModel

from spherify import controller

from .helpers import assert_hard_limits

DT = 0.002
READY = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])
CHAIN = ChainModel(PANDA)
STRETCHED = panda_singularities.elbow_angles(PANDA)[0]


def run(q0, target, seconds, qd0=None, config=None, **kwargs):
    """Integrate q += qd dt with the controller; (q trajectory, qd trajectory, controller)."""
    ctl = controller.ArmController(PANDA, DT, config, **kwargs)
    if qd0 is not None:
        ctl.reset(qd0)
    q = np.array(q0, dtype=float)
    qs, qds = [q.copy()], []
    for _ in range(int(round(seconds / DT))):
        qd = ctl.step(q, target)
        q = q + qd * DT
        qs.append(q.copy())
        qds.append(qd)
    return np.array(qs), np.array(qds), ctl


def band_distances(qs):
    """Minimum elbow and wrist angle (deg) and shoulder factor (m) over a trajectory."""
    m = panda_singularities.margins(qs, PANDA)
    angle = lambda s: np.degrees(np.abs(np.arcsin(np.clip(s, -1, 1)))).min()  # noqa: E731
    return angle(m["elbow"]), angle(m["wrist"]), float(m["shoulder"].min())


def test_tracks_a_reachable_pose_to_the_chain_fk():
    goal = READY + np.array([0.3, 0.2, -0.2, 0.3, 0.2, -0.3, 0.1])
    target = CHAIN.fk(goal)
    qs, qds, ctl = run(READY, target, 3.0)
    T = CHAIN.fk(qs[-1])
    assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 1e-5
    assert np.linalg.norm(T[:3, :3] - target[:3, :3]) < 1e-5
    assert_hard_limits(PANDA, qs, qds, DT)
    assert ctl.status.code in ("tracking", "limited")


def test_tcp_offset_is_tracked():
    tcp = np.eye(4)
    tcp[:3, 3] = (0.0, 0.02, 0.1)
    cfg = controller.ControllerConfig(tcp_offset=tcp)
    target = CHAIN.fk(READY + 0.2) @ tcp
    qs, _, _ = run(READY, target, 3.0, config=cfg)
    assert np.linalg.norm((CHAIN.fk(qs[-1]) @ tcp)[:3, 3] - target[:3, 3]) < 1e-5


def test_posture_task_moves_in_the_null_space_only():
    """Target = the current TCP pose, posture elsewhere on the self-motion: the joints move
    toward the posture while the TCP (from the DH chain) stays put."""
    target = CHAIN.fk(READY)
    posture = READY + np.array([0.5, 0.0, -0.4, 0.0, 0.3, 0.0, 0.0])
    qs, qds, _ = run(READY, target, 3.0, posture=posture, posture_gain=2.0, posture_weight=0.1)
    # The command is a self-motion: the TCP twist it makes is a small fraction of it (the
    # rest corrects the drift of the Euler steps along the curved self-motion).
    J = CHAIN.jacobian(qs[:-1])
    twist = np.einsum("kij,kj->ki", J, qds)
    moving = np.linalg.norm(qds, axis=-1) > 0.05
    assert (
        np.linalg.norm(twist, axis=-1)[moving] < 0.01 * np.linalg.norm(qds, axis=-1)[moving]
    ).all()
    drift = np.linalg.norm(CHAIN.fk(qs)[:, :3, 3] - target[:3, 3], axis=-1).max()
    assert drift < 1e-4
    # The self-motion is one-dimensional: the posture is approached, not reached.
    assert np.linalg.norm(qs[-1] - posture) < np.linalg.norm(READY - posture) - 0.1
    # Without the posture task the joints stay where they are.
    qs0, _, _ = run(READY, target, 1.0, posture_weight=0.0)
    assert np.abs(qs0[-1] - READY).max() < 1e-6


def _deep(joint, value):
    q = READY.copy()
    q[joint] = value
    return q


@pytest.mark.parametrize(
    "name, q_goal",
    [
        ("wrist", _deep(5, math.pi)),
        ("wrist", _deep(5, 0.0)),
        ("elbow", _deep(3, STRETCHED)),
        ("shoulder", np.array([0.0, 0.0, math.pi / 2, -1.6, 0.0, 1.6, 0.8])),
    ],
)
def test_targets_inside_a_band_are_never_entered(name, q_goal):
    """The target pose is the TCP of a configuration on the set: the controller may use the
    redundancy to reach it off the set, but never comes within the barrier threshold."""
    cfg = controller.ControllerConfig()
    qs, qds, _ = run(READY, CHAIN.fk(q_goal), 4.0, config=cfg)
    elbow, wrist, shoulder = band_distances(qs)
    b = cfg.barriers
    assert elbow >= b.elbow_deg - 1e-6
    assert wrist >= b.wrist_deg - 1e-6
    assert shoulder >= b.shoulder_m - 1e-6
    assert_hard_limits(PANDA, qs, qds, DT)


def test_full_speed_approach_brakes_before_the_wrist_threshold():
    """Moving q6 toward pi at its speed limit from 0.5 rad away: the barrier and the
    acceleration bound together stop it outside the threshold."""
    q0 = _deep(5, math.pi - 0.5)
    qd0 = np.zeros(7)
    qd0[5] = PANDA.qd_max[5]
    goal = _deep(5, math.pi + 0.3)
    qs, qds, _ = run(q0, CHAIN.fk(goal), 1.5, qd0=qd0)
    assert band_distances(qs)[1] >= 4.0 - 1e-6
    assert_hard_limits(PANDA, qs, qds, DT, qd0=qd0)


def test_a_start_inside_a_threshold_leaves_it():
    q0 = _deep(5, math.pi - math.radians(2.0))
    qs, qds, _ = run(q0, CHAIN.fk(q0), 1.5)
    assert abs(math.degrees(math.asin(math.sin(qs[-1, 5])))) >= 4.0 - 1e-6
    assert_hard_limits(PANDA, qs, qds, DT)


def test_barrier_rows_are_the_gradients_of_the_closed_forms():
    """Each active row is -side * grad(distance); the gradient by central differences."""
    ctl = controller.ArmController(PANDA, DT)
    q = np.array([0.1, 0.05, 1.5, -0.55, 0.2, math.pi - 0.08, 0.3])
    values, grads = ctl.barriers.margins(q)
    h = 1e-6
    for name in ctl.barriers.names:
        fd = np.array(
            [
                (
                    ctl.barriers.margins(q + h * e)[0][name]
                    - ctl.barriers.margins(q - h * e)[0][name]
                )
                / (2 * h)
                for e in np.eye(7)
            ]
        )
        np.testing.assert_allclose(grads[name], fd, atol=1e-6)
    G, hvec, inside, _ = ctl.barriers.rows(q, np.zeros(7), lambda: np.zeros(7))
    for k, name in enumerate(ctl.barriers.names):
        side = 1.0 if values[name] > 0 else -1.0
        if np.isfinite(hvec[k]):
            np.testing.assert_allclose(G[k], -side * np.array(grads[name]))
    assert inside == []


def test_stop_brakes_to_rest_within_limits():
    ctl = controller.ArmController(PANDA, DT)
    target = CHAIN.fk(READY + 0.6)
    q = READY.copy()
    qds = []
    for k in range(600):
        if k == 200:
            ctl.stop()
        qd = ctl.step(q, target)
        q = q + qd * DT
        qds.append(qd)
    assert np.abs(qds[199]).max() > 0.2
    assert ctl.status.code == "stopped" and not np.any(qds[-1])
    assert_hard_limits(PANDA, np.array([READY]), np.array(qds), DT)


def test_smoothing_keeps_the_hard_bounds():
    cfg = controller.ControllerConfig(smoothing=True, max_jerk=500.0)
    qs, qds, _ = run(READY, CHAIN.fk(_deep(5, math.pi)), 2.0, config=cfg)
    assert_hard_limits(PANDA, qs, qds, DT)
    assert band_distances(qs)[1] >= 4.0 - 1e-6


@pytest.mark.parametrize(
    "solver",
    ["osqp", "qpsolvers"] + (["proxqp"] if controller.qp.backend_available("proxqp") else []),
)
def test_backends_agree_with_daqp(solver):
    target = CHAIN.fk(_deep(5, math.pi))
    qs_ref, _, _ = run(READY, target, 1.0)
    qs, _, _ = run(READY, target, 1.0, config=controller.ControllerConfig(solver=solver))
    assert np.abs(qs[-1] - qs_ref[-1]).max() < 2e-3


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"arm": get_arm("ur10e")}, "Panda's structure"),
        ({"arm": "panda"}, "arm must be"),
        ({"dt": 0.0}, "dt must be"),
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
    ],
)
def test_constructor_rejects_bad_arguments(kwargs, match):
    args = {"arm": PANDA, "dt": DT, **kwargs}
    with pytest.raises(ValueError, match=match):
        controller.ArmController(args.pop("arm"), args.pop("dt"), args.pop("config", None), **args)


def test_step_rejects_bad_input():
    ctl = controller.ArmController(PANDA, DT)
    target = CHAIN.fk(READY)
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        ctl.step(np.zeros(6), target)
    with pytest.raises(ValueError, match="q must be finite"):
        ctl.step(np.full(7, np.nan), target)
    with pytest.raises(ValueError, match="outside the joint limits"):
        ctl.step(np.zeros(7), target)
    with pytest.raises(ValueError, match="target"):
        ctl.step(READY, np.eye(3))
    with pytest.raises(ValueError, match="qd_measured"):
        ctl.step(READY, target, qd_measured=np.zeros(3))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    q=st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7),
    q_goal=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    qd0=st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7),
)
def test_fuzz_never_nan_never_beyond_bounds(q, q_goal, qd0):
    """Random starts (outside the thresholds), goals anywhere in the joint box and initial
    speeds: finite commands inside every bound, never inside a threshold."""
    lo, hi = np.array(PANDA.q_min) + 0.05, np.array(PANDA.q_max) - 0.05
    q0 = np.clip(READY + 0.5 * np.array(q), lo, hi)
    if min(band_distances(q0[None])[:2]) < 4.5 or band_distances(q0[None])[2] < 0.05:
        return
    qd0 = 0.5 * np.array(qd0) * np.array(PANDA.qd_max)
    goal = lo + np.array(q_goal) * (hi - lo)
    qs, qds, _ = run(q0, CHAIN.fk(goal), 0.3, qd0=qd0)
    assert np.isfinite(qds).all()
    assert_hard_limits(PANDA, qs, qds, DT, qd0=qd0)
    elbow, wrist, shoulder = band_distances(qs)
    assert elbow >= 4.0 - 1e-6 and wrist >= 4.0 - 1e-6 and shoulder >= 0.045 - 1e-6
