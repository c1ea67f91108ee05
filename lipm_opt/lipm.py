"""The linear inverted pendulum model (thesis 2.2.1 and 2.2.2, equations 2.9 to 2.14)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import GRAVITY_RANGE, HEIGHT_RANGE, check_range

__all__ = ["Lipm"]


@dataclass(frozen=True)
class Lipm:
    """Linear inverted pendulum with constant CoM height (2.4, 2.9).

    ẍ_c = ω² (x_c - x_zmp), ω = sqrt(g / h_0)                                   (2.9)

    Parameters
    ----------
    height:
        Constant CoM height h_0 above the ground [m], in [0.01, 10] (a physical range: below it
        ω overflows, e.g. h_0 = 1e-320 gave ω = inf).
    gravity:
        Gravitational acceleration g [m/s²], in [0.1, 100].
    """

    height: float
    gravity: float = 9.81
    omega: float = field(init=False)

    def __post_init__(self) -> None:
        h = check_range("height", self.height, *HEIGHT_RANGE, unit="m")
        g = check_range("gravity", self.gravity, *GRAVITY_RANGE, unit="m/s^2")
        object.__setattr__(self, "height", h)
        object.__setattr__(self, "gravity", g)
        object.__setattr__(self, "omega", math.sqrt(g / h))

    @property
    def state_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A_c, B_c) of the state-space form (2.10, 2.11), state (x_c, ẋ_c), input x_zmp."""
        w2 = self.omega**2
        return np.array([[0.0, 1.0], [w2, 0.0]]), np.array([0.0, -w2])

    def unstable(self, pos: np.ndarray | float, vel: np.ndarray | float) -> np.ndarray:
        """Unstable component x_u = x_c + ẋ_c / ω [m] (2.12), the capture point."""
        return np.asarray(pos, dtype=float) + np.asarray(vel, dtype=float) / self.omega

    def stable(self, pos: np.ndarray | float, vel: np.ndarray | float) -> np.ndarray:
        """Stable component x_s = x_c - ẋ_c / ω [m] (2.12)."""
        return np.asarray(pos, dtype=float) - np.asarray(vel, dtype=float) / self.omega

    def com_from_components(
        self, unstable: np.ndarray | float, stable: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(x_c [m], ẋ_c [m/s]) from (x_u, x_s) (2.13)."""
        xu = np.asarray(unstable, dtype=float)
        xs = np.asarray(stable, dtype=float)
        return 0.5 * (xu + xs), 0.5 * self.omega * (xu - xs)

    def acceleration(self, pos: np.ndarray | float, zmp: np.ndarray | float) -> np.ndarray:
        """CoM acceleration ẍ_c = ω² (x_c - x_zmp) [m/s²] (2.9)."""
        return self.omega**2 * (np.asarray(pos, dtype=float) - np.asarray(zmp, dtype=float))

    def zmp(self, pos: np.ndarray | float, acc: np.ndarray | float) -> np.ndarray:
        """ZMP of the LIPM, x_zmp = x_c - (h_0 / g) ẍ_c [m] (2.4)."""
        return np.asarray(pos, dtype=float) - np.asarray(acc, dtype=float) / self.omega**2
