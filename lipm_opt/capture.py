"""The largest push a LIPM can capture by stepping within given limits (beyond the thesis).

Issue 11 scores push recovery by the smallest 0.1 s push that fells the robot. This module gives
the figure's ideal counterpart: the largest impulse that the LIPM of (2.3), stepping within a
robot's :class:`~lipm_opt.feedback.SteppingLimits`, could capture at all. A controller cannot do
better than it, so it tells a controller's shortfall from a robot's limit.

Model, per horizontal axis (x or y; the axes are independent in the LIPM), in the frame of the
stance foot's sole origin. The capture point ξ = x + ẋ/ω (the unstable component x_u of (2.16))
obeys

    ξ̇ = ω (ξ - p) + f / (M ω)

with p the ZMP and f the horizontal push [N] on the body of mass M [kg]. So a constant push acts
as a ZMP moved by -f / (M ω²). The controller is ideal within the limits:

* the ZMP is anywhere in the support at any instant (the ankle's best case): against a push in
  the direction s = ±1 it sits at the support's edge e on the side of s;
* the swing foot lands at any time τ after the push has ended, anywhere in the reach interval of
  the limits (no cross-over on y) that its mean speed allows: |l - w| <= v_sw τ from where it is
  (w) when the push starts;
* later steps alternate feet, each lasting at least ``min_swing_time``, each swing starting from
  the trailing foot's place of the nominal gait (``trailing``) with the same speed and reach.

A state is 0-step capturable when s ξ <= D_0 = s e of the stance foot (the ZMP at the edge holds
ξ there). With k steps left, a step of duration τ from a stance foot with the ZMP at its edge e
brings ξ to e + (ξ - e) e^{ωτ}, relative to the landing l: so

    D_k(stance) = max over τ of  s e + (D_{k-1}(other) + s l(τ) - s e) e^{-ωτ},

the largest s ξ capturable in k steps (Koolen et al., "Capturability-based analysis and control of
legged locomotion", IJRR 2012, eq. 15, with the swing speed and the reach of the limits added;
with an unlimited swing speed and a fixed step time it is their d_N). The push of force F
during d seconds from a state ξ_0 gives, at the landing τ >= d of the current step,

    ξ(τ) = e + (ξ_0 E_d + (e - s F/(M ω²)) (1 - E_d) - e) e^{ω(τ - d)},   E_d = e^{ωd},

affine in F: the bound is the largest F over τ for which s (ξ(τ) - l(τ)) <= D_N(landed foot),
returned as the impulse F d [N s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidParameterError, check_int, check_range

__all__ = ["CaptureAxis", "capture_margins", "push_capture_bound"]

#: The sides of a biped, and the other one.
_OTHER = {"left": "right", "right": "left"}
#: Time grid step of the searches over a step's duration [s].
TIME_STEP = 1e-3
#: Longest step duration searched [s].
MAX_STEP_TIME = 2.0


def _interval(name: str, value: object) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise InvalidParameterError(name, "a pair (low, high) of finite numbers [m]", value) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise InvalidParameterError(name, "a pair (low, high) of finite numbers, low <= high [m]", value)
    return lo, hi


@dataclass(frozen=True)
class CaptureAxis:
    """One horizontal axis of the capture problem (SI; positions relative to the stance foot's
    sole origin, along the axis).

    Attributes:
        support: per side (``"left"``, ``"right"``), the foot's ZMP interval (low, high) in its
            sole frame [m] (the contact rectangle's extent along the axis).
        reach: per stance side, the interval (low, high) [m] where the other foot may land,
            relative to the stance foot (x: (-step_backward, step_forward); y for a right stance:
            (min_width, max_width), for a left one the mirror: no cross-over).
        trailing: per stance side, where the other foot starts a later step [m], relative to the
            stance foot (x: minus the foot advance of the gait; y: plus or minus the step width).
    """

    support: dict[str, tuple[float, float]]
    reach: dict[str, tuple[float, float]]
    trailing: dict[str, float]

    def __post_init__(self) -> None:
        for field_name in ("support", "reach", "trailing"):
            value = getattr(self, field_name)
            if not isinstance(value, dict) or set(value) != set(_OTHER):
                raise InvalidParameterError(field_name, "a dict with the keys 'left' and 'right'", value)
        object.__setattr__(
            self, "support", {s: _interval(f"support[{s!r}]", v) for s, v in self.support.items()}
        )
        object.__setattr__(
            self, "reach", {s: _interval(f"reach[{s!r}]", v) for s, v in self.reach.items()}
        )
        object.__setattr__(
            self,
            "trailing",
            {
                s: check_range(f"trailing[{s!r}]", v, -10.0, 10.0, unit="m")
                for s, v in self.trailing.items()
            },
        )

    def edge(self, side: str, sign: int) -> float:
        """The support edge of ``side``'s foot on the side of the push (``sign`` ±1) [m]."""
        lo, hi = self.support[side]
        return hi if sign > 0 else lo


def _sign(sign: object) -> int:
    if sign not in (1, -1) or isinstance(sign, bool):
        raise InvalidParameterError("sign", "1 or -1 (the push's direction along the axis)", sign)
    return int(sign)  # type: ignore[call-overload]


def _landing(
    axis: CaptureAxis, stance: str, start: float, sign: int, speed: float, tau: np.ndarray
) -> np.ndarray:
    """The landing furthest along ``sign`` that a swing from ``start`` reaches in ``tau`` [m]."""
    lo, hi = axis.reach[stance]
    return np.clip(start + sign * speed * tau, lo, hi)


def capture_margins(
    omega: float,
    axis: CaptureAxis,
    sign: int,
    swing_speed: float,
    min_swing_time: float,
    steps: int = 3,
) -> list[dict[str, float]]:
    """D_k(side) [m] for k = 0..``steps`` (module docstring): the largest s ξ, relative to a
    stance foot of that side that has just landed, that k more steps can capture.

    ``omega`` ω [1/s]; ``sign`` s = ±1 the push's direction; ``swing_speed`` v_sw [m/s] the mean
    swing speed bound; ``min_swing_time`` [s] the shortest later step.
    """
    w = check_range("omega", omega, 0.0, 100.0, low_open=True, unit="1/s")
    s = _sign(sign)
    v = check_range("swing_speed", swing_speed, 0.0, 100.0, low_open=True, unit="m/s")
    t_min = check_range("min_swing_time", min_swing_time, 0.0, MAX_STEP_TIME, unit="s")
    n = check_int("steps", steps, 0, 20)
    tau = np.arange(max(t_min, TIME_STEP), MAX_STEP_TIME + 1e-12, TIME_STEP)
    decay = np.exp(-w * tau)
    margins = [{side: s * axis.edge(side, s) for side in _OTHER}]
    for _ in range(n):
        prev = margins[-1]
        nxt = {}
        for side, other in _OTHER.items():
            e = s * axis.edge(side, s)
            land = _landing(axis, side, axis.trailing[side], s, v, tau)
            best = float(np.max(e + (prev[other] + s * land - e) * decay))
            nxt[side] = max(best, prev[side])  # a step is never forced
        margins.append(nxt)
    return margins


def push_capture_bound(
    omega: float,
    mass: float,
    duration: float,
    axis: CaptureAxis,
    sign: int,
    stance: str,
    com_pos: float,
    com_vel: float,
    swing_pos: float,
    *,
    swing_speed: float,
    min_swing_time: float,
    min_remaining_time: float = 0.0,
    steps: int = 3,
) -> float:
    """The largest impulse F d [N s] of a push of ``duration`` d [s] along ``sign`` s that the
    LIPM captures (module docstring); 0 when the state is not capturable even without a push.

    Args:
        omega: ω [1/s]; mass: M [kg].
        axis: the axis' supports, reaches and trailing positions.
        stance: the side of the foot that stays on the ground (after a double support: the one
            the next step does not lift).
        com_pos, com_vel: the CoM along the axis when the push starts, relative to the stance
            foot's sole origin [m], [m/s].
        swing_pos: the swing foot along the axis when the push starts, relative to the stance
            foot [m] (in a double support: the foot the next step lifts).
        swing_speed, min_swing_time: as :func:`capture_margins`.
        min_remaining_time: the current step lands at least this long after the push starts,
            besides after its end [s].
        steps: later steps after the current one's landing.

    A push in a double support is taken with the ZMP on the stance foot from the push's start
    (the other foot lifting then): exact for a push toward the stance foot's side, where the
    hull's edge is that foot's, conservative otherwise. The later steps start from the nominal
    trailing positions, not from behind a longer recovery step: optimistic there.
    """
    w = check_range("omega", omega, 0.0, 100.0, low_open=True, unit="1/s")
    m = check_range("mass", mass, 0.0, 1e4, low_open=True, unit="kg")
    d = check_range("duration", duration, 0.0, MAX_STEP_TIME, low_open=True, unit="s")
    s = _sign(sign)
    if stance not in _OTHER:
        raise InvalidParameterError("stance", "'left' or 'right'", stance)
    x = check_range("com_pos", com_pos, -10.0, 10.0, unit="m")
    xd = check_range("com_vel", com_vel, -100.0, 100.0, unit="m/s")
    w0 = check_range("swing_pos", swing_pos, -10.0, 10.0, unit="m")
    t_rem = check_range("min_remaining_time", min_remaining_time, 0.0, MAX_STEP_TIME, unit="s")
    e = axis.edge(stance, s)
    margins = capture_margins(w, axis, s, swing_speed, min_swing_time, steps)
    other = _OTHER[stance]
    tau = np.arange(max(d, t_rem), MAX_STEP_TIME + 1e-12, TIME_STEP)
    land = _landing(axis, stance, w0, s, swing_speed, tau)
    e_d = math.exp(w * d)
    grow = np.exp(w * (tau - d))
    xi0 = x + xd / w
    # ξ(τ) at F = 0 and its slope in F along s (module docstring)
    xi_free = e + (xi0 * e_d + e * (1.0 - e_d) - e) * grow
    slope = (e_d - 1.0) * grow / (m * w * w)
    force = (margins[-1][other] + s * land - s * xi_free) / slope
    best = float(np.max(force))
    return max(best, 0.0) * d
