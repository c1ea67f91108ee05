"""CLI (python -m lipm_opt period|step) and benchmark script: outputs checked against the library
(number by number), plots through their Figures and pixels, and the issue 13 regressions."""

import itertools
import json
import math
import re

import numpy as np
import pytest
from scipy.integrate import quad

from lipm_opt import GaitParameters, Lipm, plan_step, plan_stop, solve_period
from lipm_opt.__main__ import main
from lipm_opt.bench import _table, run
from lipm_opt.plots import DS_LABEL, figure_period, figure_step


def _xu_quad(sol, lip):
    """x_u*(0) of (2.31) by quadrature of ω ∫ e^{-ω t} x_zmp(t) dt over the plan, plus the tail."""
    w, z = lip.omega, sol.zmp_trajectory
    total = sum(
        quad(lambda t: w * math.exp(-w * (t - sol.t0)) * sol.zmp(t), a, b, epsabs=1e-14)[0]
        for a, b in itertools.pairwise(z.knots)
    )
    return total + z.final[0] * math.exp(-w * (z.end - sol.t0))


def test_period_json_matches_library(capsys):
    assert main(["period", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = solve_period(Lipm(0.59), 0.5, 0.25, 0.1, 4, 0.0, 1.0, 0.0)
    np.testing.assert_allclose(out["roots"], ref.roots, rtol=1e-14)
    assert out["period"] == pytest.approx(ref.period, rel=1e-14)
    assert out["step_length"] == pytest.approx(0.5 * ref.period, rel=1e-14)
    assert out["double_support_time"] == pytest.approx(0.25 * ref.period, rel=1e-14)
    assert out["omega"] == pytest.approx(math.sqrt(9.81 / 0.59), rel=1e-15)
    assert out["target_xu"] == pytest.approx(1.0 / math.sqrt(9.81 / 0.59), rel=1e-15)
    assert out["final_zmp"] == pytest.approx(4 * 0.5 * ref.period, rel=1e-12)  # 4 steps of d = vT
    assert out["rejected_candidates"] == 0 and len(out["root_residuals"]) == len(out["roots"])
    # Each root by an independent quadrature of (2.31): a root, not a sign change of noise.
    for t in out["roots"]:
        sol_t = solve_period(
            Lipm(0.59), 0.5, 0.25, 0.1, 4, 0.0, 1.0, 0.0, period_min=t * (1 - 1e-9), period_max=100
        )
        assert sol_t.period == pytest.approx(t, rel=1e-12)
        assert _xu_quad(sol_t, Lipm(0.59)) == pytest.approx(out["target_xu"], abs=1e-9)


def test_period_search_floor_and_root_residuals(capsys):
    """Issue 13 item 1: --search 1e-6 20 gave 15 spurious roots near 0 (residual -0.245 m)."""
    assert main(["period", "--search", "1e-6", "20"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: --search LO must be a finite number in [0.01, 100) s, got 1e-06"]
    assert main(["period", "--search", "0.01", "100", "--t-max", "100", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["roots"]) == 2 and out["rejected_candidates"] == 0
    assert max(abs(r) for r in out["root_residuals"]) <= 1e-9
    for t in out["roots"]:
        sol = solve_period(
            Lipm(0.59), 0.5, 0.25, 0.1, 4, 0.0, 1.0, 0.0, period_min=t * (1 - 1e-9), period_max=100
        )
        assert _xu_quad(sol, Lipm(0.59)) == pytest.approx(out["target_xu"], abs=1e-9)


def test_step_json_matches_library(capsys):
    args = ["step", "--policy", "measured", "--com-pos", "-0.07", "0.02"]
    assert main([*args, "--com-vel", "0.38", "0.31", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = plan_step(
        GaitParameters(), (-0.07, 0.02), (0.38, 0.31), (0.0, 0.1), "left", (0.0, -0.1, 0.0), 0.0
    )
    np.testing.assert_allclose(out["step_length"], ref.step_length, rtol=1e-14)
    np.testing.assert_allclose(out["footholds"], ref.footholds, rtol=1e-14)
    np.testing.assert_allclose(out["com_ref_velocity0"], [0.38, 0.31], rtol=1e-15)
    w = math.sqrt(9.81 / 0.59)
    np.testing.assert_allclose(out["xu_target"], [-0.07 + 0.38 / w, 0.02 + 0.31 / w], rtol=1e-14)
    assert out["feasible"] is True and out["violation"] == [0.0, 0.0]
    assert out["duration"] == 1.0 and out["swing_duration"] == pytest.approx(0.9, rel=1e-15)
    assert main(["step", "--stop", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    gait = GaitParameters(velocity_policy="thesis")
    ref = plan_stop(gait, (0.0, 0.0), (0.0, 0.0), (0.0, 0.1), "left", (0.0, -0.1, 0.0), 0.0)
    np.testing.assert_allclose(out["landing"], ref.landing, atol=1e-14)
    np.testing.assert_allclose(out["landing"], [0.0, -0.1], atol=1e-14)  # feet side by side, 0.2 m
    np.testing.assert_allclose(out["final_zmp"], [0.0, 0.0], atol=1e-14)  # midway between the feet


def test_step_right_stance_defaults_mirror_the_left(capsys):
    """Issue 13 item 4: --stance right kept the left-stance feet (landing [0.25, 0.3])."""
    assert main(["step", "--json"]) == 0
    left = json.loads(capsys.readouterr().out)
    assert main(["step", "--stance", "right", "--json"]) == 0
    right = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(left["landing"], [0.25, -0.1], atol=1e-14)
    np.testing.assert_allclose(right["landing"], [0.25, 0.1], atol=1e-14)
    mirror = np.array(left["footholds"]) * [1.0, -1.0]
    np.testing.assert_allclose(right["footholds"], mirror, atol=1e-14)
    assert right["stance_sides"] == ["right", "left", "right"]


def test_step_reach_flags_report_infeasible(capsys):
    """Issue 13 item 5: --policy measured --com-vel 5 0 planned footholds at 57 m, feasible."""
    assert main(["step", "--policy", "measured", "--com-vel", "5", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] is False
    np.testing.assert_allclose(out["step_length"], [0.8, -0.6], atol=1e-15)  # the default reach
    args = ["step", "--policy", "measured", "--com-vel", "5", "0", "--reach", "0.5", "0.3", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["step_length"], [0.5, -0.3], atol=1e-15)
    assert main([*args[:-1], "--step-length-bounds", "0", "0.4", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["step_length"][0] == pytest.approx(0.4, abs=1e-15)
    assert main(["step", "--step-length", "5"]) == 2
    assert capsys.readouterr().err.strip() == (
        "error: --step-length must be a finite number in [-0.8, 0.8] m, got 5.0"
    )
    assert main(["step", "--period", "0.01"]) == 2
    assert "--period must be a finite number in [0.05, 10] s" in capsys.readouterr().err


def test_summary_has_units_and_no_negative_zero(capsys):
    """Issue 13 item 16."""
    assert main(["step", "--stance", "right"]) == 0
    text = capsys.readouterr().out
    assert re.search(r"-0(\.0*)?(?![\d.])", text) is None, text  # no negative zero
    assert "-0.1" in text  # negative numbers are still printed
    for label in ("step_length [m]", "landing [m]", "com_ref_velocity0 [m/s]", "duration [s]"):
        assert f"  {label}" in text
    assert "violation [m]              [0, 0]" in text
    assert main(["period"]) == 0
    text = capsys.readouterr().out
    assert "  roots [s]" in text and "  period [s]" in text and "omega [1/s]" in text


def test_plots_write_what_they_say(tmp_path, capsys):
    """Issue 13 items 6, 17: the path written is printed; suffix and directory are checked first."""
    for cmd, name in (("period", "p.png"), ("step", "s.svg"), ("step", "s.pdf")):
        path = tmp_path / name
        assert main([cmd, "--plot", str(path)]) == 0
        text = capsys.readouterr().out
        assert f"  plot                       {path}" in text
        head = path.read_bytes()[:8]
        assert head.startswith({"png": b"\x89PNG", "svg": b"<?xml", "pdf": b"%PDF"}[name[-3:]])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.png", "s.pdf", "s.svg"]  # no temp left
    from PIL import Image

    img = np.asarray(Image.open(tmp_path / "p.png").convert("L"), dtype=float)
    assert img.shape == (462, 1210)  # 11 x 4.2 in at 110 dpi
    assert 0.02 < (img < 128).mean() < 0.3  # ink: curves, text, axes; not blank, not black
    for bad, message in (
        ("f.xyz", "the file name must end in .png or .pdf or .svg (got '.xyz')"),
        ("noext", "the file name must end in .png or .pdf or .svg (got 'none')"),
        (str(tmp_path), "must name a file"),
        (str(tmp_path / "missing" / "f.png"), "does not exist"),
    ):
        for cmd in ("period", "step"):
            assert main([cmd, "--plot", bad]) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and err[0].startswith("error: --plot") and message in err[0]
    assert not (tmp_path / "noext.png").exists() and not (tmp_path / "f.xyz").exists()


def test_period_figure_content():
    sol = solve_period(Lipm(0.59), 0.5, 0.25, 0.1, 4, 0.0, 1.0, 0.0)
    fig = figure_period(sol, (0.05, 20.0))
    a, b, v = fig.axes  # 2.8, 2.9 and the velocity axis of 2.9
    assert (a.get_xlabel(), a.get_ylabel()) == ("T [s]", "x_u*(0) [m]")
    assert (b.get_ylabel(), v.get_ylabel()) == ("x [m]", "ẋ_c [m/s]")  # velocity on its own axis
    legend = [t.get_text() for t in b.get_legend().get_texts()]
    assert legend == [DS_LABEL, "ZMP x_zmp", "CoM x_c", "CoM velocity ẋ_c"]
    roots = a.lines[2].get_xdata()  # curve, target line, roots
    np.testing.assert_allclose(roots, sol.roots, rtol=0)
    # The shaded bands are the double supports: [k T, k T + r T] for the 4 steps.
    spans = [p.get_x() for p in b.patches]
    np.testing.assert_allclose(spans, np.arange(4) * sol.period, atol=1e-12)
    np.testing.assert_allclose([p.get_width() for p in b.patches], 0.25 * sol.period, rtol=1e-12)


def test_step_figure_content():
    plan = plan_step(
        GaitParameters(velocity_policy="thesis"), (0, 0), (0, 0), (0, 0.1), "left", (0, -0.1, 0), 0
    )
    fig = figure_step(plan)
    x_ax, y_ax, ground, swing = fig.axes
    assert [t.get_text() for t in x_ax.get_legend().get_texts()] == [DS_LABEL, "x_zmp", "x_c"]
    np.testing.assert_allclose([p.get_x() for p in y_ax.patches], [0.9, 1.9, 2.9], atol=1e-12)
    labels = [t.get_text() for t in ground.get_legend().get_texts()]
    assert labels[:4] == [
        "ZMP",
        "CoM",
        "left foot (0.15 m x 0.08 m box)",
        "right foot (0.15 m x 0.08 m box)",
    ]
    boxes = [ln for ln in ground.lines if len(ln.get_xdata()) == 5]
    centres = np.array([[np.mean(b.get_xdata()[:4]), np.mean(b.get_ydata()[:4])] for b in boxes])
    np.testing.assert_allclose(centres, [[0, 0.1], [0.25, -0.1], [0.5, 0.1], [0.75, -0.1]], atol=1e-12)
    assert swing.get_ylabel() == "swing foot position [m]"


def test_errors_exit_codes(capsys):
    assert main(["period", "--r", "1.5"]) == 2
    assert capsys.readouterr().err.strip() == "error: --r must be a finite number in (0, 1), got 1.5"
    assert main(["period", "--t-min", "1e308"]) == 2  # issue 13 item 14: blamed period_max
    assert capsys.readouterr().err.startswith("error: --t-min must be a finite number in [0, 100] s")
    assert main(["period", "--com-vel", "5"]) == 1
    assert "largest reachable" in capsys.readouterr().err
    assert main(["step", "--stance", "middle"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--stance: invalid choice: 'middle'" in err[0]
    for flag in ("--height", "--gravity"):  # issue 13 item 10: ZeroDivisionError / OverflowError
        assert main(["step", flag, "1e308"]) == 2
        assert capsys.readouterr().err.startswith(f"error: {flag} must be a finite number in [")


def test_bench_runs_and_reports(tmp_path, capsys):
    result = run(calls=3)
    rows = result["rows"]
    assert rows["case I all roots + trajectories, solve_period, n=4"]["roots"] == pytest.approx(
        list(solve_period(Lipm(0.59), 0.5, 0.25, 0.1, 4, 0.0, 0.9, 0.0).roots), rel=1e-12
    )
    for key in ("case II 2D replan, plan_step, n=3", "CoM (pos, vel, acc) at 1000 instants, 2D"):
        assert rows[key]["calls"] == 3 and 0 < rows[key]["min_us"] <= rows[key]["median_us"]
        assert rows[key]["median_us"] <= rows[key]["p90_us"]
    drake = rows["Drake ZmpPlanner.Plan(), 4 steps"]
    assert "skipped" in drake or "drake" in drake
    table = _table(result)
    assert "median µs" in table and "case II 2D replan" in table
    assert "ok: yes = median and p90 within the target" in table
    json.dumps(result, allow_nan=False)
    fake = {"rows": {"a": {"median_us": 10.0, "p90_us": 60.0, "target_us": 50.0, "calls": 5}}}
    assert _table(fake).splitlines()[2].split()[-2:] == ["NO", "5"]  # "p90 NO": only the median
    assert "p90 NO" in _table(fake)
