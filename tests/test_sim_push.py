"""Tests of sim.push: the applied impulse, survival and fall detection, the search, the CLI.

References: MuJoCo's own total linear momentum (subtree CoM Jacobian of the base times the mass)
balanced against its contact forces (``mj_contactForce``) and gravity, a brute-force scan of a
synthetic survival threshold for the bisection, and the walk's own fall report.
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

import sim.push as push_mod
from sim.__main__ import SUBCOMMANDS
from sim.__main__ import main as sim_main
from sim.push import (
    Push,
    PushError,
    PushResult,
    PushSimulation,
    format_table,
    grid_cells,
    push_parameters,
    run_grid,
    run_push,
    search_max_force,
)
from sim.walk import WalkParameters

#: Shorter stand, start and hold phases for CI time.
FAST = {"settle_time": 0.1, "start_duration": 0.8, "start_transfer": 0.3, "hold_time": 0.3}


def _params(**kw: object) -> WalkParameters:
    return WalkParameters(**{"steps": 2, "controller": "pinv", **FAST, **kw})  # type: ignore[arg-type]


def _momentum(m: mujoco.MjModel, d: mujoco.MjData, body: int, jac: np.ndarray) -> np.ndarray:
    """Total linear momentum of the robot [N s]: mass times the subtree CoM velocity."""
    mujoco.mj_jacSubtreeCom(m, d, jac, body)
    return float(m.body_subtreemass[body]) * (jac @ d.qvel)


def _external_force(m: mujoco.MjModel, d: mujoco.MjData, body: int) -> np.ndarray:
    """Contact forces on the robot plus its weight [N] (world frame), as used in the last step."""
    total = float(m.body_subtreemass[body]) * np.asarray(m.opt.gravity, dtype=float)
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        mujoco.mj_contactForce(m, d, i, f6)
        f_world = c.frame.reshape(3, 3).T @ f6[:3]  # force of geom1 on geom2
        robot_is_geom2 = m.body_rootid[m.geom_bodyid[c.geom2]] == body
        total += f_world if robot_is_geom2 else -f_world
    return total


@pytest.mark.parametrize(
    "push",
    [
        Push(force=120.0, direction="-y", duration=0.05, step=1, phase=0.4),
        Push(force=120.0, direction="x+y", duration=0.05, step=1, phase=0.5, support="double"),
    ],
    ids=["-y single support", "x+y double support"],
)
def test_impulse_equals_force_times_duration_by_momentum_balance(push: Push) -> None:
    ps = PushSimulation(_params(), push)
    m, d = ps.walk.model, ps.data
    body = ps.base_id
    jac = np.zeros((3, m.nv))
    dt = float(m.opt.timestep)
    rows = []  # (time at the start of the physics step, Δp, ∫(contact + gravity) dt)
    p_prev = _momentum(m, d, body, jac)
    while ps.step():
        p_now = _momentum(m, d, body, jac)
        rows.append((float(d.time) - dt, p_now - p_prev, dt * _external_force(m, d, body)))
        p_prev = p_now
        if ps.push_end is not None and d.time > ps.push_end + 0.01:
            break
    assert ps.push_start is not None and ps.push_end is not None
    lo, hi = ps.push_start - 0.005 - 1e-9, ps.push_end + 0.005 - 1e-9
    window = [(dp, fe) for t, dp, fe in rows if lo <= t < hi]
    assert len(window) == 50 + 10
    residual = sum(dp - fe for dp, fe in window)
    change = sum(dp for dp, _ in window)
    n = round(0.05 / dt)
    expected = (
        120.0
        * np.array(
            {"-y": (0.0, -1.0, 0.0), "x+y": (math.sqrt(0.5), math.sqrt(0.5), 0.0)}[push.direction]
        )
        * (n * dt)
    )
    assert ps.push_end - ps.push_start == pytest.approx(n * dt, abs=1e-9)  # type: ignore[operator]
    np.testing.assert_allclose(residual, expected, atol=1e-3 * 6.0)  # 0.1 % of 6 N s
    # The balance matters: the momentum change alone is not F Δt (the contacts react).
    assert np.linalg.norm(change - expected) > 0.1
    res = ps.result()
    assert res.impulse == pytest.approx(6.0, abs=1e-9) and res.applied
    rec = res.report.steps[0]
    p = ps.walk.params
    if push.support == "single":  # at 40 % of the first step's planned single support
        start = rec["t0"] + 0.4 * p.swing_duration
    else:  # at half the double support r T after the first step's touchdown
        start = rec["t0"] + rec["touchdown"] + 0.5 * p.double_support_ratio * p.period
    assert ps.push_start == pytest.approx(start, abs=1.5 * dt)


def test_small_push_survived_huge_push_is_a_fall_with_cause_and_time() -> None:
    params = _params()
    small = run_push(params, Push(force=30.0, direction="x", step=1))
    assert small.survived and not small.report.fell and small.applied
    assert small.report.steps_completed == 2 and small.report.stopped
    assert small.impulse == pytest.approx(3.0, abs=1e-9)
    huge = run_push(params, Push(force=2000.0, direction="y", step=1))
    assert isinstance(huge, PushResult) and not huge.survived and huge.report.fell
    assert huge.report.fall_cause  # e.g. "base_height", "link_contact: ..."
    assert huge.push_start is not None
    assert huge.push_start < huge.report.fall_time < huge.push_start + 2.0  # type: ignore[operator]
    s = huge.summary()
    keys = ("force", "direction", "force_vector", "duration", "step", "phase", "impulse", "push_start",
            "push_end", "survived", "fell", "fall_time", "fall_cause", "steps_completed",
            "steps_requested", "controller", "velocity_policy", "walk")  # fmt: skip
    for key in keys:
        assert key in s, key
    assert s["force_vector"] == [0.0, 2000.0, 0.0] and s["fell"] and not s["survived"]
    json.dumps(s)  # serialisable
    table = format_table([small.summary(), s]).splitlines()
    assert "| survived | 2 / 2 |" in table[2] and "fell at" in table[3]


@pytest.mark.parametrize("threshold", [-1.0, 0.0, 10.0, 137.0, 250.0, 399.0, 400.0, 1000.0])
def test_bisection_matches_brute_force_scan(monkeypatch: pytest.MonkeyPatch, threshold: float) -> None:
    """A synthetic walk that survives iff force <= threshold: the search equals a full scan."""
    calls: list[float] = []

    class _Report:
        fall_time, fall_cause, steps_completed = None, None, 6

    def fake(params: WalkParameters, push: Push) -> PushResult:
        calls.append(push.force)
        ok = push.force <= threshold
        return PushResult(push, ok, True, 1.0, 1.1, push.force * push.duration, _Report())  # type: ignore[arg-type]

    monkeypatch.setattr(push_mod, "run_push", fake)
    res = 25.0
    out = search_max_force(_params(steps=6), Push(0.0), max_force=400.0, resolution=res)
    grid = [k * res for k in range(17)]
    survived = [f for f in grid if f <= threshold]
    fallen = [f for f in grid if f > threshold]
    assert out.max_survived == (max(survived) if survived else None)
    assert out.min_fallen == (min(fallen) if fallen else None)
    assert len(calls) <= math.ceil(math.log2(400 / res)) + 2
    assert [t["force"] for t in out.trials] == calls


def test_bad_inputs_raise_typed_errors() -> None:
    with pytest.raises(PushError, match=r"force must be .*\[0, 10000\] N"):
        Push(force=-1.0)
    with pytest.raises(PushError, match="force"):
        Push(force=math.nan)
    with pytest.raises(PushError, match="direction must be one of"):
        Push(force=1.0, direction="z")
    with pytest.raises(PushError, match=r"duration must be .*\(0, 1\] s"):
        Push(force=1.0, duration=0.0)
    with pytest.raises(PushError, match="step must be an integer >= 1"):
        Push(force=1.0, step=0)
    with pytest.raises(PushError, match=r"phase must be in \[0, 1\)"):
        Push(force=1.0, phase=1.0)
    with pytest.raises(PushError, match=r"step must be in \[1, 2\]"):
        PushSimulation(_params(), Push(force=1.0, step=3))
    with pytest.raises(PushError, match=r"duration must be in \[0.001, 1\] s"):
        PushSimulation(_params(), Push(force=1.0, step=1, duration=1e-4))
    with pytest.raises(PushError, match="resolution"):
        search_max_force(_params(), Push(0.0, step=1), max_force=100.0, resolution=200.0)
    assert issubclass(PushError, ValueError)


def test_cli_single_push_json_and_bad_input(tmp_path: object) -> None:
    out = tmp_path / "p.json"  # type: ignore[operator]
    argv = ["push", "--controller", "pinv", "--steps", "1", "--step", "1", "--force", "40"]
    assert sim_main([*argv, "--direction=-x", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["mode"] == "single" and "--force 40.0" in d["command"]
    r = d["results"][0]
    assert r["survived"] and r["force_vector"] == [-40.0, 0.0, 0.0]
    assert r["impulse"] == pytest.approx(4.0) and r["steps_completed"] == 1
    # the push's LIPM capture bound (sim.capture): a push the robot survived lies within it
    assert r["capture_bound"] > r["impulse"]
    bad = tmp_path / "bad.json"  # type: ignore[operator]
    assert sim_main(["push", "--steps", "2", "--step", "5", "--json", str(bad)]) == 2
    assert sim_main(["push", "--force", "-3", "--json", str(bad)]) == 2
    assert sim_main(["push", "--search", "--resolution", "0", "--json", str(bad)]) == 2
    assert not bad.exists()
    assert "sim.push" in SUBCOMMANDS


def test_grid_cells_and_parallel_runner() -> None:
    cells = grid_cells()
    assert len(cells) == 8 and len(set(cells)) == 8
    assert {c[0] for c in cells} == {"pinv", "qp"} and {c[2] for c in cells} == {"x", "y"}
    assert push_parameters("qp", "measured").step_length_bounds is not None
    cfg = {
        "steps": 1,
        "step": 1,
        "phase": 0.5,
        "duration": 0.1,
        "max_force": 2000.0,
        "resolution": 2000.0,
    }
    results, wall = run_grid(cfg, workers=1, progress=False, cells=[("pinv", "thesis", "y")])
    assert wall > 0.0 and len(results) == 1
    r = results[0]
    # 0 N survived, 2000 N fell: the bracket is the whole range, two walks
    assert r["max_survived"] == 0.0 and r["min_fallen"] == 2000.0 and len(r["trials"]) == 2
    assert r["trials"][1]["fall_cause"] and not r["trials"][1]["survived"]
    line = format_table(results).splitlines()[2]
    assert line.startswith("| pinv | thesis | +y | 0 | 2000 | fell at")


def test_grid_runs_on_the_sweep_runner_and_resumes(tmp_path: object) -> None:
    """The grid's bisection on the runner: the same walks and outcomes as the serial search of
    the cell, every walk in the results file, and a re-run that runs nothing (resume)."""
    from sim.sweep.runner import ResultsFile

    cfg = {"steps": 1, "step": 1, "phase": 0.5, "duration": 0.1, "max_force": 2000.0,
           "resolution": 1000.0}  # fmt: skip
    out = str(tmp_path / "grid.jsonl")  # type: ignore[operator]
    cell = [("pinv", "thesis", "y")]
    results, _ = run_grid(cfg, workers=1, progress=False, cells=cell, out=out)
    serial = search_max_force(
        push_parameters("pinv", "thesis", 1), Push(0.0, "y", 0.1, 1, 0.5), 2000.0, 1000.0
    )
    assert [t["force"] for t in results[0]["trials"]] == [t["force"] for t in serial.trials]
    assert [t["survived"] for t in results[0]["trials"]] == [t["survived"] for t in serial.trials]
    assert (results[0]["max_survived"], results[0]["min_fallen"]) == (
        serial.max_survived,
        serial.min_fallen,
    )
    rows = ResultsFile(out).read()
    assert sorted(r["push"]["force"] for r in rows) == sorted(t["force"] for t in serial.trials)
    again, _ = run_grid(cfg, workers=1, progress=False, cells=cell, out=out)
    assert again[0]["trials"] == results[0]["trials"] and len(ResultsFile(out).read()) == len(rows)


def test_cli_push_with_feedback_stepping(tmp_path: object, capsys: pytest.CaptureFixture[str]) -> None:
    """``sim push`` with the feedback-stepping flags: the walk of the push-map cell that
    ``tests/test_walking_feedback.py`` shows falling with the step time fixed (Talos, 300 N in +x
    in the middle of step 2 of 4) runs with the parameters of that test, and MuJoCo's outcome is
    walked (exit 0) with a replan retimed, as printed and in the JSON."""
    from sim.walk import walk_parameters

    out = tmp_path / "fb.json"  # type: ignore[operator]
    log = tmp_path / "fb.csv"  # type: ignore[operator]
    argv = ["push", "--robot", "talos", "--steps", "4", "--step", "2", "--force", "300",
            "--feedback-rate", "50", "--feedback-free-time", "infeasible",
            "--json", str(out), "--log", str(log)]  # fmt: skip
    assert sim_main(argv) == 0
    d = json.loads(out.read_text())
    # the walk's series (sim walk --log) over the whole pushed walk
    head, *rows = log.read_text().splitlines()
    t = [float(r.split(",")[0]) for r in rows]
    assert head.startswith("t,phase,stance,com_x") and t[0] == 0.0
    assert t[-1] >= d["results"][0]["push_end"] and len(rows) == round(t[-1] / 0.01) + 1
    assert "--feedback-rate 50 --feedback-free-time infeasible" in d["command"]
    assert d["feedback"] == {"feedback_rate": 50.0, "feedback_free_time": "infeasible",
                             "feedback_period_range": [0.8, 1.5]}  # fmt: skip
    walk = d["results"][0]["walk"]
    tested = walk_parameters("talos", steps=4, feedback_rate=50.0, feedback_free_time="infeasible")
    assert walk["parameters"] == json.loads(json.dumps(tested.to_dict()))
    r = d["results"][0]
    assert r["survived"] and r["steps_completed"] == 4 and r["impulse"] == pytest.approx(30.0)
    n = walk["retimed_replans"]
    assert n >= 1 and walk["replans"] >= n  # a retime happens only in this mode
    # a single push keeps the walk's step records (sim walk --json's): the retimes are counted
    # after the push (measured: in the step after the pushed one), and every landing (the
    # controller's kinematics at touchdown) is where MuJoCo's sole is in the log 20 ms later
    # (measured within 10 mm; the foot slides after the pushed step)
    recs = walk["step_records"]
    retimes = [r.get("retimed_replans", 0) for r in recs]
    assert len(recs) == 5 and sum(retimes) == n and retimes[0] == 0
    cols = head.split(",")
    table = np.array([[float(v) if v else np.nan for v in r.split(",")] for r in rows])
    for rec in recs:
        landed = "right" if rec["stance"] == "left" else "left"
        i = int(np.searchsorted(table[:, 0], rec["t0"] + rec["touchdown"] + 0.02))
        site = table[i, [cols.index(f"feet_{landed}_x"), cols.index(f"feet_{landed}_y")]]
        assert np.hypot(*(site - rec["landing"])) < 0.015
    text = capsys.readouterr().out
    assert f"feedback stepping: 50 Hz: {walk['replans']} replans" in text
    assert f"when the fixed-time plan is infeasible: {n} replans retimed" in text


def test_push_grid_walks_get_the_feedback_flags(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every walk of ``sim push --grid`` carries the feedback-stepping flags (the sweep runner
    replaced by one that records its runs and survives every push)."""
    import sim.sweep.runner as runner

    seen: list = []

    class _Outcome:
        def __init__(self, runs: list) -> None:
            self.lost: list = []
            self.rows = [
                {"status": "ok", "push": {"force": r.push.force},
                 "outcome": {"survived": True, "fall_time": None, "fall_cause": None,
                             "steps_completed": 1, "impulse": 0.0}}
                for r in runs
            ]  # fmt: skip

    def fake(runs: list, *args: object, **kw: object) -> _Outcome:
        seen.extend(runs)
        return _Outcome(runs)

    monkeypatch.setattr(runner, "run_sweep", fake)
    fb = {"feedback_rate": 25.0, "feedback_free_time": True, "feedback_period_range": (0.7, 1.4)}
    cfg = {"steps": 1, "step": 1, "phase": 0.5, "duration": 0.1, "max_force": 400.0,
           "resolution": 400.0, "feedback": fb}  # fmt: skip
    results, _ = run_grid(cfg, workers=1, progress=False)
    assert len(results) == 8 and all(r["min_fallen"] is None for r in results)
    assert len(seen) == 16  # 0 N and 400 N per cell, both survived
    for run in seen:
        p = run.params
        got = (p.feedback_rate, p.feedback_free_time, p.feedback_period_range)
        assert got == (25.0, True, (0.7, 1.4))
