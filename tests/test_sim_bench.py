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
            assert s.params.torso_orientation_gain == (55.0, 55.0, 55.0)  # table A.1's K_0,or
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


def test_thesis_rows_run_table_a1_torso_gain_on_every_robot() -> None:
    """On walk defaults with other torso gains (a description may set them) the thesis rows keep
    table A.1's K_0,or = 55 1/s on every axis; the project's rows keep the defaults'."""
    from sim.walk import walk_parameters

    base = walk_parameters("talos", torso_orientation_gain=(10.0, 80.0, 55.0))
    for s in scenarios(quick=True, base=base):
        thesis = s.name in ("no_stabilizer", "stabilizer", "constant_height", "no_replan")
        want = (55.0, 55.0, 55.0) if thesis else base.torso_orientation_gain
        assert s.params.torso_orientation_gain == want, s.name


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
    monkeypatch.setattr(bench, "studies", lambda quick=False, base=None: [])
    out = tmp_path / "b.json"  # type: ignore[operator]
    assert sim_main(["bench", "--quick", "--workers", "1", "--json", str(out), "--no-progress"]) == 0
    d = json.loads(out.read_text())
    assert d["quick"] is True and d["workers"] == 1 and len(d["results"]) == 1
    assert d["studies"] == [] and d["study_table"] == ""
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


# ------------------------------------------------------------------------------ study rows
def _push_walk(direction: str, phase: str, force: float, fell: bool) -> dict[str, object]:
    # a made-up cause per fall: the ZMP criterion above 200 N, the base height at or below
    cause = None if not fell else ("zmp_outside_support" if force > 200.0 else "base_height")
    return {"direction": direction, "phase": phase, "force": force, "fell": fell, "applied": True,
            "fall_cause": cause}  # fmt: skip


def test_push_map_summary_of_a_hand_built_scan() -> None:
    from sim.studies import push_map_line, push_map_summary

    forces = (150.0, 200.0, 250.0, 300.0)
    fell = {  # (direction, phase) -> the forces that fell; the known answer in the comments
        ("x", "mid"): {250.0, 300.0},  # 250
        ("x", "double"): {200.0, 300.0},  # 200, survives 250 above its first fall
        ("-x", "mid"): set(),  # > 300
        ("-x", "double"): {300.0},  # 300
        ("y", "mid"): {150.0, 200.0, 250.0, 300.0},  # 150
        ("y", "double"): set(),  # > 300
    }
    walks = [_push_walk(d, p, f, f in fs) for (d, p), fs in fell.items() for f in forces]
    s = push_map_summary(walks[::-1], ("x", "-x", "y"), ("mid", "double"), forces, 0.1)
    got = {(c["direction"], c["phase"]): c["min_fall_force"] for c in s["cells"]}
    assert got == {
        ("x", "mid"): 250.0,
        ("x", "double"): 200.0,
        ("-x", "mid"): None,
        ("-x", "double"): 300.0,
        ("y", "mid"): 150.0,
        ("y", "double"): None,
    }
    assert [c["survived_above"] for c in s["cells"]][:2] == [[], [250.0]]
    assert (s["walks"], s["fell"], s["non_monotone_cells"], s["not_applied"]) == (24, 9, 1, 0)
    x, y = s["axes"]["x"], s["axes"]["y"]
    # x: the smallest fall over +x and -x, 200 N x 0.1 s; not above the 30 N s target
    assert x["min_fall_impulse"] == pytest.approx(20.0) and x["cell"] == "+x double"
    assert x["met"] is False and x["directions"] == ["-x", "x"]
    assert y["min_fall_impulse"] == pytest.approx(15.0) and y["cell"] == "+y mid"
    line = push_map_line(s, ("mid", "double"))
    assert line["figure"] == "x: 20.0 N s (+x double), y: 15.0 N s (+y mid)"
    assert line["target"] == "x > 30 N s: not met, y > 25 N s: not met"
    assert "+x 250/200, -x >300/300, +y 150/>300" in line["detail"]
    assert "1 cell(s) survive a force above their first fall" in line["detail"]
    # 9 falls: 150, 200 (y mid), 200 (x double) at or below 200 N, the other 6 above
    assert s["fall_causes"] == {"zmp_outside_support": 6, "base_height": 3}
    assert "falls by cause: zmp_outside_support 6, base_height 3" in line["detail"]
    assert "LIPM" not in line["detail"] + line["figure"] + line["target"]  # no bounds given
    # with hand-given capture bounds [N s]: each cell carries its own, each axis its smallest
    bounds = {"x": {"mid": 50.0, "double": 40.0}, "-x": {"mid": 90.0, "double": 80.0},
              "y": {"mid": 60.0, "double": 26.0}}  # fmt: skip
    b = push_map_summary(walks, ("x", "-x", "y"), ("mid", "double"), forces, 0.1, bounds=bounds)
    assert {(c["direction"], c["phase"]): c["capture_bound"] for c in b["cells"]} == {
        (d, p): v for d, row in bounds.items() for p, v in row.items()
    }
    assert (b["axes"]["x"]["bound_min"], b["axes"]["x"]["bound_cell"]) == (40.0, "+x double")
    assert (b["axes"]["y"]["bound_min"], b["axes"]["y"]["bound_cell"]) == (26.0, "+y double")
    bl = push_map_line(b, ("mid", "double"))
    assert bl["figure"] == (
        "x: 20.0 N s (+x double, LIPM bound 40.0), y: 15.0 N s (+y mid, LIPM bound 60.0)"
    )
    assert bl["target"] == (
        "x > 30 N s: not met (LIPM bound 40.0 at +x double), "
        "y > 25 N s: not met (LIPM bound 26.0 at +y double)"
    )
    assert "LIPM capture bound [N s] (ideal stepping in the robot's limits): +x 50/40, " in bl["detail"]


def test_push_map_axis_without_a_fall_is_above_the_grid() -> None:
    from sim.studies import StudyError, push_map_line, push_map_summary

    walks = [
        _push_walk(d, "mid", f, d == "x" and f == 350.0) for d in ("x", "-y") for f in (250.0, 350.0)
    ]
    s = push_map_summary(walks, ("x", "-y"), ("mid",), (250.0, 350.0), 0.1)
    # x fell at 350 N: 35 N s > 30 N s; -y never fell up to 35 N s >= 25 N s
    assert s["axes"]["x"]["min_fall_impulse"] == pytest.approx(35.0) and s["axes"]["x"]["met"]
    assert s["axes"]["y"]["min_fall_impulse"] is None and s["axes"]["y"]["met"] is True
    assert push_map_line(s, ("mid",))["figure"] == "x: 35.0 N s (+x mid), y: > 35.0 N s"
    low = push_map_summary(walks[2:], ("-y",), ("mid",), (250.0, 350.0), 0.05)  # up to 17.5 N s
    assert low["axes"]["y"]["met"] is False and "x" not in low["axes"]
    with pytest.raises(StudyError, match="missing"):
        push_map_summary(walks[:3], ("x", "-y"), ("mid",), (250.0, 350.0), 0.1)
    with pytest.raises(StudyError, match="twice"):
        push_map_summary([*walks, walks[0]], ("x", "-y"), ("mid",), (250.0, 350.0), 0.1)


def test_gait_grid_summary_of_a_hand_built_grid() -> None:
    from sim.studies import gait_grid_line, gait_grid_summary

    def cell(T: float, r: float, d: float, done: int, cause: str | None) -> dict[str, object]:
        ok = done == 20 and cause is None
        return {"period": T, "double_support_ratio": r, "single_support_length": d,
                "survived": ok, "fell": cause is not None, "fall_time": 3.0 if cause else None,
                "fall_cause": cause, "steps_completed": done, "steps_requested": 20}  # fmt: skip

    walks = [
        cell(0.5, 0.1, 0.0, 20, None),
        cell(0.5, 0.2, 0.0, 3, "base_height"),  # fell in step 4
        cell(0.6, 0.3, 0.06, 0, "link_contact: knee"),  # fell in step 1
        cell(1.0, 0.1, 0.0, 20, None),
        cell(1.2, 0.1, 0.0, 12, None),  # ended without a fall before its last step
    ]
    s = gait_grid_summary(walks)
    assert (s["walked"], s["cells"], s["steps"]) == (2, 5, [20])
    assert [(c["period"], c["fall_step"], c["cause"]) for c in s["failing"]] == [
        (0.5, 4, "base_height"),
        (0.6, 1, "link_contact"),
        (1.2, None, "incomplete"),
    ]
    line = gait_grid_line(s)
    assert line["figure"] == "2 / 5 cells walked 20 steps"
    assert line["detail"] == (
        "failing: T 0.5 r 0.2 d_ss 0 (step 4, base_height); T 0.6 r 0.3 d_ss 0.06 "
        "(step 1, link_contact); T 1.2 r 0.1 d_ss 0 (incomplete)"
    )
    more = gait_grid_summary([*walks, cell(1.5, 0.3, 0.0, 5, "base_height")])
    assert gait_grid_line(more)["detail"].endswith(" +1 more")
    # the drive most often at its effort limit, when the walk reports one
    hot = {**cell(0.5, 0.3, 0.0, 6, "base_height"), "effort_saturation_joint": "right_hip_pitch",
           "effort_saturation_max": 0.376}  # fmt: skip
    s = gait_grid_summary([hot])
    assert (s["failing"][0]["effort_joint"], s["failing"][0]["effort_fraction"]) == (
        "right_hip_pitch",
        0.376,
    )
    assert gait_grid_line(s)["detail"] == (
        "failing: T 0.5 r 0.3 d_ss 0 (step 7, base_height; right_hip_pitch at its effort limit 38 %)"
    )
    assert s["walked_landing_error"] is None  # no walked cell
    # the walked cell whose swings landed farthest from their targets (failing cells left out)
    limp = [
        {**cell(0.5, 0.1, 0.03, 20, None), "landing_error_max": 0.1053},
        {**cell(1.0, 0.1, 0.0, 20, None), "landing_error_max": 0.0009},
        {**cell(0.5, 0.2, 0.0, 3, "base_height"), "landing_error_max": 0.3},
        cell(1.2, 0.2, 0.0, 20, None),  # a walk without the metric
    ]
    s = gait_grid_summary(limp)
    assert s["walked_landing_error"] == {"period": 0.5, "double_support_ratio": 0.1,
                                         "single_support_length": 0.03,
                                         "landing_error_max": 0.1053}  # fmt: skip
    assert gait_grid_line(s)["detail"].endswith(
        "; walked cells' largest landing error 105 mm (T 0.5 r 0.1 d_ss 0.03)"
    )


def test_study_rows_table_and_bad_input() -> None:
    from sim.push import PushError
    from sim.studies import GaitGridStudy, PushMapStudy, StudyError, studies

    full, quick = studies(), studies(quick=True)
    assert [s.name for s in full] == ["push_map"] * 4 + ["gait_grid"]
    assert [s.variant for s in full] == [
        "qp/osqp", "qp/osqp+fb", "qp/osqp+fb+ft", "qp/osqp+fb+fti", "qp/osqp+fb"
    ]  # fmt: skip
    push, push_fb, push_ft, push_fti, gait = full
    assert len(push.runs()) == 4 * 4 * 6
    assert len(push_fb.runs()) == len(push_ft.runs()) == len(push_fti.runs()) == 96
    assert replace(push_ft.params, feedback_free_time=False) == push_fb.params
    assert replace(push_fti.params, feedback_free_time=False) == push_fb.params
    assert push_ft.params.feedback_free_time is True
    assert push_ft.description.endswith("step time free (0.8-1.5 T)")
    assert push_fti.params.feedback_free_time == "infeasible"
    assert push_fti.description.endswith(
        "step time free (0.8-1.5 T) when the fixed-time plan is infeasible"
    )
    assert push.forces == (150.0, 200.0, 250.0, 300.0, 350.0, 400.0)
    pushes = {(r.push.direction, r.push.support, r.push.phase) for r in push.runs()}
    assert len(pushes) == 16 and ("-y", "double", 0.5) in pushes and ("x", "single", 0.2) in pushes
    assert all(r.params.steps == 4 and r.push.step == 2 and r.push.duration == 0.1 for r in push.runs())
    assert replace(push_fb.params, feedback_rate=0.0) == push.params
    assert push_fb.params.feedback_rate == 50.0
    assert len(gait.runs()) == 54 and len({r.key for r in gait.runs()}) == 54
    g = gait.params
    assert (g.velocity_policy, g.feedback_rate, g.steps, g.controller) == ("measured", 50.0, 60, "qp")
    assert [len(s.runs()) for s in quick] == [6, 6, 6, 6, 3] and quick[4].params.steps == 10
    base = WalkParameters(steps=2)
    with pytest.raises(StudyError, match="directions"):
        PushMapStudy(base, ("z",), ("mid",), (100.0,))
    with pytest.raises(StudyError, match=r"step must be an integer in \[1, 2\]"):
        PushMapStudy(base, ("x",), ("mid",), (100.0,), step=3)
    with pytest.raises(PushError, match="force"):
        PushMapStudy(base, ("x",), ("mid",), (-1.0,))
    with pytest.raises(StudyError, match="cells"):
        GaitGridStudy(base, ())
    with pytest.raises(ValueError, match="period"):
        GaitGridStudy(base, ((-1.0, 0.1, 0.0),))


def test_study_rows_run_on_the_bench_pool_match_their_own_walks(
    tmp_path: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two tiny study rows through ``sim bench --only``: each figure equals the one rebuilt
    from the same walks run directly (PushSimulation, WalkSimulation) in this process."""
    import sim.bench as bench
    from sim.push import Push, PushSimulation
    from sim.studies import GaitGridStudy, PushMapStudy
    from sim.walk import WalkSimulation

    base = WalkParameters(steps=2, **FAST)
    push = PushMapStudy(base, ("x",), ("mid",), (50.0, 1000.0), step=1)
    gait_base = replace(base, steps=3, velocity_policy="measured", feedback_rate=50.0)
    gait = GaitGridStudy(gait_base, ((1.0, 0.1, 0.05), (0.6, 0.3, 0.06)))
    monkeypatch.setattr(bench, "studies", lambda quick=False, base=None: [push, gait])
    out = tmp_path / "b.json"  # type: ignore[operator]
    argv = ["bench", "--only", "push_map", "gait_grid", "--json", str(out), "--no-progress"]
    assert sim_main(argv) == 0
    d = json.loads(out.read_text())
    assert d["results"] == [] and [s["study"] for s in d["studies"]] == ["push_map", "gait_grid"]
    p, g = d["studies"]
    # the push map: the smallest force whose own PushSimulation fell
    direct = {f: PushSimulation(base, Push(f, "x", 0.1, 1, 0.5)).run() for f in (50.0, 1000.0)}
    fallen = [f for f, res in direct.items() if res.report.fell]
    assert fallen == [1000.0]  # the grid brackets a fall (else the figure is not tested)
    cell = p["summary"]["cells"][0]
    assert cell["min_fall_force"] == min(fallen) and cell["fell"] == [False, True]
    assert p["summary"]["axes"]["x"]["min_fall_impulse"] == pytest.approx(direct[1000.0].impulse)
    for w in p["walks"]:
        res = direct[w["force"]]
        assert (w["fell"], w["steps_completed"]) == (res.report.fell, res.report.steps_completed)
    bound = cell["capture_bound"]  # the row's LIPM capture bound of the cell, on its figure
    assert 0.0 < bound < 1000.0
    assert f"x: 100.0 N s (+x mid, LIPM bound {bound:.1f})" in d["study_table"]
    assert "+x 1000" in d["study_table"]
    # the gait grid: the cells whose own WalkSimulation walked every step
    ran = []
    for T, r, ds in gait.cells:
        rep = WalkSimulation(replace(gait_base, period=T, double_support_ratio=r,
                                     single_support_length=ds)).run()  # fmt: skip
        ran.append((rep.fell, rep.steps_completed, rep.stopped))
    assert ran[0] == (False, 3, True) and ran[1][0]  # one cell walks, one falls
    assert g["summary"]["walked"] == sum(not f and n == 3 and s for f, n, s in ran) == 1
    (fail,) = g["summary"]["failing"]
    assert (fail["period"], fail["fall_step"]) == (0.6, ran[1][1] + 1)
    table = d["study_table"]
    assert "1 / 2 cells walked 3 steps | all cells (issue 11: 60 steps) | failing: T 0.6" in table
