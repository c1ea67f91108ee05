"""CoM/ZMP stabilizer (4.10, 4.11), ZMP low-pass (4.17) and stance-ankle compensator (4.14).

**Stabilizer, corrected sign.** With the errors of (4.11), e = ref - actual, the printed (4.10)
``ẋ_c = ẋ_ref - k_x e_xc + k_zx e_zx`` is unstable on the LIPM. The stable form (Choi et al. 2007,
the thesis' reference [19]) is::

    ẋ_c = ẋ_c,ref + k_x e_xc - k_zx e_zx,      k_x > k_zx > 0

(same in y). If the commanded CoM velocity is realised and the robot is an LIPM (ẍ = ω²(x - p)),
the CoM error obeys ``(k_z/ω²) ë + ė + (k_c - k_z) e = 0`` (printed sign: ``... - ė ...``), whose
roots :func:`lipm_error_poles` returns: -1.67 ± 21.9j in x for table 4.6 and ω² = g/0.59 m,
against +1.67 ± 21.9j as printed.

**ZMP low-pass.** (4.17) is the 2nd-order Butterworth ``scipy.signal.butter(2, 0.1)`` (5 Hz at
100 Hz, printed with s for z). :class:`ZmpLowPass` designs it at the control rate for a given cutoff
and order, in second-order sections (``butter(..., output="sos")``), and keeps the filter state
between ticks: the per-section direct form II transposed recursion of ``scipy.signal.sosfilt``.
The transfer-function form (one polynomial ratio, ``lfilter``) loses stability at high order (order
10 at 5 Hz / 1 kHz diverges); the sections are stable at every order 1 to 16.

**Stance-ankle compensator (4.14).** Adds to the stance ankle pitch/roll references the angles that
turn the stance sole back to horizontal (its normal along world z) with the shank where it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
import pinocchio as pin
import scipy.signal

from .configuration import Configuration
from .exceptions import WbcInputError, check_positive

MAX_GAIN = 1.0e4
"""Upper bound of every stabilizer gain [1/s] (table 4.6 uses 5 to 150)."""
MAX_ORDER = 16
"""Highest low-pass order (the sections are checked stable up to it)."""
MAX_CHANNELS = 64
"""Most signals one :class:`ZmpLowPass` filters."""
RATE_RANGE_HZ = (1.0, 1.0e6)
"""Allowed control rate of :class:`ZmpLowPass` [Hz]."""
MIN_CUTOFF_FRACTION = 1.0e-4
"""Lowest cutoff as a fraction of the rate: below it the DC gain of the sections drifts > 1e-9."""

_NDARRAY = np.ndarray
_F64 = np.dtype(np.float64)
_XY = (2,)


def _real(
    name: str,
    value: Any,
    low: float,
    high: float,
    unit: str,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as float if it is a real number (not bool, not str) in the interval, else raise."""
    lo_b, hi_b = "(" if low_open else "[", ")" if high_open else "]"
    allowed = f"a finite real number in {lo_b}{low:g}, {high:g}{hi_b} {unit}".rstrip()
    if isinstance(value, bool | np.bool_) or not isinstance(value, Real):
        raise WbcInputError(f"{name} must be {allowed}, got {value!r}")
    v = float(value)
    if not (
        math.isfinite(v)
        and (v > low if low_open else v >= low)
        and (v < high if high_open else v <= high)
    ):
        raise WbcInputError(f"{name} must be {allowed}, got {value!r}")
    return v


def _integer(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, Integral) or not low <= value <= high:
        raise WbcInputError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


def _vector(name: str, value: Any, size: int, what: str = "") -> np.ndarray:
    """``value`` as a finite float array of shape (size,); scalars and other shapes raise."""
    allowed = f"a finite {what}array of shape ({size},)"
    if isinstance(value, str | bytes):
        raise WbcInputError(f"{name} must be {allowed}, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise WbcInputError(f"{name} must be {allowed}, got {value!r}") from None
    if arr.shape != (size,) or not np.isfinite(arr).all():
        raise WbcInputError(f"{name} must be {allowed}, got shape {arr.shape}: {value!r}")
    return arr


def _xy(name: str, value: Any) -> np.ndarray:
    return _vector(name, value, 2, "(x, y) ")


@dataclass(frozen=True)
class StabilizerGains:
    """Stabilizer gains [1/s], table 4.6; each a real number in (0, 1e4] 1/s, and stability needs
    k_x > k_zx > 0 and k_y > k_zy > 0."""

    k_x: float = 150.0
    k_y: float = 100.0
    k_zx: float = 5.0
    k_zy: float = 10.0

    def __post_init__(self) -> None:
        for name in ("k_x", "k_y", "k_zx", "k_zy"):
            v = _real(name, getattr(self, name), 0.0, MAX_GAIN, "1/s", low_open=True)
            object.__setattr__(self, name, v)
        for c, z in (("k_x", "k_zx"), ("k_y", "k_zy")):
            kc, kz = getattr(self, c), getattr(self, z)
            if not kc > kz:
                raise WbcInputError(
                    f"stabilizer gains need {c} > {z} > 0 (finite) [1/s], got {c}={kc}, {z}={kz}"
                )


def lipm_error_poles(k_com: float, k_zmp: float, omega: float, as_printed: bool = False) -> np.ndarray:
    """Roots of the LIPM closed-loop CoM-error polynomial [1/s] (module docstring).

    Corrected: ``(k_z/ω²) s² + s + (k_c - k_z)``; printed (4.10): ``(k_z/ω²) s² - s + (k_c - k_z)``.
    """
    check_positive("omega", omega)
    return np.roots([k_zmp / omega**2, -1.0 if as_printed else 1.0, k_com - k_zmp])


class Stabilizer:
    """The CoM/ZMP stabilizer (4.10) with the corrected sign; output: CoM velocity command (x, y).

    Args:
        gains: table 4.6 by default.
        as_printed: use the printed (unstable) sign, for comparison only.
    """

    def __init__(self, gains: StabilizerGains | None = None, as_printed: bool = False) -> None:
        if gains is not None and not isinstance(gains, StabilizerGains):
            raise WbcInputError(f"gains must be a StabilizerGains or None, got {gains!r}")
        self.gains = gains or StabilizerGains()
        g = self.gains
        self._kc = np.array([g.k_x, g.k_y])
        self._kz = np.array([g.k_zx, g.k_zy])
        self._kc_f = (g.k_x, g.k_y)
        self._kz_f = (g.k_zx, g.k_zy)
        self._sign = -1.0 if as_printed else 1.0

    def command(
        self,
        com_ref: np.ndarray,
        com_velocity_ref: np.ndarray,
        zmp_ref: np.ndarray,
        com: np.ndarray,
        zmp: np.ndarray,
    ) -> np.ndarray:
        """``(ẋ_c, ẏ_c)`` [m/s] from references and measurements (x, y) [m], [m/s].

        Args:
            com_ref: replanned CoM position x_c,ref, y_c,ref [m].
            com_velocity_ref: replanned CoM velocity [m/s].
            zmp_ref: replanned ZMP [m].
            com: measured CoM [m].
            zmp: measured (filtered) ZMP [m].

        Each must be a finite array of shape (2,); scalars and other shapes raise
        :class:`WbcInputError` naming the argument, and so does a non-finite command (overflow).
        """
        if (
            type(com_ref) is _NDARRAY
            and type(com_velocity_ref) is _NDARRAY
            and type(zmp_ref) is _NDARRAY
            and type(com) is _NDARRAY
            and type(zmp) is _NDARRAY
            and com_ref.shape == com_velocity_ref.shape == zmp_ref.shape == _XY
            and com.shape == zmp.shape == _XY
            and com_ref.dtype == com_velocity_ref.dtype == zmp_ref.dtype == _F64
            and com.dtype == zmp.dtype == _F64
        ):
            # Fast path (every control tick): plain floats, the same arithmetic as below. A
            # non-finite input makes the command non-finite (every input enters with a nonzero
            # coefficient), which falls through to the checks below for their message.
            (rx, ry), (vx, vy), (px, py) = com_ref.tolist(), com_velocity_ref.tolist(), zmp_ref.tolist()
            (cx, cy), (zx, zy) = com.tolist(), zmp.tolist()
            (kx, ky), (kzx, kzy), sg = self._kc_f, self._kz_f, self._sign
            ox = vx + sg * (kx * (rx - cx) - kzx * (px - zx))
            oy = vy + sg * (ky * (ry - cy) - kzy * (py - zy))
            if math.isfinite(ox) and math.isfinite(oy):
                return np.array((ox, oy))
        return self._command_checked(com_ref, com_velocity_ref, zmp_ref, com, zmp)

    def command_xy(
        self,
        com_ref: tuple[float, float],
        com_velocity_ref: tuple[float, float],
        zmp_ref: tuple[float, float],
        com: tuple[float, float],
        zmp: tuple[float, float],
    ) -> tuple[float, float]:
        """:meth:`command` on plain floats (x, y) [m], [m/s]: the per-tick form, the same
        arithmetic; a non-finite input or command raises as :meth:`command` does."""
        (rx, ry), (vx, vy), (px, py), (cx, cy), (zx, zy) = (
            com_ref, com_velocity_ref, zmp_ref, com, zmp
        )  # fmt: skip
        (kx, ky), (kzx, kzy), sg = self._kc_f, self._kz_f, self._sign
        ox = vx + sg * (kx * (rx - cx) - kzx * (px - zx))
        oy = vy + sg * (ky * (ry - cy) - kzy * (py - zy))
        if math.isfinite(ox) and math.isfinite(oy):
            return ox, oy
        out = self._command_checked(
            *(np.array(a, dtype=float) for a in (com_ref, com_velocity_ref, zmp_ref, com, zmp))
        )
        return float(out[0]), float(out[1])  # (not reached: the checks raise)

    def _command_checked(
        self,
        com_ref: np.ndarray,
        com_velocity_ref: np.ndarray,
        zmp_ref: np.ndarray,
        com: np.ndarray,
        zmp: np.ndarray,
    ) -> np.ndarray:
        """:meth:`command` with its input checks (the slow path, and the error messages)."""
        com_ref = _xy("com_ref", com_ref)
        com_velocity_ref = _xy("com_velocity_ref", com_velocity_ref)
        zmp_ref = _xy("zmp_ref", zmp_ref)
        com = _xy("com", com)
        zmp = _xy("zmp", zmp)
        with np.errstate(over="ignore", invalid="ignore"):
            e_c = com_ref - com
            e_z = zmp_ref - zmp
            out = com_velocity_ref + self._sign * (self._kc * e_c - self._kz * e_z)
        if not np.all(np.isfinite(out)):
            raise WbcInputError(
                f"the stabilizer command overflowed ({out.tolist()} m/s): the inputs (com_ref, "
                "com_velocity_ref, zmp_ref, com, zmp) are too large"
            )
        return out

    def error_poles(self, omega: float) -> dict[str, np.ndarray]:
        """LIPM closed-loop error poles per axis [1/s]."""
        printed = self._sign < 0.0
        g = self.gains
        return {
            "x": lipm_error_poles(g.k_x, g.k_zx, omega, printed),
            "y": lipm_error_poles(g.k_y, g.k_zy, omega, printed),
        }


class ZmpLowPass:
    """Butterworth low-pass of the measured ZMP (4.17), with state, at the control rate.

    Second-order sections (``scipy.signal.butter(order, cutoff_hz, fs=rate_hz, output="sos")``),
    one direct form II transposed recursion per section per tick, as ``scipy.signal.sosfilt``.

    Args:
        cutoff_hz: cutoff frequency [Hz], in [1e-4 rate_hz, rate_hz/2).
        rate_hz: sampling (control) rate [Hz], in [1, 1e6].
        order: filter order, an integer in [1, 16] (2 in the thesis).
        channels: number of filtered signals, an integer in [1, 64] (2: ZMP x, y).

    Attributes:
        sos: (sections, 6) second-order sections, each (b0, b1, b2, 1, a1, a2).
        b, a: the same filter as one transfer function (numerator, denominator, a[0] = 1), for
            reference and comparison with (4.17) only: it is not what runs.
    """

    def __init__(
        self, cutoff_hz: float = 5.0, rate_hz: float = 1000.0, order: int = 2, channels: int = 2
    ) -> None:
        rate = _real("rate_hz", rate_hz, *RATE_RANGE_HZ, "Hz")
        fc = _real(
            "cutoff_hz",
            cutoff_hz,
            MIN_CUTOFF_FRACTION * rate,
            0.5 * rate,
            "Hz (rate_hz/2 excluded)",
            high_open=True,
        )
        order = _integer("order", order, 1, MAX_ORDER)
        channels = _integer("channels", channels, 1, MAX_CHANNELS)
        self.cutoff_hz, self.rate_hz, self.order, self.channels = fc, rate, order, channels
        self.sos: np.ndarray = scipy.signal.butter(order, fc, btype="low", fs=rate, output="sos")
        b, a = scipy.signal.sos2tf(self.sos)
        self.b: np.ndarray = b / a[0]
        self.a: np.ndarray = a / a[0]
        # Per section the recursion coefficients, and the state for a unit input at steady state.
        self._sections = [tuple(float(c) for c in sec) for sec in self.sos]
        self._zi_unit = scipy.signal.sosfilt_zi(self.sos)  # (sections, 2)
        self._z: list[list[list[float]]] | None = None

    def reset(self, value: np.ndarray) -> None:
        """Set the state to steady state at ``value`` (channels,): the output starts there."""
        v = _vector("value", value, self.channels)
        z = self._zi_unit[:, :, None] * v[None, None, :]  # (sections, 2, channels)
        # The state as plain floats, per section [z0 per channel, z1 per channel]: one tick is
        # a few dozen float operations (numpy's per-call cost dominates on 2 channels).
        self._z = [[z[k, 0].tolist(), z[k, 1].tolist()] for k in range(z.shape[0])]

    def update(self, x: np.ndarray) -> np.ndarray:
        """Filter one sample (channels,) and return the output (channels,).

        The first sample after construction initialises the state at steady state on itself.
        """
        if type(x) is _NDARRAY and x.dtype == _F64 and x.shape == (self.channels,):
            xs = x.tolist()
            if not all(map(math.isfinite, xs)):
                xs = _vector("x", x, self.channels).tolist()  # raises
        else:
            xs = _vector("x", x, self.channels).tolist()
        return np.array(self._step(xs))

    def update_xy(self, x: float, y: float) -> tuple[float, float]:
        """:meth:`update` of a two-channel filter on plain floats: the filtered (x, y)."""
        if self.channels != 2 or not (math.isfinite(x) and math.isfinite(y)):
            out = self.update(np.array((x, y), dtype=float))  # raises (bad input or channels)
            return float(out[0]), float(out[1])
        y0, y1 = self._step([x, y])
        return y0, y1

    def _step(self, xs: list[float]) -> tuple[float, ...]:
        """One sample of the recursion on checked plain floats (channels,)."""
        if self._z is None:
            self.reset(np.array(xs))
        z = self._z
        assert z is not None
        if len(z) == 1 and len(xs) == 2:  # one section, (x, y): the thesis' filter, unrolled
            (b0, b1, b2, _, a1, a2), ((z0, z1),) = self._sections[0], z
            u, v = xs
            y0 = b0 * u + z0[0]
            y1 = b0 * v + z0[1]
            z0[0] = b1 * u - a1 * y0 + z1[0]
            z0[1] = b1 * v - a1 * y1 + z1[1]
            z1[0] = b2 * u - a2 * y0
            z1[1] = b2 * v - a2 * y1
            return y0, y1
        out = []
        for c, y in enumerate(xs):
            for (b0, b1, b2, _, a1, a2), (z0, z1) in zip(self._sections, z, strict=True):
                u = y
                y = b0 * u + z0[c]
                z0[c] = b1 * u - a1 * y + z1[c]
                z1[c] = b2 * u - a2 * y
            out.append(y)
        return tuple(out)


class StanceAnkleCompensator:
    """(4.14): ankle pitch/roll corrections that bring the stance sole back to horizontal.

    For each leg the last two joints above the sole must be a pitch (y) then a roll (x) joint and
    the sole normal must be the roll joint's z axis (true for the bundled model). With the shank
    fixed, angles (a, b) with ``R_y(a) R_x(b) e_z = w``, ``w`` the world vertical seen from the ankle
    pitch joint's parent frame, make the sole normal vertical: ``a = atan2(w_x, w_z)``,
    ``b = -asin(w_y)``. The compensation is ``gain * (a - q_5, b - q_6)``.
    """

    def __init__(self, config: Configuration, gain: float = 1.0) -> None:
        g = check_positive("gain", gain)
        if g > 1.0:
            raise WbcInputError(f"gain must be in (0, 1], got {gain}")
        self.config, self.gain = config, g
        m = config.model
        # Per side: parent joint of the ankle pitch, its placement rotation, and the velocity /
        # configuration indices of the two ankle joints, cached for the per-tick call.
        self._joints: dict[str, tuple[np.ndarray, Any, int, int, int, int]] = {}
        data = m.createData()
        pin.framesForwardKinematics(m, data, pin.neutral(m))
        for side, fid in config.sole_frame.items():
            chain = [j for j in m.supports[m.frames[fid].parentJoint] if j > 1]
            j5, j6 = chain[-2], chain[-1]
            if m.joints[j5].shortname() != "JointModelRY" or m.joints[j6].shortname() != "JointModelRX":
                raise WbcInputError(
                    f"{side} leg must end with a pitch (RY) then a roll (RX) joint for (4.14)"
                )
            normal = (data.oMi[j6].rotation.T @ data.oMf[fid].rotation)[:, 2]
            if np.abs(normal - np.array([0.0, 0.0, 1.0])).max() > 1e-9:
                raise WbcInputError(
                    f"{side} sole normal must be the ankle roll joint's z axis for (4.14)"
                )
            self._joints[side] = (
                # the parent joint's world rotation: a view of the configuration's Pinocchio
                # data, which follows every evaluation (as Configuration's sole placements)
                config.data.oMi[int(m.parents[j5])].rotation,
                tuple(tuple(r) for r in np.array(m.jointPlacements[j5].rotation).tolist()),
                int(m.idx_vs[j5]) - 6,
                int(m.idx_vs[j6]) - 6,
                int(m.idx_qs[j5]),
                int(m.idx_qs[j6]),
            )

    def compensation(self, side: str) -> np.ndarray:
        """Increment (12,) [rad] to add to q_ref: nonzero at the ``side`` ankle pitch and roll."""
        out = np.zeros(self.config.nj)
        self.add_to(out, side)
        return out

    def add_to(
        self, q_ref: np.ndarray, side: str, normal: tuple[float, float, float] | None = None
    ) -> None:
        """Add :meth:`compensation` of ``side`` to ``q_ref`` (12,) [rad] in place (its two ankle
        entries only; plain floats, the per-tick form).

        ``normal``: the unit world direction the sole normal is brought to (the ground's normal
        under a foot on a slope; beyond the thesis); default the vertical of (4.14).
        """
        i5, d5, i6, d6 = self.increments(side, normal)
        q_ref[i5] += d5
        q_ref[i6] += d6

    def increments(
        self, side: str, normal: tuple[float, float, float] | None = None
    ) -> tuple[int, float, float, float]:
        """The two entries of :meth:`compensation` of ``side``: (index of the ankle pitch, its
        increment [rad], index of the ankle roll, its increment [rad]) (see :meth:`add_to`)."""
        try:
            rot, placement, i5, i6, iq5, iq6 = self._joints[side]
        except KeyError:
            raise WbcInputError(f"side must be 'left' or 'right', got {side!r}") from None
        # the target direction seen from the parent frame, n^T R_parent R_placement (for the
        # vertical: the last row of R_parent R_placement)
        if normal is None:
            r2x, r2y, r2z = rot[2].tolist()
        else:
            nx, ny, nz = normal
            (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = rot.tolist()
            r2x = nx * a00 + ny * a10 + nz * a20
            r2y = nx * a01 + ny * a11 + nz * a21
            r2z = nx * a02 + ny * a12 + nz * a22
        (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = placement
        wx = r2x * p00 + r2y * p10 + r2z * p20
        wy = r2x * p01 + r2y * p11 + r2z * p21
        wz = r2x * p02 + r2y * p12 + r2z * p22
        a = math.atan2(wx, wz)
        b = -math.asin(min(max(wy, -1.0), 1.0))
        q = self.config.q
        g = self.gain
        return i5, g * (a - q.item(iq5)), i6, g * (b - q.item(iq6))
