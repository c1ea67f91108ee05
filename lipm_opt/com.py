"""The bounded CoM of a piecewise-polynomial ZMP in closed form (2.14, 2.17, 2.21, 2.22, 2.23).

On a piece with ZMP polynomial p(s), s = t - t_k in [0, D_k], the decoupled dynamics (2.14)
ẋ_u = ω (x_u - p), ẋ_s = -ω (x_s - p) have the polynomial particular solutions

P_u = p + p'/ω + p''/ω² + p'''/ω³,     P_s = p - p'/ω + p''/ω² - p'''/ω³,

so that exactly (exponential times polynomial)

x_u(t) = P_u(s) + K_u e^{-ω (D_k - s)},   K_u = x_u(t_{k+1}) - P_u(D_k)
x_s(t) = P_s(s) + K_s e^{-ω s},           K_s = x_s(t_k) - P_s(0).

x_u at the knots is the bounded solution x_u* (2.16, 2.17), computed backward from the held final
ZMP (x_u = p_f after the last knot); x_s at the knots follows forward from its initial value (2.21).
x_c, ẋ_c follow from (2.13, 2.22) and ẍ_c = ω² (x_c - x_zmp) (2.9). Any initial x_s is allowed:
with x_s(0) ≠ x_s*(0) the CoM is x_c* + ½ e^{-ω t} (x_s(0) - x_s*(0)) (2.23), which converges.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from .errors import check_finite, check_range, check_times, scalar_time
from .zmp import PiecewiseZmp

__all__ = ["BoundedCom", "particular_matrices"]


def particular_matrices(omega: float) -> tuple[np.ndarray, np.ndarray]:
    """(U, S), 4 x 4: coefficients of P_u = U c and P_s = S c from the ZMP coefficients c."""
    u = np.zeros((4, 4))
    s = np.zeros((4, 4))
    for k in range(4):
        for j in range(4 - k):
            factor = math.factorial(k + j) / math.factorial(k) / omega**j
            u[k, k + j] = factor
            s[k, k + j] = factor * (-1) ** j
    return u, s


class BoundedCom:
    """Closed-form LIPM CoM for a :class:`PiecewiseZmp`, evaluated vectorised at any t ≥ t_0.

    Build it with :meth:`from_zmp`. Arrays (m + 1 pieces, the last one the final hold):

    * ``poly`` (m + 1, 4, 3, dim): coefficients of (p, P_u, P_s) in local time [m];
    * ``gains`` (m + 1, 2, dim): (K_u, K_s) [m];
    * ``knots`` (m + 1,) absolute start times, ``durations`` (m + 1,) [s] (inf for the hold).
    """

    __slots__ = (
        "_cols",
        "_knot_list",
        "_last",
        "_table",
        "dim",
        "durations",
        "gains",
        "knots",
        "omega",
        "poly",
    )

    def __init__(
        self, knots: np.ndarray, durations: np.ndarray, poly: np.ndarray, gains: np.ndarray, omega: float
    ) -> None:
        self.knots = knots
        self.durations = durations
        self.poly = poly
        self.gains = gains
        self.omega = omega
        m1, _, _, dim = poly.shape
        self.dim = dim
        self._last = m1 - 1
        self._knot_list = knots.tolist()
        # Evaluation table, one column per piece (contiguous rows after the gather): for each
        # power k the 3 * dim coefficients of (p, P_u, P_s), then (K_u, K_s), then -D.
        self._table = np.concatenate(
            [poly.reshape(m1, 12 * dim).T, gains.reshape(m1, 2 * dim).T, -durations[None, :]], axis=0
        )
        #: The table's pieces as floats, for the scalar-time path (built on first use).
        self._cols: list | None = None

    @classmethod
    def from_zmp(
        cls,
        zmp: PiecewiseZmp,
        omega: float,
        *,
        com_pos: object | None = None,
        com_vel: object | None = None,
        stable0: object | None = None,
    ) -> BoundedCom:
        """Bounded CoM of ``zmp`` for the LIPM of natural frequency ``omega`` [1/s].

        The initial stable component is ``stable0`` [m] if given, else x_c(t_0) - ẋ_c(t_0)/ω from
        ``com_pos`` [m] and ``com_vel`` [m/s] (2.12; a missing one counts as 0); with none of them,
        x_s(t_0) = x_u*(t_0), i.e. the bounded CoM whose velocity is zero at t_0.
        """
        omega = check_range("omega", omega, 0.0, math.inf, low_open=True, unit="1/s")
        dim = zmp.dim
        c = zmp.coeffs  # (m, 4, dim)
        m = c.shape[0]
        u_mat, s_mat = particular_matrices(omega)
        pu = np.einsum("ij,mjd->mid", u_mat, c)
        ps = np.einsum("ij,mjd->mid", s_mat, c)
        durations = np.diff(zmp.knots)
        powers = durations[:, None] ** np.arange(4)[None, :]  # (m, 4)
        pu_end = np.einsum("mk,mkd->md", powers, pu)
        decay = np.exp(-omega * durations)
        xu = np.empty((m + 1, dim))
        xu[m] = zmp.final
        for k in range(m - 1, -1, -1):
            xu[k] = pu[k, 0] + decay[k] * (xu[k + 1] - pu_end[k])
        if stable0 is None:
            if com_pos is None and com_vel is None:
                xs0 = xu[0].copy()
            else:
                pos = np.broadcast_to(
                    np.asarray(0.0 if com_pos is None else com_pos, dtype=float), (dim,)
                )
                vel = np.broadcast_to(
                    np.asarray(0.0 if com_vel is None else com_vel, dtype=float), (dim,)
                )
                xs0 = pos - vel / omega
        else:
            xs0 = np.broadcast_to(np.asarray(stable0, dtype=float), (dim,)).copy()
        for i, v in enumerate(xs0):
            check_finite(f"stable0[{i}]", v)
        ps_end = np.einsum("mk,mkd->md", powers, ps)
        xs = np.empty((m + 1, dim))
        xs[0] = xs0
        for k in range(m):
            xs[k + 1] = ps_end[k] + decay[k] * (xs[k] - ps[k, 0])
        poly = np.zeros((m + 1, 4, 3, dim))
        poly[:m, :, 0] = c
        poly[:m, :, 1] = pu
        poly[:m, :, 2] = ps
        poly[m, 0, :] = zmp.final
        gains = np.zeros((m + 1, 2, dim))
        gains[:m, 0] = xu[1:] - pu_end
        gains[:m, 1] = xs[:m] - ps[:, 0]
        gains[m, 1] = xs[m] - zmp.final
        dur_ext = np.concatenate([durations, [np.inf]])
        return cls(zmp.knots.copy(), dur_ext, poly, gains, omega)

    @property
    def start(self) -> float:
        """Start time t_0 [s]."""
        return float(self.knots[0])

    def _components(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_zmp, x_u, x_s), each (dim, N)."""
        ts = scalar_time(t, self.knots[0])
        if ts is not None:
            k = min(max(bisect.bisect_right(self._knot_list, ts) - 1, 0), self._last)
            s: np.ndarray | float = ts - self._knot_list[k]
            tab = self._table[:, k : k + 1]
        else:
            tt = check_times(t, self.knots[0])
            idx = np.searchsorted(self.knots, tt, side="right") - 1
            np.clip(idx, 0, self._last, out=idx)
            s = tt - self.knots[idx]
            tab = np.take(self._table, idx, axis=1)
        d = self.dim
        c = 3 * d
        val = ((tab[3 * c : 4 * c] * s + tab[2 * c : 3 * c]) * s + tab[c : 2 * c]) * s + tab[:c]
        w = self.omega
        eu = np.exp(w * (s + tab[-1]))
        es = np.exp(-w * s)  # scalar s: a numpy float, broadcast like the array case
        xu = val[d : 2 * d] + tab[4 * c : 4 * c + d] * eu
        xs = val[2 * d :] + tab[4 * c + d : 4 * c + 2 * d] * es
        return val[:d], xu, xs

    def unstable(self, t: object) -> np.ndarray:
        """x_u*(t) [m], shape (N, dim) (2.17)."""
        return self._components(t)[1].T

    def stable(self, t: object) -> np.ndarray:
        """x_s(t) [m], shape (N, dim) (2.21)."""
        return self._components(t)[2].T

    def _evaluate_scalar(self, ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`evaluate` at one time ``ts`` [s] in plain floats (the per-tick case: the same
        arithmetic as :meth:`_components`, without numpy's per-call cost on a few numbers)."""
        pieces = self._cols
        if pieces is None:
            pieces = self._cols = self._scalar_pieces()
        k = min(max(bisect.bisect_right(self._knot_list, ts) - 1, 0), self._last)
        s = ts - self._knot_list[k]
        channels, neg_d = pieces[k]
        w = self.omega
        eu = math.exp(w * (s + neg_d))
        es = math.exp(-w * s)
        pos, vel, acc = [], [], []
        hw, w2 = 0.5 * w, w * w
        for (p0, p1, p2, p3), (u0, u1, u2, u3, ku), (s0, s1, s2, s3, ks) in channels:
            xu = (((u3 * s + u2) * s + u1) * s + u0) + ku * eu
            xs = (((s3 * s + s2) * s + s1) * s + s0) + ks * es
            x = 0.5 * (xu + xs)
            pos.append(x)
            vel.append(hw * (xu - xs))
            acc.append(w2 * (x - (((p3 * s + p2) * s + p1) * s + p0)))
        return np.array((pos,)), np.array((vel,)), np.array((acc,))

    def _scalar_pieces(self) -> list:
        """Per piece, per dimension, the table's coefficients as floats: (p, P_u + K_u, P_s + K_s)
        powers 0..3 (and the gains), and -D (the scalar path's layout)."""
        d = self.dim
        c = 3 * d
        out = []
        for col in self._table.T.tolist():
            channels = []
            for j in range(d):
                p = tuple(col[k * c + j] for k in range(4))
                u = (*(col[k * c + d + j] for k in range(4)), col[4 * c + j])
                st = (*(col[k * c + 2 * d + j] for k in range(4)), col[4 * c + d + j])
                channels.append((p, u, st))
            out.append((channels, col[-1]))
        return out

    def evaluate(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_c [m], ẋ_c [m/s], ẍ_c [m/s²]) at absolute times t, each (N, dim) (2.22, 2.9).

        The arrays are transposed views of (dim, N) buffers (not C-contiguous); a scalar t gives
        (1, dim) arrays."""
        ts = scalar_time(t, self._knot_list[0])  # (the knots as floats: no numpy indexing)
        if ts is not None:
            return self._evaluate_scalar(ts)
        zmp, xu, xs = self._components(t)
        pos = 0.5 * (xu + xs)
        w = self.omega
        return pos.T, ((0.5 * w) * (xu - xs)).T, ((w * w) * (pos - zmp)).T

    def __call__(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.evaluate(t)
