"""Fall detection of a simulated walk: falls as typed causes, checked from outside the controller.

A fall ends the run as a result (its time and cause), never as an exception. Causes:

* ``BASE_HEIGHT``: the base origin below ``fall_base_height`` [m];
* ``LINK_CONTACT``: a geom other than the feet touches another geom (the ground, a plate, a ramp:
  anything), from MuJoCo's contact list every 5 ms;
* ``ZMP_OUTSIDE_SUPPORT``: the controller's filtered ZMP outside the support polygon for longer
  than ``zmp_grace_time`` [s];
* ``SIMULATION_UNSTABLE``: a non-finite state;
* ``CONTROLLER_ERROR``: the controller could not compute a command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import mujoco
import numpy as np

from sim.plant import MujocoPlant
from wbc_qp.walking import ControllerStatus

__all__ = ["Fall", "FallCause", "FallMonitor"]


class FallCause(str, Enum):
    """Why a walk ended in a fall (the value is the JSON string)."""

    BASE_HEIGHT = "base_height"
    LINK_CONTACT = "link_contact"
    ZMP_OUTSIDE_SUPPORT = "zmp_outside_support"
    SIMULATION_UNSTABLE = "simulation_unstable"
    CONTROLLER_ERROR = "controller_error"


@dataclass(frozen=True)
class Fall:
    """A fall: when [s], why, and a detail (the geom that touched, the controller's message)."""

    time: float
    cause: FallCause
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.cause.value}: {self.detail}" if self.detail else self.cause.value


class FallMonitor:
    """Checks a plant and a controller's status for falls, once per control tick.

    Args:
        plant: the simulated plant (ground truth).
        fall_base_height: [m].
        zmp_grace_time: [s].
        contact_check_every: ticks between two contact-list checks.
    """

    def __init__(
        self,
        plant: MujocoPlant,
        fall_base_height: float,
        zmp_grace_time: float,
        contact_check_every: int = 5,
    ) -> None:
        self.plant = plant
        self.fall_base_height = fall_base_height
        self.zmp_grace_time = zmp_grace_time
        self.contact_check_every = max(1, int(contact_check_every))
        m = plant.model
        self._allowed = np.zeros(m.ngeom, dtype=bool)
        self._allowed[plant.foot_geom] = True
        self._zmp_outside_since: float | None = None
        self._ticks = 0

    def before_tick(self) -> Fall | None:
        """Checks on the plant's state before the controller runs (finite, base, contacts)."""
        d = self.plant.data
        t = float(d.time)
        if not (math.isfinite(float(d.qpos.sum())) and math.isfinite(float(d.qvel.sum()))):
            return Fall(t, FallCause.SIMULATION_UNSTABLE, "non-finite state")
        if self.plant.base_height() < self.fall_base_height:
            return Fall(t, FallCause.BASE_HEIGHT)
        if self._ticks % self.contact_check_every == 0:
            other = self._link_contact()
            if other is not None:
                return Fall(t, FallCause.LINK_CONTACT, other)
        return None

    def _link_contact(self) -> str | None:
        """Name of a non-foot geom in contact with anything, or None."""
        d = self.plant.data
        if not d.ncon:
            return None
        geoms = d.contact.geom
        ok = self._allowed[geoms]
        # A contact is allowed when one side is a foot and the other is not part of the robot
        # (the ground or terrain: geoms of the world body).
        world = self.plant.model.geom_bodyid[geoms] == 0
        fine = (ok | world).all(axis=1) & (ok.any(axis=1))
        if fine.all():
            return None
        bad = geoms[~fine][0]
        m = self.plant.model
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or f"geom{g}" for g in bad]
        robot = [n for n, w in zip(names, m.geom_bodyid[bad] == 0, strict=True) if not w]
        return robot[0] if robot else names[0]

    def after_tick(self, status: ControllerStatus) -> Fall | None:
        """Check on the controller's tick: the filtered ZMP outside the support polygon."""
        self._ticks += 1
        if status.margin_filtered < 0.0:
            if self._zmp_outside_since is None:
                self._zmp_outside_since = status.t
            elif status.t - self._zmp_outside_since > self.zmp_grace_time:
                return Fall(status.t, FallCause.ZMP_OUTSIDE_SUPPORT)
        else:
            self._zmp_outside_since = None
        return None
