"""Study rows of ``python -m sim bench``: rows that run many walks and print one summary line.

A scenario row (:mod:`sim.scenarios`) is one walk per controller. A study row is a grid of walks
(issue 11's push map and gait grid, until now only the sweep specs
``sim/sweep/specs/push_map_feedback.toml`` and ``feedback_gait_grid.toml``); its walks go to the
same worker pool as the scenario rows (:func:`sim.bench.run_rows`), and its summary is ONE table
line per controller variant, the per-walk outcomes going to the JSON.

=============  ===========================================================  ======================
name           walks (full; ``--quick``)                                    figure
=============  ===========================================================  ======================
``push_map``   QP, 4-step walk, 0.1 s push on the base in step 2;           smallest force that
               ±x, ±y x {early, mid, late single support (0.2, 0.5, 0.8),  fell, per direction x
               double support (0.5)} x 150..400 N step 50 (quick: +x, +y    phase (a scan: "> max"
               x mid x 200, 300, 400 N); feedback stepping off (``qp``),    when none fell); per
               at 50 Hz (``qp+fb``), at 50 Hz with the step time free       axis the smallest one
               (``qp+fb+ft``, ``feedback_free_time``) and free only when    as an impulse [N s] vs
               the fixed-time plan is infeasible (``qp+fb+fti``): 384
               walks (quick 24)
                                                                            issue 11's 30 / 25,
                                                                            each next to its LIPM
                                                                            capture bound
                                                                            (:mod:`sim.capture`;
                                                                            one unpushed walk)
``gait_grid``  QP, measured velocity policy, feedback stepping 50 Hz;       cells that walked all
               T {0.5, 0.6, 0.8, 1.0, 1.2, 1.5} s x r {0.1, 0.2, 0.3} x     steps / cells; the
               d_ss {0, 0.03, 0.06} m, 60 steps (quick: 3 cells, 10 steps)  failing cells with
                                                                            their fall step, cause
=============  ===========================================================  ======================

The aggregation is in pure functions of the walks' outcome records (:func:`push_map_summary`,
:func:`gait_grid_summary`), so a hand-built outcome table checks it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from sim.push import DIRECTIONS, Push, _signed
from sim.sweep.spec import Run
from sim.walk import WalkParameters

__all__ = [
    "PHASES",
    "PUSH_TARGETS",
    "GaitGridStudy",
    "PushMapStudy",
    "StudyError",
    "controller_label",
    "gait_grid_summary",
    "push_map_summary",
    "studies",
]

#: The push map's phases: name -> (support, fraction of that support at which the push starts).
PHASES: dict[str, tuple[str, float]] = {
    "early": ("single", 0.2),
    "mid": ("single", 0.5),
    "late": ("single", 0.8),
    "double": ("double", 0.5),
}
#: Issue 11's push targets [N s] per axis: the smallest fall must lie above these.
PUSH_TARGETS: dict[str, float] = {"x": 30.0, "y": 25.0}

#: Full and quick grids of the bench's study rows.
PUSH_FORCES = (150.0, 200.0, 250.0, 300.0, 350.0, 400.0)
PUSH_FORCES_QUICK = (200.0, 300.0, 400.0)
GAIT_PERIODS = (0.5, 0.6, 0.8, 1.0, 1.2, 1.5)
GAIT_RATIOS = (0.1, 0.2, 0.3)
GAIT_SS_LENGTHS = (0.0, 0.03, 0.06)
GAIT_STEPS = 60
#: (T [s], r, d_ss [m]) of the quick gait grid: a short period that the legs walk, a short one
#: with a long double support that they fall at (``sim/sweep/specs/feedback_gait_grid.toml``),
#: and the thesis' period.
GAIT_CELLS_QUICK = ((0.5, 0.1, 0.0), (0.6, 0.3, 0.06), (1.0, 0.2, 0.03))
GAIT_STEPS_QUICK = 10
#: Failing cells named in the table line (all of them are in the JSON).
FIRST_FAILURES = 3


class StudyError(ValueError):
    """A study parameter is out of its allowed range; the message names it and the range."""


def _axis(direction: str) -> str:
    """``"x"`` or ``"y"`` for an axis direction (``"-x"`` -> ``"x"``)."""
    return direction.lstrip("-")


# ----------------------------------------------------------------------------- aggregation
def _cause(walk: dict[str, Any]) -> str:
    """A fallen walk's cause without its detail (``fall_cause`` up to its first colon)."""
    return (walk.get("fall_cause") or "unknown").split(":")[0]


def push_map_summary(
    walks: Sequence[dict[str, Any]],
    directions: Sequence[str],
    phases: Sequence[str],
    forces: Sequence[float],
    duration: float,
    targets: dict[str, float] | None = None,
    bounds: dict[str, dict[str, float | None]] | None = None,
) -> dict[str, Any]:
    """The push map of a scan: per (direction, phase) the smallest force that fell [N].

    ``walks`` are outcome records with ``direction``, ``phase`` (a :data:`PHASES` name),
    ``force`` [N], ``fell`` (bool) and ``applied`` (the whole push was applied); every
    (direction, phase, force) of the grid exactly once. A cell whose forces all survived has
    ``min_fall_force`` None (printed ``> max``); ``survived_above`` lists the forces above the
    smallest fall that survived (the outcome is not monotone in the force, issue 11).
    ``fall_causes`` counts the falls by cause (``fall_cause`` up to its first colon; the walk's
    own fall criteria, the filtered ZMP outside the support for ``zmp_grace_time`` included),
    most frequent first.

    Per axis (``x``: the directions ±x; ``y``: ±y) the headline is the smallest fall of its
    cells as an impulse ``force * duration`` [N s], with the cell it came from; ``met`` is
    whether it lies above the target (``targets``, default :data:`PUSH_TARGETS`), and, when
    nothing fell on that axis, whether the largest force tried reaches the target (None: the
    axis was not pushed).

    ``bounds`` (optional, :func:`sim.capture.push_capture_bounds`) gives per direction and phase
    the LIPM capture bound [N s]: each cell gets it as ``capture_bound``, and each axis its
    smallest one with its cell (``bound_min``, ``bound_cell``): what the robot's model allows
    at best, against which the smallest fall and the target read.
    """
    targets = PUSH_TARGETS if targets is None else targets
    grid = sorted(float(f) for f in forces)
    by: dict[tuple[str, str, float], dict[str, Any]] = {}
    for w in walks:
        k = (w["direction"], w["phase"], float(w["force"]))
        if k in by:
            raise StudyError(f"push map: the walk {k} appears twice")
        by[k] = w
    missing = [(d, p, f) for d in directions for p in phases for f in grid if (d, p, f) not in by]
    if missing or len(by) != len(directions) * len(phases) * len(grid):
        raise StudyError(
            f"push map: {len(missing)} walk(s) of the grid missing (first {missing[:1]}) or "
            f"{len(by)} walks for a {len(directions)} x {len(phases)} x {len(grid)} grid"
        )
    cells = []
    for d in directions:
        for p in phases:
            fell = [by[d, p, f]["fell"] for f in grid]
            first = next((f for f, x in zip(grid, fell, strict=True) if x), None)
            above = [
                f for f, x in zip(grid, fell, strict=True) if first is not None and f > first and not x
            ]
            cells.append(
                {
                    "direction": d,
                    "phase": p,
                    "forces": grid,
                    "fell": fell,
                    "min_fall_force": first,
                    "min_fall_impulse": None if first is None else first * duration,
                    "survived_above": above,
                    "capture_bound": None if bounds is None else bounds.get(d, {}).get(p),
                }
            )
    axes: dict[str, Any] = {}
    for axis in ("x", "y"):
        mine = [c for c in cells if _axis(c["direction"]) == axis]
        if not mine:
            continue
        falls = [c for c in mine if c["min_fall_force"] is not None]
        worst = min(falls, key=lambda c: c["min_fall_force"]) if falls else None
        target = targets.get(axis)
        top = grid[-1] * duration
        if worst is not None:
            impulse = worst["min_fall_force"] * duration
            met = None if target is None else impulse > target
        else:
            impulse = None
            met = None if target is None else top >= target
        bounded = [c for c in mine if c["capture_bound"] is not None]
        low = min(bounded, key=lambda c: c["capture_bound"]) if bounded else None
        axes[axis] = {
            "bound_min": None if low is None else low["capture_bound"],
            "bound_cell": None if low is None else f"{_signed(low['direction'])} {low['phase']}",
            "min_fall_impulse": impulse,
            "cell": None if worst is None else f"{_signed(worst['direction'])} {worst['phase']}",
            "cell_bound": None if worst is None else worst["capture_bound"],
            "max_impulse": top,
            "target": target,
            "met": met,
            "directions": sorted({c["direction"] for c in mine}),
        }
    causes: dict[str, int] = {}
    for w in by.values():
        if w["fell"]:
            cause = _cause(w)
            causes[cause] = causes.get(cause, 0) + 1
    return {
        "walks": len(by),
        "fell": sum(bool(w["fell"]) for w in by.values()),
        "fall_causes": dict(sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))),
        "not_applied": sum(not w["applied"] for w in by.values()),
        "non_monotone_cells": sum(bool(c["survived_above"]) for c in cells),
        "duration": duration,
        "cells": cells,
        "axes": axes,
    }


def gait_grid_summary(walks: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Cells of a gait grid that walked all their steps, and the failing ones.

    ``walks`` are outcome records with ``period`` [s], ``double_support_ratio``,
    ``single_support_length`` [m], ``survived`` (no fall, every step and the stop), ``fell``,
    ``fall_time`` [s], ``fall_cause``, ``steps_completed`` and ``steps_requested``, optionally
    ``effort_saturation_joint`` / ``effort_saturation_max`` (the drive most often at its effort
    limit and its fraction of the control ticks). A failing cell's ``fall_step`` is the step it
    fell in (``steps_completed + 1``; ``steps + 1``: in the final stop), None when it did not
    fall (then its cause is ``"incomplete"``); its ``effort_joint`` / ``effort_fraction`` are
    those of the walk. ``walked_landing_error`` is the walked cell with the largest
    ``landing_error_max`` [m] (the touchdown placement's distance from the swing's target), None
    without one.
    """
    failing = []
    for w in walks:
        if w["survived"]:
            continue
        failing.append(
            {
                "period": w["period"],
                "double_support_ratio": w["double_support_ratio"],
                "single_support_length": w["single_support_length"],
                "fall_step": w["steps_completed"] + 1 if w["fell"] else None,
                "fall_time": w["fall_time"],
                "cause": _cause(w) if w["fell"] else "incomplete",
                "steps_completed": w["steps_completed"],
                "steps_requested": w["steps_requested"],
                "effort_joint": w.get("effort_saturation_joint"),
                "effort_fraction": w.get("effort_saturation_max") or 0.0,
            }
        )
    # the walked cell whose swings landed farthest from their targets (a swing that overshoots
    # and the step after it made up for it: a walk that completes, but limps)
    landed = [w for w in walks if w["survived"] and w.get("landing_error_max") is not None]
    worst = max(landed, key=lambda w: w["landing_error_max"], default=None)
    return {
        "cells": len(walks),
        "walked": len(walks) - len(failing),
        "steps": sorted({w["steps_requested"] for w in walks}),
        "failing": failing,
        "walked_landing_error": None
        if worst is None
        else {
            "period": worst["period"],
            "double_support_ratio": worst["double_support_ratio"],
            "single_support_length": worst["single_support_length"],
            "landing_error_max": worst["landing_error_max"],
        },
    }


# ---------------------------------------------------------------------------- the studies
def _push_record(run: Run, row: dict[str, Any]) -> dict[str, Any]:
    o, push = row["outcome"], row["push"]
    return {
        "direction": run.labels["direction"],
        "phase": run.labels["phase"],
        "support": push["support"],
        "phase_fraction": push["phase"],
        "force": float(push["force"]),
        "impulse": o["impulse"],
        "applied": bool(o["push_applied"]),
        "survived": bool(o["survived"]),
        "fell": bool(o["fell"]),
        "fall_time": o["fall_time"],
        "fall_cause": o["fall_cause"],
        "steps_completed": o["steps_completed"],
    }


def _gait_record(row: dict[str, Any]) -> dict[str, Any]:
    o, p = row["outcome"], row["parameters"]
    return {
        "period": p["period"],
        "double_support_ratio": p["double_support_ratio"],
        "single_support_length": p["single_support_length"],
        "survived": bool(o["survived"]),
        "fell": bool(o["fell"]),
        "fall_time": o["fall_time"],
        "fall_cause": o["fall_cause"],
        "steps_completed": o["steps_completed"],
        "steps_requested": o["steps_requested"],
        "steady_speed": o.get("steady_speed"),
        "effort_saturation_joint": o.get("effort_saturation_joint"),
        "effort_saturation_max": o.get("effort_saturation_max"),
        "landing_error_max": o.get("landing_error_max"),
    }


def controller_label(p: dict[str, Any]) -> str:
    """The controller label of the bench tables (``qp/osqp+fb``) from a walk's parameters as a
    dict (:meth:`WalkParameters.to_dict`, a result's ``parameters``): the controller, its QP
    solver, ``+zmp`` with the ZMP constraint, ``+fb`` with feedback stepping, ``+ft`` with
    its step time free and ``+fti`` with it free only when the fixed-time plan is infeasible."""
    ctrl = p["controller"] + (f"/{p['qp_solver']}" if p["controller"] == "qp" else "")
    ctrl += "+zmp" if p.get("zmp_constraint") else ""
    if p.get("feedback_rate"):
        free = p.get("feedback_free_time")
        ctrl += "+fb+fti" if free == "infeasible" else "+fb+ft" if free else "+fb"
    return ctrl


def _variant(params: WalkParameters) -> str:
    """The controller label of a study's walks (:func:`controller_label`)."""
    return controller_label(params.to_dict())


@dataclass(frozen=True)
class PushMapStudy:
    """The push map of one controller variant: every (direction, phase, force) of the grid.

    ``params`` is the walk (its ``steps`` at least ``step``); each walk gets a
    :class:`sim.push.Push` of ``force`` [N] in ``direction`` (a :data:`sim.push.DIRECTIONS`
    name) for ``duration`` [s] in step ``step`` (1-based), starting at the :data:`PHASES`
    entry ``phase``; ``forces`` [N] is the scanned grid (no bisection).
    """

    params: WalkParameters
    directions: tuple[str, ...]
    phases: tuple[str, ...]
    forces: tuple[float, ...]
    step: int = 2
    duration: float = 0.1
    name: str = "push_map"

    def __post_init__(self) -> None:
        for what, values, known in (
            ("directions", self.directions, tuple(DIRECTIONS)),
            ("phases", self.phases, tuple(PHASES)),
        ):
            bad = [v for v in values if v not in known]
            if not values or bad or len(set(values)) != len(values):
                raise StudyError(
                    f"{what} must be distinct names of {known}, at least one, got {values!r}"
                )
        if not self.forces or len(set(self.forces)) != len(self.forces):
            raise StudyError(f"forces must be distinct numbers [N], at least one, got {self.forces!r}")
        if not isinstance(self.step, int) or not 1 <= self.step <= self.params.steps:
            raise StudyError(
                f"step must be an integer in [1, {self.params.steps}] (the walk's steps), "
                f"got {self.step!r}"
            )
        self.runs()  # every push valid (PushError names the field and its range)

    @property
    def variant(self) -> str:
        return _variant(self.params)

    @property
    def description(self) -> str:
        rate = self.params.feedback_rate
        fb = f"feedback stepping {rate:g} Hz" if rate else "feedback stepping off"
        if rate and self.params.feedback_free_time:
            fb += f", {self.params.feedback_timing()}"
        return f"push map: {self.duration:g} s pushes in step {self.step} of {self.params.steps}, {fb}"

    def runs(self) -> list[Run]:
        """The walks, direction-major, then phase, then force."""
        out = []
        for d in self.directions:
            for ph in self.phases:
                support, fraction = PHASES[ph]
                for f in self.forces:
                    push = Push(float(f), d, self.duration, self.step, fraction, support)
                    labels = {"study": self.name, "direction": d, "phase": ph}
                    out.append(Run(self.params, push, labels=labels, index=len(out)))
        return out

    def summarize(self, rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
        """The study's result from its walks' sweep rows (in :meth:`runs` order)."""
        from sim.capture import CaptureError, push_capture_bounds

        walks = [_push_record(run, row) for run, row in zip(self.runs(), rows, strict=True)]
        bounds, why = None, None
        try:
            bounds = push_capture_bounds(
                self.params, self.directions, self.phases, self.step, self.duration
            )
        except CaptureError as exc:  # reported on the row, not hidden
            why = str(exc)
        summary = push_map_summary(
            walks, self.directions, self.phases, self.forces, self.duration, bounds=bounds
        )
        summary["capture_bound_error"] = why
        return self._result(summary, walks)

    def _result(self, summary: dict[str, Any], walks: list[dict[str, Any]]) -> dict[str, Any]:
        return {
            "study": self.name,
            "description": self.description,
            "controller": self.variant,
            "config": {
                "directions": list(self.directions),
                "phases": {p: list(PHASES[p]) for p in self.phases},
                "forces": sorted(float(f) for f in self.forces),
                "step": self.step,
                "duration": self.duration,
                "targets": dict(PUSH_TARGETS),
            },
            "parameters": self.params.to_dict(),
            "summary": summary,
            "line": push_map_line(summary, self.phases),
            "walks": walks,
        }


@dataclass(frozen=True)
class GaitGridStudy:
    """A gait grid: one walk of ``params`` per (period [s], double-support ratio, single-support
    length [m]) cell of ``cells``."""

    params: WalkParameters
    cells: tuple[tuple[float, float, float], ...]
    name: str = "gait_grid"

    def __post_init__(self) -> None:
        if not self.cells or len(set(self.cells)) != len(self.cells):
            raise StudyError(
                f"cells must be distinct (T [s], r, d_ss [m]) triples, at least one, got {self.cells!r}"
            )
        self.runs()  # every cell a valid walk (WalkParameterError names the field)

    @property
    def variant(self) -> str:
        return _variant(self.params)

    @property
    def description(self) -> str:
        p = self.params
        fb = f", feedback stepping {p.feedback_rate:g} Hz" if p.feedback_rate else ""
        return f"gait grid: {p.velocity_policy} velocity policy{fb}, {p.steps} steps per cell"

    def runs(self) -> list[Run]:
        out = []
        for T, r, d in self.cells:
            params = replace(self.params, period=T, double_support_ratio=r, single_support_length=d)
            out.append(Run(params, labels={"study": self.name}, index=len(out)))
        return out

    def summarize(self, rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
        walks = [_gait_record(r) for r in rows]
        summary = gait_grid_summary(walks)
        axes = {
            name: sorted({c[i] for c in self.cells})
            for i, name in enumerate(("period", "double_support_ratio", "single_support_length"))
        }
        return {
            "study": self.name,
            "description": self.description,
            "controller": self.variant,
            "config": {"cells": [list(c) for c in self.cells], **axes, "steps": self.params.steps},
            "parameters": self.params.to_dict(),
            "summary": summary,
            "line": gait_grid_line(summary),
            "walks": walks,
        }


Study = PushMapStudy | GaitGridStudy


# ---------------------------------------------------------------------------------- lines
def _impulse(x: float | None, top: float) -> str:
    return f"> {top:.1f}" if x is None else f"{x:.1f}"


def push_map_line(summary: dict[str, Any], phases: Sequence[str]) -> dict[str, str]:
    """The table cells of a push map: ``figure`` (per axis the smallest fall [N s] and its
    cell), ``target`` (met or not), ``detail`` (per direction the smallest fall [N] at each
    phase, ``>max`` when none fell; the falls by cause)."""
    fig, tgt = [], []
    for axis, a in summary["axes"].items():
        where = f" ({a['cell']})" if a["cell"] else ""
        if a["cell"] and a.get("cell_bound") is not None:
            where = f" ({a['cell']}, LIPM bound {a['cell_bound']:.1f})"
        fig.append(f"{axis}: {_impulse(a['min_fall_impulse'], a['max_impulse'])} N s{where}")
        if a["target"] is not None:
            ok = {True: "met", False: "not met", None: "-"}[a["met"]]
            low = ""
            if a.get("bound_min") is not None:
                low = f" (LIPM bound {a['bound_min']:.1f} at {a['bound_cell']})"
            tgt.append(f"{axis} > {a['target']:g} N s: {ok}{low}")
    top = max(summary["cells"][0]["forces"]) if summary["cells"] else 0.0
    parts, bounds = [], []
    for d in dict.fromkeys(c["direction"] for c in summary["cells"]):
        mine = {c["phase"]: c for c in summary["cells"] if c["direction"] == d}
        vals = [
            f">{top:.0f}" if mine[p]["min_fall_force"] is None else f"{mine[p]['min_fall_force']:.0f}"
            for p in phases
        ]
        parts.append(f"{_signed(d)} {'/'.join(vals)}")
        caps = [mine[p]["capture_bound"] for p in phases]
        if all(v is not None for v in caps):
            bounds.append(f"{_signed(d)} {'/'.join(f'{v:.0f}' for v in caps)}")
    detail = f"smallest fall [N] at {'/'.join(phases)}: " + ", ".join(parts)
    if bounds:
        detail += "; LIPM capture bound [N s] (ideal stepping in the robot's limits): " + ", ".join(
            bounds
        )
    if summary.get("capture_bound_error"):
        detail += f"; no LIPM capture bound: {summary['capture_bound_error']}"
    if summary.get("fall_causes"):
        by_cause = ", ".join(f"{k} {v}" for k, v in summary["fall_causes"].items())
        detail += f"; falls by cause: {by_cause}"
    if summary["non_monotone_cells"]:
        detail += f"; {summary['non_monotone_cells']} cell(s) survive a force above their first fall"
    if summary["not_applied"]:
        detail += f"; {summary['not_applied']} push(es) not applied in full (walk ended first)"
    return {"figure": ", ".join(fig), "target": ", ".join(tgt) or "-", "detail": detail}


def gait_grid_line(summary: dict[str, Any]) -> dict[str, str]:
    """The table cells of a gait grid: ``figure`` (cells that walked / cells), ``detail`` (the
    first :data:`FIRST_FAILURES` failing cells: T, r, d_ss, fall step and cause, and the drive
    most often at its effort limit with its fraction of the control ticks)."""
    steps = "/".join(str(s) for s in summary["steps"])
    figure = f"{summary['walked']} / {summary['cells']} cells walked {steps} steps"
    fails = summary["failing"]
    shown = []
    for c in fails[:FIRST_FAILURES]:
        at = f"step {c['fall_step']}, {c['cause']}" if c["fall_step"] is not None else c["cause"]
        if c.get("effort_joint"):
            at += f"; {c['effort_joint']} at its effort limit {100.0 * c['effort_fraction']:.0f} %"
        shown.append(
            f"T {c['period']:g} r {c['double_support_ratio']:g} "
            f"d_ss {c['single_support_length']:g} ({at})"
        )
    more = f" +{len(fails) - FIRST_FAILURES} more" if len(fails) > FIRST_FAILURES else ""
    detail = ("failing: " + "; ".join(shown) + more) if fails else "no failing cell"
    worst = summary.get("walked_landing_error")
    if worst is not None:
        detail += (
            f"; walked cells' largest landing error {1e3 * worst['landing_error_max']:.0f} mm "
            f"(T {worst['period']:g} r {worst['double_support_ratio']:g} "
            f"d_ss {worst['single_support_length']:g})"
        )
    return {"figure": figure, "target": "all cells (issue 11: 60 steps)", "detail": detail}


# ------------------------------------------------------------------------------- the table
def studies(quick: bool = False, base: WalkParameters | None = None) -> list[Study]:
    """The bench's study rows, in table order (see the module docstring); ``base`` supplies
    every parameter a study does not set (default :class:`sim.walk.WalkParameters`)."""
    base = base or WalkParameters()
    push_base = replace(base, steps=4, controller="qp")
    if quick:
        dirs, phases, forces = ("x", "y"), ("mid",), PUSH_FORCES_QUICK
    else:
        dirs, phases, forces = ("x", "-x", "y", "-y"), tuple(PHASES), PUSH_FORCES
    rows: list[Study] = [
        PushMapStudy(replace(push_base, feedback_rate=rate, feedback_free_time=free), dirs, phases,
                     forces, step=2)
        for rate, free in ((0.0, False), (50.0, False), (50.0, True), (50.0, "infeasible"))
    ]  # fmt: skip
    gait = replace(
        base,
        steps=GAIT_STEPS_QUICK if quick else GAIT_STEPS,
        controller="qp",
        velocity_policy="measured",
        feedback_rate=50.0,
    )
    cells = (
        GAIT_CELLS_QUICK
        if quick
        else tuple((T, r, d) for T in GAIT_PERIODS for r in GAIT_RATIOS for d in GAIT_SS_LENGTHS)
    )
    rows.append(GaitGridStudy(gait, cells))
    return rows


def format_studies(results: Sequence[dict[str, Any]]) -> str:
    """Markdown table of study results: one line per study and controller variant."""
    head = "| study | controller | walks | fell | figure | target | detail |"
    lines = [head, "|" + "---|" * 7]
    for r in results:
        s, line = r["summary"], r["line"]
        n = s["walks"] if "walks" in s else s["cells"]
        fell = sum(bool(w["fell"]) for w in r["walks"])
        lines.append(
            f"| {r['description']} | {r['controller']} | {n} | {fell} | {line['figure']} "
            f"| {line['target']} | {line['detail']} |"
        )
    return "\n".join(lines)
