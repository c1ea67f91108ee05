"""Optional QP constraint: the LIPM-predicted ZMP stays inside the support polygon (thesis 6.2).

With the LIPM (2.4) the ZMP is ``p = x_c - ẍ_c / ω²``, ω² = g / z_c. The QP decides the CoM
velocity ``J_c,xy qdot``; its change from the last tick's commanded CoM velocity gives the
acceleration, ``ẍ_c ≈ (J_c,xy qdot - ẋ_prev) / dt``. The predicted ZMP is then affine in qdot and
``A_poly p <= b_poly`` (the support polygon as half-planes) is a linear inequality ``G qdot <= h``::

    G = -A_poly J_c,xy / (ω² dt)
    h = b_poly - A_poly (x_c + ẋ_prev / (ω² dt))

The support polygon is the convex hull of the support foot rectangles (sole frames, world xy).
The constraint has a fixed number of rows (``max_edges``, 8 covers two rectangles); unused rows are
inactive (``h = +inf``), so the QP keeps one shape.

**Hard or soft.** With ``weight=None`` it is a hard constraint, as in the thesis: if no CoM velocity
within the joint limits puts the predicted ZMP inside the polygon, the QP is infeasible and
:class:`~wbc_qp.exceptions.QpSolveError` lets the caller fall back. With a ``weight`` it is soft
(always feasible): the controller adds one slack variable σ >= 0 [m], the distance the predicted ZMP
may lie outside the polygon, to every row, ``G q̇ - σ <= h``, and the cost ``weight/2 σ² +
linear_weight σ``. The linear term makes the penalty exact for small pushes (no violation while
the row's multiplier stays below it); the quadratic one bounds the violation when the tasks pull
hard. The previous CoM velocity
starts at zero (robot at rest) unless the caller sets ``WholeBodyController.previous_com_velocity``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .configuration import Configuration
from .exceptions import WbcInputError, check_positive
from .limits import Constraint
from .tasks import TickContext


@dataclass(frozen=True)
class FootRectangle:
    """Contact rectangle of a sole in its own frame [m] (x forward, y left)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def __post_init__(self) -> None:
        vals = (self.x_min, self.x_max, self.y_min, self.y_max)
        if not all(np.isfinite(vals)) or self.x_max <= self.x_min or self.y_max <= self.y_min:
            raise WbcInputError(
                f"FootRectangle needs finite x_min < x_max and y_min < y_max, got {vals}"
            )

    def corners(self) -> np.ndarray:
        """The 4 corners (4 x 3) in the sole frame, counter-clockwise, on the sole plane."""
        return np.array(
            [
                [self.x_min, self.y_min, 0.0],
                [self.x_max, self.y_min, 0.0],
                [self.x_max, self.y_max, 0.0],
                [self.x_min, self.y_max, 0.0],
            ]
        )


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of 2D points (k x 2)."""
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise WbcInputError(f"points must be a (k, 2) array [m], got shape {arr.shape}")
    # distinct points sorted by x then y (np.unique's order; plain tuples: a few µs for 8 points)
    p = sorted(set(map(tuple, arr.tolist())))
    if len(p) < 3:
        raise WbcInputError(f"a support polygon needs >= 3 distinct points, got {len(p)}")

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for v in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], v) <= 0.0:
            lower.pop()
        lower.append(v)
    upper: list[tuple] = []
    for v in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], v) <= 0.0:
            upper.pop()
        upper.append(v)
    return np.array(lower[:-1] + upper[:-1])


def halfplanes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A, b)``, ``A p <= b`` inside the CCW polygon ``vertices`` (k x 2); rows are unit normals."""
    v = np.asarray(vertices, dtype=float).tolist()  # (plain floats: a handful of edges)
    normals, offsets = [], []
    for (x0, y0), (x1, y1) in zip(v, v[1:] + v[:1], strict=True):  # edge i: vertex i -> i + 1
        nx, ny = y1 - y0, x0 - x1
        inv = 1.0 / math.hypot(nx, ny)
        nx, ny = nx * inv, ny * inv
        normals.append((nx, ny))
        offsets.append(nx * x0 + ny * y0)
    return np.array(normals), np.array(offsets)


class ZmpConstraint:
    """LIPM-predicted ZMP inside the support polygon, as ``G qdot <= h`` (module docstring).

    Args:
        feet: contact rectangle of each sole, ``{"left": ..., "right": ...}``.
        margin: distance kept from the polygon edges [m], >= 0.
        gravity: g [m/s²].
        max_edges: rows of the constraint (>= the hull's edge count; 8 for two rectangles).
        weight: None (hard constraint) or the quadratic slack weight > 0 [1/m²] (soft, see the
            module docstring).
        linear_weight: linear slack weight >= 0 [1/m] (soft only).
        horizon: τ [s] over which the change of the commanded CoM velocity acts as the
            acceleration, ``ẍ_c ≈ (ẋ - ẋ_prev) / τ``; None: the control period (the literal
            one-tick difference). At 1 kHz the one-tick difference turns 1 mm/s of command change
            into ~6 cm of ZMP, which makes the walk fall in step 2 (hard or soft); τ of the order
            of the servo/CoM response (20-100 ms) keeps the walk (see the issue-10 report).
    """

    name = "zmp"

    def __init__(
        self,
        feet: dict[str, FootRectangle],
        margin: float = 0.0,
        gravity: float = 9.81,
        max_edges: int = 8,
        weight: float | None = None,
        linear_weight: float = 0.0,
        horizon: float | None = None,
    ) -> None:
        for side in ("left", "right"):
            if not isinstance(feet.get(side), FootRectangle):
                raise WbcInputError(f"feet[{side!r}] must be a FootRectangle")
        self.feet = dict(feet)
        self.margin = check_positive("margin", margin, allow_zero=True)
        self.gravity = check_positive("gravity", gravity)
        if max_edges < 4:
            raise WbcInputError(f"max_edges must be >= 4, got {max_edges}")
        self.max_edges = int(max_edges)
        self._corners = {s: r.corners() for s, r in self.feet.items()}
        self.weight = None if weight is None else check_positive("weight", weight)
        self.linear_weight = check_positive("linear_weight", linear_weight, allow_zero=True)
        self.horizon = None if horizon is None else check_positive("horizon", horizon)
        if self.weight is None and self.linear_weight:
            raise WbcInputError("linear_weight needs a weight (a soft constraint); got weight=None")

    @property
    def soft(self) -> bool:
        """True when the constraint has a slack (``weight`` given)."""
        return self.weight is not None

    @property
    def rows(self) -> int:
        """Number of rows of :meth:`constraint` (fixed: ``max_edges``)."""
        return self.max_edges

    def compute(self, ctx: TickContext) -> Constraint:
        """:meth:`constraint` from the controller's tick context (the stack-constraint contract)."""
        dt = ctx.control_period if self.horizon is None else self.horizon
        return self.constraint(
            ctx.config, ctx.support, ctx.stance.com[0:2], ctx.previous_com_velocity, dt
        )

    def polygon(self, config: Configuration, support: str) -> np.ndarray:
        """CCW vertices (k x 2) of the support polygon in world xy [m]."""
        sides = ("left", "right") if support == "double" else (support,)
        pts = np.concatenate(
            [
                (self._corners[s] @ config.sole_rotation[s].T + config.sole_position[s])[:, :2]
                for s in sides
            ]
        )
        return convex_hull(pts)

    def omega_squared(self, config: Configuration, support: str) -> float:
        """ω² = g / z_c [1/s²], z_c the CoM height above the (mean) support sole."""
        if support == "double":
            z_ground = 0.5 * (config.sole_position["left"][2] + config.sole_position["right"][2])
        else:
            z_ground = config.sole_position[support][2]
        z_c = float(config.com[2] - z_ground)
        if z_c <= 0.0:
            raise WbcInputError(f"CoM height above the support must be in (0, inf) m, got {z_c}")
        return self.gravity / z_c

    def predicted_zmp(
        self,
        com_xy: np.ndarray,
        com_velocity_xy: np.ndarray,
        previous_velocity_xy: np.ndarray,
        omega2: float,
        dt: float,
    ) -> np.ndarray:
        """``x_c - ẍ_c/ω²`` with ``ẍ_c = (ẋ - ẋ_prev)/dt`` [m]."""
        return com_xy - (com_velocity_xy - previous_velocity_xy) / (omega2 * dt)

    def constraint(
        self,
        config: Configuration,
        support: str,
        com_jacobian_xy: np.ndarray,
        previous_velocity_xy: np.ndarray,
        dt: float,
    ) -> Constraint:
        """``G qdot <= h`` with ``max_edges`` rows (unused rows inactive).

        Args:
            config: evaluated configuration.
            support: "left", "right" or "double".
            com_jacobian_xy: rows x, y of the stance-fixed CoM Jacobian (2 x 12).
            previous_velocity_xy: CoM velocity commanded at the last tick [m/s].
            dt: control period [s].
        """
        check_positive("dt", dt)
        a, b = halfplanes(self.polygon(config, support))
        k = a.shape[0]
        if k > self.max_edges:
            raise WbcInputError(f"max_edges must be >= the polygon's {k} edges, got {self.max_edges}")
        w = 1.0 / (self.omega_squared(config, support) * dt)
        n = com_jacobian_xy.shape[1]
        g = np.zeros((self.max_edges, n))
        h = np.full(self.max_edges, np.inf)
        g[:k] = -w * (a @ com_jacobian_xy)
        h[:k] = b - self.margin - a @ (config.com[:2] + w * previous_velocity_xy)
        return Constraint(g, h)
