"""Push recovery: a force on the base during a walk, and ``python -m sim push`` (beyond the thesis).

The thesis' future work asks for disturbances. This module drives a
:class:`sim.walk.WalkSimulation` physics step by physics step through its public API and applies
an external force on the ``base`` body (``data.xfrc_applied[base, :3]``, world frame, N, at the
body's frame origin) for a duration (default 0.1 s, a whole number of physics steps) starting at a
chosen fraction of the single support of a chosen step (default: the middle of the single support
of step 3 of a 6-step walk). The walk keeps running until it ends or falls; the push is survived
when the walk did not fall and completed every step (and its stop step, when it has one).

Three modes:

* one push (:func:`run_push`, ``--force N``);
* a bisection (:func:`search_max_force`, ``--search``) for the largest force the walk survives,
  on multiples of a resolution (default 25 N) in [0, ``max_force``] (default 400 N); it runs 0 N
  and ``max_force`` first, then halves the interval, so at most ``ceil(log2(max/res)) + 2`` walks;
  it assumes survival is monotone in the force and records every walk it ran. It is not always:
  a 25 N scan of pinv / thesis / +x (6 steps, step 3) survived 0-200 N and 300 N, fell at
  225-275 N and 325-400 N, where the bisection (200, 400, 300, 350, 325) reports 300 / 325. The
  result is a bracket (a survived force whose next grid force fell), not a proven threshold;
* the grid (:func:`run_grid`, ``--grid``): the search for {pinv, qp} × {thesis, measured velocity
  policy} × {+x, +y} on the sweep runner (:func:`sim.sweep.runner.run_sweep`: the local pool, or
  Dask with ``--dask``), the cells' bisections advancing together in rounds; ``--out
  RESULTS.jsonl`` keeps every walk and resumes. The honest push map (every force on a grid, no
  bisection) is the sweep spec ``sim/sweep/specs/push_map.toml``.

The measured velocity policy runs with the reach bounds of the ``measured_policy`` scenario of
:mod:`sim.scenarios` (its step length has a large gain on the measured x_u). A prototype with the
pseudo-inverse and the thesis policy survived 150 N and fell at 200 N (0.1 s, mid single support,
WALKING_NOTES).

Public API::

    from sim.push import Push, run_push, search_max_force
    from sim.walk import WalkParameters
    result = run_push(WalkParameters(steps=6, controller="pinv"), Push(force=150.0, direction="y"))
    result.survived, result.fall_cause, result.impulse   # bool, str | None, N s
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from sim.cli import number_arg
from sim.walk import (
    MAX_STEPS,
    WalkParameters,
    WalkReport,
    WalkSimulation,
    add_feedback_arguments,
    check_log,
    feedback_arguments,
    feedback_flags,
    feedback_line,
    write_log,
)
from wbc_qp.walking import Phase

__all__ = [
    "DIRECTIONS",
    "SUPPORTS",
    "Push",
    "PushError",
    "PushResult",
    "PushSimulation",
    "SearchResult",
    "format_table",
    "grid_cells",
    "push_parameters",
    "run_grid",
    "run_push",
    "search_max_force",
]

#: Unit vectors of the push directions (world frame: x forward, y left).
_D = math.sqrt(0.5)
DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "x+y": (_D, _D, 0.0),
    "x-y": (_D, -_D, 0.0),
    "-x+y": (-_D, _D, 0.0),
    "-x-y": (-_D, -_D, 0.0),
}
#: When in the pushed step the push starts: at ``phase`` of its single support, or of the double
#: support that follows its touchdown.
SUPPORTS = ("single", "double")
#: Largest force accepted [N] (about 17 times the bundled robot's weight).
MAX_FORCE = 10000.0
#: Smallest search resolution [N]: a search runs at most ceil(log2(max_force / resolution)) + 2
#: walks, 16 for 1 N over the whole [0, 10000] N (1e-300 N would schedule about 1000).
MIN_RESOLUTION = 1.0


class PushError(ValueError):
    """A push or search parameter is out of its allowed range; the message names it and the range."""


def _number(
    name: str, value: object, low: float, high: float, unit: str, *, open_low: bool = False
) -> float:
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    x = float(value) if ok else math.nan  # type: ignore[arg-type]
    if not (math.isfinite(x) and (x > low if open_low else x >= low) and x <= high):
        lb = "(" if open_low else "["
        raise PushError(
            f"{name} must be a finite number in {lb}{low:g}, {high:g}] {unit}, got {value!r}"
        )
    return x


@dataclass(frozen=True)
class Push:
    """One push on the base body.

    ``force`` magnitude [N] in [0, 10000]; ``direction`` one of :data:`DIRECTIONS` (the axes and
    the four diagonals, unit vectors in the world xy plane); ``duration`` [s] in (0, 1] (rounded
    to whole physics steps, at least one); ``step`` the walking step it falls in, 1-based (step K
    is ``WalkReport.steps[K - 1]``), in [1, steps of the walk]; ``phase`` the fraction, in [0, 1),
    of that step's planned single support (``support = "single"``: from lift-off to the planned
    touchdown) or of its double support (``"double"``: r T from the touchdown on) at which it
    starts.
    """

    force: float
    direction: str = "x"
    duration: float = 0.1
    step: int = 3
    phase: float = 0.5
    support: str = "single"

    def __post_init__(self) -> None:
        _number("force", self.force, 0.0, MAX_FORCE, "N")
        if self.direction not in DIRECTIONS:
            raise PushError(f"direction must be one of {sorted(DIRECTIONS)}, got {self.direction!r}")
        _number("duration", self.duration, 0.0, 1.0, "s", open_low=True)
        if not isinstance(self.step, int | np.integer) or isinstance(self.step, bool) or self.step < 1:
            raise PushError(f"step must be an integer >= 1 (1 = first step), got {self.step!r}")
        x = _number("phase", self.phase, 0.0, 1.0, "(fraction of the single support)")
        if x >= 1.0:
            raise PushError(f"phase must be in [0, 1) (fraction of the single support), got {x!r}")
        if self.support not in SUPPORTS:
            raise PushError(f"support must be one of {SUPPORTS}, got {self.support!r}")

    @property
    def vector(self) -> np.ndarray:
        """The force in the world frame [N], shape (3,)."""
        return float(self.force) * np.asarray(DIRECTIONS[self.direction])


@dataclass
class PushResult:
    """Outcome of a pushed walk: the push as applied and the walk's outcome (SI units)."""

    push: Push
    survived: bool
    applied: bool
    push_start: float | None
    push_end: float | None
    impulse: float
    report: WalkReport

    def summary(self, step_records: bool = False) -> dict[str, Any]:
        """The JSON fields; ``walk`` holds the walk's :meth:`~sim.walk.WalkReport.summary`,
        without its per-step records unless ``step_records`` (a single push keeps them, as
        ``sim walk --json`` does; a search or a grid of many walks does not)."""
        r = self.report
        walk = r.summary()
        if not step_records:
            walk.pop("step_records", None)
        return {
            "force": float(self.push.force),
            "direction": self.push.direction,
            "force_vector": self.push.vector.tolist(),
            "duration": float(self.push.duration),
            "step": int(self.push.step),
            "phase": float(self.push.phase),
            "support": self.push.support,
            "applied": self.applied,
            "push_start": self.push_start,
            "push_end": self.push_end,
            "impulse": self.impulse,
            "survived": self.survived,
            "fell": r.fell,
            "fall_time": r.fall_time,
            "fall_cause": r.fall_cause,
            "steps_completed": r.steps_completed,
            "steps_requested": r.params.steps,
            "controller": r.params.controller,
            "velocity_policy": r.params.velocity_policy,
            "walk": walk,
        }


class _PushHook:
    """Applies the push around the physics steps of its window (a :class:`sim.episode.Hook`).

    The window starts at ``phase`` of the single support of step ``push.step``, as the
    controller's status announces it (its step start and planned touchdown).
    """

    def __init__(self, push: Push, base_id: int, n_push: int) -> None:
        self.push, self.base_id, self.n_push = push, base_id, n_push
        self._force = push.vector
        self.push_start: float | None = None
        self.push_end: float | None = None
        self.t_push: float | None = None
        self.applied = 0
        self._on = False

    def before_physics(self, episode: Any) -> None:
        d = episode.plant.data
        self._on = (
            self.t_push is not None and self.applied < self.n_push and d.time >= self.t_push - 1e-9
        )
        if self._on:
            if self.applied == 0:
                self.push_start = float(d.time)
            d.xfrc_applied[self.base_id, :3] = self._force

    def after_physics(self, episode: Any) -> None:
        d = episode.plant.data
        if self._on:
            d.xfrc_applied[self.base_id, :3] = 0.0
            self.applied += 1
            self.push_end = float(d.time)
        c = episode.controller
        if self.t_push is not None or c.step_index != self.push.step - 1:
            return
        if self.push.support == "single" and c.phase == Phase.SINGLE:
            self.t_push = c.step_t0 + self.push.phase * (c.touchdown_time - c.step_t0)
        elif self.push.support == "double" and c.phase == Phase.DOUBLE:
            # The first physics step after the touchdown: r T of double support from now.
            p = c.params
            self.t_push = float(d.time) + self.push.phase * p.double_support_ratio * p.period


class PushSimulation:
    """A :class:`~sim.walk.WalkSimulation` with one push on its base body (a hook of its episode
    loop that sets ``data.xfrc_applied`` of the base for the physics steps of the push window)."""

    def __init__(self, params: WalkParameters, push: Push, model: mujoco.MjModel | None = None) -> None:
        if push.step > params.steps:
            raise PushError(f"step must be in [1, {params.steps}] (the walk's steps), got {push.step}")
        self.push = push
        self.walk = WalkSimulation(params, model)
        m = self.walk.model
        self.base_id = self.walk.plant.base_id  # the robot's base body
        self.dt = float(m.opt.timestep)
        #: Physics steps the force is applied for (the duration rounded to whole steps).
        self.n_push = round(push.duration / self.dt)
        if self.n_push < 1:
            raise PushError(
                f"duration must be in [{self.dt:g}, 1] s (at least one physics step), "
                f"got {push.duration!r}"
            )
        self.hook = _PushHook(push, self.base_id, self.n_push)
        self.walk.episode.hooks.append(self.hook)

    @property
    def data(self) -> mujoco.MjData:
        return self.walk.data

    @property
    def push_start(self) -> float | None:
        return self.hook.push_start

    @property
    def push_end(self) -> float | None:
        return self.hook.push_end

    @property
    def _applied(self) -> int:
        return self.hook.applied

    def step(self) -> bool:
        """One physics step (with the push when due); False once the walk has ended."""
        return self.walk.step()

    def run(self) -> PushResult:
        """Run the walk to its end (or its fall) and return the outcome."""
        self.walk.episode.run()
        return self.result()

    def result(self) -> PushResult:
        """The outcome so far."""
        r = self.walk.report()
        p = r.params
        survived = (not r.fell) and r.steps_completed == p.steps and (r.stopped or not p.stop)
        return PushResult(
            push=self.push,
            survived=bool(survived and self._applied == self.n_push),
            applied=self._applied == self.n_push,
            push_start=self.push_start,
            push_end=self.push_end,
            impulse=float(self.push.force) * self._applied * self.dt,
            report=r,
        )


def run_push(params: WalkParameters, push: Push) -> PushResult:
    """One pushed walk (see :class:`PushSimulation`)."""
    return PushSimulation(params, push).run()


# ------------------------------------------------------------------------------------- search
@dataclass
class SearchResult:
    """Bisection outcome [N]: ``max_survived`` survived and ``min_fallen`` (one resolution above) fell.

    With a non-monotone outcome a smaller force may fall too: ``trials`` lists every walk run.
    """

    controller: str
    velocity_policy: str
    direction: str
    max_survived: float | None
    min_fallen: float | None
    resolution: float
    max_force: float
    trials: list[dict[str, Any]] = field(default_factory=list)
    wall_time: float = 0.0

    def summary(self) -> dict[str, Any]:
        return asdict(self)


def push_parameters(
    controller: str = "qp", velocity_policy: str = "thesis", steps: int = 6, **overrides: Any
) -> WalkParameters:
    """The walk of the benchmark: defaults, ``steps`` steps; the measured policy with reach bounds.

    ``robot=NAME|FILE`` in ``overrides`` starts from that robot's defaults
    (:func:`sim.walk.walk_parameters`).
    """
    from sim.walk import walk_parameters

    robot = overrides.pop("robot", "legs")
    kw: dict[str, Any] = {"steps": steps, "controller": controller, "velocity_policy": velocity_policy}
    if velocity_policy == "measured":
        from sim.scenarios import scenarios

        ref = next(s.params for s in scenarios() if s.name == "measured_policy")
        kw.update(step_length_bounds=ref.step_length_bounds, step_width_bounds=ref.step_width_bounds)
    kw.update(overrides)
    return walk_parameters(robot, **kw)


def _trial(res: PushResult) -> dict[str, Any]:
    r = res.report
    return {
        "force": float(res.push.force),
        "survived": res.survived,
        "fall_time": r.fall_time,
        "fall_cause": r.fall_cause,
        "steps_completed": r.steps_completed,
        "impulse": res.impulse,
    }


class _Bisection:
    """The search's state: which force to try next and the bracket, fed one outcome at a time.

    Runs 0 N first (the unpushed walk must survive), then ``max_force``, then halves the index
    interval [lo, hi] of the grid of multiples of ``resolution`` (top clipped to ``max_force``).
    """

    def __init__(self, out: SearchResult) -> None:
        self.out = out
        self.n = math.ceil(out.max_force / out.resolution)
        self.lo, self.hi = 0, self.n
        self.mid = 0
        self.stage = "zero"
        self.next_force: float | None = 0.0

    def _force(self, index: int) -> float:
        return min(index * self.out.resolution, self.out.max_force)

    def record(self, trial: dict[str, Any]) -> None:
        """Take the outcome of the walk at :attr:`next_force`; set the next force (None: done)."""
        out = self.out
        out.trials.append(trial)
        ok = bool(trial["survived"])
        if self.stage == "zero":
            if not ok:
                out.min_fallen, self.next_force = 0.0, None
                return
            self.stage, self.next_force = "top", self._force(self.hi)
            return
        if self.stage == "top":
            if ok:
                out.max_survived, self.next_force = float(out.max_force), None
                return
            self.stage = "bisect"
        elif ok:
            self.lo = self.mid
        else:
            self.hi = self.mid
        if self.hi - self.lo > 1:
            self.mid = (self.lo + self.hi) // 2
            self.next_force = self.mid * out.resolution
            return
        out.max_survived = self.lo * out.resolution
        out.min_fallen = self._force(self.hi)
        self.next_force = None


def search_max_force(
    params: WalkParameters,
    push: Push,
    max_force: float = 400.0,
    resolution: float = 25.0,
) -> SearchResult:
    """Largest multiple of ``resolution`` in [0, ``max_force``] [N] the walk survives (bisection).

    ``push`` gives the direction, duration, step and phase (its force is ignored). Runs 0 N (the
    unpushed walk must survive, else ``max_survived`` is None) and ``max_force`` (if survived,
    ``min_fallen`` is None), then bisects until the bracket is one resolution wide.
    """
    _number("max_force", max_force, 0.0, MAX_FORCE, "N", open_low=True)
    _number("resolution", resolution, MIN_RESOLUTION, max_force, "N")
    if push.step > params.steps:
        raise PushError(f"step must be in [1, {params.steps}] (the walk's steps), got {push.step}")
    start = time.perf_counter()
    out = SearchResult(
        params.controller, params.velocity_policy, push.direction, None, None, resolution, max_force
    )
    search = _Bisection(out)
    while search.next_force is not None:
        search.record(_trial(run_push(params, replace(push, force=search.next_force))))
    out.wall_time = time.perf_counter() - start
    return out


# --------------------------------------------------------------------------------------- grid
def grid_cells() -> list[tuple[str, str, str]]:
    """(controller, velocity policy, direction) of the grid, in table order."""
    return [(c, v, d) for c in ("pinv", "qp") for v in ("thesis", "measured") for d in ("x", "y")]


def _row_trial(row: dict[str, Any]) -> dict[str, Any]:
    """A search trial from a sweep runner row; a walk that raised stops the search (an error
    is not a fall)."""
    if row["status"] != "ok":
        raise PushError(f"push grid: the walk at {row['push']['force']:g} N raised: {row['error']}")
    o = row["outcome"]
    return {
        "force": float(row["push"]["force"]),
        "survived": bool(o["survived"]),
        "fall_time": o["fall_time"],
        "fall_cause": o["fall_cause"],
        "steps_completed": o["steps_completed"],
        "impulse": o["impulse"],
    }


def run_grid(
    cfg: dict[str, Any],
    workers: int = 2,
    progress: bool = True,
    cells: list[tuple[str, str, str]] | None = None,
    dask: str | None = None,
    out: str | None = None,
) -> tuple[list[dict[str, Any]], float]:
    """The search of every grid cell on the sweep runner; (results in cell order, wall [s]).

    ``cfg`` holds ``steps``, ``step``, ``phase``, ``duration`` [s], ``max_force``, ``resolution`` [N]
    and optionally ``robot`` (default ``"legs"``) and ``feedback`` (the feedback-stepping
    :class:`~sim.walk.WalkParameters` fields of every walk, default none). The cells'
    bisections advance together in rounds: each round is one :func:`sim.sweep.runner.run_sweep`
    of every open cell's next walk (``workers`` processes of the local pool, or ``dask``), so
    the grid runs the same walks as the serial :func:`search_max_force` of each cell. With
    ``out`` (a ``.jsonl`` results file) every walk is appended as it finishes and a re-run
    skips the walks already there (resume).
    """
    from sim.sweep.runner import run_sweep
    from sim.sweep.spec import Run, run_key

    cells = cells or grid_cells()
    start = time.perf_counter()
    spec = {"name": "push grid", "hash": run_key({"cfg": cfg, "cells": cells})}
    searches: list[tuple[WalkParameters, Push, _Bisection]] = []
    for controller, policy, direction in cells:
        params = push_parameters(
            controller, policy, cfg["steps"], robot=cfg.get("robot", "legs"), **cfg.get("feedback", {})
        )
        push = Push(
            0.0, direction, cfg["duration"], cfg["step"], cfg["phase"], cfg.get("support", "single")
        )
        result = SearchResult(
            controller, policy, direction, None, None, cfg["resolution"], cfg["max_force"]
        )
        searches.append((params, push, _Bisection(result)))
    rounds = 0
    while True:
        open_ = [i for i, (_, _, b) in enumerate(searches) if b.next_force is not None]
        if not open_:
            break
        rounds += 1
        runs = [
            Run(
                searches[i][0],
                replace(searches[i][1], force=searches[i][2].next_force),
                labels={"cell": "/".join(cells[i]), "round": rounds},
                index=i,
            )
            for i in open_
        ]
        if progress:
            print(f"push grid: round {rounds}, {len(runs)} walk(s)", file=sys.stderr)
        outcome = run_sweep(runs, workers, dask, out, progress=progress, spec=spec)
        if outcome.lost:
            raise PushError(f"push grid: walks lost by the engine: {'; '.join(outcome.lost)}")
        for i, row in zip(open_, outcome.rows, strict=True):
            searches[i][2].record(_row_trial(row))
    wall = time.perf_counter() - start
    results = []
    for _, _, b in searches:
        b.out.wall_time = wall
        results.append(b.out.summary())
    return results, wall


# ---------------------------------------------------------------------------------------- CLI
def _outcome(fell: bool, fall_time: float | None, cause: str | None) -> str:
    if not fell:
        return "survived"
    return f"fell at {fall_time:.2f} s ({(cause or '?').split(':')[0]})"


def _signed(direction: str) -> str:
    """A direction with its sign: ``+x``, ``-x``, ``+x-y``."""
    return direction if direction.startswith("-") else "+" + direction


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of single pushes (``PushResult.summary``) or searches (``SearchResult``)."""
    if rows and "max_survived" in rows[0]:
        head = (
            "| controller | velocity policy | direction | survived [N] | fell [N] "
            "| fall at the fallen force | walks |"
        )
        lines = [head, "|" + "---|" * 7]
        for r in rows:
            ms = "-" if r["max_survived"] is None else f"{r['max_survived']:.0f}"
            mf = f"> {r['max_force']:.0f}" if r["min_fallen"] is None else f"{r['min_fallen']:.0f}"
            fall = "-"
            if r["min_fallen"] is not None:
                t = next(t for t in r["trials"] if t["force"] == r["min_fallen"] and not t["survived"])
                fall = _outcome(True, t["fall_time"], t["fall_cause"])
            lines.append(
                f"| {r['controller']} | {r['velocity_policy']} | {_signed(r['direction'])} "
                f"| {ms} | {mf} | {fall} | {len(r['trials'])} |"
            )
        return "\n".join(lines)
    head = (
        "| controller | velocity policy | direction | force [N] | duration [s] | impulse [N s] "
        "| step | outcome | steps |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        lines.append(
            f"| {r['controller']} | {r['velocity_policy']} | {_signed(r['direction'])} "
            f"| {r['force']:.0f} | {r['duration']:g} | {r['impulse']:.2f} "
            f"| {r['step']} ({r['support']} support, {r['phase']:g}) "
            f"| {_outcome(r['fell'], r['fall_time'], r['fall_cause'])} "
            f"| {r['steps_completed']} / {r['steps_requested']} |"
        )
    return "\n".join(lines)


def _write(path: str, payload: dict[str, Any]) -> None:
    from sim.cli import write_json

    write_json(path, payload)
    print(f"json: {path}")


def _command(args: argparse.Namespace) -> str:
    """The command line of ``args`` (options that differ from the defaults)."""
    words = ["python -m sim push"]
    for flag in ("grid", "search", "quick"):
        if getattr(args, flag):
            words.append(f"--{flag}")
    for name in ("robot", "controller", "velocity_policy", "direction", "force", "duration", "step",
                 "phase", "support", "steps", "max_force", "resolution", "workers"):  # fmt: skip
        value = getattr(args, name)
        if value is not None and value != _DEFAULTS.get(name):
            words.append(f"--{name.replace('_', '-')} {value}")
    return " ".join(words + feedback_flags(args))


def main(args: argparse.Namespace) -> int:
    """``python -m sim push``: 0 done (a single push: survived), 1 a single push fell, 2 bad input
    or an unusable ``--json`` path (checked before any walk; one line on stderr)."""
    from lipm_opt.io import OutputPathError, check_output_path
    from sim.cli import CliInputError, check_dask, check_json, fail, resolve_robot
    from sim.walk import flag_message

    quick = args.quick
    steps = args.steps if args.steps is not None else (4 if quick else 6)
    step = args.step if args.step is not None else (2 if quick else 3)
    resolution = args.resolution if args.resolution is not None else (50.0 if quick else 25.0)
    cfg = {
        "steps": steps,
        "step": step,
        "phase": args.phase,
        "support": args.support,
        "duration": args.duration,
        "max_force": args.max_force,
        "resolution": resolution,
        "robot": args.robot,
        "feedback": feedback_arguments(args),
    }
    meta = {"command": _command(args), "quick": quick, **cfg}
    meta["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count()}
    try:
        resolve_robot(args.robot)
        check_json(args.json)
        if step > steps:
            raise PushError(f"--step must be in [1, {steps}] (the walk's steps), got {step}")
        if resolution > args.max_force:
            raise PushError(
                f"--resolution must be in [{MIN_RESOLUTION:g}, {args.max_force:g}] N (at most "
                f"--max-force), got {resolution:g}"
            )
        if args.out is not None:
            check_output_path(args.out, "--out", (".jsonl",))
        dask = check_dask(args.dask)
        if not args.grid and (args.out is not None or args.dask is not None):
            raise CliInputError("--out and --dask apply to --grid only")
        if args.log is not None:
            if args.grid or args.search:
                raise CliInputError("--log applies to a single push only (not --search or --grid)")
            check_log(args.log)
        push = Push(args.force, args.direction, args.duration, step, args.phase, args.support)
        params = push_parameters(
            args.controller, args.velocity_policy, steps, robot=args.robot, **cfg["feedback"]
        )
        single = PushSimulation(params, push)  # the push fits the walk (>= one physics step)
    except (CliInputError, OutputPathError) as exc:
        return fail(exc)
    except ValueError as exc:  # PushError, WalkParameterError: API names -> flags
        return fail(_push_flags(flag_message(exc)))
    if args.grid:
        from sim.sweep.errors import SweepError

        try:
            results, wall = run_grid(cfg, args.workers, not args.no_progress, dask=dask, out=args.out)
        except (SweepError, PushError) as exc:  # an unreachable scheduler, a walk that raised
            return fail(exc)
        table = format_table(results)
        print(table)
        print(
            f"\n{len(results)} searches in {wall:.0f} s wall time with {args.workers} worker process(es)"
        )
        _print_feedback(params)
        _write(args.json, {**meta, "mode": "grid", "workers": args.workers, "wall_time": wall,
                           "table": table, "results": results})  # fmt: skip
        return 0
    if args.search:
        res = search_max_force(params, push, args.max_force, resolution).summary()
        table = format_table([res])
        print(table)
        print(f"\n{len(res['trials'])} walks in {res['wall_time']:.0f} s")
        _print_feedback(params)
        _write(args.json, {**meta, "mode": "search", "table": table, "results": [res]})
        return 0
    res = single.run()
    one = res.summary(step_records=True)
    table = format_table([one])
    print(table)
    if params.feedback_rate > 0.0:
        print(f"feedback stepping: {feedback_line(params, one['walk'])}")
    one["capture_bound"], line = _capture_line(params, push)
    print(line)
    _write(args.json, {**meta, "mode": "single", "table": table, "results": [one]})
    if args.log is not None:
        print(f"log: {write_log(args.log, res.report)}")
    return 0 if one["survived"] else 1


def _print_feedback(params: WalkParameters) -> None:
    """The feedback-stepping line of a search or a grid (rate and step timing), if it is on."""
    if params.feedback_rate > 0.0:
        print(f"feedback stepping: {params.feedback_rate:g} Hz, {params.feedback_timing()}")


def _capture_line(params: WalkParameters, push: Push) -> tuple[float | None, str]:
    """The push's LIPM capture bound [N s] (:mod:`sim.capture`; None for a diagonal or a walk
    without one) and its report line."""
    from sim.capture import CaptureError, push_capture_bounds

    try:
        got = push_capture_bounds(
            params, (push.direction,), {"push": (push.support, push.phase)}, push.step, push.duration
        )
    except CaptureError as exc:
        return None, f"LIPM capture bound: none ({exc})"
    bound = got[push.direction]["push"]
    if bound is None:
        return None, "LIPM capture bound: none for a diagonal push (the bound is per axis)"
    impulse = push.force * push.duration
    if bound <= 0.0:
        return bound, "LIPM capture bound of this push: 0 N s (not capturable even without it)"
    return bound, (
        f"LIPM capture bound of this push: {bound:.1f} N s (ideal stepping within the robot's "
        f"stepping limits; this push {impulse:.1f} N s, {100.0 * impulse / bound:.0f} % of it)"
    )


_parse = number_arg


def _push_flags(text: str) -> str:
    """A Push/search error with its field names replaced by the push flags."""
    import re

    for name in ("force", "duration", "step", "phase", "max_force", "resolution", "direction"):
        text = re.sub(rf"^{name}\b", "--" + name.replace("_", "-"), text)
    return text


_DEFAULTS: dict[str, Any] = {
    "robot": "legs", "controller": "qp", "velocity_policy": "thesis", "direction": "x", "force": 150.0,
    "duration": 0.1, "phase": 0.5, "support": "single", "max_force": 400.0, "workers": 2,
}  # fmt: skip


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``push`` subcommand."""
    p = subparsers.add_parser(
        "push",
        help="push the base during a walk: one force, a bisection for the largest survived, or the grid",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    p.add_argument(
        "--robot", default="legs", metavar="NAME|FILE",
        help="robot: a name of 'python -m sim robots' (legs, talos) or a description file (legs)",
    )  # fmt: skip
    p.add_argument(
        "--controller", choices=("qp", "pinv"), default=_DEFAULTS["controller"], help="WBC (default qp)"
    )
    p.add_argument(
        "--velocity-policy", choices=("thesis", "measured"), default=_DEFAULTS["velocity_policy"],
        help="replanning policy (measured: with the reach bounds of the measured_policy scenario)",
    )  # fmt: skip
    p.add_argument(
        "--direction",
        choices=tuple(DIRECTIONS),
        default=_DEFAULTS["direction"],
        help="world-frame direction: an axis or a diagonal (x; write --direction=-x for those "
        "that start with a minus)",
    )
    p.add_argument("--force", type=_parse(float, "--force", 0.0, MAX_FORCE, "N"),
                   default=_DEFAULTS["force"], metavar="N",
                   help=f"push force [N], 0..{MAX_FORCE:g} (150)")  # fmt: skip
    p.add_argument("--duration", type=_parse(float, "--duration", 0.0, 1.0, "s", open_low=True),
                   default=_DEFAULTS["duration"], metavar="S",
                   help="push duration [s], one physics step (0.001) .. 1 (0.1)")  # fmt: skip
    p.add_argument("--step", type=_parse(int, "--step", 1, MAX_STEPS), default=None, metavar="K",
                   help="pushed step, 1-based, at most --steps (3; --quick 2)")  # fmt: skip
    p.add_argument("--phase", type=_parse(float, "--phase", 0.0, 1.0, open_high=True),
                   default=_DEFAULTS["phase"], metavar="F",
                   help="start, fraction of the single support, [0, 1) (0.5)")  # fmt: skip
    p.add_argument("--support", choices=SUPPORTS, default="single",
                   help="--phase is a fraction of the step's single support (single) or of the "
                   "double support after its touchdown (double)")  # fmt: skip
    p.add_argument("--steps", type=_parse(int, "--steps", 1, MAX_STEPS), default=None, metavar="N",
                   help=f"walking steps, 1..{MAX_STEPS} (6; --quick 4)")  # fmt: skip
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--search", action="store_true", help="bisect for the largest survived force")
    mode.add_argument("--grid", action="store_true",
                      help="the search for {pinv, qp} x {thesis, measured} x {+x, +y}")  # fmt: skip
    p.add_argument("--max-force",
                   type=_parse(float, "--max-force", 0.0, MAX_FORCE, "N", open_low=True),
                   default=_DEFAULTS["max_force"], metavar="N",
                   help=f"search range top [N], (0, {MAX_FORCE:g}] (400)")  # fmt: skip
    p.add_argument("--resolution",
                   type=_parse(float, "--resolution", MIN_RESOLUTION, MAX_FORCE, "N"),
                   default=None, metavar="N",
                   help=f"search resolution [N], {MIN_RESOLUTION:g}..--max-force (25; --quick 50); "
                   "a search runs at most ceil(log2(max-force / resolution)) + 2 walks")  # fmt: skip
    p.add_argument(
        "--workers", type=_parse(int, "--workers", 1, 64), default=_DEFAULTS["workers"],
        help="grid worker processes, 1..64 (2)",
    )  # fmt: skip
    p.add_argument("--out", default=None, metavar="RESULTS.jsonl",
                   help="--grid: append every walk to this results file (the sweep runner's); a "
                   "re-run skips the walks already there (resume)")  # fmt: skip
    p.add_argument("--dask", default=None, metavar="local|ADDRESS",
                   help="--grid: run the walks on Dask (local: a LocalCluster of --workers "
                   "processes; tcp://HOST:PORT: a scheduler; default: the local pool)")  # fmt: skip
    add_feedback_arguments(p)  # every walk of the mode
    p.add_argument("--quick", action="store_true", help="4-step walks pushed in step 2, 50 N resolution")
    p.add_argument("--json", default="push.json", metavar="OUT",
                   help="JSON output (push.json), checked before the walks")  # fmt: skip
    p.add_argument("--log", default=None, metavar="OUT.csv",
                   help="a single push: the walk's time series as CSV (sim walk --log)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=main)
