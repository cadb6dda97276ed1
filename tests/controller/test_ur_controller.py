"""UR-family behaviour: the paper's decoupled task (its goal point, the q2 model barrier
its Jacobian needs, the bands under it) and the elbow target beyond full stretch; on every
built-in UR. References: the DH FK, DecoupledModel's wrist point, the DH geometry."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from spherify import controller, models
from spherify.models.q2_curve import q2_singular
from tests.controller.helpers import (
    THRESHOLDS,
    UR_Q0,
    assert_hard_limits,
    assert_kept_out,
    distances,
    fk,
    run_open_loop,
    tcp_error,
    with_joint,
)

UR = [r for _, r in sorted(models.ROBOTS.items()) if r.family.name == "ur"]
ur_robot = pytest.mark.parametrize("robot", UR, ids=lambda r: r.name)


@ur_robot
def test_decoupled_goal_is_the_targets_decoupling_point(robot):
    """B of a goal pose seen from a configuration within 0.05 rad of it is the goal's own B
    (DecoupledModel), for goals outside the wrist and shoulder thresholds the controller
    keeps. Within a few mm of the structural shoulder set S = 0 the two q1 branches of
    ``p5 . n = d4`` meet, and the branch nearest the current q1 may be the other one: the
    arm never goes there (its 0.045 m barrier), so the goal is ambiguous only for poses it
    refuses anyway."""
    rng = np.random.default_rng(2)
    dec = models.DecoupledModel(robot)
    ctl = controller.SingularityAwareController(
        robot, 0.002, controller.ControllerConfig(task="decoupled")
    )
    checked = 0
    for q_goal in rng.uniform(-2.5, 2.5, (300, 6)):
        shoulder = models.singularities.margins(q_goal, robot)["shoulder"]
        if abs(math.sin(q_goal[4])) < 0.05 or abs(shoulder) < 0.045:
            continue
        T = fk(robot, q_goal)
        q_near = q_goal + rng.uniform(-0.05, 0.05, 6)
        state = ctl.kinematics.evaluate(q_near)
        p, R_rows = T[:3, 3].tolist(), T[:3, :3].ravel().tolist()
        B = ctl.kinematics.decoupling_point(p, R_rows, q_near[0], q_near[4], tuple(state.J[3:, 4]))
        assert np.abs(np.array(B) - dec.wrist_point(q_goal)).max() < 1e-12
        checked += 1
    assert checked > 200


@ur_robot
def test_decoupled_task_converges_away_from_the_bands(robot):
    q_goal = np.array([0.9, -1.0, 1.2, -1.4, 1.1, 0.8])
    q0 = np.array([0.2, -1.5, 1.8, -1.8, 1.4, 0.1])
    T = fk(robot, q_goal)
    cfg = controller.ControllerConfig(task="decoupled")
    qs, qds, codes, _ = run_open_loop(robot, q0, T, 4.0, cfg)
    assert_hard_limits(robot, qs, qds)
    assert tcp_error(robot, qs[-1], T) < 1e-6
    assert np.abs(fk(robot, qs[-1])[:3, :3] - T[:3, :3]).max() < 1e-6
    assert "fallback" not in codes


def _shoulder_config(robot):
    f = lambda q2: distances(robot, with_joint(UR_Q0, 1, q2))["shoulder"]  # noqa: E731
    return with_joint(UR_Q0, 1, brentq(f, -2.5, -0.5))


@ur_robot
@pytest.mark.parametrize("set_name", ["wrist", "elbow", "shoulder"])
def test_decoupled_task_never_enters_a_band(robot, set_name):
    """Toward the TCP pose of a configuration on the set (the q2 model barrier is on for
    this task): outside every threshold, q2 model set included."""
    q_on = {
        "wrist": with_joint(UR_Q0, 4, 0.0),
        "elbow": with_joint(UR_Q0, 2, 0.0),
        "shoulder": _shoulder_config(robot),
    }[set_name]
    assert abs(distances(robot, q_on)[set_name]) < 1e-9
    T = fk(robot, q_on)
    cfg = controller.ControllerConfig(task="decoupled")
    qs, qds, _, _ = run_open_loop(robot, UR_Q0, T, 4.0, cfg)
    assert_hard_limits(robot, qs, qds)
    assert_kept_out(robot, qs, {**THRESHOLDS, "q2_model": math.radians(3.0)})
    if set_name == "wrist":
        assert tcp_error(robot, qs[-1], T) < 0.05  # slid along the boundary to near it


@ur_robot
@pytest.mark.parametrize("task", ["tcp", "decoupled"])
def test_elbow_target_beyond_full_stretch(robot, task):
    T = fk(robot, UR_Q0)
    T[:3, 3] += [0.0, 0.0, 2.0 * robot.reach]  # far above: beyond full stretch
    cfg = controller.ControllerConfig(task=task)
    qs, qds, _, _ = run_open_loop(robot, UR_Q0, T, 5.0, cfg)
    assert_hard_limits(robot, qs, qds)
    assert_kept_out(robot, qs)
    assert math.degrees(abs(distances(robot, qs[-1])["elbow"])) < 4.5  # went to the boundary


@ur_robot
def test_q2_model_set_with_decoupled_task(robot):
    q3 = 1.2
    q_sing = np.array([0.4, float(q2_singular(q3, -1, robot=robot)), q3, -1.0, 1.0, 0.0])
    assert abs(distances(robot, q_sing)["q2_model"]) < 1e-12
    q0 = with_joint(q_sing, 1, q_sing[1] - 0.5)
    cfg = controller.ControllerConfig(task="decoupled")
    qs, qds, _, _ = run_open_loop(robot, q0, fk(robot, q_sing), 5.0, cfg)
    assert_hard_limits(robot, qs, qds)
    assert_kept_out(robot, qs, {**THRESHOLDS, "q2_model": math.radians(3.0)})


@ur_robot
def test_ur_has_no_posture_task(robot):
    ctl = controller.SingularityAwareController(robot)
    assert ctl.posture_task is None
    with pytest.raises(ValueError, match="no null space"):
        ctl.set_posture(UR_Q0)
