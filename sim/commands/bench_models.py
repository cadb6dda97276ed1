"""``spherify bench-models``: per-call time of the kinematic models, margins and IK.

Times, for one configuration and for a batch, ``DHModel.fk``, ``DHModel.jacobian``, the
decoupled block Jacobian ``DecoupledModel.jacobian`` (paper Eq. 10),
``singularities.margins_with_gradients`` and the analytic IK (``ik.solve`` for one pose,
``ik.solve_batch`` for the batch). Each figure is the best of ``--repeat`` timings of a loop
lasting at least ``--min-time`` seconds. Random configurations inside the joint limits; the
IK poses are their flange poses.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import timeit

import numpy as np

from spherify import models
from spherify.models import ik
from spherify.models.singularities import margins_with_gradients
from spherify.sim.cli import CliError
from spherify.sim.commands.common import require_task

HELP = "Time FK, Jacobians, singularity margins with gradients and IK (one config and a batch)."

#: Issue 2's aims for margins_with_gradients: one configuration (us), batch (configs/s).
TARGET_SINGLE_US = 5.0
TARGET_BATCH_PER_S = 10e6


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", default="ur10e", help="built-in robot (default: ur10e)")
    parser.add_argument("--batch", type=int, default=10_000, help="batch size (default: 10000)")
    parser.add_argument("--repeat", type=int, default=5, help="timings per figure, best kept")
    parser.add_argument(
        "--min-time", type=float, default=0.1, help="seconds per timing loop (default: 0.1)"
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed of the configurations")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")


def _per_call(fn, repeat: int, min_time: float) -> float:
    """Best time of one call of ``fn`` (s), over ``repeat`` loops of >= ``min_time`` s."""
    timer = timeit.Timer(fn)
    number = 1
    while (elapsed := timer.timeit(number)) < min_time:
        number = max(2 * number, math.ceil(1.2 * number * min_time / max(elapsed, 1e-9)))
    return min(timer.repeat(repeat, number)) / number


def _cases(robot: models.RobotParams, q: np.ndarray, Q: np.ndarray):
    """(name, one-configuration call, batch call) of every benchmarked operation."""
    dh, dec = models.DHModel(robot), models.DecoupledModel(robot)
    pose, poses = dh.fk(q), dh.fk(Q)
    return [
        ("DHModel.fk", lambda: dh.fk(q), lambda: dh.fk(Q)),
        ("DHModel.jacobian", lambda: dh.jacobian(q), lambda: dh.jacobian(Q)),
        ("DecoupledModel.jacobian", lambda: dec.jacobian(q), lambda: dec.jacobian(Q)),
        (
            "margins_with_gradients",
            lambda: margins_with_gradients(q, robot),
            lambda: margins_with_gradients(Q, robot),
        ),
        (
            "ik.solve / ik.solve_batch",
            lambda: ik.solve(pose, robot),
            lambda: ik.solve_batch(poses, robot),
        ),
    ]


def run(args: argparse.Namespace) -> int:
    robot = models.get_robot(args.robot)
    require_task(robot, "decoupled", "spherify bench-models (the decoupled model's timings)")
    if args.batch < 1:
        raise CliError(f"--batch must be >= 1, got {args.batch}")
    if args.repeat < 1:
        raise CliError(f"--repeat must be >= 1, got {args.repeat}")
    if not (math.isfinite(args.min_time) and args.min_time > 0.0):
        raise CliError(f"--min-time must be > 0 (s), got {args.min_time}")
    rng = np.random.default_rng(args.seed)
    Q = rng.uniform(robot.q_min, robot.q_max, size=(args.batch, robot.dof))
    rows = []
    for name, single, batch in _cases(robot, Q[0], Q):
        t1 = _per_call(single, args.repeat, args.min_time)
        tn = _per_call(batch, args.repeat, args.min_time)
        rows.append(
            {
                "name": name,
                "single_us": t1 * 1e6,
                "batch_ms": tn * 1e3,
                "batch_per_s": args.batch / tn,
            }
        )
    margins = next(r for r in rows if r["name"] == "margins_with_gradients")
    targets = {
        "margins_single_us": TARGET_SINGLE_US,
        "margins_single_met": margins["single_us"] < TARGET_SINGLE_US,
        "margins_batch_per_s": TARGET_BATCH_PER_S,
        "margins_batch_met": margins["batch_per_s"] > TARGET_BATCH_PER_S,
    }
    info = {
        "robot": robot.name,
        "batch": args.batch,
        "repeat": args.repeat,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }
    if args.json:
        print(json.dumps({**info, "rows": rows, "targets": targets}, indent=2))
        return 0
    print(
        f"spherify bench-models: {robot.name}, batch {args.batch}, best of {args.repeat} "
        f"(python {info['python']}, numpy {info['numpy']})"
    )
    header = f"{'operation':<27} {'1 config (us)':>14} {'batch (ms)':>11} {'M configs/s':>12}"
    print(header)
    print("-" * len(header))
    for r in rows:
        print(
            f"{r['name']:<27} {r['single_us']:>14.2f} {r['batch_ms']:>11.3f} "
            f"{r['batch_per_s'] / 1e6:>12.3f}"
        )
    yes = {True: "met", False: "missed"}
    print(
        f"targets: margins_with_gradients 1 config < {TARGET_SINGLE_US:g} us: "
        f"{yes[targets['margins_single_met']]}; batch > {TARGET_BATCH_PER_S / 1e6:g} M configs/s: "
        f"{yes[targets['margins_batch_met']]}"
    )
    return 0
