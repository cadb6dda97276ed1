"""The Panda's singular-path suite on its MuJoCo plant: each path runs into the set it is
named for (checked on the exact joint motion, or beyond the reach), and our controller
enters no band, violates no limit and completes every reachable path."""

import json

import numpy as np
import pytest
from spherify.models import PANDA
from spherify.models.chain import ChainModel
from spherify.sim.cli import main
from spherify.sim.scenarios.paths import ARM_PATH_NAMES, build_path, run_path

CHAIN = ChainModel(PANDA)


@pytest.mark.parametrize("name", ["wrist", "shoulder"])
def test_exact_tracking_enters_the_band_the_path_is_named_for(name):
    """Damped least squares tracks these reachable paths exactly (RMS TCP error below 3 mm):
    on the way it enters the band of the path's set, so a controller that stays out
    must use the redundancy or leave the path."""
    path = build_path(name, PANDA)
    assert np.abs(CHAIN.fk(path.q0) - path.reference.poses[0]).max() < 1e-12
    row = run_path(path, "dls", PANDA)
    assert row["rms_err_m"] < 3e-3
    assert row["band_steps"][name] > 0, row


def test_the_elbow_line_ends_beyond_the_reach():
    end = build_path("elbow", PANDA).reference.poses[-1][:3, 3]
    shoulder = np.array([0.0, 0.0, PANDA.d[0]])  # axes 1-3 meet here
    # Franka's datasheet reach is 855 mm; ArmParams.reach bounds it from above.
    assert np.linalg.norm(end - shoulder) > PANDA.reach


@pytest.mark.parametrize("name", ARM_PATH_NAMES)
def test_ours_enters_no_band_violates_no_limit_and_completes(name):
    row = run_path(build_path(name, PANDA), "spherify-tcp", PANDA)
    assert row["band_entries"] == 0, row
    assert row["limit_violations"] == 0, row
    m = row["min_margins"]
    assert m["wrist_deg"] > 2.0 and m["elbow_deg"] > 2.0 and m["shoulder_m"] > 0.02
    if name in ("wrist", "shoulder"):  # reachable: tracked to the end within 1 cm
        assert row["time_to_complete_s"] is not None and row["rms_err_m"] < 0.01
    else:  # ends beyond the reach: stops short, safely
        assert row["final_err_m"] > 0.1


def test_paths_cli_for_the_panda(capsys, tmp_path):
    """``spherify paths --robot panda --json``: the DLS row enters the wrist band."""
    code = main(
        ["paths", "--robot", "panda", "--path", "wrist", "--controller", "dls", "--json",
         "--out", str(tmp_path)]
    )  # fmt: skip
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "panda"
    (row,) = out["paths"]
    assert row["band_entries"] > 0 and row["min_margins"]["wrist_deg"] < 2.0


def test_ur_only_options_are_clear_errors(capsys):
    assert main(["paths", "--robot", "panda", "--path", "q2_model"]) != 0
    assert "q2_model: not a path of panda" in capsys.readouterr().err
    assert main(["paths", "--robot", "panda", "--controller", "spherify-decoupled"]) != 0
    assert "not available for panda" in capsys.readouterr().err
