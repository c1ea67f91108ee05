"""Parameters of the walking controller of figure 4.8 (one object, SI units).

:class:`WalkingParameters` holds everything the simulator-free
:class:`~wbc_qp.walking.WalkingController` needs: the gait (tables 4.1/4.5), the stabilizer gains
(table 4.6, corrected sign), the whole-body controller settings, the implementation notes of
4.3.1.5 and the start/stop phases. Robot-specific defaults (step width, CoM height, turn limit)
come from the robot (:class:`~wbc_qp.walking.WalkingRobot`), not from here.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass
from typing import Any

from lipm_opt import GaitParameters
from lipm_opt.errors import MAX_POSITION
from lipm_opt.swing import MAX_CRUISE

from ..controller import WbcParameters
from ..qp import available_solvers

__all__ = [
    "MAX_STEPS",
    "MAX_TURN_PER_STEP",
    "REACH_MARGIN",
    "SIDES",
    "WalkingParameterError",
    "WalkingParameters",
    "check_number",
    "max_straight_steps",
    "walk_reach",
]

SIDES = ("left", "right")

#: Largest |turn_per_step| [rad] (20°) accepted by the parameters; a robot may allow less
#: (:attr:`wbc_qp.walking.WalkingRobot.max_turn_per_step`, from its hip-yaw range).
MAX_TURN_PER_STEP = math.radians(20.0)

#: The largest ``steps``. Memory is bounded whatever the count (the simulation's logs are
#: decimated); a straight walk is bounded further by the planner's position range
#: (:func:`max_straight_steps`: 3994 steps at the default 0.25 m foot advance).
MAX_STEPS = 100000
#: Margin [m] kept inside the planner's position range (:data:`lipm_opt.errors.MAX_POSITION`).
REACH_MARGIN = 1.0


#: The planner's defaults: the gait fields below take theirs from it (one owner of each value).
_GAIT = GaitParameters()


class WalkingParameterError(ValueError):
    """A walk parameter is out of its allowed range; the message names it and the range."""


def _number_pair(value: object) -> tuple[float, float] | None:
    """``value`` as a pair of finite numbers (a tuple or list of two ints or floats, no bools),
    else None."""
    if not isinstance(value, tuple | list) or len(value) != 2:
        return None
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        return None
    a, b = float(value[0]), float(value[1])
    return (a, b) if math.isfinite(a) and math.isfinite(b) else None


def check_period_range(name: str, value: object, form: str = "(lo, hi)") -> tuple[float, float]:
    """``value`` as a (lo, hi) pair of multiples of the nominal period with 0 < lo <= 1 <= hi <= 5
    (``feedback_period_range`` or its CLI flag, ``name``, written ``form`` in the message), else
    :class:`WalkingParameterError`."""
    pair = _number_pair(value)
    if pair is None or not 0.0 < pair[0] <= 1.0 <= pair[1] <= 5.0:
        raise WalkingParameterError(
            f"{name} must be {form}, multiples of the nominal period with "
            f"0 < lo <= 1 <= hi <= 5 [-], got {value!r}"
        )
    return pair


def check_number(
    name: str, value: float, low: float, high: float, unit: str = "", *, open_low: bool = False
) -> None:
    # a number only: a string such as "0.5" would pass float() here and fail later in the walk
    x = float(value) if isinstance(value, numbers.Real) else math.nan
    ok = math.isfinite(x) and (x > low if open_low else x >= low) and x <= high
    if not ok or isinstance(value, bool):
        lb = "(" if open_low else "["
        u = f" {unit}" if unit else ""
        raise WalkingParameterError(
            f"{name} must be a finite number in {lb}{low:g}, {high:g}]{u}, got {value!r}"
        )


@dataclass(frozen=True)
class WalkingParameters:
    """Everything a walk needs, SI units (gait of tables 4.1/4.5, gains of table 4.6 and (4.16)).

    Gait
        ``steps`` walking steps (>= 0) then a stop step; ``period`` T [s]; ``double_support_ratio``
        r; ``single_support_length`` d_ss [m]; ``step_length`` desired Δx, the double-support ZMP
        shift [m] (the foot advances d_ss + Δx per step); ``step_width`` desired |Δy| [m] (None: the
        robot's sole spacing at home, to 0.1 mm; keep Δy near the hip spacing, WALKING_NOTES 4);
        ``swing_height`` h_sw [m] (table 4.4); ``swing_cruise`` the fraction of the swing at
        constant horizontal speed (:mod:`lipm_opt.swing`'s cruise variant, beyond the thesis; 0 is
        the thesis' quintic of table 4.3), or None (default): per swing, the quintic while its
        peak foot speed stays within ``swing_speed_fraction`` of the robot's swing speed
        (:attr:`WalkingRobot.swing_speed`, leg length x hip-pitch drive speed), else just enough
        cruise to meet it (:func:`lipm_opt.swing.cruise_for_speed`). A swing hip driven through
        viscous damping pays torque for speed: at T = 0.7 s, Δx = 0.35 m the quintic saturates
        the bundled legs' swing hip pitch and the walk falls in step 3, with cruise it walks;
        ``first_stance`` side;
        ``velocity_policy`` ``"thesis"`` (4.15, offsets derived from the desired step) or
        ``"measured"``; ``n_preview`` planned steps; ``step_length_bounds``,
        ``step_width_bounds`` optional (lower, upper) reach bounds on Δx, |Δy| [m] (the planner
        takes the nearest bound when the bounded step lies outside).
    Turning (beyond the thesis, its future work)
        ``turn_per_step`` ψ_t [rad], |ψ_t| <= 20° (:data:`MAX_TURN_PER_STEP`, the hip yaw range):
        every walking step is planned in the frame of the stance foot's commanded heading
        (:func:`lipm_opt.replan.plan_in_heading`; Δx along it, Δy across it) and the swing foot
        lands yawed ψ_t further, its yaw following the quintic of table 4.4; the torso yaw
        reference is the mean of the feet headings. The stop step lands parallel to the stance
        foot. 0 (default) is the straight walk, unchanged. Positive turns left.
    Control
        ``controller`` ``"qp"`` | ``"pinv"``; ``qp_solver`` (qpsolvers name); ``qp_damping`` μ of
        the QP's ``μ |q̇|²`` (regularises near-singular postures); ``torso_orientation_gain``
        (roll, pitch, yaw) [1/s], K_0,or of the torso orientation task (3.34, A.1: 55 on every
        axis, the default; a robot's description may set its own, README: Talos' push map);
        ``zmp_constraint`` (QP: the
        LIPM ZMP predicted from the one-tick change of the CoM velocity inside the support
        polygon, :class:`wbc_qp.ZmpConstraint`; a hard constraint that, at 1 ms, leaves the
        stabilizer's CoM command little room: off by default, a 4-step walk with it fell in
        step 2); ``stabilizer`` (False: the CoM by the WBC's P law, 4.8);
        ``replan`` (False: one plan of all steps at the first step, section 5.1);
        ``constant_height`` (True: z_c,ref = CoM height in ``home`` plus ``com_height_offset``
        [m], reached during the start; False: reset to the measured height at every step start,
        the thesis' 30-step setting, which ratchets); ``control_rate`` [Hz]; ``gain_time`` δt of
        (4.12) [s]; ``zmp_cutoff`` of (4.17) [Hz]; ``k_x``, ``k_y``, ``k_zx``, ``k_zy`` [1/s]
        (table 4.6, corrected sign); ``com_damping`` k_v [-] of the added CoM velocity term;
        ``load_feedforward`` ``"lipm"`` (servo offset for the LIPM contact wrench), ``"gravity"``
        (static gravity only) or ``"none"`` (the thesis' plain q + δq).
    Implementation notes (4.3.1.5)
        ``ankle_compensator``, ``compensator_gain`` (4.14); ``landing_ankle_kp`` [N m/rad] of the
        swing ankle from ``landing_lead`` [s] before the planned touchdown to ``landing_lag`` [s]
        after it; ``touchdown_detection``: double support starts early when the swing foot,
        having left the ground (its sensed normal force at most ``contact_threshold``), senses a
        normal force above ``touchdown_force`` [N] (a threshold well above the sensor noise)
        after ``touchdown_min_fraction`` of the swing (None: :attr:`touchdown_fraction`); a foot
        is in contact (support polygon, ZMP) when its sensed normal force exceeds
        ``contact_threshold`` [N].
    Start / stop
        ``settle_time`` [s] in ``home``; ``start_duration`` [s] of the double-support CoM shift,
        the last ``start_transfer`` [s] of which moves the ZMP onto the stance foot; ``stop`` (the
        stop step and ``hold_time`` [s] standing afterwards); ``stop_policy``;
        ``stop_step_length`` [m] forward landing of the stop step (default d_ss + Δx);
        ``stop_min_period`` [s] in [0, 5]: the stop step's period is max(T, ``stop_min_period``)
        (:attr:`stop_period`; 0: the walk's period T, as in the thesis). Beyond the thesis: from
        a fast gait the stop step at the walk's period lands hard. Measured on the bundled legs
        (QP, measured velocity policy, 50 Hz feedback, Δx 0.2 m, stops after 6-14 steps): at
        T = 0.5 s, r = 0.1 with the stop at 0.5 s, 9 of 15 walks fell in their stop step (the
        landed foot bounced, contact was lost in the stop's double support and the CoM ran 12 cm
        past its rest point), with 0.6 s 1 of 15, with 0.8 s none; at T = 0.6 s none fell either
        way.
    Feedback stepping (beyond the thesis, issue 11)
        ``feedback_rate`` [Hz]: 0 plans each step once at its start (4.3.1.1); > 0 replans the
        current step during its single support at this rate from the measured CoM
        (:class:`lipm_opt.feedback.Replanner`: the landing within the robot's stepping limits,
        recovery over several steps when one cannot capture the state, the swing retargeted;
        each touchdown replans the double support on the landed foot);
        ``feedback_free_time`` True replans the remaining step time too, the step period within
        ``feedback_period_range`` (lo, hi) times the nominal period T [-] (0 < lo <= 1 <= hi <= 5;
        intersected with the robot's stepping limits; default (0.8, 1.5): a step may end up to
        0.2 T earlier or 0.5 T later than planned; within only the robots' own bounds, T_min
        0.3 s, Talos' push map was worse than with the time fixed, README); ``"infeasible"``
        keeps the touchdown time and frees it, within the same range, only for a replan whose
        fixed-time plan is infeasible (no landing within the stepping limits meets the
        boundedness condition 2.16), counted as ``retimed_replans`` (README: the gait grid walks
        as with the time fixed, and Talos' x pushes as with it free); ``feedback_deadband`` in
        [0, 1]: a replan is made only when the measured capture point leaves the reference's by
        more than this fraction of the stance foot's half-length (x) / half-width (y) times
        1 - e^{-ωτ} (τ the remaining single support): the error the stabilizer's ankle strategy
        can still absorb before touchdown (:meth:`WalkingController._replan`);
        ``feedback_tilt_trigger`` [rad] in [0, 0.5]: while the stance sole is tilted more than
        this from its ground normal (it rotates about an edge: the ankle has no reach left) a
        replan check ignores the dead zone, the whole capture-point error goes to the footholds
        (0: never; a robot's description may set it; with ``ground_adaptation`` only once
        the stance foot has settled flat, its held normal then the ground's).
    Speed commands (beyond the thesis, issue 11)
        ``speed_profile``: None, or (time [s], speed [m/s]) pairs (a
        :class:`lipm_opt.feedback.SpeedProfile` is accepted and stored as its pairs), linear in
        between, time counted from the first step's start: each walking step's period T is
        chosen at its start by case I (2.31, :func:`lipm_opt.feedback.period_for_speed`) for
        the commanded speed within ``speed_period_bounds`` (T_min, T_max) [s] (the least
        residual in that window when no root lies in it, reported per step as
        ``period_exact``), and its foot advance is d = vT (Δx = vT - d_ss); ``period`` is the
        period of the steps commanded to stand (|v| < 0.02 m/s).
    Unknown ground (beyond the thesis, issue 11)
        ``ground_adaptation``: the walk does not assume level ground at z = 0. A landed foot's
        measured pose (height and tilt) becomes its reference; each swing plans low and detects
        high: it plans to land on the lower of the level the walk started on and the stance
        foot's height, with its apex ``swing_height`` above the higher of the stance foot and its
        own start (a higher ground is met early and taken by force; planned at the stance
        height, a foot came down flat on a step-down's upper level across its edge and tipped
        over its toe) and, when no contact has come at the planned touchdown, keeps lowering the
        foot at
        ``touchdown_descent_speed`` [m/s] for up to ``touchdown_max_descent`` [m] until the sensed
        normal force exceeds ``touchdown_force``; the CoM height reference follows the stance
        foot's height (smoothly over the single support); the swing foot reaches its landing xy
        at ``landing_xy_fraction`` of the swing, in [0.5, 1], and comes down vertically (a step
        up is met above the landing point, not at its edge). In the double support the landed
        foot's held tilt follows its centre of pressure while that sits near an edge of the sole
        (``landing_cop_rate`` [rad/(m s)], 0 off: the foot settles flat onto a slope; "near": beyond
        ``landing_cop_band`` times the sole's half-length or half-width from its centre, in
        (0, 1], default 0.7: a smaller band catches a sole resting on a step's edge sooner), a landed
        foot that bears no load is lowered further, and once loaded (``touchdown_force``) with
        its CoP inside that band (resting flat) its measured height and tilt become the hold; the
        stance-ankle compensator aims the sole at the settled tilt instead of the vertical. Each
        swing turns the foot to the stance foot's settled tilt (the guess of the ground ahead)
        unless that is tilted beyond ``ground_slope_limit`` [rad] from the vertical, in (0, 0.5],
        default 0.1: such a foot rests across an edge (its heel on a plate, its toe on the floor),
        not on a slope (taken as the ground ahead, the legs' next swing off a 2 cm plate landed
        6° toe-down on the floor and the walk fell in step 8). In the single support a loaded
        stance foot whose measured sole tilts more than ``edge_release_tilt`` [rad], in [0, 0.5],
        default 0.035 (2°, 0: off), from its held normal while its CoP stays inside
        ``landing_cop_band`` pivots on a ground edge under its sole (a flat foot can only roll
        about its own edge, its CoP there): the stance-ankle compensator then follows the
        measured sole for the rest of the step (while the CoP stays inside) instead of holding
        the held tilt, so the foot settles onto the lower ground beyond the edge (heel down
        across a step-up's edge, toe down across a step-down's) and the body is not tipped
        about the edge with the foot held flat (the legs' foot landed with its toe on a 2 cm
        step-up, its CoP pinned at the step's edge 2 cm ahead of the reference ZMP: held flat,
        the foot turned 11° heel down with the robot about that edge, the base pitched up to 24°
        back, the CoM stalled and the walk fell early in step 5).
        With ``feedback_rate`` > 0 the replans retarget the swing from its commanded state (on
        that faster xy clock) to the same landing height and apex.
        Off: the thesis' level ground.
    Base state
        ``base_state`` ``"truth"`` (the plant's base pose and velocity, as a simulator gives them)
        or ``"estimated"`` (:class:`wbc_qp.walking.BaseStateEstimator`: IMU orientation and
        stance-leg odometry, what a real robot has; each landed sole is placed on the level
        ground z = 0 that the walk assumes); ``base_angular_velocity`` of the estimate:
        ``"gyro"`` or ``"kinematic"`` (from the stance sole's joint velocities: no gyro noise,
        but the soles' rocking on compliant contact).

    The plant's settings (sensor noise, fall thresholds, recording) are not here: they belong to
    the simulation (:class:`sim.walk.WalkParameters` extends this class with them).
    """

    steps: int = 10
    period: float = _GAIT.period
    double_support_ratio: float = _GAIT.double_support_ratio
    single_support_length: float = _GAIT.single_support_length
    step_length: float = _GAIT.step_length
    step_width: float | None = None
    swing_height: float = _GAIT.swing_height
    swing_cruise: float | None = None
    swing_speed_fraction: float = 0.45
    first_stance: str = "left"
    #: The walk plans the desired step (4.15 with derived offsets) by default; the planner's own
    #: default, "measured", needs reach bounds to walk (sim.scenarios, measured_policy).
    velocity_policy: str = "thesis"
    n_preview: int = _GAIT.n_preview
    turn_per_step: float = 0.0
    feedback_rate: float = 0.0
    feedback_free_time: bool | str = False
    feedback_period_range: tuple[float, float] = (0.8, 1.5)
    feedback_deadband: float = 0.8
    feedback_tilt_trigger: float = 0.0
    speed_profile: tuple[tuple[float, float], ...] | None = None
    speed_period_bounds: tuple[float, float] = (0.6, 1.5)
    base_state: str = "truth"
    base_angular_velocity: str = "gyro"
    step_length_bounds: tuple[float, float] | None = None
    step_width_bounds: tuple[float, float] | None = None
    controller: str = "qp"
    qp_solver: str = "osqp"
    stabilizer: bool = True
    replan: bool = True
    constant_height: bool = True
    control_rate: float = 1000.0
    gain_time: float = 0.008
    zmp_cutoff: float = 5.0
    k_x: float = 150.0
    k_y: float = 100.0
    k_zx: float = 5.0
    k_zy: float = 10.0
    zmp_constraint: bool = False
    qp_damping: float = 0.1
    torso_orientation_gain: tuple[float, float, float] = (55.0, 55.0, 55.0)
    com_damping: float = 20.0
    com_height_offset: float = 0.0
    load_feedforward: str = "lipm"
    ankle_compensator: bool = True
    compensator_gain: float = 1.0
    landing_ankle_kp: float = 300.0
    landing_lead: float = 0.05
    landing_lag: float = 0.03
    touchdown_detection: bool = True
    touchdown_min_fraction: float | None = None
    touchdown_force: float = 50.0
    contact_threshold: float = 10.0
    ground_adaptation: bool = False
    touchdown_descent_speed: float = 0.2
    touchdown_max_descent: float = 0.05
    landing_xy_fraction: float = 0.8
    landing_cop_rate: float = 20.0
    landing_cop_band: float = 0.7
    ground_slope_limit: float = 0.1
    edge_release_tilt: float = 0.035
    settle_time: float = 0.3
    start_duration: float = 1.0
    start_transfer: float = 0.3
    stop: bool = True
    hold_time: float = 1.0
    stop_policy: str = "thesis"
    stop_step_length: float | None = None
    stop_min_period: float = 0.8

    def __post_init__(self) -> None:
        if (
            not isinstance(self.steps, int)
            or isinstance(self.steps, bool)
            or not 0 <= self.steps <= MAX_STEPS
        ):
            raise WalkingParameterError(
                f"steps must be an integer in [0, {MAX_STEPS}], got {self.steps!r}"
            )
        if not isinstance(self.n_preview, int) or not 1 <= self.n_preview <= 50:
            raise WalkingParameterError(
                f"n_preview must be an integer in [1, 50], got {self.n_preview!r}"
            )
        check_number("period", self.period, 0.2, 5.0, "s")
        check_number("double_support_ratio", self.double_support_ratio, 0.0, 0.9, open_low=True)
        check_number("single_support_length", self.single_support_length, -0.1, 0.15, "m")
        check_number("step_length", self.step_length, -0.3, 0.6, "m")
        if self.step_width is not None:
            check_number("step_width", self.step_width, 0.0, 0.4, "m")
        check_number("swing_height", self.swing_height, 0.0, 0.2, "m", open_low=True)
        if self.swing_cruise is not None:
            check_number("swing_cruise", self.swing_cruise, 0.0, MAX_CRUISE)
        check_number("swing_speed_fraction", self.swing_speed_fraction, 0.0, 1.0, open_low=True)
        check_number("turn_per_step", self.turn_per_step, -MAX_TURN_PER_STEP, MAX_TURN_PER_STEP, "rad")
        if self.turn_per_step != 0.0 and not self.replan:
            raise WalkingParameterError(
                "turn_per_step must be 0 when replan is False (the one-shot plan is straight), "
                f"got {self.turn_per_step!r}"
            )
        reach = walk_reach(self)
        if reach > MAX_POSITION - REACH_MARGIN:
            advance = self.single_support_length + self.step_length
            raise WalkingParameterError(
                f"steps {self.steps} at a foot advance d_ss + Δx = {advance:g} m would walk "
                f"{reach:.0f} m, beyond the planner's ±{MAX_POSITION:g} m range: at most "
                f"{max_straight_steps(self)} at this gait (straight)"
            )
        check_number("control_rate", self.control_rate, 50.0, 1000.0, "Hz")
        check_number("gain_time", self.gain_time, 0.0, 0.05, "s", open_low=True)
        check_number("zmp_cutoff", self.zmp_cutoff, 0.0, 0.45 * self.control_rate, "Hz", open_low=True)
        for name in ("k_x", "k_y", "k_zx", "k_zy"):
            check_number(name, getattr(self, name), 0.0, 1000.0, "1/s", open_low=True)
        if not (self.k_x > self.k_zx and self.k_y > self.k_zy):
            raise WalkingParameterError(
                f"stabilizer gains need k_x > k_zx > 0 and k_y > k_zy > 0 [1/s], got k_x={self.k_x}, "
                f"k_zx={self.k_zx}, k_y={self.k_y}, k_zy={self.k_zy}"
            )
        check_number("com_damping", self.com_damping, 0.0, 100.0)
        check_number("qp_damping", self.qp_damping, 0.0, 1.0)
        self._check_torso_gain()
        check_number("com_height_offset", self.com_height_offset, -0.15, 0.1, "m")
        check_number("compensator_gain", self.compensator_gain, 0.0, 1.0, open_low=True)
        check_number("landing_ankle_kp", self.landing_ankle_kp, 0.0, 3000.0, "N m/rad")
        check_number("landing_lead", self.landing_lead, 0.0, 1.0, "s")
        check_number("landing_lag", self.landing_lag, 0.0, 1.0, "s")
        if self.touchdown_min_fraction is not None:
            check_number("touchdown_min_fraction", self.touchdown_min_fraction, 0.0, 1.0)
        check_number("touchdown_force", self.touchdown_force, 0.0, 1000.0, "N")
        check_number("feedback_rate", self.feedback_rate, 0.0, self.control_rate, "Hz")
        check_number("feedback_deadband", self.feedback_deadband, 0.0, 1.0)
        check_number("feedback_tilt_trigger", self.feedback_tilt_trigger, 0.0, 0.5, "rad")
        if self.speed_profile is not None:
            self._check_speed_profile()
        if self.feedback_rate > 0.0 and (not self.replan or self.turn_per_step != 0.0):
            raise WalkingParameterError(
                "feedback_rate must be 0 with replan False or a turning walk (feedback stepping "
                f"plans straight steps), got {self.feedback_rate!r}"
            )
        ft = self.feedback_free_time
        if not (isinstance(ft, bool) or (isinstance(ft, str) and ft == "infeasible")):
            raise WalkingParameterError(
                f"feedback_free_time must be True, False or 'infeasible', got {ft!r}"
            )
        fr = check_period_range("feedback_period_range", self.feedback_period_range)
        object.__setattr__(self, "feedback_period_range", fr)
        check_number("contact_threshold", self.contact_threshold, 0.0, 1000.0, "N")
        if not isinstance(self.ground_adaptation, bool):
            raise WalkingParameterError(
                f"ground_adaptation must be True or False, got {self.ground_adaptation!r}"
            )
        check_number(
            "touchdown_descent_speed", self.touchdown_descent_speed, 0.0, 1.0, "m/s", open_low=True
        )
        check_number("touchdown_max_descent", self.touchdown_max_descent, 0.0, 0.2, "m")
        check_number("landing_xy_fraction", self.landing_xy_fraction, 0.5, 1.0)
        check_number("landing_cop_rate", self.landing_cop_rate, 0.0, 200.0, "rad/(m s)")
        check_number("landing_cop_band", self.landing_cop_band, 0.0, 1.0, open_low=True)
        check_number("ground_slope_limit", self.ground_slope_limit, 0.0, 0.5, "rad", open_low=True)
        check_number("edge_release_tilt", self.edge_release_tilt, 0.0, 0.5, "rad")
        check_number("settle_time", self.settle_time, 0.0, 10.0, "s")
        check_number("start_duration", self.start_duration, 0.2, 10.0, "s")
        check_number("start_transfer", self.start_transfer, 0.0, self.start_duration, "s", open_low=True)
        check_number("hold_time", self.hold_time, 0.0, 30.0, "s")
        if self.stop_step_length is not None:
            check_number("stop_step_length", self.stop_step_length, -0.3, 0.6, "m")
        check_number("stop_min_period", self.stop_min_period, 0.0, 5.0, "s")
        for name, allowed in (
            ("first_stance", SIDES),
            ("velocity_policy", ("thesis", "measured")),
            ("stop_policy", ("thesis", "measured")),
            ("controller", ("qp", "pinv")),
            ("load_feedforward", ("lipm", "gravity", "none")),
            ("base_state", ("truth", "estimated")),
            ("base_angular_velocity", ("gyro", "kinematic")),
        ):
            if getattr(self, name) not in allowed:
                raise WalkingParameterError(
                    f"{name} must be one of {allowed}, got {getattr(self, name)!r}"
                )
        if self.controller == "qp" and self.qp_solver not in available_solvers():
            raise WalkingParameterError(
                f"qp_solver must be one of the installed solvers {available_solvers()}, "
                f"got {self.qp_solver!r}"
            )
        if self.zmp_constraint and self.controller != "qp":
            raise WalkingParameterError("zmp_constraint must be False unless controller is 'qp'")
        for name in ("step_length_bounds", "step_width_bounds"):
            b = getattr(self, name)
            if b is not None:
                ok = isinstance(b, tuple | list) and len(b) == 2
                if not ok or not all(math.isfinite(v) for v in b) or not (b[0] <= b[1]):
                    raise WalkingParameterError(
                        f"{name} must be None or a pair (lower, upper) of finite numbers with "
                        f"lower <= upper [m], got {b!r}"
                    )
                object.__setattr__(self, name, (float(b[0]), float(b[1])))
        if self.step_width_bounds is not None and self.step_width_bounds[0] < 0.0:
            raise WalkingParameterError(
                f"step_width_bounds must have lower >= 0 [m], got {self.step_width_bounds!r}"
            )
        try:
            self.wbc_parameters()
        except ValueError as exc:  # e.g. gain_time: K δt < 2 for every WBC gain K
            raise WalkingParameterError(str(exc)) from exc

    def _check_speed_profile(self) -> None:
        from lipm_opt.errors import InvalidParameterError
        from lipm_opt.feedback import SpeedProfile

        sp = self.speed_profile
        try:
            prof = sp if isinstance(sp, SpeedProfile) else SpeedProfile(sp, "speed_profile")  # type: ignore[arg-type]
        except (InvalidParameterError, TypeError) as exc:
            raise WalkingParameterError(
                "speed_profile must be None or (time [s], speed [m/s]) pairs, times >= 0 strictly "
                f"increasing, speeds in [-10, 10] m/s, got {sp!r}"
            ) from exc
        object.__setattr__(
            self, "speed_profile", tuple(zip(prof.times.tolist(), prof.speeds.tolist(), strict=True))
        )
        b = _number_pair(self.speed_period_bounds)
        if b is None or not (0.2 <= b[0] <= b[1] <= 5.0):
            raise WalkingParameterError(
                f"speed_period_bounds must be (T_min, T_max) with 0.2 <= T_min <= T_max <= 5 [s], "
                f"got {self.speed_period_bounds!r}"
            )
        object.__setattr__(self, "speed_period_bounds", b)
        if self.feedback_rate > 0.0 or self.turn_per_step != 0.0 or not self.replan:
            raise WalkingParameterError(
                "speed_profile needs feedback_rate 0, turn_per_step 0 and replan True (each step "
                f"is timed at its start), got {sp!r}"
            )

    def feedback_timing(self) -> str:
        """The feedback replans' step timing in words (``feedback_free_time`` and
        ``feedback_period_range``), for reports and study descriptions."""
        free = self.feedback_free_time
        if free is False:
            return "step time fixed"
        lo, hi = self.feedback_period_range
        text = f"step time free ({lo:g}-{hi:g} T)"
        return text + " when the fixed-time plan is infeasible" if free == "infeasible" else text

    def gait(
        self,
        com_height: float,
        policy: str | None = None,
        step_width: float | None = None,
        swing_speed: float | None = None,
    ) -> GaitParameters:
        """The planner's gait for a LIPM of height ``com_height`` [m] (landing on z = 0);
        ``step_width`` [m] is used when the parameters leave it to the robot (None);
        ``swing_speed`` [m/s] is the robot's swing-foot speed scale
        (:attr:`WalkingRobot.swing_speed`): with ``swing_cruise`` None each swing cruises just
        enough to stay within ``swing_speed_fraction`` of it (None: the quintic)."""
        width = self.step_width if self.step_width is not None else step_width
        if width is None:
            raise WalkingParameterError("step_width must be given (here or by the robot) [m]")
        auto = self.swing_cruise is None and swing_speed is not None
        return GaitParameters(
            period=self.period,
            double_support_ratio=self.double_support_ratio,
            single_support_length=self.single_support_length,
            swing_height=self.swing_height,
            swing_cruise=self.swing_cruise or 0.0,
            swing_speed_limit=self.swing_speed_fraction * swing_speed if auto else None,
            n_preview=self.n_preview,
            com_height=com_height,
            step_length=self.step_length,
            step_width=width,
            velocity_policy=policy or self.velocity_policy,
            landing_height=0.0,
            step_length_bounds=self.step_length_bounds,
            step_width_bounds=self.step_width_bounds,
        )

    def wbc_parameters(self) -> WbcParameters:
        """Gains and settings of the whole-body controller at this control rate."""
        return WbcParameters(
            gain_time=self.gain_time,
            control_period=1.0 / self.control_rate,
            solver=self.qp_solver,
            damping=self.qp_damping,
            torso_orientation_gain=self.torso_orientation_gain,
        )

    def _check_torso_gain(self) -> None:
        """``torso_orientation_gain``: three numbers (roll, pitch, yaw) [1/s] in (0, 1000] (the WBC
        checks them against ``gain_time``); stored as a tuple (a TOML array arrives as a list)."""
        name = "torso_orientation_gain"
        value = self.torso_orientation_gain
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 3:
            raise WalkingParameterError(
                f"{name} must be three gains (roll, pitch, yaw) in (0, 1000] 1/s, got {value!r}"
            )
        for i, k in enumerate(value):
            check_number(f"{name}[{i}]", k, 0.0, 1000.0, "1/s", open_low=True)
        object.__setattr__(self, name, tuple(float(k) for k in value))

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)

    @property
    def touchdown_fraction(self) -> float:
        """The swing fraction after which a contact is a touchdown: ``touchdown_min_fraction``,
        or by default 0.7, and 0.3 with feedback stepping. With feedback stepping each touchdown
        replans the double support on the foot where it landed, so a swing foot that meets the
        ground early (a scuff after a push, the base rolled) is taken as landed there; without
        it the double support moves the ZMP to the planned landing, and an early contact is
        better ignored until late in the swing. Measured on the bundled legs
        (``sim bench --only push_map``, QP, 50 Hz, against 0.7): the smallest push that fell
        rose by 50 N in 5 of the 16 direction x phase cells and fell in none; without feedback
        stepping 0.3 made the ``feedback_push`` row's QP walk fall in step 3."""
        if self.touchdown_min_fraction is not None:
            return self.touchdown_min_fraction
        return 0.3 if self.feedback_rate > 0.0 else 0.7

    @property
    def stop_period(self) -> float:
        """The stop step's period max(T, ``stop_min_period``) [s]."""
        return max(self.period, self.stop_min_period)

    @property
    def swing_duration(self) -> float:
        """T (1 - r) [s]."""
        return self.period * (1.0 - self.double_support_ratio)


def walk_reach(params: WalkingParameters) -> float:
    """How far from the start [m] a walk's planned positions can get: (steps + 2) foot advances
    d_ss + Δx for a straight walk (the stop step and the first preview), at most the diameter
    2 R of the circle a turning walk runs on, R = advance / (2 sin(ψ_t / 2)). The planner
    (:func:`lipm_opt.plan_step`) takes positions within ±``MAX_POSITION`` (1000 m) only."""
    advance = abs(params.single_support_length + params.step_length)
    straight = (params.steps + 2) * advance
    psi = abs(params.turn_per_step)
    if psi == 0.0:
        return straight
    return min(straight, 2.0 * advance / (2.0 * math.sin(psi / 2.0)))


def max_straight_steps(params: WalkingParameters) -> int:
    """The largest step count whose straight walk stays in the planner's range (:func:`walk_reach`)."""
    advance = abs(params.single_support_length + params.step_length)
    if advance == 0.0:
        return MAX_STEPS
    return max(0, min(MAX_STEPS, math.floor((MAX_POSITION - REACH_MARGIN) / advance) - 2))
