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

_SUM = np.add.reduce  # (the ufunc's own reduce: ndarray.sum adds a Python-level wrapper)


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
        # Per geom: 1 a foot, 2 a geom of the world body (ground, terrain), 0 any other part of
        # the robot. A contact is allowed when the product of its two codes is 1 (foot on foot)
        # or 2 (foot on the world): one side a foot, the other not another part of the robot.
        code = np.where(m.geom_bodyid == 0, 2, 0)
        code[plant.foot_geom] = 1
        self._code: list[int] = code.tolist()
        self._data = plant.data
        self._base_z = (plant.data.xpos, plant.base_id)
        self._zmp_outside_since: float | None = None
        self._ticks = 0

    def before_tick(self) -> Fall | None:
        """Checks on the plant's state before the controller runs (finite, base, contacts)."""
        d = self._data
        if not (math.isfinite(float(_SUM(d.qpos))) and math.isfinite(float(_SUM(d.qvel)))):
            return Fall(float(d.time), FallCause.SIMULATION_UNSTABLE, "non-finite state")
        xpos, base = self._base_z
        if float(xpos[base, 2]) < self.fall_base_height:  # (MujocoPlant.base_height)
            return Fall(float(d.time), FallCause.BASE_HEIGHT)
        if self._ticks % self.contact_check_every == 0 and d.ncon and self._any_link_contact():
            other = self._link_contact()  # (names the geom)
            if other is not None:
                return Fall(float(d.time), FallCause.LINK_CONTACT, other)
        return None

    def _any_link_contact(self) -> bool:
        """Whether a contact of MuJoCo's list is not allowed (the test of :meth:`_link_contact`
        in plain integers, per contact: the product of its geoms' codes is 1 or 2)."""
        code = self._code
        for g1, g2 in self._data.contact.geom.tolist():
            if code[g1] * code[g2] not in (1, 2):
                return True
        return False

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
