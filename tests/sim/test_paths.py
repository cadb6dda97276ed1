"""The singular-path suite with our controller on the MuJoCo plant: the acceptance
properties (no band entry, no limit violation), and the ``spherify paths --json`` schema."""

import json

import numpy as np
import pytest
from spherify.models import singularities as S
from spherify.sim.cli import main
from spherify.sim.scenarios.paths import PATH_NAMES, build_path, run_path

from spherify import models

R = models.UR10E


@pytest.mark.parametrize("name", PATH_NAMES)
def test_paths_are_built_to_cross_their_band(name):
    path = build_path(name, R)
    dh = models.DHModel(R)
    assert np.abs(dh.fk(path.q0) - path.reference.poses[0]).max() < 1e-9
    # Sample the exact IK along the reference: it must reach into the band it is named for.
    q, seen = path.q0, {"elbow": 9.0, "wrist": 9.0, "shoulder": 9.0, "q2": 9.0}
    for t in np.linspace(0.0, path.reference.duration, 400):
        T, _ = path.reference.sample(t)
        q_new = models.ik.nearest(T, R, q)
        if q_new is None:  # beyond reach, or the wrist point inside the shoulder cylinder
            p5 = T[:3, 3] - R.d6 * T[:3, 2]
            seen["shoulder" if np.hypot(p5[0], p5[1]) <= R.d4 else "elbow"] = 0.0
            continue
        q = q_new
        m = S.margins(q, R)
        seen["elbow"] = min(seen["elbow"], abs(float(m["elbow"])))
        seen["wrist"] = min(seen["wrist"], abs(float(m["wrist"])))
        seen["shoulder"] = min(seen["shoulder"], abs(float(m["shoulder"])))
        seen["q2"] = min(seen["q2"], abs(float(m["shoulder_decoupled"])))
    band = {
        "wrist": ("wrist", S.BANDS["wrist"]),
        "elbow": ("elbow", S.BANDS["elbow"]),
        "shoulder": ("shoulder", S.BANDS["shoulder"]),
        "q2_model": ("q2", 1e-3),
    }
    if name == "combined":
        assert all(seen[k] < S.BANDS[k] for k in ("elbow", "wrist", "shoulder"))
    else:
        key, limit = band[name]
        assert seen[key] < limit, seen


@pytest.mark.parametrize("controller", ["spherify-tcp", "spherify-decoupled"])
@pytest.mark.parametrize("name", PATH_NAMES)
def test_ours_enters_no_band_and_violates_no_limit(name, controller):
    row = run_path(build_path(name, R), controller, R)
    assert row["band_entries"] == 0, row
    assert row["limit_violations"] == 0, row
    assert row["min_margins"]["wrist_deg"] > 2.0 and row["min_margins"]["elbow_deg"] > 2.0
    assert row["min_margins"]["shoulder_m"] > 0.02


def test_paths_json_schema(capsys, tmp_path):
    code = main(
        [
            "paths",
            "--json",
            "--path",
            "wrist",
            "--controller",
            "spherify",
            "--controller",
            "dls",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"paths"} and len(out["paths"]) == 2
    for row in out["paths"]:
        assert set(row) >= {
            "path",
            "controller",
            "band_entries",
            "limit_violations",
            "min_margins",
            "rms_err_m",
            "final_err_m",
            "halted",
        }
    assert [r["controller"] for r in out["paths"]] == ["spherify-tcp", "dls"]
    assert (tmp_path / "paths.json").exists()


def test_unknown_path_is_one_clear_error(capsys):
    with pytest.raises(SystemExit):
        main(["paths", "--path", "nowhere"])
    assert "invalid choice" in capsys.readouterr().err
