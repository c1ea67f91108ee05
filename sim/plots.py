"""Figures of a walk, analogues of the thesis' figures 4.11-4.14 and 5.1-5.4 (``--plots DIR``).

* ``com.png``: CoM x, y, z with their references over time (figures 4.11, 4.12, 4.13; 5.1 for a
  run without replanning);
* ``zmp.png``: measured ZMP (force-torque, filtered and raw) against the reference (4.14; 5.2);
* ``replanning.png``: close look at the CoM y reference around a few step starts, where the
  replanned reference restarts at the measured CoM (5.3);
* ``swing.png``: swing foot position in the stance foot frame, reference and actual (5.4);
* ``footprints.png``: foot boxes at their landings, support polygons and the ZMP path in the
  ground plane (the layout of figure 4.9).

Every figure is written with matplotlib's Agg backend (no display needed), atomically (a
temporary file renamed onto the target). The foot boxes are the report's
(:attr:`sim.walk.WalkReport.foot_half_size`, ``foot_offset``: the model's contact boxes).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lipm_opt.io import atomic_write
from sim.walk import PHASES, WalkReport

__all__ = ["FIGURES", "footprints_figure", "replanning_title", "write_plots"]

#: File names written by :func:`write_plots`, with the thesis figures they correspond to.
FIGURES: dict[str, str] = {
    "com.png": "figures 4.11-4.13, 5.1",
    "zmp.png": "figures 4.14, 5.2",
    "replanning.png": "figure 5.3",
    "swing.png": "figure 5.4",
    "footprints.png": "figure 4.9 (layout)",
}


def _save(fig: Any, path: Path) -> None:
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))


def replanning_title(report: WalkReport) -> str:
    """The title of ``replanning.png``: what the figure shows for this run."""
    p = report.params
    n = min(4, len(report.steps))
    what = (
        "each replanned reference restarts at the measured CoM"
        if p.replan
        else "one plan of all steps (no replanning): the reference never restarts"
    )
    return f"CoM y around the first {n} step starts (dotted) - {what} ({FIGURES['replanning.png']})"


def _box(report: WalkReport, x: float, y: float, side: str, yaw: float = 0.0) -> np.ndarray:
    """The foot box's corners (4, 2) [m] with the sole at (x, y) and heading ``yaw`` [rad] (the
    report's foot geometry: half sizes and the box centre's offset in the sole frame)."""
    assert report.foot_half_size is not None and report.foot_offset is not None
    hx, hy = report.foot_half_size
    ox, oy = report.foot_offset[side]
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) + np.array([ox, oy])
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def footprints_figure(report: WalkReport) -> Any:
    """Footprints, stance polygons, ZMP and CoM paths in the ground plane (figure 4.9's layout).

    The axes are tight around the foot boxes and paths (2 cm margin, equal aspect, the figure
    sized to the walk's extent) and the legend is outside the axes, in a strip below them. Needs the
    report's foot geometry (raises ValueError without it).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    if report.foot_half_size is None or report.foot_offset is None:
        raise ValueError("report: footprints need foot_half_size and foot_offset (the model's feet)")
    lg = report.log
    feet = lg["feet"]
    prints = [(feet[0, 0:2], "left", 0.0), (feet[0, 3:5], "right", 0.0)]  # at home
    for r in report.steps:
        if r["landing"] is not None:
            side = "right" if r["stance"] == "left" else "left"
            prints.append((np.asarray(r["landing"]), side, float(r.get("landing_yaw", 0.0))))
    boxes = [(_box(report, float(x), float(y), side, yaw), side) for (x, y), side, yaw in prints]
    stance = [
        _box(report, *map(float, r["stance_foot"]), r["stance"], float(r.get("heading", 0.0)))
        for r in report.steps
    ]
    pts = np.concatenate([b for b, _ in boxes] + [lg[k][:, :2] for k in ("zmp_ref", "zmp", "com")])
    pts = pts[np.isfinite(pts).all(axis=1)]
    pad = 0.02
    (x0, y0), (x1, y1) = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    width = 12.0
    height = min(10.0, max(2.0, width * (y1 - y0) / (x1 - x0))) + 1.2  # + title and legend
    fig, ax = plt.subplots(figsize=(width, height))
    for b, side in boxes:
        col = "C2" if side == "left" else "C4"
        ax.add_patch(Polygon(b, closed=True, fill=False, ec=col, lw=1.0))
    for b in stance:
        ax.add_patch(Polygon(b, closed=True, fc="C5", alpha=0.08, ec="none"))
    ax.plot([], [], color="C2", lw=1.0, label="left foot")
    ax.plot([], [], color="C4", lw=1.0, label="right foot")
    ax.fill([], [], fc="C5", alpha=0.3, label="single-support polygon")
    ax.plot(lg["zmp_ref"][:, 0], lg["zmp_ref"][:, 1], "C1--", lw=1.0, label="ZMP reference")
    ax.plot(lg["zmp"][:, 0], lg["zmp"][:, 1], "C0", lw=0.8, label="ZMP measured (filtered)")
    ax.plot(lg["com"][:, 0], lg["com"][:, 1], "k", lw=0.8, label="CoM")
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=6, fontsize=8, frameon=False)
    ax.set_title(f"Footprints, stance polygons, ZMP and CoM: {_title(report)}")
    fig.tight_layout(rect=(0.0, 0.4 / height, 1.0, 1.0))  # the legend's strip below the axes
    return fig


def _title(report: WalkReport) -> str:
    p = report.params
    parts = [
        p.controller,
        "stabilizer" if p.stabilizer else "no stabilizer",
        "replanning" if p.replan else "no replanning",
        "constant $z_{c,ref}$" if p.constant_height else "$z_{c,ref}$ reset per step",
    ]
    end = f"fell at {report.fall_time:.2f} s" if report.fell else f"{report.steps_completed} steps"
    return f"{', '.join(parts)} - {end}"


def _phase_spans(ax: object, t: np.ndarray, phase: np.ndarray) -> None:
    """Shade the double-support intervals."""
    ds = np.isin(phase, [PHASES.index("double"), PHASES.index("stop_double")])
    if not ds.any():
        return
    edges = np.flatnonzero(np.diff(np.r_[0, ds.astype(int), 0]))
    for a, b in zip(edges[0::2], edges[1::2], strict=True):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.9", lw=0)  # type: ignore[attr-defined]


def write_plots(report: WalkReport, directory: str | Path) -> list[Path]:
    """Write the figures of :data:`FIGURES` for ``report`` into ``directory``; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    lg = report.log
    if lg["t"].shape[0] == 0:
        return []
    t = lg["t"][:, 0]
    phase = lg["phase"][:, 0]
    title = _title(report)
    paths: list[Path] = []

    # CoM tracking (4.11-4.13, 5.1)
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("x", "y", "z"), strict=True)):
        _phase_spans(ax, t, phase)
        ax.plot(t, lg["com_ref"][:, i], "C1--", lw=1.2, label="reference")
        ax.plot(t, lg["com"][:, i], "C0", lw=1.0, label="actual")
        ax.set_ylabel(f"${name}_c$ [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"CoM tracking ({FIGURES['com.png']}): {title}")
    fig.tight_layout()
    paths.append(out / "com.png")
    _save(fig, paths[-1])
    plt.close(fig)

    # ZMP tracking (4.14, 5.2)
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("x", "y"), strict=True)):
        _phase_spans(ax, t, phase)
        ax.plot(t, lg["zmp_raw"][:, i], color="0.6", lw=0.6, label="measured (raw F/T)")
        ax.plot(t, lg["zmp"][:, i], "C0", lw=1.0, label="measured (filtered, 4.17)")
        ax.plot(t, lg["zmp_ref"][:, i], "C1--", lw=1.2, label="reference")
        ax.set_ylabel(f"$p_{name}$ [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"ZMP tracking ({FIGURES['zmp.png']}): {title}")
    fig.tight_layout()
    paths.append(out / "zmp.png")
    _save(fig, paths[-1])
    plt.close(fig)

    # Close look at replanning (5.3): CoM y around the first few step starts.
    starts = [r["t0"] for r in report.steps[:4]]
    fig, ax = plt.subplots(figsize=(10, 4))
    lo = (starts[0] - 0.3) if starts else t[0]
    hi = (starts[-1] + 0.3) if starts else t[-1]
    m = (t >= lo) & (t <= hi)
    ref_label = "reference (replanned)" if report.params.replan else "reference (one plan)"
    ax.plot(t[m], lg["com_ref"][m, 1], "C1.", ms=2, label=ref_label)
    ax.plot(t[m], lg["com"][m, 1], "C0", lw=1.0, label="actual")
    for s in starts:
        ax.axvline(s, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("$y_c$ [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    ax.set_title(replanning_title(report), fontsize=10)
    fig.tight_layout()
    paths.append(out / "replanning.png")
    _save(fig, paths[-1])
    plt.close(fig)

    # Swing foot in the stance frame (5.4).
    yaw = lg["stance_yaw"][:, 0]
    c, s = np.cos(yaw), np.sin(yaw)

    def in_stance(p: np.ndarray) -> np.ndarray:
        d = p - lg["stance_foot"]
        return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])

    act = in_stance(lg["swing"])
    ref = in_stance(lg["swing_ref"])
    swinging = np.isin(phase, [PHASES.index("single"), PHASES.index("stop_single")])
    act[~swinging] = np.nan
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("x", "y", "z"), strict=True)):
        ax.plot(t, ref[:, i], "C1--", lw=1.2, label="reference")
        ax.plot(t, act[:, i], "C0", lw=1.0, label="actual")
        ax.set_ylabel(f"$^f{name}_{{sw}}$ [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"Swing foot in the stance foot frame ({FIGURES['swing.png']})")
    fig.tight_layout()
    paths.append(out / "swing.png")
    _save(fig, paths[-1])
    plt.close(fig)

    # Footprints, support polygons and the ZMP path (4.9 layout).
    if report.foot_half_size is not None and report.foot_offset is not None:
        fig = footprints_figure(report)
        paths.append(out / "footprints.png")
        _save(fig, paths[-1])
        plt.close(fig)
    return paths


def write_speed_plot(report: WalkReport, directory: str | Path) -> Path:
    """``speed.png`` of a walk with a speed profile (issue 11): the commanded speed [m/s] and
    each step's measured speed (CoM x advance over the step's duration) against time, and the
    period of every step chosen by case I (2.31; open markers: no root in the period window, the
    least residual). Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lipm_opt.feedback import SpeedProfile

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    p = report.params
    if p.speed_profile is None:
        raise ValueError("write_speed_plot needs a walk with a speed_profile")
    prof = SpeedProfile(p.speed_profile)
    t0 = p.settle_time + p.start_duration
    recs = [r for r in report.steps if "commanded_speed" in r]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    end = max([prof.end] + [r["t0"] - t0 + r["period"] for r in recs])
    tt = np.linspace(0.0, end, 400)
    ax1.plot(tt, [prof.speed(x) for x in tt], "C1--", lw=1.2, label="commanded (profile)")
    done = [r for r in recs if "measured_speed" in r]
    ax1.step(
        [r["t0"] - t0 for r in done], [r["measured_speed"] for r in done], "C0", where="post",
        label="measured (CoM x advance / step duration)",
    )  # fmt: skip
    ax1.plot([r["t0"] - t0 for r in recs], [r["commanded_speed"] for r in recs], "C1o", ms=3)
    ax1.set_ylabel("speed [m/s]")
    ax1.grid(alpha=0.3)
    ax1.legend(loc="upper right")
    ax1.set_title(f"speed profile: {p.robot}, {report.steps_completed} steps (issue 11)")
    for exact, style in ((True, "C2o"), (False, "C3o")):
        sel = [r for r in recs if r["period_exact"] == exact]
        ax2.plot(
            [r["t0"] - t0 for r in sel], [r["period"] for r in sel], style,
            mfc=None if exact else "none",
            label="case I root" if exact else "no root in the window: least residual",
        )  # fmt: skip
    lo, hi = p.speed_period_bounds
    ax2.axhline(lo, color="0.5", lw=0.8, ls=":")
    ax2.axhline(hi, color="0.5", lw=0.8, ls=":")
    ax2.set_ylabel("step period T [s]")
    ax2.set_xlabel("t from the first step [s]")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="upper right")
    fig.tight_layout()
    path = out / "speed.png"
    _save(fig, path)
    plt.close(fig)
    return path
