"""Robot description: everything robot-specific about a biped, in one typed, validated object.

A :class:`RobotDescription` names the model file (MJCF ``.xml`` or URDF ``.urdf`` + SRDF), the six
joints of each leg in kinematic order from the hip, the sole frames and foot contact rectangles,
the base frame, the home configuration, the joints to lock (the upper body) and where, the servo
gains, joint damping, armature and the velocity/effort limits.  Everything else is *derived* from
it and the model: the Pinocchio model (:meth:`RobotDescription.build_pinocchio`, a free flyer
reduced to the 12 leg joints by ``pin.buildReducedModel``), the home configuration with the soles
on the floor, the CoM height, sole spacing and base height at home, the leg length and the hip yaw
range.  The MuJoCo model is built from the same description by ``sim.robots.build_mujoco`` (this
module imports neither MuJoCo nor ``sim``).

A user writes the description as a small TOML file next to their model and loads it with
:func:`load_description`; the file format is documented there.  Units: SI (m, rad, kg, N m, s).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import math
import sys
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import WbcInputError
from .zmp_constraint import FootRectangle

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "SIDES",
    "ModelPackageMissingError",
    "RobotDescription",
    "RobotDescriptionError",
    "SoleFrame",
    "load_description",
    "resolve_model_reference",
]

#: The two legs, in the order of :attr:`RobotDescription.joint_names`.
SIDES: tuple[str, str] = ("left", "right")

#: Prefix of a packaged-file reference (``package://<name>/<path>``), see
#: :func:`resolve_model_reference`.
PACKAGE_PREFIX = "package://"

#: A joint axis whose component along a world axis exceeds this is "along" it [-].
_AXIS_ALIGNED = 0.9


class RobotDescriptionError(WbcInputError):
    """A robot description is invalid: the message names the file, the key and the allowed values."""


class ModelPackageMissingError(RobotDescriptionError):
    """A ``package://NAME/...`` reference names a package that is not installed.

    Attributes:
        package: the missing package's name (``NAME``).
    """

    def __init__(self, message: str, package: str):
        super().__init__(message)
        self.package = package


# --------------------------------------------------------------------------------------- files
def resolve_model_reference(ref: str | Path, base_dir: Path, key: str, source: str) -> tuple[Path, Path]:
    """Resolve a model file reference to ``(path, package_root)``.

    ``ref`` is either a path (absolute, or relative to ``base_dir``, the directory of the
    description file), or ``package://NAME/PATH``: ``PATH`` inside the installed Python package
    ``NAME`` (``importlib.resources``), or else inside the data directory ``share/NAME`` of the
    installed distribution ``NAME`` (the layout of ROS/cmeel wheels such as
    ``example-robot-data``).  ``package_root`` is the directory that contains ``NAME`` (usable as a
    URDF package directory, so that ``package://NAME/...`` mesh URIs resolve); for plain paths it is
    the file's directory.  Raises :class:`ModelPackageMissingError` when ``NAME`` is not installed
    and :class:`RobotDescriptionError` when the file does not exist.
    """
    text = str(ref)
    if text.startswith(PACKAGE_PREFIX):
        rest = text[len(PACKAGE_PREFIX) :]
        name, _, rel = rest.partition("/")
        if not name or not rel:
            raise RobotDescriptionError(
                f"{source}: {key} = {text!r}: a package reference is 'package://NAME/PATH'"
            )
        root = _package_root(name, rel, key, source)
        path = root / name / rel
    else:
        path = Path(text)
        if not path.is_absolute():
            path = base_dir / path
        root = path.parent
    path = path.resolve()
    if not path.is_file():
        raise RobotDescriptionError(f"{source}: {key} = {text!r}: no file at {path}")
    return path, root.resolve()


def _package_root(name: str, rel: str, key: str, source: str) -> Path:
    """The directory that contains the package directory ``name`` (see resolve_model_reference)."""
    if name.isidentifier():
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        if spec is not None and spec.submodule_search_locations:
            pkg_dir = Path(next(iter(spec.submodule_search_locations)))
            return pkg_dir.parent
    try:
        root = _distribution_share_root(name, rel)
    except importlib.metadata.PackageNotFoundError:
        raise ModelPackageMissingError(
            f"{source}: {key}: package {name!r} is not installed (needed for 'package://{name}/"
            f"{rel}'; install it with pip)",
            name,
        ) from None
    if root is None:
        raise RobotDescriptionError(
            f"{source}: {key}: the installed distribution {name!r} has no file share/{name}/{rel}"
        )
    return root


@lru_cache(maxsize=32)
def _distribution_share_root(name: str, rel: str) -> Path | None:
    """The directory holding ``NAME/REL`` under the data directory ``share`` of the installed
    distribution ``name``, or None when it has no such file; raises
    ``importlib.metadata.PackageNotFoundError`` (not cached) when it is not installed.

    Cached: listing a data distribution's files (thousands of mesh files) costs tens of ms, and
    a sweep loads its robot's description once per run."""
    dist = importlib.metadata.distribution(name)
    suffix = f"share/{name}/{rel}"
    for file in dist.files or ():
        if file.as_posix().endswith(suffix):
            located = Path(str(dist.locate_file(file)))
            return Path(str(located)[: -len(f"{name}/{rel}")])
    return None


def _load_full_model(path: Path, source: str) -> pin.Model:
    """The model file in Pinocchio with a free-flyer root (MJCF: its free joint; URDF: added);
    a new copy per call, parsed once per file version (:func:`_parsed_model`)."""
    try:
        st = path.stat()
        model = _parsed_model(str(path.resolve()), st.st_mtime_ns, st.st_size).copy()
    except Exception as exc:  # Pinocchio raises plain exceptions for unreadable files
        raise RobotDescriptionError(f"{source}: model: Pinocchio cannot read {path}: {exc}") from exc
    if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
        raise RobotDescriptionError(
            f"{source}: model: {path.name} must have one floating base (MJCF: a free joint on the "
            f"base body; URDF: a root link, the free flyer is added)"
        )
    return model


@lru_cache(maxsize=8)
def _parsed_model(path: str, mtime_ns: int, size: int) -> pin.Model:
    """Pinocchio's parse of the model file ``path`` (an absolute path), cached by the file's
    modification time and size so that an edited file is read again (callers copy it). A
    description load reads its model twice (the defaults, then the validation) and a sweep loads
    the description once per run."""
    del mtime_ns, size  # (the cache key only)
    if path.lower().endswith(".xml"):
        return pin.buildModelFromMJCF(path)
    return pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())


# ------------------------------------------------------------------------------------ types
@dataclass(frozen=True)
class SoleFrame:
    """A sole frame: an existing model frame ``name``, or a new frame ``offset`` from ``parent``.

    ``offset`` is ``(x, y, z, roll, pitch, yaw)`` [m, rad] of the new frame in the parent frame
    (URDF convention, R = Rz(yaw) Ry(pitch) Rx(roll)).  The sole frame's z axis is the sole's
    outward normal (up when the foot is flat) and its origin lies in the sole plane, so that the
    ZMP (thesis 2.1) computed in it needs no height correction.
    """

    name: str | None = None
    parent: str | None = None
    offset: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if (self.name is None) == (self.parent is None):
            raise RobotDescriptionError(
                f"SoleFrame: give either name (an existing frame) or parent + offset, got "
                f"name={self.name!r}, parent={self.parent!r}"
            )
        if self.parent is not None:
            if self.offset is None or len(self.offset) != 6:
                raise RobotDescriptionError(
                    f"SoleFrame: offset must be 6 numbers (x y z [m], roll pitch yaw [rad]), "
                    f"got {self.offset!r}"
                )
            if not all(math.isfinite(float(v)) for v in self.offset):
                raise RobotDescriptionError(f"SoleFrame: offset must be finite, got {self.offset!r}")
        elif self.offset is not None:
            raise RobotDescriptionError("SoleFrame: offset is only allowed together with parent")

    def placement(self) -> pin.SE3:
        """The offset as an SE3 (identity for an existing frame)."""
        if self.offset is None:
            return pin.SE3.Identity()
        x, y, z, r, p, yw = (float(v) for v in self.offset)
        return pin.SE3(pin.rpy.rpyToMatrix(r, p, yw), np.array([x, y, z]))


@dataclass(frozen=True)
class RobotDescription:
    """A biped's description (see the module docstring); validated against its model on creation.

    Fields (SI units):
        name: short name of the robot.
        model_file: the MJCF (``.xml``) or URDF (``.urdf``) file.
        srdf_file: SRDF file (URDF robots; named home states), or None.
        package_dirs: directories containing the URDF's ``package://`` packages (meshes).
        legs: ``"left"``/``"right"`` -> the 6 joint names, in kinematic order from the hip.
        soles: side -> :class:`SoleFrame`.
        feet: side -> contact rectangle in the sole frame [m].
        base_frame: the frame of the floating base body (carried by the free flyer).
        home: every 1-dof model joint -> its home value [rad or m].
        locked: every non-leg joint -> the value it is welded at [rad or m].
        servo_kp: leg joint -> position servo stiffness [N m/rad].
        joint_damping: leg joint -> viscous damping [N m s/rad].
        armature: leg joint -> rotor inertia added to the joint [kg m^2].
        velocity_limits: leg joint -> [rad/s]; effort_limits: leg joint -> [N m].
        walk: robot-tuned defaults of ``sim.walk.WalkParameters`` fields (validated by sim).
        simulation: plant settings (validated by the MuJoCo builder).
        source: the description file, for messages (None when built in Python).
    """

    name: str
    model_file: Path
    srdf_file: Path | None
    package_dirs: tuple[Path, ...]
    legs: dict[str, tuple[str, ...]]
    soles: dict[str, SoleFrame]
    feet: dict[str, FootRectangle]
    base_frame: str
    home: dict[str, float]
    locked: dict[str, float]
    servo_kp: dict[str, float]
    joint_damping: dict[str, float]
    armature: dict[str, float]
    velocity_limits: dict[str, float]
    effort_limits: dict[str, float]
    walk: dict[str, Any] = field(default_factory=dict)
    simulation: dict[str, Any] = field(default_factory=dict)
    source: Path | None = None

    # ----------------------------------------------------------------------- validation
    def __post_init__(self) -> None:
        src = self._src
        if not isinstance(self.name, str) or not self.name:
            raise RobotDescriptionError(f"{src}: name must be a non-empty string, got {self.name!r}")
        suffix = Path(self.model_file).suffix.lower()
        if suffix not in (".xml", ".urdf"):
            raise RobotDescriptionError(
                f"{src}: model: file {Path(self.model_file).name!r} must be .xml (MJCF) or .urdf"
            )
        if not Path(self.model_file).is_file():
            raise RobotDescriptionError(f"{src}: model: no file at {self.model_file}")
        if self.srdf_file is not None and not Path(self.srdf_file).is_file():
            raise RobotDescriptionError(f"{src}: srdf: no file at {self.srdf_file}")
        model = self._full_model
        model_name = Path(self.model_file).name
        for group, keys in (("legs", self.legs), ("soles", self.soles), ("feet", self.feet)):
            if set(keys) != set(SIDES):
                raise RobotDescriptionError(
                    f"{src}: {group}: needs exactly the keys 'left' and 'right', got {sorted(keys)}"
                )
        seen: set[str] = set()
        for side in SIDES:
            names = self.legs[side]
            if len(names) != 6:
                raise RobotDescriptionError(
                    f"{src}: legs.{side}: needs 6 joint names (hip to ankle), got {len(names)}"
                )
            previous = None
            for k, joint in enumerate(names):
                key = f"legs.{side}[{k}]"
                if not isinstance(joint, str) or not model.existJointName(joint):
                    raise RobotDescriptionError(
                        f"{src}: {key}: joint {joint!r} is not in {model_name} (1-dof joints: "
                        f"{', '.join(self._one_dof_joints)})"
                    )
                if joint in seen:
                    raise RobotDescriptionError(f"{src}: {key}: joint {joint!r} is listed twice")
                seen.add(joint)
                jid = model.getJointId(joint)
                if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
                    raise RobotDescriptionError(f"{src}: {key}: joint {joint!r} is not a 1-dof joint")
                if previous is not None and previous not in self._ancestors(jid):
                    raise RobotDescriptionError(
                        f"{src}: {key}: joint {joint!r} is not below {model.names[previous]!r} "
                        f"(legs.{side} must list the joints in kinematic order from the hip)"
                    )
                previous = jid
            self._check_sole(side)
            if not isinstance(self.feet[side], FootRectangle):
                raise RobotDescriptionError(f"{src}: feet.{side}: must be a FootRectangle")
        if not model.existFrame(self.base_frame):
            raise RobotDescriptionError(
                f"{src}: base_frame: frame {self.base_frame!r} is not in {model_name}"
            )
        base_parent = model.frames[model.getFrameId(self.base_frame)].parentJoint
        if base_parent != 1:
            raise RobotDescriptionError(
                f"{src}: base_frame: frame {self.base_frame!r} is not on the floating base (it "
                f"moves with joint {model.names[base_parent]!r})"
            )
        all_joints = set(self._one_dof_joints)
        if set(self.home) != all_joints:
            missing = sorted(all_joints - set(self.home))
            extra = sorted(set(self.home) - all_joints)
            raise RobotDescriptionError(
                f"{src}: home: needs a value for every joint of {model_name}; missing {missing}, "
                f"unknown {extra}"
            )
        non_leg = all_joints - set(self.joint_names)
        if set(self.locked) != non_leg:
            raise RobotDescriptionError(
                f"{src}: locked: must hold exactly the non-leg joints; missing "
                f"{sorted(non_leg - set(self.locked))}, not allowed {sorted(set(self.locked) - non_leg)}"
            )
        for key, values in (("home", self.home), ("locked", self.locked)):
            for joint, value in values.items():
                self._check_in_range(f"{key}.{joint}", joint, value)
        for key, values, strict, unit in (
            ("servo.kp", self.servo_kp, True, "N m/rad"),
            ("servo.damping", self.joint_damping, False, "N m s/rad"),
            ("servo.armature", self.armature, False, "kg m^2"),
            ("limits.velocity", self.velocity_limits, True, "rad/s"),
            ("limits.effort", self.effort_limits, True, "N m"),
        ):
            if set(values) != set(self.joint_names):
                raise RobotDescriptionError(
                    f"{src}: {key}: needs a value per leg joint; missing "
                    f"{sorted(set(self.joint_names) - set(values))}, unknown "
                    f"{sorted(set(values) - set(self.joint_names))}"
                )
            for joint, value in values.items():
                finite = isinstance(value, (int, float)) and math.isfinite(value)
                if not finite or (value <= 0.0 if strict else value < 0.0):
                    raise RobotDescriptionError(
                        f"{src}: {key}.{joint}: must be finite and {'> 0' if strict else '>= 0'} "
                        f"[{unit}], got {value!r}"
                    )
        for key in ("walk", "simulation"):
            if not isinstance(getattr(self, key), dict):
                raise RobotDescriptionError(f"{src}: {key}: must be a table (dict)")

    @property
    def _src(self) -> str:
        return str(self.source.name) if self.source is not None else f"robot {self.name!r}"

    def _ancestors(self, jid: int) -> set[int]:
        out: set[int] = set()
        model = self._full_model
        j = model.parents[jid]
        while j > 0:
            out.add(j)
            j = model.parents[j]
        return out

    def _check_sole(self, side: str) -> None:
        src, model = self._src, self._full_model
        sole = self.soles[side]
        if not isinstance(sole, SoleFrame):
            raise RobotDescriptionError(f"{src}: soles.{side}: must be a SoleFrame")
        frame = sole.name if sole.name is not None else sole.parent
        key = f"soles.{side}.name" if sole.name is not None else f"soles.{side}.parent"
        if not model.existFrame(frame):
            raise RobotDescriptionError(
                f"{src}: {key}: frame {frame!r} is not in {Path(self.model_file).name}"
            )
        last = model.getJointId(self.legs[side][5])
        parent = model.frames[model.getFrameId(frame)].parentJoint
        if parent != last:
            raise RobotDescriptionError(
                f"{src}: {key}: frame {frame!r} moves with joint {model.names[parent]!r}, not with "
                f"the leg's last joint {self.legs[side][5]!r}"
            )
        if sole.name is None and model.existFrame(self._sole_frame_name(side)):
            raise RobotDescriptionError(
                f"{src}: soles.{side}: the new frame's name {self._sole_frame_name(side)!r} is "
                f"already a frame of the model; use soles.{side}.name = it instead"
            )

    def _check_in_range(self, key: str, joint: str, value: float) -> None:
        model = self._full_model
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise RobotDescriptionError(f"{self._src}: {key}: must be a finite number, got {value!r}")
        idx = model.joints[model.getJointId(joint)].idx_q
        lo, hi = float(model.lowerPositionLimit[idx]), float(model.upperPositionLimit[idx])
        tol = 1e-9
        if not lo - tol <= value <= hi + tol:
            raise RobotDescriptionError(
                f"{self._src}: {key}: {value!r} is outside the joint range [{lo:.6g}, {hi:.6g}] "
                f"[rad or m] of {joint!r}"
            )

    # ---------------------------------------------------------------------- full model
    @cached_property
    def _full_model(self) -> pin.Model:
        """The model file in Pinocchio with a free-flyer root (every joint, nothing locked)."""
        return _load_full_model(Path(self.model_file), self._src)

    @cached_property
    def _one_dof_joints(self) -> tuple[str, ...]:
        model = self._full_model
        return tuple(model.names[j] for j in range(2, model.njoints) if model.joints[j].nq == 1)

    @property
    def root_joint_name(self) -> str:
        """Name of the free-flyer root joint (as in the MJCF; Pinocchio's ``root_joint`` for URDF)."""
        return str(self._full_model.names[1])

    # ------------------------------------------------------------------------- derived
    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 12 leg joints: the left leg, then the right leg, each in the description's order."""
        return (*self.legs["left"], *self.legs["right"])

    def _sole_frame_name(self, side: str) -> str:
        return f"{side}_sole_site"

    @property
    def pin_sole_frames(self) -> dict[str, str]:
        """Side -> name of the sole frame in :meth:`build_pinocchio`'s model.

        An existing frame keeps its name; a parent + offset sole is the new frame
        ``"{side}_sole_site"`` (the name of the MuJoCo site at the sole).
        """
        return {side: (self.soles[side].name or self._sole_frame_name(side)) for side in SIDES}

    def build_pinocchio(self) -> pin.Model:
        """The Pinocchio model of the legs: free flyer + the 12 leg joints (a new copy per call).

        The non-leg joints are locked at :attr:`locked` by ``pin.buildReducedModel``; the sole
        frames are present under :attr:`pin_sole_frames`; ``armature``, ``damping``,
        ``effortLimit`` [N m] and ``velocityLimit`` [rad/s] of the leg joints are the
        description's (the free flyer's limits stay as Pinocchio sets them).  The joint order is
        Pinocchio's; map joints by name.
        """
        return self._reduced_model.copy()

    @cached_property
    def _reduced_model(self) -> pin.Model:
        full = self._full_model
        q_ref = pin.neutral(full)
        for joint, value in self.locked.items():
            q_ref[full.joints[full.getJointId(joint)].idx_q] = value
        lock_ids = sorted(full.getJointId(j) for j in self.locked)
        model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full.copy()
        for side in SIDES:
            sole = self.soles[side]
            if sole.name is None:
                parent_id = model.getFrameId(sole.parent)
                parent = model.frames[parent_id]
                model.addFrame(
                    pin.Frame(
                        self._sole_frame_name(side),
                        parent.parentJoint,
                        parent_id,
                        parent.placement * sole.placement(),
                        pin.FrameType.OP_FRAME,
                    )
                )
        effort = np.array(model.effortLimit, dtype=float)
        velocity = np.array(model.velocityLimit, dtype=float)
        armature = np.array(model.armature, dtype=float)
        damping = np.array(model.damping, dtype=float)
        for joint in self.joint_names:
            idx = model.joints[model.getJointId(joint)].idx_v
            effort[idx] = self.effort_limits[joint]
            velocity[idx] = self.velocity_limits[joint]
            armature[idx] = self.armature[joint]
            damping[idx] = self.joint_damping[joint]
        model.effortLimit = effort
        model.velocityLimit = velocity
        model.armature = armature
        model.damping = damping
        return model

    def home_configuration(self, model: pin.Model | None = None) -> np.ndarray:
        """Home configuration ``q`` [nq] of ``model`` (default: :meth:`build_pinocchio`'s).

        The leg joints are at :attr:`home`; the base is placed so that the *mean sole frame* (the
        rotation halfway between the two sole rotations, the position midway between the two sole
        origins) is the world frame: the soles are level (exactly, when they are parallel at home,
        as for both bundled robots), their midpoint at x = y = z = 0 and the mean sole heading is
        +x.  For the bundled legs this is the ``home`` keyframe of ``legs.xml`` (soles flat at
        z = 0, the sole frames' midpoint at the origin).
        """
        if model is None:
            model = self._reduced_model
        q = pin.neutral(model)
        for joint in self.joint_names:
            q[model.joints[model.getJointId(joint)].idx_q] = self.home[joint]
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        frames = self.pin_sole_frames
        ml = data.oMf[model.getFrameId(frames["left"])]
        mr = data.oMf[model.getFrameId(frames["right"])]
        # Base at the identity: ml, mr are the sole placements in the base frame.
        r_mean = ml.rotation @ pin.exp3(0.5 * pin.log3(ml.rotation.T @ mr.rotation))
        r_base = r_mean.T
        p_mid = 0.5 * (ml.translation + mr.translation)
        q[0:3] = -r_base @ p_mid
        q[3:7] = pin.Quaternion(r_base).coeffs()  # x y z w
        return q

    @cached_property
    def _home_kinematics(self) -> dict[str, Any]:
        model = self._reduced_model
        data = model.createData()
        q = self.home_configuration(model)
        pin.framesForwardKinematics(model, data, q)
        com = pin.centerOfMass(model, data, q)
        frames = self.pin_sole_frames
        left = data.oMf[model.getFrameId(frames["left"])].translation.copy()
        right = data.oMf[model.getFrameId(frames["right"])].translation.copy()
        base = data.oMf[model.getFrameId(self.base_frame)].translation.copy()
        return {"q": q, "com": com, "left": left, "right": right, "base_position": base}

    @property
    def com_height(self) -> float:
        """CoM height above the soles' mean plane at home [m] (the LIPM's z_c, thesis 2.4)."""
        return float(self._home_kinematics["com"][2])

    @property
    def sole_spacing(self) -> float:
        """Lateral distance between the two sole origins at home [m]."""
        hk = self._home_kinematics
        return float(abs(hk["left"][1] - hk["right"][1]))

    @property
    def base_height(self) -> float:
        """Height of the base frame's origin above the soles at home [m]."""
        return float(self._home_kinematics["base_position"][2])

    @property
    def mass(self) -> float:
        """Total mass of the reduced model [kg] (the locked upper body included)."""
        return float(pin.computeTotalMass(self._reduced_model))

    @cached_property
    def _zero_axes(self) -> dict[str, np.ndarray]:
        """Leg joint axes in the base frame at the zero configuration."""
        model = self._reduced_model
        data = model.createData()
        q = pin.neutral(model)
        pin.computeJointJacobians(model, data, q)
        out = {}
        for joint in self.joint_names:
            jid = model.getJointId(joint)
            jac = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.WORLD)
            out[joint] = np.array(jac[3:6, model.joints[jid].idx_v])
        return out

    def _first_joint_along(self, side: str, axis: int) -> str | None:
        for joint in self.legs[side]:
            if abs(self._zero_axes[joint][axis]) > _AXIS_ALIGNED:
                return joint
        return None

    @property
    def leg_length(self) -> float:
        """Distance from the hip pitch axis to the sole origin at the zero configuration [m].

        The hip pitch joint is the first leg joint whose axis is lateral (base y) at zero (the
        first leg joint if none is); the mean over both legs.  A reach bound for the planner.
        """
        model = self._reduced_model
        data = model.createData()
        q = pin.neutral(model)
        pin.framesForwardKinematics(model, data, q)
        lengths = []
        for side in SIDES:
            hip = self._first_joint_along(side, 1) or self.legs[side][0]
            hip_pos = data.oMi[model.getJointId(hip)].translation
            sole_pos = data.oMf[model.getFrameId(self.pin_sole_frames[side])].translation
            lengths.append(float(np.linalg.norm(sole_pos - hip_pos)))
        return float(np.mean(lengths))

    @property
    def hip_yaw_range(self) -> dict[str, tuple[float, float]]:
        """Side -> (lo, hi) [rad] of the hip yaw joint, as a rotation about the base's +z axis.

        The hip yaw joint is the first leg joint whose axis is vertical at zero; an axis along
        -z flips the range.  ``(0.0, 0.0)`` for a leg without a yaw joint (it cannot turn).
        """
        model = self._reduced_model
        out = {}
        for side in SIDES:
            joint = self._first_joint_along(side, 2)
            if joint is None:
                out[side] = (0.0, 0.0)
                continue
            idx = model.joints[model.getJointId(joint)].idx_q
            lo, hi = float(model.lowerPositionLimit[idx]), float(model.upperPositionLimit[idx])
            out[side] = (lo, hi) if self._zero_axes[joint][2] > 0 else (-hi, -lo)
        return out

    def joint_range(self, joint: str) -> tuple[float, float]:
        """(lower, upper) position limits of a leg joint [rad or m], from the model file."""
        model = self._reduced_model
        if joint not in self.joint_names:
            raise RobotDescriptionError(f"{self._src}: joint_range: {joint!r} is not a leg joint")
        idx = model.joints[model.getJointId(joint)].idx_q
        return float(model.lowerPositionLimit[idx]), float(model.upperPositionLimit[idx])

    def summary(self) -> dict[str, Any]:
        """The derived numbers, for listings: mass [kg], heights, spacing and leg length [m]."""
        return {
            "name": self.name,
            "model": str(self.model_file.name),
            "mass": self.mass,
            "com_height": self.com_height,
            "sole_spacing": self.sole_spacing,
            "base_height": self.base_height,
            "leg_length": self.leg_length,
            "hip_yaw_range": self.hip_yaw_range,
        }


# -------------------------------------------------------------------------------- TOML loader
_TOP_KEYS = {
    "name": "str",
    "model": "path or package://NAME/PATH",
    "srdf": "path or package://NAME/PATH",
    "package_dirs": "list of paths",
    "base_frame": "str",
    "legs": "table {left, right}",
    "soles": "table {left, right}",
    "feet": "table {left, right}",
    "home": "table {keyframe | srdf_state, joints}",
    "locked": "table joint -> value",
    "servo": "table {kp, damping, armature}",
    "limits": "table {velocity, effort}",
    "walk": "table",
    "simulation": "table",
}
_REQUIRED = ("name", "model", "base_frame", "legs", "soles", "feet", "servo")


def _err(source: str, key: str, msg: str) -> RobotDescriptionError:
    return RobotDescriptionError(f"{source}: {key}: {msg}")


def _table(value: Any, source: str, key: str, allowed: Mapping[str, str] | tuple[str, ...]) -> dict:
    if not isinstance(value, dict):
        raise _err(source, key, f"must be a table, got {type(value).__name__}")
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise _err(source, key, f"unknown key {unknown[0]!r} (allowed: {', '.join(allowed)})")
    return value


def _number(value: Any, source: str, key: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _err(source, key, f"must be a finite number [{unit}], got {value!r}")
    return float(value)


def _per_joint(
    value: Any,
    joints: tuple[str, ...],
    default: Mapping[str, float] | None,
    source: str,
    key: str,
    unit: str,
) -> dict[str, float]:
    """A number for every leg joint, or a table joint -> number (the rest from ``default``)."""
    if value is None:
        if default is None:
            raise _err(source, key, f"is required (a number [{unit}] or a table joint -> number)")
        return dict(default)
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(joints))
        if unknown:
            raise _err(
                source, f"{key}.{unknown[0]}", f"is not a leg joint (leg joints: {', '.join(joints)})"
            )
        out = {}
        for joint in joints:
            if joint in value:
                out[joint] = _number(value[joint], source, f"{key}.{joint}", unit)
            elif default is not None and joint in default:
                out[joint] = float(default[joint])
            else:
                raise _err(
                    source, f"{key}.{joint}", f"is missing [{unit}] and the model file has no value"
                )
        return out
    number = _number(value, source, key, unit)
    return dict.fromkeys(joints, number)


def _mjcf_limits(path: Path) -> tuple[dict[str, float], dict[str, float]]:
    """(effort [N m], velocity [rad/s]) by joint from an MJCF: actuator ``forcerange`` or joint
    ``actuatorfrcrange``, and ``<numeric name="velocity_limit:JOINT">`` (MJCF has no velocity
    limit attribute)."""
    root = ET.parse(path).getroot()
    effort: dict[str, float] = {}
    velocity: dict[str, float] = {}
    for joint in root.iter("joint"):
        frc = joint.get("actuatorfrcrange")
        if joint.get("name") and frc:
            lo, hi = (float(v) for v in frc.split())
            effort[joint.get("name", "")] = min(-lo, hi)
    for tag in ("position", "motor", "general", "velocity"):
        for act in root.iter(tag):
            joint_name = act.get("joint")
            force = act.get("forcerange")
            if joint_name and force:
                lo, hi = (float(v) for v in force.split())
                effort[joint_name] = min(-lo, hi)
    for num in root.iter("numeric"):
        name = num.get("name", "")
        if name.startswith("velocity_limit:"):
            velocity[name.split(":", 1)[1]] = float(num.get("data", "nan"))
    return effort, velocity


def _model_limits(model: pin.Model, path: Path, joints: tuple[str, ...]) -> tuple[dict, dict]:
    """Effort and velocity limits the model file gives (finite, positive ones only)."""
    effort: dict[str, float] = {}
    velocity: dict[str, float] = {}
    if path.suffix.lower() == ".xml":
        effort, velocity = _mjcf_limits(path)
    else:
        for joint in joints:
            if model.existJointName(joint):
                idx = model.joints[model.getJointId(joint)].idx_v
                effort[joint] = float(model.effortLimit[idx])
                velocity[joint] = float(model.velocityLimit[idx])

    def keep(d: dict[str, float]) -> dict[str, float]:
        return {j: v for j, v in d.items() if j in joints and math.isfinite(v) and 0 < v < 1e10}

    return keep(effort), keep(velocity)


def _model_dynamics(model: pin.Model, joints: tuple[str, ...]) -> tuple[dict, dict]:
    """Damping [N m s/rad] and armature [kg m^2] the model file gives for the joints."""
    damping, armature = {}, {}
    for joint in joints:
        if model.existJointName(joint):
            idx = model.joints[model.getJointId(joint)].idx_v
            damping[joint] = float(model.damping[idx])
            armature[joint] = float(model.armature[idx])
    return damping, armature


def _resolve_home(
    raw: Any, model: pin.Model, model_path: Path, srdf: Path | None, source: str
) -> dict[str, float]:
    """Every 1-dof joint's home value: a keyframe / SRDF state, then explicit ``joints`` values,
    the rest at the model's neutral value (0)."""
    raw = _table(raw if raw is not None else {}, source, "home", ("keyframe", "srdf_state", "joints"))
    if "keyframe" in raw and "srdf_state" in raw:
        raise _err(source, "home", "give at most one of keyframe and srdf_state")
    q = pin.neutral(model)
    if "keyframe" in raw:
        name = raw["keyframe"]
        if model_path.suffix.lower() != ".xml":
            raise _err(
                source, "home.keyframe", "keyframes exist in MJCF (.xml) models only; use srdf_state"
            )
        if not isinstance(name, str) or name not in model.referenceConfigurations:
            names = [k.get("name") for k in ET.parse(model_path).getroot().iter("key")]
            raise _err(
                source,
                "home.keyframe",
                f"{name!r} is not a keyframe of {model_path.name} (keyframes: {names})",
            )
        q = np.array(model.referenceConfigurations[name], dtype=float)
    elif "srdf_state" in raw:
        name = raw["srdf_state"]
        if srdf is None:
            raise _err(source, "home.srdf_state", "needs the srdf key (the SRDF file)")
        states = [g.get("name") for g in ET.parse(srdf).getroot().iter("group_state")]
        if not isinstance(name, str) or name not in states:
            raise _err(
                source,
                "home.srdf_state",
                f"{name!r} is not a group_state of {srdf.name} (states: {states})",
            )
        probe = model.copy()
        pin.loadReferenceConfigurations(probe, str(srdf), False)
        q = np.array(probe.referenceConfigurations[name], dtype=float)
    home: dict[str, float] = {}
    for jid in range(2, model.njoints):
        if model.joints[jid].nq == 1:
            home[model.names[jid]] = float(q[model.joints[jid].idx_q])
    explicit = raw.get("joints", {})
    if not isinstance(explicit, dict):
        raise _err(source, "home.joints", "must be a table joint -> value [rad or m]")
    for joint, value in explicit.items():
        if joint not in home:
            raise _err(source, f"home.joints.{joint}", f"is not a 1-dof joint of {model_path.name}")
        home[joint] = _number(value, source, f"home.joints.{joint}", "rad or m")
    return home


def description_from_mapping(
    data: Mapping[str, Any], base_dir: Path, source: Path | None = None
) -> RobotDescription:
    """A :class:`RobotDescription` from a parsed TOML mapping (see :func:`load_description`);
    relative paths are relative to ``base_dir``."""
    src = source.name if source is not None else "description"
    data = _table(dict(data), src, "<top level>", _TOP_KEYS)
    for key in _REQUIRED:
        if key not in data:
            raise _err(src, key, f"is required ({_TOP_KEYS[key]})")
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise _err(src, "name", f"must be a non-empty string, got {name!r}")
    model_path, package_root = resolve_model_reference(data["model"], base_dir, "model", src)
    srdf_path = None
    if "srdf" in data:
        srdf_path, _ = resolve_model_reference(data["srdf"], base_dir, "srdf", src)
    package_dirs = [package_root]
    raw_dirs = data.get("package_dirs", [])
    if not isinstance(raw_dirs, list):
        raise _err(src, "package_dirs", "must be a list of directories")
    for k, entry in enumerate(raw_dirs):
        p = Path(str(entry))
        p = (p if p.is_absolute() else base_dir / p).resolve()
        if not p.is_dir():
            raise _err(src, f"package_dirs[{k}]", f"no directory at {p}")
        package_dirs.append(p)

    legs_raw = _table(data["legs"], src, "legs", SIDES)
    legs: dict[str, tuple[str, ...]] = {}
    for side in SIDES:
        value = legs_raw.get(side)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise _err(src, f"legs.{side}", "must be a list of 6 joint names (hip to ankle)")
        legs[side] = tuple(value)
    joints = (*legs.get("left", ()), *legs.get("right", ()))

    soles_raw = _table(data["soles"], src, "soles", SIDES)
    soles: dict[str, SoleFrame] = {}
    for side in SIDES:
        raw = _table(soles_raw.get(side, {}), src, f"soles.{side}", ("name", "parent", "offset"))
        offset = raw.get("offset")
        if offset is not None:
            if not isinstance(offset, list) or len(offset) != 6:
                raise _err(src, f"soles.{side}.offset", "must be [x, y, z, roll, pitch, yaw] [m, rad]")
            offset = tuple(
                _number(v, src, f"soles.{side}.offset[{k}]", "m or rad") for k, v in enumerate(offset)
            )
        try:
            soles[side] = SoleFrame(name=raw.get("name"), parent=raw.get("parent"), offset=offset)
        except RobotDescriptionError as exc:
            raise _err(src, f"soles.{side}", str(exc)) from None

    feet_raw = _table(data["feet"], src, "feet", SIDES)
    feet: dict[str, FootRectangle] = {}
    for side in SIDES:
        keys = ("x_min", "x_max", "y_min", "y_max")
        raw = _table(feet_raw.get(side, {}), src, f"feet.{side}", keys)
        for key in keys:
            if key not in raw:
                raise _err(src, f"feet.{side}.{key}", "is required [m] (rectangle in the sole frame)")
        vals = [_number(raw[k], src, f"feet.{side}.{k}", "m") for k in keys]
        if not (vals[0] < 0.0 < vals[1] and vals[2] < 0.0 < vals[3]):
            raise _err(
                src,
                f"feet.{side}",
                f"needs x_min < 0 < x_max and y_min < 0 < y_max [m] (the sole "
                f"origin inside the rectangle), got {vals}",
            )
        feet[side] = FootRectangle(*vals)

    # The model itself, for defaults; RobotDescription re-validates everything against it.
    full = _load_full_model(model_path, src)
    home = _resolve_home(data.get("home"), full, model_path, srdf_path, src)
    for side in SIDES:
        for k, joint in enumerate(legs[side]):
            if joint not in home:
                raise _err(
                    src,
                    f"legs.{side}[{k}]",
                    f"joint {joint!r} is not a 1-dof joint of {model_path.name}",
                )
    locked_raw = data.get("locked", {})
    if not isinstance(locked_raw, dict):
        raise _err(src, "locked", "must be a table joint -> value [rad or m]")
    locked = {j: v for j, v in home.items() if j not in joints}
    for joint, value in locked_raw.items():
        if joint in joints:
            raise _err(src, f"locked.{joint}", "is a leg joint; leg joints cannot be locked")
        if joint not in locked:
            raise _err(src, f"locked.{joint}", f"is not a joint of {model_path.name}")
        locked[joint] = _number(value, src, f"locked.{joint}", "rad or m")

    servo = _table(data["servo"], src, "servo", ("kp", "damping", "armature"))
    model_damping, model_armature = _model_dynamics(full, joints)
    kp = _per_joint(servo.get("kp"), joints, None, src, "servo.kp", "N m/rad")
    damping = _per_joint(servo.get("damping"), joints, model_damping, src, "servo.damping", "N m s/rad")
    armature = _per_joint(servo.get("armature"), joints, model_armature, src, "servo.armature", "kg m^2")
    limits = _table(data.get("limits", {}), src, "limits", ("velocity", "effort"))
    model_effort, model_velocity = _model_limits(full, model_path, joints)
    velocity = _per_joint(
        limits.get("velocity"), joints, model_velocity, src, "limits.velocity", "rad/s"
    )
    effort = _per_joint(limits.get("effort"), joints, model_effort, src, "limits.effort", "N m")
    walk = data.get("walk", {})
    simulation = data.get("simulation", {})
    for key, value in (("walk", walk), ("simulation", simulation)):
        if not isinstance(value, dict):
            raise _err(src, key, "must be a table")
    return RobotDescription(
        name=name,
        model_file=model_path,
        srdf_file=srdf_path,
        package_dirs=tuple(dict.fromkeys(package_dirs)),
        legs=legs,
        soles=soles,
        feet=feet,
        base_frame=str(data["base_frame"]),
        home=home,
        locked=locked,
        servo_kp=kp,
        joint_damping=damping,
        armature=armature,
        velocity_limits=velocity,
        effort_limits=effort,
        walk=dict(walk),
        simulation=dict(simulation),
        source=source,
    )


def load_description(path: str | Path) -> RobotDescription:
    """Load a robot description from a TOML file (written next to the model).

    Format (paths relative to the TOML file, or ``package://NAME/PATH`` for a file inside an
    installed Python package or data distribution, see :func:`resolve_model_reference`)::

        name = "mybot"
        model = "mybot.urdf"              # .xml (MJCF, with a free joint) or .urdf
        srdf = "mybot.srdf"               # optional (URDF home states)
        package_dirs = ["meshes_root"]    # optional, for package:// mesh URIs
        base_frame = "base_link"
        [legs]                            # 6 joints per leg, kinematic order from the hip
        left = ["l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ankle_pitch", "l_ankle_roll"]
        right = [...]
        [soles.left]                      # an existing frame ...
        name = "l_sole"
        [soles.right]                     # ... or a parent frame + offset x y z roll pitch yaw
        parent = "r_ankle_link"
        offset = [0.0, 0.0, -0.1, 0.0, 0.0, 0.0]
        [feet.left]                       # contact rectangle in the sole frame [m]
        x_min = -0.08
        x_max = 0.12
        y_min = -0.05
        y_max = 0.05
        [feet.right]
        ...
        [home]                            # keyframe = "home" (MJCF) | srdf_state = "half_sitting"
        srdf_state = "half_sitting"       # then explicit values override; others are 0
        joints = { l_knee = 0.6 }
        [locked]                          # optional: non-leg joints are locked at home, or here
        head_joint = 0.0
        [servo]                           # a number for all leg joints or a table joint -> value
        kp = 3000.0                       # [N m/rad], required
        damping = 10.0                    # [N m s/rad], default: the model file's
        armature = 0.1                    # [kg m^2], default: the model file's
        [limits]                          # optional overrides of the model file's limits
        velocity = 5.0                    # [rad/s]
        effort = { l_knee = 200.0 }       # [N m]
        [walk]                            # defaults of sim.walk.WalkParameters fields
        [simulation]                      # MuJoCo plant settings (sim.robots.mujoco_model)

    Unknown keys, missing joints and out-of-range values raise :class:`RobotDescriptionError`
    naming the file and the key.
    """
    p = Path(path)
    if not p.is_file():
        raise RobotDescriptionError(f"path: no robot description file at {p} (a .toml file)")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise RobotDescriptionError(f"{p.name}: not valid TOML: {exc}") from exc
    return description_from_mapping(data, p.resolve().parent, p.resolve())
