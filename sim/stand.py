"""``python -m sim stand``: the robot stands in ``home`` under its position servos.

The servos (kp = 3000 N m/rad, table A.1; joint damping 10 N m s/rad, for the bundled legs) hold
the ``home`` keyframe's set-points, which include the static gravity offsets (see
:mod:`sim.model_data`). The stand runs on the walk's episode loop (:class:`sim.episode.Episode`):
the plant, the :class:`~wbc_qp.walking.HoldController` (those set-points, every physics step) and
the walk's fall monitor (base below ``fall_base_height``, a link other than the feet touching
anything, the ZMP outside the support polygon), so a fall is a result with its time and cause.
While it stands, a hook measures what a standing test needs:

* CoM drift: the largest distance of the CoM from its ``home`` position [m];
* foot slip: the largest horizontal displacement of each sole site [m];
* contact: each foot's normal force and contact flag from its force-torque sensor, and the
  combined ZMP (2.1) from the sensors, compared with the CoM's ground projection.

Any robot of :func:`sim.robots.get_robot` stands (``--robot NAME|FILE``): its MuJoCo plant is
built from its description (:func:`sim.robots.build_mujoco`), whose ``home`` keyframe holds the
gravity offsets in its servo set-points.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import mujoco
import numpy as np

from sim.monitor import Fall
from sim.plant import PlantViews
from sim.sensors import SIDES, FootReading, FootSensorParams

if TYPE_CHECKING:
    from sim.episode import Episode

#: Longest stand [s] (one hour simulated: 3.6 million physics steps of 1 ms).
MAX_SECONDS = 3600.0


class StandParameterError(ValueError):
    """A stand parameter is out of range."""


@dataclass(frozen=True)
class StandParams:
    """Parameters of a standing run.

    Attributes
    ----------
    seconds:
        Simulated duration [s], within (0, 3600], and at least one physics step of the model
        (checked by :class:`StandSimulation`, which knows the step).
    fall_base_height:
        Base height [m] below which the robot has fallen, > 0 (the walk's rule); None: 2/3 of
        the base height at ``home``.
    zmp_grace_time:
        Time [s] the filtered F/T ZMP may stay outside the support polygon before it counts as
        a fall, in [0, 10].
    sensors:
        Foot force-torque sensing parameters (contact threshold, noise).
    robot:
        ``"legs"`` (the bundled model) or a name / description path of :func:`sim.robots.get_robot`.
    """

    seconds: float = 10.0
    fall_base_height: float | None = None
    zmp_grace_time: float = 0.1
    sensors: FootSensorParams = field(default_factory=FootSensorParams)
    robot: str = "legs"

    def __post_init__(self) -> None:
        ok = isinstance(self.seconds, int | float) and not isinstance(self.seconds, bool)
        if not (ok and np.isfinite(self.seconds) and 0.0 < self.seconds <= MAX_SECONDS):
            raise StandParameterError(
                f"seconds must be within (0, {MAX_SECONDS:g}] s, got {self.seconds!r}"
            )
        h = self.fall_base_height
        if h is not None and not (
            isinstance(h, int | float) and not isinstance(h, bool) and np.isfinite(h) and h > 0.0
        ):
            raise StandParameterError(f"fall_base_height must be a number > 0 m, got {h!r}")
        g = self.zmp_grace_time
        if not (isinstance(g, int | float) and not isinstance(g, bool) and 0.0 <= g <= 10.0):
            raise StandParameterError(f"zmp_grace_time must be within [0, 10] s, got {g!r}")
        if not isinstance(self.robot, str) or not self.robot:
            raise StandParameterError(
                f"robot must be a robot name or a description path, got {self.robot!r}"
            )


class StandReport(NamedTuple):
    """Outcome of a standing run (SI units; per-foot arrays are (left, right))."""

    seconds: float  #: simulated time [s] (to the fall, when it fell)
    fall: Fall | None  #: the fall (time, cause), or None
    fall_base_height: float  #: the fall threshold of the base height [m]
    com_drift: float  #: max |CoM(t) - CoM(0)| [m]
    com_final_offset: np.ndarray  #: CoM(end) - CoM(0) [m], (3,)
    foot_slip: np.ndarray  #: max horizontal displacement of each sole site [m], (2,)
    contact_fraction: np.ndarray  #: fraction of steps each foot was in contact [-], (2,)
    final: FootReading  #: the sensors' last reading
    com: np.ndarray  #: CoM at the end [m], (3,)
    wall_time: float  #: wall-clock time of the simulation loop [s]

    @property
    def fell(self) -> bool:
        """The stand ended in a fall."""
        return self.fall is not None

    @property
    def zmp_com_distance(self) -> float:
        """Horizontal distance between the final F/T ZMP and the CoM's ground projection [m]."""
        return float(np.linalg.norm(self.final.zmp[:2] - self.com[:2]))


class _StandMetrics:
    """Episode hook: CoM drift, sole slip and F/T contact after every physics step."""

    def __init__(self, sim: StandSimulation) -> None:
        plant = sim.plant
        self.data = plant.data
        self.sensors = plant.sensors
        self.sites = np.asarray(plant.sole_site, dtype=int)
        self.com0 = self.data.subtree_com[0].copy()
        self.sole0 = self.data.site_xpos[self.sites, :2].copy()
        self.steps = 0
        self.com_drift = 0.0
        self.slip = np.zeros(2)
        self.contact_steps = np.zeros(2)
        self.last = self.sensors.read(self.data)

    def before_physics(self, episode: Episode) -> None:
        pass

    def after_physics(self, episode: Episode) -> None:
        if episode.done:  # the measured run has ended (a viewer or video keeps stepping)
            return
        d = self.data
        self.steps += 1
        # mj_step leaves positions-dependent quantities of the state before the step; that lag
        # of one step (1 ms) does not matter for the drift and slip measured here.
        com = d.subtree_com[0]
        self.com_drift = max(self.com_drift, float(np.linalg.norm(com - self.com0)))
        slip = np.linalg.norm(d.site_xpos[self.sites, :2] - self.sole0, axis=1)
        np.maximum(self.slip, slip, out=self.slip)
        self.last = self.sensors.read(d)
        self.contact_steps += self.last.in_contact


class StandSimulation(PlantViews):
    """A robot standing in ``home``: the plant, a :class:`~wbc_qp.walking.HoldController` and
    the walk's fall monitor on one :class:`~sim.episode.Episode` (module docstring).

    Call :meth:`step` (one physics step) until it returns False, or :func:`run_stand`.

    Parameters
    ----------
    params:
        Run parameters.
    model:
        A MuJoCo model of the robot; default: the plant built from the description of
        ``params.robot``.

    Raises :class:`StandParameterError` when ``params.seconds`` is shorter than one physics step.
    """

    def __init__(self, params: StandParams | None = None, model: mujoco.MjModel | None = None):
        from sim.episode import Episode
        from sim.monitor import FallMonitor
        from sim.plant import MujocoPlant
        from sim.robots import build_mujoco, get_robot
        from sim.walk import walking_robot
        from wbc_qp.walking import HoldController

        self.params = p = params or StandParams()
        desc = get_robot(p.robot)
        pm = desc.build_pinocchio()
        if model is None:
            model = build_mujoco(desc, pm)
        dt = float(model.opt.timestep)
        if p.seconds < dt:
            raise StandParameterError(
                f"seconds must be within [{dt:g}, {MAX_SECONDS:g}] s (at least one physics step "
                f"of {dt:g} s), got {p.seconds!r}"
            )
        self.plant = plant = MujocoPlant(model, pm, desc.base_frame, p.sensors)
        plant.reset()
        robot = walking_robot(desc, pm, plant)
        q_hold = plant.state_map.joints_from_ctrl(plant.data.ctrl)  # home set-points + offsets
        rate = 1.0 / dt  # a tick every physics step: the status sees every step
        self.controller = HoldController(
            robot,
            q_hold,
            p.seconds,
            plant.measure(noise=False),
            contact_threshold=p.sensors.contact_threshold,
            control_rate=rate,
        )
        fall = p.fall_base_height
        if fall is None:
            fall = round(2.0 / 3.0 * plant.base_height(), 3)
        #: Base height [m] below which the robot has fallen.
        self.fall_base_height = float(fall)
        self.monitor = FallMonitor(plant, self.fall_base_height, p.zmp_grace_time)
        self._metrics = _StandMetrics(self)
        hooks = [self._metrics]
        self.episode: Episode = Episode(plant, self.controller, self.monitor, None, rate, hooks)

    @property
    def steps(self) -> int:
        """Physics steps of the measured run."""
        return self._metrics.steps

    def step(self) -> bool:
        """One physics step (with the hold controller's tick); False once the stand has ended."""
        return self.episode.step()

    def report(self, wall_time: float = 0.0) -> StandReport:
        """The measurements so far (to the fall, when it fell)."""
        mt, ep = self._metrics, self.episode
        n = max(mt.steps, 1)
        com = self.data.subtree_com[0].copy()
        return StandReport(
            seconds=float(ep.end_time if ep.end_time is not None else self.data.time),
            fall=ep.fall,
            fall_base_height=self.fall_base_height,
            com_drift=mt.com_drift,
            com_final_offset=com - mt.com0,
            foot_slip=mt.slip.copy(),
            contact_fraction=mt.contact_steps / n,
            final=mt.last,
            com=com,
            wall_time=wall_time or ep.wall_time,
        )


def run_stand(
    params: StandParams | None = None,
    viewer: bool = False,
    video: str | None = None,
    model: mujoco.MjModel | None = None,
) -> StandReport:
    """Stand for ``params.seconds``; optionally in the viewer or recording a video (mp4/gif).

    The viewer and the video are those of the walk (:func:`sim.render.run_viewer`,
    :func:`sim.render.video_frames`); a recording takes its frames after the physics steps and
    does not change the report.
    """
    return _run(StandSimulation(params, model), viewer, video)


def _run(sim: StandSimulation, viewer: bool, video: str | None) -> StandReport:
    start = time.perf_counter()
    if viewer:
        from sim.render import run_viewer

        run_viewer(sim.model, sim.data, sim.step, sim.params.seconds)
    elif video is not None:
        from sim.render import video_frames

        with video_frames(sim.model, sim.data, video) as capture:
            while sim.step():
                capture()
    else:
        sim.episode.run()
    return sim.report(time.perf_counter() - start)


def format_report(report: StandReport, params: StandParams) -> str:
    """A short human-readable table of a :class:`StandReport`."""
    r = report
    mm = 1e3
    rows = [
        f"stand: {params.robot}, {r.seconds:.3f} s in 'home' under position servos",
        "  fell                  "
        + (f"YES at {r.fall.time:.3f} s ({r.fall})" if r.fall is not None else "no"),
        f"  CoM drift (max)       {r.com_drift * mm:.3f} mm; final offset "
        f"[{', '.join(f'{v * mm:+.3f}' for v in r.com_final_offset)}] mm",
        "  foot slip (max)       "
        + ", ".join(f"{s} {v * mm:.3f} mm" for s, v in zip(SIDES, r.foot_slip, strict=True)),
        "  contact (F/T)         "
        + ", ".join(
            f"{s} {'yes' if c else 'no'} ({fr * 100:.0f} % of steps, {fz:.1f} N)"
            for s, c, fr, fz in zip(
                SIDES, r.final.in_contact, r.contact_fraction, r.final.normal_force, strict=True
            )
        ),
        f"  ZMP (F/T, 2.1)        x {r.final.zmp[0]:+.4f} m, y {r.final.zmp[1]:+.4f} m; "
        f"CoM x {r.com[0]:+.4f} m, y {r.com[1]:+.4f} m, z {r.com[2]:.4f} m",
        f"  |ZMP - CoM_xy|        {r.zmp_com_distance * mm:.3f} mm",
    ]
    if r.wall_time > 0.0:
        rows.append(
            f"  wall time             {r.wall_time:.2f} s ({r.seconds / r.wall_time:.1f}x real time)"
        )
    return "\n".join(rows)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``python -m sim stand``: 0 stood, 1 fell, 2 bad input (one stderr line,
    before the run)."""
    from lipm_opt.io import OutputPathError
    from sim.cli import CliInputError, check_video, fail, resolve_robot
    from sim.render import RenderParameterError, RenderUnavailableError, check_viewer

    try:
        resolve_robot(args.robot)
        params = StandParams(seconds=args.seconds, robot=args.robot)
        if args.video is not None:
            check_video(args.video)
        if args.viewer:
            check_viewer()
        sim = StandSimulation(params)  # checks --seconds against the physics step
    except StandParameterError as exc:
        return fail(str(exc).replace("seconds must", "--seconds must", 1))
    except (CliInputError, OutputPathError, RenderUnavailableError) as exc:
        return fail(exc)
    try:
        report = _run(sim, args.viewer, args.video)
    except (RenderUnavailableError, RenderParameterError) as exc:
        return fail(exc)
    print(format_report(report, params))
    if args.video is not None:
        print(f"  video                 {args.video}")
    return 1 if report.fell else 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``stand`` subcommand."""
    from sim.cli import number_arg

    p = subparsers.add_parser(
        "stand",
        help="stand in 'home' under the position servos; print CoM drift, foot slip, contact, ZMP",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    p.add_argument(
        "--robot", default="legs", metavar="NAME|FILE",
        help="robot: a name of 'python -m sim robots' (legs, talos) or a description file (legs)",
    )  # fmt: skip
    p.add_argument(
        "--seconds", type=number_arg(float, "--seconds", 0.0, MAX_SECONDS, "s", open_low=True),
        default=10.0,
        help=f"simulated time [s], at least one physics step (0.001 s), at most {MAX_SECONDS:g} (10)",
    )  # fmt: skip
    out = p.add_mutually_exclusive_group()
    out.add_argument(
        "--viewer", action="store_true", help="show the run in mujoco.viewer (needs a display)"
    )
    out.add_argument(
        "--video", metavar="OUT", default=None,
        help="record offscreen to OUT: .gif (Pillow) or .mp4 (imageio-ffmpeg or ffmpeg)",
    )  # fmt: skip
    p.set_defaults(func=main)
