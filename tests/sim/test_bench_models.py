"""``spherify bench-models`` runs and reports every row (timings are not checked)."""

import json

from spherify.sim.cli import main

ROW_NAMES = (
    "DHModel.fk",
    "DHModel.jacobian",
    "DecoupledModel.jacobian",
    "margins_with_gradients",
    "ik.solve / ik.solve_batch",
)

QUICK = ["bench-models", "--batch", "100", "--repeat", "2", "--min-time", "0.002"]


def test_table_has_every_row(capsys):
    assert main(QUICK) == 0
    out = capsys.readouterr().out
    for name in ROW_NAMES:
        assert name in out
    assert "batch 100" in out and "targets:" in out


def test_json_has_every_row(capsys):
    assert main([*QUICK, "--robot", "ur3e", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["robot"] == "ur3e" and data["batch"] == 100
    assert [row["name"] for row in data["rows"]] == list(ROW_NAMES)
    for row in data["rows"]:
        assert row["single_us"] > 0 and row["batch_ms"] > 0 and row["batch_per_s"] > 0
    assert set(data["targets"]) >= {"margins_single_met", "margins_batch_met"}


def test_bad_arguments_are_one_line_errors(capsys):
    assert main(["bench-models", "--batch", "0"]) == 2
    assert main(["bench-models", "--robot", "ur99"]) == 2
    err = capsys.readouterr().err
    assert "--batch must be >= 1" in err and "unknown robot" in err
