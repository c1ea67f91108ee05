"""Terrain the planner does not know: plates, step-ups and step-downs, ramps (MuJoCo world geoms).

The ground is a height profile z(x) along the walking direction (the world x axis), 0 on the
floor plane, built from features in increasing x (``--terrain`` form, comma-separated):

* ``plate:H@X[+L]``  a plate of height H [m] over [X, X + L] (L default 0.5 m), then the level
  returns to what it was (a step-up followed by a step-down);
* ``step:H@X``       the level changes by H [m] at X and stays (H < 0: a step-down);
* ``ramp:A@X[+L]``   the level changes linearly over [X, X + L] (L default 1 m) with the slope
  angle A (``3deg`` or radians, e.g. ``0.05``; A < 0 descends) and stays.

Examples: ``plate:0.02@1.0``, ``step:0.02@1.0,step:-0.02@2.0``, ``ramp:3deg@1.0+1.0,ramp:-3deg@3.0+1.0``.
Ranges: |H| <= 0.2 m, |A| <= 15°, X in [0.1, 100] m, L in [0.05, 100] m, features not overlapping,
in increasing X, and the level never below the floor (z >= 0: a step-down follows a step-up).

:func:`add_terrain` adds the profile to a ``mujoco.MjSpec`` as boxes of the world body (a raised
flat part is a box from the floor to its top; a ramp a box tilted about y whose top face is the
slope, 5 cm thick; the end faces of a tilted box are perpendicular to the slope, which leaves
wedges of T sin A (2.6 mm at 3°) at its joints with the flat boxes), ``width`` [m] wide in y,
centred on y = 0, with the floor's contact class (contype, conaffinity), friction and solref, so
the robot's feet collide with them like with the floor. Being world geoms, a foot on them is not a
fall (:mod:`sim.monitor`: a fall is a robot geom other than the feet touching anything).
:func:`terrain_model` builds a robot's plant model with a terrain.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

__all__ = [
    "Terrain",
    "TerrainError",
    "TerrainFeature",
    "add_terrain",
    "parse_terrain",
    "terrain_model",
]

MAX_HEIGHT = 0.2  #: |H| of a plate or step [m]
MAX_ANGLE = math.radians(15.0)  #: |A| of a ramp [rad]
X_RANGE = (0.1, 100.0)  #: feature start X [m]
LENGTH_RANGE = (0.05, 100.0)  #: feature length L [m]
RAMP_THICKNESS = 0.05  #: thickness of a ramp's tilted box [m]
END = 100.0  #: x [m] where a raised level ends (far beyond any walk)


class TerrainError(ValueError):
    """A terrain text or parameter is malformed or out of range (the message names it)."""


@dataclass(frozen=True)
class TerrainFeature:
    """One feature: ``kind`` in {"plate", "step", "ramp"}; ``value`` H [m] or A [rad]; ``x`` X
    [m]; ``length`` L [m] (0 for a step)."""

    kind: str
    value: float
    x: float
    length: float

    @property
    def end(self) -> float:
        """x [m] where the feature ends."""
        return self.x + self.length


@dataclass(frozen=True)
class Segment:
    """A piece of the profile: z goes linearly from z0 to z1 over [x0, x1] [m]."""

    x0: float
    x1: float
    z0: float
    z1: float


class Terrain:
    """A height profile z(x) from features (module docstring); ``Terrain([])`` is flat."""

    def __init__(self, features: list[TerrainFeature], name: str = "terrain") -> None:
        self.features = tuple(features)
        self.name = name
        segments: list[Segment] = []
        level, x = 0.0, -END
        for f in self.features:
            if f.x < x - 1e-12:
                raise TerrainError(
                    f"{name}: the features must be in increasing x and not overlap ({f.kind} at "
                    f"{f.x:g} m starts before {x:g} m)"
                )
            segments.append(Segment(x, f.x, level, level))
            if f.kind == "plate":
                segments.append(Segment(f.x, f.end, level + f.value, level + f.value))
            elif f.kind == "step":
                level += f.value
            else:
                top = level + f.length * math.tan(f.value)
                segments.append(Segment(f.x, f.end, level, top))
                level = top
            if min(level, segments[-1].z0, segments[-1].z1) < -1e-12:
                raise TerrainError(
                    f"{name}: the ground must stay at or above the floor (z >= 0 m); {f.kind} at "
                    f"{f.x:g} m goes to {min(level, segments[-1].z1):.4g} m (step down after a step up)"
                )
            x = f.end
        segments.append(Segment(x, END, level, level))
        self.segments = tuple(s for s in segments if s.x1 - s.x0 > 1e-12)

    def height(self, x: float) -> float:
        """Ground height z [m] at x [m] (the top of the terrain, 0 on the floor)."""
        for s in self.segments:
            if s.x0 <= x <= s.x1:
                return s.z0 + (s.z1 - s.z0) * (x - s.x0) / (s.x1 - s.x0)
        return 0.0

    def __repr__(self) -> str:
        return f"Terrain({list(self.features)!r})"


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_FEATURE = re.compile(
    rf"^(plate|step|ramp):({_NUMBER})(deg)?@({_NUMBER})(?:\+({_NUMBER}))?$"
)  # fmt: skip


def parse_terrain(text: str, flag: str = "--terrain") -> Terrain:
    """The terrain of a ``--terrain`` text (module docstring); errors name ``flag``."""
    usage = (
        f"{flag}: expected comma-separated plate:H@X[+L], step:H@X or ramp:A[deg]@X[+L] "
        f"(H in [-{MAX_HEIGHT:g}, {MAX_HEIGHT:g}] m, A within ±15 deg, X in [{X_RANGE[0]:g}, "
        f"{X_RANGE[1]:g}] m, L in [{LENGTH_RANGE[0]:g}, {LENGTH_RANGE[1]:g}] m), e.g. plate:0.02@1.0"
    )
    if not isinstance(text, str) or not text.strip():
        raise TerrainError(f"{usage}; got {text!r}")
    features = []
    for item in text.replace(" ", "").split(","):
        m = _FEATURE.match(item)
        if m is None:
            raise TerrainError(f"{usage}; got {item!r}")
        kind, value, deg, x, length = m.groups()
        v, xs = float(value), float(x)
        if deg and kind != "ramp":
            raise TerrainError(f"{usage}; 'deg' is for ramps only, got {item!r}")
        if kind == "step" and length is not None:
            raise TerrainError(f"{usage}; a step has no length, got {item!r}")
        if kind == "ramp":
            v = math.radians(v) if deg else v
            if not abs(v) <= MAX_ANGLE:
                raise TerrainError(f"{usage}; ramp angle {math.degrees(v):g} deg in {item!r}")
        elif not abs(v) <= MAX_HEIGHT:
            raise TerrainError(f"{usage}; height {v:g} m in {item!r}")
        if not X_RANGE[0] <= xs <= X_RANGE[1]:
            raise TerrainError(f"{usage}; X = {xs:g} m in {item!r}")
        default = {"plate": 0.5, "step": 0.0, "ramp": 1.0}[kind]
        ln = default if length is None else float(length)
        if kind != "step" and not LENGTH_RANGE[0] <= ln <= LENGTH_RANGE[1]:
            raise TerrainError(f"{usage}; L = {ln:g} m in {item!r}")
        features.append(TerrainFeature(kind, v, xs, ln))
    try:
        return Terrain(features, flag)
    except TerrainError as exc:
        raise TerrainError(str(exc)) from None


def add_terrain(spec: mujoco.MjSpec, terrain: Terrain, width: float = 2.0) -> list[str]:
    """Add the terrain's boxes to ``spec``'s world body; returns their geom names (``terrain_k``).

    ``width`` [m] in (0, 100]. The contact class, friction and solref are the ``floor`` geom's
    (the default ones if the spec has no floor).
    """
    if not isinstance(terrain, Terrain):
        raise TerrainError(f"terrain: expected a sim.terrain.Terrain, got {terrain!r}")
    if not (isinstance(width, int | float) and 0.0 < width <= 100.0):
        raise TerrainError(f"width: must be in (0, 100] m, got {width!r}")
    floor = spec.geom("floor")
    names: list[str] = []
    for seg in terrain.segments:
        top = max(seg.z0, seg.z1)
        if top <= 1e-12:
            continue  # on the floor
        name = f"terrain_{len(names)}"
        geom = spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX)
        dx, dz = seg.x1 - seg.x0, seg.z1 - seg.z0
        if abs(dz) <= 1e-12:  # flat: from the floor to the level
            geom.size = np.array([0.5 * dx, 0.5 * width, 0.5 * seg.z0])
            geom.pos = np.array([0.5 * (seg.x0 + seg.x1), 0.0, 0.5 * seg.z0])
        else:  # tilted about y: the top face is the slope from (x0, z0) to (x1, z1)
            theta = math.atan2(dz, dx)
            half = 0.5 * math.hypot(dx, dz)
            t = RAMP_THICKNESS
            normal = np.array([-math.sin(theta), 0.0, math.cos(theta)])
            mid = np.array([0.5 * (seg.x0 + seg.x1), 0.0, 0.5 * (seg.z0 + seg.z1)])
            geom.size = np.array([half, 0.5 * width, 0.5 * t])
            geom.pos = mid - 0.5 * t * normal
            geom.quat = np.array([math.cos(-0.5 * theta), 0.0, math.sin(-0.5 * theta), 0.0])
        if floor is not None:
            geom.contype, geom.conaffinity = floor.contype, floor.conaffinity
            geom.friction = np.array(floor.friction)
            geom.solref = np.array(floor.solref)
            geom.condim = floor.condim
        geom.rgba = np.array([0.55, 0.6, 0.75, 1.0])
        names.append(name)
    return names


def terrain_model(terrain: Terrain, robot: str = "legs") -> mujoco.MjModel:
    """The plant model of ``robot`` (``"legs"`` or a name / file of :func:`sim.robots.get_robot`)
    with the terrain's geoms, and the robot's ``home`` keyframe (the robot stands at the origin,
    so the terrain should start beyond its feet, X >= 0.1 m)."""
    if robot == "legs":
        from sim.robot import model_path

        spec = mujoco.MjSpec.from_file(str(model_path()))
        add_terrain(spec, terrain)
        return spec.compile()
    from sim.robots import get_robot
    from sim.robots.mujoco_model import build_mujoco, build_spec

    desc = get_robot(robot)
    flat = build_mujoco(desc, desc.build_pinocchio())
    spec, _ = build_spec(desc)
    add_terrain(spec, terrain)
    key: Any = flat.key("home")
    spec.add_key(name="home", qpos=np.array(key.qpos), ctrl=np.array(key.ctrl))
    return spec.compile()
