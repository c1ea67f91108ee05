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

import mujoco
import numpy as np

from sim.plant import MujocoPlant, PlantError
from wbc_qp.walking import ControllerStatus, Phase

__all__ = ["LOG_COLUMNS", "LOG_COMPONENTS", "AnkleCop", "WalkRecorder", "log_csv"]

#: Columns of the log and their widths.
LOG_COLUMNS: dict[str, int] = {
    "t": 1, "phase": 1, "stance": 1, "com": 3, "com_ref": 3, "com_vel": 2, "com_vel_ref": 2,
    "zmp": 2, "zmp_raw": 2, "zmp_ref": 2, "swing": 3, "swing_ref": 3, "stance_foot": 3,
    "stance_yaw": 1, "feet": 6, "contact": 2, "margin": 1, "margin_filtered": 1, "base_z": 1,
    "normal_force": 2, "base_rpy": 3, "stance_tilt": 2, "cop": 4, "ankle_cop": 4,
}  # fmt: skip

#: The components of the wider columns, in order (the CSV header ``<column>_<component>``).
LOG_COMPONENTS: dict[str, tuple[str, ...]] = {
    "com": ("x", "y", "z"), "com_ref": ("x", "y", "z"), "com_vel": ("x", "y"),
    "com_vel_ref": ("x", "y"), "zmp": ("x", "y"), "zmp_raw": ("x", "y"), "zmp_ref": ("x", "y"),
    "swing": ("x", "y", "z"), "swing_ref": ("x", "y", "z"), "stance_foot": ("x", "y", "z"),
    "feet": ("left_x", "left_y", "left_z", "right_x", "right_y", "right_z"),
    "contact": ("left", "right"), "normal_force": ("left", "right"),
    "base_rpy": ("roll", "pitch", "yaw"), "stance_tilt": ("roll", "pitch"),
    "cop": ("left_x", "left_y", "right_x", "right_y"),
    "ankle_cop": ("left_x", "left_y", "right_x", "right_y"),
}  # fmt: skip

_SINGLE, _DOUBLE, _START = int(Phase.SINGLE), int(Phase.DOUBLE), int(Phase.START)


def _rpy(r: list[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad] of a row-major rotation matrix (9 floats, MuJoCo's ``xmat``),
    R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return math.atan2(r[7], r[8]), math.asin(max(-1.0, min(1.0, -r[6]))), math.atan2(r[3], r[0])


class AnkleCop:
    """Each foot's centre of pressure, measured and implied by its ankle torques (the log's
    ``cop`` and ``ankle_cop`` columns), in the sole frame on the contact plane [m].

    Measured: the contact wrench's CoP, ``c = (-(m_y + h f_x) / f_z, (m_x - h f_y) / f_z)`` for the
    ground's force f and moment m about the sole site, h the site's height above the contact
    plane (as :meth:`sim.sensors.FootForceTorque.read`).

    Implied: the foot below its two lowest hinge joints (ankle roll and pitch) in quasi-static
    balance. For each of the two joints (axis u through the anchor p, in the sole frame) the
    joint's generalized force tau (MuJoCo's ``qfrc_actuator + qfrc_passive``: the servo and its
    damping) plus the moments about u of the ground's force f at a CoP c on the contact plane,
    of its torsional moment n about the sole normal (the measured one) and of the weight G of
    the joint's subtree at its centre of mass r vanish::

        tau + u . ((c - p) x f + n e_z + (r - p) x G) = 0

    two equations affine in c = (c_x, c_y), solved exactly. While the sole rests flat the two
    CoPs agree to the foot's inertia (within 1.2 mm over a 4-step walk of the bundled legs in
    single support). When the ankle's torque asks more than the contact rectangle can react, the
    implied CoP leaves the rectangle while the measured one stays pinned at its edge, and the
    foot starts to roll about that edge (a -y push of 25 N s early in the legs' single support:
    8 mm beyond it at the onset); once the foot rotates, its acceleration breaks the balance above
    and the implied CoP only scatters about the edge. Beyond the thesis; a diagnostic only (the
    controller does not see it).
    """

    def __init__(self, plant: MujocoPlant, threshold: float) -> None:
        m = plant.model
        self.plant = plant
        self.threshold = float(threshold)
        self._sites = [int(i) for i in plant.sole_site]
        self._height = [float(h) for h in plant.sensors.sensor_height]
        # per foot: the two lowest hinge joints above the sole (joint id, dof, its body)
        self._joints: list[list[tuple[int, int, int]]] = []
        for site in self._sites:
            found: list[tuple[int, int, int]] = []
            body = int(m.site_bodyid[site])
            while body > 0 and len(found) < 2:
                start, num = int(m.body_jntadr[body]), int(m.body_jntnum[body])
                for j in range(start + num - 1, start - 1, -1):
                    if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and len(found) < 2:
                        found.append((j, int(m.jnt_dofadr[j]), body))
                body = int(m.body_parentid[body])
            if len(found) < 2:
                raise PlantError("model: a sole needs two hinge joints above it (ankle pitch, roll)")
            self._joints.append(found)
        self._gravity = np.array(m.opt.gravity, dtype=float)

    def read(self, w: np.ndarray) -> tuple[list[float], list[float]]:
        """(measured, implied): each (left x, left y, right x, right y) [m], sole frame, for the
        ground's wrenches ``w`` (2, 6) on the feet at the current state
        (:meth:`sim.sensors.FootForceTorque.ground_wrenches`); NaN for a foot whose normal force
        is at most the threshold [N] (or whose implied CoP is singular)."""
        d, m = self.plant.data, self.plant.model
        nan = math.nan
        meas: list[float] = []
        implied: list[float] = []
        for i, site in enumerate(self._sites):
            f, mo = w[i, 0:3], w[i, 3:6]
            fz = float(f[2])
            if fz <= self.threshold:
                meas += [nan, nan]
                implied += [nan, nan]
                continue
            h = self._height[i]
            cx = -(mo[1] + h * f[0]) / fz
            cy = (mo[0] - h * f[1]) / fz
            c = np.array([cx, cy, -h])
            n = float((mo - np.cross(c, f))[2])  # torsional moment about the normal at the CoP
            meas += [float(cx), float(cy)]
            rot = d.site_xmat[site].reshape(3, 3)
            o = d.site_xpos[site]
            rows, rhs = [], []
            for jnt, dof, body in self._joints[i]:
                u = rot.T @ d.xaxis[jnt]
                p = rot.T @ (d.xanchor[jnt] - o)
                r = rot.T @ (d.subtree_com[body] - o)
                g = rot.T @ (self._gravity * m.body_subtreemass[body])
                tau = float(d.qfrc_actuator[dof] + d.qfrc_passive[dof])
                # tau + u.((c - p) x f) + n u_z + u.((r - p) x g) = 0, c = (x, y, -h)
                ax = -u[1] * f[2] + u[2] * f[1]
                ay = u[0] * f[2] - u[2] * f[0]
                b = h * (u[0] * f[1] - u[1] * f[0]) - u @ np.cross(p, f) + n * u[2]
                b += u @ np.cross(r - p, g)
                rows.append((ax, ay))
                rhs.append(-tau - b)
            (a00, a01), (a10, a11) = rows
            det = a00 * a11 - a01 * a10
            if abs(det) <= 1e-9 * fz * fz:
                implied += [nan, nan]
                continue
            implied += [
                float((a11 * rhs[0] - a01 * rhs[1]) / det),
                float((-a10 * rhs[0] + a00 * rhs[1]) / det),
            ]
        return meas, implied


def log_csv(log: dict[str, np.ndarray]) -> str:
    """A walk's log (:meth:`WalkRecorder.log`, ``WalkReport.log``) as CSV text, one row per
    sample: ``t`` [s]; ``phase`` (:class:`wbc_qp.walking.Phase` value); ``stance`` (0 left,
    1 right); the CoM ``com_*`` and its reference ``com_ref_*`` (z: the height reference) [m],
    their horizontal velocities ``com_vel_*``, ``com_vel_ref_*`` [m/s] (the controller's
    kinematics); the filtered, raw force-torque and reference ZMP ``zmp_*``, ``zmp_raw_*``,
    ``zmp_ref_*`` [m]; the swing sole ``swing_*`` and its reference ``swing_ref_*``, the stance
    sole ``stance_foot_*`` [m] and its yaw ``stance_yaw`` [rad], both soles ``feet_*`` [m]
    (MuJoCo's sole sites); the feet in contact ``contact_left``, ``contact_right`` (0 / 1); the
    ZMP's support margins ``margin``, ``margin_filtered`` [m] (negative: outside); the base
    height ``base_z`` [m]; the ground's normal force on each sole ``normal_force_left``,
    ``normal_force_right`` [N] (the F/T sensors without their noise, along the sole normal); the
    base orientation ``base_rpy_roll``, ``base_rpy_pitch``, ``base_rpy_yaw`` [rad] (MuJoCo's
    base body, roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)); the stance sole's roll and
    pitch ``stance_tilt_roll``, ``stance_tilt_pitch`` [rad] (MuJoCo's site, the same convention;
    its yaw is ``stance_yaw``: a sole on a ramp up along x has pitch minus the slope, one rolling
    on its outer edge a roll); each foot's centre of pressure ``cop_<side>_x``, ``cop_<side>_y``
    [m] (the contact wrench's, in its sole frame: compare with the foot rectangle) and the one
    its ankle torques imply, ``ankle_cop_<side>_x``, ``ankle_cop_<side>_y`` [m] (:class:`AnkleCop`:
    equal to ``cop`` while the foot rests flat; outside the rectangle when the ankle asks more than
    the sole can react, as the foot starts to roll about its edge). A value that does not exist at
    a sample (the swing reference in double support, a margin with no foot loaded, the CoP of
    a foot that carries no load) is an empty field."""
    names: list[str] = []
    cols: list[np.ndarray] = []
    for key, width in LOG_COLUMNS.items():
        arr = np.asarray(log[key], dtype=float).reshape(-1, width)
        parts = LOG_COMPONENTS.get(key, ("",))
        names += [f"{key}_{c}" if c else key for c in parts]
        cols.append(arr)
    table = np.hstack(cols) if cols else np.zeros((0, 0))
    lines = [",".join(names)]
    for row in table.tolist():
        lines.append(",".join(f"{v:.9g}" if math.isfinite(v) else "" for v in row))
    return "\n".join(lines) + "\n"


class _Decimated:
    """Rows appended every ``interval``-th call; at ``capacity`` rows, every other row is dropped
    and the interval doubles (bounded memory, uniform spacing).

    The columns are views of one (rows, total width) matrix: a row is written by one assignment
    (:meth:`append`)."""

    def __init__(self, columns: dict[str, int], capacity: int, interval: int, rows: int) -> None:
        self.capacity = max(2, capacity)
        n = max(2, min(self.capacity, rows))
        self._columns = dict(columns)
        self._width = sum(columns.values())
        self._matrix = np.full((n, self._width), np.nan)
        self._views()
        self.n = 0
        self.interval = max(1, interval)
        self._calls = 0
        self._size = n  # rows allocated

    def _views(self) -> None:
        self.data: dict[str, np.ndarray] = {}
        c = 0
        for k, w in self._columns.items():
            self.data[k] = self._matrix[:, c : c + w]
            c += w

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
                w = np.full((grow, self._width), np.nan)
                w[:size] = self._matrix
                self._matrix = w
                self._views()
                self._size = grow
            else:
                half = self.n // 2
                v = self._matrix
                v[:half] = v[0 : 2 * half : 2]
                v[half:] = np.nan
                self.n = half
                self.interval *= 2
        i = self.n
        self.n += 1
        return i

    def append(self, values: list[float]) -> None:
        """Write the next row: all columns in order, flattened (``total width`` floats)."""
        i = self.row()  # (first: it may replace the matrix)
        self._matrix[i] = values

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
        # Tick times [ns] as a plain list (one append a tick), decimated like the log when full.
        self._ns: list[int] = []
        self._ns_capacity = max(2, max_tick_samples)
        self._ns_interval = 1
        self._ns_calls = 0
        self._cop = AnkleCop(plant, plant.sensors.params.contact_threshold)
        self._site_xpos = plant.data.site_xpos
        self._qpos = plant.data.qpos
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
        # (plain floats and local names: this runs every tick, beside the controller)
        calls = self._ns_calls
        self._ns_calls = calls + 1
        if calls % self._ns_interval == 0:
            ns = self._ns
            if len(ns) >= self._ns_capacity:  # full: every other sample, half the rate
                ns[:] = ns[0 : 2 * (len(ns) // 2) : 2]
                self._ns_interval *= 2
            ns.append(tick_ns)
        ph = status.phase
        i_st = 0 if status.stance == "left" else 1
        if ph == _SINGLE or ph == _DOUBLE:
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
            swing_ref = status.swing_ref
            if swing_ref is not None:
                sx, sy, sz = self._site_xpos[self._sites[1 - i_st]].tolist()
                wx, wy, wz = swing_ref.tolist()
                a[5] += (sx - wx) ** 2 + (sy - wy) ** 2 + (sz - wz) ** 2
                a[6] += 1
        if ph >= _START:
            c_left, c_right = status.contact.tolist()
            if c_left or c_right:  # no foot loaded: the ZMP is undefined (counted apart)
                m = status.margin
                if m < self.margin_min:
                    self.margin_min = m
                m = status.margin_filtered
                if m < self.margin_min_filtered:
                    self.margin_min_filtered = m
            else:
                self.no_contact_ticks += 1
        (bx, by, bz), (tx, ty, tz) = status.base_position.tolist(), self._qpos[0:3].tolist()
        err = math.sqrt((bx - tx) ** 2 + (by - ty) ** 2 + (bz - tz) ** 2)
        b = self._base_err
        b[0], b[1], b[2] = max(b[0], err), err, b[2] + err * err
        if self._log.due():
            self._record(status, i_st)
        self.ticks += 1

    def _record(self, st: ControllerStatus, i_st: int) -> None:
        """One log row, the columns of :data:`LOG_COLUMNS` in order (one assignment)."""
        d = self.plant.data
        sites = d.site_xpos[self.plant.sole_site].tolist()  # (left, right) xyz
        nan = math.nan
        xm = d.site_xmat[self.plant.sole_site[i_st]].tolist()
        c_left, c_right = st.contact.tolist()
        w = self.plant.sensors.ground_wrenches(d, noise=False)  # (no draw of the generator)
        s_roll, s_pitch, s_yaw = _rpy(xm)
        cop, ankle_cop = self._cop.read(w)
        self._log.append(
            [
                st.t, st.phase, i_st,
                *st.com.tolist(), *st.com_ref.tolist(), st.z_ref,
                *st.com_velocity[:2].tolist(), *st.com_velocity_ref.tolist(),
                *st.zmp_filtered.tolist(), *st.zmp_raw.tolist(), *st.zmp_ref.tolist(),
                *sites[1 - i_st],
                *(st.swing_ref.tolist() if st.swing_ref is not None else (nan, nan, nan)),
                *sites[i_st],
                s_yaw,
                *sites[0], *sites[1],
                float(c_left), float(c_right),
                st.margin, st.margin_filtered,
                self.plant.base_height(),
                float(w[0, 2]), float(w[1, 2]),
                *_rpy(d.xmat[self.plant.base_id].tolist()),
                s_roll, s_pitch,
                *cop, *ankle_cop,
            ]
        )  # fmt: skip

    def log(self) -> dict[str, np.ndarray]:
        """The recorded series (copies), rows every :attr:`log_interval` ticks."""
        return self._log.view()

    def metrics(self) -> dict[str, Any]:
        """RMS errors [m], margins [m], tick times [µs] and counts."""
        a = self._acc
        n = a[4]
        us = np.array(self._ns, dtype=float) / 1e3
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
