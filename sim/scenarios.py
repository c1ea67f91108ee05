"""The thesis' walking scenarios (4.3.2, 5.1) and this project's targets, as named parameter sets.

Thesis scenarios (gait of table 4.5: T = 1 s, r = 0.1, d_ss = 0.05 m; Δx about 0.2 m), each run
with the pseudo-inverse and with the QP:

============================  ====================================  =========================
name                          setting                               thesis outcome
============================  ====================================  =========================
``no_stabilizer``             (4.8) only, z_c,ref reset per step    fell after 6 steps (4.11)
``stabilizer``                (4.10), z_c,ref reset per step        30 steps, no fall (4.12)
``constant_height``           (4.10), constant z_c,ref              fell after 16 steps (4.13)
``no_replan``                 (4.10), one plan of all steps         fell during step 2 (5.1)
============================  ====================================  =========================

Targets of issue 5 (QP unless noted): ``long_walk`` 200 steps at the thesis gait with this
project's defaults (stabilizer, constant z_c,ref); ``fast_walk`` 200 steps at a faster gait;
``long_steps`` with both controllers: longer steps that bring the swing knee near straight.

``--quick`` shortens every scenario (see :func:`scenarios`) so that the table runs in minutes.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

from sim.walk import WalkParameters

__all__ = ["Scenario", "scenarios"]


class Scenario(NamedTuple):
    """One benchmark row: a name, a one-line description, the thesis' outcome, the parameters."""

    name: str
    description: str
    thesis: str
    params: WalkParameters


#: (name, description, thesis outcome, steps, quick steps, parameter overrides, controllers)
_TABLE: tuple[tuple[str, str, str, int, int, dict[str, object], tuple[str, ...]], ...] = (
    (
        "no_stabilizer",
        "no stabilizer (4.8), z_ref reset per step",
        "fell after 6 steps",
        30,
        10,
        {"stabilizer": False, "constant_height": False},
        ("pinv", "qp"),
    ),
    (
        "stabilizer",
        "stabilizer (4.10), z_ref reset per step",
        "30 steps, no fall",
        30,
        10,
        {"constant_height": False},
        ("pinv", "qp"),
    ),
    (
        "constant_height",
        "stabilizer, constant z_ref",
        "fell after 16 steps",
        30,
        10,
        {"constant_height": True},
        ("pinv", "qp"),
    ),
    (
        "no_replan",
        "stabilizer, planned once (5.1)",
        "fell during step 2",
        10,
        6,
        {"replan": False},
        ("pinv", "qp"),
    ),
    ("long_walk", "thesis gait, 200 steps", "-", 200, 20, {}, ("qp",)),
    (
        "fast_walk",
        "T = 0.8 s, r = 0.15, Δx = 0.2 m, 200 steps",
        "-",
        200,
        20,
        {"period": 0.8, "double_support_ratio": 0.15},
        ("qp",),
    ),
    (
        "long_steps",
        "Δx = 0.35 m (swing knee near straight)",
        "-",
        20,
        8,
        {"step_length": 0.35},
        ("pinv", "qp"),
    ),
)


def scenarios(quick: bool = False, base: WalkParameters | None = None) -> list[Scenario]:
    """The benchmark rows, in table order; ``quick`` uses the short step counts.

    ``base`` supplies every parameter a scenario does not set (default :class:`WalkParameters`).
    """
    base = base or WalkParameters()
    rows = []
    for name, desc, thesis, steps, quick_steps, overrides, controllers in _TABLE:
        for ctrl in controllers:
            params = replace(base, steps=quick_steps if quick else steps, controller=ctrl, **overrides)
            rows.append(Scenario(name, desc, thesis, params))
    return rows
