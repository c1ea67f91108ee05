"""Foot force-torque sensing and the ZMP computed from it (thesis 2.1), as a real robot does.

Each foot carries a 6-axis force-torque sensor (MuJoCo ``force`` + ``torque`` sensors) at its
sole site, which lies in the sole plane.  MuJoCo reports the wrench that the sensor's body (the
sole, the child) exerts on its parent, in the site frame; the ground reaction wrench on the foot
is minus that reading (up to the 1 g sole body's weight), so in static stance the force reading
points down.  With the ground reaction force ``f`` and moment ``tau`` about the site, both in the
sole frame, and the site at height ``d`` above the sole plane, the foot's ZMP (centre of
pressure) in the sole plane is

    p_x = -(tau_y + d f_x) / f_z,        p_y = (tau_x - d f_y) / f_z,

the moment-free point of (2.1).  The combined ZMP of the double support is the normal-force
weighted mean of the feet in contact,

    p = (f_zL p_L + f_zR p_R) / (f_zL + f_zR),

which is (2.1) applied to the two feet's pressure distributions.  A foot is in contact when its
normal force exceeds ``contact_threshold``.  Everything is vectorised over the two feet (no
Python loop, no contact list): one sensordata gather, a few array operations.

The contact list of MuJoCo is deliberately not used here; tests use it as a reference only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

SIDES: tuple[str, str] = ("left", "right")


class SensorParameterError(ValueError):
    """A sensor parameter is out of its allowed range or the model lacks a sensor."""


@dataclass(frozen=True)
class FootSensorParams:
    """Parameters of the foot force-torque sensing.

    Attributes
    ----------
    contact_threshold:
        Normal force above which a foot counts as in contact [N], >= 0.
    force_noise_std:
        Standard deviation of the zero-mean Gaussian noise added to each force component [N], >= 0.
    torque_noise_std:
        Standard deviation of the noise added to each torque component [N m], >= 0.
    seed:
        Seed of the noise generator (``numpy.random.default_rng``); ``None`` draws fresh entropy.
    """

    contact_threshold: float = 10.0
    force_noise_std: float = 0.0
    torque_noise_std: float = 0.0
    seed: int | None = 0

    def __post_init__(self) -> None:
        for name in ("contact_threshold", "force_noise_std", "torque_noise_std"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise SensorParameterError(f"{name} must be finite and >= 0, got {value}")


class FootReading(NamedTuple):
    """One reading of both feet; arrays are indexed (left, right) along their first axis.

    Attributes
    ----------
    force:
        Ground reaction force on each foot, world frame [N], shape (2, 3).
    torque:
        Ground reaction moment about each sole site, world frame [N m], shape (2, 3).
    normal_force:
        Ground reaction force along each sole's normal [N], shape (2,).
    in_contact:
        ``normal_force > contact_threshold``, shape (2,).
    foot_zmp:
        Each foot's ZMP (CoP) in the world frame [m], shape (2, 3); for a foot not in contact
        it is the sole site's position (the ZMP is undefined there), so check ``in_contact``.
    zmp:
        Combined ZMP (2.1) in the world frame [m], shape (3,); if no foot is in contact it is the
        mean of the two sole sites and ``in_contact.any()`` is False.
    """

    force: np.ndarray
    torque: np.ndarray
    normal_force: np.ndarray
    in_contact: np.ndarray
    foot_zmp: np.ndarray
    zmp: np.ndarray


class FootForceTorque:
    """Reads the two feet's force-torque sensors of a MuJoCo model and computes ZMPs.

    The sensors are looked up by name once (``<side>_ft_force``, ``<side>_ft_torque`` at
    ``<side>_sole_site``); :meth:`read` then costs a few microseconds.  ``sensor_height`` [m] is
    the height ``d`` of each sole site above its foot's contact plane, taken at construction from
    the bottom face of the foot box geom ``<side>_foot`` (0 for the bundled model).
    """

    def __init__(self, model: mujoco.MjModel, params: FootSensorParams | None = None):
        self.params = params or FootSensorParams()
        adr: list[np.ndarray] = []
        sites: list[int] = []
        heights: list[float] = []
        for side in SIDES:
            site_name = f"{side}_sole_site"
            site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site_name)
            if site < 0:
                raise SensorParameterError(f"model: no site named {site_name!r}")
            for kind, sensor_type in (
                ("force", mujoco.mjtSensor.mjSENS_FORCE),
                ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
            ):
                name = f"{side}_ft_{kind}"
                sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
                if sid < 0:
                    raise SensorParameterError(f"model: no sensor named {name!r}")
                if model.sensor_type[sid] != sensor_type or model.sensor_objid[sid] != site:
                    raise SensorParameterError(f"model: sensor {name!r} is not a {kind} at {site_name}")
                start = int(model.sensor_adr[sid])
                adr.append(np.arange(start, start + 3))
            sites.append(site)
            heights.append(self._site_height(model, site, f"{side}_foot"))
        self._adr = np.concatenate(adr)  # left F, left T, right F, right T
        self._sites = np.asarray(sites, dtype=np.intp)
        # Contiguous indices gather as slices (views), which is cheaper than fancy indexing.
        self._adr_index: slice | np.ndarray = self._adr
        if np.array_equal(self._adr, np.arange(self._adr[0], self._adr[0] + 12)):
            self._adr_index = slice(int(self._adr[0]), int(self._adr[0]) + 12)
        self._site_index: slice | np.ndarray = self._sites
        if sites[1] == sites[0] + 1:
            self._site_index = slice(sites[0], sites[0] + 2)
        #: Height of each sole site above its contact plane [m], shape (2,).
        self.sensor_height = np.asarray(heights)
        self._rng = np.random.default_rng(self.params.seed)

    @staticmethod
    def _site_height(model: mujoco.MjModel, site: int, geom_name: str) -> float:
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, geom_name)
        if geom < 0 or model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_BOX:
            raise SensorParameterError(f"model: no foot box geom named {geom_name!r}")
        if model.geom_bodyid[geom] != model.site_bodyid[site]:
            raise SensorParameterError(f"model: {geom_name!r} is not on the sensor's body")
        if not (
            np.allclose(model.geom_quat[geom], [1, 0, 0, 0])
            and np.allclose(model.site_quat[site], [1, 0, 0, 0])
        ):
            raise SensorParameterError(f"model: {geom_name!r} and its sole site must be body-aligned")
        bottom = model.geom_pos[geom][2] - model.geom_size[geom][2]
        return float(model.site_pos[site][2] - bottom)

    def raw(self, data: mujoco.MjData, noise: bool = True) -> np.ndarray:
        """The sensors' readings as MuJoCo gives them: shape (2, 2, 3) = (side, force|torque, xyz).

        Site frame; the wrench the sole exerts on its parent [N, N m]; noise added if configured
        and ``noise`` (False: the exact reading, no draw from the noise generator).
        """
        values = data.sensordata[self._adr_index].reshape(2, 2, 3).copy()
        p = self.params
        if not noise:
            return values
        if p.force_noise_std > 0.0:
            values[:, 0, :] += self._rng.normal(0.0, p.force_noise_std, (2, 3))
        if p.torque_noise_std > 0.0:
            values[:, 1, :] += self._rng.normal(0.0, p.torque_noise_std, (2, 3))
        return values

    def ground_wrenches(self, data: mujoco.MjData, noise: bool = True) -> np.ndarray:
        """The ground's wrench on each foot, (2, 6) = (side, force xyz | moment xyz) in the site
        frame [N, N m]: minus :meth:`raw` (the same noise draws; -(r + n) = -r - n exactly)."""
        values = np.negative(data.sensordata[self._adr_index])  # a new array (12,)
        p = self.params
        if noise and (p.force_noise_std > 0.0 or p.torque_noise_std > 0.0):
            v = values.reshape(2, 2, 3)
            if p.force_noise_std > 0.0:
                v[:, 0, :] -= self._rng.normal(0.0, p.force_noise_std, (2, 3))
            if p.torque_noise_std > 0.0:
                v[:, 1, :] -= self._rng.normal(0.0, p.torque_noise_std, (2, 3))
        return values.reshape(2, 6)

    def read(self, data: mujoco.MjData) -> FootReading:
        """Ground reaction wrenches, contact flags, per-foot and combined ZMP (2.1).

        Needs the sensor stage of the current state (after ``mj_step`` or ``mj_forward``).
        """
        values = self.raw(data)
        # Columns per foot: ground reaction force, moment about the site, ZMP offset (sole frame).
        cols = np.empty((2, 3, 3))
        np.negative(values.transpose(0, 2, 1)[:, :, :2], out=cols[:, :, :2])
        f = cols[:, :, 0]
        t = cols[:, :, 1]
        fz = -values[:, 0, 2]
        contact = fz > self.params.contact_threshold
        # 1 / f_z in contact (f_z > threshold >= 0 there), else 0.
        inv = contact / np.maximum(fz, 1e-9)
        d = self.sensor_height
        cols[:, 0, 2] = -(t[:, 1] + d * f[:, 0]) * inv
        cols[:, 1, 2] = (t[:, 0] - d * f[:, 1]) * inv
        cols[:, 2, 2] = -d * contact
        world = np.matmul(data.site_xmat[self._site_index].reshape(2, 3, 3), cols)
        pos = data.site_xpos[self._site_index]
        force_w = world[:, :, 0]
        torque_w = world[:, :, 1]
        foot_zmp = pos + world[:, :, 2]
        weight = fz * contact
        total = float(weight.sum())
        zmp = weight @ foot_zmp / total if total > 0.0 else 0.5 * (pos[0] + pos[1])
        return FootReading(force_w, torque_w, fz, contact, foot_zmp, zmp)
