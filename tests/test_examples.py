"""The examples users copy run and print what they promise (short settings)."""

import runpy
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(
    "script, argv, expect",
    [
        ("embed_loop.py", ["--seconds", "3.5"], "final TCP error 0.0"),
        ("mink_pipeline.py", [], "with SingularityLimit 4.0"),
        ("latency_benchmark.py", ["--steps", "200"], "mink solve_ik (daqp)"),
        ("pick_place_scripted.py", ["--no-render"], ""),
        ("panda_redundancy.py", ["--seconds", "3"], "wrist 4.0 deg (barriers at 4.0)"),
        ("ur_rtde_loop.py", ["--fake"], "final state: done"),
    ],
)
def test_example_runs(script, argv, expect, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", [script, *argv])
    try:
        runpy.run_path(str(EXAMPLES / script), run_name="__main__")
    except SystemExit as exc:
        assert exc.code in (0, None)
    assert expect in capsys.readouterr().out
