"""The robots the simulation knows: bundled descriptions and a user's own description file.

``get_robot("legs")`` / ``get_robot("talos")`` load a registered description (TOML files next to
this module); ``get_robot("path/to/mybot.toml")`` loads a user's (format:
:func:`wbc_qp.robot.load_description`).  ``build_mujoco(desc)`` makes the MuJoCo plant
(:mod:`sim.robots.mujoco_model`); ``desc.build_pinocchio()`` the controller's model.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from wbc_qp.robot import (
    ModelPackageMissingError,
    RobotDescription,
    RobotDescriptionError,
    load_description,
)

from .mujoco_model import build_mujoco

__all__ = [
    "ROBOTS",
    "RobotDescription",
    "RobotDescriptionError",
    "build_mujoco",
    "get_robot",
    "list_robots",
]

#: Registered robots: name -> (description file in this package, pip extra providing its model or None).
ROBOTS: dict[str, tuple[str, str | None]] = {
    "legs": ("legs.toml", None),
    "talos": ("talos.toml", "robots"),
}


def description_path(name: str) -> Path:
    """The installed description file of a registered robot."""
    if name not in ROBOTS:
        raise RobotDescriptionError(f"robot: unknown robot {name!r} (registered: {', '.join(ROBOTS)})")
    return Path(str(resources.files("sim.robots") / ROBOTS[name][0]))


def get_robot(name_or_path: str | Path) -> RobotDescription:
    """A registered robot by name, or a user's description from a path to its ``.toml`` file.

    A registered robot whose model comes from an optional package (Talos: example-robot-data)
    raises :class:`RobotDescriptionError` saying ``pip install -e ".[robots]"`` when it is missing.
    """
    text = str(name_or_path)
    if text in ROBOTS:
        extra = ROBOTS[text][1]
        try:
            return load_description(description_path(text))
        except ModelPackageMissingError as exc:
            hint = f'pip install -e ".[{extra}]"' if extra else f"pip install {exc.package}"
            raise RobotDescriptionError(
                f"robot {text!r} needs the package {exc.package!r}, which is not installed: {hint}"
            ) from exc
    path = Path(text)
    if path.suffix.lower() != ".toml" or not path.is_file():
        raise RobotDescriptionError(
            f"robot: {text!r} is neither a registered robot ({', '.join(ROBOTS)}) nor a path to a "
            f"description .toml file"
        )
    return load_description(path)


def list_robots() -> list[dict[str, object]]:
    """One row per registered robot: name, source, available, and why not or its derived numbers."""
    rows: list[dict[str, object]] = []
    for name in ROBOTS:
        row: dict[str, object] = {"name": name, "file": ROBOTS[name][0]}
        try:
            desc = get_robot(name)
        except RobotDescriptionError as exc:
            row.update(available=False, reason=str(exc))
        else:
            row.update(available=True, reason="", source=_source(desc), **desc.summary())
        rows.append(row)
    return rows


def _source(desc: RobotDescription) -> str:
    parts = Path(desc.model_file).parts
    if "example-robot-data" in parts:
        return "example-robot-data: " + Path(desc.model_file).name
    return "bundled: " + Path(desc.model_file).name
