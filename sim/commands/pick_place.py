"""``spherify pick-place``: seeded pick-and-place cells on the MuJoCo plant, per controller."""

from __future__ import annotations

import argparse
import math

import numpy as np
from tqdm import tqdm

from spherify.sim.cli import CliError
from spherify.sim.controllers import CONTROLLERS, check_available, resolve_names
from spherify.sim.plots import plot_controllers, plot_run
from spherify.sim.scenarios.pick_place import run_pick_place
from spherify.sim.sweep_run import LocalExecutor

from .common import add_output, add_plant, add_robot, fmt, output_dir, robot_named, write_json

__all__ = ["HELP", "add_arguments", "run", "summarize", "format_table", "run_cells"]

HELP = "Run seeded pick-and-place cells with ours and/or the baselines; table, JSON, plots."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot(parser)
    parser.add_argument("--runs", type=int, default=5, metavar="N", help="runs per controller")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the first run")
    parser.add_argument("--objects", type=int, default=3, metavar="K", help="boxes per run (1-4)")
    parser.add_argument(
        "--controller",
        action="append",
        choices=CONTROLLERS,
        help="controller (repeatable; default: spherify)",
    )
    parser.add_argument(
        "--jobs", type=int, default=1, metavar="J", help="parallel worker processes"
    )
    add_plant(parser)
    add_output(parser, "out/pick_place")


def _one(job):
    seed, controller, robot_name, objects, trace, plant = job
    result = run_pick_place(
        seed, controller, robot_named(robot_name), objects, trace=trace, kind=plant
    )
    return result.as_dict(), result.trace


def run_cells(
    robot_name: str,
    controllers,
    seeds,
    objects: int,
    jobs: int = 1,
    progress: bool = True,
    trace_first: bool = True,
    plant=None,
):
    """Every (controller, seed) run on the plant kind ``plant`` (a PlantKind, a spec string
    or None); returns the run dicts and the first run's trace per controller."""
    work = [
        (s, c, robot_name, objects, trace_first and i == 0, plant)
        for c in controllers
        for i, s in enumerate(seeds)
    ]
    outputs = [None] * len(work)
    bar = tqdm(total=len(work), desc="pick-place", unit="run", disable=not progress, leave=False)
    for i, output in LocalExecutor(jobs).map_unordered(_one, work):
        outputs[i] = output
        bar.update(1)
    bar.close()
    runs, traces = [], {}
    for row, trace in outputs:
        runs.append(row)
        if trace:
            traces[row["controller"]] = trace
    return runs, traces


def summarize(runs: list[dict]) -> dict:
    """Per controller: success rate, band entries, violations, cycle time, latency, margins."""
    out = {}
    for name in dict.fromkeys(r["controller"] for r in runs):
        rs = [r for r in runs if r["controller"] == name]
        ok = [r["cycle_time_s"] for r in rs if r["success"]]
        objects = [o for r in rs for o in r["objects"]]
        out[name] = {
            "runs": len(rs),
            "success_rate": sum(r["success"] for r in rs) / len(rs),
            "objects_placed": sum(o["success"] for o in objects),
            "objects": len(objects),
            "band_entries": sum(r["band_entries"] for r in rs),
            "runs_with_band_entries": sum(r["band_entries"] > 0 for r in rs),
            "limit_violations": sum(r["limit_violations"] for r in rs),
            "mean_cycle_time_s": float(np.mean(ok)) if ok else None,
            "min_margins": {k: min(r["min_margins"][k] for r in rs) for k in rs[0]["min_margins"]},
            "min_sigma": min(r["min_sigma"] for r in rs),
            "peak_speed_ratio": max(r["peak_speed_ratio"] for r in rs),
            "latency_p50_us": float(np.median([r["latency_us"]["p50"] for r in rs])),
            "latency_p99_us": float(np.median([r["latency_us"]["p99"] for r in rs])),
        }
    return out


def format_table(summary: dict, plant: str | None = None) -> str:
    """One line per controller; ``plant``: the plant kind named in the header."""
    head = (
        f"{'controller':19s} {'success':>9s} {'objects':>8s} {'band':>7s} {'viol':>6s}"
        f" {'cycle s':>8s} {'elbow':>6s} {'wrist':>6s} {'|S|':>6s} {'sigma':>7s} {'peak':>5s}"
        f" {'p50 us':>7s} {'p99 us':>7s}"
    )
    lines = [
        "success: runs with every box within 1 cm / 5 deg of its target; band: control steps"
        " inside a band;",
        "viol: steps with a command beyond a limit; elbow, wrist: min angle to singular (deg);"
        " |S| (m);",
        "sigma: min sigma of MuJoCo's TCP Jacobian; peak: max |qd|/qd_max; p50/p99: step latency",
        "",
        *([f"plant {plant}"] if plant else []),
        head,
        "-" * len(head),
    ]
    for name, s in summary.items():
        m = s["min_margins"]
        lines.append(
            f"{name:19s} {100 * s['success_rate']:8.0f}%"
            f" {s['objects_placed']:3d}/{s['objects']:<4d}"
            f" {s['band_entries']:7d} {s['limit_violations']:6d}"
            f" {fmt(s['mean_cycle_time_s'], '8.1f')} {m['elbow_deg']:6.2f} {m['wrist_deg']:6.2f}"
            f" {m['shoulder_m']:6.3f} {s['min_sigma']:7.4f} {s['peak_speed_ratio']:5.2f}"
            f" {s['latency_p50_us']:7.0f} {s['latency_p99_us']:7.0f}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if args.runs < 1:
        raise CliError(f"--runs must be at least 1, got {args.runs}")
    if args.seed < 0:
        raise CliError(f"--seed must be >= 0, got {args.seed}")
    if not (1 <= args.objects <= 4):
        raise CliError(f"--objects must be in 1..4, got {args.objects}")
    if args.jobs < 1:
        raise CliError(f"--jobs must be at least 1, got {args.jobs}")
    out = output_dir(args.out)
    controllers = resolve_names(args.controller or ["spherify"])
    robot = robot_named(args.robot)
    check_available(controllers, robot)
    seeds = list(range(args.seed, args.seed + args.runs))
    runs, traces = run_cells(
        args.robot,
        controllers,
        seeds,
        args.objects,
        args.jobs,
        progress=not args.json,
        plant=args.plant,
    )
    summary = summarize(runs)
    figures = [str(plot_controllers(summary, out / "controllers.png"))]
    for name, trace in traces.items():
        figures.append(
            str(
                plot_run(
                    trace,
                    robot,
                    out / f"run_{name}.png",
                    f"{name}, seed {args.seed}",
                )
            )
        )
    result = {
        "robot": args.robot,
        "plant": args.plant.spec,
        "runs": runs,
        "summary": summary,
        "figures": figures,
    }
    text = write_json(result, out / "pick_place.json")
    if args.json:
        print(text)
    else:
        print(format_table(summary, plant=args.plant.spec))
        print(f"\nwrote {out / 'pick_place.json'} and {len(figures)} figures in {out}")
    return 0 if all(math.isfinite(r["cycle_time_s"]) for r in runs) else 1
