"""CLI (python -m lipm_opt period|step) and benchmark script: outputs checked against the library."""

import json

import numpy as np
import pytest

from lipm_opt import GaitParameters, Lipm, plan_step, plan_stop, solve_period
from lipm_opt.__main__ import main
from lipm_opt.bench import _table, run


def test_period_json_matches_library(capsys):
    assert main(["period", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = solve_period(Lipm(0.59), 0.5, 0.25, 0.1, 4, 0.0, 1.0, 0.0)
    np.testing.assert_allclose(out["roots"], ref.roots, rtol=1e-14)
    assert out["period"] == pytest.approx(ref.period, rel=1e-14)
    assert out["step_length"] == pytest.approx(0.5 * ref.period, rel=1e-14)


def test_step_json_matches_library(capsys):
    args = [
        "step",
        "--policy",
        "measured",
        "--com-pos",
        "-0.07",
        "0.02",
        "--com-vel",
        "0.38",
        "0.31",
        "--json",
    ]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    ref = plan_step(
        GaitParameters(), (-0.07, 0.02), (0.38, 0.31), (0.0, 0.1), "left", (0.0, -0.1, 0.0), 0.0
    )
    np.testing.assert_allclose(out["step_length"], ref.step_length, rtol=1e-14)
    np.testing.assert_allclose(out["footholds"], ref.footholds, rtol=1e-14)
    assert main(["step", "--stop", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    gait = GaitParameters(velocity_policy="thesis")
    ref = plan_stop(gait, (0.0, 0.0), (0.0, 0.0), (0.0, 0.1), "left", (0.0, -0.1, 0.0), 0.0)
    np.testing.assert_allclose(out["landing"], ref.landing, atol=1e-14)
    np.testing.assert_allclose(out["final_zmp"], [0.0, 0.0], atol=1e-14)  # midway between the feet


def test_plots_and_summary(tmp_path, capsys):
    for cmd, name in (("period", "p.png"), ("step", "s.png")):
        path = tmp_path / name
        assert main([cmd, "--plot", str(path)]) == 0
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
        text = capsys.readouterr().out
        assert text.startswith("lipm_opt: case") and str(path) in text


def test_errors_exit_codes(capsys):
    assert main(["period", "--r", "1.5"]) == 2
    assert "double_support_ratio must be" in capsys.readouterr().err
    assert main(["period", "--com-vel", "5"]) == 1
    assert "largest reachable" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["step", "--stance", "middle"])


def test_bench_runs_and_reports(tmp_path):
    result = run(calls=3)
    rows = result["rows"]
    assert rows["case I all roots + trajectories, solve_period, n=4"]["roots"] == pytest.approx(
        list(solve_period(Lipm(0.59), 0.5, 0.25, 0.1, 4, 0.0, 0.9, 0.0).roots), rel=1e-12
    )
    for key in ("case II 2D replan, plan_step, n=3", "CoM (pos, vel, acc) at 1000 instants, 2D"):
        assert rows[key]["calls"] == 3 and rows[key]["median_us"] > 0
    assert (
        "skipped" in rows["Drake ZmpPlanner.Plan(), 4 steps"]
        or "drake" in rows["Drake ZmpPlanner.Plan(), 4 steps"]
    )
    table = _table(result)
    assert "median µs" in table and "case II 2D replan" in table
    json.dumps(result)
