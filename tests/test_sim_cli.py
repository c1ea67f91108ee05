"""Issue 13 regressions of the sim command lines and outputs (issue 9 item 5: ``--robot``).

Each test names the issue-13 item it pins. The references are independent of the code under
test: the GIF file as Pillow decodes it against k / fps, a walk without a recording against the
same walk with one, MuJoCo's model against the descriptions, figure geometry against the report.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim.__main__ import main as sim_main
from sim.walk import WalkParameters, WalkSimulation, run_recorded

FAST = {"settle_time": 0.1, "start_duration": 0.8, "start_transfer": 0.3, "hold_time": 0.3}
#: Report fields that a recording may change: the wall clock (rendering takes time).
FPS = 7.5
CLOCK = {"wall_time", "real_time_factor", "tick_us_median", "tick_us_p90"}


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert captured.out == "" and len(lines) == 1 and lines[0].startswith("error: "), captured
    return lines[0]


# ----------------------------------------------------------------------------- item 7: video
@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict, Path]:
    params = WalkParameters(steps=1, controller="pinv", **FAST)
    plain = WalkSimulation(params).run().summary()
    gif = tmp_path_factory.mktemp("video") / "walk.gif"
    sim = WalkSimulation(params)
    # 7.5 fps: 13.3 cs per frame, so the delays must alternate (offscreen frames are slow here)
    with_video = run_recorded(sim, False, str(gif), size=(64, 48), fps=FPS).summary()
    return plain, with_video, gif


def test_recording_does_not_change_the_report(recorded: tuple[dict, dict, Path]) -> None:
    plain, with_video, _ = recorded
    assert plain.keys() == with_video.keys()
    for key in plain.keys() - CLOCK:
        assert with_video[key] == plain[key], key  # bit for bit: same physics, same ticks
    # settle, start, one step, the stop step and the hold: the run's end, not the video's
    end = FAST["settle_time"] + FAST["start_duration"] + 2 * 1.0 + FAST["hold_time"]
    assert plain["sim_time"] == pytest.approx(end, abs=2e-3) and plain["stopped"]


def test_viewer_does_not_change_the_report(recorded, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    """The viewer steps 1 s past the run's end; the report is the one at the end."""
    from sim import render

    def headless(model, data, step, seconds, realtime=True, fps=60.0) -> None:  # type: ignore[no-untyped-def]
        t0 = data.time
        while data.time - t0 < seconds:  # what run_viewer does, without the window
            step()

    monkeypatch.setattr(render, "run_viewer", headless)
    plain, _, _ = recorded
    sim = WalkSimulation(WalkParameters(steps=1, controller="pinv", **FAST))
    shown = run_recorded(sim, viewer=True, video=None).summary()
    assert sim.data.time > plain["sim_time"] + 0.9  # the physics ran on after the end
    for key in plain.keys() - CLOCK:
        assert shown[key] == plain[key], key


def test_gif_frames_play_at_the_recorded_fps(recorded: tuple[dict, dict, Path]) -> None:
    from PIL import Image

    plain, _, gif = recorded
    with Image.open(gif) as im:
        delays = []
        for k in range(im.n_frames):
            im.seek(k)
            delays.append(im.info["duration"])
    n = len(delays)
    # Frames every 1/fps of simulated time from t = 0 to the run's end + 0.5 s of closing frames.
    assert n == math.floor((plain["sim_time"] + 0.5) * FPS + 1e-6) + 1
    starts = np.concatenate([[0], np.cumsum(delays)])  # ms, as a player shows them
    exact = 1000.0 * np.arange(n + 1) / FPS
    assert np.abs(starts - exact).max() <= 5.0  # each frame within half a centisecond
    assert set(delays) == {130, 140}  # 13 or 14 cs, never a constant 130 ms (2.5 % fast)
    assert not list(gif.parent.glob(".*tmp*"))  # written atomically, no temporary left


def test_gif_delays_round_to_the_frame_times() -> None:
    from sim.render import gif_delays_cs

    for fps in (24.0, 25.0, 30.0, 60.0, 7.0):
        d = gif_delays_cs(300, fps)
        t = np.cumsum(d)
        np.testing.assert_array_equal(t, np.round(100.0 * np.arange(1, 301) / fps))


def test_failed_recording_leaves_no_file(tmp_path: Path) -> None:
    from sim.render import video_frames
    from sim.stand import StandSimulation

    sim = StandSimulation()
    out = tmp_path / "x.gif"
    with pytest.raises(RuntimeError, match="boom"), video_frames(sim.model, sim.data, out) as cap:
        sim.step()
        cap()
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------- items 8, 10, 16: stand
def test_stand_below_one_physics_step_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    from sim.stand import StandParameterError, StandParams, StandSimulation

    with pytest.raises(StandParameterError, match=r"\[0\.001, 3600\] s .*one physics step"):
        StandSimulation(StandParams(seconds=5e-4))
    assert sim_main(["stand", "--seconds", "1e-9"]) == 2
    assert "--seconds must be within [0.001, 3600] s" in _one_line_error(capsys)


def test_stand_prints_fell_no_plainly(capsys: pytest.CaptureFixture[str]) -> None:
    assert sim_main(["stand", "--seconds", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "  fell                  no\n" in out and "CoM below" not in out


def test_stand_talos_through_its_description(capsys: pytest.CaptureFixture[str]) -> None:
    from sim.robots import get_robot
    from sim.stand import StandParams, StandSimulation

    desc = get_robot("talos")
    sim = StandSimulation(StandParams(seconds=0.3, robot="talos"))
    for _ in range(300):
        sim.step()
    rep = sim.report()
    assert not rep.fell and rep.seconds == pytest.approx(0.3)
    # CoM height of the description's home (Pinocchio) against MuJoCo's, and 2/3 of it to fall.
    assert rep.com[2] == pytest.approx(desc.com_height, abs=3e-3)
    # The walk's fall rule: 2/3 of the base body's height at home (MuJoCo's keyframe pose).
    base = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, desc.base_frame)
    d = mujoco.MjData(sim.model)
    mujoco.mj_resetDataKeyframe(sim.model, d, 0)
    mujoco.mj_forward(sim.model, d)
    assert rep.fall_base_height == pytest.approx(2.0 / 3.0 * d.xpos[base, 2], abs=1e-3)
    assert rep.foot_slip.max() < 1e-3 and rep.contact_fraction.min() == 1.0
    # Standing still, the force-torque ZMP is under the CoM and the feet carry the weight.
    assert rep.zmp_com_distance < 2e-3
    weight = float(sim.model.body_subtreemass[0]) * 9.81
    assert rep.final.normal_force.sum() == pytest.approx(weight, rel=0.02)
    assert sim_main(["stand", "--robot", "talos", "--seconds", "0.05"]) == 0
    assert capsys.readouterr().out.startswith("stand: talos, 0.050 s")


def test_viewer_without_display_suggests_gif(monkeypatch: pytest.MonkeyPatch, capsys) -> None:  # type: ignore[no-untyped-def]
    from sim import render

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(render.sys, "platform", "linux")
    for cmd in (["stand"], ["walk", "--steps", "1"]):
        assert sim_main([*cmd, "--viewer"]) == 2
        line = _one_line_error(capsys)
        assert "needs a display" in line and "--video out.gif" in line


# ------------------------------------------------------------------- items 10, 11, 14: walk
@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--seed", "-1"], "--seed must be an integer in [0, 4294967295]"),
        (["--video", "w.avi"], ".gif or .mp4 (got '.avi'); .gif needs only Pillow"),
        (["--video", "w"], "imageio-ffmpeg"),
        (["--turn", "25"], "--turn must be a number in [-20, 20] deg, got '25'"),
        (["--double-support-ratio", "0.95"], "--double-support-ratio must be a number in (0, 0.9]"),
        (["--json", "missing/w.json"], "--json missing/w.json: the directory 'missing' does not exist"),
        (["--json", "."], "--json .: is a directory"),
        (["--qp-solver", "nope"], "--qp-solver must be one of the installed solvers"),
        (["--zmp-constraint", "--controller", "pinv"], "--zmp-constraint needs --controller qp"),
        (["--gain-time", "0.05"], "--gain-time must be < 2 / max gain"),
    ],
)
def test_walk_errors_name_the_flag_before_the_run(
    argv: list[str], expected: str, capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.chdir(tmp_path)
    assert sim_main(["walk", "--steps", "1", *argv]) == 2
    line = _one_line_error(capsys)
    assert expected in line, line
    assert "double_support_ratio" not in line and "turn_per_step" not in line
    assert list(tmp_path.iterdir()) == []


def test_walk_plots_into_a_file_is_refused_before_the_run(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "file"
    f.write_text("x")
    assert sim_main(["walk", "--steps", "1", "--plots", str(f)]) == 2
    assert "is an existing file; it must name a directory" in _one_line_error(capsys)
    assert f.read_text() == "x"


def test_talos_turn_limit_in_degrees(capsys: pytest.CaptureFixture[str]) -> None:
    from sim.robots import get_robot

    # The limit: 2/3 of the smallest hip-yaw bound of Talos' URDF (independently, from its model).
    bound = min(min(-lo, hi) for lo, hi in get_robot("talos").hip_yaw_range.values())
    limit = math.degrees(2.0 / 3.0 * bound)
    assert sim_main(["walk", "--robot", "talos", "--steps", "1", "--turn", "15"]) == 2
    line = _one_line_error(capsys)
    assert f"[-{limit:.4g}, {limit:.4g}] deg per step for robot 'talos'" in line and "rad" not in line


def test_walk_help_states_the_steps_bound(capsys: pytest.CaptureFixture[str]) -> None:
    assert sim_main(["walk", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "walking steps, 0..100000" in text and "memory is bounded" in text
    assert "(3994 at the default 0.25 m" in text


def test_straight_walk_stays_in_the_planner_range(capsys: pytest.CaptureFixture[str]) -> None:
    """A 10000-step walk reached x = 1000 m after 4000 steps and died in plan_step with a
    traceback (its com_pos range); the CLI now refuses it before the run."""
    from lipm_opt import plan_step
    from lipm_opt.errors import MAX_POSITION
    from wbc_qp.walking.parameters import max_straight_steps, walk_reach

    p = WalkParameters()
    n = max_straight_steps(p)
    advance = p.single_support_length + p.step_length
    assert n == 3994 and (n + 2) * advance <= MAX_POSITION - 1.0 < (n + 3) * advance
    assert walk_reach(replace(p, steps=n)) == pytest.approx((n + 2) * advance)
    # The planner's range that the bound protects (independent: plan_step itself).
    with pytest.raises(ValueError, match="com_pos"):
        gait = p.gait(0.59, step_width=0.15)
        plan_step(gait, [1000.1, 0.0], [0.3, 0.0], [1000.0, 0.1], "left", [1000, -0.1, 0], 0.0)
    for steps in ("3995", "10000", "100000"):
        assert sim_main(["walk", "--steps", steps]) == 2
        assert "at most 3994 at this gait" in _one_line_error(capsys)
    # A turning walk circles: 100000 steps at 10°/step stay within 3 m of the start.
    turning = replace(p, steps=100000, turn_per_step=math.radians(10.0))
    assert walk_reach(turning) == pytest.approx(advance / math.sin(math.radians(5.0)))


def test_walk_json_strict_and_summary_explains_the_margin(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "w.json"
    assert sim_main(["walk", "--steps", "2", "--controller", "pinv", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    d = json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
    assert d["steps_completed"] == 2 and not d["fell"]
    p = d["parameters"]
    header = text.splitlines()[0]
    advance = p["single_support_length"] + p["step_length"]
    assert f"Δx = {p['step_length']:g} m (foot advance d_ss + Δx = {advance:.3g} m)" in header
    # The mean step the summary prints is that advance (the measured landings).
    assert d["mean_step_length"] == pytest.approx(advance, abs=0.01)
    filtered = d["zmp_margin_min_filtered"]
    assert filtered < 0.0 < d["zmp_margin_min"]  # the filtered ZMP lags: negative in a good walk
    assert "the filtered ZMP lags (low-pass 4.17)" in text
    assert not list(tmp_path.glob(".*tmp"))


# ------------------------------------------------------------------------ items 9, 12: push
def test_push_max_force_and_resolution_checked_in_every_mode(capsys) -> None:  # type: ignore[no-untyped-def]
    from sim.push import Push, PushError, search_max_force

    for mode in ([], ["--search"], ["--grid"]):
        assert sim_main(["push", "--quick", *mode, "--max-force", "nan"]) == 2
        assert "--max-force must be a number in (0, 10000] N" in _one_line_error(capsys)
    assert sim_main(["push", "--search", "--resolution", "1e-300"]) == 2
    assert "--resolution must be a number in [1, 10000] N" in _one_line_error(capsys)
    with pytest.raises(PushError, match=r"resolution must be a finite number in \[1, 400\] N"):
        search_max_force(WalkParameters(steps=2), Push(0.0, step=1), 400.0, 1e-300)


def test_push_talos(tmp_path: Path) -> None:
    """``sim push --robot talos``: a push of 100 N on Talos' base, its impulse by momentum."""
    from sim.push import Push, PushSimulation, push_parameters
    from sim.walk import walk_parameters

    params = replace(push_parameters("qp", "thesis", 2, robot="talos"), **FAST)
    assert params == replace(walk_parameters("talos", steps=2), **FAST)  # its own defaults
    sim = PushSimulation(params, Push(100.0, "y", duration=0.05, step=1))
    assert sim.base_id == sim.walk.plant.base_id
    res = sim.run()
    assert res.applied and res.impulse == pytest.approx(5.0)
    assert res.survived and res.report.steps_completed == 2
    # The CLI on the same robot, checked up to the walk (a bad step for its 2 steps).
    assert sim_main(["push", "--robot", "talos", "--steps", "2", "--step", "3"]) == 2


# ------------------------------------------------------------------------ items 9, 17: bench
def test_bench_only_names_every_unknown_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert sim_main(["bench", "--quick", "--only", "turning", "bogus", "nope"]) == 2
    line = _one_line_error(capsys)
    assert "unknown scenario(s) 'bogus', 'nope'" in line and "turning" in line


def test_turning_row_text_matches_its_step_count() -> None:
    from sim.scenarios import scenarios

    for quick in (False, True):
        row = next(s for s in scenarios(quick) if s.name == "turning")
        total = math.degrees(row.params.turn_per_step) * row.params.steps
        text = "a full circle" if round(total) == 360 else f"{total:g}°"
        assert row.description.endswith(f"({row.params.steps} steps: {text})"), row.description
    assert next(s.description for s in scenarios(True) if s.name == "turning").endswith("90°)")


def test_bench_talos_on_its_defaults(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import sim.bench as bench
    from sim.scenarios import scenarios
    from sim.walk import walk_parameters

    base = walk_parameters("talos")
    rows = scenarios(True, base)
    for r in rows:  # every field a scenario does not set comes from Talos' defaults
        assert r.params.robot == "talos" and r.params.step_width == base.step_width
    shortened = [r._replace(params=replace(r.params, steps=1, **FAST)) for r in rows]
    monkeypatch.setattr(bench, "scenarios", lambda quick=False, base=None: shortened)
    out = tmp_path / "b.json"
    argv = ["bench", "--robot", "talos", "--quick", "--only", "stabilizer", "--workers", "1"]
    assert sim_main([*argv, "--json", str(out), "--no-progress"]) == 0
    d = json.loads(out.read_text())
    assert d["robot"] == "talos" and d["command"].endswith("--robot talos")
    assert [r["parameters"]["controller"] for r in d["results"]] == ["pinv", "qp"]
    for r in d["results"]:
        assert r["parameters"]["robot"] == "talos" and r["steps_completed"] == 1


# ------------------------------------------------------------------------------ item 17: plots
@pytest.fixture(scope="module")
def two_steps() -> tuple[WalkSimulation, object]:
    sim = WalkSimulation(WalkParameters(steps=2, controller="pinv", **FAST))
    return sim, sim.run()


def test_footprints_tight_legend_outside_boxes_from_the_model(two_steps) -> None:  # type: ignore[no-untyped-def]
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from sim.plots import footprints_figure

    sim, rep = two_steps
    fig = footprints_figure(rep)
    ax = fig.axes[0]
    # The foot boxes from MuJoCo's contact geoms (half sizes, offsets in the sole frame).
    m = sim.model
    corners = []
    for side, pos in [("left", rep.log["feet"][0, 0:2]), ("right", rep.log["feet"][0, 3:5])] + [
        ("right" if r["stance"] == "left" else "left", np.asarray(r["landing"])) for r in rep.steps
    ]:
        g = m.geom(f"{side}_foot")
        c = pos + g.pos[:2]
        corners.append(np.array([c - g.size[:2], c + g.size[:2]]))
    drawn = [p for p in ax.patches if isinstance(p, Polygon) and not p.get_fill()]
    assert len(drawn) == len(corners) == 2 + len(rep.steps)
    for p, (lo, hi) in zip(drawn, corners, strict=True):
        xy = p.get_xy()[:4]
        np.testing.assert_allclose(xy.min(axis=0), lo, atol=1e-9)
        np.testing.assert_allclose(xy.max(axis=0), hi, atol=1e-9)
    # Tight: the view is the boxes' and paths' extent plus 2 cm.
    pts = np.concatenate([c for c in corners] + [rep.log[k][:, :2] for k in ("zmp_ref", "zmp", "com")])
    lo, hi = np.nanmin(pts, axis=0) - 0.02, np.nanmax(pts, axis=0) + 0.02
    fig.canvas.draw()
    np.testing.assert_allclose(ax.get_xlim(), (lo[0], hi[0]), atol=1e-9)
    np.testing.assert_allclose(ax.get_ylim(), (lo[1], hi[1]), atol=1e-9)
    # Equal aspect, and the axes fill most of the figure's width (not mostly white space).
    box = ax.get_window_extent()
    sx, sy = box.width / (hi[0] - lo[0]), box.height / (hi[1] - lo[1])
    assert sx == pytest.approx(sy, rel=0.02)
    assert box.width > 0.8 * fig.bbox.width
    # The legend is outside the axes: it covers no footprint.
    legend = fig.legends[0].get_window_extent()
    assert legend.y1 <= box.y0 and len(fig.legends[0].get_texts()) == 6
    plt.close(fig)


def test_footprints_read_the_foot_size_from_the_report(two_steps) -> None:  # type: ignore[no-untyped-def]
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from sim.plots import footprints_figure

    _, rep = two_steps
    big = replace(rep, foot_half_size=(0.2, 0.1))
    fig = footprints_figure(big)
    for p in fig.axes[0].patches:
        if isinstance(p, Polygon) and not p.get_fill():
            np.testing.assert_allclose(np.ptp(p.get_xy()[:4], axis=0), (0.4, 0.2), atol=1e-9)
    plt.close(fig)
    with pytest.raises(ValueError, match="foot_half_size"):
        footprints_figure(replace(rep, foot_half_size=None))


def test_replanning_title_says_what_is_shown(two_steps) -> None:  # type: ignore[no-untyped-def]
    from sim.plots import replanning_title

    _, rep = two_steps
    assert len(rep.steps) == 3  # two steps and the stop step
    assert "first 3 step starts" in replanning_title(rep)
    assert "restarts at the measured CoM" in replanning_title(rep)
    once = replace(rep, params=replace(rep.params, replan=False))
    assert "no replanning" in replanning_title(once) and "restarts at" not in replanning_title(once)


def test_write_plots_atomic(two_steps, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from PIL import Image

    from sim.plots import FIGURES, write_plots

    _, rep = two_steps
    paths = write_plots(rep, tmp_path / "plots")
    assert sorted(p.name for p in paths) == sorted(FIGURES)
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(FIGURES)  # no temps
    with Image.open(tmp_path / "plots" / "footprints.png") as im:
        rgb = np.asarray(im.convert("RGB")).astype(float)
    assert (rgb.sum(axis=2) < 700).mean() > 0.02  # drawn, not blank


# ------------------------------------------------------------------ the walk's log as CSV
def test_walk_log_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``sim walk --log OUT.csv``: the recorded series, checked against physics rather than
    against the writer: the logged CoM velocity (the controller's kinematics) against the
    central differences of the logged CoM position, the stance sole (MuJoCo's site) on the
    ground and in contact through every single support, one row per 10 ms of the walk's time."""
    import csv

    from sim.recorder import LOG_COLUMNS
    from wbc_qp.walking import Phase

    out = tmp_path / "walk.csv"
    js = tmp_path / "walk.json"
    assert sim_main(["walk", "--steps", "2", "--log", str(out), "--json", str(js)]) == 0
    assert f"log                  {out} (" in capsys.readouterr().out
    rows = list(csv.DictReader(out.open()))
    names = list(rows[0])
    assert len(names) == sum(LOG_COLUMNS.values()) and names[:4] == ["t", "phase", "stance", "com_x"]

    def col(k: str) -> np.ndarray:
        return np.array([float(r[k]) if r[k] else np.nan for r in rows])

    t, ph, st = col("t"), col("phase"), col("stance")
    sim_time = json.loads(js.read_text())["sim_time"]
    assert len(rows) == pytest.approx(sim_time / 0.01, abs=2)
    assert np.allclose(np.diff(t), 0.01, atol=1e-9)
    for a in ("x", "y"):
        pos, vel = col(f"com_{a}"), col(f"com_vel_{a}")
        fd = (pos[2:] - pos[:-2]) / (t[2:] - t[:-2])
        err = fd - vel[1:-1]
        assert np.abs(vel).max() > 0.1  # it walked
        assert math.sqrt(float(np.mean(err**2))) < 2e-3 and np.abs(err).max() < 1e-2
    single = ph == int(Phase.SINGLE)
    assert single.sum() > 50
    stance_z = np.where(st == 0, col("feet_left_z"), col("feet_right_z"))[single]
    stance_contact = np.where(st == 0, col("contact_left"), col("contact_right"))[single]
    assert np.abs(stance_z).max() < 2e-3 and stance_contact.min() == 1.0
    # vertical momentum balance: from rest to rest, the soles' logged normal forces carry the
    # robot's weight (MuJoCo's body masses) on average (measured 0.1 %)
    from sim.walk import WalkParameters, WalkSimulation

    mass = float(WalkSimulation(WalkParameters(steps=1)).model.body_mass.sum())
    support = col("normal_force_left") + col("normal_force_right")
    assert float(np.mean(support)) / (mass * 9.81) == pytest.approx(1.0, abs=0.01)
    # in single support the stance sole carries it, the swing sole (after its lift-off) nothing
    left, right = col("normal_force_left"), col("normal_force_right")
    swing_f = np.where(st == 0, right, left)[single]
    stance_f = np.where(st == 0, left, right)[single]
    assert float(np.median(swing_f)) < 1.0 and (swing_f < 1.0).mean() > 0.8
    assert float(np.median(stance_f)) / (mass * 9.81) == pytest.approx(1.0, abs=0.1)
    # a straight walk: the base stays upright and keeps its heading (measured 0.8 deg, 3.2 deg)
    assert np.abs(col("base_rpy_roll")).max() < math.radians(3.0)
    assert np.abs(col("base_rpy_pitch")).max() < math.radians(6.0)
    assert np.abs(col("base_rpy_yaw")).max() < math.radians(1.0)
    # no swing reference in double support: empty fields, not a number
    double = ph == int(Phase.DOUBLE)
    assert double.any() and np.isnan(col("swing_ref_x")[double]).all()
    assert np.isfinite(col("swing_ref_x")[single]).all()
    # bad paths before the walk, nothing written; --log is a single push's only
    assert sim_main(["walk", "--steps", "1", "--log", str(tmp_path / "w.txt")]) == 2
    assert "--log" in _one_line_error(capsys)
    assert sim_main(["push", "--search", "--log", str(tmp_path / "p.csv")]) == 2
    assert "--log applies to a single push only" in _one_line_error(capsys)
    assert not (tmp_path / "w.txt").exists() and not (tmp_path / "p.csv").exists()


def test_walk_log_csv_ankle_cop_balances_the_measured_cop(tmp_path: Path) -> None:
    """The log's two centres of pressure of each sole come from independent quantities of the
    simulation: ``cop_*`` from MuJoCo's contact forces (the F/T sensors), ``ankle_cop_*`` from
    the ankle joints' torques (actuators and damping) through the foot's balance. On the stance
    sole of a walk, resting flat, they agree within 1.2 mm (measured: median 0.2 mm); both lie in
    the foot rectangle, and a foot without load has neither (empty fields)."""
    import csv

    from sim.robots import get_robot
    from wbc_qp.walking import Phase

    feet = get_robot("legs").feet  # the contact rectangles of the walking robot's description
    out = tmp_path / "walk.csv"
    assert sim_main(["walk", "--steps", "4", "--log", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))

    def col(k: str) -> np.ndarray:
        return np.array([float(r[k]) if r[k] else np.nan for r in rows])

    single = col("phase") == int(Phase.SINGLE)
    stance = col("stance")
    assert single.sum() > 300
    for i, side in enumerate(("left", "right")):
        on = single & (stance == i)
        cop = np.stack([col(f"cop_{side}_x"), col(f"cop_{side}_y")], axis=1)[on]
        ank = np.stack([col(f"ankle_cop_{side}_x"), col(f"ankle_cop_{side}_y")], axis=1)[on]
        assert np.isfinite(cop).all() and np.isfinite(ank).all()
        err = np.abs(ank - cop)
        assert float(np.median(err)) < 5e-4 and float(err.max()) < 2.5e-3
        assert np.ptp(cop[:, 0]) > 0.03  # the CoP travels along the sole (d_ss 0.05 m)
        r = feet[side]  # inside the foot rectangle
        assert cop[:, 0].min() > r.x_min and cop[:, 0].max() < r.x_max
        assert cop[:, 1].min() > r.y_min and cop[:, 1].max() < r.y_max
        swing = single & (stance != i) & (col(f"normal_force_{side}") < 1.0)
        assert swing.sum() > 100 and np.isnan(col(f"cop_{side}_x")[swing]).all()
        assert np.isnan(col(f"ankle_cop_{side}_y")[swing]).all()


def test_walk_log_csv_stance_tilt_reads_the_ramp(tmp_path: Path) -> None:
    """The logged stance-sole tilt (MuJoCo's site) against the ground it stands on: on level
    ground its pitch is 0, with the sole wholly on a 3 deg ramp up along x it is minus the slope
    (measured -3.02 deg median, within 0.11 deg), its roll 0 on both (within 0.1 deg)."""
    import csv

    out = tmp_path / "ramp.csv"
    argv = ["walk", "--steps", "8", "--ground-adaptation", "--terrain", "ramp:3deg@1.0",
            "--log", str(out)]  # fmt: skip
    assert sim_main(argv) == 0
    rows = list(csv.DictReader(out.open()))

    def col(k: str) -> np.ndarray:
        return np.array([float(r[k]) if r[k] else np.nan for r in rows])

    from wbc_qp.walking import Phase

    single = col("phase") == int(Phase.SINGLE)
    stance = col("stance")
    x = np.where(stance == 0, col("feet_left_x"), col("feet_right_x"))  # the sole's site
    pitch, roll = np.degrees(col("stance_tilt_pitch")), np.degrees(col("stance_tilt_roll"))
    level = single & (x < 0.9)  # (the sole spans x - 0.08 .. x + 0.13: wholly before the ramp)
    ramp = single & (x > 1.1) & (x < 1.85)  # wholly on it
    assert level.sum() > 100 and ramp.sum() > 100
    assert np.abs(pitch[level]).max() < 0.3
    assert np.median(pitch[ramp]) == pytest.approx(-3.0, abs=0.1)
    assert np.abs(pitch[ramp] + 3.0).max() < 0.3
    assert np.abs(roll[level | ramp]).max() < 0.3


def test_walk_log_csv_base_yaw_follows_the_turn(tmp_path: Path) -> None:
    """The logged base yaw (MuJoCo's base body) of a turning walk ends at the commanded heading,
    4 steps of 10 deg (measured 39.999 deg), and stays between the headings on the way."""
    import csv

    out = tmp_path / "turn.csv"
    assert sim_main(["walk", "--steps", "4", "--turn", "10", "--log", str(out)]) == 0
    yaw = np.degrees([float(r["base_rpy_yaw"]) for r in csv.DictReader(out.open())])
    assert yaw[-1] == pytest.approx(40.0, abs=1.0)
    assert yaw.min() > -2.0 and yaw.max() < 42.0
