"""``spherify paths``: the singular-path suite, every path with every controller."""

from __future__ import annotations

import argparse

from tqdm import tqdm

from spherify.sim.cli import CliError
from spherify.sim.controllers import BASELINES, CONTROLLERS, check_available, ours, resolve_names
from spherify.sim.scenarios.paths import PATH_NAMES, build_path, path_names, run_path

from .common import add_output, add_plant, add_robot, fmt, output_dir, robot_named, write_json

__all__ = ["HELP", "add_arguments", "run", "format_table"]

HELP = "Run TCP paths through each singular band with ours and the baselines."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot(parser)
    parser.add_argument(
        "--path",
        action="append",
        choices=PATH_NAMES,
        help="path to run (repeatable; default all of the robot's family's suite; q2_model is"
        " the UR family's)",
    )
    parser.add_argument(
        "--controller",
        action="append",
        choices=CONTROLLERS,
        help="controller (repeatable; default: ours with every task of the robot's family and"
        " every baseline)",
    )
    add_plant(parser)
    add_output(parser, "out/paths")


def run(args: argparse.Namespace) -> int:
    robot = robot_named(args.robot)
    names = args.path or list(path_names(robot))
    unknown = sorted(set(names) - set(path_names(robot)))
    if unknown:
        raise CliError(f"--path {unknown[0]}: not a path of {robot.name}")
    controllers = resolve_names(args.controller or [*ours(robot), *BASELINES])
    check_available(controllers, robot)
    out = output_dir(args.out)
    rows = []
    jobs = [(p, c) for p in names for c in controllers]
    paths = {p: build_path(p, robot) for p in names}
    for p, c in tqdm(jobs, desc="paths", unit="run", disable=args.json, leave=False):
        rows.append(run_path(paths[p], c, robot, kind=args.plant))
    result = {"robot": robot.name, "plant": args.plant.spec, "paths": rows}
    text = write_json(result, out / "paths.json")
    if args.json:
        print(text)
    else:
        print(format_table(rows, robot=robot.name, plant=args.plant.spec))
        print(f"\nwrote {out / 'paths.json'}")
    return 0


def format_table(rows: list[dict], robot: str | None = None, plant: str | None = None) -> str:
    """One line per (path, controller); ``robot``, ``plant``: named in the header (the
    plant defaults to the rows' ``plant``)."""
    if plant is None and rows:
        plant = rows[0].get("plant")
    head = (
        f"{'path':9s} {'controller':19s} {'band':>6s} {'viol':>6s} {'elbow':>7s} {'wrist':>7s}"
        f" {'|S|':>7s} {'sigma':>7s} {'peak':>5s} {'rms':>7s} {'final':>7s} {'halt':>5s}"
        f" {'done':>6s}"
    )
    lines = [
        "band: control steps inside a band; viol: steps with a limit exceeded; elbow, wrist:"
        " min angle to the set",
        "(deg; UR: q3, q5 to a multiple of pi; panda: q4 to q4s, q6 to a multiple of pi); |S|:"
        " min shoulder distance",
        "(m; panda: sqrt(Sigma)); sigma: min sigma of MuJoCo's TCP Jacobian; peak: max"
        " |qd|/qd_max; rms, final: TCP",
        "error (m); halt: stood still off the path; done: time within 1 cm (s)",
        "",
        ", ".join(
            x for x in (f"robot {robot}" if robot else "", f"plant {plant}" if plant else "") if x
        ),
        head,
        "-" * len(head),
    ]
    for r in rows:
        m = r["min_margins"]
        lines.append(
            f"{r['path']:9s} {r['controller']:19s} {r['band_entries']:6d} "
            f"{r['limit_violations']:6d} {m['elbow_deg']:7.2f} {m['wrist_deg']:7.2f} "
            f"{m['shoulder_m']:7.3f} {r['min_sigma']:7.4f} {r['peak_speed_ratio']:5.2f} "
            f"{fmt(r['rms_err_m'], '7.3f')} {fmt(r['final_err_m'], '7.3f')} "
            f"{'yes' if r['halted'] else 'no':>5s} {fmt(r['time_to_complete_s'], '6.2f')}"
        )
    return "\n".join(lines)
