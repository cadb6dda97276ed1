"""A short pick-and-place cell with our controller on the plant (the acceptance
properties), the task generator's hard cases, and the ``--json`` schema."""

import json
import math

import numpy as np
import pytest
from spherify.sim.cli import main
from spherify.sim.scenarios.pick_place import generate_tasks, run_pick_place

from spherify import models


def test_generator_makes_the_hard_transfers():
    for seed in range(5):
        cell, tasks = generate_tasks(seed, models.UR10E, 3)
        kinds = {t.kind: t for t in tasks}
        assert set(kinds) == {"opposite", "reach", "scan"}
        opp = kinds["opposite"]
        a, b = np.array(opp.box.xy), np.array(opp.target.xy)
        # the straight transfer line passes within 0.3 m of the base axis
        dist = abs(a[0] * b[1] - a[1] * b[0]) / np.linalg.norm(b - a)
        assert 0.05 - 1e-9 <= dist <= 0.3 + 1e-9 and np.dot(a, b) < 0.0  # UR10e: no scaling
        # the reach target is farther out than any box
        assert np.hypot(*kinds["reach"].target.xy) > max(np.hypot(*t.box.xy) for t in tasks)
        # the scan pose puts the wrist 6-10 deg from its singularity on the home branch
        scan = kinds["scan"].scan_pose
        assert scan is not None and abs(scan[2, 2]) < 0.3
    assert generate_tasks(3)[1][0].box == generate_tasks(3)[1][0].box  # seeded


@pytest.mark.parametrize("controller", ["spherify-tcp", "spherify-decoupled"])
def test_short_cell_succeeds_without_band_entries(controller):
    result = run_pick_place(1, controller, models.UR10E, n_objects=2)
    row = result.as_dict()
    assert row["success"], row["objects"]
    assert row["band_entries"] == 0 and row["limit_violations"] == 0, row
    assert row["min_margins"]["wrist_deg"] > 2.0 and row["min_margins"]["shoulder_m"] > 0.02
    assert math.isfinite(row["cycle_time_s"]) and row["cycle_time_s"] > 5.0


def test_pick_place_json_schema(capsys, tmp_path):
    code = main(
        [
            "pick-place",
            "--runs",
            "1",
            "--objects",
            "1",
            "--seed",
            "2",
            "--json",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"runs", "summary"}
    (run,) = out["runs"]
    for key in (
        "seed",
        "controller",
        "success",
        "band_entries",
        "limit_violations",
        "cycle_time_s",
        "min_margins",
        "min_sigma",
    ):
        assert key in run
    assert run["controller"].startswith("spherify") and run["seed"] == 2
    assert (tmp_path / "pick_place.json").exists() and (tmp_path / "controllers.png").exists()


def test_bad_arguments_are_one_line_errors(capsys):
    assert main(["pick-place", "--runs", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--runs" in err


def test_fast_wrist_ur3e_stays_out_of_the_shoulder_band():
    # The UR3e's wrists turn at 6.3 rad/s: the curvature of S must enter the braking curve
    # (without it this cell entered the shoulder band for 153 control steps).
    row = run_pick_place(0, "spherify-tcp", models.UR3E, n_objects=2).as_dict()
    assert row["band_entries"] == 0 and row["limit_violations"] == 0, row
