"""The autopilot: L1 guidance, inner loops and time-of-arrival control (no JSBSim).

``Autopilot.step`` runs once per control step, a sequence of phases each a method of its own
(docs/flight.md): lateral guidance (L1 + arc feed-forward → a bank command clipped to the bank
and turn-rate limits and slewed at the roll-rate limit), the gain schedule (q̄_ref/q̄), roll and
yaw (aileron and rudder), the speed estimate (gusts filtered out), the time of arrival
(``ArrivalTimeControl``: the airspeed command), pitch (altitude → climb rate, speed before
height → elevator) and throttle; a fly-by-wire card's aileron and elevator come from
``fbw_aileron``/``fbw_elevator``. Each law is one function below, the one that flies and the
one the tests check. Everything is SI and scalar ``math``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from ..airframe import G_MPS2, Airframe
from ..geometry import Arc
from ..planning.timing import CALM, PathTimer, SteadyWind, arc_time_left_s, groundspeed_mps
from .tracker import PathTracker, TrackPoint, wrap_pi


def clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


# ---------------------------------------------------------------------------------------------
# Guidance laws (pure functions)


def l1_distance_m(groundspeed_mps: float, period_s: float, damping: float) -> float:
    """L1 look-ahead distance ζ·T·V/π: the loop's period ``T`` and damping ``ζ`` set it."""
    l1 = damping * period_s * groundspeed_mps / math.pi
    return 1.0 if l1 < 1.0 else l1


def l1_lateral_accel(
    xtrack_m: float,
    course_error_rad: float,
    groundspeed_mps: float,
    l1_m: float,
    damping: float,
) -> float:
    """Park–Deyst–How lateral acceleration (m/s², + = turn right) towards a straight track.

    ``xtrack_m`` is + right of track, ``course_error_rad`` + when the ground track points right
    of the path. The reference point lies ``l1_m`` ahead on the track (intercept at most 45°,
    as in ArduPilot's implementation); η is the angle from the velocity to it and
    a = K·V²/L1·sin η with K = 4ζ² (K = 2 is Park's ζ = 1/√2).
    """
    ratio = clip(xtrack_m / l1_m, -_SQRT_HALF, _SQRT_HALF)
    eta = clip(-math.asin(ratio) - course_error_rad, -_HALF_PI, _HALF_PI)
    return 4.0 * damping * damping * groundspeed_mps**2 / l1_m * math.sin(eta)


def bank_limit_rad(airframe: Airframe, airspeed_mps: float, limit_turn_rate: bool) -> float:
    """min(max bank, bank that gives the turn-rate limit at this airspeed)."""
    v = 1.0 if airspeed_mps < 1.0 else airspeed_mps
    return airframe.max_bank_rad(v, limit_turn_rate=limit_turn_rate)


_SQRT_HALF = math.sqrt(0.5)
_HALF_PI = math.pi / 2

LOAD_FACTOR_TAU_S = 0.2  # low-pass of the measured n_z the turn-rate limiter divides by
POWER_TAU_S = 2.0  # low-pass of the throttle and airspeed shortfall the energy priority reads
# MIL-F-8785C's along-track turbulence scale length above 2000 ft (1750 ft): a gust lasts about
# this over V (the time-of-arrival law counts the gust's share of the time to go, gust_share)
GUST_LENGTH_M = 533.4
GUST_FILTER_S = 5.0  # the time-of-arrival law's estimate of the gust now: low-passed this long
CALM_TAILWIND_FILTER_S = 20.0  # … and without a forecast, of the measured tailwind
TOA_SLEW_MPS2 = 0.5  # the time-of-arrival law's airspeed command moves at most this fast
FULL_POWER = 0.95  # low-passed throttle at or above which the aircraft has no power left
IDLE_POWER = 0.05  # low-passed throttle at or below which it has no power left to take off
UNDERSPEED_DEADBAND_MPS = 0.5  # shortfall at full power (excess at idle) left to the throttle
# the integrators' bounds in surface units (the c172x's, whose gains were tuned with them:
# 0.5 rad·s × roll_ki 0.5, 0.2 rad·s × yaw_kibeta 2.0)
AILERON_INT_MAX = 0.25
RUDDER_INT_MAX = 0.4
ROLL_INT_BAND_RAD = 0.05  # the roll loop integrates only this near its command (no wind-up)
CLIMB_INT_MAX = 10.0  # m: the climb-rate loop's integral bound
PITCH_INT_MAX = 0.3  # rad·s: the pitch loop's integral bound
SCHEDULE_MIN = 0.25  # bounds of the gain schedule's factor q̄_ref/q̄
SCHEDULE_MAX = 4.0
QBAR_TAU_S = 0.5  # low-pass of the dynamic pressure the gain schedule reads
LOAD_INT_MAX = 0.5  # g: the fly-by-wire flight-path integrator's bound
FBW_MIN_COS_BANK = 0.2  # fbw: the load factor of the bank, 1/cosφ, is taken at most 1/this
ENERGY_SINK_FACTOR = 2.0  # the energy priority may sink at up to this × the climb-rate limit


def turn_rate_bank_rad(airframe: Airframe, airspeed_mps: float, load_factor: float) -> float:
    """The bank at which lift ``n·g`` turns the flight path at the turn-rate limit.

    The horizontal turn rate is ``n·g·sinφ/V``; g·tanφ/V is its level-turn case ``n = 1/cosφ``.
    When the altitude loop pulls more than level flight needs (after the sag of a quick roll-in),
    the same bank turns faster, so the limiter judges the bank by the measured ``n``. Below
    ``1/cosφ`` the level-turn bound (``bank_limit_rad``) is the tighter one.
    """
    v = 1.0 if airspeed_mps < 1.0 else airspeed_mps
    omega = math.radians(airframe.turn_rate_limit_dps(v))
    s = omega * v / ((1.0 if load_factor < 1.0 else load_factor) * G_MPS2)
    return math.asin(1.0 if s > 1.0 else s)


def slew(current: float, target: float, max_step: float) -> float:
    """Move ``current`` towards ``target`` by at most ``max_step`` (the roll-rate limit)."""
    return current + clip(target - current, -max_step, max_step)


def feed_forward_curvature_1pm(
    tp: TrackPoint, groundspeed_mps: float, roll_rate_rps: float, roll_lag_s: float
) -> float:
    """The path curvature the arc feed-forward flies: this segment's, switched to the next
    segment's half a roll-in (plus the roll loop's lag) early, so that the bank is halfway
    through its change when the path's curvature changes."""
    kappa = tp.curvature_1pm
    nxt = tp.next_curvature_1pm
    if tp.segment_left_m < math.inf and nxt != kappa:
        vg = groundspeed_mps
        dphi = abs(math.atan(nxt * vg * vg / G_MPS2) - math.atan(kappa * vg * vg / G_MPS2))
        lead = vg * (0.5 * dphi / roll_rate_rps + roll_lag_s)
        if tp.segment_left_m < lead:
            return nxt
    return kappa


def gust_share(time_to_go_s: float, gust_time_s: float) -> float:
    """Share of a gust's along-track speed that lasts, on average, over the time to go.

    A gust that decays like exp(−t/τ) (the along-track gust's correlation, τ = L_u / V) adds
    g·τ·(1 − e^(−T/τ)) to the distance flown in the time to go T: (τ/T)·(1 − e^(−T/τ)) of what
    the gust would add were it steady — 1 near the end, τ/T far from it (no chasing of gusts
    the remaining path will average out).
    """
    if time_to_go_s <= 0.0:
        return 1.0
    x = time_to_go_s / gust_time_s
    return (1.0 - math.exp(-x)) / x


def toa_airspeed_mps(
    remaining_m: float,
    time_to_go_s: float,
    tailwind_mps: float,
    min_mps: float,
    max_mps: float,
    plan_mps: float | None = None,
    catch_up_s: float = math.inf,
) -> float:
    """Airspeed that covers ``remaining_m`` in ``time_to_go_s`` with this along-track wind.

    That is v_p + g·L/T with g = v_p + tailwind the ground speed at the plan speed v_p, L =
    remaining/g − T the schedule error and T the time to go: the error is spread over the whole
    time to go. With ``plan_mps`` and ``catch_up_s``, an error is made up within ``catch_up_s``
    instead (v_p + g·L/catch_up_s while more time is left): far from the end a loss to a gust is
    caught up at once, so that the speed in hand is there for the losses near the end, which
    cannot wait.
    """
    if time_to_go_s <= 0.0:
        return max_mps
    v = remaining_m / time_to_go_s - tailwind_mps
    if plan_mps is not None and time_to_go_s > catch_up_s:
        ground = plan_mps + tailwind_mps
        if ground > 0.0:
            v = plan_mps + ground * (remaining_m / ground - time_to_go_s) / catch_up_s
    return clip(v, min_mps, max_mps)


def schedule_factor(qbar_ref_pa: float, qbar_pa: float) -> float:
    """The surface gains' factor q̄_ref/q̄, within [SCHEDULE_MIN, SCHEDULE_MAX]; 1 when either
    is not known (≤ 0 or NaN).

    A surface's moment is q̄·S·c·C_δ·δ: its power grows with the dynamic pressure. Gains derived
    at q̄_ref keep their closed-loop dynamics at another q̄ when multiplied by q̄_ref/q̄. Bounded
    (a factor 4 either way): beyond it the linear model the gains came from no longer holds,
    and near the stall an unbounded factor would saturate every surface on noise.
    """
    if not (qbar_ref_pa > 0.0 and qbar_pa > 0.0):
        return 1.0
    return clip(qbar_ref_pa / qbar_pa, SCHEDULE_MIN, SCHEDULE_MAX)


def speed_integrator(integral: float, proportional: float, increment: float) -> float:
    """The throttle loop's integral term after ``increment``, clamped so that with the
    ``proportional`` part (trim included) it takes the throttle to idle or full and no further
    (clamping anti-wind-up: nothing to unwind when the airspeed comes back, as it does when a
    long gust reverses; an updraft held at height can need idle)."""
    p = proportional
    lo, hi = -p if p > 0.0 else 0.0, 1.0 - p if p < 1.0 else 0.0
    return clip(integral + increment, lo, hi)


# ---------------------------------------------------------------------------------------------
# The autopilot's records


@dataclass(slots=True)
class Sensors:
    """What the autopilot reads each control step (SI, filled in place by the flight loop)."""

    t_s: float = 0.0
    east_m: float = 0.0
    north_m: float = 0.0
    alt_m: float = 0.0
    v_north_mps: float = 0.0
    v_east_mps: float = 0.0
    v_down_mps: float = 0.0
    airspeed_mps: float = 0.0
    bank_rad: float = 0.0
    pitch_rad: float = 0.0
    roll_rate_rps: float = 0.0
    pitch_rate_rps: float = 0.0
    yaw_rate_rps: float = 0.0
    beta_rad: float = 0.0
    load_factor: float = 1.0  # n_z in g
    qbar_pa: float = math.nan  # dynamic pressure (NaN: not measured, the gains not scheduled)


@dataclass(frozen=True)
class Trim:
    """The trimmed state the loops work around (the aileron and rudder integrators start at
    its surfaces)."""

    pitch_rad: float
    throttle: float
    bank_rad: float = 0.0
    aileron: float = 0.0  # trimmed surface commands
    rudder: float = 0.0


@dataclass(slots=True)
class LoopState:
    """The inner loops' memory: integrators, filters and the commands they slew."""

    bank_cmd_rad: float = 0.0
    aileron_int: float = 0.0  # the roll loop's integral term, in aileron (starts at the trim's)
    rudder_int: float = 0.0  # the sideslip loop's, in rudder (starts at the trim's)
    pitch_int: float = 0.0
    climb_int: float = 0.0
    speed_int: float = 0.0  # throttle
    speed_est_mps: float = 0.0  # the airspeed with the gusts filtered out (the speed loop's)
    through_air_mps: float = 0.0  # |v − forecast wind| of the last step (0: not yet read)
    airspeed_cmd_mps: float = 0.0  # what the speed loop holds (the time of arrival's command)
    load_factor: float = 1.0  # n_z, low-passed (LOAD_FACTOR_TAU_S)
    underspeed_mps: float = 0.0  # airspeed command − airspeed, low-passed (POWER_TAU_S)
    throttle_lp: float = 0.0  # the throttle command, low-passed (POWER_TAU_S)
    climb_cmd_mps: float = 0.0  # the climb-rate command of the last step
    qbar_pa: float = math.nan  # the measured dynamic pressure, low-passed (QBAR_TAU_S)
    load_int: float = 0.0  # fbw: the flight-path loop's integral term, in g


_new_tuple = tuple.__new__  # a NamedTuple built without its Python-level __new__ (40 Hz)


class Command(NamedTuple):
    """One control step's surface commands and the guidance values behind them."""

    aileron: float
    elevator: float
    rudder: float
    throttle: float
    bank_cmd_rad: float
    airspeed_cmd_mps: float
    alt_cmd_m: float
    track: TrackPoint


# ---------------------------------------------------------------------------------------------
# Time of arrival


class ArrivalTimeControl:
    """The time-of-arrival law: the airspeed command that makes the planned arrival.

    Inputs each step: the time, ground velocity and sideslip (``Sensors``), the ``TrackPoint``,
    the airspeed the speed loop holds and the last command. State: the measured tailwind's
    excess over the forecast (``tailwind_mps``, low-passed) and the forecast, each segment's time
    at the plan speed in the plan's steady ``wind`` (calm, or beyond the plan speed: length/speed).
    """

    def __init__(
        self, tracker: PathTracker, *, plan_speed_mps: float, eta_s: float, wind: SteadyWind
    ) -> None:
        self.wind = wind  # the plan's forecast
        self.tailwind_mps = 0.0  # measured along-track wind minus the forecast's, low-passed
        self.started = False  # the tailwind filter has its first measurement
        self.replan(tracker, plan_speed_mps=plan_speed_mps, eta_s=eta_s)

    def replan(self, tracker: PathTracker, *, plan_speed_mps: float, eta_s: float) -> None:
        """A new path to the (new) arrival time; the tailwind estimate is kept."""
        self.tracker, self.plan_speed_mps, self.eta_s = tracker, plan_speed_mps, eta_s
        v, segs = max(plan_speed_mps, 1.0), tracker.segments
        wind = self.wind if v > self.wind.speed_mps else CALM
        self._seg_len = [g.length_m for g in segs]
        self._seg_time = [PathTimer.of((g,), wind).time_s(v) for g in segs]
        # on an arc in wind the ground speed changes along it: the time left is tabulated
        self._arc_left: list[list[float] | None] = [
            arc_time_left_s(g, airspeed_mps=v, wind=wind).tolist()
            if isinstance(g, Arc) and not wind.calm
            else None
            for g in segs
        ]
        # forecast time and length from the start of segment i to the end
        self._time_from = [0.0] * (len(segs) + 1)
        self._len_from = [0.0] * (len(segs) + 1)
        for i in range(len(segs) - 1, -1, -1):
            self._time_from[i] = self._time_from[i + 1] + self._seg_time[i]
            self._len_from[i] = self._len_from[i + 1] + self._seg_len[i]
        self._fc_wind = wind
        self._fc_calm = wind.calm

    def forecast_tailwind_mps(self, remaining_m: float) -> float:
        """Average effective tailwind (ground speed − plan airspeed) over the rest of the path.

        The forecast time to go at the plan speed is the active segment's share plus the time
        of the segments after it; remaining / that − plan speed is the tailwind that makes the
        ToA law's ``remaining / time_to_go − tailwind`` exact when on schedule. Zero in calm air.
        """
        if self._fc_calm:
            return 0.0
        i = self.tracker.index
        frac = clip((remaining_m - self._len_from[i + 1]) / self._seg_len[i], 0.0, 1.0)
        left = self._arc_left[i]
        if left is None:  # a line: the time left is the length's share
            here = frac * self._seg_time[i]
        else:  # an arc: interpolated in its time profile (points from the start)
            x = (1.0 - frac) * (len(left) - 1)
            k = min(int(x), len(left) - 2)
            here = left[k] + (x - k) * (left[k + 1] - left[k])
        tau = self._time_from[i + 1] + here
        return remaining_m / tau - self.plan_speed_mps if tau > 0.0 else 0.0

    def airspeed_cmd_mps(
        self,
        af: Airframe,
        s: Sensors,
        tp: TrackPoint,
        v_held: float,
        va: float,
        cmd_mps: float,
        dt: float,
    ) -> float:
        """The airspeed command after this step (``cmd_mps`` the last one): the plan speed
        without an arrival time, held in the last ``toa_min_time_s``, else slewed towards the
        law's airspeed for the forecast tailwind ahead plus the measured excess over the
        forecast, low-passed (20 s without a forecast; else gusts, GUST_FILTER_S, counted by
        ``gust_share``; docs/flight.md)."""
        time_to_go = self.eta_s - s.t_s
        if not math.isfinite(time_to_go):
            return self.plan_speed_mps
        if not time_to_go > af.toa_min_time_s:
            return cmd_mps
        # the along-track wind measured here (ground speed along the track − the held airspeed's
        # share along it) less the forecast's here
        course = tp.course_rad
        along = s.v_north_mps * math.cos(course) + s.v_east_mps * math.sin(course)
        measured = along - v_held * math.cos(s.beta_rad)
        here, fc = 0.0, self._fc_wind
        excess_share = 1.0
        if self._fc_calm:
            k = dt / CALM_TAILWIND_FILTER_S if self.started else 1.0
        else:
            k = dt / GUST_FILTER_S
            excess_share = gust_share(time_to_go, GUST_LENGTH_M / va)
            if va > fc.speed_mps:
                here = groundspeed_mps(airspeed_mps=va, course_rad=course, wind=fc) - va
        self.started = True
        self.tailwind_mps += k * ((measured - here) - self.tailwind_mps)
        ahead = self.forecast_tailwind_mps(tp.remaining_m)
        target = toa_airspeed_mps(
            tp.remaining_m,
            time_to_go,
            ahead + excess_share * self.tailwind_mps,
            af.min_speed_mps,
            af.max_speed_mps,
            self.plan_speed_mps,
            af.toa_catch_up_s,
        )
        return slew(cmd_mps, target, TOA_SLEW_MPS2 * dt)


# ---------------------------------------------------------------------------------------------
# The autopilot


@dataclass
class Autopilot:
    """One vehicle's autopilot; call ``step`` once per control period ``dt_s``."""

    airframe: Airframe
    tracker: PathTracker
    trim: Trim
    alt_cmd_m: float
    plan_speed_mps: float
    dt_s: float
    eta_s: float = math.inf  # planned arrival (absolute mission time); inf: no ToA control
    limit_turn_rate: bool = True
    wind: SteadyWind = CALM  # the steady wind the plan was timed in (the forecast)
    # the most height the energy priority may give up below the command (from the room the
    # vehicle has on its altitude layer; +inf where it passes near no other vehicle)
    energy_band_m: float = math.inf
    state: LoopState = field(default_factory=LoopState)
    arrival: ArrivalTimeControl = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        st = self.state
        st.airspeed_cmd_mps = self.plan_speed_mps
        st.throttle_lp = self.trim.throttle
        st.bank_cmd_rad = self.trim.bank_rad
        st.aileron_int = clip(self.trim.aileron, -AILERON_INT_MAX, AILERON_INT_MAX)
        st.rudder_int = clip(self.trim.rudder, -RUDDER_INT_MAX, RUDDER_INT_MAX)
        # the filters' gains per control step
        dt = self.dt_s
        self._k_load = min(dt / LOAD_FACTOR_TAU_S, 1.0)
        self._k_qbar = min(dt / QBAR_TAU_S, 1.0)
        self._k_power = dt / POWER_TAU_S
        self._wind_north_mps, self._wind_east_mps = self.wind.north_mps, self.wind.east_mps
        self.arrival = ArrivalTimeControl(
            self.tracker, plan_speed_mps=self.plan_speed_mps, eta_s=self.eta_s, wind=self.wind
        )

    def replace_path(self, tracker: PathTracker, *, eta_s: float, speed_mps: float) -> None:
        """Fly a new plan (a re-plan) from the current state."""
        self.tracker, self.eta_s, self.plan_speed_mps = tracker, eta_s, speed_mps
        self.arrival.replan(tracker, plan_speed_mps=speed_mps, eta_s=eta_s)

    def step(self, s: Sensors) -> Command:
        """One control step: the phases in order, each reading what the ones before it set."""
        st = self.state
        va = 1.0 if s.airspeed_mps < 1.0 else s.airspeed_mps
        bank_before = st.bank_cmd_rad
        tp = self.lateral_guidance(s, va)
        kq = self.gain_schedule(s)
        aileron, rudder = self.roll_and_yaw(s, va, bank_before, kq)
        v_held = self.speed_estimate(s, va)
        st.airspeed_cmd_mps = self.arrival.airspeed_cmd_mps(
            self.airframe, s, tp, v_held, va, st.airspeed_cmd_mps, self.dt_s
        )
        elevator = self.pitch(s, va, v_held, kq)
        throttle = self.throttle(v_held)
        return _new_tuple(
            Command,
            (
                aileron,
                elevator,
                rudder,
                throttle,
                st.bank_cmd_rad,
                st.airspeed_cmd_mps,
                self.alt_cmd_m,
                tp,
            ),
        )

    # --- the phases ---------------------------------------------------------------------------

    def bank_limit(self, s: Sensors, va: float) -> float:
        """The bank the guidance may command now: the card's bank limit, and with the turn-rate
        limit on, the bank that turns the path at the limit at the measured (low-passed) n_z."""
        af, st = self.airframe, self.state
        st.load_factor += (s.load_factor - st.load_factor) * self._k_load
        limit = self.limit_turn_rate
        phi_max = bank_limit_rad(af, va, limit)
        if limit:
            phi_n = turn_rate_bank_rad(af, va, st.load_factor)
            phi_max = phi_n if phi_n < phi_max else phi_max
        return phi_max

    def lateral_guidance(self, s: Sensors, va: float) -> TrackPoint:
        """Where the vehicle is on its path, and the bank command (``state.bank_cmd_rad``):
        L1 guidance plus the arc feed-forward, atan(a/g) clipped to ``bank_limit`` and slewed
        at the roll-rate limit."""
        af, st = self.airframe, self.state
        phi_max = self.bank_limit(s, va)
        tracker = self.tracker
        anticipation = 0.0
        if tracker.fly_by:
            # the turn is flown inside the planning share of the bank, as an arc would be
            radius = va * va / (G_MPS2 * math.tan(phi_max) * (1.0 - af.turn_reserve))
            anticipation = radius * math.tan(0.5 * tracker.turn_angle_rad())
        tp = tracker.update(s.east_m, s.north_m, anticipation_m=anticipation)
        vn, ve = s.v_north_mps, s.v_east_mps
        vg = math.hypot(vn, ve)
        damping = af.l1_damping
        l1 = l1_distance_m(vg, af.l1_period_s, damping)
        roll_rate = math.radians(af.roll_rate_limit_dps)
        kappa = feed_forward_curvature_1pm(tp, vg, roll_rate, af.roll_lag_s)
        course_error = wrap_pi(math.atan2(ve, vn) - tp.course_rad)
        accel = kappa * vg * vg + l1_lateral_accel(tp.xtrack_m, course_error, vg, l1, damping)
        bank_target = clip(math.atan(accel / G_MPS2), -phi_max, phi_max)
        bank = slew(st.bank_cmd_rad, bank_target, roll_rate * self.dt_s)
        st.bank_cmd_rad = clip(bank, -phi_max, phi_max)
        return tp

    def gain_schedule(self, s: Sensors) -> float:
        """Every surface gain's factor q̄_ref/q̄ (``schedule_factor``) on the low-passed q̄: a gust
        changes q̄ and the surfaces' power together, but the gains should not chatter with it.
        The integrators hold surface units: a new factor changes how fast they move, never the
        surface they hold."""
        st = self.state
        q = st.qbar_pa
        if q > 0.0:
            q += (s.qbar_pa - q) * self._k_qbar
        elif s.qbar_pa > 0.0:
            q = s.qbar_pa
        st.qbar_pa = q
        return schedule_factor(self.airframe.qbar_ref_pa, q)

    def roll_and_yaw(
        self, s: Sensors, va: float, bank_before: float, kq: float
    ) -> tuple[float, float]:
        """(aileron + rolls right, rudder): a PID roll loop on the bank command; a sideslip loop
        (+ rudder gives + β) with a yaw damper on the yaw rate beyond a coordinated turn's
        g·sinφ/V and a feed-forward against the adverse yaw of rolling (docs/flight.md)."""
        af, st, dt = self.airframe, self.state, self.dt_s
        bank = st.bank_cmd_rad
        e_phi = bank - s.bank_rad
        if abs(e_phi) < ROLL_INT_BAND_RAD:  # integrate near the command: no wind-up rolling in
            x = st.aileron_int + kq * af.roll_ki * e_phi * dt
            st.aileron_int = clip(x, -AILERON_INT_MAX, AILERON_INT_MAX)
        if af.loop == "fbw":  # (the card's, read each step: a card may be swapped in flight)
            aileron = self.fbw_aileron(e_phi, (bank - bank_before) / dt)
        else:
            x = st.aileron_int + kq * (af.roll_kp * e_phi - af.roll_kd * s.roll_rate_rps)
            aileron = clip(x, -1.0, 1.0)
        beta = s.beta_rad
        x = st.rudder_int - kq * af.yaw_kibeta * beta * dt
        st.rudder_int = clip(x, -RUDDER_INT_MAX, RUDDER_INT_MAX)
        r_turn = G_MPS2 * math.sin(s.bank_rad) / va
        x = st.rudder_int + kq * (
            -af.yaw_kbeta * beta
            + af.yaw_kr * (s.yaw_rate_rps - r_turn)
            - af.yaw_kroll * s.roll_rate_rps
        )
        return aileron, clip(x, -1.0, 1.0)

    def speed_estimate(self, s: Sensors, va: float) -> float:
        """The airspeed the speed loop holds, gusts filtered out: a complementary filter, the
        speed through the forecast air mass |v − w| the fast part, the measured airspeed the slow
        one (k = dt·V/GUST_LENGTH_M); below the card's minimum speed the lower of it and the
        measured airspeed (the stall margin; docs/flight.md)."""
        st = self.state
        un = s.v_north_mps - self._wind_north_mps
        ue = s.v_east_mps - self._wind_east_mps
        through_air = math.sqrt(un * un + ue * ue + s.v_down_mps * s.v_down_mps)
        if st.through_air_mps == 0.0:
            st.speed_est_mps = va
        else:
            k = self.dt_s * va / GUST_LENGTH_M
            st.speed_est_mps += (through_air - st.through_air_mps) + (va - st.speed_est_mps) * k
        st.through_air_mps = through_air
        est = st.speed_est_mps
        return est if va >= self.airframe.min_speed_mps else min(est, va)

    def climb_rate_command(self, s: Sensors, va: float, v_held: float) -> float:
        """Altitude → climb rate, speed before height (TECS's under- and overspeed): at full
        power and short of airspeed (or below the card's minimum speed) at most
        −k·(shortfall − deadband), down to ``energy_band_m`` below the command; at idle and fast,
        at least k·(excess − deadband) (docs/flight.md)."""
        af, st = self.airframe, self.state
        max_climb = af.max_climb_mps
        x = af.alt_kp * (self.alt_cmd_m - s.alt_m)
        k = self._k_power
        short = st.underspeed_mps + (st.airspeed_cmd_mps - v_held - st.underspeed_mps) * k
        st.underspeed_mps = short
        sink = max_climb
        shortfall = 0.0  # of airspeed, that height gives way to
        if s.alt_m > self.alt_cmd_m - self.energy_band_m:
            if st.throttle_lp >= FULL_POWER and short > UNDERSPEED_DEADBAND_MPS:
                shortfall = short - UNDERSPEED_DEADBAND_MPS
            if va < af.min_speed_mps:
                shortfall = max(shortfall, af.min_speed_mps - va)
        if shortfall > 0.0:
            x = min(x, -af.energy_kv * shortfall)
            sink = ENERGY_SINK_FACTOR * max_climb
        elif (
            st.throttle_lp <= IDLE_POWER
            and short < -UNDERSPEED_DEADBAND_MPS
            and s.alt_m < self.alt_cmd_m + self.energy_band_m
        ):
            x = max(x, af.energy_kv * (-short - UNDERSPEED_DEADBAND_MPS))
        climb_cmd = clip(x, -sink, max_climb)
        st.climb_cmd_mps = climb_cmd
        return climb_cmd

    def pitch(self, s: Sensors, va: float, v_held: float, kq: float) -> float:
        """The elevator (+ nose down): climb rate → pitch (PI around the trimmed pitch) → a PID
        pitch loop; or, for a fly-by-wire card, ``fbw_elevator``."""
        af, st, dt = self.airframe, self.state, self.dt_s
        climb_cmd = self.climb_rate_command(s, va, v_held)
        if af.loop == "fbw":  # the FCS flies a load factor: the one that turns the flight path
            return clip(self.fbw_elevator(s, va, climb_cmd, kq), -1.0, 1.0)
        e_climb = climb_cmd - -s.v_down_mps
        st.climb_int = clip(st.climb_int + e_climb * dt, -CLIMB_INT_MAX, CLIMB_INT_MAX)
        theta_max = math.radians(af.max_pitch_deg)
        x = self.trim.pitch_rad + af.climb_kp * e_climb + af.climb_ki * st.climb_int
        e_theta = clip(x, -theta_max, theta_max) - s.pitch_rad
        # rad·s at the reference q̄ (× pitch_ki: elevator)
        st.pitch_int = clip(st.pitch_int + kq * e_theta * dt, -PITCH_INT_MAX, PITCH_INT_MAX)
        # damp the pitch rate beyond a level coordinated turn's, q = g·sinφ·tanφ/V: damping the
        # turn's own q sags the nose through every roll-in (and more g turns faster)
        q_turn = G_MPS2 * math.sin(s.bank_rad) * math.tan(s.bank_rad) / va
        x = -(
            kq * (af.pitch_kp * e_theta - af.pitch_kd * (s.pitch_rate_rps - q_turn))
            + af.pitch_ki * st.pitch_int
        )
        return clip(x, -1.0, 1.0)

    def throttle(self, v_held: float) -> float:
        """Airspeed → throttle: PI around the trimmed throttle (``speed_integrator``), and the
        throttle's low-pass the energy priority reads."""
        af, st, dt = self.airframe, self.state, self.dt_s
        e_v = st.airspeed_cmd_mps - v_held
        p = self.trim.throttle + af.speed_kp * e_v
        st.speed_int = speed_integrator(st.speed_int, p, af.speed_ki * e_v * dt)
        throttle = clip(p + st.speed_int, 0.0, 1.0)
        st.throttle_lp += (throttle - st.throttle_lp) * self._k_power
        return throttle

    # --- fly-by-wire --------------------------------------------------------------------------

    def fbw_aileron(self, e_phi: float, bank_rate_cmd: float) -> float:
        """The aileron of a fly-by-wire card: the FCS flies a roll rate, the bank error's
        (``bank_kp``) plus the command's own slew, over its roll rate per unit aileron."""
        af = self.airframe
        rate_cmd = af.bank_kp * e_phi + bank_rate_cmd
        x = self.state.aileron_int + rate_cmd / math.radians(af.fbw_roll_rate_dps)
        return clip(x, -1.0, 1.0)

    def fbw_elevator(self, s: Sensors, va: float, climb_cmd_mps: float, kq: float) -> float:
        """The elevator (+ nose down) of a fly-by-wire loop: the load factor that holds the
        flight path, n = cosγ/cosφ, plus the one that turns it towards the commanded climb,
        (V/g)·(k_p·Δγ + k_i·∫Δγ), over the FCS's g per unit elevator (× the schedule's q̄_ref/q̄:
        the FCS's g per unit grows with q̄)."""
        af, st = self.airframe, self.state
        gamma_cmd = math.asin(clip(climb_cmd_mps / va, -1.0, 1.0))
        gamma = math.asin(clip(-s.v_down_mps / va, -1.0, 1.0))
        e_gamma = gamma_cmd - gamma
        v_over_g = va / G_MPS2
        x = st.load_int + v_over_g * af.gamma_ki * e_gamma * self.dt_s
        st.load_int = clip(x, -LOAD_INT_MAX, LOAD_INT_MAX)
        cos_phi = math.cos(s.bank_rad)
        n_cmd = (
            math.cos(gamma) / (cos_phi if cos_phi > FBW_MIN_COS_BANK else FBW_MIN_COS_BANK)
            + v_over_g * af.gamma_kp * e_gamma
            + st.load_int
        )
        return -kq * (n_cmd - 1.0) / af.fbw_g_per_unit
