"""The closed walking loop of figure 4.8 in MuJoCo (thesis 4.3, 5.1-5.2) and ``python -m sim walk``.

The walk is assembled from four pieces (:class:`WalkSimulation`): the MuJoCo plant
(:class:`sim.plant.MujocoPlant`: measure, apply a command, step), the simulator-free walking
controller (:class:`wbc_qp.walking.WalkingController`: measurement in, joint command out), the
fall monitor (:class:`sim.monitor.FallMonitor`) and the recorder (:class:`sim.recorder.WalkRecorder`),
run by the one episode loop (:class:`sim.episode.Episode`).

One run: stand in ``home``, shift the CoM over the first stance foot in double support, take
``steps`` steps, stop with both feet down and the CoM at rest between them. Per control tick
(default 1 kHz; the thesis ran 150 Hz; physics 1 ms):

1. **measure**: base state and joints from MuJoCo (:class:`sim.state.StateMap`), CoM position and
   velocity (Pinocchio), the force-torque ZMP (2.1) of :class:`sim.sensors.FootForceTorque`
   (optionally with seeded noise) low-passed by :class:`wbc_qp.ZmpLowPass` (4.17);
2. **replan** (4.3.1.1-4.3.1.2), once per step at its start, from the measured CoM (x, y) and the
   measured stance foot: :func:`lipm_opt.plan_step` (``thesis`` or ``measured`` velocity policy)
   gives the ZMP, the CoM and the quintic swing trajectory of the step; without replanning one
   plan of all the steps is made at the first step (section 5.1);
3. **stabilize** (4.10, corrected sign; WALKING_NOTES 1): ``ẋ_c = ẋ_ref + k_x e_xc - k_zx e_zx``,
   plus (this project, ``com_damping`` k_v, default 20) ``k_v (ẋ_ref - ẋ_c,measured)``;
4. **whole-body control** (4.12): :class:`wbc_qp.WholeBodyController` by QP or pseudo-inverse,
   ``q_ref = q + q̇ δt`` with δt the gain time (8 ms, a stiffness; WALKING_NOTES 2); CoM z to a
   constant reference (default; WALKING_NOTES 3) or to the height measured at each step start
   (the thesis' setting, ``constant_height=False``); swing foot to its quintic (velocity as
   feed-forward); feet flat and torso upright (4.5, 4.6);
5. **implementation notes** (4.3.1.5): stance-ankle compensator (4.14) added to q_ref, and the
   swing ankle made compliant around touchdown (a stiffness scale in the joint command, which the
   plant applies to its servos).

**Two additions of this project** (both can be switched off to run the thesis' controller,
see :data:`sim.scenarios.THESIS`). (a) With MuJoCo's P position servos, ``kp (q_ref - q) =
kp δt q̇`` is a torque, not a velocity: the whole-body mode is a spring (kp δt K) with only the
joint damping, which rings at about 2 Hz. The velocity term ``k_v (ẋ_ref - ẋ_c)`` damps it.
(b) ``load_feedforward``: the servo offset τ/kp that holds the planned load, the joint torques of
the LIPM contact wrench (force M (ẍ_ref - g), centre of pressure at the reference ZMP), as the
``home`` keyframe's ctrl holds gravity; the thesis' servos had no integral action to speak of
(table A.1: I = 1 against P = 3000). Together they bring the CoM error from about 11 mm to 3 mm
RMS and keep the measured ZMP off the foot edges.

**Double support.** The base of the stance-fixed kinematics is the foot that carried the single
support before (the loaded one); the landed foot is held at its touchdown placement by its task.
With a fixed base foot instead, the unloaded landed foot slid 3 cm per step.

**Phases.** ``settle`` (hold ``home``), ``start`` (double support: a LIPM reference that starts at
rest and reaches, at the first step's start, the ZMP on the first stance foot and the unstable
component x_u = x_c + ẋ_c/ω that the first step's plan is bounded for; the CoM moves about 3 cm
toward the stance foot), then each step: single support (the swing foot follows its quintic) and
double support (from the planned touchdown, or earlier when the force-torque sensor of the swing
foot reports contact after ``touchdown_min_fraction`` of the swing), then the stop step
(:func:`lipm_opt.plan_stop`: the last foot lands a normal step ahead and the ZMP ends midway
between the feet) and a final ``hold``.

**Turning** (beyond the thesis; its future work asks for it): ``turn_per_step`` ψ_t [rad]. Each
step is planned in the frame of the stance foot's commanded heading ψ_k = k ψ_t
(:func:`lipm_opt.replan.plan_in_heading`: the measured CoM and the stance ZMP rotated by
R_z(-ψ_k), :func:`lipm_opt.plan_step` unchanged, the ZMP, CoM, swing and footholds rotated
back), so Δx runs along the stance foot and Δy across it; the swing foot yaws from its heading
to ψ_k + ψ_t (quintic of table 4.4, its rate as angular feed-forward), the held feet keep their
headings and the torso yaw reference is the mean of the feet headings. The stop step lands
parallel to the stance foot. |ψ_t| <= 20° (hip yaw). ψ_t = 0 is the straight walk, bit for bit.

**Falls** end the run (never an exception; :class:`sim.monitor.FallCause`): the base below
``fall_base_height``, a robot geom other than the feet touching anything, the filtered ZMP
outside the support polygon (convex hull of the foot rectangles in contact) for longer than
``zmp_grace_time``, a non-finite state, or a controller error (e.g. a singular Jacobian of the
pseudo-inverse).

Public API::

    from sim.walk import WalkParameters, run_walk
    report = run_walk(WalkParameters(steps=10, controller="qp"))
    turn = run_walk(WalkParameters(steps=9, turn_per_step=math.radians(10)))  # 90° left
    print(report.format())          # readable summary
    report.summary()                # dict with the JSON fields
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import mujoco
import numpy as np

from lipm_opt.reference import LipmReference, hold_reference, start_reference
from lipm_opt.swing import MAX_CRUISE
from sim.cli import number_arg
from sim.episode import Episode, Hook
from sim.imu import ImuNoise
from sim.monitor import FallCause, FallMonitor
from sim.plant import MujocoPlant, PlantViews
from sim.recorder import WalkRecorder
from sim.sensors import FootSensorParams
from wbc_qp.limits import drive_speed_limits
from wbc_qp.walking import (
    MAX_TURN_PER_STEP,
    PHASE_NAMES,
    Phase,
    WalkingController,
    WalkingParameterError,
    WalkingParameters,
    WalkingRobot,
    check_number,
    polygon_margin,
    polygon_margins,
    rectangle_margins,
)
from wbc_qp.walking.parameters import MAX_STEPS
from wbc_qp.walking.stepping import stepping_limits, swing_speed

__all__ = [
    "MAX_TURN_PER_STEP",
    "PHASES",
    "LipmReference",
    "WalkParameterError",
    "WalkParameters",
    "WalkReport",
    "WalkSimulation",
    "hold_reference",
    "polygon_margin",
    "polygon_margins",
    "rectangle_margins",
    "run_walk",
    "start_reference",
]

SIDES = ("left", "right")
#: Phase names of the log's phase codes, in order (:class:`wbc_qp.walking.Phase`).
PHASES = PHASE_NAMES

#: Errors of the walk's parameters (the controller's and the simulation's).
WalkParameterError = WalkingParameterError


@dataclass(frozen=True)
class WalkParameters(WalkingParameters):
    """A simulated walk: the controller's :class:`wbc_qp.walking.WalkingParameters` (gait,
    gains, phases; see there) plus the simulation's own settings, SI units.

    Sensing and falls
        ``ft_force_noise`` [N], ``ft_torque_noise`` [N m] (Gaussian, ``seed``); IMU
        ``imu_orientation_noise`` [rad] (random rotation per reading), ``imu_gyro_noise``
        [rad/s] and a constant ``imu_gyro_bias`` (3,) [rad/s] (:class:`sim.imu.ImuNoise`, seeded
        by ``seed``), which matter with ``base_state="estimated"``;
        ``fall_base_height`` [m] (None: 2/3 of the robot's base height at home, to the mm);
        ``zmp_grace_time`` [s]; ``log_rate`` [Hz] of the recorded series.
    Robot
        ``robot``: ``"legs"`` (the bundled model) or another name of :func:`sim.robots.get_robot`
        / the path of a user's description file; ``terrain`` (:func:`sim.terrain.parse_terrain`,
        e.g. ``"plate:0.01@1.0"``: ground the controller does not know, empty for flat);
        :func:`walk_parameters` gives a robot's
        defaults (its description's ``[walk]`` table, the step width from its sole spacing, the
        fall height at 2/3 of its home base height).
    """

    ft_force_noise: float = 0.0
    ft_torque_noise: float = 0.0
    imu_orientation_noise: float = 0.0
    imu_gyro_noise: float = 0.0
    imu_gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0
    robot: str = "legs"
    terrain: str = ""
    fall_base_height: float | None = None
    zmp_grace_time: float = 0.2
    log_rate: float = 100.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("ft_force_noise", self.ft_force_noise, 0.0, 100.0, "N")
        check_number("ft_torque_noise", self.ft_torque_noise, 0.0, 10.0, "N m")
        check_number("imu_orientation_noise", self.imu_orientation_noise, 0.0, 0.1, "rad")
        check_number("imu_gyro_noise", self.imu_gyro_noise, 0.0, 1.0, "rad/s")
        b = self.imu_gyro_bias
        if not (isinstance(b, tuple | list) and len(b) == 3):
            raise WalkParameterError(f"imu_gyro_bias must be 3 numbers [rad/s], got {b!r}")
        for i, value in enumerate(b):
            check_number(f"imu_gyro_bias[{i}]", value, -0.1, 0.1, "rad/s")
        object.__setattr__(self, "imu_gyro_bias", tuple(float(x) for x in b))
        if self.fall_base_height is not None:
            check_number("fall_base_height", self.fall_base_height, 0.0, 3.0, "m", open_low=True)
        if self.terrain:
            from sim.terrain import parse_terrain

            try:
                parse_terrain(self.terrain, "terrain")
            except ValueError as exc:
                raise WalkParameterError(str(exc)) from exc
        if not isinstance(self.robot, str) or not self.robot:
            raise WalkParameterError(
                f"robot must be a robot name or a description path, got {self.robot!r}"
            )
        check_number("zmp_grace_time", self.zmp_grace_time, 0.0, 5.0, "s")
        check_number("log_rate", self.log_rate, 1.0, self.control_rate, "Hz")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise WalkParameterError(f"seed must be an integer, got {self.seed!r}")

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)


# ------------------------------------------------------------------------------------- report
@dataclass
class WalkReport:
    """Outcome of a walk (SI units); :meth:`summary` gives the JSON fields."""

    params: WalkParameters
    steps_completed: int = 0
    stopped: bool = False
    fell: bool = False
    fall_time: float | None = None
    fall_cause: FallCause | None = None
    fall_detail: str | None = None
    sim_time: float = 0.0
    wall_time: float = 0.0
    metrics: dict[str, Any] = field(default_factory=dict)
    steps: list[dict[str, Any]] = field(default_factory=list)
    log: dict[str, np.ndarray] = field(default_factory=dict)
    foot_half_size: tuple[float, float] | None = None
    foot_offset: dict[str, tuple[float, float]] | None = None

    @property
    def real_time_factor(self) -> float:
        """Simulated over wall-clock time of the loop."""
        return self.sim_time / self.wall_time if self.wall_time > 0.0 else math.nan

    def summary(self) -> dict[str, Any]:
        """The JSON fields (issue 5) and the parameters; NaN/inf become None."""
        out: dict[str, Any] = {
            "steps_requested": self.params.steps,
            "steps_completed": self.steps_completed,
            "stopped": self.stopped,
            "fell": self.fell,
            "fall_time": self.fall_time,
            "fall_cause": None if self.fall_cause is None else self.fall_cause.value,
            "fall_detail": self.fall_detail,
        }
        out.update(self.metrics)
        out.update(
            sim_time=self.sim_time,
            wall_time=self.wall_time,
            real_time_factor=self.real_time_factor,
            parameters=self.params.to_dict(),
            step_records=self.steps,
        )
        return _jsonable(out)

    def format(self) -> str:
        """A readable summary."""
        p, m = self.params, self.metrics
        mm = 1e3

        def f(key: str, scale: float = 1.0, fmt: str = ".2f") -> str:
            v = m.get(key)
            return "n/a" if v is None or not math.isfinite(v) else format(v * scale, fmt)

        status = (
            f"FELL at t = {self.fall_time:.3f} s ({self.fall_cause.value}"
            + (f": {self.fall_detail})" if self.fall_detail else ")")
            if self.fell
            else ("stopped, standing" if self.stopped else "completed")
        )
        rows = [
            f"walk: {p.controller}{'/' + p.qp_solver if p.controller == 'qp' else ''}, "
            f"T = {p.period:g} s, r = {p.double_support_ratio:g}, d_ss = {p.single_support_length:g} m, "
            f"Δx = {p.step_length:g} m (foot advance d_ss + Δx = "
            f"{p.single_support_length + p.step_length:.3g} m), policy {p.velocity_policy}, "
            f"stabilizer {'on' if p.stabilizer else 'off'}, replan {'on' if p.replan else 'off'}, "
            f"z_ref {'constant' if p.constant_height else 'reset per step'}, {p.control_rate:g} Hz",
            f"  steps                {self.steps_completed} / {p.steps} completed; {status}",
            f"  distance             {f('distance', 1.0, '.3f')} m forward, mean speed "
            f"{f('mean_speed', 1.0, '.3f')} m/s (steady {f('steady_speed', 1.0, '.3f')} m/s), "
            f"mean step {f('mean_step_length', 1.0, '.3f')} m",
            f"  CoM RMS error        xy {f('com_rms_xy', mm)} mm, z {f('com_rms_z', mm)} mm",
            f"  ZMP RMS error        xy {f('zmp_rms_xy', mm)} mm (filtered), "
            f"raw {f('zmp_rms_xy_raw', mm)} mm",
            f"  ZMP margin min       {f('zmp_margin_min', mm)} mm (raw F/T), "
            f"{f('zmp_margin_min_filtered', mm)} mm (filtered; < 0: outside the support)",
            *(
                [
                    "                       the filtered ZMP lags (low-pass 4.17): at each liftoff "
                    "the support shrinks to the stance foot a few ms before it follows (a fall "
                    f"needs {p.zmp_grace_time:g} s outside)"
                ]
                if (m.get("zmp_margin_min_filtered") or 0.0) < 0.0
                and not (self.fell and self.fall_cause == FallCause.ZMP_OUTSIDE_SUPPORT)
                else []
            ),
            f"  swing RMS error      {f('swing_rms', mm)} mm",
            f"  landing error        max {f('landing_error_max', mm, '.1f')} mm, RMS "
            f"{f('landing_error_rms', mm, '.1f')} mm (touchdown placement vs the swing's target, "
            f"{m.get('landing_steps', 0)} steps)",
            *(
                [
                    f"  base estimate        error max {f('base_error_max', mm)} mm, final "
                    f"{f('base_error_final', mm)} mm, RMS {f('base_error_rms', mm)} mm"
                ]
                if p.base_state == "estimated"
                else []
            ),
            f"  tick                 median {f('tick_us_median', 1.0, '.0f')} µs, "
            f"p90 {f('tick_us_p90', 1.0, '.0f')} µs; QP fallbacks {m.get('qp_fallbacks', 0)}",
            f"  effort at limit      {effort_line(m.get('effort_saturation') or {})}",
        ]
        if p.feedback_rate > 0.0:
            rows.append(f"  feedback stepping    {feedback_line(p, m)}")
        if p.ground_adaptation:
            rows.append(
                f"  unknown ground       edge releases {m.get('edge_releases', 0)} (stance feet let "
                "turn onto the ground beyond an edge under the sole: edge_release_tilt)"
            )
        if p.turn_per_step != 0.0 and "final_feet_yaw" in m:
            cl, cr = (math.degrees(v) for v in m["commanded_feet_yaw"])
            rows.append(
                f"  turn                 {math.degrees(p.turn_per_step):g}°/step; feet commanded "
                f"{cl:.1f}° / {cr:.1f}° (left / right), measured within "
                f"{math.degrees(m['final_yaw_error']):.2f}°; CoM path {m['path_length']:.3f} m"
            )
        if self.stopped:
            rows.append(
                f"  final                CoM {f('final_com_offset', mm)} mm from the feet midpoint, "
                f"speed {f('final_com_speed', mm)} mm/s"
            )
        rows.append(
            f"  time                 {self.sim_time:.2f} s simulated in {self.wall_time:.2f} s "
            f"(real-time factor {self.real_time_factor:.2f})"
        )
        return "\n".join(rows)


def effort_line(saturation: dict[str, float], top: int = 3) -> str:
    """The report's line of drives at their effort limit: the ``top`` joints by fraction of the
    control ticks (``saturation``: joint name -> fraction), or "none"."""
    hot = sorted(((v, k) for k, v in saturation.items() if v > 0.0), reverse=True)
    if not hot:
        return "none (no drive reached its effort limit)"
    shown = ", ".join(f"{k} {100.0 * v:.1f} %" for v, k in hot[:top])
    more = f" (+{len(hot) - top} more joints)" if len(hot) > top else ""
    return f"{shown} of the control ticks{more}"


#: Walking steps left out at the start of :func:`steady_speed` (the acceleration from rest).
STEADY_SKIP = 2


def steady_speed(records: list[dict[str, Any]]) -> float:
    """Steady walking speed [m/s] of a walk's step records, start and stop excluded: the length
    of the CoM's path through the starts of every other walking step (same stance side, so the
    lateral sway cancels; a turning walk's chords follow its arc) from step
    :data:`STEADY_SKIP` on, over the time between its ends. NaN with fewer than STEADY_SKIP + 3
    walking steps started (one stride in the window)."""
    walking = [r for r in records if not r["stop"]]
    pts = walking[STEADY_SKIP::2]
    if len(pts) < 2:
        return math.nan
    com = np.array([r["com"][:2] for r in pts])
    path = float(np.linalg.norm(np.diff(com, axis=0), axis=1).sum())
    return path / (pts[-1]["t0"] - pts[0]["t0"])


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def landing_errors(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Horizontal distance [m] between each step's touchdown placement (the controller's sole at
    touchdown) and where its swing was sent then (the planned or last replanned landing): the
    largest, the RMS and the number of steps that touched down. A swing that lags its reference
    and overshoots, or touches down early, shows here (NaN with no touchdown)."""
    errs = [
        math.dist(r["landing"], r["landing_target"])
        for r in records
        if r.get("landing") is not None and r.get("landing_target") is not None
    ]
    if not errs:
        return {"landing_error_max": math.nan, "landing_error_rms": math.nan, "landing_steps": 0}
    return {
        "landing_error_max": max(errs),
        "landing_error_rms": math.sqrt(sum(e * e for e in errs) / len(errs)),
        "landing_steps": len(errs),
    }


# --------------------------------------------------------------------------------- simulation
def walking_robot(desc: Any, pin_model: Any, plant: MujocoPlant) -> WalkingRobot:
    """The :class:`~wbc_qp.walking.WalkingRobot` of a robot description: its sole frames, foot
    rectangles and base frame, the plant's servo stiffness, the simulated drives' speed bound
    effort / damping as velocity limits (:func:`wbc_qp.limits.drive_speed_limits`: the plant's,
    not the rated ``velocity_limits``, which the plant does not enforce; Pinocchio's joint order),
    the swing speed scale from the same drive speeds and the turn limit from its hip-yaw range."""
    names = [pin_model.names[j] for j in range(2, pin_model.njoints)]
    speed = drive_speed_limits(
        np.array([desc.effort_limits[n] for n in names]),
        np.array([desc.joint_damping[n] for n in names]),
    )
    return WalkingRobot(
        model=pin_model,
        sole_frames=desc.pin_sole_frames,
        feet=dict(desc.feet),
        base_frame=desc.base_frame,
        servo_kp=plant.servo_kp(),
        velocity_limits=speed,
        max_turn_per_step=_turn_limit(desc),
        stepping_limits=stepping_limits(desc),
        swing_speed=swing_speed(desc, dict(zip(names, speed.tolist(), strict=True))),
    )


def walk_parameters(robot: str = "legs", **overrides: Any) -> WalkParameters:
    """A robot's default walk: its description's ``[walk]`` values, then ``overrides`` (the step
    width and the fall height default to the robot's sole spacing and 2/3 of its base height)."""
    from sim.robots import get_robot

    kw: dict[str, Any] = dict(get_robot(robot).walk)
    kw.update(overrides)
    return WalkParameters(robot=robot, **kw)


def _turn_limit(desc: Any) -> float:
    """Largest turn per step [rad]: 2/3 of the smallest hip-yaw range bound (20° for the bundled
    legs' (-45°, 30°)), at most :data:`MAX_TURN_PER_STEP`."""
    bound = min(min(-lo, hi) for lo, hi in desc.hip_yaw_range.values())
    return min(MAX_TURN_PER_STEP, 2.0 / 3.0 * bound)


class WalkSimulation(PlantViews):
    """A walk in MuJoCo: plant, walking controller, fall monitor and recorder on one episode loop.

    Call :meth:`step` (one physics step, the controller when a tick is due) until it returns
    False, or :meth:`run`. :meth:`report` gives the outcome at any time. ``hooks`` act on the
    plant around each physics step (see :class:`sim.episode.Hook`).
    """

    def __init__(
        self,
        params: WalkParameters | None = None,
        model: mujoco.MjModel | None = None,
        hooks: list[Hook] | None = None,
    ) -> None:
        self.params = p = params or WalkParameters()
        sensors = FootSensorParams(
            force_noise_std=p.ft_force_noise, torque_noise_std=p.ft_torque_noise, seed=p.seed
        )
        imu = ImuNoise(p.imu_orientation_noise, p.imu_gyro_noise, p.imu_gyro_bias, p.seed)
        from sim.robots import get_robot
        from sim.robots.mujoco_model import build_mujoco

        #: The robot's description (``params.robot``: a registered name or a file).
        self.description = desc = get_robot(p.robot)
        pm = desc.build_pinocchio()
        if model is not None:
            m = model
        elif p.terrain:
            from sim.terrain import parse_terrain, terrain_model

            m = terrain_model(parse_terrain(p.terrain, "terrain"), p.robot)
        else:
            m = build_mujoco(desc, pm)
        self.plant = MujocoPlant(m, pm, desc.base_frame, sensors, imu)
        self.robot = walking_robot(desc, pm, self.plant)
        self.controller = WalkingController(self.robot, p, self.plant.measure(noise=False))
        fall = p.fall_base_height
        if fall is None:
            fall = round(2.0 / 3.0 * self.plant.base_height(), 3)
        #: Base height [m] below which the walk has fallen.
        self.fall_base_height = fall
        self.monitor = FallMonitor(self.plant, fall, p.zmp_grace_time, round(p.control_rate / 200.0))
        log_every = max(1, round(p.control_rate / p.log_rate))
        self.recorder = WalkRecorder(self.plant, log_every, self._expected_ticks())
        self.episode = Episode(
            self.plant, self.controller, self.monitor, self.recorder, p.control_rate, hooks
        )

    # Read-only views of the pieces (the controller's state; model and data: PlantViews).
    @property
    def state_map(self) -> Any:
        return self.plant.state_map

    @property
    def wbc(self) -> Any:
        return self.controller.wbc

    @property
    def phase(self) -> Phase:
        return self.controller.phase

    @property
    def stance(self) -> str:
        return self.controller.stance

    @property
    def step_index(self) -> int:
        return self.controller.step_index

    @property
    def step_t0(self) -> float:
        return self.controller.step_t0

    @property
    def touchdown_time(self) -> float:
        return self.controller.touchdown_time

    @property
    def fell(self) -> bool:
        return self.episode.fall is not None

    @property
    def finished(self) -> bool:
        return self.episode.done

    def _expected_ticks(self) -> int:
        p = self.params
        total = p.settle_time + p.start_duration + p.steps * p.period
        if p.stop:
            total += p.stop_period + p.hold_time
        return math.ceil(total * p.control_rate) + 2

    def step(self) -> bool:
        """One physics step, with a control tick when one is due; False once the run has ended."""
        return self.episode.step()

    def run(self, viewer: bool = False, video: str | None = None) -> WalkReport:
        """Run to the end (or the fall); optionally in the viewer or recording ``video``
        (:func:`run_recorded`: the report is taken at the run's end, whatever is shown after)."""
        if viewer or video is not None:
            return run_recorded(self, viewer, video)
        if not self.episode.done:
            self.episode.run()
        return self.report()

    # ------------------------------------------------------------------ report
    def report(self) -> WalkReport:
        """The outcome so far."""
        p = self.params
        ctrl, ep, plant = self.controller, self.episode, self.plant
        metrics = self.recorder.metrics()
        metrics["qp_fallbacks"] = int(ctrl.wbc.stats.fallbacks)
        metrics["qp_failures"] = int(ctrl.wbc.stats.qp_failures)
        metrics["replans"] = int(ctrl.replans)
        metrics["replans_infeasible"] = int(ctrl.replans_infeasible)
        metrics["touchdown_replans"] = int(ctrl.touchdown_replans)
        metrics["touchdown_replans_infeasible"] = int(ctrl.touchdown_replans_infeasible)
        metrics["retimed_replans"] = int(ctrl.retimed_replans)
        metrics["edge_releases"] = int(ctrl.edge_releases)
        metrics.update(landing_errors(ctrl.step_records))
        sat = plant.effort_saturation()
        metrics["effort_saturation"] = sat
        top = max(sat, key=sat.__getitem__) if sat else None
        metrics["effort_saturation_max"] = sat[top] if top is not None else 0.0
        metrics["effort_saturation_joint"] = top if top is not None and sat[top] > 0.0 else None
        end = ep.end_time if ep.end_time is not None else plant.time
        com = plant.com()
        if ctrl.walk_start_x is not None:
            dist = float(com[0]) - ctrl.walk_start_x
            walk_time = max(end - ctrl.t_first_step, 1e-9)
            metrics["distance"] = dist
            metrics["mean_speed"] = dist / walk_time
        records = ctrl.step_records
        metrics["steady_speed"] = steady_speed(records)
        lengths = [r["step_length"][0] for r in records if not r["stop"]]
        metrics["mean_step_length"] = (
            float(np.mean(lengths)) + p.single_support_length if lengths else math.nan
        )
        sites = plant.sole_site
        if ctrl.turning:
            xm = self.data.site_xmat[sites]
            yaws = [math.atan2(r[3], r[0]) for r in xm]
            metrics["final_feet_yaw"] = yaws
            metrics["commanded_feet_yaw"] = [ctrl.heading[s] for s in SIDES]
            err = [
                (y - ctrl.heading[s] + math.pi) % (2.0 * math.pi) - math.pi
                for y, s in zip(yaws, SIDES, strict=True)
            ]
            metrics["final_yaw_error"] = max(abs(e) for e in err)
            pts = [r["com"] for r in records] + [com[:2].tolist()]
            metrics["path_length"] = float(np.linalg.norm(np.diff(np.array(pts), axis=0), axis=1).sum())
        if ctrl.stopped:
            feet = self.data.site_xpos[sites, :2]
            mid = feet.mean(axis=0)
            mujoco.mj_subtreeVel(self.model, self.data)
            metrics["final_com_offset"] = float(np.linalg.norm(com[:2] - mid))
            metrics["final_com_speed"] = float(np.linalg.norm(self.data.subtree_linvel[0, :2]))
        fall = ep.fall
        g = plant.foot_geom
        return WalkReport(
            params=p,
            steps_completed=ctrl.steps_completed,
            stopped=ctrl.stopped,
            fell=fall is not None,
            fall_time=None if fall is None else fall.time,
            fall_cause=None if fall is None else fall.cause,
            fall_detail=None if fall is None else fall.detail,
            sim_time=end,
            wall_time=ep.wall_time,
            metrics=metrics,
            steps=records,
            log=self.recorder.log(),
            foot_half_size=(float(self.model.geom_size[g[0], 0]), float(self.model.geom_size[g[0], 1])),
            foot_offset={
                s: (float(self.model.geom_pos[i, 0]), float(self.model.geom_pos[i, 1]))
                for s, i in zip(SIDES, g, strict=True)
            },
        )


def run_walk(
    params: WalkParameters | None = None, viewer: bool = False, video: str | None = None
) -> WalkReport:
    """Build a :class:`WalkSimulation` and run it to the end (:func:`run_recorded`: a viewer or a
    video does not change the report)."""
    return run_recorded(WalkSimulation(params), viewer, video)


# ---------------------------------------------------------------------------------------- CLI
#: The largest ``--seed`` (numpy's generators take any non-negative integer; 2**32 - 1 keeps the
#: JSON portable).
MAX_SEED = 2**32 - 1

#: The flag of each WalkParameters field set from the command line (for the errors).
FIELD_FLAGS: dict[str, str] = {
    "controller": "--controller",
    "qp_solver": "--qp-solver",
    "steps": "--steps",
    "period": "--period",
    "double_support_ratio": "--double-support-ratio",
    "single_support_length": "--single-support-length",
    "step_length": "--step-length",
    "step_width": "--step-width",
    "swing_height": "--swing-height",
    "swing_cruise": "--swing-cruise",
    "turn_per_step": "--turn",
    "velocity_policy": "--velocity-policy",
    "control_rate": "--control-rate",
    "gain_time": "--gain-time",
    "seed": "--seed",
    "ft_force_noise": "--ft-noise",
    "ft_torque_noise": "--ft-torque-noise",
    "zmp_constraint": "--zmp-constraint",
    "load_feedforward": "--load-feedforward",
    "base_state": "--base-state",
    "imu_orientation_noise": "--imu-noise",
    "imu_gyro_noise": "--gyro-noise",
    "imu_gyro_bias": "--gyro-bias",
    "terrain": "--terrain",
    "feedback_rate": "--feedback-rate",
    "feedback_free_time": "--feedback-free-time",
    "feedback_period_range": "--feedback-period-range",
    "speed_profile": "--speed-profile",
    "stop_min_period": "--stop-min-period",
    "base_angular_velocity": "--base-angular-velocity",
}


def feedback_line(p: WalkParameters, metrics: dict[str, Any]) -> str:
    """Feedback stepping in words: rate, the replans and the infeasible ones, the touchdown
    replans, and the step timing (with ``feedback_free_time="infeasible"`` the replans retimed),
    from a walk's ``metrics`` (:meth:`WalkReport.format`, ``sim push``)."""
    m = metrics
    timing = p.feedback_timing()
    if p.feedback_free_time == "infeasible":
        timing += f": {m.get('retimed_replans', 0)} replans retimed"
    return (
        f"{p.feedback_rate:g} Hz: {m.get('replans', 0)} replans "
        f"({m.get('replans_infeasible', 0)} infeasible), {m.get('touchdown_replans', 0)} "
        f"at touchdown ({m.get('touchdown_replans_infeasible', 0)} infeasible); {timing}"
    )


def flag_message(exc: BaseException) -> str:
    """The message of a parameter error with the API field names replaced by their flags."""
    import re

    text = str(exc)
    for name, flag in sorted(FIELD_FLAGS.items(), key=lambda kv: -len(kv[0])):
        text = re.sub(rf"(?<![\w-]){name}\b", flag, text)
    return text


def turn_limit_deg(robot: str) -> float:
    """The largest ``--turn`` [deg] of a robot (2/3 of its smallest hip-yaw bound, at most 20°)."""
    if robot == "legs":
        return math.degrees(MAX_TURN_PER_STEP)
    from sim.robots import get_robot

    return math.degrees(_turn_limit(get_robot(robot)))


def parameters_from_args(args: argparse.Namespace) -> WalkParameters:
    """The :class:`WalkParameters` of parsed ``walk`` arguments.

    Raises :class:`sim.cli.CliInputError` (a ValueError) whose message names the flag: the robot,
    ``--turn`` in degrees against the robot's limit, the flag combinations, then any parameter
    error of :class:`WalkParameters` with its field names replaced by the flags.
    """
    from sim.cli import CliInputError, resolve_robot

    resolve_robot(args.robot)  # --robot: unknown name, not a description, package missing
    if args.turn:
        limit = turn_limit_deg(args.robot)
        if not abs(args.turn) <= limit + 1e-9:
            raise CliInputError(
                f"--turn must be in [-{limit:.4g}, {limit:.4g}] deg per step for robot "
                f"{args.robot!r} (2/3 of its hip-yaw range), got {args.turn:g}"
            )
        if args.no_replan:
            raise CliInputError(
                "--turn needs replanning: drop --no-replan (the one-shot plan is straight)"
            )
    if args.zmp_constraint and args.controller != "qp":
        raise CliInputError("--zmp-constraint needs --controller qp")
    kw: dict[str, Any] = {
        "controller": args.controller,
        "qp_solver": args.qp_solver,
        "steps": args.steps,
        "period": args.period,
        "double_support_ratio": args.double_support_ratio,
        "single_support_length": args.single_support_length,
        "step_length": args.step_length,
        "step_width": args.step_width,
        "swing_height": args.swing_height,
        "swing_cruise": args.swing_cruise,
        "stabilizer": not args.no_stabilizer,
        "replan": not args.no_replan,
        "constant_height": args.constant_height,
        "velocity_policy": args.velocity_policy,
        "control_rate": args.control_rate,
        "gain_time": args.gain_time,
        "seed": args.seed,
        "ft_force_noise": args.ft_noise,
        "ft_torque_noise": args.ft_torque_noise,
        "zmp_constraint": args.zmp_constraint,
        "load_feedforward": args.load_feedforward,
        "stop": not args.no_stop,
        "stop_min_period": args.stop_min_period,
        "robot": args.robot,
        "base_state": args.base_state,
        "imu_orientation_noise": args.imu_noise,
        "imu_gyro_noise": args.gyro_noise,
        "imu_gyro_bias": tuple(args.gyro_bias),
        "terrain": args.terrain,
        "ground_adaptation": args.ground_adaptation,
        **feedback_arguments(args),
        "base_angular_velocity": args.base_angular_velocity,
        "speed_profile": args.speed_profile,
    }
    if args.turn:
        kw["turn_per_step"] = math.radians(args.turn)
    if kw["base_angular_velocity"] is None:  # the robot's choice, else the parameters' default
        del kw["base_angular_velocity"]
    try:
        if args.robot == "legs":
            params = WalkParameters(**kw)
        else:
            # Flags left at the bundled defaults take the robot's defaults (walk_parameters).
            d = WalkParameters()
            given = {k: v for k, v in kw.items() if k == "robot" or v != getattr(d, k)}
            given.pop("robot")
            params = walk_parameters(args.robot, **given)
    except WalkParameterError as exc:
        raise CliInputError(flag_message(exc)) from exc
    return params


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The walk options (shared with ``sim bench`` for its overrides); every number is checked
    against the range of its :class:`WalkParameters` field when parsed."""
    d = WalkParameters()
    p.add_argument(
        "--robot", default="legs", metavar="NAME|FILE",
        help="robot: a name of 'python -m sim robots' (legs, talos) or a description file (legs)",
    )  # fmt: skip
    p.add_argument("--controller", choices=("qp", "pinv"), default=d.controller, help="WBC (default qp)")
    p.add_argument("--qp-solver", default=d.qp_solver, metavar="NAME", help="qpsolvers name (osqp)")
    p.add_argument(
        "--steps", type=number_arg(int, "--steps", 0, MAX_STEPS), default=d.steps,
        help=f"walking steps, 0..{MAX_STEPS} (10), and a straight walk within the planner's "
        "±1000 m: at most floor(999 m / (d_ss + Δx)) - 2 steps (3994 at the default 0.25 m; a "
        "turning walk circles); memory is bounded (decimated logs, about 1.5 kB per step "
        "record), time is not: 3994 steps of 1 s take about 33 min at a real-time factor of 2",
    )  # fmt: skip
    p.add_argument(
        "--period", type=number_arg(float, "--period", 0.2, 5.0, "s"), default=d.period,
        help="T [s], 0.2..5 (1.0)",
    )  # fmt: skip
    p.add_argument(
        "--double-support-ratio",
        type=number_arg(float, "--double-support-ratio", 0.0, 0.9, open_low=True),
        default=d.double_support_ratio, metavar="R", help="r = T_ds / T, (0, 0.9] (0.1)",
    )  # fmt: skip
    p.add_argument(
        "--single-support-length",
        type=number_arg(float, "--single-support-length", -0.1, 0.15, "m"),
        default=d.single_support_length, metavar="D", help="d_ss [m], -0.1..0.15 (0.05)",
    )  # fmt: skip
    p.add_argument(
        "--step-length", type=number_arg(float, "--step-length", -0.3, 0.6, "m"),
        default=d.step_length, metavar="DX",
        help="desired double-support ZMP shift Δx [m], -0.3..0.6 (0.2); the foot advances d_ss + Δx",
    )  # fmt: skip
    p.add_argument(
        "--step-width", type=number_arg(float, "--step-width", 0.0, 0.4, "m"), default=d.step_width,
        metavar="DY", help="lateral ZMP shift |Δy| [m], 0..0.4 (default: the robot's sole spacing)",
    )  # fmt: skip
    p.add_argument(
        "--swing-height", type=number_arg(float, "--swing-height", 0.0, 0.2, "m", open_low=True),
        default=d.swing_height, metavar="H", help="swing apex h_sw [m], (0, 0.2] (0.05)",
    )  # fmt: skip
    p.add_argument(
        "--swing-cruise", type=_cruise_arg, default=d.swing_cruise, metavar="C|auto",
        help=f"fraction of the swing at constant horizontal speed, 0..{MAX_CRUISE:g} (0: the "
        "thesis' quintic, table 4.3), or auto (default): the quintic while its peak foot speed "
        f"stays within {d.swing_speed_fraction:g} x leg length x hip-pitch drive speed, else "
        "just enough cruise",
    )  # fmt: skip
    lim = math.degrees(MAX_TURN_PER_STEP)
    p.add_argument(
        "--turn", type=number_arg(float, "--turn", -lim, lim, "deg"), default=0.0,
        metavar="DEG_PER_STEP",
        help=f"heading change per step [deg], |.| <= {lim:g} (less for a robot with a smaller "
        "hip-yaw range), positive left (0: straight)",
    )  # fmt: skip
    p.add_argument("--no-stabilizer", action="store_true", help="CoM by the WBC's P law (4.8) only")
    p.add_argument("--no-replan", action="store_true", help="plan all steps once (section 5.1)")
    p.add_argument(
        "--constant-height", action=argparse.BooleanOptionalAction, default=d.constant_height,
        help="z_c,ref constant (default); --no-constant-height resets it to the measured CoM "
        "height at each step start, the thesis' 30-step setting (ratchets)",
    )  # fmt: skip
    p.add_argument(
        "--velocity-policy", choices=("thesis", "measured"), default=d.velocity_policy,
        help="initial CoM velocity of each replanned reference (thesis: 4.15, derived offsets)",
    )  # fmt: skip
    p.add_argument(
        "--control-rate", type=number_arg(float, "--control-rate", 50.0, 1000.0, "Hz"),
        default=d.control_rate, metavar="HZ",
        help="control rate [Hz], 50..1000 (1000; the thesis ran 150)",
    )  # fmt: skip
    p.add_argument(
        "--gain-time", type=number_arg(float, "--gain-time", 0.0, 0.05, "s", open_low=True),
        default=d.gain_time, metavar="S", help="δt of (4.12) [s], (0, 0.05] (0.008)",
    )  # fmt: skip
    p.add_argument(
        "--seed", type=number_arg(int, "--seed", 0, MAX_SEED), default=d.seed,
        help=f"noise seed, 0..{MAX_SEED} (0)",
    )  # fmt: skip
    p.add_argument(
        "--ft-noise", type=number_arg(float, "--ft-noise", 0.0, 100.0, "N"), default=0.0, metavar="N",
        help="force-torque force noise std [N], 0..100 (0)",
    )  # fmt: skip
    p.add_argument(
        "--ft-torque-noise", type=number_arg(float, "--ft-torque-noise", 0.0, 10.0, "N m"),
        default=0.0, metavar="NM", help="force-torque torque noise std [N m], 0..10 (0)",
    )  # fmt: skip
    p.add_argument("--zmp-constraint", action="store_true", help="QP: LIPM ZMP inside the support")
    p.add_argument(
        "--load-feedforward", choices=("lipm", "gravity", "none"), default=d.load_feedforward,
        help="servo offset τ/kp for the planned load: LIPM contact wrench (default), static "
        "gravity only, or none (the thesis' plain q + δq)",
    )  # fmt: skip
    p.add_argument("--no-stop", action="store_true", help="end after the last step, no stop step")
    p.add_argument(
        "--stop-min-period", type=number_arg(float, "--stop-min-period", 0.0, 5.0, "s"),
        default=d.stop_min_period, metavar="S",
        help=f"the stop step's period is max(--period, S) [s], 0..5; 0: the walk's period, as "
        f"in the thesis ({d.stop_min_period:g})",
    )  # fmt: skip
    p.add_argument(
        "--base-state", choices=("truth", "estimated"), default=d.base_state,
        help="floating base for the controller: the simulator's ground truth (default) or the "
        "estimator (IMU orientation + stance-leg odometry)",
    )  # fmt: skip
    p.add_argument(
        "--imu-noise", type=number_arg(float, "--imu-noise", 0.0, 0.1, "rad"), default=0.0,
        metavar="RAD", help="IMU orientation noise std [rad], 0..0.1 (0)",
    )  # fmt: skip
    p.add_argument(
        "--gyro-noise", type=number_arg(float, "--gyro-noise", 0.0, 1.0, "rad/s"), default=0.0,
        metavar="RAD_S", help="gyro noise std [rad/s], 0..1 (0)",
    )  # fmt: skip
    p.add_argument(
        "--gyro-bias", type=number_arg(float, "--gyro-bias", -0.1, 0.1, "rad/s"), nargs=3,
        default=(0.0, 0.0, 0.0), metavar=("BX", "BY", "BZ"),
        help="constant gyro bias [rad/s], each -0.1..0.1 (0 0 0)",
    )  # fmt: skip
    p.add_argument(
        "--base-angular-velocity", choices=("gyro", "kinematic"), default=None,
        help="estimated base's angular velocity: the gyro or the stance leg's kinematics "
        "(default: the robot's, else gyro)",
    )  # fmt: skip
    p.add_argument(
        "--terrain", default="", metavar="SPEC",
        help="ground the controller does not know, e.g. plate:0.01@1.0 or ramp:3deg@1.0+1 "
        "(sim.terrain; default flat)",
    )  # fmt: skip
    p.add_argument(
        "--ground-adaptation", action="store_true",
        help="walk ground the planner does not know: landed feet keep their measured pose, "
        "late touchdowns lower the foot until contact, the CoM height follows the support",
    )  # fmt: skip
    add_feedback_arguments(p)
    p.add_argument(
        "--speed-profile", type=speed_profile_arg, default=None, metavar="T:V,...",
        help="commanded speed [m/s] over time [s] from the first step, e.g. 0:0,2:0.5,8:0.1,12:0 "
        "(linear in between); each step's period by case I in [0.6, 1.5] s, d = vT",
    )  # fmt: skip


_cruise_number = number_arg(float, "--swing-cruise", 0.0, MAX_CRUISE)


def _cruise_arg(text: str) -> float | None:
    """``--swing-cruise``: "auto" (None) or a fraction in [0, MAX_CRUISE]."""
    if text.strip().lower() == "auto":
        return None
    try:
        return _cruise_number(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"--swing-cruise must be 'auto' or a number in [0, {MAX_CRUISE:g}], got {text!r}"
        ) from None


#: ``--feedback-free-time [WHEN]`` as the ``feedback_free_time`` parameter.
_FREE_TIME: dict[str | None, bool | str] = {None: False, "always": True, "infeasible": "infeasible"}


def add_feedback_arguments(p: argparse.ArgumentParser) -> None:
    """The feedback-stepping flags (``sim walk``, ``sim push``; :func:`feedback_arguments`)."""
    p.add_argument(
        "--feedback-rate", type=number_arg(float, "--feedback-rate", 0.0, 1000.0, "Hz"),
        default=0.0, metavar="HZ",
        help="replan the current step during single support at this rate [Hz], 0..1000 "
        "(0: once per step, the thesis; experimental)",
    )  # fmt: skip
    p.add_argument(
        "--feedback-free-time", nargs="?", const="always", default=None,
        choices=("always", "infeasible"), metavar="WHEN",
        help="with --feedback-rate: replan the remaining step time too, at every replan "
        "(always, the default WHEN) or only when the fixed-time plan is infeasible (infeasible)",
    )  # fmt: skip
    p.add_argument(
        "--feedback-period-range", type=period_range_arg, default=WalkParameters.feedback_period_range,
        metavar="LO:HI",
        help="with --feedback-free-time: the step period a replan may choose, as multiples "
        "LO:HI of the nominal period, 0 < LO <= 1 <= HI <= 5 (default 0.8:1.5)",
    )  # fmt: skip


def feedback_arguments(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`WalkParameters` fields of the feedback-stepping flags
    (:func:`add_feedback_arguments`)."""
    return {
        "feedback_rate": args.feedback_rate,
        "feedback_free_time": _FREE_TIME[args.feedback_free_time],
        "feedback_period_range": args.feedback_period_range,
    }


def feedback_flags(args: argparse.Namespace) -> list[str]:
    """The feedback-stepping flags of ``args`` that differ from their defaults, as words of a
    command line."""
    words = []
    if args.feedback_rate:
        words.append(f"--feedback-rate {args.feedback_rate:g}")
    if args.feedback_free_time is not None:
        words.append(f"--feedback-free-time {args.feedback_free_time}")
    lo, hi = args.feedback_period_range
    if (lo, hi) != tuple(WalkParameters.feedback_period_range):
        words.append(f"--feedback-period-range {lo:g}:{hi:g}")
    return words


def period_range_arg(text: str) -> tuple[float, float]:
    """``--feedback-period-range LO:HI``: multiples of the nominal period
    (:func:`wbc_qp.walking.parameters.check_period_range`)."""
    from wbc_qp.walking.parameters import check_period_range

    try:
        value: object = tuple(float(v) for v in text.split(":"))
    except ValueError:
        value = text
    try:
        return check_period_range("--feedback-period-range", value, "LO:HI")
    except WalkParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def speed_profile_arg(text: str) -> tuple[tuple[float, float], ...]:
    """``--speed-profile T:V,...`` as (time [s], speed [m/s]) pairs (one-line errors)."""
    from lipm_opt.errors import InvalidParameterError
    from lipm_opt.feedback import SpeedProfile

    try:
        prof = SpeedProfile.parse(text, "--speed-profile")
    except InvalidParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return tuple(zip(prof.times.tolist(), prof.speeds.tolist(), strict=True))


def check_outputs(args: argparse.Namespace) -> None:
    """``--json``, ``--log``, ``--plots``, ``--video`` checked before the run (OutputPathError
    naming the flag)."""
    from sim.cli import check_directory, check_json, check_video

    if args.json is not None:
        check_json(args.json)
    if args.log is not None:
        check_log(args.log)
    if args.plots is not None:
        check_directory(args.plots, "--plots")
    if args.video is not None:
        check_video(args.video)


def check_log(path: str, flag: str = "--log") -> None:
    """A ``--log`` path: a writable ``.csv`` file (OutputPathError naming ``flag``)."""
    from lipm_opt.io import check_output_path

    check_output_path(path, flag, (".csv",))


def write_log(path: str, report: WalkReport) -> str:
    """The walk's log (:func:`sim.recorder.log_csv`) written whole to ``path``, or not at all;
    the report line naming it, its rows and their spacing."""
    from lipm_opt.io import atomic_write_text
    from sim.recorder import log_csv

    atomic_write_text(path, log_csv(report.log))
    t = np.asarray(report.log.get("t", ()), dtype=float).ravel()
    spacing = f", every {1e3 * float(np.median(np.diff(t))):.0f} ms" if t.size > 1 else ""
    return f"{path} ({t.size} rows{spacing})"


def run_recorded(
    sim: WalkSimulation,
    viewer: bool,
    video: str | None,
    size: tuple[int, int] = (640, 480),
    fps: float = 30.0,
) -> WalkReport:
    """Run ``sim`` to its end, in the viewer or recording ``video`` (``size`` [px], ``fps``); the
    report is taken at the run's end, before the video's closing frames (0.5 s past the end), so
    a recording does not change what it records (issue 13, item 7)."""
    if not viewer and video is None:
        return sim.run()
    from sim.render import run_viewer, video_frames

    ep = sim.episode
    start = time.perf_counter()
    if viewer:
        ended: list[WalkReport] = []

        def step() -> None:  # the report at the run's end; the viewer shows 1 s more
            if not sim.step() and not ended:
                ep.wall_time += time.perf_counter() - start
                ended.append(sim.report())

        total = sim._expected_ticks() / sim.params.control_rate + 1.0
        run_viewer(sim.model, sim.data, step, total)
        if not ended:  # the window was closed before the end
            ep.wall_time += time.perf_counter() - start
            ended.append(sim.report())
        return ended[0]
    assert video is not None
    with video_frames(sim.model, sim.data, video, fps=fps, size=size) as capture:
        while sim.step():
            capture()
        ep.wall_time += time.perf_counter() - start
        report = sim.report()
        for _ in range(round(0.5 / sim.plant.dt)):  # show the end (the stance or the fall)
            sim.step()
            capture()
    return report


def main(args: argparse.Namespace) -> int:
    """``python -m sim walk``: 0 if the walk ended without a fall, 1 after a fall, 2 on bad input
    or an unusable output path (checked before the walk; one line on stderr)."""
    from lipm_opt.io import OutputPathError
    from sim.cli import CliInputError, fail, write_json
    from sim.render import RenderParameterError, RenderUnavailableError, check_viewer

    try:
        params = parameters_from_args(args)
        check_outputs(args)
        if args.viewer:
            check_viewer()
        sim = WalkSimulation(params)
    except (CliInputError, OutputPathError, RenderUnavailableError) as exc:
        return fail(exc)
    except WalkParameterError as exc:  # the robot's own limits, checked by the controller
        return fail(flag_message(exc))
    try:
        report = run_recorded(sim, args.viewer, args.video)
    except (RenderUnavailableError, RenderParameterError) as exc:
        return fail(exc)
    print(report.format())
    if args.json is not None:
        write_json(args.json, report.summary())
        print(f"  json                 {args.json}")
    if args.log is not None:
        print(f"  log                  {write_log(args.log, report)}")
    if args.plots is not None:
        from sim.plots import write_plots

        for f in write_plots(report, args.plots):
            print(f"  plot                 {f}")
        if params.speed_profile is not None:
            from sim.plots import write_speed_plot

            print(f"  plot                 {write_speed_plot(report, args.plots)}")
    if args.video is not None:
        print(f"  video                {args.video}")
    return 1 if report.fell else 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``walk`` subcommand."""
    p = subparsers.add_parser(
        "walk",
        help="walk in MuJoCo: start, N replanned steps, stop (figure 4.8); print the summary",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    add_arguments(p)
    p.add_argument("--json", metavar="OUT", default=None, help="write the report as JSON (.json)")
    p.add_argument(
        "--log", metavar="OUT.csv", default=None,
        help="write the walk's time series (CoM, ZMP, feet, contacts, sole forces, base and "
        "stance-sole orientation, the soles' centres of pressure; 100 Hz) as CSV",
    )  # fmt: skip
    p.add_argument("--plots", metavar="DIR", default=None, help="write figures 4.11-4.14, 5.1-5.4")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--viewer", action="store_true", help="show the walk in mujoco.viewer")
    out.add_argument(
        "--video", metavar="OUT", default=None,
        help="record offscreen to OUT: .gif (Pillow) or .mp4 (imageio-ffmpeg or ffmpeg)",
    )  # fmt: skip
    p.set_defaults(func=main)
