"""The base IMU of the plant: true readings from MuJoCo and a seeded noise/bias model.

:func:`true_imu_reading` reads an IMU site: its orientation (world from site) as a quaternion
``(w, x, y, z)`` and its angular velocity [rad/s] in the site frame (``mj_objectVelocity`` in
local coordinates). The bundled model's ``imu`` site sits at the base origin with the base's
axes, so these are the base orientation and the base-frame angular velocity that
:class:`wbc_qp.estimation.BaseStateEstimator` expects.

:class:`NoisyImu` applies :class:`ImuNoise` to true readings (pure numpy):

* orientation: ``q_meas = q_true ⊗ Exp(δθ)``, a body-frame rotation by ``δθ ~ N(0,
  orientation_std² I_3)`` [rad], drawn independently every reading (white: the error of an
  attitude filter's output, not a random walk);
* angular velocity: ``ω_meas = ω_true + b + n``, ``b`` the constant ``gyro_bias`` [rad/s] (3,),
  ``n ~ N(0, gyro_std² I_3)`` [rad/s] white.

Accelerometer and magnetometer are not modelled: the estimator uses the orientation output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

__all__ = ["ImuNoise", "ImuParameterError", "ImuReading", "NoisyImu", "true_imu_reading"]


class ImuParameterError(ValueError):
    """An IMU noise parameter is out of range, or the model lacks the IMU site."""


@dataclass(frozen=True)
class ImuNoise:
    """IMU noise and bias (module docstring).

    Attributes:
        orientation_std: standard deviation of each component of the orientation error's
            rotation vector [rad], in [0, 0.5].
        gyro_std: standard deviation of the gyro's white noise, each axis [rad/s], in [0, 10].
        gyro_bias: constant gyro bias [rad/s], base frame, (3,), each |b_i| <= 10.
        seed: seed of ``numpy.random.default_rng``; ``None`` draws fresh entropy.
    """

    orientation_std: float = 0.0
    gyro_std: float = 0.0
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int | None = 0

    def __post_init__(self) -> None:
        for name, hi, unit in (("orientation_std", 0.5, "rad"), ("gyro_std", 10.0, "rad/s")):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0.0 <= value <= hi):
                raise ImuParameterError(f"{name} must be in [0, {hi:g}] [{unit}], got {value!r}")
        bias = np.asarray(self.gyro_bias, dtype=float)
        if bias.shape != (3,) or not np.isfinite(bias).all() or np.abs(bias).max() > 10.0:
            raise ImuParameterError(
                f"gyro_bias must be 3 finite values in [-10, 10] [rad/s], got {self.gyro_bias!r}"
            )
        object.__setattr__(self, "gyro_bias", tuple(float(b) for b in bias))
        if self.seed is not None and (isinstance(self.seed, bool) or not isinstance(self.seed, int)):
            raise ImuParameterError(f"seed must be an int or None, got {self.seed!r}")

    @property
    def noiseless(self) -> bool:
        """True when readings pass through unchanged."""
        return self.orientation_std == 0.0 and self.gyro_std == 0.0 and not any(self.gyro_bias)


class ImuReading(NamedTuple):
    """One IMU reading: ``quaternion_wxyz`` (4,) world from IMU, ``gyro`` (3,) [rad/s] IMU frame."""

    quaternion_wxyz: np.ndarray
    gyro: np.ndarray


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of ``(w, x, y, z)`` quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _quat_exp(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of the rotation vector ``rotvec`` [rad]."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.array([1.0, 0.5 * rotvec[0], 0.5 * rotvec[1], 0.5 * rotvec[2]]) / math.sqrt(
            1.0 + 0.25 * float(rotvec @ rotvec)
        )
    half = 0.5 * angle
    return np.concatenate([[math.cos(half)], math.sin(half) / angle * rotvec])


class NoisyImu:
    """Applies :class:`ImuNoise` to true readings; one generator, seeded, per instance."""

    def __init__(self, noise: ImuNoise | None = None) -> None:
        self.noise = noise or ImuNoise()
        self._rng = np.random.default_rng(self.noise.seed)
        self._bias = np.asarray(self.noise.gyro_bias, dtype=float)

    def measure(self, quaternion_wxyz: np.ndarray, gyro: np.ndarray) -> ImuReading:
        """The measured reading of the true orientation ``(w, x, y, z)`` and gyro [rad/s]."""
        q = np.asarray(quaternion_wxyz, dtype=float)
        g = np.asarray(gyro, dtype=float)
        if q.shape != (4,) or not np.isfinite(q).all() or abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
            raise ImuParameterError(f"quaternion_wxyz must be a finite unit (4,) quaternion, got {q}")
        if g.shape != (3,) or not np.isfinite(g).all():
            raise ImuParameterError(f"gyro must be a finite (3,) vector [rad/s], got {g}")
        n = self.noise
        if n.orientation_std > 0.0:
            q = _quat_mul(q, _quat_exp(self._rng.normal(0.0, n.orientation_std, 3)))
            q /= np.linalg.norm(q)
        else:
            q = q.copy()
        g = g + self._bias
        if n.gyro_std > 0.0:
            g = g + self._rng.normal(0.0, n.gyro_std, 3)
        return ImuReading(q, g)


def true_imu_reading(model: mujoco.MjModel, data: mujoco.MjData, site: str = "imu") -> ImuReading:
    """The exact reading of the IMU ``site``: world-from-site ``(w, x, y, z)``, site-frame ω.

    Computed from ``data.qpos`` / ``data.qvel`` of the free joint of the site's body (the site
    must sit on the floating base), so that it belongs to the same instant as the joint readings:
    after ``mj_step`` the derived ``site_xmat`` and ``cvel`` still describe the state before the
    step. With ``q_b`` the free joint's quaternion and ``q_s`` the site's in its body,
    ``q = q_b ⊗ q_s`` and ``ω_site = R(q_s)^T ω_base`` (MuJoCo's ``qvel[3:6]`` is ω in the body
    frame). Raises :class:`ImuParameterError` when the site is missing or not on the free body.
    """
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise ImuParameterError(f"site: the model has no site named {site!r}")
    body = int(model.site_bodyid[sid])
    jnt = int(model.body_jntadr[body])
    if jnt < 0 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
        raise ImuParameterError(f"site: {site!r} must be on the body of the free joint (the base)")
    qa, da = int(model.jnt_qposadr[jnt]), int(model.jnt_dofadr[jnt])
    q_site = np.array(model.site_quat[sid], dtype=float)
    quat = _quat_mul(np.array(data.qpos[qa + 3 : qa + 7], dtype=float), q_site)
    quat /= np.linalg.norm(quat)
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, q_site)
    gyro = rot.reshape(3, 3).T @ np.array(data.qvel[da + 3 : da + 6], dtype=float)
    return ImuReading(quat, gyro)
