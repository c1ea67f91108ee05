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

The thesis rows run the thesis' controller (:data:`THESIS`). The other rows run this project's
defaults (:class:`sim.walk.WalkParameters`: stabilizer with CoM velocity damping, LIPM load
feed-forward, constant z_c,ref), with both controllers: ``thesis_rate`` at 150 Hz;
``measured_policy`` with the measured initial velocity (its step length has a gain of about 55 on
the measured x_u, so it needs, and mostly rides, reach bounds); ``sensor_noise`` with seeded
Gaussian force-torque noise; ``long_walk`` 200 steps at the thesis gait; ``fast_walk`` 200 steps
at T = 0.7 s; ``top_speed`` 60 steps at T = 0.7 s with a 0.43 m foot advance (a steady 0.62 m/s
for the QP; the swings cruise, :func:`lipm_opt.swing.cruise_for_speed`); ``tall_walk`` with the
CoM 8 cm higher, knees near straight, where the
pseudo-inverse meets the singularity and the damped, joint-limited QP does not; ``turning`` at
10°/step (beyond the thesis, its future work), 36 steps: a full circle (quick: 9 steps, 90°);
``unknown_ground`` over a 2 cm plate the planner does not know, with ground adaptation (landed
feet keep their measured pose, the CoM height follows the support), the QP also with feedback
stepping at 50 Hz (on Talos a footprint lands across the plate's far edge);
``zmp_push``: the QP with and without the soft LIPM-ZMP support constraint (thesis 6.2,
``zmp_constraint``) under one 200 N push toward -y (0.1 s, mid single support of step 3, on the
right foot): without it the measured ZMP leaves the support and the walk falls in step 3, with it
the walk finishes. (Issue 10's search, 6-step walks, pushes at step 3 mid single support: of 12
pushes of 100-300 N along ±x, ±y this is the one whose outcome the constraint changes; up to
150 N both stand, at 300 N both fall.) ``feedback_push``: both controllers with and without
feedback stepping (50 Hz, ``feedback_rate``) under a 225 N push toward +x in step 3 (the QP,
with its drive-speed limits, walks either way; the pseudo-inverse falls either way since the
dead zone scales with the ankle's reach, it walked with feedback before; the ``push_map`` study
row of :mod:`sim.studies` is the full picture); ``speed_profile``: a commanded speed
0 -> 0.5 -> 0.1 -> 0 m/s, each step's period chosen by case I for it.

``--quick`` shortens every scenario (see :func:`scenarios`) so that the table runs in minutes.

``python -m sim bench`` also runs the study rows of :mod:`sim.studies` (many walks per row, one
summary line each): ``push_map`` (the QP's smallest falling 0.1 s push per direction x phase,
feedback stepping off / 50 Hz) and ``gait_grid`` (the measured policy with 50 Hz replanning over
T x r x d_ss).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

from sim.push import Push
from sim.walk import WalkParameters

__all__ = ["Scenario", "scenarios"]


class Scenario(NamedTuple):
    """One benchmark row: a name, a one-line description, the thesis' outcome, the parameters
    and an optional push on the base."""

    name: str
    description: str
    thesis: str
    params: WalkParameters
    push: Push | None = None


#: The thesis' own controller on this model: the corrected stabilizer (4.10) without this
#: project's CoM velocity damping, and plain ``q + δq`` servo references (no load feed-forward:
#: table A.1's I gain of 1 is negligible next to P = 3000, so the thesis' servos were P(D) too),
#: the quintic swing of table 4.3 (``swing_cruise`` 0), the stop step at the walk's period
#: (``stop_min_period`` 0) and the torso orientation gain K_0,or of table A.1 (55 1/s on every
#: axis, whatever a robot's description sets: with Talos' roll gain lowered to 10 1/s the
#: thesis' controller, without the CoM velocity damping, fell in its constant-z_ref row, 10 quick
#: steps, after 3; 10 / 10 with 55).
THESIS = {
    "com_damping": 0.0,
    "load_feedforward": "none",
    "swing_cruise": 0.0,
    "stop_min_period": 0.0,
    "torso_orientation_gain": (55.0, 55.0, 55.0),
}

#: (name, description, thesis outcome, steps, quick steps, parameter overrides, controllers);
#: a controller "qp+zmp" is the QP with the soft ZMP support constraint (``zmp_constraint``).
_TABLE: tuple[tuple[str, str, str, int, int, dict[str, object], tuple[str, ...]], ...] = (
    (
        "no_stabilizer",
        "thesis: no stabilizer (4.8), z_ref reset per step",
        "fell after 6 steps",
        30,
        10,
        {**THESIS, "stabilizer": False, "constant_height": False},
        ("pinv", "qp"),
    ),
    (
        "stabilizer",
        "thesis: stabilizer (4.10), z_ref reset per step",
        "30 steps, no fall",
        30,
        10,
        {**THESIS, "constant_height": False},
        ("pinv", "qp"),
    ),
    (
        "constant_height",
        "thesis: stabilizer, constant z_ref",
        "fell after 16 steps",
        30,
        10,
        {**THESIS, "constant_height": True},
        ("pinv", "qp"),
    ),
    (
        "no_replan",
        "thesis: stabilizer, planned once (5.1)",
        "fell during step 2",
        10,
        6,
        {**THESIS, "replan": False},
        ("pinv", "qp"),
    ),
    (
        "thesis_rate",
        "defaults at the thesis' 150 Hz control rate",
        "its 30 steps ran at 150 Hz",
        30,
        6,
        {"control_rate": 150.0},
        ("pinv", "qp"),
    ),
    (
        "measured_policy",
        "defaults, measured velocity policy, Δx in [0.15, 0.25] m",
        "-",
        30,
        6,
        {
            "velocity_policy": "measured",
            "step_length_bounds": (0.15, 0.25),
            "step_width_bounds": (0.12, 0.18),
        },
        ("pinv", "qp"),
    ),
    (
        "sensor_noise",
        "defaults, F/T noise 10 N / 1 N m (seeded)",
        "-",
        30,
        6,
        {"ft_force_noise": 10.0, "ft_torque_noise": 1.0, "seed": 1},
        ("pinv", "qp"),
    ),
    ("long_walk", "defaults, thesis gait", "-", 200, 20, {}, ("pinv", "qp")),
    (
        "fast_walk",
        "defaults, T = 0.7 s, r = 0.15",
        "-",
        200,
        20,
        {"period": 0.7, "double_support_ratio": 0.15},
        ("pinv", "qp"),
    ),
    (
        "top_speed",
        "defaults, T = 0.7 s, Δx = 0.38 m (foot advance 0.43 m), swing cruise auto",
        "-",
        60,
        20,
        {"period": 0.7, "step_length": 0.38},
        ("pinv", "qp"),
    ),
    (
        "tall_walk",
        "defaults, CoM 8 cm higher (knees near straight)",
        "-",
        20,
        8,
        {"com_height_offset": 0.08},
        ("pinv", "qp"),
    ),
    (
        "turning",
        "defaults, turning 10°/step",  # the step count and the total turn are appended
        "- (future work)",
        36,
        9,
        {"turn_per_step": math.radians(10.0)},
        ("pinv", "qp"),
    ),
    (
        "unknown_ground",
        "defaults + ground adaptation, an unknown 2 cm plate over x in [1.15, 2.15] m",
        "- (future work)",
        20,
        10,
        {"terrain": "plate:0.02@1.15+1.0", "ground_adaptation": True},
        ("pinv", "qp", "qp+fb"),
    ),
    (
        "zmp_push",
        "defaults, 200 N push toward -y for 0.1 s in step 3",
        "-",
        6,
        6,
        {},
        ("qp", "qp+zmp"),
    ),
    (
        "feedback_push",
        "defaults, 225 N push toward +x for 0.1 s in step 3, feedback stepping off / 50 Hz",
        "-",
        6,
        6,
        {},
        ("pinv", "pinv+fb", "qp", "qp+fb"),
    ),
    (
        "speed_profile",
        "defaults, speed 0 -> 0.5 -> 0.1 -> 0 m/s (0, 2, 8, 12 s), periods by case I",
        "- (4.3.1.1 case I)",
        18,
        18,
        {"speed_profile": ((0.0, 0.0), (2.0, 0.5), (8.0, 0.1), (12.0, 0.0))},
        ("pinv", "qp"),
    ),
)

#: The push of a scenario (by name), 1-based step, at a fraction of its single support.
_PUSHES: dict[str, Push] = {
    "zmp_push": Push(200.0, "-y", 0.1, 3, 0.5),
    "feedback_push": Push(225.0, "x", 0.1, 3, 0.5),
}
#: Controller variants of a row: ``"qp+zmp"`` the QP with the soft ZMP constraint, ``"+fb"``
#: with feedback stepping at 50 Hz.
_VARIANTS: dict[str, dict[str, object]] = {
    "zmp": {"zmp_constraint": True},
    "fb": {"feedback_rate": 50.0},
}


def _turn_text(turn: float, steps: int) -> str:
    """``"(36 steps: a full circle)"``, ``"(9 steps: 90°)"`` for a turn [rad] per step."""
    total = round(math.degrees(turn) * steps, 6)
    what = "a full circle" if abs(total) == 360.0 else f"{total:g}°"
    return f"({steps} steps: {what})"


def scenarios(quick: bool = False, base: WalkParameters | None = None) -> list[Scenario]:
    """The benchmark rows, in table order; ``quick`` uses the short step counts.

    ``base`` supplies every parameter a scenario does not set (default :class:`WalkParameters`;
    another robot's defaults: ``base=sim.walk.walk_parameters("talos")``). The scenarios' own
    settings (gains, rates, reach bounds, the CoM height offset) are those of the thesis' and
    this project's table, tuned on the bundled legs.
    """
    base = base or WalkParameters()
    rows = []
    for name, desc, thesis, steps, quick_steps, overrides, controllers in _TABLE:
        n = quick_steps if quick else steps
        turn = overrides.get("turn_per_step")
        text = f"{desc} {_turn_text(float(turn), n)}" if isinstance(turn, float) else desc
        for ctrl in controllers:
            name_ctrl, *variants = ctrl.split("+")
            extra = {k: v for var in variants for k, v in _VARIANTS[var].items()}
            params = replace(base, steps=n, controller=name_ctrl, **overrides, **extra)
            rows.append(Scenario(name, text, thesis, params, _PUSHES.get(name)))
    return rows
