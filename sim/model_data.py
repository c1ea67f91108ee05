"""Physical data of the 12-joint legs and the generator of the bundled MJCF.

The physical values below (link offsets, masses, CoM offsets, inertias, joint ranges, efforts,
velocity limits, foot box) follow the published parameters of the thesis' Appendix A.0.1
(Reem-C lower body), transcribed as numbers only.  The appendix writes every link in a DH-like
frame (each joint turns about its local z, local x runs down the leg at zero); here every body
frame is parallel to the world frame at the zero configuration (x forward, y left, z up), so the
CoM offsets and inertias are rotated into those frames by :func:`_appendix_link_rotation`.

Decisions that are ours, not the appendix':

* The base (torso) mass is not published.  We use 37 kg, a 0.30 x 0.34 x 0.30 m box of uniform
  density, with its CoM 0.015 m below the base origin; with it the thesis' stance (CoM 0.59 m above
  the soles) is reached with bent knees at a torso height of about 0.75 m.
* The right leg is the exact mirror (y -> -y) of the left leg: the appendix mirrors CoM offsets and
  joint ranges with ``reflect`` but reuses the left inertia products for the right leg, which is not
  a mirror; we mirror the products ``Ixy`` and ``Iyz`` as well.
* Sole plane: the appendix puts the sole frame 0.117 m below the ankle while the bottom of its foot
  collision box is at 0.110 m.  We put the bottom face of the foot box on the sole frame, i.e. the
  box is shifted 7 mm down, so that the sole frame lies in the contact plane and the ZMP computed in
  it needs no height correction.
* The force-torque sensor sits at the sole frame, on a light sole body (0.001 kg, the appendix'
  sole link mass) welded under the ankle-roll link and carrying the foot box.
* Joint damping 10 N m s/rad (the D gain of table A.1) and armature 0.1 kg m^2 (motor inertia).
  The appendix' own passive ``<dynamics>`` values (damping 1, Coulomb friction 1; the knee's first
  tag: damping 0.1, friction 0) are not added on top: the servo's D gain dominates them, and
  Coulomb friction would make the static stance depend on its history.
* Contact: foot and floor both use friction 1.0 and ``solref = 0.01 1`` (MuJoCo averages the two
  geoms' solref, so the floor carries the same value); a box-plane contact gives the four corners.
* The ``home`` keyframe's ``ctrl`` is not ``q_home`` but ``q_home + tau_g / kp``, the position
  servo set-points whose spring torque ``kp (ctrl - q)`` holds the static gravity load at
  ``q_home`` (to 1e-4 rad).  ``tau_g`` comes from the simulation itself, by the fixed point
  ``ctrl <- ctrl + (q_home - q_settled)`` of :func:`solve_home_ctrl` (a few 1 s settles); without
  it the knees sag by about 14 mrad under 42 N m and the CoM drifts about 5 mm.

* ``home`` itself: soles flat on the floor at y = +-0.075 m (hip width), the CoM 0.59 m above the
  soles and above the midpoint of the two sole frames (which lie under the ankle axes, 25 mm
  behind the foot boxes' centres); the torso (base origin) is then 0.750 m high.

Run ``python -m sim.model_data`` to regenerate ``sim/models/legs.xml``; a test checks that the
committed file is the generator's text and that its keyframe is what the solvers give.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEG = math.pi / 180.0

#: Side names and the appendix' ``reflect`` value of each side (left leg at +y).
SIDES: dict[str, int] = {"left": -1, "right": 1}

#: Joint names of one leg, in kinematic order (figure 3.4: J1 ... J6).
LEG_JOINTS: tuple[str, ...] = (
    "hip_yaw",
    "hip_roll",
    "hip_pitch",
    "knee",
    "ankle_pitch",
    "ankle_roll",
)

#: Joint axes in the world-aligned body frames at the zero configuration.
JOINT_AXES: dict[str, tuple[float, float, float]] = {
    "hip_yaw": (0.0, 0.0, 1.0),
    "hip_roll": (1.0, 0.0, 0.0),
    "hip_pitch": (0.0, 1.0, 0.0),
    "knee": (0.0, 1.0, 0.0),
    "ankle_pitch": (0.0, 1.0, 0.0),
    "ankle_roll": (1.0, 0.0, 0.0),
}

#: Effort limits [N m], appendix ``leg_k_joint_effort``.
EFFORT: dict[str, float] = {
    "hip_yaw": 42.7,
    "hip_roll": 64.0,
    "hip_pitch": 55.7,
    "knee": 138.3,
    "ankle_pitch": 80.9,
    "ankle_roll": 64.0,
}

#: Velocity limits [rad/s], appendix ``leg_k_joint_max_vel``.
VELOCITY: dict[str, float] = {
    "hip_yaw": 2.35,
    "hip_roll": 2.27,
    "hip_pitch": 3.64,
    "knee": 3.225,
    "ankle_pitch": 2.44,
    "ankle_roll": 2.27,
}

HIP_LATERAL = 0.075  #: hip yaw axis, lateral offset from the base origin [m]
HIP_DOWN = 0.14353  #: hip yaw axis, below the base origin [m]
THIGH = 0.300  #: hip pitch to knee [m]
SHANK = 0.300  #: knee to ankle [m]
ANKLE_TO_SOLE = 0.117  #: ankle axes to sole plane [m]

#: Foot box in the appendix' link-6 frame: centre and full size (x down the leg, y, z forward).
FOOT_BOX_CENTER_APPENDIX = (0.1, 0.01, 0.025)  # y entry multiplied by -reflect
FOOT_BOX_SIZE_APPENDIX = (0.02, 0.14, 0.210)

BASE_MASS = 37.0  #: our choice, see the module docstring [kg]
BASE_BOX = (0.30, 0.34, 0.30)  #: base box full size [m]
BASE_COM = (0.0, 0.0, -0.015)  #: base CoM relative to the base origin [m]
SOLE_MASS = 0.001  #: appendix sole link mass [kg]

KP = 3000.0  #: position servo gain [N m/rad], table A.1
DAMPING = 10.0  #: joint damping [N m s/rad], table A.1 D gain
ARMATURE = 0.1  #: rotor inertia [kg m^2]
TIMESTEP = 0.001  #: physics time step [s]
FRICTION = 1.0  #: sliding friction coefficient of feet and floor [-]
SOLREF_TIMECONST = 0.01  #: contact time constant [s] (MuJoCo solref[0])


@dataclass(frozen=True)
class AppendixLink:
    """One link as published: mass [kg], CoM [m] and inertia [kg m^2] in the appendix frame.

    ``com_reflect`` flags the CoM coordinates that the appendix multiplies by ``-reflect``.
    """

    mass: float
    com: tuple[float, float, float]
    com_reflect: tuple[bool, bool, bool]
    inertia: tuple[float, float, float, float, float, float]  # ixx iyy izz ixy ixz iyz


APPENDIX_LINKS: dict[str, AppendixLink] = {
    "hip_yaw": AppendixLink(
        1.02901,
        (-0.02571, 0.0, 0.02557),
        (False, False, False),
        (0.00132187534, 0.0018528617, 0.00084231334, 0.00000001514, 0.00040022268, 0.00000050713),
    ),
    "hip_roll": AppendixLink(
        0.69621,
        (0.00057, 0.00881, -0.01125),
        (False, True, False),
        (0.0008416476, 0.00039794844, 0.00084196694, -0.00000268743, 0.00000667199, 0.00002668971),
    ),
    "hip_pitch": AppendixLink(
        3.97852,
        (0.14784, -0.01646, 0.01793),
        (False, False, True),
        (0.00507885174, 0.02850097402, 0.02632392239, -0.00034076421, -0.00225952731, 0.00003047874),
    ),
    "knee": AppendixLink(
        2.86055,
        (0.14618, -0.0022, 0.02189),
        (False, False, True),
        (0.00361006492, 0.02470649045, 0.02272322206, 0.00012218208, 0.00160208242, 0.00008129755),
    ),
    "ankle_pitch": AppendixLink(
        0.68213,
        (-0.00028, 0.01119, 0.00859),
        (False, False, True),
        (0.00082035023, 0.00082074105, 0.00037614067, 0.00000048534, 0.00000226301, -0.00002892247),
    ),
    "ankle_roll": AppendixLink(
        2.00843,
        (0.06111, 0.00336, -0.00497),
        (False, True, False),
        (0.00366502559, 0.00532618026, 0.00353091463, 0.00020479295, 0.00112439297, 0.00012133755),
    ),
}


def appendix_joint_range(joint: str, reflect: int) -> tuple[float, float]:
    """Joint range [rad] of one side, as the appendix writes it with ``reflect`` (left = -1)."""
    r = float(reflect)
    table = {
        "hip_yaw": (-37.5 + r * 7.5, 37.5 + r * 7.5),
        "hip_roll": (-22.5 - r * 7.5, 22.5 - r * 7.5),
        "hip_pitch": (-100.0, 45.0),
        "knee": (0.0, 150.0),
        "ankle_pitch": (-100.0, 45.0),
        "ankle_roll": (-22.5 + r * 7.5, 22.5 + r * 7.5),
    }
    lo, hi = table[joint]
    return lo * DEG, hi * DEG


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _appendix_link_rotation(joint: str) -> np.ndarray:
    """World-from-appendix-link rotation at the zero configuration (joint origins' rpy chained)."""
    r2 = _rot_y(90 * DEG)
    r3 = r2 @ _rot_x(-90 * DEG)
    return {
        "hip_yaw": np.eye(3),
        "hip_roll": r2,
        "hip_pitch": r3,
        "knee": r3,
        "ankle_pitch": r3,
        "ankle_roll": r3 @ _rot_x(90 * DEG),
    }[joint]


def link_inertial(joint: str, side: str) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], CoM [m] and 3x3 inertia about the CoM [kg m^2] in the world-aligned body frame.

    The left leg is transcribed from the appendix (reflect = -1); the right leg is its mirror.
    """
    link = APPENDIX_LINKS[joint]
    reflect = SIDES["left"]
    pairs = zip(link.com, link.com_reflect, strict=True)
    com = np.array([c * (-reflect if f else 1.0) for c, f in pairs])
    ixx, iyy, izz, ixy, ixz, iyz = link.inertia
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    rot = _appendix_link_rotation(joint)
    com_w = rot @ com
    inertia_w = rot @ inertia @ rot.T
    if side == "right":
        mirror = np.diag([1.0, -1.0, 1.0])
        com_w = mirror @ com_w
        inertia_w = mirror @ inertia_w @ mirror
    return link.mass, com_w, inertia_w


def foot_box(side: str) -> tuple[np.ndarray, np.ndarray]:
    """Foot box centre in the sole frame and its half sizes [m] (x forward, y left, z up).

    The appendix box (link-6 frame) is rotated into the world-aligned frame and moved down so that
    its bottom face is the sole plane (see the module docstring).
    """
    reflect = SIDES[side]
    cx_down, cy, cz_fwd = FOOT_BOX_CENTER_APPENDIX
    thick, width, length = FOOT_BOX_SIZE_APPENDIX
    half = np.array([length / 2, width / 2, thick / 2])
    center = np.array([cz_fwd, -reflect * cy, half[2]])
    del cx_down
    return center, half


def _fmt(values: np.ndarray | tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{float(v):.15g}" for v in values)


def _leg_xml(side: str, indent: str) -> str:
    reflect = SIDES[side]
    sign = 1.0 if side == "left" else -1.0
    offsets = {
        "hip_yaw": (0.0, sign * HIP_LATERAL, -HIP_DOWN),
        "hip_roll": (0.0, 0.0, 0.0),
        "hip_pitch": (0.0, 0.0, 0.0),
        "knee": (0.0, 0.0, -THIGH),
        "ankle_pitch": (0.0, 0.0, -SHANK),
        "ankle_roll": (0.0, 0.0, 0.0),
    }
    # Collision/visual capsules (not in the appendix, which uses meshes): they let the floor detect
    # a fall of any link other than the feet.
    capsules = {
        "hip_pitch": ("0 0 -0.05", "0 0 -0.25", 0.05),
        "knee": ("0 0 -0.05", "0 0 -0.25", 0.045),
    }
    lines: list[str] = []
    depth = 0
    for joint in LEG_JOINTS:
        pad = indent + "  " * depth
        name = f"{side}_{joint}"
        mass, com, inertia = link_inertial(joint, side)
        lo, hi = appendix_joint_range(joint, reflect)
        full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
        lines.append(f'{pad}<body name="{name}_link" pos="{_fmt(offsets[joint])}">')
        lines.append(
            f'{pad}  <joint name="{name}" axis="{_fmt(JOINT_AXES[joint])}" range="{lo:.10g} {hi:.10g}"/>'
        )
        lines.append(
            f'{pad}  <inertial pos="{_fmt(com)}" mass="{mass:.10g}" fullinertia="{_fmt(full)}"/>'
        )
        if joint in capsules:
            a, b, r = capsules[joint]
            lines.append(
                f'{pad}  <geom name="{name}_geom" type="capsule" fromto="{a} {b}" size="{r}" '
                f'class="body"/>'
            )
        depth += 1
    pad = indent + "  " * depth
    center, half = foot_box(side)
    lines.append(f'{pad}<body name="{side}_sole" pos="0 0 {-ANKLE_TO_SOLE:.10g}">')
    lines.append(f'{pad}  <inertial pos="0 0 0" mass="{SOLE_MASS}" diaginertia="1e-7 1e-7 1e-7"/>')
    lines.append(
        f'{pad}  <geom name="{side}_foot" type="box" pos="{_fmt(center)}" size="{_fmt(half)}" '
        f'class="foot"/>'
    )
    lines.append(f'{pad}  <site name="{side}_sole_site" pos="0 0 0" size="0.01"/>')
    lines.append(f"{pad}</body>")
    for d in range(depth - 1, -1, -1):
        lines.append(indent + "  " * d + "</body>")
    return "\n".join(lines)


def base_inertia() -> tuple[float, float, float]:
    """Principal inertia [kg m^2] of the uniform base box."""
    a, b, c = BASE_BOX
    m = BASE_MASS
    return (m / 12 * (b * b + c * c), m / 12 * (a * a + c * c), m / 12 * (a * a + b * b))


def mjcf_text(home_qpos: list[float] | None = None, home_ctrl: list[float] | None = None) -> str:
    """The MJCF of the model, as written to ``sim/models/legs.xml``.

    ``home_qpos`` (MuJoCo order, 19 values) adds the ``home`` keyframe, with servo set-points
    ``home_ctrl`` (12 values [rad]; default: the joint positions of ``home_qpos``).
    """
    base_z0 = HIP_DOWN + THIGH + SHANK + ANKLE_TO_SOLE
    actuators = []
    numerics = []
    for side in SIDES:
        for joint in LEG_JOINTS:
            name = f"{side}_{joint}"
            lo, hi = appendix_joint_range(joint, SIDES[side])
            actuators.append(
                f'    <position name="{name}" joint="{name}" kp="{KP:g}" '
                f'ctrlrange="{lo:.10g} {hi:.10g}" forcerange="{-EFFORT[joint]:g} {EFFORT[joint]:g}"/>'
            )
            numerics.append(f'    <numeric name="velocity_limit:{name}" data="{VELOCITY[joint]:g}"/>')
    sensors = []
    for side in SIDES:
        sensors.append(f'    <force name="{side}_ft_force" site="{side}_sole_site"/>')
        sensors.append(f'    <torque name="{side}_ft_torque" site="{side}_sole_site"/>')
    keyframe = ""
    if home_qpos is not None:
        ctrl = home_qpos[7:] if home_ctrl is None else home_ctrl
        keyframe = (
            "  <keyframe>\n"
            f'    <key name="home" qpos="{_fmt(home_qpos)}" ctrl="{_fmt(ctrl)}"/>\n'
            "  </keyframe>\n"
        )
    legs = "\n".join(_leg_xml(side, "      ") for side in SIDES)
    bi = base_inertia()
    return f"""<!--
  Legs of a 12-joint biped (floating base + two 6-joint legs), written for this project.
  The physical values (link lengths and offsets, masses, CoM offsets, inertias rotated into these
  world-aligned frames, joint ranges, effort and velocity limits, foot box) follow the published
  parameters in Appendix A of Y. Fan, "Biped walking control design based on Zero Moment Point
  dynamics", M.S. thesis, UIUC, 2017 (Reem-C lower body).  The base mass, the sole plane and the
  collision capsules are this project's choices; see sim/model_data.py, which generates this file.
  Frames: x forward, y left, z up at the zero configuration; units SI.
-->
<mujoco model="zmp_walk_legs">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP:g}" integrator="implicitfast" gravity="0 0 -9.81"/>
  <default>
    <joint damping="{DAMPING:g}" armature="{ARMATURE:g}"/>
    <position inheritrange="0"/>
    <default class="body">
      <geom contype="2" conaffinity="1" rgba="0.7 0.7 0.75 1"/>
    </default>
    <default class="foot">
      <geom contype="2" conaffinity="1" friction="{FRICTION:g} 0.02 0.001"
            solref="{SOLREF_TIMECONST:g} 1" rgba="0.3 0.3 0.35 1"/>
    </default>
    <default class="floor">
      <geom contype="1" conaffinity="2" friction="{FRICTION:g} 0.02 0.001"
            solref="{SOLREF_TIMECONST:g} 1" rgba="0.8 0.85 0.8 1"/>
    </default>
  </default>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="floor_grid" type="2d" builtin="checker" rgb1="0.82 0.86 0.82"
             rgb2="0.68 0.72 0.68" width="256" height="256"/>
    <material name="floor_grid" texture="floor_grid" texrepeat="10 10" texuniform="true"/>
  </asset>
  <custom>
{chr(10).join(numerics)}
  </custom>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" class="floor" material="floor_grid"/>
    <body name="base" pos="0 0 {base_z0:.10g}">
      <freejoint name="root"/>
      <inertial pos="{_fmt(BASE_COM)}" mass="{BASE_MASS:g}" diaginertia="{_fmt(bi)}"/>
      <geom name="base_geom" type="box" pos="{_fmt(BASE_COM)}" size="{_fmt(np.array(BASE_BOX) / 2)}"
            class="body"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
{legs}
    </body>
  </worldbody>
  <actuator>
{chr(10).join(actuators)}
  </actuator>
  <sensor>
{chr(10).join(sensors)}
  </sensor>
{keyframe}</mujoco>
"""


MODEL_DIR = Path(__file__).resolve().parent / "models"
MODEL_PATH = MODEL_DIR / "legs.xml"

HOME_COM_HEIGHT = 0.59  #: CoM height above the soles in ``home`` [m] (thesis h0)


def solve_home(com_height: float = HOME_COM_HEIGHT) -> list[float]:
    """``home`` qpos: soles flat on the floor at y = +-0.075 m, upright base, CoM ``com_height``
    above the soles and above the midpoint of the two sole frames.

    Solved once with MuJoCo's forward kinematics (base height, hip pitch and knee; the ankle pitch
    keeps the sole flat).
    """
    import mujoco
    from scipy.optimize import least_squares

    model = mujoco.MjModel.from_xml_string(mjcf_text())
    data = mujoco.MjData(model)
    qadr = {model.joint(i).name: model.jnt_qposadr[i] for i in range(model.njnt)}

    def qpos_of(x: np.ndarray) -> np.ndarray:
        z, hip, knee = x
        q = np.zeros(model.nq)
        q[2] = z
        q[3] = 1.0
        for side in SIDES:
            q[qadr[f"{side}_hip_pitch"]] = hip
            q[qadr[f"{side}_knee"]] = knee
            q[qadr[f"{side}_ankle_pitch"]] = -(hip + knee)
        return q

    def residual(x: np.ndarray) -> np.ndarray:
        data.qpos[:] = qpos_of(x)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        sole = data.site("left_sole_site").xpos
        com = data.subtree_com[0]
        return np.array([sole[2], com[0] - sole[0], com[2] - sole[2] - com_height])

    sol = least_squares(residual, np.array([0.75, -0.6, 1.2]), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    if np.max(np.abs(sol.fun)) > 1e-9:
        raise RuntimeError(f"home pose not found: residual {sol.fun}")
    q = qpos_of(sol.x)
    # Put the midpoint of the soles at the world origin in x.
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    q[0] -= data.site("left_sole_site").xpos[0]
    return [float(v) for v in q]


class HomeCtrlNotConvergedError(RuntimeError):
    """The gravity-offset fixed point of :func:`solve_home_ctrl` did not converge."""


def solve_home_ctrl(
    home_qpos: list[float],
    settle: float = 1.0,
    tol: float = 1e-4,
    max_iterations: int = 12,
) -> list[float]:
    """Servo set-points [rad] that hold the robot standing still at ``home_qpos``.

    A position servo gives ``tau = kp (ctrl - q)``, so ``ctrl = q_home + tau_g / kp`` where
    ``tau_g`` [N m] is the static joint load of the double stance.  The load depends on how the
    contacts share the weight, so it is taken from MuJoCo itself: from ``home_qpos`` with zero
    velocity the model is simulated ``settle`` [s] with the set-points ``ctrl``, then
    ``ctrl <- ctrl + (q_home - q_settled)`` (equivalently ``q_home + actuator_force / kp``) until
    the settled joints are within ``tol`` [rad] of ``q_home``.
    """
    import mujoco

    from sim.robots.mujoco_model import solve_home_ctrl as solve

    q_home = np.asarray(home_qpos, dtype=float)
    model = mujoco.MjModel.from_xml_string(mjcf_text(list(q_home)))
    try:
        ctrl = solve(model, q_home, settle, tol, max_iterations)
    except ValueError as exc:  # the builder's RobotDescriptionError
        raise HomeCtrlNotConvergedError(str(exc)) from exc
    return [float(v) for v in ctrl]


def write_model(path: Path = MODEL_PATH) -> None:
    """Regenerate the bundled MJCF with its ``home`` keyframe (pose and gravity-offset ctrl)."""
    home = solve_home()
    path.write_text(mjcf_text(home, solve_home_ctrl(home)))


if __name__ == "__main__":  # pragma: no cover
    write_model()
    print(f"wrote {MODEL_PATH.name}")
