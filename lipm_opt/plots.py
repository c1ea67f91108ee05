"""Figures of the CLI: 2.8 / 2.9 for case I, 4.9 / 4.10 for a replanned step.

Drawn on a ``matplotlib.figure.Figure`` with the Agg canvas, so no global backend is changed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .period import PeriodSolution
from .replan import StepPlan

__all__ = ["plot_period", "plot_step"]


def _figure(rows: int, cols: int, size: tuple[float, float]):  # type: ignore[no-untyped-def]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False)


def plot_period(sol: PeriodSolution, search_range: tuple[float, float], path: str | Path) -> Path:
    """Figure 2.8 (x_u*(0, T) against T, the target and the roots) and 2.9 (ZMP and CoM over time)."""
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
    t = np.linspace(sol.t0, sol.zmp_trajectory.end + 2.0, 800)
    pos, vel = sol.com(t)
    b.plot(t, sol.zmp(t), label="ZMP")
    b.plot(t, pos, label="CoM")
    b.plot(t, vel, ls=":", label="CoM velocity [m/s]")
    b.set_xlabel("t [s]")
    b.set_ylabel("x [m]")
    b.set_title(f"CoM generation, T = {sol.period:.4f} s (figure 2.9)")
    b.legend(fontsize=8)
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out


def plot_step(plan: StepPlan, path: str | Path) -> Path:
    """Figure 4.9 (ZMP / CoM in x, y and the ground plane with footholds) and 4.10 (swing foot)."""
    fig, ax = _figure(2, 2, (11.0, 8.0))
    t = np.linspace(plan.t0, plan.end + 1.0, 800)
    zmp = plan.zmp(t)
    pos, _, _ = plan.com(t)
    for k, name in enumerate("xy"):
        a = ax[0, k]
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
    half_l, half_w = 0.075, 0.04
    for i, (fx, fy) in enumerate(feet):
        color = "C2" if i % 2 == 0 else "C1"
        g.plot(
            [fx - half_l, fx + half_l, fx + half_l, fx - half_l, fx - half_l],
            [fy - half_w, fy - half_w, fy + half_w, fy + half_w, fy - half_w],
            color=color,
            lw=0.8,
        )
    g.plot(feet[:, 0], feet[:, 1], "k+", label="footholds")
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
    s.set_ylabel("[m]")
    s.set_title("Swing foot trajectory (figure 4.10)")
    s.legend(fontsize=8)
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out
