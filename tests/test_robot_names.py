"""Robot knowledge lives in the robot's description: no bundled-robot name in the library code.

The names of the bundled legs' joints, links and collision geoms (read from its MJCF) and its
model file may appear only in the bundled robot's own files: its description
(``sim/robots/legs.toml``), its model (``sim/models/legs.xml``), the generator of that model from
the thesis' appendix (``sim/model_data.py``) and the loader of that file (``sim/robot.py``). The
conventions every built model follows (``<side>_sole_site``, ``<side>_foot``, ``<side>_ft_force``,
``imu``, ``floor``) are the plant's, not a robot's, and are not checked.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OWN_FILES = {"sim/robots/legs.toml", "sim/models/legs.xml", "sim/model_data.py", "sim/robot.py"}
#: ``base`` (the bundled base body) is too common a word (a spec's base table, the base foot) to
#: grep; the base frame reaches the plant and the controller from the description.
CONVENTIONS = {"floor", "root", "imu", "base"}
#: Known exceptions, with their reasons: none (wbc_qp takes every frame name from its caller).
KNOWN: set[tuple[str, str]] = set()


def bundled_names() -> set[str]:
    tree = ET.parse(ROOT / "sim" / "models" / "legs.xml")
    names = {el.get("name", "") for tag in ("joint", "body", "geom") for el in tree.getroot().iter(tag)}
    names = {n for n in names if n and n not in CONVENTIONS and not n.endswith(("_foot", "_sole_site"))}
    return names | {"legs.xml"}


def test_the_bundled_model_has_names_to_look_for() -> None:
    names = bundled_names()
    assert {"left_hip_yaw", "right_ankle_roll", "left_knee_link", "legs.xml"} <= names


def test_no_bundled_robot_name_outside_its_own_files() -> None:
    pattern = re.compile(r"[\"']({})[\"']".format("|".join(map(re.escape, sorted(bundled_names())))))
    found = []
    for package in ("lipm_opt", "wbc_qp", "sim"):
        for f in sorted((ROOT / package).rglob("*.py")):
            rel = f.relative_to(ROOT).as_posix()
            if rel in OWN_FILES:
                continue
            for i, line in enumerate(f.read_text().splitlines(), 1):
                m = pattern.search(line)
                if m and (rel, m.group(1)) not in KNOWN:
                    found.append(f"{rel}:{i}: {m.group(1)}")
    assert found == []
