"""Metrics and decimated logs of a walk, recorded from outside the controller (bounded memory).

:class:`WalkRecorder` watches each control tick: the controller's :class:`ControllerStatus` and
the plant's ground truth. It accumulates the RMS errors of the walk phases (single and double
support of the walking steps), the minimum ZMP margins, the tick times, and a log of series at
``log_rate``. Memory is bounded whatever the walk's length: when the log (or the tick-time
sample) is full, every other row is dropped and the interval doubles (the log stays uniform in
time, at a coarser rate; :attr:`WalkRecorder.log_interval` says which).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sim.plant import MujocoPlant
from wbc_qp.walking import ControllerStatus, Phase

__all__ = ["LOG_COLUMNS", "WalkRecorder"]

#: Columns of the log and their widths.
LOG_COLUMNS: dict[str, int] = {
    "t": 1, "phase": 1, "stance": 1, "com": 3, "com_ref": 3, "com_vel": 2, "com_vel_ref": 2,
    "zmp": 2, "zmp_raw": 2, "zmp_ref": 2, "swing": 3, "swing_ref": 3, "stance_foot": 3,
    "stance_yaw": 1, "feet": 6, "contact": 2, "margin": 1, "margin_filtered": 1, "base_z": 1,
}  # fmt: skip

_WALK = (int(Phase.SINGLE), int(Phase.DOUBLE))


class _Decimated:
    """Rows appended every ``interval``-th call; at ``capacity`` rows, every other row is dropped
    and the interval doubles (bounded memory, uniform spacing)."""

    def __init__(self, columns: dict[str, int], capacity: int, interval: int, rows: int) -> None:
        self.capacity = max(2, capacity)
        n = max(2, min(self.capacity, rows))
        self.data = {k: np.full((n, c), np.nan) for k, c in columns.items()}
        self.n = 0
        self.interval = max(1, interval)
        self._calls = 0
        self._size = n  # rows allocated

    def due(self) -> bool:
        """Whether this call records a row (advances the call counter)."""
        due = self._calls % self.interval == 0
        self._calls += 1
        return due

    def row(self) -> int:
        """Index of the next row (room made if needed)."""
        size = self._size
        if self.n >= size:
            if size < self.capacity:
                grow = min(self.capacity, 2 * size)
                for k, v in self.data.items():
                    w = np.full((grow, v.shape[1]), np.nan)
                    w[:size] = v
                    self.data[k] = w
                self._size = grow
            else:
                half = self.n // 2
                for v in self.data.values():
                    v[:half] = v[0 : 2 * half : 2]
                    v[half:] = np.nan
                self.n = half
                self.interval *= 2
        i = self.n
        self.n += 1
        return i

    def view(self) -> dict[str, np.ndarray]:
        return {k: v[: self.n].copy() for k, v in self.data.items()}


class WalkRecorder:
    """Accumulates a walk's metrics and log (see the module docstring).

    Args:
        plant: the plant (ground truth of the feet and the base).
        log_every: control ticks between two log rows.
        expected_ticks: control ticks the walk should take (first allocation only).
        max_log_rows: bound on the log's rows; max_tick_samples: bound on the tick-time sample.
    """

    def __init__(
        self,
        plant: MujocoPlant,
        log_every: int,
        expected_ticks: int,
        max_log_rows: int = 100_000,
        max_tick_samples: int = 200_000,
    ) -> None:
        self.plant = plant
        self._sites = [int(i) for i in plant.sole_site]
        self._log = _Decimated(LOG_COLUMNS, max_log_rows, log_every, expected_ticks // log_every + 2)
        self._ticks_ns = _Decimated({"ns": 1}, max_tick_samples, 1, expected_ticks + 2)
        self._acc = [0.0] * 7  # sums: com xy², com z², zmp f², zmp raw², n, swing², n_swing
        self.margin_min = math.inf
        self.margin_min_filtered = math.inf
        self.no_contact_ticks = 0
        self.ticks = 0
        self._base_err = [0.0, 0.0, 0.0]  # max, last, sum of squares (controller vs truth)

    @property
    def log_interval(self) -> int:
        """Control ticks between two rows of the log (grows when the log is decimated)."""
        return self._log.interval

    def tick(self, status: ControllerStatus, tick_ns: int) -> None:
        """Record one control tick (after the controller's update)."""
        tn = self._ticks_ns
        if tn.due():
            i = tn.row()
            tn.data["ns"][i, 0] = tick_ns
        ph = status.phase
        i_st = 0 if status.stance == "left" else 1
        if ph in _WALK:
            a = self._acc
            cx, cy, cz = status.com.tolist()
            rx, ry = status.com_ref.tolist()
            px, py = status.zmp_ref.tolist()
            fx, fy = status.zmp_filtered.tolist()
            zx, zy = status.zmp_raw.tolist()
            a[0] += (cx - rx) ** 2 + (cy - ry) ** 2
            a[1] += (cz - status.z_ref) ** 2
            a[2] += (fx - px) ** 2 + (fy - py) ** 2
            a[3] += (zx - px) ** 2 + (zy - py) ** 2
            a[4] += 1
            if status.swing_ref is not None:
                sx, sy, sz = self.plant.data.site_xpos[self._sites[1 - i_st]].tolist()
                wx, wy, wz = status.swing_ref.tolist()
                a[5] += (sx - wx) ** 2 + (sy - wy) ** 2 + (sz - wz) ** 2
                a[6] += 1
        if ph >= int(Phase.START):
            if status.contact.any():  # no foot loaded: the ZMP is undefined (counted apart)
                self.margin_min = min(self.margin_min, status.margin)
                self.margin_min_filtered = min(self.margin_min_filtered, status.margin_filtered)
            else:
                self.no_contact_ticks += 1
        (bx, by, bz), (tx, ty, tz) = status.base_position.tolist(), self.plant.data.qpos[0:3].tolist()
        err = math.sqrt((bx - tx) ** 2 + (by - ty) ** 2 + (bz - tz) ** 2)
        b = self._base_err
        b[0], b[1], b[2] = max(b[0], err), err, b[2] + err * err
        if self._log.due():
            self._record(status, i_st)
        self.ticks += 1

    def _record(self, st: ControllerStatus, i_st: int) -> None:
        lg = self._log.data
        i = self._log.row()
        lg = self._log.data
        d = self.plant.data
        sites = d.site_xpos[self.plant.sole_site]
        lg["t"][i, 0] = st.t
        lg["phase"][i, 0] = st.phase
        lg["stance"][i, 0] = i_st
        lg["com"][i] = st.com
        lg["com_ref"][i, :2] = st.com_ref
        lg["com_ref"][i, 2] = st.z_ref
        lg["com_vel"][i] = st.com_velocity[:2]
        lg["com_vel_ref"][i] = st.com_velocity_ref
        lg["zmp"][i] = st.zmp_filtered
        lg["zmp_raw"][i] = st.zmp_raw
        lg["zmp_ref"][i] = st.zmp_ref
        lg["swing"][i] = sites[1 - i_st]
        if st.swing_ref is not None:
            lg["swing_ref"][i] = st.swing_ref
        lg["stance_foot"][i] = sites[i_st]
        xm = d.site_xmat[self.plant.sole_site[i_st]]
        lg["stance_yaw"][i, 0] = math.atan2(xm[3], xm[0])
        lg["feet"][i] = sites.reshape(-1)
        lg["contact"][i] = st.contact
        lg["margin"][i, 0] = st.margin
        lg["margin_filtered"][i, 0] = st.margin_filtered
        lg["base_z"][i, 0] = self.plant.base_height()

    def log(self) -> dict[str, np.ndarray]:
        """The recorded series (copies), rows every :attr:`log_interval` ticks."""
        return self._log.view()

    def metrics(self) -> dict[str, Any]:
        """RMS errors [m], margins [m], tick times [µs] and counts."""
        a = self._acc
        n = a[4]
        us = self._ticks_ns.data["ns"][: self._ticks_ns.n, 0] / 1e3
        return {
            "com_rms_xy": math.sqrt(a[0] / n) if n else math.nan,
            "com_rms_z": math.sqrt(a[1] / n) if n else math.nan,
            "zmp_rms_xy": math.sqrt(a[2] / n) if n else math.nan,
            "zmp_rms_xy_raw": math.sqrt(a[3] / n) if n else math.nan,
            "zmp_margin_min": self.margin_min,
            "zmp_margin_min_filtered": self.margin_min_filtered,
            "no_contact_ticks": self.no_contact_ticks,
            "swing_rms": math.sqrt(a[5] / a[6]) if a[6] else math.nan,
            "tick_us_median": float(np.median(us)) if us.size else math.nan,
            "tick_us_p90": float(np.percentile(us, 90)) if us.size else math.nan,
            "ticks": int(self.ticks),
            "base_error_max": self._base_err[0],
            "base_error_final": self._base_err[1],
            "base_error_rms": math.sqrt(self._base_err[2] / self.ticks) if self.ticks else math.nan,
        }
