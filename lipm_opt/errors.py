"""Typed errors of the planner and the input checks that raise them.

Bad input raises :class:`InvalidParameterError` (a ``ValueError``) whose message names the parameter
and its allowed range. A solver that cannot deliver raises a :class:`PlanningError` (a
``RuntimeError``) subclass that carries what was tried.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "ConstrainedSolveError",
    "InvalidParameterError",
    "NoFeasibleRootError",
    "NoRootError",
    "PlanningError",
    "check_finite",
    "check_int",
    "check_range",
    "check_side",
    "check_times",
    "check_vector",
    "scalar_time",
]

# Physical ranges of the inputs (SI). A value outside is a typo or a unit mix-up, not a robot: the
# check raises instead of returning NaN/inf or a plan with footholds kilometres away.
HEIGHT_RANGE = (0.01, 10.0)
"""CoM height h_0 [m]: 1 cm to 10 m."""
GRAVITY_RANGE = (0.1, 100.0)
"""Gravitational acceleration g [m/s²] (the Moon 1.62, Jupiter 24.8)."""
PERIOD_RANGE = (0.05, 10.0)
"""Step period T of case II [s] (and of the constrained solver's period bounds)."""
SEARCH_RANGE = (0.01, 100.0)
"""Case I search range for T [s]: below 10 ms the terms of (2.31) cancel (relative noise of
x_u*(0, T) > 1e-9 m, spurious sign changes near T = 0); above 100 s nobody walks."""
MAX_POSITION = 1000.0
"""|position| [m] of any CoM, ZMP or foot coordinate (world frame)."""
MAX_VELOCITY = 10.0
"""|velocity| [m/s] of the CoM, the walking speed, the ZMP slope."""
MAX_LENGTH = 1.0
"""|length| [m] of a per-step ZMP travel or desired step (d_s, d_ss, Δ, offsets, swing apex)."""
MAX_STEPS = 200
"""Most planned steps n: the symbolic build grows as n² (n = 200: about 2 s and 120 MB for case
II; n = 1000 took 1.6 GB and a minute)."""


def _is_real(value: object) -> bool:
    """True for real numbers (int, float, numpy scalars, 0-d arrays); False for bool and str."""
    if isinstance(value, bool | np.bool_ | str | bytes):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return True


class InvalidParameterError(ValueError):
    """A parameter is outside its allowed range, has the wrong shape, or is NaN / inf."""

    def __init__(self, name: str, allowed: str, value: object) -> None:
        self.name = name
        self.allowed = allowed
        self.value = value
        super().__init__(f"{name} must be {allowed}, got {value!r}")


class PlanningError(RuntimeError):
    """Base class of the solver failures (the input was valid, the problem has no solution)."""


class NoRootError(PlanningError):
    """Case I (2.31) has no root T in the search range: the target x_u*(0) is not reachable.

    Attributes hold the reachable range of x_u*(0, T) over the scanned periods.
    """

    def __init__(
        self,
        target: float,
        search_range: tuple[float, float],
        max_value: float,
        period_at_max: float,
        min_value: float,
        period_at_min: float,
    ) -> None:
        self.target = target
        self.search_range = search_range
        self.max_value = max_value
        self.period_at_max = period_at_max
        self.min_value = min_value
        self.period_at_min = period_at_min
        super().__init__(
            f"no step period T in [{search_range[0]:g}, {search_range[1]:g}] s satisfies the "
            f"boundedness condition (2.31): the target x_u*(0) = {target:.6g} m is not reachable; "
            f"the largest reachable x_u*(0) is {max_value:.6g} m at T = {period_at_max:.6g} s (smallest "
            f"{min_value:.6g} m at T = {period_at_min:.6g} s)"
        )


class NoFeasibleRootError(PlanningError):
    """Case I has roots, but none inside the feasible period window [T_min, T_max]."""

    def __init__(self, roots: Sequence[float], period_min: float, period_max: float) -> None:
        self.roots = tuple(float(r) for r in roots)
        self.period_min = period_min
        self.period_max = period_max
        listed = ", ".join(f"{r:.6g}" for r in self.roots)
        super().__init__(
            f"the boundedness condition (2.31) has roots T = [{listed}] s but none in the feasible "
            f"window [{period_min:g}, {period_max:g}] s"
        )


class ConstrainedSolveError(PlanningError):
    """The constrained step solver (IPOPT) did not converge; carries its status and the start point."""

    def __init__(
        self, status: str, iterations: int, initial_guess: Sequence[float], problem: str
    ) -> None:
        self.status = status
        self.iterations = iterations
        self.initial_guess = tuple(float(v) for v in initial_guess)
        self.problem = problem
        super().__init__(
            f"IPOPT failed on the {problem} problem with status {status!r} after {iterations} "
            f"iterations from the initial guess {self.initial_guess}"
        )


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as float; raise if it is not a finite real number (bool and str rejected)."""
    if not _is_real(value):
        raise InvalidParameterError(name, "a finite real number", value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, "a finite real number", value) from None
    if not math.isfinite(v):
        raise InvalidParameterError(name, "a finite real number", value)
    return v


def check_range(
    name: str,
    value: float,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
) -> float:
    """Return ``value`` as float if finite and inside the interval, else raise naming the interval."""

    def error() -> InvalidParameterError:  # the message is built only on failure (hot paths)
        lo_b = "(" if low_open or math.isinf(low) else "["
        hi_b = ")" if high_open or math.isinf(high) else "]"
        suffix = f" {unit}" if unit else ""
        return InvalidParameterError(
            name, f"a finite number in {lo_b}{low:g}, {high:g}{hi_b}{suffix}", value
        )

    if not _is_real(value):
        raise error()
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error() from None
    if not math.isfinite(v):
        raise error()
    if (v < low) or (v > high) or (low_open and v == low) or (high_open and v == high):
        raise error()
    return v


def check_zmp_speed(
    ratio: float, period: float, travel: float, name: str = "double_support_ratio"
) -> None:
    """Raise unless the single-support ZMP speed |travel| / (T (1 - r)) is <= MAX_VELOCITY.

    As r -> 1 the single support shrinks to nothing and the ZMP would sweep d_ss in no time: the
    affine map (2.33) then asks for steps of kilometres (r = 0.999999: Δ = -12467 m).
    """
    t_ss = period * (1.0 - ratio)
    if abs(travel) > MAX_VELOCITY * t_ss:
        raise InvalidParameterError(
            name,
            f"small enough that the single-support ZMP speed |d_ss| / (T (1 - r)) <= "
            f"{MAX_VELOCITY:g} m/s (here {abs(travel):g} m in {t_ss:.3g} s)",
            ratio,
        )


def check_int(name: str, value: int, low: int = 1, high: int | None = None) -> int:
    """Return ``value`` if it is an integer in [low, high]."""
    allowed = f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]"
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(name, allowed, value)
    if value < low or (high is not None and value > high):
        raise InvalidParameterError(name, allowed, value)
    return int(value)


def check_vector(
    name: str, value: object, size: int, bound: float = math.inf, unit: str = ""
) -> np.ndarray:
    """Return ``value`` as a finite float array of shape (size,), each |entry| <= bound.

    Booleans and strings are not numbers here.
    """
    allowed = f"a sequence of {size} finite numbers"
    if math.isfinite(bound):
        allowed += f" in [-{bound:g}, {bound:g}]" + (f" {unit}" if unit else "")
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf" or (
            isinstance(value, list | tuple) and any(isinstance(v, bool | np.bool_) for v in value)
        ):
            raise TypeError
        arr = raw.astype(float)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, allowed, value) from None
    if arr.shape != (size,) or not np.isfinite(arr).all() or np.abs(arr).max() > bound:
        raise InvalidParameterError(name, allowed, value)
    return arr


def check_side(name: str, value: str) -> int:
    """Map a stance side to the sign of the first lateral ZMP shift: left stance -> -1 (move right)."""
    if value == "left":
        return -1
    if value == "right":
        return 1
    raise InvalidParameterError(name, "'left' or 'right'", value)


def check_times(t: object, start: float, name: str = "t") -> np.ndarray:
    """Return the query times as a flat float array; all must be finite and >= start (absolute, s)."""
    arr = np.asarray(t, dtype=float).reshape(-1)
    if arr.size and (not np.all(np.isfinite(arr)) or arr.min() < start - 1e-9):
        raise InvalidParameterError(name, f"finite times >= {start:.9g} s (the trajectory start)", t)
    return arr


def scalar_time(t: object, start: float, name: str = "t") -> float | None:
    """``t`` as a float if it is a scalar time (checked finite and >= start), else None."""
    if type(t) is float:  # (the per-tick case first)
        v = t
    elif isinstance(t, float | int) and not isinstance(t, bool):
        v = float(t)
    elif isinstance(t, np.floating | np.integer) or (isinstance(t, np.ndarray) and t.ndim == 0):
        v = float(t)
    else:
        return None
    if not math.isfinite(v) or v < start - 1e-9:
        raise InvalidParameterError(name, f"finite times >= {start:.9g} s (the trajectory start)", t)
    return v
