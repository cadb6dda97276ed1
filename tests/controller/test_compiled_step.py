"""The compiled step against the Python step (the reference implementation): the same
command to 1e-12 rad/s and the same status (code, events, limits, active barriers, sides
inside, solver iterations, errors and margins to 1e-12) over a randomized corpus: every UR
arm, both tasks, barriers on and off, arms started inside thresholds, stop / resume /
reset / seed_command / speed scaling on the way, unreachable targets, feed-forward twists,
tool offsets, forced fallbacks (the first solves of a step failing), long closed-loop streams.
And the whole controller suite on the Python path (``SPHERIFY_NO_JIT=1``, one subprocess):
the default, compiled path runs it in this process."""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from spherify import controller, models
from spherify._jit import AVAILABLE

from .helpers import DT, fk, nominal

UR_ARMS = [name for name, robot in models.ROBOTS.items() if robot.family.name == "ur"]
PANDA = models.ROBOTS["panda"]
TOL = 1e-12

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="the compiled path needs numba")


class FailFirst:
    """The Python twin of ``CompiledStep.fail_solves``: the first ``fail`` solves of a step
    (counted from ``calls = 0``) solve and then report failure."""

    def __init__(self, inner):
        self.inner, self.fail, self.calls = inner, 0, 0
        self.name = inner.name
        self.iterations = 0

    def solve(self, *args):
        x = self.inner.solve(*args)
        self.iterations = self.inner.iterations
        self.calls += 1
        return None if self.calls <= self.fail else x


class Twin:
    """A compiled and a Python controller of one configuration, fed the same inputs."""

    def __init__(self, robot, config=None, **kwargs):
        self.fast = controller.SingularityAwareController(robot, DT, config, **kwargs)
        self.ref = controller.SingularityAwareController(
            robot, DT, config, hot_path="python", **kwargs
        )
        assert self.fast.hot_path == "compiled" and self.ref.hot_path == "python"
        self.ref.qp = FailFirst(self.ref.qp)

    def call(self, name, *args):
        getattr(self.fast, name)(*args)
        getattr(self.ref, name)(*args)

    def fail_solves(self, count):
        self.fast._compiled.fail_solves = count
        self.ref.qp.fail = count

    def step(self, q, target, **kwargs):
        """Both commands (compared); the reference's."""
        self.ref.qp.calls = 0
        a = self.fast.step(q, target, **kwargs)
        b = self.ref.step(q, target, **kwargs)
        assert a.shape == b.shape and np.abs(a - b).max() <= TOL, np.abs(a - b).max()
        assert_same_status(self.fast.status, self.ref.status)
        assert self.fast.barriers.sides == self.ref.barriers.sides
        return b


def assert_same_status(a, b):
    for field in ("code", "limited_by", "active_barriers", "inside", "events", "solver"):
        assert getattr(a, field) == getattr(b, field), (field, a, b)
    assert a.iterations == b.iterations, (a, b)
    assert abs(a.position_error_m - b.position_error_m) <= TOL
    assert abs(a.rotation_error_rad - b.rotation_error_rad) <= TOL
    assert a.margins.keys() == b.margins.keys()
    assert all(abs(a.margins[k] - b.margins[k]) <= TOL for k in a.margins)


def _random_config(rng, task, ur=True):
    barriers = controller.BarrierConfig(
        elbow=bool(rng.random() < 0.85),
        wrist=bool(rng.random() < 0.85),
        shoulder=bool(rng.random() < 0.85),
        q2_model=[None, True, False][rng.integers(3)] if ur else None,
        gain=float(rng.uniform(5.0, 40.0)),
        brake_fraction=float(rng.uniform(0.2, 1.0)),
    )
    tcp = None
    if rng.random() < 0.3:
        # The Panda's chain is compiled per TCP offset (folded in): one offset, compiled once.
        r = rng.uniform(-0.5, 0.5, 3) if ur else np.array([0.1, -0.2, 0.3])
        p = rng.uniform(-0.05, 0.15, 3) if ur else np.array([0.0, 0.02, 0.1])
        tcp = models.se3.homogeneous(models.se3.rpy_matrix(*r), p)
    return controller.ControllerConfig(
        task=task,
        barriers=barriers,
        tcp_offset=tcp,
        speed_scale=float(rng.choice([1.0, rng.uniform(0.2, 1.0)])),
        kp_pos=float(rng.uniform(2.0, 20.0)),
        max_command_lead_rad=float(rng.choice([0.3, 0.0, 0.05])),
        task_lookahead_s=float(rng.choice([0.0, 0.0, 0.05])),
    )


def _start(rng, robot):
    """A start: nominal, random, or inside the elbow / wrist threshold (some within a
    quarter of it, where the task motion picks the side)."""
    q = nominal(robot)
    kind = rng.integers(4)
    if kind == 1:
        lo, hi = np.maximum(robot.q_min, -math.pi), np.minimum(robot.q_max, math.pi)
        q = rng.uniform(np.array(lo) + 0.05, np.array(hi) - 0.05)
    elif kind >= 2:
        elbow, wrist = [s for s in robot.family.singular_sets(robot) if s.joint is not None]
        s = elbow if kind == 2 else wrist
        singular = s.offset + (math.pi if robot.family.name == "panda" and s is wrist else 0.0)
        q[s.joint] = singular + math.radians(rng.choice([-1.0, 1.0]) * rng.uniform(0.0, 3.9))
        q = np.clip(q, robot.q_min, robot.q_max)
    return q


def _target(rng, robot, q):
    T = fk(robot, q + rng.normal(0.0, 0.4, robot.dof))
    if rng.random() < 0.2:  # out of reach
        T[:3, 3] += rng.choice([-1.0, 1.0]) * np.array([2.0, 1.0, 1.5])
    return T


def _run_case(seed, steps=250, robot=None):
    rng = np.random.default_rng(seed)
    if robot is None:
        robot = models.ROBOTS[UR_ARMS[seed % len(UR_ARMS)]]
        twin = Twin(robot, _random_config(rng, ("tcp", "decoupled")[seed // len(UR_ARMS) % 2]))
        q = _start(rng, robot)
    else:  # the Panda: its posture task's gain, weight and rest posture too
        gain, weight = float(rng.uniform(0.0, 5.0)), float(rng.choice([0.0, 0.05, 0.5]))
        q = _start(rng, robot)
        posture = None
        if rng.random() < 0.5:
            posture = np.clip(q + rng.normal(0.0, 0.3, 7), robot.q_min, robot.q_max)
        config = _random_config(rng, "tcp", ur=False)
        twin = Twin(robot, config, posture=posture, posture_gain=gain, posture_weight=weight)
    T = _target(rng, robot, q)
    twist = None
    for k in range(steps):
        kwargs = {}
        event = rng.random()
        if event < 0.01:
            twin.call("stop")
        elif event < 0.03:
            twin.call("resume")
        elif event < 0.035:
            twin.call("reset")
            kwargs["qd_measured"] = rng.normal(0.0, 2.0, robot.dof)
        elif event < 0.04:
            twin.call("seed_command", rng.normal(0.0, 0.5, robot.dof), q)
        elif event < 0.045:
            twin.call("set_speed_scale", float(rng.uniform(0.2, 1.0)))
        elif event < 0.05 and robot.dof == 7:
            twin.call("set_posture", np.clip(q + rng.normal(0.0, 0.3, 7), robot.q_min, robot.q_max))
        elif event < 0.06:
            T = _target(rng, robot, q)
            twist = rng.normal(0.0, 0.2, 6) if rng.random() < 0.5 else None
        twin.fail_solves(int(rng.choice([0, 0, 0, 0, 1, 2, 3, 4, 5])) if k % 7 == 0 else 0)
        qd = twin.step(q, T, twist=twist, **kwargs)
        q = np.clip(q + qd * DT, robot.q_min, robot.q_max)
    return twin


@pytest.mark.parametrize("block", range(4))
def test_randomized_corpus_gives_the_same_commands_and_status(block):
    """96 seeded cases of 250 steps (every UR arm, both tasks, random configurations,
    starts, targets, events and forced fallbacks): each step's command and status agree."""
    for seed in range(24 * block, 24 * (block + 1)):
        _run_case(seed)


@pytest.mark.parametrize("block", range(2))
def test_randomized_panda_corpus_gives_the_same_commands_and_status(block):
    """40 seeded Panda cases of 250 steps (random configurations, posture gains and weights,
    set_posture on the way, starts inside the elbow and wrist thresholds, forced fallbacks):
    each step's command and status agree."""
    for seed in range(20 * block, 20 * (block + 1)):
        _run_case(1000 + seed, robot=PANDA)


def test_corpus_covers_every_outcome():
    """The corpus exercises every code and event of the step (so the equality above means
    something for each): collected over 24 cases, step by step."""
    seen_codes, seen_events = set(), set()
    original = Twin.step

    def recording(self, q, target, **kwargs):
        out = original(self, q, target, **kwargs)
        seen_codes.add(str(self.ref.status.code))
        seen_events.update(self.ref.status.events)
        return out

    Twin.step = recording
    try:
        for seed in range(24):
            _run_case(seed, steps=200)
        for seed in range(8):
            _run_case(2000 + seed, steps=200, robot=PANDA)
    finally:
        Twin.step = original
    assert {"limited", "fallback", "stopping", "stopped"} <= seen_codes
    expected = {"brake_qp", "brake_scaled", "qd_measured_clipped", "escape_relaxed_0.5"}
    assert expected <= seen_events, seen_events


@pytest.mark.parametrize(
    "name, task", [(n, t) for n in UR_ARMS for t in ("tcp", "decoupled")] + [("panda", "tcp")]
)
def test_long_closed_loop_streams_agree(name, task):
    """3000 steps of each controller integrating its own command toward a moving circle
    target (no shared input): the trajectories stay within 1e-9 rad of each other."""
    robot = models.ROBOTS[name]
    config = controller.ControllerConfig(task=task)
    fast = controller.SingularityAwareController(robot, DT, config)
    ref = controller.SingularityAwareController(robot, DT, config, hot_path="python")
    qa = qb = nominal(robot)
    T0 = fk(robot, qa)
    for k in range(3000):
        T = T0.copy()
        a = 2.0 * math.pi * k * DT / 3.0
        T[:3, 3] += 0.15 * np.array([math.cos(a) - 1.0, math.sin(a), 0.3 * math.sin(2 * a)])
        qa = qa + fast.step(qa, T) * DT
        qb = qb + ref.step(qb, T) * DT
        assert fast.status.code == ref.status.code
    assert np.abs(qa - qb).max() < 1e-9


def test_unwinding_and_threshold_escape_agree():
    """A tool joint wound near its limit (the unwinding event) and an arm inside two
    thresholds at once: the same commands and status step by step."""
    robot = models.ROBOTS["ur10e"]
    twin = Twin(robot)
    q = nominal(robot)
    q[5] = robot.q_max[5] - 0.2
    T = fk(robot, q)
    T[:3, :3] = T[:3, :3] @ models.se3.rot_z(2.0)
    seen = set()
    for _ in range(400):
        q = q + twin.step(q, T) * DT
        seen.update(twin.ref.status.events)
    assert "unwinding" in seen
    q = nominal(robot)
    q[2], q[4] = math.radians(2.0), math.radians(-1.0)
    twin.call("reset")
    for _ in range(300):
        q = q + twin.step(q, fk(robot, nominal(robot))) * DT


def test_bad_input_raises_the_same_errors():
    robot = models.ROBOTS["ur5e"]
    fast = controller.SingularityAwareController(robot, DT)
    ref = controller.SingularityAwareController(robot, DT, hot_path="python")
    q0, T = nominal(robot), fk(robot, nominal(robot))
    outside = q0.copy()
    outside[2] = robot.q_max[2] + 0.5
    bad_T = T.copy()
    bad_T[0, 0] += 0.1
    cases = [
        (np.zeros(5), T, {}),
        ([np.nan] * 6, T, {}),
        (outside, T, {}),
        (q0, np.eye(3), {}),
        (q0, bad_T, {}),
        (q0, T * np.nan, {}),
        (q0, "home", {}),
        (q0, T, {"twist": np.zeros(5)}),
        (q0, T, {"twist": [np.inf] * 6}),
        (q0, T, {"qd_measured": [np.nan] * 6}),
        (q0, T, {"qd_measured": np.zeros(7)}),
    ]
    for q, target, kwargs in cases:
        messages = []
        for ctl in (fast, ref):
            with pytest.raises(ValueError) as info:
                ctl.step(q, target, **kwargs)
            messages.append(str(info.value))
        assert messages[0] == messages[1]
    # a measurement just past a limit is clipped on both paths, with the event
    near = q0.copy()
    near[1] = robot.q_min[1] - 0.01
    assert np.abs(fast.step(near, T) - ref.step(near, T)).max() <= TOL
    assert fast.status.events == ref.status.events == ("q_outside_limits",)


def test_hot_path_choice():
    """The compiled path serves the UR family (both tasks) and the Panda with daqp and no
    smoothing; the rest (and hot_path="python") takes the Python path; hot_path="compiled"
    says why not."""
    ur = models.ROBOTS["ur10e"]
    cfg = controller.ControllerConfig
    for robot, config in ((ur, cfg()), (ur, cfg(task="decoupled")), (PANDA, cfg())):
        assert controller.SingularityAwareController(robot, DT, config).hot_path == "compiled"
    python_only = [
        (ur, cfg(smoothing=True)),
        (ur, cfg(solver="osqp")),
        (ur, cfg(barriers=controller.BarrierConfig(q2_model=True, q2_method="paper"))),
        (PANDA, cfg(smoothing=True)),
    ]
    for robot, config in python_only:
        assert controller.SingularityAwareController(robot, DT, config).hot_path == "python"
        with pytest.raises(ValueError, match="compiled"):
            controller.SingularityAwareController(robot, DT, config, hot_path="compiled")
    with pytest.raises(ValueError, match="hot_path"):
        controller.SingularityAwareController(ur, DT, hot_path="fast")


def test_replacing_the_backend_moves_onto_the_python_path_with_the_state():
    """Assigning ``ctl.qp`` (a wrapped backend) hands the compiled state over: the next
    steps equal those of a controller that ran Python all along."""
    robot = models.ROBOTS["ur10e"]
    fast = controller.SingularityAwareController(robot, DT)
    ref = controller.SingularityAwareController(robot, DT, hot_path="python")
    q, T = nominal(robot), fk(robot, nominal(robot) + 0.4)
    for _ in range(100):
        qd = fast.step(q, T)
        assert np.abs(qd - ref.step(q, T)).max() <= TOL
        q = q + qd * DT
    fast.qp = FailFirst(fast.qp)
    assert fast.hot_path == "python"
    for _ in range(100):
        qd = fast.step(q, T)
        assert np.abs(qd - ref.step(q, T)).max() <= TOL
        q = q + qd * DT


def test_controller_suite_on_the_python_path():
    """tests/controller with SPHERIFY_NO_JIT=1 (every controller on the Python path) in one
    subprocess: the reference implementation keeps passing the whole suite."""
    here = Path(__file__).resolve()
    env = dict(os.environ, SPHERIFY_NO_JIT="1")
    args = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider"]
    args += [str(here.parent), f"--ignore={here}"]
    result = subprocess.run(args, env=env, capture_output=True, text=True, timeout=1500)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]


def test_unwritable_kernel_cache_falls_back_to_the_python_step(tmp_path):
    """The Panda's generated kernel needs a cache directory: where it cannot be written, "auto"
    runs the Python step and "compiled" says why (a new process: this one has the kernel)."""
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    code = (
        "from spherify import controller, models\n"
        "print(controller.SingularityAwareController(models.PANDA).hot_path)\n"
        "try:\n"
        "    controller.SingularityAwareController(models.PANDA, hot_path='compiled')\n"
        "except ValueError as exc:\n"
        "    print('ValueError', exc)\n"
    )
    env = dict(os.environ, SPHERIFY_CACHE_DIR=str(blocker / "cache"))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "python"
    assert lines[1].startswith("ValueError hot_path='compiled' is not available")


def test_batch_controller_steps_every_arm_as_alone():
    """Five UR5e arms in one call: each arm's commands and status equal a Python
    controller's stepped alone (to 1e-12), over 300 steps from different starts; a bad
    configuration names its arm."""
    robot, N = models.ROBOTS["ur5e"], 5
    rng = np.random.default_rng(5)
    batch = controller.BatchController(robot, N, DT, controller.ControllerConfig(task="decoupled"))
    alone = [
        controller.SingularityAwareController(
            robot, DT, controller.ControllerConfig(task="decoupled"), hot_path="python"
        )
        for _ in range(N)
    ]
    Q = nominal(robot) + rng.normal(0.0, 0.3, (N, 6))
    targets = np.array([fk(robot, q + rng.normal(0.0, 0.4, 6)) for q in Q])
    for k in range(300):
        if k == 150:
            batch.arms[2].stop()
            alone[2].stop()
        out = batch.step(Q, targets)
        ref = np.array([c.step(q, T) for c, q, T in zip(alone, Q, targets)])
        assert np.abs(out - ref).max() <= TOL
        for arm, c in zip(batch.arms, alone):
            assert_same_status(arm.status, c.status)
        Q = Q + ref * DT
    assert batch.arms[2].status.code == "stopped"
    Q[3, 2] = 10.0
    with pytest.raises(ValueError, match="arm 3: q is outside the joint limits"):
        batch.step(Q, targets)
    with pytest.raises(ValueError, match="targets"):
        batch.step(Q, targets[:2])
    with pytest.raises(ValueError, match="UR family"):
        controller.BatchController(PANDA, 2)


def test_phase_kernels_reproduce_the_python_pieces():
    """The phases on their own (task, objective, rows, QP, check) give what the Python
    pieces give at the same state: the Jacobian and -v_des, H and f, the box and the rows,
    daqp's solution through its Python binding, the acceptance."""
    import daqp

    from spherify.controller.compiled.phases import Phases

    robot = models.ROBOTS["ur10e"]
    fast = controller.SingularityAwareController(robot, DT)
    ref = controller.SingularityAwareController(robot, DT, hot_path="python")
    q = nominal(robot)
    q[4] = math.radians(6.0)  # near the wrist threshold: its row is on
    T = fk(robot, nominal(robot))
    for _ in range(5):
        fast.step(q, T)
        ref.step(q, T)
    phases = Phases(fast)
    neg_v, J = phases.task(q, T)
    ref_neg_v, ref_J, _ = ref.task.evaluate(q.tolist(), (T[:3, 3], T[:3, :3].ravel(), None))
    assert np.array_equal(J.ravel(), ref_J) and np.array_equal(neg_v, ref_neg_v)
    H, f = phases.objective()
    ref_H, ref_f = ref._objective(list(ref_J), ref_neg_v, q.tolist())
    assert np.array_equal(H, ref_H) and np.array_equal(f, ref_f)
    lo, hi, G, h = phases.rows(q)
    qd_prev = ref._qd_prev
    ref_lo, ref_hi = ref.bounds.compute(q.tolist(), qd_prev, q.tolist())
    rows = ref.barriers.rows(q.tolist(), qd_prev, ref._task_velocity, ref_lo, ref_hi, q.tolist())
    assert np.array_equal(lo, ref_lo) and np.array_equal(hi, ref_hi)
    assert np.array_equal(G, rows.G) and np.array_equal(h, rows.h) and h[1] < 1e19
    assert phases.qp() == 1
    x, _, flag, _ = daqp.solve(
        H.copy(), f.copy(), G.copy(), np.r_[hi, h], np.r_[lo, [-1e20] * len(h)],
        np.zeros(6 + len(h), dtype=np.intc),
    )  # fmt: skip
    assert flag == 1 and np.abs(phases.x - x).max() <= TOL
    assert phases.check() == (ref._accept(phases.x.copy(), ref_lo, ref_hi) is not None)
