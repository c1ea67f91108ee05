"""Plant perturbations of a robustness study: edit the *simulated* plant, never the controller.

:func:`apply_perturbation` takes a freshly built :class:`sim.walk.WalkSimulation` (or the ``walk``
of a :class:`sim.push.PushSimulation`) and a :class:`Perturbation`, edits the MuJoCo model arrays
of its plant, recomputes MuJoCo's derived constants (``mj_setConst``, as a compiler would for the
edited model) and resets the plant to its ``home`` keyframe, all before the episode's first
measurement. The controller keeps the nominal Pinocchio model it was built with (its mass, its
servo stiffness for the load feed-forward, its foot rectangles): that is the point of the study.
The controller's initial measurement, taken when the simulation was built, is the ``home``
keyframe's joint and base state, which no perturbation below changes.

Perturbations (SI units; the neutral value leaves the model bit for bit unchanged):

``mass_scale`` s
    every body's mass and rotational inertia times s (radii of gyration kept), in [0.5, 2];
    the total mass (``mj_getTotalmass``) becomes s M.
``body_mass_scale`` {body: s}
    the same for named bodies (applied after ``mass_scale``), each s in [0.1, 10].
``com_offset`` (dx, dy, dz) [m]
    the base body's centre of mass moved in the base frame (``body_ipos``), each |.| <= 0.1 m;
    the whole-body CoM moves by R_base d m_base / M.
``friction_scale`` s
    the sliding friction of every geom times s, in [0.05, 5]. MuJoCo's contact friction is the
    element-wise maximum of the two geoms' (default ``condim``/priority), so every contact's
    sliding friction scales by s as well.
``damping_scale`` s
    the viscous damping of the actuated joints (``dof_damping`` except the free joint) times s,
    in [0, 10].
``servo_kp_scale`` s
    the position servos' stiffness kp times s (``actuator_gainprm[:, 0]``, ``biasprm[:, 1] = -kp``,
    and the plant's ``kp_nominal`` on which the controller's stiffness scales act), in [0.1, 10].
``sensor_delay`` d
    every sensor reading (joint encoders, IMU, F/T, the base state) given to the controller is the
    one of ``d`` control ticks earlier (the first reading until ``d`` ticks have passed); the
    measurement's time stamp stays the current one (the controller's clock is not delayed). An
    integer in [0, 100] ticks. The fall monitor and the recorder read the true state.

F/T and IMU *noise* are walk parameters already (``ft_force_noise``, ``ft_torque_noise``,
``imu_orientation_noise``, ``imu_gyro_noise``, ``imu_gyro_bias``, seeded by ``seed``): a sweep
varies them as walk parameters.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, field
from typing import Any

import mujoco
import numpy as np

from sim.sweep.errors import PerturbationError

__all__ = ["DelayedSensors", "Perturbation", "apply_perturbation"]

#: Perturbation fields, their allowed ranges and units (for messages and the spec's help).
RANGES: dict[str, tuple[float, float, str]] = {
    "mass_scale": (0.5, 2.0, ""),
    "body_mass_scale": (0.1, 10.0, ""),
    "com_offset": (-0.1, 0.1, "m"),
    "friction_scale": (0.05, 5.0, ""),
    "damping_scale": (0.0, 10.0, ""),
    "servo_kp_scale": (0.1, 10.0, ""),
    "sensor_delay": (0, 100, "control ticks"),
}


def _number(name: str, value: Any, key: str) -> float:
    lo, hi, unit = RANGES[key]
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    x = float(value) if ok else math.nan
    if not (math.isfinite(x) and lo <= x <= hi):
        u = f" {unit}" if unit else ""
        raise PerturbationError(f"{name} must be a finite number in [{lo:g}, {hi:g}]{u}, got {value!r}")
    return x


@dataclass(frozen=True)
class Perturbation:
    """Plant perturbations (see the module docstring); the defaults are the nominal plant."""

    mass_scale: float = 1.0
    body_mass_scale: dict[str, float] = field(default_factory=dict)
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction_scale: float = 1.0
    damping_scale: float = 1.0
    servo_kp_scale: float = 1.0
    sensor_delay: int = 0

    def __post_init__(self) -> None:
        for key in ("mass_scale", "friction_scale", "damping_scale", "servo_kp_scale"):
            object.__setattr__(self, key, _number(key, getattr(self, key), key))
        if not isinstance(self.body_mass_scale, dict):
            raise PerturbationError(
                f"body_mass_scale must be a table {{body name: scale}}, got {self.body_mass_scale!r}"
            )
        scales = {}
        for body, s in self.body_mass_scale.items():
            if not isinstance(body, str) or not body:
                raise PerturbationError(f"body_mass_scale: body names must be strings, got {body!r}")
            scales[body] = _number(f"body_mass_scale.{body}", s, "body_mass_scale")
        object.__setattr__(self, "body_mass_scale", dict(sorted(scales.items())))
        c = self.com_offset
        if not (isinstance(c, tuple | list) and len(c) == 3):
            raise PerturbationError(f"com_offset must be 3 numbers [m] (base frame), got {c!r}")
        object.__setattr__(
            self,
            "com_offset",
            tuple(_number(f"com_offset[{i}]", v, "com_offset") for i, v in enumerate(c)),
        )
        d = self.sensor_delay
        if not isinstance(d, int | np.integer) or isinstance(d, bool):
            raise PerturbationError(
                f"sensor_delay must be an integer in [0, 100] control ticks, got {d!r}"
            )
        object.__setattr__(self, "sensor_delay", int(_number("sensor_delay", d, "sensor_delay")))

    @property
    def nominal(self) -> bool:
        """True when nothing is perturbed."""
        return self == Perturbation()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        out = asdict(self)
        out["com_offset"] = list(self.com_offset)
        return out


class DelayedSensors:
    """The plant as the controller sees it with a sensor delay of ``ticks`` control ticks.

    Every attribute is the plant's, except :meth:`measure`, which returns the reading of ``ticks``
    calls earlier (the first reading while fewer calls have been made) with the current time
    stamp. One :meth:`measure` call per control tick (as :class:`sim.episode.Episode` does).
    """

    def __init__(self, plant: Any, ticks: int) -> None:
        self._plant = plant
        self.ticks = int(ticks)
        self._buffer: deque[Any] = deque(maxlen=self.ticks + 1)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._plant, name)

    def measure(self, noise: bool = True) -> Any:
        now = self._plant.measure(noise)
        self._buffer.append(now)
        old = self._buffer[0]
        return old if old is now else _restamp(old, now.t)


def _restamp(meas: Any, t: float) -> Any:
    from dataclasses import replace

    return replace(meas, t=t)


def _body_id(model: mujoco.MjModel, name: str) -> int:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if i <= 0:
        names = [model.body(b).name for b in range(1, model.nbody)]
        raise PerturbationError(f"body_mass_scale: no body named {name!r}; bodies are {names}")
    return i


def apply_perturbation(simulation: Any, perturbation: Perturbation) -> None:
    """Perturb the plant of ``simulation`` (a :class:`sim.walk.WalkSimulation` not yet run).

    Edits its MuJoCo model in place, calls ``mj_setConst`` and resets the plant to ``home``;
    with a sensor delay, the episode measures through :class:`DelayedSensors`. A nominal
    perturbation changes nothing. Raises :class:`PerturbationError` for an unknown body name.
    """
    p = perturbation
    if p.nominal:
        return
    plant = simulation.plant
    if simulation.episode.done or plant.time > 0.0:
        raise PerturbationError("apply_perturbation: the simulation has already run")
    m, d = plant.model, plant.data
    scale = np.full(m.nbody, p.mass_scale)
    scale[0] = 1.0
    for name, s in p.body_mass_scale.items():
        scale[_body_id(m, name)] *= s
    if not np.all(scale == 1.0):
        m.body_mass[:] *= scale
        m.body_inertia[:] *= scale[:, None]
    if any(p.com_offset):
        m.body_ipos[plant.base_id] += np.asarray(p.com_offset)
    if p.friction_scale != 1.0:
        m.geom_friction[:, 0] *= p.friction_scale
    if p.damping_scale != 1.0:
        free = [
            m.jnt_dofadr[j] + k
            for j in range(m.njnt)
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
            for k in range(6)
        ]
        mask = np.ones(m.nv, dtype=bool)
        mask[free] = False
        m.dof_damping[mask] *= p.damping_scale
    if p.servo_kp_scale != 1.0:
        plant.kp_nominal = plant.kp_nominal * p.servo_kp_scale
    mujoco.mj_setConst(m, d)
    plant.reset()  # home state, the (scaled) nominal stiffness, mj_forward on the edited model
    if p.sensor_delay > 0:
        simulation.episode.plant = DelayedSensors(plant, p.sensor_delay)
