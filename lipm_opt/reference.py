"""References queried by time that are not a walking step: standing still and gait initiation.

Both have the interface of :class:`lipm_opt.StepPlan` (``zmp(t)``, ``com(t)``, ``end``): a ZMP
(:class:`~lipm_opt.zmp.PiecewiseZmp`) and its bounded LIPM CoM (:class:`~lipm_opt.com.BoundedCom`,
2.16-2.23), so a walking controller queries every phase the same way.
"""

from __future__ import annotations

import numpy as np

from .com import BoundedCom
from .zmp import PiecewiseZmp

__all__ = ["LipmReference", "hold_reference", "start_reference"]


class LipmReference:
    """A ZMP and its LIPM CoM queried by absolute time (same interface as :class:`lipm_opt.StepPlan`)."""

    __slots__ = ("com_trajectory", "end", "zmp_trajectory")

    def __init__(self, zmp: PiecewiseZmp, com: BoundedCom) -> None:
        self.zmp_trajectory = zmp
        self.com_trajectory = com
        self.end = zmp.end

    def zmp(self, t: object) -> np.ndarray:
        """ZMP (N, 2) [m]."""
        return self.zmp_trajectory.evaluate(t)

    def com(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position [m], velocity [m/s], acceleration [m/s²], each (N, 2)."""
        return self.com_trajectory.evaluate(t)


def hold_reference(com_xy: np.ndarray, t0: float, omega: float) -> LipmReference:
    """CoM and ZMP at rest at ``com_xy`` [m] from ``t0`` [s]."""
    c = np.asarray(com_xy, dtype=float)
    zmp = PiecewiseZmp(np.array([t0, t0 + 1.0]), np.array([[c, [0, 0], [0, 0], [0, 0]]]), c)
    return LipmReference(zmp, BoundedCom.from_zmp(zmp, omega, com_pos=c, com_vel=np.zeros(2)))


def start_reference(
    com_xy: np.ndarray,
    stance_xy: np.ndarray,
    xu_target: np.ndarray,
    t_start: float,
    duration: float,
    transfer: float,
    omega: float,
) -> LipmReference:
    """Gait initiation in double support: from rest at ``com_xy`` to the first step's state.

    The ZMP holds a level P for ``duration - transfer`` then moves (cubic, zero end slopes) onto
    the first stance foot ``stance_xy`` [m]; at ``t_start + duration`` the unstable component
    x_u = x_c + ẋ_c/ω (2.12) equals ``xu_target`` [m], the value the first step's plan is bounded
    for (4.9), and the CoM starts at rest (x_u = x_s = ``com_xy``). x_u(t_start) of the bounded
    solution (2.16, held value ``xu_target`` after the end) is affine in P, so P is solved exactly.
    """
    c0 = np.asarray(com_xy, dtype=float)
    s = np.asarray(stance_xy, dtype=float)
    x_end = np.asarray(xu_target, dtype=float)
    hold = duration - transfer
    knots = np.array([t_start, t_start + hold, t_start + duration]) if hold > 1e-9 else None

    def build(level: np.ndarray) -> PiecewiseZmp:
        d = s - level
        cubic = [level, np.zeros(2), 3.0 * d / transfer**2, -2.0 * d / transfer**3]
        if knots is None:
            return PiecewiseZmp(np.array([t_start, t_start + duration]), np.array([cubic]), x_end)
        flat = [level, np.zeros(2), np.zeros(2), np.zeros(2)]
        return PiecewiseZmp(knots, np.array([flat, cubic]), x_end)

    u0 = BoundedCom.from_zmp(build(np.zeros(2)), omega).unstable(t_start)[0]
    u1 = BoundedCom.from_zmp(build(np.ones(2)), omega).unstable(t_start)[0]
    level = (c0 - u0) / (u1 - u0)
    zmp = build(level)
    return LipmReference(zmp, BoundedCom.from_zmp(zmp, omega, com_pos=c0, com_vel=np.zeros(2)))
