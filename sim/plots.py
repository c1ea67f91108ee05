"""Figures of a walk, analogues of the thesis' figures 4.11-4.14 and 5.1-5.4 (``--plots DIR``).

* ``com.png``: CoM x, y, z with their references over time (figures 4.11, 4.12, 4.13; 5.1 for a
  run without replanning);
* ``zmp.png``: measured ZMP (force-torque, filtered and raw) against the reference (4.14; 5.2);
* ``replanning.png``: close look at the CoM y reference around a few step starts, where the
  replanned reference restarts at the measured CoM (5.3);
* ``swing.png``: swing foot position in the stance foot frame, reference and actual (5.4);
* ``footprints.png``: foot boxes at their landings, support polygons and the ZMP path in the
  ground plane (the layout of figure 4.9).

Every figure is written with matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.walk import PHASES, WalkReport

__all__ = ["FIGURES", "write_plots"]

#: File names written by :func:`write_plots`, with the thesis figures they correspond to.
FIGURES: dict[str, str] = {
    "com.png": "figures 4.11-4.13, 5.1",
    "zmp.png": "figures 4.14, 5.2",
    "replanning.png": "figure 5.3",
    "swing.png": "figure 5.4",
    "footprints.png": "figure 4.9 (layout)",
}

_FOOT_HALF = (0.105, 0.07)  # foot box half sizes [m], replaced by the model's in write_plots
_FOOT_OFFSET = {"left": (0.025, 0.01), "right": (0.025, -0.01)}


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
    from matplotlib.patches import Polygon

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
    fig.savefig(paths[-1], dpi=110)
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
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    # Close look at replanning (5.3): CoM y around the first few step starts.
    starts = [r["t0"] for r in report.steps[:4]]
    fig, ax = plt.subplots(figsize=(10, 4))
    lo = (starts[0] - 0.3) if starts else t[0]
    hi = (starts[-1] + 0.3) if starts else t[-1]
    m = (t >= lo) & (t <= hi)
    ax.plot(t[m], lg["com_ref"][m, 1], "C1.", ms=2, label="reference (replanned)")
    ax.plot(t[m], lg["com"][m, 1], "C0", lw=1.0, label="actual")
    for s in starts:
        ax.axvline(s, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("$y_c$ [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    ax.set_title(f"CoM y at the step starts ({FIGURES['replanning.png']})")
    fig.tight_layout()
    paths.append(out / "replanning.png")
    fig.savefig(paths[-1], dpi=110)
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
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    # Footprints, support polygons and the ZMP path (4.9 layout).
    fig, ax = plt.subplots(figsize=(12, 4.5))
    hx, hy = report.foot_half_size if report.foot_half_size is not None else _FOOT_HALF

    def box(x: float, y: float, side: str) -> np.ndarray:
        ox, oy = _FOOT_OFFSET[side] if report.foot_offset is None else report.foot_offset[side]
        cx, cy = x + ox, y + oy
        return np.array([[cx - hx, cy - hy], [cx + hx, cy - hy], [cx + hx, cy + hy], [cx - hx, cy + hy]])

    feet = lg["feet"]
    first = {"left": feet[0, 0:2], "right": feet[0, 3:5]}
    prints = [(first["left"], "left"), (first["right"], "right")]
    for r in report.steps:
        if r["landing"] is not None:
            side = "right" if r["stance"] == "left" else "left"
            prints.append((np.asarray(r["landing"]), side))
    for (x, y), side in prints:
        col = "C2" if side == "left" else "C4"
        ax.add_patch(Polygon(box(x, y, side), closed=True, fill=False, ec=col, lw=1.0))
    for r in report.steps:  # single-support polygons: the stance foot box
        x, y = r["stance_foot"]
        ax.add_patch(Polygon(box(x, y, r["stance"]), closed=True, fc="C5", alpha=0.08, ec="none"))
    ax.plot(lg["zmp_ref"][:, 0], lg["zmp_ref"][:, 1], "C1--", lw=1.0, label="ZMP reference")
    ax.plot(lg["zmp"][:, 0], lg["zmp"][:, 1], "C0", lw=0.8, label="ZMP measured (filtered)")
    ax.plot(lg["com"][:, 0], lg["com"][:, 1], "k", lw=0.8, label="CoM")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.autoscale_view()
    ax.set_title(f"Footprints (left green, right purple), stance polygons, ZMP and CoM: {title}")
    fig.tight_layout()
    paths.append(out / "footprints.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
