"""Piecewise-polynomial ZMP trajectories (2.26 to 2.28) and their symbolic layouts.

Two layouts, both built symbolically from the CasADi-derived pieces of :mod:`lipm_opt.splines`:

* case I (2.2.3.1, figure 2.7): every step is a cubic double support then a linear single
  support, boundary conditions (2.25) with d = vT (2.24) and T_d = rT;
* case II (2.2.3.2, figure 2.10, 4.3.1.1): every step is a linear single support (the ZMP travels
  d_ss inside the stance foot) then a cubic double support (the ZMP shifts by Δ to the next foot).

Consecutive pieces join with equal value and slope (C1). After the last piece the ZMP holds its
final value (the last term of 2.28).
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from typing import NamedTuple

import casadi as ca
import numpy as np

from .errors import InvalidParameterError, check_times, scalar_time
from .splines import cubic_coefficients, linear_coefficients

__all__ = ["PiecewiseZmp", "SymbolicPieces", "case1_pieces", "case2_pieces"]


class SymbolicPieces(NamedTuple):
    """A symbolic piecewise ZMP: local-time coefficients of each piece, durations, final value."""

    durations: list[ca.SX]
    """Duration of each piece [s]."""
    coeffs: list[ca.SX]
    """(4,) coefficients of each piece in its local time (ascending powers; linear padded)."""
    final: ca.SX
    """ZMP held after the last piece [m] (2.28)."""


def _pad(c: ca.SX) -> ca.SX:
    return ca.vertcat(c, ca.SX.zeros(4 - c.shape[0]))


def case1_pieces(
    n_steps: int,
    period: ca.SX,
    ratio: ca.SX,
    speed: ca.SX,
    single_support_length: ca.SX,
    zmp0: ca.SX,
    zmp_vel0: ca.SX,
) -> SymbolicPieces:
    """Case I layout (2.25, 2.26): n steps of cubic (T_d = rT) then linear (T - T_d) pieces.

    Step i starts at p_{i-1} (p_0 = zmp0) with slope σ_{i-1} (σ_0 = zmp_vel0); the cubic ends at
    p_{i-1} + d - d_s with the slope σ = d_s / (T - T_d) of the linear piece, which ends at
    p_i = p_{i-1} + d, d = vT (2.24).
    """
    cubic, linear = cubic_coefficients(), linear_coefficients()
    t_ds = ratio * period
    t_ss = (1 - ratio) * period
    step = speed * period
    slope_ss = single_support_length / t_ss
    durations, coeffs = [], []
    p, slope = zmp0, zmp_vel0
    for _ in range(n_steps):
        mid = p + step - single_support_length
        coeffs.append(cubic(p, slope, mid, slope_ss, t_ds))
        coeffs.append(_pad(linear(mid, p + step, t_ss)))
        durations += [t_ds, t_ss]
        p, slope = p + step, slope_ss
    return SymbolicPieces(durations, coeffs, p)


def case2_pieces(
    single_support_times: Sequence[ca.SX],
    double_support_times: Sequence[ca.SX],
    zmp0: ca.SX,
    single_support_ends: Sequence[ca.SX],
    step_ends: Sequence[ca.SX],
) -> SymbolicPieces:
    """Case II layout (figure 2.10): per step a linear then a cubic piece, given its waypoints.

    Step i: linear from f_{i-1} (f_0 = zmp0) to e_i = ``single_support_ends[i]`` over the single
    support, slope σ_i; cubic from e_i (slope σ_i) to f_i = ``step_ends[i]`` over the double
    support, ending with the slope σ_{i+1} of the next linear piece, or 0 after the last step so
    that the ZMP joins its held final value with zero slope.
    """
    cubic, linear = cubic_coefficients(), linear_coefficients()
    n = len(step_ends)
    starts = [zmp0, *step_ends[:-1]]
    slopes = [(single_support_ends[i] - starts[i]) / single_support_times[i] for i in range(n)]
    durations, coeffs = [], []
    for i in range(n):
        end_slope = slopes[i + 1] if i + 1 < n else 0
        coeffs.append(_pad(linear(starts[i], single_support_ends[i], single_support_times[i])))
        coeffs.append(
            cubic(single_support_ends[i], slopes[i], step_ends[i], end_slope, double_support_times[i])
        )
        durations += [single_support_times[i], double_support_times[i]]
    return SymbolicPieces(durations, coeffs, step_ends[-1])


class PiecewiseZmp:
    """A numeric piecewise-cubic trajectory in absolute time, holding its final value (2.28).

    Parameters
    ----------
    knots:
        (m + 1,) increasing absolute times [s]: t_0 (start) ... t_m (end of the last piece).
    coeffs:
        (m, 4, dim) coefficients of each piece in its local time s = t - t_k, ascending powers [m].
    final:
        (dim,) value held for t >= t_m [m].

    Evaluating before t_0 raises :class:`InvalidParameterError`.
    """

    __slots__ = ("_coeffs_ext", "_cols", "_deriv", "_knot_list", "_last", "_tables", "dim", "knots")

    def __init__(self, knots: np.ndarray, coeffs: np.ndarray, final: np.ndarray) -> None:
        knots = np.asarray(knots, dtype=float)
        coeffs = np.asarray(coeffs, dtype=float)
        final = np.asarray(final, dtype=float).reshape(-1)
        if coeffs.ndim == 2:
            coeffs = coeffs[:, :, None]
        m = coeffs.shape[0]
        if knots.shape != (m + 1,) or coeffs.shape[1] != 4 or final.shape != (coeffs.shape[2],):
            raise InvalidParameterError(
                "knots/coeffs/final", "shapes (m+1,), (m, 4, dim), (dim,)", (knots.shape, coeffs.shape)
            )
        if not (np.all(np.isfinite(knots)) and np.all(np.diff(knots) > 0)):
            raise InvalidParameterError("knots", "finite and strictly increasing times [s]", knots)
        hold = np.zeros((1, 4, final.shape[0]))
        hold[0, 0] = final
        self._init(knots, np.concatenate([coeffs, hold], axis=0))

    def _init(self, knots: np.ndarray, coeffs_ext: np.ndarray) -> None:
        self.knots = knots
        self._coeffs_ext = coeffs_ext
        self.dim = coeffs_ext.shape[2]
        self._deriv: dict[int, np.ndarray] = {0: coeffs_ext}
        self._tables: dict[int, np.ndarray] = {}
        self._cols: dict[int, list[list[float]]] = {}  # the tables' columns as lists of floats
        self._knot_list = knots.tolist()
        self._last = len(self._knot_list) - 1

    @classmethod
    def _from_arrays(cls, knots: np.ndarray, coeffs_ext: np.ndarray) -> PiecewiseZmp:
        """Fast constructor: ``coeffs_ext`` (m + 1, 4, dim) already includes the hold piece."""
        obj = cls.__new__(cls)
        obj._init(knots, coeffs_ext)
        return obj

    @property
    def n_pieces(self) -> int:
        """Number of polynomial pieces (the final hold not counted)."""
        return self.knots.shape[0] - 1

    @property
    def coeffs(self) -> np.ndarray:
        """(m, 4, dim) local-time coefficients of the pieces [m]."""
        return self._coeffs_ext[:-1]

    @property
    def final(self) -> np.ndarray:
        """(dim,) value held after the last knot [m]."""
        return self._coeffs_ext[-1, 0]

    @property
    def start(self) -> float:
        """Start time t_0 [s]."""
        return float(self.knots[0])

    @property
    def end(self) -> float:
        """Time of the last knot t_m [s]; the value is constant afterwards."""
        return float(self.knots[-1])

    def _coeffs_der(self, der: int) -> np.ndarray:
        c = self._deriv.get(der)
        if c is None:
            c = self._coeffs_ext.copy()
            for _ in range(der):
                c = np.concatenate(
                    [c[:, 1:] * np.array([1.0, 2.0, 3.0])[None, :, None], 0 * c[:, :1]], axis=1
                )
            self._deriv[der] = c
        return c

    def _table(self, der: int) -> np.ndarray:
        """(4 * dim, m + 1) coefficients of the der-th derivative, one column per piece."""
        tab = self._tables.get(der)
        if tab is None:
            c = self._coeffs_der(der)
            tab = np.ascontiguousarray(c.reshape(c.shape[0], -1).T)
            self._tables[der] = tab
        return tab

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(piece index, local time) of absolute times t (hold piece index m after the end)."""
        idx = np.searchsorted(self.knots, t, side="right") - 1
        np.clip(idx, 0, self.knots.shape[0] - 1, out=idx)
        return idx, t - self.knots[idx]

    def evaluate(self, t: object, der: int = 0) -> np.ndarray:
        """ZMP (der = 0, [m]) or its der-th time derivative [m/s^der] at times t, shape (N, dim)."""
        if der not in (0, 1, 2, 3):
            raise InvalidParameterError("der", "0, 1, 2 or 3", der)
        d = self.dim
        ts = scalar_time(t, self._knot_list[0])  # (the knots as floats: no numpy indexing)
        if ts is not None:
            k = bisect.bisect_right(self._knot_list, ts) - 1
            k = min(max(k, 0), self._last)
            s = ts - self._knot_list[k]
            cols = self._cols.get(der)
            if cols is None:
                cols = self._cols[der] = self._table(der).T.tolist()
            col = cols[k]  # plain floats: the per-tick case, the same arithmetic as below
            val = [
                ((col[3 * d + i] * s + col[2 * d + i]) * s + col[d + i]) * s + col[i] for i in range(d)
            ]
            return np.array((val,))
        tt = check_times(t, self.knots[0])
        idx, s = self.locate(tt)
        c = np.take(self._table(der), idx, axis=1)
        return (((c[3 * d :] * s + c[2 * d : 3 * d]) * s + c[d : 2 * d]) * s + c[:d]).T

    def __call__(self, t: object, der: int = 0) -> np.ndarray:
        return self.evaluate(t, der)
