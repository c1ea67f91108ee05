"""The LIPM capture bound of the push map's pushes, for the walk's robot (beyond the thesis).

:func:`lipm_opt.capture.push_capture_bound` gives the largest push a LIPM stepping within given
limits could capture. Here it is evaluated at each push of the push map: on the reference of the
same walk without a push, at the instant the push would start (found by :mod:`sim.push`'s own
window, with a zero force), with the robot description's numbers (its contact rectangles, its
:func:`wbc_qp.walking.stepping.stepping_limits`, the gait's foot advance and step width, the
walk's LIPM frequency ω and the model's mass). The push map's figure (the smallest push that
fell) reads against it: what the controller leaves of what the robot's model allows.

In a double support the next step's stance is the foot that has just landed, and its swing the
other one (the gait's order).

Public API::

    from sim.capture import push_capture_bounds
    bounds = push_capture_bounds(WalkParameters(steps=4), ("x", "y"), ("early", "double"))
    bounds["x"]["early"]   # N s, None for a diagonal direction
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin

from lipm_opt.capture import CaptureAxis, push_capture_bound
from lipm_opt.feedback import SteppingLimits
from sim.push import DIRECTIONS, Push, _PushHook
from sim.walk import WalkParameters, WalkSimulation
from wbc_qp.robot import SIDES
from wbc_qp.walking import Phase

__all__ = ["CaptureError", "axis_models", "push_capture_bounds", "push_states"]


class CaptureError(RuntimeError):
    """No capture bound for this walk (a turning or speed-profile walk, whose steps are not the
    straight gait the axis models assume, or a walk that ended before the push's instant)."""


#: The other side of each side.
_OTHER = dict(zip(SIDES, SIDES[::-1], strict=True))


def axis_models(controller: Any, limits: SteppingLimits) -> tuple[CaptureAxis, CaptureAxis]:
    """The x and y :class:`~lipm_opt.capture.CaptureAxis` of a straight walk of ``controller``
    (a :class:`wbc_qp.walking.WalkingController`): its robot's contact rectangles, ``limits``
    (reach and cross-over) and its gait (foot advance d_ss + Δx, step width)."""
    feet = controller.robot.feet
    p = controller.params
    advance = p.single_support_length + p.step_length
    width = controller.step_width
    x = CaptureAxis(
        support={s: (feet[s].x_min, feet[s].x_max) for s in SIDES},
        reach={s: (-limits.step_backward, limits.step_forward) for s in SIDES},
        trailing={s: -advance for s in SIDES},
    )
    y = CaptureAxis(
        support={s: (feet[s].y_min, feet[s].y_max) for s in SIDES},
        # the other foot of a right stance lies on +y, of a left stance on -y (no cross-over)
        reach={
            "right": (limits.min_width, limits.max_width),
            "left": (-limits.max_width, -limits.min_width),
        },
        trailing={"right": width, "left": -width},
    )
    return x, y


def _axis_sign(direction: str) -> tuple[int, int] | None:
    """(axis index, sign) of a :data:`sim.push.DIRECTIONS` push along an axis; None for a
    diagonal."""
    vx, vy, _ = DIRECTIONS[direction]
    if vx != 0.0 and vy != 0.0:
        return None
    return (0, int(math.copysign(1, vx))) if vx != 0.0 else (1, int(math.copysign(1, vy)))


Phases = Sequence[str] | Mapping[str, tuple[str, float]]


def push_states(
    params: WalkParameters, phases: Phases, step: int = 2, duration: float = 0.1
) -> tuple[dict[str, dict[str, Any]], Any]:
    """The walk's state at the start of each push of ``phases`` (:data:`sim.studies.PHASES`
    names, or a mapping of labels to (support, fraction) as :class:`sim.push.Push` takes them)
    in step ``step`` (1-based), from one walk of ``params`` without a push, and its
    controller. Each state: ``t`` [s], ``stance`` (the foot that stays), ``com`` and
    ``com_vel`` the reference CoM (x, y) relative to the stance sole [m], [m/s], ``swing``
    (x, y) of the foot that swings relative to it [m], and ``measured_com`` (x, y) the plant's
    CoM [m] (world). Raises :class:`sim.push.PushError` for a push outside the walk."""
    from sim.studies import PHASES

    if params.turn_per_step != 0.0 or params.speed_profile is not None:
        raise CaptureError(
            "the capture bound needs a straight walk of constant gait (turn_per_step 0, no "
            f"speed_profile), got turn_per_step {params.turn_per_step!r} and speed_profile "
            f"{params.speed_profile!r}"
        )
    sim = WalkSimulation(replace(params, stop=True))
    c = sim.controller
    windows = dict(phases) if isinstance(phases, Mapping) else {ph: PHASES[ph] for ph in phases}
    hooks = {}
    for ph, (support, fraction) in windows.items():
        hook = _PushHook(Push(0.0, "x", duration, step, fraction, support), sim.plant.base_id, 0)
        hooks[ph] = hook
        sim.episode.hooks.append(hook)
    states: dict[str, dict[str, Any]] = {}
    while len(states) < len(hooks) and sim.step():
        t = float(sim.data.time)
        for ph, hook in hooks.items():
            if ph in states or hook.t_push is None or t < hook.t_push - 1e-9:
                continue
            pos, vel, _ = c.reference.com(t)
            soles = {s: c._sole(i).translation[:2].copy() for i, s in enumerate(SIDES)}
            if c.phase == Phase.DOUBLE:  # the next step: on the landed foot, lifting the other
                stance = _OTHER[c.stance]
                swing_xy = soles[c.stance]
            else:
                stance = c.stance
                swing_xy = c.swing.evaluate(t)[0][0, :2]
            origin = soles[stance]
            states[ph] = {
                "t": t,
                "measured_com": sim.plant.com()[:2].copy(),
                "stance": stance,
                "com": pos[0] - origin,
                "com_vel": vel[0].copy(),
                "swing": np.asarray(swing_xy) - origin,
            }
    if len(states) < len(hooks):
        rep = sim.report()
        why = f"fell at {rep.fall_time:.3f} s ({rep.fall_cause})" if rep.fell else "ended"
        raise CaptureError(
            f"the walk without a push {why} before the pushes of {sorted(set(hooks) - set(states))}"
        )
    return states, c


def push_capture_bounds(
    params: WalkParameters,
    directions: Sequence[str],
    phases: Phases,
    step: int = 2,
    duration: float = 0.1,
    later_steps: int = 3,
) -> dict[str, dict[str, float | None]]:
    """The capture bound [N s] of each (direction, phase) push of the push map (module
    docstring): pushes of ``duration`` [s] in step ``step`` (1-based) of ``params``' walk, at the
    :data:`sim.studies.PHASES` entries ``phases``; None for a diagonal direction. One walk
    without a push (:func:`push_states`). Raises :class:`CaptureError` when the walk has no
    bound."""
    states, c = push_states(params, phases, step, duration)
    limits = c.robot.stepping_limits if c.robot.stepping_limits is not None else SteppingLimits()
    axes = axis_models(c, limits)
    mass = float(pin.computeTotalMass(c.model))
    min_swing = limits.period_bounds[0] * (1.0 - params.double_support_ratio)
    out: dict[str, dict[str, float | None]] = {}
    for d in directions:
        out[d] = {}
        axis_sign = _axis_sign(d)
        for ph in states:
            if axis_sign is None:
                out[d][ph] = None
                continue
            i, sign = axis_sign
            st = states[ph]
            out[d][ph] = push_capture_bound(
                c.omega,
                mass,
                duration,
                axes[i],
                sign,
                st["stance"],
                float(st["com"][i]),
                float(st["com_vel"][i]),
                float(st["swing"][i]),
                swing_speed=limits.max_swing_speed,
                min_swing_time=min_swing,
                min_remaining_time=limits.min_remaining_time,
                steps=later_steps,
            )
    return out
