"""Sweep specifications: a TOML file naming the robot, the base walk and the axes to vary.

A specification (all keys optional except ``name``)::

    name = "push map"                 # a label of the rows
    description = "..."               # free text (not hashed)
    robot = "legs"                    # a name of sim.robots.get_robot or a description path
    [base]                            # WalkParameters overrides for every run
    steps = 4
    [push]                            # a push on the base in every run (sim.push.Push fields)
    duration = 0.1
    step = 2
    [perturb]                         # plant perturbations of every run (sim.sweep.perturb)
    damping_scale = 1.0
    [axes]                            # the grid: the Cartesian product of these, in this order
    "push.force" = { start = 0, stop = 300, step = 50 }   # inclusive grid
    "push.phase" = [0.0, 0.5]                              # a list
    period = { start = 0.8, stop = 1.2, num = 5 }          # num points, ends included
    [random]                          # seeded random samples, drawn jointly, for every grid cell
    count = 20
    seed = 1
    [random.axes]
    "perturb.mass_scale" = { uniform = [0.8, 1.2] }
    "perturb.sensor_delay" = { integers = [0, 5] }        # ends included
    "push.direction" = { choice = ["x", "-x", "y", "-y"] }

Axis keys: any :class:`sim.walk.WalkParameters` field (``period``, ``controller``, ``seed``,
``ft_force_noise``, ``robot``, ...); ``push.force|direction|duration|step|phase|support``;
``perturb.mass_scale|friction_scale|damping_scale|servo_kp_scale|sensor_delay|com_offset``, one
component ``perturb.com_offset.x|y|z`` [m] or one body ``perturb.body_mass_scale.BODY``. TOML's
unquoted dotted keys (``push.force = [...]``) are the same. The ground is the walk parameter
``terrain`` (a :mod:`sim.terrain` text such as ``"plate:0.02@1.0"``; ``""`` the flat floor), so a
terrain axis is a list of those texts (``sim/sweep/specs/terrain.toml``).

Every run is built and validated when the spec is loaded (walk parameters, push, perturbation
ranges), so a bad value is reported, naming its key (``axes.period[3]``) and the allowed range,
before anything runs. :meth:`SweepSpec.runs` gives the :class:`Run` list for
:func:`sim.sweep.runner.run_sweep`; :attr:`SweepSpec.hash` is the SHA-256 (16 hex digits) of the
normalised spec (its description aside), carried by every row.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import sys
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from sim.push import Push, PushError
from sim.sweep.errors import PerturbationError, SpecError
from sim.sweep.perturb import Perturbation
from sim.walk import WalkParameterError, WalkParameters, walk_parameters

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Run", "SweepSpec", "load_spec", "parse_spec", "run_key"]

WALK_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(WalkParameters))
PUSH_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Push))
PERTURB_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Perturbation))
TOP_KEYS = ("name", "description", "robot", "base", "push", "perturb", "axes", "random")
GRID_KEYS = frozenset({"start", "stop", "num", "step", "values"})
DISTRIBUTIONS = ("uniform", "integers", "choice")
MAX_RUNS = 100_000
COMPONENTS = {"x": 0, "y": 1, "z": 2}
_ERRORS = (WalkParameterError, PushError, PerturbationError, TypeError)


def _canonical(x: Any) -> str:
    return json.dumps(x, sort_keys=True, separators=(",", ":"), allow_nan=False)


def run_key(payload: dict[str, Any]) -> str:
    """16 hex digits of the SHA-256 of a run's canonical JSON (parameters, push, perturbation)."""
    return hashlib.sha256(_canonical(payload).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Run:
    """One walk of a sweep: the parameters, an optional push, the plant perturbation.

    ``axes`` (the grid values of the run), ``sample`` (its random draw, with its index) and
    ``labels`` (free, e.g. a benchmark's scenario name) are carried into its row; the run's
    :attr:`key` depends on what is simulated (and the sample index) only.
    """

    params: WalkParameters
    push: Push | None = None
    perturbation: Perturbation = field(default_factory=Perturbation)
    axes: dict[str, Any] = field(default_factory=dict)
    sample: dict[str, Any] | None = None
    labels: dict[str, Any] = field(default_factory=dict)
    index: int = 0

    def payload(self) -> dict[str, Any]:
        """What is simulated, JSON-ready."""
        push = None
        if self.push is not None:
            push = {k: getattr(self.push, k) for k in PUSH_FIELDS}
        return {
            "parameters": json.loads(json.dumps(self.params.to_dict())),
            "push": push,
            "perturbation": self.perturbation.to_dict(),
        }

    @property
    def key(self) -> str:
        """The run key: :func:`run_key` of :meth:`payload` and the sample's index (two draws
        of a random sample may give the same walk; they stay two runs)."""
        index = None if self.sample is None else self.sample.get("index")
        return run_key({**self.payload(), "sample": index})


def _table(data: dict[str, Any], key: str, where: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise SpecError(f"{where}{key}: must be a table, got {value!r}")
    return value


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _grid(key: str, spec: Any) -> list[Any]:
    """The values of one axis: a list, or a table {start, stop, num} / {start, stop, step}."""
    where = f"axes.{key}"
    if isinstance(spec, list):
        values = spec
    elif isinstance(spec, dict):
        extra = set(spec) - GRID_KEYS
        if extra:
            raise SpecError(
                f"{where}: unknown grid keys {sorted(extra)}; use start, stop and num or step"
            )
        if "values" in spec:
            if set(spec) != {"values"} or not isinstance(spec["values"], list):
                raise SpecError(f"{where}: 'values' must be a list and come alone")
            values = spec["values"]
        else:
            for k in ("start", "stop"):
                if not (_number(spec.get(k)) and math.isfinite(spec[k])):
                    raise SpecError(f"{where}.{k}: must be a finite number, got {spec.get(k)!r}")
            a, b = spec["start"], spec["stop"]
            if ("num" in spec) == ("step" in spec):
                raise SpecError(f"{where}: give exactly one of num (points) or step (spacing)")
            if "num" in spec:
                n = spec["num"]
                if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= 10_000:
                    raise SpecError(f"{where}.num: must be an integer in [1, 10000], got {n!r}")
                values = np.linspace(a, b, n).tolist() if n > 1 else [float(a)]
            else:
                h = spec["step"]
                if not (_number(h) and math.isfinite(h) and h > 0):
                    raise SpecError(f"{where}.step: must be a finite number > 0, got {h!r}")
                n = math.floor((b - a) / h + 1e-9) + 1
                if b < a or n > 10_000:
                    raise SpecError(
                        f"{where}: stop must be >= start and (stop - start) / step + 1 <= 10000 "
                        f"points, got start {a!r}, stop {b!r}, step {h!r}"
                    )
                ints = all(isinstance(v, int) for v in (a, b, h))
                values = [a + i * h if ints else float(round(a + i * h, 12)) for i in range(n)]
    else:
        raise SpecError(f"{where}: must be a list or a table {{start, stop, num|step}}, got {spec!r}")
    if not values:
        raise SpecError(f"{where}: must have at least one value")
    seen: list[str] = []
    for i, v in enumerate(values):
        c = _canonical(v)
        if c in seen:
            raise SpecError(f"{where}[{i}]: duplicate value {v!r} (each grid value must be unique)")
        seen.append(c)
    return list(values)


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{"push": {"force": ...}} -> {"push.force": ...} (TOML's unquoted dotted keys)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        head = name.split(".")[0]
        if (
            isinstance(v, dict)
            and head in ("push", "perturb")
            and not (set(v) & (GRID_KEYS | set(DISTRIBUTIONS)))
        ):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _check_key(key: str, where: str) -> None:
    parts = key.split(".")
    if parts[0] == "push" and len(parts) == 2 and parts[1] in PUSH_FIELDS:
        return
    if parts[0] == "perturb" and len(parts) >= 2 and parts[1] in PERTURB_FIELDS:
        if len(parts) == 2 and parts[1] != "body_mass_scale":
            return
        if len(parts) == 3 and parts[1] == "com_offset" and parts[2] in COMPONENTS:
            return
        if len(parts) == 3 and parts[1] == "body_mass_scale" and parts[2]:
            return
    if len(parts) == 1 and key in WALK_FIELDS:
        return
    raise SpecError(
        f"{where}{key}: unknown key; axes are walk parameters ({', '.join(WALK_FIELDS[:6])}, ... see "
        f"sim.walk.WalkParameters), push.{{{','.join(PUSH_FIELDS)}}} or "
        f"perturb.{{mass_scale,body_mass_scale.BODY,com_offset[.x|.y|.z],friction_scale,"
        f"damping_scale,servo_kp_scale,sensor_delay}}"
    )


def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


@dataclass(frozen=True)
class RandomAxes:
    """Seeded random samples: ``count`` joint draws of ``axes`` {key: (distribution, arguments)}."""

    count: int
    seed: int
    axes: dict[str, tuple[str, list[Any]]]

    def draw(self) -> list[dict[str, Any]]:
        """The samples in order. Each key draws from its own NumPy generator,
        ``default_rng([seed, crc32(key)])``, so raising ``count`` keeps the earlier samples (a
        re-run only runs the new ones) and adding or removing a key leaves the others' draws."""
        cols: dict[str, list[Any]] = {}
        for key, (dist, args) in self.axes.items():
            rng = np.random.default_rng([self.seed, zlib.crc32(key.encode())])
            if dist == "uniform":
                cols[key] = [float(x) for x in rng.uniform(args[0], args[1], self.count)]
            elif dist == "integers":
                cols[key] = [int(x) for x in rng.integers(args[0], args[1], self.count, endpoint=True)]
            else:
                idx = rng.integers(0, len(args), self.count)
                cols[key] = [args[int(i)] for i in idx]
        return [{k: cols[k][i] for k in self.axes} for i in range(self.count)]


def _random(data: dict[str, Any]) -> RandomAxes | None:
    if "random" not in data:
        return None
    r = _table(data, "random", "")
    extra = set(r) - {"count", "seed", "axes"}
    if extra:
        raise SpecError(f"random: unknown keys {sorted(extra)}; allowed: count, seed, axes")
    n = r.get("count")
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_RUNS:
        raise SpecError(f"random.count: must be an integer in [1, {MAX_RUNS}], got {n!r}")
    seed = r.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SpecError(f"random.seed: must be an integer >= 0, got {seed!r}")
    axes: dict[str, tuple[str, list[Any]]] = {}
    for key, spec in _flatten(_table(r, "axes", "random.")).items():
        where = f"random.axes.{key}"
        _check_key(key, "random.axes.")
        if not (isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in DISTRIBUTIONS):
            raise SpecError(
                f"{where}: must be one of {{uniform = [low, high]}}, {{integers = [low, high]}} "
                f"(ends included) or {{choice = [values]}}, got {spec!r}"
            )
        dist, args = next(iter(spec.items()))
        if not isinstance(args, list) or not args:
            raise SpecError(f"{where}.{dist}: must be a non-empty list, got {args!r}")
        if dist in ("uniform", "integers"):
            kind = int if dist == "integers" else (int, float)
            ok = len(args) == 2 and all(isinstance(a, kind) and not isinstance(a, bool) for a in args)
            if not ok or not all(math.isfinite(a) for a in args) or args[1] < args[0]:
                raise SpecError(
                    f"{where}.{dist}: must be [low, high] with low <= high "
                    f"({'integers' if dist == 'integers' else 'finite numbers'}), got {args!r}"
                )
        axes[key] = (dist, args)
    if not axes:
        raise SpecError("random.axes: must name at least one key")
    return RandomAxes(n, seed, axes)


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep (see the module docstring)."""

    name: str
    description: str
    robot: str
    base: dict[str, Any]
    push: dict[str, Any] | None
    perturb: dict[str, Any]
    axes: dict[str, list[Any]]
    random: RandomAxes | None
    origin: str = "<spec>"

    def normalised(self) -> dict[str, Any]:
        """The spec as hashed: everything but the description and the origin."""
        rnd = None
        if self.random is not None:
            rnd = {
                "count": self.random.count,
                "seed": self.random.seed,
                "axes": {k: {d: a} for k, (d, a) in self.random.axes.items()},
            }
        return {
            "name": self.name,
            "robot": self.robot,
            "base": self.base,
            "push": self.push,
            "perturb": self.perturb,
            "axes": self.axes,
            "random": rnd,
        }

    @property
    def hash(self) -> str:
        """16 hex digits of the SHA-256 of :meth:`normalised`."""
        return hashlib.sha256(_canonical(self.normalised()).encode()).hexdigest()[:16]

    @property
    def meta(self) -> dict[str, str]:
        """``{"name", "hash"}``, the ``spec`` field of the rows."""
        return {"name": self.name, "hash": self.hash}

    @property
    def size(self) -> int:
        """Number of runs."""
        n = math.prod(len(v) for v in self.axes.values())
        return n * (self.random.count if self.random is not None else 1)

    def runs(self) -> list[Run]:
        """Every run, in order (grid product, then the samples of each cell); validated."""
        samples: list[dict[str, Any] | None] = [None]
        if self.random is not None:
            samples = list(self.random.draw())
        out: list[Run] = []
        keys = list(self.axes)
        for cell in itertools.product(*(self.axes[k] for k in keys)):
            grid = dict(zip(keys, cell, strict=True))
            for i, sample in enumerate(samples):
                assignment = dict(grid)
                if sample is not None:
                    assignment.update(sample)
                run = self.build(assignment, f"run {len(out)} ({_describe(assignment)})")
                out.append(
                    Run(
                        run.params,
                        run.push,
                        run.perturbation,
                        grid,
                        None if sample is None else {"index": i, **sample},
                        {"spec": self.name},
                        len(out),
                    )
                )
        return out

    def build(self, assignment: dict[str, Any], where: str) -> Run:
        """The run of the base with ``assignment`` {axis key: value}; SpecError names ``where``."""
        walk = dict(self.base)
        push = None if self.push is None else dict(self.push)
        pert = copy.deepcopy(self.perturb)
        robot = self.robot
        for key, value in assignment.items():
            parts = key.split(".")
            if parts[0] == "push":
                push = {} if push is None else push
                push[parts[1]] = value
            elif parts[0] == "perturb":
                if parts[1] == "body_mass_scale":
                    pert.setdefault("body_mass_scale", {})[parts[2]] = value
                elif parts[1] == "com_offset" and len(parts) == 3:
                    c = list(pert.get("com_offset", [0.0, 0.0, 0.0]))
                    c[COMPONENTS[parts[2]]] = value
                    pert["com_offset"] = c
                else:
                    pert[parts[1]] = value
            elif key == "robot":
                robot = value
            else:
                walk[key] = value
        try:
            params = walk_parameters(robot, **{k: _tuples(v) for k, v in walk.items()})
            p = None
            if push is not None:
                if "force" not in push:
                    raise PushError("push.force is required when a push is given (N, in [0, 10000])")
                p = Push(**push)
                if p.step > params.steps:
                    raise PushError(
                        f"push.step must be in [1, {params.steps}] (the walk's steps), got {p.step}"
                    )
            perturbation = Perturbation(
                **{k: _tuples(v) if k == "com_offset" else v for k, v in pert.items()}
            )
        except _ERRORS as exc:
            raise SpecError(f"{where}: {exc}") from None
        except Exception as exc:  # a robot that cannot be loaded, ...
            raise SpecError(f"{where}: {type(exc).__name__}: {exc}") from None
        return Run(params, p, perturbation)


def _describe(assignment: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in assignment.items()) or "the base"


def parse_spec(data: dict[str, Any], origin: str = "<spec>") -> SweepSpec:
    """Validate a spec's dict (as TOML gives it) and every run it defines; raises SpecError."""
    if not isinstance(data, dict):
        raise SpecError(f"{origin}: a spec must be a table")
    extra = [k for k in data if k not in TOP_KEYS]
    if extra:
        raise SpecError(f"{extra[0]}: unknown top-level key; allowed: {', '.join(TOP_KEYS)}")
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise SpecError(f"name: must be a non-empty string, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise SpecError(f"description: must be a string, got {description!r}")
    robot = data.get("robot", "legs")
    if not isinstance(robot, str) or not robot:
        raise SpecError(f"robot: must be a robot name or a description path, got {robot!r}")
    base = _table(data, "base", "")
    for k in base:
        if k not in WALK_FIELDS or k == "robot":
            raise SpecError(
                f"base.{k}: unknown walk parameter (see sim.walk.WalkParameters; "
                "the robot is the top-level key 'robot')"
            )
    push = None
    if "push" in data:
        push = _table(data, "push", "")
        for k in push:
            if k not in PUSH_FIELDS:
                raise SpecError(f"push.{k}: unknown push field; allowed: {', '.join(PUSH_FIELDS)}")
    perturb = _table(data, "perturb", "")
    for k in perturb:
        if k not in PERTURB_FIELDS:
            raise SpecError(f"perturb.{k}: unknown perturbation; allowed: {', '.join(PERTURB_FIELDS)}")
    axes: dict[str, list[Any]] = {}
    for key, spec in _flatten(_table(data, "axes", "")).items():
        _check_key(key, "axes.")
        axes[key] = _grid(key, spec)
    rnd = _random(data)
    if rnd is not None:
        both = set(rnd.axes) & set(axes)
        if both:
            raise SpecError(f"random.axes.{sorted(both)[0]}: also a grid axis (axes.{sorted(both)[0]})")
    spec = SweepSpec(name.strip(), description, robot, base, push, perturb, axes, rnd, origin)
    if spec.size > MAX_RUNS:
        raise SpecError(f"axes: the spec defines {spec.size} runs; at most {MAX_RUNS}")
    # Each grid value with the first values of the other axes, so that an error names its axis
    # and index (spec.runs() then checks every combination).
    first = {k: v[0] for k, v in axes.items()}
    if rnd is not None:
        first.update(rnd.draw()[0])
    spec.build(first, "base")
    for key, values in axes.items():
        for i, v in enumerate(values):
            spec.build({**first, key: v}, f"axes.{key}[{i}]")
    return spec


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a TOML spec file; raises SpecError. (:meth:`SweepSpec.runs` validates
    the combinations of the axes.)"""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SpecError(f"SPEC {p}: cannot read ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"SPEC {p}: not valid TOML ({exc})") from None
    return parse_spec(data, str(p))
