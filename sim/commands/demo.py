"""``spherify demo``: the main job. A short pick-and-place cell on the built-in UR10e with
our controller: summary table, plots and (when headless rendering works) a GIF."""

from __future__ import annotations

import argparse
import time

from spherify.sim.plots import plot_run
from spherify.sim.render import Renderer, RenderError, write_gif
from spherify.sim.scenarios.pick_place import run_pick_place
from spherify.sim.scene import CAMERA

from .common import add_output, add_plant, add_robot, output_dir, robot_named, write_json
from .pick_place import format_table, summarize

__all__ = ["HELP", "add_arguments", "run"]

HELP = "Run a short pick-and-place cell with our controller; table, plots and a GIF."
_FPS = 12.5


class _GifRecorder:
    """Renders every ``every``-th control period; gives up (with a note) if GL is missing."""

    def __init__(self, every: int, width: int = 400, height: int = 300):
        self.every, self.width, self.height = every, width, height
        self.frames, self.problem, self._renderer, self._k = [], None, None, 0

    def __call__(self, plant) -> None:
        self._k += 1
        if self.problem is not None or self._k % self.every:
            return
        if self._renderer is None:
            try:
                self._renderer = Renderer(plant.model, self.width, self.height, camera=CAMERA)
            except RenderError as exc:
                self.problem = str(exc)
                return
        self.frames.append(self._renderer.render(plant.data))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot(parser)
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the cell")
    parser.add_argument("--objects", type=int, default=3, metavar="K", help="boxes (1-4)")
    parser.add_argument("--no-gif", action="store_true", help="skip the rendered GIF")
    add_plant(parser)
    add_output(parser, "out/demo")


def run(args: argparse.Namespace) -> int:
    if not (1 <= args.objects <= 4):
        raise ValueError(f"--objects must be in 1..4, got {args.objects}")
    out = output_dir(args.out)
    robot = robot_named(args.robot)
    gif = None if args.no_gif else _GifRecorder(every=round(1.0 / (_FPS * 0.002)))
    t0 = time.perf_counter()
    result = run_pick_place(
        args.seed, "spherify", robot, args.objects, trace=True, on_step=gif, kind=args.plant
    )
    wall = time.perf_counter() - t0
    row = result.as_dict()
    summary = summarize([row])
    files = [
        plot_run(result.trace, robot, out / "run.png", f"{row['controller']}, seed {args.seed}")
    ]
    note = ""
    if gif is not None:
        gif.close()
        if gif.frames:
            files.append(write_gif(out / "pick_place.gif", gif.frames, fps=_FPS))
        else:
            note = f"no GIF: {gif.problem}"
    files.append(out / "demo.json")
    text = write_json(
        {"plant": args.plant.spec, "runs": [row], "summary": summary}, out / "demo.json"
    )
    if args.json:
        print(text)
        return 0 if row["success"] else 1
    print(format_table(summary, plant=args.plant.spec))
    print()
    for obj in row["objects"]:
        print(
            f"  {obj['box']:6s} {obj['kind']:9s} {'placed' if obj['success'] else 'FAILED':7s}"
            f" {1000 * obj['error_m']:5.1f} mm  {obj['yaw_error_deg']:4.1f} deg"
        )
    print(
        f"\nsimulated {result.cycle_time_s:.1f} s in {wall:.1f} s"
        f" ({result.cycle_time_s / wall:.1f}x real time)"
    )
    if note:
        print(note)
    print("wrote " + ", ".join(str(f) for f in files))
    return 0 if row["success"] else 1
