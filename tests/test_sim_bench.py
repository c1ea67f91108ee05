"""Tests of sim.scenarios and sim.bench: the scenario table, the parallel runner, the report."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from sim.__main__ import main as sim_main
from sim.bench import format_table, run_bench, run_scenario
from sim.scenarios import THESIS, Scenario, scenarios
from sim.walk import WalkParameters

FAST = {"settle_time": 0.1, "start_duration": 0.8, "start_transfer": 0.3, "hold_time": 0.3}


def test_scenario_table() -> None:
    full, quick = scenarios(), scenarios(quick=True)
    assert [s.name for s in full] == [s.name for s in quick]
    names = {s.name for s in full}
    assert {"no_stabilizer", "stabilizer", "constant_height", "no_replan", "long_walk"} <= names
    for s in full:
        if s.name in ("no_stabilizer", "stabilizer", "constant_height", "no_replan"):
            # every thesis scenario with both controllers, the thesis' own controller
            assert {r.params.controller for r in full if r.name == s.name} == {"pinv", "qp"}
            assert s.params.com_damping == THESIS["com_damping"]
            assert s.params.load_feedforward == THESIS["load_feedforward"]
            p = s.params
            assert (p.period, p.double_support_ratio, p.single_support_length) == (1.0, 0.1, 0.05)
    by = {(s.name, s.params.controller): s.params for s in full}
    assert not by["no_stabilizer", "qp"].stabilizer
    assert not by["no_replan", "pinv"].replan
    assert not by["stabilizer", "qp"].constant_height and by["constant_height", "qp"].constant_height
    assert by["long_walk", "qp"].steps == 200 and by["long_walk", "qp"].qp_solver == "osqp"
    assert by["fast_walk", "qp"].period < 1.0 and by["fast_walk", "qp"].steps == 200
    for q, f in zip(quick, full, strict=True):
        assert q.params.steps <= f.params.steps
        assert replace(q.params, steps=f.params.steps) == f.params


def test_parallel_runner_matches_direct_run() -> None:
    row = Scenario("tiny", "one step", "-", WalkParameters(steps=1, controller="pinv", **FAST))
    direct = run_scenario(row)
    results, wall = run_bench([row], workers=1, progress=False)
    assert len(results) == 1 and wall > 0.0
    got = results[0]
    # The simulation is deterministic: a worker process gives the same walk.
    for key in ("steps_completed", "fell", "com_rms_xy", "zmp_rms_xy", "swing_rms", "ticks"):
        assert got[key] == direct[key], key
    assert got["scenario"] == "tiny" and got["parameters"]["steps"] == 1
    table = format_table(results)
    lines = table.splitlines()
    assert len(lines) == 3 and lines[0].count("|") == 13
    assert "| one step | pinv | 1 / 1 | no, stopped |" in lines[2]


def test_bench_cli_rejects_unknown_scenario(tmp_path: object) -> None:
    out = tmp_path / "b.json"  # type: ignore[operator]
    assert sim_main(["bench", "--only", "nope", "--json", str(out), "--no-progress"]) == 2
    assert not out.exists()


def test_bench_cli_writes_json(tmp_path: object, monkeypatch: pytest.MonkeyPatch) -> None:
    import sim.bench as bench

    row = Scenario("tiny", "one step", "-", WalkParameters(steps=1, controller="pinv", **FAST))
    monkeypatch.setattr(bench, "scenarios", lambda quick=False, base=None: [row])
    out = tmp_path / "b.json"  # type: ignore[operator]
    assert sim_main(["bench", "--quick", "--workers", "1", "--json", str(out), "--no-progress"]) == 0
    d = json.loads(out.read_text())
    assert d["quick"] is True and d["workers"] == 1 and len(d["results"]) == 1
    r = d["results"][0]
    assert r["steps_requested"] == 1 and r["steps_completed"] == 1 and r["fell"] is False
    assert d["table"].splitlines()[2].startswith("| one step | pinv | 1 / 1 |")


def test_zmp_push_rows_compare_the_qp_with_and_without_the_zmp_constraint() -> None:
    rows = [s for s in scenarios(quick=True) if s.name == "zmp_push"]
    assert [(s.params.controller, s.params.zmp_constraint) for s in rows] == [
        ("qp", False),
        ("qp", True),
    ]
    for s in rows:  # the same push on the same walk, otherwise the defaults
        assert s.push is not None and (s.push.force, s.push.direction, s.push.step) == (200.0, "-y", 3)
        assert s.push.step <= s.params.steps
        assert replace(s.params, zmp_constraint=False) == rows[0].params
    assert all(s.push is None for s in scenarios() if s.name not in ("zmp_push", "feedback_push"))
