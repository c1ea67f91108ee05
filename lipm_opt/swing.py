"""Quintic swing-foot trajectory (4.3.1.2, tables 4.3 and 4.4).

x, y and yaw: one quintic over the swing [t_0, t_0 + T_sw], T_sw = T(1 - r), from the start
(position, velocity, acceleration) to the landing point (the planned ZMP at the end of the step)
with zero velocity and acceleration. z: two quintics, up to the apex z_land + h_sw at mid-swing
(zero velocity and acceleration there, table 4.4) and down to the landing height. After touchdown
the foot stays at the landing point. Coefficients come from the CasADi-derived quintic
(:func:`lipm_opt.splines.quintic_matrix`).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .errors import check_finite, check_range, check_times, check_vector, scalar_time
from .splines import quintic_matrix

__all__ = ["SwingTrajectory", "quintic_swing"]


class SwingTrajectory:
    """Swing foot position (x, y, z) and yaw over absolute time; hold the landing after touchdown.

    Internally a table of two columns (first and second half of the swing, each in its own local
    time) holding, for each power k = 0..5, the coefficients of 12 channels: (x, y, z, yaw) for
    the position, velocity and acceleration.
    """

    __slots__ = ("_cols", "_half", "_table", "duration", "landing", "landing_yaw", "start", "t0")

    def __init__(
        self,
        t0: float,
        duration: float,
        start: np.ndarray,
        landing: np.ndarray,
        table: np.ndarray,
        landing_yaw: float,
    ) -> None:
        self.t0 = t0
        self.duration = duration
        self.start = start
        self.landing = landing
        self.landing_yaw = landing_yaw
        self._table = table  # (72, 2)
        self._half = 0.5 * duration
        self._cols: list | None = None  # the table's coefficients as floats (scalar path)

    @property
    def touchdown(self) -> float:
        """Absolute touchdown time t_0 + T_sw [s]."""
        return self.t0 + self.duration

    def _channels(self, t: object) -> np.ndarray:
        """(12, N) values of (x, y, z, yaw) x (position, velocity, acceleration)."""
        half = self._half
        ts = scalar_time(t, self.t0)
        if ts is not None:
            s = min(max(ts - self.t0, 0.0), self.duration)
            piece = 1 if s > half else 0
            sl = s - half * piece
            tab = self._table[:, piece : piece + 1]
        else:
            tt = check_times(t, self.t0)
            s_arr = np.clip(tt - self.t0, 0.0, self.duration)
            idx = (s_arr > half).astype(np.intp)
            sl = s_arr - half * idx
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
        half = self._half
        s = min(max(ts - self.t0, 0.0), self.duration)
        piece = 1 if s > half else 0
        sl = s - half * piece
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
) -> SwingTrajectory:
    """Swing-foot trajectory of tables 4.3 and 4.4.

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

    return _make_swing(p0, land[:2], z1, apex, t0, dur, v0, a0, yaw0, yaw1)


@functools.lru_cache(maxsize=256)
def _swing_maps(duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maps from boundary values to coefficients, cached per swing duration [s].

    Returns (full, half, shift): ``full`` (3, 6, 6) gives the coefficients of (x, ẋ, ẍ) of the
    quintic over the whole swing, ``half`` the same over half of it, and ``shift`` (6, 6) re-expands
    a polynomial around s = D/2 (Taylor shift) for the second half.
    """
    deriv = np.zeros((6, 6))  # coefficients of the derivative: c'_k = (k + 1) c_{k+1}
    for k in range(5):
        deriv[k, k + 1] = k + 1.0
    chain = [np.eye(6), deriv, deriv @ deriv]
    full = np.stack([d @ quintic_matrix(duration) for d in chain])
    half = np.stack([d @ quintic_matrix(0.5 * duration) for d in chain])
    a = 0.5 * duration
    shift = np.zeros((6, 6))
    for k in range(6):
        for j in range(k, 6):
            shift[k, j] = math.comb(j, k) * a ** (j - k)
    return full, half, shift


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
    """(144, 16) linear map from the boundary values to the flattened table, per duration [s].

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
) -> SwingTrajectory:
    """Build the trajectory from validated values (no checks: internal fast path)."""
    values = np.array(
        [p0[0], p0[1], p0[2], v0[0], v0[1], v0[2], a0[0], a0[1], a0[2],
         land_xy[0], land_xy[1], z1, apex, yaw0, yaw1, 0.0]
    )  # fmt: skip
    table = (_table_map(dur) @ values).reshape(72, 2)
    landing3 = np.array([land_xy[0], land_xy[1], z1])
    return SwingTrajectory(t0, dur, p0, landing3, table, yaw1)
