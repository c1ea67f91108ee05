"""Quintic swing-foot trajectory (4.3.1.2, tables 4.3 and 4.4), and a cruise variant.

x, y and yaw: one quintic over the swing [t_0, t_0 + T_sw], T_sw = T(1 - r), from the start
(position, velocity, acceleration) to the landing point (the planned ZMP at the end of the step)
with zero velocity and acceleration. z: two quintics, up to the apex z_land + h_sw at mid-swing
(zero velocity and acceleration there, table 4.4) and down to the landing height. After touchdown
the foot stays at the landing point. Coefficients come from the CasADi-derived quintic
(:func:`lipm_opt.splines.quintic_matrix`).

Cruise variant (not in the thesis; ``cruise`` c in (0, 0.9]): x, y and yaw run at a constant
speed v_c over the middle fraction c of the swing, reached and left by quartic ramps of
duration F T_sw each, F = (1 - c) / 2 (ramp up: from the start state to (v_c, 0 acceleration);
ramp down: from (v_c, 0) to rest at the landing). For a start at rest the peak speed is
v_c = 2 D / (T_sw (1 + c)) for a distance D, against 1.875 D / T_sw for the quintic (c = 0.5:
1.33 D / T_sw, 29 % less), at a peak acceleration of 6 D / ((1 - c)(1 + c) T_sw²) (5.77 for the
quintic; 8 at c = 0.5). A swing leg driven through viscous joint damping pays torque for speed
rather than for acceleration, which is why fast gaits walk with it (``python -m sim walk``).
z is the same two quintics. The trajectory is then four polynomial pieces, split at
F T_sw, T_sw / 2 and (1 - F) T_sw, each expanded around its own start.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .errors import check_finite, check_range, check_times, check_vector, scalar_time
from .splines import quintic_matrix

__all__ = ["MAX_AUTO_CRUISE", "MAX_CRUISE", "SwingTrajectory", "cruise_for_speed", "quintic_swing"]

#: Largest cruise fraction of the swing [-] (ramps of 5 % of the swing each).
MAX_CRUISE = 0.9
#: Largest cruise fraction :func:`cruise_for_speed` chooses [-] (peak acceleration 9.4 D / T_sw²).
MAX_AUTO_CRUISE = 0.6
#: Quintic peak speed over the mean speed D / T_sw (table 4.3 from rest: 15/8).
QUINTIC_PEAK = 1.875


def cruise_for_speed(distance: float, duration: float, speed_limit: float) -> float:
    """The cruise fraction c [-] that keeps a swing of ``distance`` D [m] in ``duration`` T_sw
    [s], from rest, at or below ``speed_limit`` [m/s] (module docstring).

    0 (the thesis' quintic) when its peak 1.875 D / T_sw is within the limit; else the c at which
    the cruise peak 2 D / (T_sw (1 + c)) equals the limit, at least 1/15 (where the cruise peak
    equals the quintic's) and at most :data:`MAX_AUTO_CRUISE` (beyond, the ramps' acceleration
    grows as 1 / (1 - c)); the swing is then faster than the limit, by design of the gait.
    """
    if QUINTIC_PEAK * distance <= speed_limit * duration:
        return 0.0
    c = 2.0 * distance / (duration * speed_limit) - 1.0
    return min(MAX_AUTO_CRUISE, max(1.0 / 15.0, c))


class SwingTrajectory:
    """Swing foot position (x, y, z) and yaw over absolute time; hold the landing after touchdown.

    Internally a table of one column per polynomial piece (two halves of the swing for the
    quintic, four pieces for the cruise variant; each piece in its own local time) holding, for
    each power k = 0..5, the coefficients of 12 channels: (x, y, z, yaw) for the position,
    velocity and acceleration. ``breaks`` are the pieces' start times from t0 [s].
    """

    __slots__ = (
        "_breaks", "_cols", "_half", "_table", "cruise", "duration", "landing", "landing_yaw",
        "start", "t0",
    )  # fmt: skip

    def __init__(
        self,
        t0: float,
        duration: float,
        start: np.ndarray,
        landing: np.ndarray,
        table: np.ndarray,
        landing_yaw: float,
        breaks: tuple[float, ...] | None = None,
        cruise: float = 0.0,
    ) -> None:
        self.t0 = t0
        #: Cruise fraction of the horizontal motion [-] (0: the quintic of table 4.3).
        self.cruise = cruise
        self.duration = duration
        self.start = start
        self.landing = landing
        self.landing_yaw = landing_yaw
        self._table = table  # (72, pieces)
        self._half = 0.5 * duration
        #: Start of each piece after the first, from t0 [s] (None: the two halves).
        self._breaks = None if breaks is None or len(breaks) <= 1 else tuple(breaks[1:])
        self._cols: list | None = None  # the table's coefficients as floats (scalar path)

    def _piece(self, s: float) -> tuple[int, float]:
        """(piece, local time) of a time s in [0, duration] from t0 [s]."""
        br = self._breaks
        if br is None:
            piece = 1 if s > self._half else 0
            return piece, s - self._half * piece
        piece = 0
        start = 0.0
        for b in br:
            if s > b:
                piece += 1
                start = b
            else:
                break
        return piece, s - start

    @property
    def touchdown(self) -> float:
        """Absolute touchdown time t_0 + T_sw [s]."""
        return self.t0 + self.duration

    def _channels(self, t: object) -> np.ndarray:
        """(12, N) values of (x, y, z, yaw) x (position, velocity, acceleration)."""
        half = self._half
        ts = scalar_time(t, self.t0)
        if ts is not None:
            piece, sl = self._piece(min(max(ts - self.t0, 0.0), self.duration))
            tab = self._table[:, piece : piece + 1]
        else:
            tt = check_times(t, self.t0)
            s_arr = np.clip(tt - self.t0, 0.0, self.duration)
            if self._breaks is None:
                idx = (s_arr > half).astype(np.intp)
                sl = s_arr - half * idx
            else:
                starts = np.array((0.0, *self._breaks))
                idx = np.searchsorted(starts[1:], s_arr, side="left").astype(np.intp)
                sl = s_arr - starts[idx]
            tab = np.take(self._table, idx, axis=1)
        val = tab[60:72] * sl + tab[48:60]
        for k in (3, 2, 1, 0):
            val = val * sl + tab[12 * k : 12 * k + 12]
        return val

    def _scalar(self, t: object, channels: tuple[int, ...]) -> list[float] | None:
        """Values of ``channels`` at one time t in plain floats (the per-tick case: the same
        arithmetic as :meth:`_channels`), or None for an array of times."""
        ts = scalar_time(t, self.t0)
        if ts is None:
            return None
        pieces = self._cols
        if pieces is None:  # per piece, per channel the coefficients of powers 0..5
            pieces = self._cols = [
                [tuple(col[12 * k + i] for k in range(6)) for i in range(12)]
                for col in self._table.T.tolist()
            ]
        piece, sl = self._piece(min(max(ts - self.t0, 0.0), self.duration))
        coefs = pieces[piece]
        out = []
        for i in channels:
            c0, c1, c2, c3, c4, c5 = coefs[i]
            out.append((((((c5 * sl + c4) * sl + c3) * sl + c2) * sl + c1) * sl) + c0)
        return out

    def evaluate(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position [m], velocity [m/s], acceleration [m/s²]) at absolute times t, each (N, 3)."""
        v = self._scalar(t, (0, 1, 2, 4, 5, 6, 8, 9, 10))
        if v is not None:
            return np.array((v[0:3],)), np.array((v[3:6],)), np.array((v[6:9],))
        val = self._channels(t)
        return val[0:3].T, val[4:7].T, val[8:11].T

    def yaw(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(yaw [rad], yaw rate [rad/s], yaw acceleration [rad/s²]) at absolute times t, each (N,)."""
        v = self._scalar(t, (3, 7, 11))
        if v is not None:
            return np.array(v[0:1]), np.array(v[1:2]), np.array(v[2:3])
        val = self._channels(t)
        return val[3], val[7], val[11]

    def __call__(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.evaluate(t)


def quintic_swing(
    start: object,
    landing: object,
    t0: float,
    duration: float,
    height: float,
    *,
    start_vel: object | None = None,
    start_acc: object | None = None,
    start_yaw: float = 0.0,
    landing_yaw: float | None = None,
    landing_height: float | None = None,
    cruise: float = 0.0,
) -> SwingTrajectory:
    """Swing-foot trajectory of tables 4.3 and 4.4 (``cruise`` 0), or its cruise variant.

    Parameters
    ----------
    start:
        (x, y, z) of the swing foot at t0 [m] (world frame).
    landing:
        (x, y) landing point [m]: the planned ZMP at the end of the step (4.3.1.2); a third entry,
        if given, is the landing height.
    t0:
        Absolute lift-off time [s].
    duration:
        Swing time T(1 - r) [s], in [1e-3, 10] (1/duration⁵ enters the quintic: 1e-300 gave NaN).
    height:
        Apex h_sw above the landing height, reached at mid-swing [m], >= 0.
    start_vel, start_acc:
        Initial (x, y, z) velocity [m/s] and acceleration [m/s²] (default 0: the foot at rest).
    start_yaw, landing_yaw:
        Yaw at lift-off and touchdown [rad] (landing default: no turn).
    landing_height:
        Landing z [m]; default the third entry of ``landing``, else the start z (flat ground,
        foot starting on it). The thesis uses 0.
    cruise:
        Fraction c of the swing at constant horizontal speed, in [0, 0.9] (module docstring);
        0 is the thesis' quintic.
    """
    p0 = check_vector("start", start, 3)
    land = np.asarray(landing, dtype=float).reshape(-1)
    if land.shape[0] == 3:
        land = check_vector("landing", land, 3)
    else:
        land = check_vector("landing", land, 2)
    t0 = check_finite("t0", t0)
    dur = check_range("duration", duration, 1e-3, 10.0, unit="s")
    h = check_range("height", height, 0.0, math.inf, unit="m")
    v0 = np.zeros(3) if start_vel is None else check_vector("start_vel", start_vel, 3)
    a0 = np.zeros(3) if start_acc is None else check_vector("start_acc", start_acc, 3)
    yaw0 = check_finite("start_yaw", start_yaw)
    yaw1 = yaw0 if landing_yaw is None else check_finite("landing_yaw", landing_yaw)
    if landing_height is not None:
        z1 = check_finite("landing_height", landing_height)
    else:
        z1 = float(land[2]) if land.shape[0] == 3 else float(p0[2])
    apex = z1 + h
    c = check_range("cruise", cruise, 0.0, MAX_CRUISE, unit="-")
    return _make_swing(p0, land[:2], z1, apex, t0, dur, v0, a0, yaw0, yaw1, c)


@functools.lru_cache(maxsize=256)
def _swing_maps(duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maps from boundary values to coefficients, cached per swing duration [s].

    Returns (full, half, shift): ``full`` (3, 6, 6) gives the coefficients of (x, ẋ, ẍ) of the
    quintic over the whole swing, ``half`` the same over half of it, and ``shift`` (6, 6) re-expands
    a polynomial around s = D/2 (Taylor shift) for the second half.
    """
    chain = _derivative_chain()  # coefficients of the derivatives: c'_k = (k + 1) c_{k+1}
    full = np.stack([d @ quintic_matrix(duration) for d in chain])
    half = np.stack([d @ quintic_matrix(0.5 * duration) for d in chain])
    return full, half, _taylor_shift(0.5 * duration)


def _taylor_shift(a: float) -> np.ndarray:
    """(6, 6) map re-expanding a quintic's coefficients around s = a (local time a [s])."""
    shift = np.zeros((6, 6))
    for k in range(6):
        for j in range(k, 6):
            shift[k, j] = math.comb(j, k) * a ** (j - k)
    return shift


def _cruise_breaks(duration: float, cruise: float) -> tuple[float, float, float, float]:
    """Piece starts (0, F D, D / 2, (1 - F) D) [s] of the cruise variant, F = (1 - c) / 2."""
    ramp = 0.5 * (1.0 - cruise) * duration
    return (0.0, ramp, 0.5 * duration, duration - ramp)


def _cruise_table(dur: float, values: np.ndarray, cruise: float) -> np.ndarray:
    """(72, 4) table of the cruise variant (module docstring) from the 16 boundary values.

    Ramp up, local s in [0, τ]: p0 + v0 s + a0 s²/2 + c3 s³ + c4 s⁴ with v(τ) = v_c, a(τ) = 0,
    i.e. c4 = -(v_c - v0 - a0 τ / 2) / (2 τ³), c3 = -(a0 + 12 c4 τ²) / (6 τ); cruise: p1 + v_c s;
    ramp down: p2 + v_c s + e3 s³ + e4 s⁴ with e4 = v_c / (2 τ³), e3 = -v_c / τ², which reaches
    rest at p2 + v_c τ / 2. The ramp-up distance is affine in v_c, d1 = g0 + g1 v_c, and v_c
    follows from the distance: land - p0 = d1 + v_c (D - 2 τ) + v_c τ / 2. Built directly for
    each swing (the cruise fraction of :func:`cruise_for_speed` changes from step to step, so a
    cached map per (duration, fraction) would be rebuilt each time).
    """
    (x0, y0, z0, vx, vy, vz, ax, ay, az, lx, ly, z1, apex, yaw0, yaw1, _) = values
    _, half, _ = _swing_maps(dur)
    b = _cruise_breaks(dur, cruise)
    tau = b[1]
    cruise_time = dur - 2.0 * tau
    # Channels x, y, yaw at once.
    p0, v0, a0 = np.array([x0, y0, yaw0]), np.array([vx, vy, 0.0]), np.array([ax, ay, 0.0])
    p_end = np.array([lx, ly, yaw1])
    k4 = -1.0 / (2.0 * tau**3)  # c4 = k4 (v_c - v0 - a0 τ / 2)
    c4_0 = k4 * (-v0 - 0.5 * a0 * tau)  # c4 at v_c = 0
    g0 = v0 * tau + 0.5 * a0 * tau**2 - (a0 + 12.0 * c4_0 * tau**2) * tau**2 / 6.0 + c4_0 * tau**4
    g1 = k4 * tau**4 - 2.0 * k4 * tau**4  # d(d1)/d(v_c): c4 and c3 = -2 c4 τ (a0-free part)
    vc = (p_end - p0 - g0) / (g1 + cruise_time + 0.5 * tau)
    c4 = k4 * (vc - v0 - 0.5 * a0 * tau)
    c3 = -(a0 + 12.0 * c4 * tau**2) / (6.0 * tau)
    p1 = p0 + v0 * tau + 0.5 * a0 * tau**2 + c3 * tau**3 + c4 * tau**4
    zero = np.zeros(3)
    pieces = np.array(
        [
            [p0, v0, 0.5 * a0, c3, c4, zero],
            [p1, vc, zero, zero, zero, zero],
            [p1 + vc * (b[2] - tau), vc, zero, zero, zero, zero],
            [p1 + vc * cruise_time, vc, zero, -vc / tau**2, vc / (2.0 * tau**3), zero],
        ]
    )  # (piece, power, channel)
    chain = _derivative_chain()
    table = np.zeros((6, 3, 4, 4))  # power, derivative, channel (x, y, z, yaw), piece
    table[:, :, [0, 1, 3], :] = np.einsum("dkj,pjc->kdcp", chain, pieces)
    bz = np.array([[z0, apex], [vz, 0.0], [az, 0.0], [apex, z1], [0.0, 0.0], [0.0, 0.0]])
    c_z = half @ bz  # (3 derivatives, 6 powers, 2 halves)
    for j, (h, offset) in enumerate(((0, 0.0), (0, b[1]), (1, 0.0), (1, b[3] - b[2]))):
        table[:, :, 2, j] = (_taylor_shift(offset) @ c_z[:, :, h].T) if offset else c_z[:, :, h].T
    return table.reshape(72, 4)


@functools.lru_cache(maxsize=1)
def _derivative_chain() -> np.ndarray:
    """(3, 6, 6) maps from a quintic's coefficients to those of its value, first and second
    derivative."""
    deriv = np.zeros((6, 6))
    for k in range(5):
        deriv[k, k + 1] = k + 1.0
    out = np.stack([np.eye(6), deriv, deriv @ deriv])
    out.setflags(write=False)
    return out


def _table_from_values(dur: float, values: np.ndarray) -> np.ndarray:
    """(72, 2) coefficient table from the 16 boundary values (see :func:`_table_map`)."""
    full, half, shift = _swing_maps(dur)
    (x0, y0, z0, vx, vy, vz, ax, ay, az, lx, ly, z1, apex, yaw0, yaw1, _) = values
    bc = np.array(
        [
            [x0, y0, yaw0],
            [vx, vy, 0.0],
            [ax, ay, 0.0],
            [lx, ly, yaw1],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
        ]
    )
    bz = np.array([[z0, apex], [vz, 0.0], [az, 0.0], [apex, z1], [0.0, 0.0], [0.0, 0.0]])
    c_xyyaw = full @ bc  # (3 derivatives, 6 powers, 3 channels x, y, yaw)
    c_z = half @ bz  # (3 derivatives, 6 powers, 2 pieces)
    table = np.empty((6, 3, 4, 2))  # power, derivative, channel (x, y, z, yaw), piece
    table[:, :, [0, 1, 3], 0] = c_xyyaw.transpose(1, 0, 2)
    table[:, :, [0, 1, 3], 1] = (shift @ c_xyyaw).transpose(1, 0, 2)
    table[:, :, 2, :] = c_z.transpose(1, 0, 2)
    return table.reshape(72, 2)


@functools.lru_cache(maxsize=256)
def _table_map(duration: float) -> np.ndarray:
    """(144, 16) linear map from the boundary values to the flattened quintic table, per
    duration [s].

    Values: start (x, y, z), start velocity (3), start acceleration (3), landing (x, y), landing
    z, apex z, start yaw, landing yaw, unused. The table is linear in them, so the map is built
    column by column from unit values.
    """
    cols = [_table_from_values(duration, np.eye(16)[j]).reshape(-1) for j in range(16)]
    out = np.stack(cols, axis=1)
    out.setflags(write=False)
    return out


def _make_swing(
    p0: np.ndarray,
    land_xy: np.ndarray,
    z1: float,
    apex: float,
    t0: float,
    dur: float,
    v0: np.ndarray,
    a0: np.ndarray,
    yaw0: float,
    yaw1: float,
    cruise: float = 0.0,
) -> SwingTrajectory:
    """Build the trajectory from validated values (no checks: internal fast path)."""
    values = np.array(
        [p0[0], p0[1], p0[2], v0[0], v0[1], v0[2], a0[0], a0[1], a0[2],
         land_xy[0], land_xy[1], z1, apex, yaw0, yaw1, 0.0]
    )  # fmt: skip
    landing3 = np.array([land_xy[0], land_xy[1], z1])
    if cruise > 0.0:
        table = _cruise_table(dur, values, cruise)
        breaks = _cruise_breaks(dur, cruise)
        return SwingTrajectory(t0, dur, p0, landing3, table, yaw1, breaks, cruise)
    table = (_table_map(dur) @ values).reshape(72, 2)
    return SwingTrajectory(t0, dur, p0, landing3, table, yaw1)
