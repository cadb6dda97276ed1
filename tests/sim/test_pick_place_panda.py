"""Pick-and-place with the 7-DoF Panda on its MuJoCo plant: the generated cell is feasible
for it, and our controller places every box without a band entry or a limit violation."""

import json
import math

from spherify.models import PANDA
from spherify.sim.cli import main
from spherify.sim.scenarios.pick_place import generate_tasks, run_pick_place


def test_cells_stay_where_the_panda_turns():
    """Boxes and targets within the azimuths q1 can face; the scan pose is the TCP of a
    configuration 6-10 deg from the wrist set q6 = pi."""
    limit = PANDA.q_max[0]
    for seed in range(3):
        _, tasks = generate_tasks(seed, PANDA, 3)
        assert sorted(t.kind for t in tasks) == ["opposite", "reach", "scan"]
        for t in tasks:
            for xy in (t.box.xy, t.target.xy):
                assert abs(math.atan2(xy[1], xy[0])) < limit
        (scan,) = [t for t in tasks if t.kind == "scan"]
        assert scan.scan_pose is not None and abs(scan.scan_pose[2, 2]) < 0.6  # tool tilted


def test_ours_places_every_box_with_no_band_entry_and_no_violation():
    result = run_pick_place(0, "spherify", PANDA, 2)  # seed 0: the scan, the opposite side
    assert [o["kind"] for o in result.objects] == ["scan", "opposite"]
    assert result.success, result.objects
    m = result.metrics
    assert m["band_entries"] == 0 and m["limit_violations"] == 0, m
    assert m["min_margins"]["wrist_deg"] > 2.0 and m["min_margins"]["shoulder_m"] > 0.02
    for o in result.objects:
        assert o["error_m"] < 0.01 and o["yaw_error_deg"] < 5.0


def test_pick_place_cli_for_the_panda(capsys, tmp_path):
    code = main(
        ["pick-place", "--robot", "panda", "--runs", "1", "--objects", "1", "--json",
         "--out", str(tmp_path)]
    )  # fmt: skip
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "panda"
    (run,) = out["runs"]
    assert run["success"] and run["band_entries"] == 0 and run["limit_violations"] == 0
    assert (tmp_path / "pick_place.json").exists()
    assert main(["pick-place", "--robot", "panda", "--controller", "spherify-decoupled"]) == 2
    assert "not available for panda" in capsys.readouterr().err
