"""Load the bundled legs model into MuJoCo and Pinocchio from the package's installed files."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

MODEL_FILE = "legs.xml"


def model_path() -> Path:
    """Path of the bundled MJCF inside the installed ``sim`` package."""
    return Path(str(resources.files("sim") / "models" / MODEL_FILE))


def load_mujoco(path: Path | None = None) -> mujoco.MjModel:
    """The MuJoCo model of the legs (free base + 12 joints, 1 ms step)."""
    return mujoco.MjModel.from_xml_path(str(path or model_path()))


def load_pinocchio(path: Path | None = None) -> pin.Model:
    """The Pinocchio model built from the same MJCF (free flyer from the free joint)."""
    return pin.buildModelFromMJCF(str(path or model_path()))


def velocity_limits(path: Path | None = None) -> dict[str, float]:
    """Joint velocity limits [rad/s] by joint name, from the MJCF's ``velocity_limit:*`` numerics.

    MJCF has no velocity-limit attribute; the model keeps them as custom numerics, read here so
    that the controller and the simulation share one source.
    """
    root = ET.parse(path or model_path()).getroot()
    out: dict[str, float] = {}
    for num in root.iter("numeric"):
        name = num.get("name", "")
        if name.startswith("velocity_limit:"):
            out[name.split(":", 1)[1]] = float(num.get("data", "nan"))
    return out


def velocity_limit_vector(model: pin.Model, path: Path | None = None) -> np.ndarray:
    """Velocity limits [rad/s] in Pinocchio's joint-velocity order for the 12 actuated joints."""
    limits = velocity_limits(path)
    names = [model.names[j] for j in range(2, model.njoints)]
    return np.array([limits[n] for n in names])
