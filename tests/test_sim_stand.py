"""``python -m sim stand``: 10 s in ``home`` without falling, slipping or drifting."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim import __main__ as cli
from sim import render
from sim.stand import StandParameterError, StandParams, StandSimulation, run_stand


@pytest.fixture(scope="module")
def ten_seconds() -> tuple[StandSimulation, dict[str, float]]:
    sim = StandSimulation(StandParams(seconds=10.0))
    sites = [sim.model.site(s).id for s in ("left_sole_site", "right_sole_site")]
    sole0 = sim.data.site_xpos[sites, :2].copy()
    com0 = sim.data.subtree_com[0].copy()
    worst = {"slip": 0.0, "drift": 0.0}
    for _ in range(10_000):
        sim.step()
        # Independent bookkeeping, after the full step (mj_forward refreshes the positions).
        if sim.steps % 100 == 0:
            mujoco.mj_forward(sim.model, sim.data)
            slip = np.linalg.norm(sim.data.site_xpos[sites, :2] - sole0, axis=1).max()
            drift = np.linalg.norm(sim.data.subtree_com[0] - com0)
            worst["slip"] = max(worst["slip"], float(slip))
            worst["drift"] = max(worst["drift"], float(drift))
    return sim, worst


def test_stands_ten_seconds(ten_seconds: tuple[StandSimulation, dict[str, float]]) -> None:
    sim, worst = ten_seconds
    report = sim.report()
    assert report.seconds == pytest.approx(10.0)
    assert not report.fell
    assert report.foot_slip.max() < 1e-3 and worst["slip"] < 1e-3
    assert report.com_drift < 5e-3 and worst["drift"] < 5e-3
    # The running maxima agree with the independent samples (the report sees every step).
    assert report.com_drift >= worst["drift"] - 1e-5
    assert report.foot_slip.max() >= worst["slip"] - 1e-5
    # In contact at every step but the first: the home keyframe puts the soles exactly at z = 0
    # (zero penetration), so MuJoCo's first step may find no contact (distance +1e-17 m).
    assert report.contact_fraction.min() >= 1.0 - 1.0 / sim.steps
    assert sim.steps == 10_000
    assert report.com[2] == pytest.approx(0.59, abs=5e-3)
    assert report.zmp_com_distance < 2e-3


def test_run_stand_and_cli(capsys: pytest.CaptureFixture[str]) -> None:
    report = run_stand(StandParams(seconds=0.2))
    assert report.seconds == pytest.approx(0.2) and not report.fell
    assert cli.main(["stand", "--seconds", "0.2"]) == 0
    out = capsys.readouterr().out
    for word in ("CoM drift", "foot slip", "contact", "ZMP", "fell"):
        assert word in out


def test_cli_rejects_bad_seconds(capsys: pytest.CaptureFixture[str]) -> None:
    for bad in ("0", "-1", "nan", "abc", "4000", "1e-9", "0.0009"):
        assert cli.main(["stand", "--seconds", bad]) == 2
        captured = capsys.readouterr()
        assert "--seconds" in captured.err and captured.out == ""
        assert len(captured.err.strip().splitlines()) == 1
    with pytest.raises(StandParameterError, match="seconds must be within"):
        StandParams(seconds=0.0)
    with pytest.raises(StandParameterError, match="fall_base_height"):
        StandParams(fall_base_height=-1.0)
    with pytest.raises(StandParameterError, match="zmp_grace_time"):
        StandParams(zmp_grace_time=float("nan"))


def test_every_subcommand_module_registers() -> None:
    parser = cli.build_parser()
    args = parser.parse_args(["stand"])
    assert args.command == "stand" and args.seconds == 10.0 and callable(args.func)


def test_viewer_without_display_says_so(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(render.sys, "platform", "linux")
    assert cli.main(["stand", "--seconds", "0.1", "--viewer"]) == 2
    err = capsys.readouterr().err
    assert "needs a display" in err and ".gif" in err and len(err.strip().splitlines()) == 1


def test_no_gl_backend_says_so(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("MUJOCO_GL", "nosuchbackend")
    with pytest.raises(render.RenderUnavailableError, match=r"no OpenGL backend.*nosuchbackend"):
        run_stand(StandParams(seconds=0.1), video=str(tmp_path / "x.gif"))


def test_no_mp4_encoder_says_so(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    real_import = render.importlib.import_module

    def no_imageio(name: str) -> object:
        if name.startswith("imageio"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name)

    monkeypatch.setattr(render.importlib, "import_module", no_imageio)
    monkeypatch.setattr(render.shutil, "which", lambda _: None)
    with pytest.raises(render.RenderUnavailableError, match=r"imageio-ffmpeg.*ffmpeg executable"):
        render._Encoder(tmp_path / "x.mp4", 30.0, 64, 48)
    with pytest.raises(render.RenderParameterError, match=r"\.mp4 or \.gif"):
        render._Encoder(tmp_path / "x.avi", 30.0, 64, 48)


def test_gif_video_offscreen(tmp_path: Path) -> None:
    """Offscreen rendering (EGL on this machine) takes one frame per 1/fps of simulated time."""
    from PIL import Image

    out = tmp_path / "stand.gif"
    sim = StandSimulation(StandParams(seconds=0.1))
    with render.VideoRecorder(sim.model, out, width=320, height=240, fps=30.0) as rec:
        rec.capture(sim.data)
        for _ in range(100):
            sim.step()
            rec.capture(sim.data)
    assert rec.frames == 4  # t = 0, 1/30, 2/30, 3/30 s
    with Image.open(out) as im:
        assert im.size == (320, 240)
        pixels = np.asarray(im.convert("RGB"))
    assert pixels.std() > 10.0  # a scene, not a blank frame
    with pytest.raises(render.RenderParameterError, match="fps"):
        render.VideoRecorder(sim.model, out, fps=0.0)


def test_hold_controller_status_against_mujoco_and_scipy(
    ten_seconds: tuple[StandSimulation, dict[str, float]],
) -> None:
    """The stand's controller status: its CoM against MuJoCo's, its F/T ZMP under the CoM, and
    its support margin against scipy's convex hull of the MuJoCo foot-box corners."""
    from scipy.spatial import ConvexHull

    sim, _ = ten_seconds
    st = sim.controller.status
    mujoco.mj_forward(sim.model, sim.data)
    np.testing.assert_allclose(st.com, sim.data.subtree_com[0], atol=2e-5)  # one step apart
    assert np.linalg.norm(st.zmp_raw - st.com[:2]) < 2e-3 and st.contact.all()
    corners = []
    for name in ("left_foot", "right_foot"):
        g = sim.model.geom(name).id
        half = sim.model.geom_size[g]
        rot = sim.data.geom_xmat[g].reshape(3, 3)
        for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            corners.append((sim.data.geom_xpos[g] + rot @ (half * (sx, sy, -1.0)))[:2])
    hull = ConvexHull(np.array(corners))
    inside = -np.max(hull.equations[:, :2] @ st.zmp_raw + hull.equations[:, 2])
    # The description's foot rectangles are the MuJoCo foot boxes (same sole frames).
    assert st.margin == pytest.approx(inside, abs=1e-4) and st.margin > 0.05


def test_a_stand_that_collapses_is_a_fall_with_its_time() -> None:
    """Servos at 2 % stiffness cannot hold home: the stand ends as a base-height fall at the time
    the base crosses the threshold in an independent MuJoCo loop with the same set-points."""
    from sim.monitor import FallCause
    from sim.robots import build_mujoco, get_robot

    model = build_mujoco(get_robot("legs"))
    model.actuator_gainprm[:, 0] *= 0.02
    model.actuator_biasprm[:, 1] *= 0.02
    report = run_stand(StandParams(seconds=5.0), model=model)
    assert report.fall is not None and report.fall.cause == FallCause.BASE_HEIGHT
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, 0)
    mujoco.mj_forward(model, d)
    base = model.body("base").id
    while d.xpos[base, 2] >= report.fall_base_height and d.time < 5.0:
        mujoco.mj_step(model, d)
    assert d.time < 5.0 and report.fall.time == pytest.approx(d.time, abs=2e-3)
    assert report.seconds == pytest.approx(report.fall.time)
    assert cli.main(["stand", "--seconds", "0.05"]) == 0  # (the CLI still stands)
