"""Figures of the closed-loop evaluation (matplotlib, Agg backend, no pyplot state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from spherify.models import panda_singularities, singularities
from spherify.models.arm import ArmParams
from spherify.models.robots import RobotParams

__all__ = ["plot_run", "plot_controllers"]


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _distances(q: np.ndarray, robot: RobotParams | ArmParams):
    """Angles (deg) and distances (m) to the singular sets along ``q`` (N, n), by label."""
    if isinstance(robot, ArmParams):  # the Panda's decoupled sets
        m = panda_singularities.margins(q, robot)
        angles = {
            "elbow (q4 to q4s)": m["elbow"],
            "wrist (q6 to a multiple of pi)": m["wrist"],
        }
        return angles, {"sqrt(Sigma) shoulder factor": m["shoulder"]}
    m = singularities.margins(q, robot)
    angles = {"elbow": np.sin(q[:, 2]), "wrist": np.sin(q[:, 4])}
    lengths = {
        "|S| structural shoulder": m["shoulder"],
        "|a2 c2 + a3 c23| (paper's q2 set)": m["shoulder_decoupled"],
    }
    return angles, lengths


def plot_run(trace: dict, robot: RobotParams | ArmParams, path: Path, title: str = "") -> Path:
    """Margins (elbow and wrist angle to the singular set in deg, shoulder distance in m) and
    joint speeds over the limit, over time, for one run's ``trace`` (t, q, qd)."""
    t, q, qd = np.asarray(trace["t"]), np.asarray(trace["q"]), np.asarray(trace["qd"])
    angles, lengths = _distances(q, robot)
    fig = Figure(figsize=(9, 6.5))
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    for label, sine in angles.items():
        ax1.plot(t, np.degrees(np.abs(np.arcsin(np.clip(sine, -1.0, 1.0)))), label=label)
    ax1.axhline(2.0, color="r", ls="--", lw=1, label="band (2 deg)")
    ax1.set_ylabel("angle to singular (deg)")
    ax1.set_ylim(bottom=0)
    ax1.legend(loc="upper right", fontsize=8)
    for k, (label, value) in enumerate(lengths.items()):
        ax2.plot(t, np.abs(value), label=label, alpha=1.0 if k == 0 else 0.7)
    ax2.axhline(singularities.BANDS["shoulder"], color="r", ls="--", lw=1, label="band (0.02 m)")
    ax2.set_ylabel("distance (m)")
    ax2.set_ylim(bottom=0)
    ax2.legend(loc="upper right", fontsize=8)
    ratio = np.abs(qd) / np.array(robot.qd_max)
    for j in range(robot.dof):
        ax3.plot(t, ratio[:, j], lw=0.8, label=f"q{j + 1}")
    ax3.axhline(1.0, color="r", ls="--", lw=1)
    ax3.set_ylabel("|qd| / qd_max")
    ax3.set_xlabel("time (s)")
    ax3.legend(loc="upper right", fontsize=7, ncol=6)
    if title:
        ax1.set_title(title)
    return _save(fig, path)


def plot_controllers(summary: dict, path: Path) -> Path:
    """Success rate and mean cycle time per controller, from the pick-place summary."""
    names = list(summary)
    success = [100.0 * summary[n]["success_rate"] for n in names]
    cycle = [summary[n]["mean_cycle_time_s"] or 0.0 for n in names]
    fig = Figure(figsize=(8, 3.5))
    ax1, ax2 = fig.subplots(1, 2)
    ax1.bar(names, success, color="tab:green")
    ax1.set_ylabel("success (%)")
    ax1.set_ylim(0, 105)
    ax2.bar(names, cycle, color="tab:blue")
    ax2.set_ylabel("mean cycle time (s)")
    for ax in (ax1, ax2):
        ax.tick_params(axis="x", labelrotation=20, labelsize=8)
    return _save(fig, path)
