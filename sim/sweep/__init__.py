"""``sim.sweep``: declarative robustness studies (``python -m sim sweep SPEC.toml``).

A TOML spec (:mod:`sim.sweep.spec`) names the robot, the base walk and axes (grids, lists,
seeded random samples) over walk parameters, pushes and plant perturbations
(:mod:`sim.sweep.perturb`); :func:`run_sweep` runs the walks on a local process pool or on Dask
and appends each row to a JSON Lines file as it arrives (resumable); :mod:`sim.sweep.report`
tabulates and plots a results file.

Public API::

    from sim.sweep import load_spec, run_sweep
    spec = load_spec("sim/sweep/specs/gait_grid.toml")
    outcome = run_sweep(spec.runs(), workers=2, out="gait.jsonl", spec=spec.meta)
    outcome.rows  # one dict per run, in run order
"""

from sim.sweep.errors import PerturbationError, SpecError, SweepError
from sim.sweep.perturb import Perturbation, apply_perturbation
from sim.sweep.report import results_frame
from sim.sweep.runner import (
    ResultsFile,
    SweepOutcome,
    execute,
    run_sweep,
    walk_summary,
    without_timing,
)
from sim.sweep.spec import Run, SweepSpec, load_spec, parse_spec

__all__ = [
    "Perturbation",
    "PerturbationError",
    "ResultsFile",
    "Run",
    "SpecError",
    "SweepError",
    "SweepOutcome",
    "SweepSpec",
    "apply_perturbation",
    "execute",
    "load_spec",
    "parse_spec",
    "results_frame",
    "run_sweep",
    "walk_summary",
    "without_timing",
]
