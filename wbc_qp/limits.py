"""Joint limits as constraints on the QP variable, the joint velocity qdot [rad/s].

The controller sends ``q_ref = q + qdot δt`` (4.12), δt being the gain time (a stiffness with
position servos, not the control period; see :class:`~wbc_qp.controller.WbcParameters`). Limits
act on that reference:

* **position**: ``q_min + margin <= q_ref <= q_max - margin`` (the model's joint ranges);
* **velocity**, one of three readings (``velocity_mode``):

  - ``"reference_rate"`` (default): the reference moves no faster than the velocity limit,
    ``|q_ref - q_ref,prev| <= v_max dt`` with dt the control period. With position servos δq is the
    servo error (torque = k_p δq); this bounds how fast the plan moves the joints without bounding
    that error (a bound on δq made a prototype fall; see the project's walking notes).
  - ``"increment"``: ``|q_ref - q| <= v_max δt``, i.e. ``|qdot| <= v_max``: right when δq is the motion
    itself (kinematic use, δt = dt, where both readings coincide).
  - ``"none"``: position limits only.

Which velocity limit (issue 10, measured at the speed edge of the bundled legs): the rated joint
speeds of the thesis' URDF (appendix ``leg_k_joint_max_vel``, 2.27-3.64 rad/s, the description's
``velocity_limits``) are below what the bundled gaits ask at T <= 0.6 s: the pseudo-inverse walk of
``sim walk --period 0.6 --step-length 0.25`` moves the swing hip pitch, knee and ankle pitch at up
to 4.6 rad/s, above a rated limit in 43 % of its ticks (mid swing, not a transient), and the one of
T = 1 s, Δx = 0.4 m runs the knee at 13.5 rad/s (4.2 x rated). The simulated plant has no velocity
cap; what bounds its joints is the drive itself: a servo at its effort limit τ_max against the
joint's viscous damping b cannot turn faster than τ_max / b in steady state
(:func:`drive_speed_limits`; 4.27-13.8 rad/s for the bundled legs, e.g. the pinv walk's hip yaw
peaks at 4.27 = 42.7 N m / 10 N m s/rad). The simulated walk enforces that bound of the plant
(``sim.walk.walking_robot``); a controller of the real robot passes its rated limits, with which
those gaits cannot be walked. The rated limits had also been regularising near-singular postures:
with the drive bounds the walk with the CoM 8 cm higher (knees near straight) fell in step 4 at the
walk's former QP damping μ = 0.01 and walks at μ = 0.1 (WalkingParameters.qp_damping).

Feasible by construction (pink#206): the position interval is clipped into the interval the velocity
limit allows around its anchor (q_ref,prev or q). Where they overlap this is their intersection;
otherwise the reference moves toward the range at the limit speed. The lower bound never exceeds
the upper bound, whatever the measured state.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

try:  # the clip ufunc itself (np.clip adds Python-level wrappers): min(max(x, lo), hi)
    from numpy._core.umath import clip as _CLIP
except ImportError:  # numpy < 2
    from numpy.core.umath import clip as _CLIP

from .exceptions import WbcInputError, check_positive

VELOCITY_MODES = ("reference_rate", "increment", "none")


def drive_speed_limits(effort: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """Steady-state speed bound ``τ_max / b`` [rad/s] of damped joint drives (module docstring).

    A joint driven by at most ``effort`` τ_max [N m] against viscous damping b [N m s/rad] reaches
    ``|q̇| = τ_max / b`` when the whole effort goes into the damping (no load, no acceleration).

    Args:
        effort: effort limits τ_max (n,) [N m], finite and > 0.
        damping: joint damping b (n,) [N m s/rad], finite and > 0 (an undamped joint has no such
            bound: give its rated velocity limit instead).

    Raises:
        WbcInputError: shapes differ or a value is out of range (the message names the parameter).
    """
    tau = np.asarray(effort, dtype=float)
    b = np.asarray(damping, dtype=float)
    if tau.ndim != 1 or b.shape != tau.shape:
        raise WbcInputError(
            f"effort and damping must be (n,) arrays of one size, got {tau.shape}, {b.shape}"
        )
    if not np.all(np.isfinite(tau)) or np.any(tau <= 0.0):
        raise WbcInputError(f"effort must be finite and in (0, inf) [N m], got {tau}")
    if not np.all(np.isfinite(b)) or np.any(b <= 0.0):
        raise WbcInputError(f"damping must be finite and in (0, inf) [N m s/rad], got {b}")
    return tau / b


class Constraint(NamedTuple):
    """Linear inequality ``G x <= h``."""

    G: np.ndarray
    h: np.ndarray


class Bounds(NamedTuple):
    """Box ``lower <= x <= upper`` on the joint velocities [rad/s]."""

    lower: np.ndarray
    upper: np.ndarray

    def as_constraint(self) -> Constraint:
        """The same box as ``G x <= h`` with ``G = [I; -I]``."""
        n = self.lower.shape[0]
        eye = np.eye(n)
        return Constraint(np.vstack([eye, -eye]), np.concatenate([self.upper, -self.lower]))


class JointLimits:
    """Position and velocity limits of the 12 joints, turned into bounds on qdot.

    Args:
        lower, upper: joint position range [rad] (12,).
        velocity: joint velocity limits v_max [rad/s] (12,), > 0.
        margin: kept away from the position limits [rad], >= 0 and < half the range.
        velocity_mode: ``"reference_rate"``, ``"increment"`` or ``"none"`` (module docstring).
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        velocity: np.ndarray,
        margin: float = 0.0,
        velocity_mode: str = "reference_rate",
    ) -> None:
        lo = np.asarray(lower, dtype=float)
        hi = np.asarray(upper, dtype=float)
        vel = np.asarray(velocity, dtype=float)
        n = lo.shape[0]
        if lo.ndim != 1 or hi.shape != (n,) or vel.shape != (n,):
            raise WbcInputError(
                "lower, upper, velocity must be (n,) arrays of one size, "
                f"got {lo.shape}, {hi.shape}, {vel.shape}"
            )
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
            raise WbcInputError("joint position limits must be finite with upper > lower")
        if not np.all(np.isfinite(vel)) or np.any(vel <= 0.0):
            raise WbcInputError(f"velocity limits must be finite and in (0, inf) [rad/s], got {vel}")
        m = check_positive("margin", margin, allow_zero=True)
        if np.any(2.0 * m >= hi - lo):
            raise WbcInputError(
                f"margin must be < half the smallest joint range ({0.5 * np.min(hi - lo):.4f} rad), "
                f"got {m}"
            )
        if velocity_mode not in VELOCITY_MODES:
            raise WbcInputError(f"velocity_mode must be one of {VELOCITY_MODES}, got {velocity_mode!r}")
        self._stacked = np.stack([lo + m, hi - m])
        self._half: dict[float, np.ndarray] = {}
        self.velocity = vel
        self.velocity_mode = velocity_mode

    @property
    def velocity(self) -> np.ndarray:
        """Velocity limits v_max (n,) [rad/s] (read-only: assign a new array to change them)."""
        return self._velocity

    @velocity.setter
    def velocity(self, value: np.ndarray) -> None:
        vel = np.array(value, dtype=float)  # own copy, read-only: the cache below stays valid
        vel.setflags(write=False)
        self._velocity = vel
        self._half = {}

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits (n,) [rad] (margin included)."""
        return self._stacked[0]

    @lower.setter
    def lower(self, value: np.ndarray) -> None:
        self._stacked = np.stack([np.asarray(value, dtype=float), self._stacked[1]])

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits (n,) [rad] (margin included)."""
        return self._stacked[1]

    @upper.setter
    def upper(self, value: np.ndarray) -> None:
        self._stacked = np.stack([self._stacked[0], np.asarray(value, dtype=float)])

    def scaled(self, factor: float) -> JointLimits:
        """The same limits with velocity limits multiplied by ``factor`` (> 0)."""
        f = check_positive("factor", factor)
        out = JointLimits.__new__(JointLimits)
        out._stacked, out.velocity, out.velocity_mode = (
            self._stacked,
            self.velocity * f,
            self.velocity_mode,
        )  # (the velocity setter starts an empty cache)
        return out

    def reference_interval(
        self,
        q: np.ndarray,
        gain_time: float,
        control_period: float,
        previous_reference: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Admissible interval of q_ref [rad], feasible by construction (module docstring)."""
        if self.velocity_mode == "none":
            return self.lower, self.upper
        if self.velocity_mode == "increment":
            anchor, half = q, self.velocity * gain_time
        else:
            anchor = q if previous_reference is None else previous_reference
            half = self.velocity * control_period
        a_lo = anchor - half
        a_hi = anchor + half
        lo = np.maximum(self.lower, a_lo)
        np.minimum(lo, a_hi, out=lo)
        hi = np.maximum(self.upper, a_lo, out=a_lo)
        np.minimum(hi, a_hi, out=hi)
        return lo, hi

    def bounds(
        self,
        q: np.ndarray,
        gain_time: float,
        control_period: float,
        previous_reference: np.ndarray | None = None,
    ) -> Bounds:
        """Bounds on qdot [rad/s] such that ``q_ref = q + qdot * gain_time`` respects the limits.

        Args:
            q: measured joint angles [rad] (12,).
            gain_time: δt of (4.12) [s].
            control_period: time between two calls [s] (for ``"reference_rate"``).
            previous_reference: last q_ref sent [rad] (12,) or None (then q is the anchor).
        """
        inv = 1.0 / gain_time
        if self.velocity_mode == "none":
            lo, hi = self.lower - q, self.upper - q
            lo *= inv
            hi *= inv
            return Bounds(lo, hi)
        # reference_interval on the stacked (lower; upper) rows: one call per operation for both
        if self.velocity_mode == "increment":
            anchor, step = q, gain_time
        else:
            anchor = q if previous_reference is None else previous_reference
            step = control_period
        half = self._half.get(step)
        if half is None:  # v_max * step, kept per step length (a tick reuses the last one)
            if len(self._half) > 8:
                self._half.clear()
            half = self._half[step] = self.velocity * step
        both = _CLIP(self._stacked, anchor - half, anchor + half)  # min(max(., lo), hi)
        both -= q
        both *= inv
        return Bounds(both[0], both[1])

    def constraint(
        self,
        q: np.ndarray,
        gain_time: float,
        control_period: float,
        previous_reference: np.ndarray | None = None,
    ) -> Constraint:
        """:meth:`bounds` as ``G qdot <= h`` (pink/mink shape)."""
        return self.bounds(q, gain_time, control_period, previous_reference).as_constraint()
