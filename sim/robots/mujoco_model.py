"""The MuJoCo plant model of a :class:`~wbc_qp.robot.RobotDescription`, built through ``mujoco.MjSpec``.

:func:`build_mujoco` loads the description's model file (MJCF as is; URDF with its ``package://``
mesh paths made absolute and ``<compiler discardvisual="true" fusestatic="false"
balanceinertia="false"/>`` - with ``fusestatic`` on, MuJoCo fuses a joint-less root link into the
world and its mass is lost) and makes it a plant with these names, which the plant and the sensors
rely on:

* one free joint on the base body (the file's, or a new one named like Pinocchio's root joint);
* a plane geom ``floor`` (contype 1, conaffinity 2; robot geoms have contype 2, conaffinity 1, so
  the robot collides with the floor and not with itself);
* the locked joints removed, their child bodies welded at the locked values;
* one position actuator per leg joint, named like the joint, in the order of
  ``desc.joint_names``: ``kp`` from ``servo_kp``, ``forcerange`` = ± effort limit, ``ctrlrange``
  = the joint range; joint damping and armature from the description;
* sites ``left_sole_site`` / ``right_sole_site`` at the sole frames (aligned with them) on a body
  that carries no joint (a new zero-mass child body ``{side}_sole_body`` when the sole frame's
  body is the ankle link itself), so that the force/torque sensors ``{side}_ft_force`` /
  ``{side}_ft_torque`` at the site measure the contact wrench of the foot (thesis 2.1);
* foot contact boxes ``left_foot`` / ``right_foot`` on that body, aligned with the sole site, bottom
  face in the sole plane, spanning ``desc.feet`` (they replace the colliding geoms of the sole body
  and of the leg's last link, e.g. a URDF's foot mesh; every other collision geom stays, so that a
  non-foot geom touching the floor can be detected as a fall);
* a site ``imu`` at the base body's origin with sensors ``imu_quat`` (framequat), ``imu_gyro``,
  ``imu_acc`` (after the four F/T sensors);
* a keyframe ``home``: ``qpos`` = :meth:`RobotDescription.home_configuration`, ``ctrl`` = the home
  joint values + the static gravity offsets ``tau / kp``, found by the fixed point of
  ``sim.model_data.solve_home_ctrl`` (settle, ``ctrl <- ctrl + (q_home - q_settled)``).

``desc.simulation`` (all optional, SI): ``timestep`` [s] (0, 0.01], ``integrator``
(euler | implicit | implicitfast | rk4), ``gravity`` [m/s^2] > 0, ``friction`` (sliding,
torsional, rolling) [-] of feet and floor, ``solref`` (time constant [s], damping ratio [-]) of
feet and floor, ``foot_thickness`` [m] (0, 0.1] of the foot boxes, ``home_settle`` [s] and
``home_tol`` [rad] of the home ctrl fixed point, ``home_iterations`` its maximum count.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from sim.state import StateMap
from wbc_qp.robot import SIDES, RobotDescription, RobotDescriptionError

#: Plant settings and their defaults (the bundled legs' values, sim/model_data.py).
SIMULATION_DEFAULTS: dict[str, Any] = {
    "timestep": 0.001,
    "integrator": "implicitfast",
    "gravity": 9.81,
    "friction": [1.0, 0.02, 0.001],
    "solref": [0.01, 1.0],
    "foot_thickness": 0.02,
    "home_settle": 1.0,
    "home_tol": 1e-4,
    "home_iterations": 12,
}

_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}

_ROBOT_CONTYPE, _ROBOT_CONAFFINITY = 2, 1
_FLOOR_CONTYPE, _FLOOR_CONAFFINITY = 1, 2


class HomeCtrlNotConvergedError(RobotDescriptionError):
    """The home servo offsets' fixed point did not converge (the robot does not stand at home)."""


def simulation_settings(desc: RobotDescription) -> dict[str, Any]:
    """``desc.simulation`` merged over :data:`SIMULATION_DEFAULTS`, validated."""
    src = desc.source.name if desc.source is not None else f"robot {desc.name!r}"
    unknown = sorted(set(desc.simulation) - set(SIMULATION_DEFAULTS))
    if unknown:
        raise RobotDescriptionError(
            f"{src}: simulation.{unknown[0]}: unknown key (allowed: {', '.join(SIMULATION_DEFAULTS)})"
        )
    s = {**SIMULATION_DEFAULTS, **desc.simulation}

    def number(key: str, lo: float, hi: float, unit: str, open_low: bool = True) -> float:
        v = s[key]
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        ok = ok and (v > lo if open_low else v >= lo) and v <= hi
        if not ok:
            raise RobotDescriptionError(
                f"{src}: simulation.{key}: must be in {'(' if open_low else '['}{lo}, {hi}] "
                f"[{unit}], got {v!r}"
            )
        return float(v)

    out: dict[str, Any] = {
        "timestep": number("timestep", 0.0, 0.01, "s"),
        "gravity": number("gravity", 0.0, 100.0, "m/s^2"),
        "foot_thickness": number("foot_thickness", 0.0, 0.1, "m"),
        "home_settle": number("home_settle", 0.0, 10.0, "s"),
        "home_tol": number("home_tol", 0.0, 0.1, "rad"),
    }
    iterations = s["home_iterations"]
    if not isinstance(iterations, int) or isinstance(iterations, bool) or not 1 <= iterations <= 100:
        raise RobotDescriptionError(
            f"{src}: simulation.home_iterations: must be an integer in [1, 100], got {iterations!r}"
        )
    out["home_iterations"] = iterations
    if s["integrator"] not in _INTEGRATORS:
        raise RobotDescriptionError(
            f"{src}: simulation.integrator: must be one of {', '.join(_INTEGRATORS)}, got "
            f"{s['integrator']!r}"
        )
    out["integrator"] = s["integrator"]
    for key, n, unit in (("friction", 3, "-"), ("solref", 2, "s, -")):
        v = s[key]
        if (
            not isinstance(v, (list, tuple))
            or len(v) != n
            or not all(isinstance(x, (int, float)) and math.isfinite(x) and x >= 0 for x in v)
            or not v[0] > 0
        ):
            raise RobotDescriptionError(
                f"{src}: simulation.{key}: must be {n} finite numbers >= 0, the first > 0 [{unit}], "
                f"got {v!r}"
            )
        out[key] = [float(x) for x in v]
    if not out["solref"][1] > 0:
        raise RobotDescriptionError(f"{src}: simulation.solref: damping ratio must be > 0 [-]")
    return out


# -------------------------------------------------------------------------------------- loading
def _urdf_text(desc: RobotDescription) -> str:
    """The URDF with absolute mesh paths and the MuJoCo compiler options."""
    path = Path(desc.model_file)
    text = path.read_text()

    def absolute(match: re.Match[str]) -> str:
        ref = match.group(1)
        if ref.startswith("package://"):
            rel = ref[len("package://") :]
            for root in desc.package_dirs:
                candidate = Path(root) / rel
                if candidate.is_file():
                    return f'filename="{candidate.as_posix()}"'
            raise RobotDescriptionError(
                f"{desc.source.name if desc.source else desc.name}: package_dirs: mesh {ref!r} of "
                f"{path.name} is in none of {[str(p) for p in desc.package_dirs]}"
            )
        if ref.startswith("file://"):
            ref = ref[len("file://") :]
        p = Path(ref)
        return f'filename="{(p if p.is_absolute() else path.parent / p).as_posix()}"'

    text = re.sub(r'filename="([^"]+)"', absolute, text)
    compiler = (
        '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/></mujoco>'
    )
    if "<mujoco>" in text:
        raise RobotDescriptionError(
            f"{path.name}: the URDF already has a <mujoco> extension; remove it (the builder sets "
            f"the compiler options)"
        )
    head, sep, tail = text.rpartition("</robot>")
    if not sep:
        raise RobotDescriptionError(f"{path.name}: not a URDF (no </robot>)")
    return head + compiler + sep + tail


def _load_spec(desc: RobotDescription) -> mujoco.MjSpec:
    path = Path(desc.model_file)
    try:
        if path.suffix.lower() == ".xml":
            return mujoco.MjSpec.from_file(str(path))
        return mujoco.MjSpec.from_string(_urdf_text(desc))
    except ValueError as exc:  # MuJoCo's parse errors
        raise RobotDescriptionError(f"{path.name}: MuJoCo cannot load the model: {exc}") from exc


# ------------------------------------------------------------------------------------ geometry
def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return out


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, dtype=float), np.asarray(q, dtype=float))
    return out


def _mat_quat(rot: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mat2Quat(out, np.asarray(rot, dtype=float).reshape(9))
    return out


def _set_pose(element: Any, pos: np.ndarray, quat: np.ndarray) -> None:
    element.pos = np.asarray(pos, dtype=float)
    element.quat = np.asarray(quat, dtype=float)
    element.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT


def _frame_in_body(
    spec: mujoco.MjSpec, m0: mujoco.MjModel, name: str, key: str, src: str
) -> tuple[str, np.ndarray, np.ndarray]:
    """(body name, position, quaternion) of a named body or site, in that body's frame."""
    sid = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_SITE, name)
    if sid >= 0:
        body = mujoco.mj_id2name(m0, mujoco.mjtObj.mjOBJ_BODY, m0.site_bodyid[sid])
        return body, m0.site_pos[sid].copy(), m0.site_quat[sid].copy()
    bid = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_BODY, name)
    if bid >= 0:
        return name, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    raise RobotDescriptionError(f"{src}: {key}: {name!r} is neither a body nor a site in MuJoCo's model")


def _weld_locked(spec: mujoco.MjSpec, m0: mujoco.MjModel, desc: RobotDescription, src: str) -> None:
    """Remove the locked joints; their bodies keep the pose of the joint at the locked value."""
    for joint_name, value in desc.locked.items():
        joint = spec.joint(joint_name)
        if joint is None:
            raise RobotDescriptionError(f"{src}: locked.{joint_name}: no such joint in MuJoCo's model")
        jid = m0.joint(joint_name).id
        bid = int(m0.jnt_bodyid[jid])
        if m0.body_jntnum[bid] != 1:
            raise RobotDescriptionError(
                f"{src}: locked.{joint_name}: its body carries {m0.body_jntnum[bid]} joints; only "
                f"single-joint bodies can be welded"
            )
        body = joint.parent
        pos0, quat0 = m0.body_pos[bid].copy(), m0.body_quat[bid].copy()
        anchor = m0.jnt_pos[jid].copy()
        axis = m0.jnt_axis[jid].copy()
        delta = float(value) - float(m0.qpos0[m0.jnt_qposadr[jid]])
        if m0.jnt_type[jid] == mujoco.mjtJoint.mjJNT_HINGE:
            qj = np.zeros(4)
            mujoco.mju_axisAngle2Quat(qj, axis, delta)
            shift = anchor - _rotate(qj, anchor)
        elif m0.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE:
            qj = np.array([1.0, 0.0, 0.0, 0.0])
            shift = axis * delta
        else:
            raise RobotDescriptionError(f"{src}: locked.{joint_name}: not a hinge or slide joint")
        _set_pose(body, pos0 + _rotate(quat0, shift), _quat_mul(quat0, qj))
        spec.delete(joint)


def _colliding(geom: Any) -> bool:
    return int(geom.contype) != 0 or int(geom.conaffinity) != 0


# -------------------------------------------------------------------------------------- builder
def build_spec(desc: RobotDescription) -> tuple[mujoco.MjSpec, dict[str, Any]]:
    """The plant's ``MjSpec`` without the ``home`` keyframe, and the validated settings."""
    src = desc.source.name if desc.source is not None else f"robot {desc.name!r}"
    settings = simulation_settings(desc)
    spec = _load_spec(desc)
    m0 = spec.compile()
    spec.option.timestep = settings["timestep"]
    spec.option.integrator = _INTEGRATORS[settings["integrator"]]
    spec.option.gravity = np.array([0.0, 0.0, -settings["gravity"]])

    # Base body with one free joint.
    base = spec.body(desc.base_frame)
    if base is None:
        raise RobotDescriptionError(f"{src}: base_frame: {desc.base_frame!r} is not a MuJoCo body")
    free = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
    if free:
        if len(free) != 1 or free[0].parent.name != desc.base_frame:
            raise RobotDescriptionError(
                f"{src}: base_frame: the model's free joint(s) must be one, on {desc.base_frame!r}"
            )
        added_free = False
    else:
        if base.parent.name != "world":
            raise RobotDescriptionError(
                f"{src}: base_frame: {desc.base_frame!r} must be a child of the world (the root link)"
            )
        base.add_freejoint(name=desc.root_joint_name)
        added_free = True

    # Sole frames in MuJoCo (resolved before any edit, from the compiled model).
    soles: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}
    for side in SIDES:
        sole = desc.soles[side]
        if sole.name is not None:
            soles[side] = _frame_in_body(spec, m0, sole.name, f"soles.{side}.name", src)
        else:
            body, pos, quat = _frame_in_body(spec, m0, sole.parent or "", f"soles.{side}.parent", src)
            off = sole.placement()
            soles[side] = (
                body,
                pos + _rotate(quat, off.translation),
                _quat_mul(quat, _mat_quat(off.rotation)),
            )

    _weld_locked(spec, m0, desc, src)

    # Joints: damping, armature; actuators: position servos.
    for act in list(spec.actuators):
        spec.delete(act)
    for joint_name in desc.joint_names:
        joint = spec.joint(joint_name)
        if joint is None:
            raise RobotDescriptionError(f"{src}: legs: joint {joint_name!r} is not in MuJoCo's model")
        damping = np.array(joint.damping, dtype=float)  # MuJoCo 4: (linear, ...) coefficients
        damping[0] = float(desc.joint_damping[joint_name])
        joint.damping = damping
        joint.armature = float(desc.armature[joint_name])
        lo, hi = desc.joint_range(joint_name)
        effort = float(desc.effort_limits[joint_name])
        act = spec.add_actuator(name=joint_name, target=joint_name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=float(desc.servo_kp[joint_name]), kv=0.0)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = np.array([lo, hi])
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = np.array([-effort, effort])

    # Robot geoms collide with the floor only.
    for geom in spec.geoms:
        if geom.name != "floor" and _colliding(geom):
            geom.contype, geom.conaffinity = _ROBOT_CONTYPE, _ROBOT_CONAFFINITY

    friction, solref = settings["friction"], settings["solref"]
    floor = spec.geom("floor")
    if floor is None:
        floor = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE)
        floor.size = np.array([0.0, 0.0, 0.05])
        floor.rgba = np.array([0.8, 0.85, 0.8, 1.0])
        if not list(spec.lights):
            spec.worldbody.add_light(pos=np.array([0.0, 0.0, 3.0]), dir=np.array([0.0, 0.0, -1.0]))
    elif floor.type != mujoco.mjtGeom.mjGEOM_PLANE:
        raise RobotDescriptionError(f"{src}: model: the geom named 'floor' must be a plane")
    floor.contype, floor.conaffinity = _FLOOR_CONTYPE, _FLOOR_CONAFFINITY
    floor.friction = np.array(friction)
    floor.solref = np.array(solref)

    # Sole sites, foot boxes.
    thick = settings["foot_thickness"]
    for side in SIDES:
        body_name, pos, quat = soles[side]
        site_name = f"{side}_sole_site"
        last_link = spec.joint(desc.legs[side][5]).parent
        body = spec.body(body_name)
        for b in {body.name: body, last_link.name: last_link}.values():
            for geom in list(b.geoms):
                if _colliding(geom):
                    spec.delete(geom)
        named = spec.geom(f"{side}_foot")
        if named is not None:
            spec.delete(named)
        if any(j for j in body.joints):  # the ankle link itself: a jointless child at the sole
            body = body.add_body(name=f"{side}_sole_body")
            _set_pose(body, pos, quat)
            body.explicitinertial = True  # massless: the model's mass stays the file's
            body.mass = 0.0
            body.inertia = np.zeros(3)
            pos, quat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        existing = spec.site(site_name)
        keep = (
            existing is not None
            and desc.soles[side].name == site_name
            and existing.parent.name == body.name
        )
        if not keep:
            if existing is not None:
                spec.delete(existing)
            site = body.add_site(name=site_name, size=np.array([0.01, 0.01, 0.01]))
            _set_pose(site, pos, quat)
        rect = desc.feet[side]
        centre = np.array([(rect.x_min + rect.x_max) / 2, (rect.y_min + rect.y_max) / 2, thick / 2])
        half = np.array([(rect.x_max - rect.x_min) / 2, (rect.y_max - rect.y_min) / 2, thick / 2])
        box = body.add_geom(name=f"{side}_foot", type=mujoco.mjtGeom.mjGEOM_BOX)
        _set_pose(box, pos + _rotate(quat, centre), quat)
        box.size = half
        box.density = 0.0  # no mass from the box, whatever the body's inertia source
        box.contype, box.conaffinity = _ROBOT_CONTYPE, _ROBOT_CONAFFINITY
        box.friction = np.array(friction)
        box.solref = np.array(solref)
        box.rgba = np.array([0.3, 0.3, 0.35, 1.0])

    # IMU site on the base and the sensors.
    if spec.site("imu") is None:
        base.add_site(name="imu", size=np.array([0.01, 0.01, 0.01]))
    elif spec.site("imu").parent.name != desc.base_frame:
        raise RobotDescriptionError(f"{src}: model: the site 'imu' must be on {desc.base_frame!r}")
    for sensor in list(spec.sensors):
        spec.delete(sensor)
    site_obj = mujoco.mjtObj.mjOBJ_SITE
    for side in SIDES:
        for kind, stype in (
            ("force", mujoco.mjtSensor.mjSENS_FORCE),
            ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
        ):
            spec.add_sensor(
                name=f"{side}_ft_{kind}", type=stype, objtype=site_obj, objname=f"{side}_sole_site"
            )
    spec.add_sensor(
        name="imu_quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT, objtype=site_obj, objname="imu"
    )
    spec.add_sensor(name="imu_gyro", type=mujoco.mjtSensor.mjSENS_GYRO, objtype=site_obj, objname="imu")
    spec.add_sensor(
        name="imu_acc", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER, objtype=site_obj, objname="imu"
    )

    for key in list(spec.keys):
        spec.delete(key)
    settings["added_free_joint"] = added_free
    return spec, settings


def solve_home_ctrl(
    model: mujoco.MjModel, home_qpos: np.ndarray, settle: float, tol: float, max_iterations: int
) -> np.ndarray:
    """Servo set-points (actuator order) holding ``model`` still at ``home_qpos``.

    ``ctrl = q_home + tau / kp``: from ``home_qpos`` at rest the model is simulated ``settle`` [s]
    with the set-points, then ``ctrl <- ctrl + (q_home - q_settled)`` until every joint settles
    within ``tol`` [rad] of home (the idea of :func:`sim.model_data.solve_home_ctrl`).
    """
    data = mujoco.MjData(model)
    adr = np.array([model.jnt_qposadr[model.actuator_trnid[a, 0]] for a in range(model.nu)])
    q_home = np.asarray(home_qpos, dtype=float)
    ctrl = q_home[adr].copy()
    steps = round(settle / model.opt.timestep)
    history: list[float] = []
    for _ in range(max_iterations):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = q_home
        data.ctrl[:] = ctrl
        for _ in range(steps):
            mujoco.mj_step(model, data)
        error = q_home[adr] - data.qpos[adr]
        history.append(float(np.max(np.abs(error))))
        ctrl = ctrl + error
        if history[-1] < tol:
            return ctrl
    raise HomeCtrlNotConvergedError(
        f"simulation.home_tol: the home servo offsets' fixed point did not converge: joint error "
        f"per iteration {[f'{h:.2e}' for h in history]} [rad], tol={tol} rad, "
        f"home_iterations={max_iterations}, home_settle={settle} s"
    )


def build_mujoco(desc: RobotDescription, pin_model: pin.Model | None = None) -> mujoco.MjModel:
    """The MuJoCo plant of ``desc`` (see the module docstring), with its ``home`` keyframe.

    ``pin_model`` (default ``desc.build_pinocchio()``) gives the home configuration; the home
    ctrl costs a few simulated seconds (``simulation.home_settle`` x iterations).
    """
    spec, settings = build_spec(desc)
    model = spec.compile()
    pm = pin_model if pin_model is not None else desc.build_pinocchio()
    smap = StateMap(model, pm)
    qpos = smap.q_to_mujoco(desc.home_configuration(pm))
    if settings["added_free_joint"]:  # qpos0 (mj_resetData) at home too
        base = spec.body(desc.base_frame)
        _set_pose(base, qpos[0:3], qpos[3:7])
    ctrl = solve_home_ctrl(
        model, qpos, settings["home_settle"], settings["home_tol"], settings["home_iterations"]
    )
    spec.add_key(name="home", qpos=qpos, ctrl=ctrl)
    return spec.compile()
