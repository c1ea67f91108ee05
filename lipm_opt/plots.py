"""Figures of the CLI: 2.8 / 2.9 for case I, 4.9 / 4.10 for a replanned step.

Drawn on a ``matplotlib.figure.Figure`` with the Agg canvas, so no global backend is changed.
:func:`figure_period` / :func:`figure_step` return the Figure; :func:`plot_period` /
:func:`plot_step` also write it, atomically, as PNG, PDF or SVG (by the file's suffix).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .io import atomic_write, check_output_path
from .period import PeriodSolution
from .replan import StepPlan

__all__ = ["PLOT_SUFFIXES", "figure_period", "figure_step", "plot_period", "plot_step"]

PLOT_SUFFIXES = (".png", ".pdf", ".svg")
"""File types the figures are written as (matplotlib's Agg, PDF and SVG backends)."""

DS_LABEL = "double support (ZMP shifts to the next foot)"


def _figure(rows: int, cols: int, size: tuple[float, float]):  # type: ignore[no-untyped-def]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False)


def _bands(ax, knots: np.ndarray, double_support: list[int]) -> None:  # type: ignore[no-untyped-def]
    """Shade the double-support pieces (indices into the knot intervals), one legend entry."""
    for k, i in enumerate(double_support):
        ax.axvspan(knots[i], knots[i + 1], color="0.85", lw=0, label=DS_LABEL if k == 0 else None)


def _save(fig, path: str | Path) -> Path:  # type: ignore[no-untyped-def]
    out = check_output_path(path, "path", PLOT_SUFFIXES)
    fmt = out.suffix.lower().lstrip(".")
    return atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=110, format=fmt))


def figure_period(sol: PeriodSolution, search_range: tuple[float, float]):  # type: ignore[no-untyped-def]
    """Figure 2.8 (x_u*(0, T) against T, the target and the roots) and 2.9 (ZMP and CoM over
    time, the CoM velocity on its own axis, the double supports shaded)."""
    fig, ax = _figure(1, 2, (11.0, 4.2))
    periods = np.geomspace(search_range[0], search_range[1], 300)
    a = ax[0, 0]
    a.plot(periods, sol.xu_star_curve(periods), label="x_u*(0, T)")
    a.axhline(sol.target, color="k", ls="--", lw=0.8, label="x_c(0) + ẋ_c(0)/ω")
    a.plot(sol.roots, [sol.target] * len(sol.roots), "o", color="C3", label="roots")
    a.axvline(sol.period, color="C2", lw=0.8, label=f"feasible T = {sol.period:.4f} s")
    a.set_xscale("log")
    a.set_xlabel("T [s]")
    a.set_ylabel("x_u*(0) [m]")
    a.set_title("Solution of T (figure 2.8)")
    a.legend(fontsize=8)
    b = ax[0, 1]
    knots = sol.zmp_trajectory.knots
    _bands(b, knots, list(range(0, knots.size - 1, 2)))  # case I: cubic double support first
    t = np.linspace(sol.t0, sol.zmp_trajectory.end + 2.0, 800)
    pos, vel = sol.com(t)
    b.plot(t, sol.zmp(t), label="ZMP x_zmp")
    b.plot(t, pos, label="CoM x_c")
    b.set_xlabel("t [s]")
    b.set_ylabel("x [m]")
    v = b.twinx()
    v.plot(t, vel, ls=":", color="C3", label="CoM velocity ẋ_c")
    v.set_ylabel("ẋ_c [m/s]")
    handles, labels = b.get_legend_handles_labels()
    h2, l2 = v.get_legend_handles_labels()
    b.legend(handles + h2, labels + l2, fontsize=8, loc="upper left")
    b.set_title(f"CoM generation, T = {sol.period:.4f} s (figure 2.9)")
    return fig


def plot_period(sol: PeriodSolution, search_range: tuple[float, float], path: str | Path) -> Path:
    """Write :func:`figure_period` to ``path`` (.png, .pdf or .svg); returns the path written."""
    return _save(figure_period(sol, search_range), path)


def figure_step(plan: StepPlan):  # type: ignore[no-untyped-def]
    """Figure 4.9 (ZMP / CoM in x, y, double supports shaded, and the ground plane with the foot
    boxes of each side) and 4.10 (swing foot)."""
    fig, ax = _figure(2, 2, (11.0, 8.0))
    t = np.linspace(plan.t0, plan.end + 1.0, 800)
    zmp = plan.zmp(t)
    pos, _, _ = plan.com(t)
    knots = plan.zmp_trajectory.knots
    for k, name in enumerate("xy"):
        a = ax[0, k]
        _bands(a, knots, list(range(1, knots.size - 1, 2)))  # case II: single support first
        a.plot(t, zmp[:, k], label=f"{name}_zmp")
        a.plot(t, pos[:, k], label=f"{name}_c")
        a.set_xlabel("t [s]")
        a.set_ylabel(f"{name} [m]")
        a.set_title(f"Replanned ZMP and CoM, {name} (figure 4.9)")
        a.legend(fontsize=8)
    g = ax[1, 0]
    g.plot(zmp[:, 0], zmp[:, 1], label="ZMP")
    g.plot(pos[:, 0], pos[:, 1], label="CoM")
    stance0 = plan.zmp(plan.t0)[0]
    feet = np.vstack([stance0, plan.footholds])
    sides = [plan.stance_sides[0]] + [("right" if s == "left" else "left") for s in plan.stance_sides]
    half_l, half_w = 0.075, 0.04
    seen: set[str] = set()
    for (fx, fy), side in zip(feet, sides, strict=True):
        color = "C2" if side == "left" else "C1"
        g.plot(
            [fx - half_l, fx + half_l, fx + half_l, fx - half_l, fx - half_l],
            [fy - half_w, fy - half_w, fy + half_w, fy + half_w, fy - half_w],
            color=color,
            lw=0.8,
            label=None if side in seen else f"{side} foot (0.15 m x 0.08 m box)",
        )
        seen.add(side)
    g.plot(feet[:, 0], feet[:, 1], "k+", label="footholds (planned ZMP at each step end)")
    g.set_aspect("equal", adjustable="datalim")
    g.set_xlabel("x [m]")
    g.set_ylabel("y [m]")
    g.set_title("Ground plane (figure 4.9)")
    g.legend(fontsize=8)
    s = ax[1, 1]
    ts = np.linspace(plan.t0, plan.t0 + plan.duration, 400)
    sw, _, _ = plan.swing(ts)
    for k, name in enumerate("xyz"):
        s.plot(ts, sw[:, k], label=f"{name}_sw")
    s.axvline(plan.t0 + plan.swing_duration, color="k", lw=0.6, ls="--", label="touchdown")
    s.set_xlabel("t [s]")
    s.set_ylabel("swing foot position [m]")
    s.set_title("Swing foot trajectory (figure 4.10)")
    s.legend(fontsize=8)
    return fig


def plot_step(plan: StepPlan, path: str | Path) -> Path:
    """Write :func:`figure_step` to ``path`` (.png, .pdf or .svg); returns the path written."""
    return _save(figure_step(plan), path)
