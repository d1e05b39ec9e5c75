"""The autopilot: L1 guidance, inner loops and time-of-arrival control (no JSBSim).

Structure (docs/flight.md): a ``PathTracker`` (flight/tracker.py) gives where the vehicle is on
its plan; nonlinear L1 guidance (Park, Deyst & How 2004) turns cross-track error and course
error into a lateral acceleration, to which an arc adds its centripetal feed-forward V²/R; the
bank command atan(a/g) is clipped to the airframe's bank and turn-rate limits and slewed at the
roll-rate limit; a PID roll loop drives the ailerons, a sideslip-zeroing loop the rudder, their
integrators starting at the trimmed surfaces, every surface gain scheduled with the dynamic
pressure from the card's ``qbar_ref_pa`` (``schedule_factor``). Altitude is held through pitch
(altitude → climb rate → pitch → elevator), airspeed through throttle, and the airspeed command
comes from the time-of-arrival law (with the plan's forecast wind, when given, for the legs
still ahead; a schedule error made up within ``toa_catch_up_s``); at full power and short of
airspeed, or at idle and above it, height gives way to speed. Everything is SI and scalar
``math``: it runs once per control step inside the flight loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from ..airframe import G_MPS2, Airframe
from ..geometry import Arc
from ..planning.timing import CALM, PathTimer, SteadyWind, arc_time_left_s, groundspeed_mps
from .tracker import PathTracker, TrackPoint


def clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


# ---------------------------------------------------------------------------------------------
# Guidance laws (pure functions)


def l1_distance_m(groundspeed_mps: float, *, period_s: float, damping: float) -> float:
    """L1 look-ahead distance ζ·T·V/π: the loop's period ``T`` and damping ``ζ`` set it."""
    return max(damping * period_s * groundspeed_mps / math.pi, 1.0)


def l1_lateral_accel(
    *,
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
    ratio = clip(xtrack_m / l1_m, -math.sqrt(0.5), math.sqrt(0.5))
    eta = clip(-math.asin(ratio) - course_error_rad, -math.pi / 2, math.pi / 2)
    return 4.0 * damping * damping * groundspeed_mps**2 / l1_m * math.sin(eta)


def bank_limit_rad(airframe: Airframe, airspeed_mps: float, *, limit_turn_rate: bool) -> float:
    """min(max bank, bank that gives the turn-rate limit at this airspeed)."""
    return airframe.max_bank_rad(max(airspeed_mps, 1.0), limit_turn_rate=limit_turn_rate)


_SQRT_HALF = math.sqrt(0.5)
_HALF_PI = math.pi / 2

LOAD_FACTOR_TAU_S = 0.2  # low-pass of the measured n_z the turn-rate limiter divides by
POWER_TAU_S = 2.0  # low-pass of the throttle and airspeed shortfall the energy priority reads
# MIL-F-8785C's along-track turbulence scale length above 2000 ft (1750 ft): a gust lasts about
# this over V (the time-of-arrival law counts the gust's share of the time to go, gust_share)
GUST_LENGTH_M = 533.4
GUST_FILTER_S = 5.0  # the time-of-arrival law's estimate of the gust now: low-passed this long
FULL_POWER = 0.95  # low-passed throttle at or above which the aircraft has no power left
IDLE_POWER = 0.05  # low-passed throttle at or below which it has no power left to take off
UNDERSPEED_DEADBAND_MPS = 0.5  # shortfall at full power (excess at idle) left to the throttle
# the integrators' bounds in surface units (the c172x's, whose gains were tuned with them:
# 0.5 rad·s × roll_ki 0.5, 0.2 rad·s × yaw_kibeta 2.0)
AILERON_INT_MAX = 0.25
RUDDER_INT_MAX = 0.4
SCHEDULE_MIN = 0.25  # bounds of the gain schedule's factor q̄_ref/q̄
SCHEDULE_MAX = 4.0
QBAR_TAU_S = 0.5  # low-pass of the dynamic pressure the gain schedule reads
LOAD_INT_MAX = 0.5  # g: the fly-by-wire flight-path integrator's bound
ENERGY_SINK_FACTOR = 2.0  # the energy priority may sink at up to this × the climb-rate limit


def turn_rate_bank_rad(airframe: Airframe, airspeed_mps: float, load_factor: float) -> float:
    """The bank at which lift ``n·g`` turns the flight path at the turn-rate limit.

    The horizontal turn rate is ``n·g·sinφ/V``; g·tanφ/V is its level-turn case ``n = 1/cosφ``.
    When the altitude loop pulls more than level flight needs (after the sag of a quick roll-in),
    the same bank turns faster, so the limiter judges the bank by the measured ``n``. Below
    ``1/cosφ`` the level-turn bound (``bank_limit_rad``) is the tighter one.
    """
    omega = math.radians(airframe.turn_rate_limit_dps(max(airspeed_mps, 1.0)))
    s = omega * max(airspeed_mps, 1.0) / (max(load_factor, 1.0) * G_MPS2)
    return math.asin(min(s, 1.0))


def slew(current: float, target: float, max_step: float) -> float:
    """Move ``current`` towards ``target`` by at most ``max_step`` (the roll-rate limit)."""
    return current + clip(target - current, -max_step, max_step)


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
    *,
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


# ---------------------------------------------------------------------------------------------
# The autopilot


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
    k = qbar_ref_pa / qbar_pa
    return SCHEDULE_MIN if k < SCHEDULE_MIN else SCHEDULE_MAX if k > SCHEDULE_MAX else k


@dataclass(slots=True)
class LoopState:
    """Integrators and slewed commands (mutable controller memory)."""

    bank_cmd_rad: float = 0.0
    aileron_int: float = 0.0  # the roll loop's integral term, in aileron (starts at the trim's)
    rudder_int: float = 0.0  # the sideslip loop's, in rudder (starts at the trim's)
    pitch_int: float = 0.0
    climb_int: float = 0.0
    speed_int: float = 0.0  # throttle
    speed_est_mps: float = 0.0  # the airspeed with the gusts filtered out (the speed loop's)
    through_air_mps: float = 0.0  # |v − forecast wind| of the last step (0: not yet read)
    airspeed_cmd_mps: float = 0.0
    tailwind_mps: float = 0.0  # measured along-track wind minus the forecast's, low-passed
    load_factor: float = 1.0  # n_z, low-passed (LOAD_FACTOR_TAU_S)
    underspeed_mps: float = 0.0  # airspeed command − airspeed, low-passed (POWER_TAU_S)
    throttle_lp: float = 0.0  # the throttle command, low-passed (POWER_TAU_S)
    climb_cmd_mps: float = 0.0  # the climb-rate command of the last step
    qbar_pa: float = math.nan  # the measured dynamic pressure, low-passed (QBAR_TAU_S)
    load_int: float = 0.0  # fbw: the flight-path loop's integral term, in g
    toa_started: bool = False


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
    _limits_cache: tuple[Airframe, tuple[float, float | None, float, float, float]] | None = field(
        default=None, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        self.state.airspeed_cmd_mps = self.plan_speed_mps
        self.state.throttle_lp = self.trim.throttle
        self.state.bank_cmd_rad = self.trim.bank_rad
        self.state.aileron_int = clip(self.trim.aileron, -AILERON_INT_MAX, AILERON_INT_MAX)
        self.state.rudder_int = clip(self.trim.rudder, -RUDDER_INT_MAX, RUDDER_INT_MAX)
        self._forecast()

    def _fbw_elevator(self, s: Sensors, va: float, climb_cmd_mps: float, kq: float) -> float:
        """The elevator (+ nose down) of a fly-by-wire loop: the load factor that holds the
        flight path, n = cosγ/cosφ, plus the one that turns it towards the commanded climb,
        (V/g)·(k_p·Δγ + k_i·∫Δγ), over the FCS's g per unit elevator (× the schedule's q̄_ref/q̄:
        the FCS's g per unit grows with q̄)."""
        af, st = self.airframe, self.state
        x = climb_cmd_mps / va
        gamma_cmd = math.asin(-1.0 if x < -1.0 else 1.0 if x > 1.0 else x)
        x = -s.v_down_mps / va
        gamma = math.asin(-1.0 if x < -1.0 else 1.0 if x > 1.0 else x)
        e_gamma = gamma_cmd - gamma
        v_over_g = va / G_MPS2
        x = st.load_int + v_over_g * af.gamma_ki * e_gamma * self.dt_s
        st.load_int = -LOAD_INT_MAX if x < -LOAD_INT_MAX else min(x, LOAD_INT_MAX)
        cos_phi = math.cos(s.bank_rad)
        n_cmd = (
            math.cos(gamma) / (cos_phi if cos_phi > 0.2 else 0.2)
            + v_over_g * af.gamma_kp * e_gamma
            + st.load_int
        )
        return -kq * (n_cmd - 1.0) / af.fbw_g_per_unit

    def replace_path(self, tracker: PathTracker, *, eta_s: float, speed_mps: float) -> None:
        """Fly a new plan (a re-plan) from the current state."""
        self.tracker, self.eta_s, self.plan_speed_mps = tracker, eta_s, speed_mps
        self._forecast()

    def _forecast(self) -> None:
        """Forecast time of each tracker segment at the plan speed in ``wind``, and the suffixes.

        Without a wind above the plan speed's reach (or in calm air) it is length / speed, which
        makes the forecast tailwind zero and the law the measured-wind one.
        """
        v, segs = max(self.plan_speed_mps, 1.0), self.tracker.segments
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

    def forecast_tailwind_mps(self, remaining_m: float) -> float:
        """Average effective tailwind (ground speed − plan airspeed) over the rest of the path.

        The forecast time to go at the plan speed is the active segment's share plus the time
        of the segments after it; remaining / that − plan speed is the tailwind that makes the
        ToA law's ``remaining / time_to_go − tailwind`` exact when on schedule.
        """
        if self._fc_wind.calm:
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

    def _limits(self, af: Airframe) -> tuple[float, float | None, float, float, float]:
        """Per-airframe constants of ``step`` (computed as the airframe's methods do)."""
        c = self._limits_cache
        if c is None or c[0] is not af:
            phi0 = math.radians(af.max_bank_deg)
            given = af.turn_rate_limit_dps_given
            omega_given = None if given is None else math.radians(given)
            g_tan = G_MPS2 * math.tan(math.radians(af.max_bank_deg))
            roll_rate = math.radians(af.roll_rate_limit_dps)
            theta_max = math.radians(af.max_pitch_deg)
            c = (af, (phi0, omega_given, g_tan, roll_rate, theta_max))
            self._limits_cache = c
        return c[1]

    def step(self, s: Sensors) -> Command:
        af, st, dt = self.airframe, self.state, self.dt_s
        phi0, omega_given, g_tan, roll_rate, theta_max = self._limits(af)
        vn, ve = s.v_north_mps, s.v_east_mps
        vg = math.hypot(vn, ve)
        va = max(s.airspeed_mps, 1.0)
        course = math.atan2(ve, vn)

        # --- lateral guidance ---
        # bank_limit_rad and turn_rate_bank_rad, with the turn-rate limit computed once
        limit_turn_rate = self.limit_turn_rate
        phi_max = phi0
        omega = 0.0
        if limit_turn_rate:
            omega = (
                omega_given if omega_given is not None else math.radians(math.degrees(g_tan / va))
            )
            phi_max = min(phi_max, math.atan(omega * va / G_MPS2))
        st.load_factor += (s.load_factor - st.load_factor) * min(dt / LOAD_FACTOR_TAU_S, 1.0)
        if limit_turn_rate:
            lf = st.load_factor
            ts = omega * va / ((1.0 if lf < 1.0 else lf) * G_MPS2)
            phi_max = min(phi_max, math.asin(min(ts, 1.0)))
        tracker = self.tracker
        anticip = 0.0
        if tracker.fly_by:
            # the turn is flown inside the planning share of the bank, as an arc would be
            radius = va * va / (G_MPS2 * math.tan(phi_max) * (1.0 - af.turn_reserve))
            anticip = radius * math.tan(0.5 * tracker.turn_angle_rad())
        tp = tracker.update(s.east_m, s.north_m, anticipation_m=anticip)
        damping = af.l1_damping
        l1 = max(damping * af.l1_period_s * vg / math.pi, 1.0)
        # feed-forward: the arc's centripetal acceleration, switched to the next segment's half a
        # roll-in (plus the roll loop's lag) early, so the bank is halfway there at the tangent
        kappa = tp.curvature_1pm
        if tp.segment_left_m < math.inf and tp.next_curvature_1pm != kappa:
            dphi = abs(
                math.atan(tp.next_curvature_1pm * vg * vg / G_MPS2)
                - math.atan(kappa * vg * vg / G_MPS2)
            )
            lead = vg * (0.5 * dphi / roll_rate + af.roll_lag_s)
            if tp.segment_left_m < lead:
                kappa = tp.next_curvature_1pm
        # l1_lateral_accel, inline
        ratio = tp.xtrack_m / l1
        lim = _SQRT_HALF
        ratio = -lim if ratio < -lim else lim if ratio > lim else ratio
        eta = -math.asin(ratio) - ((course - tp.course_rad + math.pi) % math.tau - math.pi)
        eta = -_HALF_PI if eta < -_HALF_PI else _HALF_PI if eta > _HALF_PI else eta
        accel = kappa * vg * vg + 4.0 * damping * damping * vg**2 / l1 * math.sin(eta)
        neg_phi_max = -phi_max
        x = math.atan(accel / G_MPS2)
        bank_target = neg_phi_max if x < neg_phi_max else phi_max if x > phi_max else x
        bank = bank_before = st.bank_cmd_rad
        max_step = roll_rate * dt
        x = bank_target - bank
        bank = bank + (-max_step if x < -max_step else max_step if x > max_step else x)
        bank = neg_phi_max if bank < neg_phi_max else phi_max if bank > phi_max else bank
        st.bank_cmd_rad = bank

        # the gain schedule: every surface gain × q̄_ref/q̄ (q̄ low-passed: a gust changes q̄
        # and the surfaces' power together, but the gains should not chatter with it); the
        # integrators hold surface units, so a new factor changes how fast they move, never the
        # surface they hold
        q = st.qbar_pa
        if q > 0.0:
            q += (s.qbar_pa - q) * min(dt / QBAR_TAU_S, 1.0)
        elif s.qbar_pa > 0.0:
            q = s.qbar_pa
        st.qbar_pa = q
        kq = schedule_factor(af.qbar_ref_pa, q)

        # roll loop → aileron (+ rolls right)
        e_phi = bank - s.bank_rad
        if abs(e_phi) < 0.05:  # integrate near the command only: no wind-up while rolling in
            x = st.aileron_int + kq * af.roll_ki * e_phi * dt
            st.aileron_int = -AILERON_INT_MAX if x < -AILERON_INT_MAX else min(x, AILERON_INT_MAX)
        fbw = af.loop == "fbw"  # (the card's, read each step: a card may be swapped in flight)
        if fbw:  # the FCS flies a roll rate: the bank error's, plus the command's own slew
            rate_cmd = af.bank_kp * e_phi + (bank - bank_before) / dt
            x = st.aileron_int + rate_cmd / math.radians(af.fbw_roll_rate_dps)
        else:
            x = st.aileron_int + kq * (af.roll_kp * e_phi - af.roll_kd * s.roll_rate_rps)
        aileron = -1.0 if x < -1.0 else 1.0 if x > 1.0 else x
        # sideslip loop → rudder (+ rudder gives + β, so oppose β); yaw damper on the yaw rate
        # beyond that of a coordinated turn, r = g·sinφ/V; and a roll-rate feed-forward against
        # the adverse yaw of rolling (the yaw moment due to roll rate). Without it β builds to
        # ~1° through every roll-in and the β loop's late correction swings the nose faster than
        # the turn (a fly-by turn's heading rate 20 % above the bank's g·tanφ/V).
        beta = s.beta_rad
        x = st.rudder_int - kq * af.yaw_kibeta * beta * dt
        st.rudder_int = -RUDDER_INT_MAX if x < -RUDDER_INT_MAX else min(x, RUDDER_INT_MAX)
        sin_phi = math.sin(s.bank_rad)
        r_turn = G_MPS2 * sin_phi / va
        x = st.rudder_int + kq * (
            -af.yaw_kbeta * beta
            + af.yaw_kr * (s.yaw_rate_rps - r_turn)
            - af.yaw_kroll * s.roll_rate_rps
        )
        rudder = -1.0 if x < -1.0 else 1.0 if x > 1.0 else x

        # --- the airspeed the speed loop holds: gusts rejected (a complementary filter) ---
        # the speed through the forecast air mass |v − w| carries the fast part, the measured
        # airspeed the slow part: a gust shorter than the along-track gust's correlation time
        # (GUST_LENGTH_M / V) is flown through at the aircraft's inertial speed instead of being
        # fought with the throttle (which costs the time of arrival a gust's worth of distance,
        # the gust's energy thrown away), while the air mass's mean airspeed is held. Below the
        # band's minimum the measured airspeed rules, so a gust never takes the stall margin.
        wind = self.wind
        un = vn - wind.speed_mps * math.cos(wind.to_course_rad)
        ue = ve - wind.speed_mps * math.sin(wind.to_course_rad)
        through_air = math.sqrt(un * un + ue * ue + s.v_down_mps * s.v_down_mps)
        if st.through_air_mps == 0.0:
            st.speed_est_mps = va
        else:
            k = dt * va / GUST_LENGTH_M
            st.speed_est_mps += (through_air - st.through_air_mps) + (va - st.speed_est_mps) * k
        st.through_air_mps = through_air
        v_held = st.speed_est_mps if va >= af.min_speed_mps else min(st.speed_est_mps, va)

        # --- time of arrival → airspeed command ---
        time_to_go = self.eta_s - s.t_s
        if math.isfinite(time_to_go) and time_to_go > af.toa_min_time_s:
            along = vn * math.cos(tp.course_rad) + ve * math.sin(tp.course_rad)
            measured = along - v_held * math.cos(s.beta_rad)
            # the forecast's tailwind here; the measured excess over it is low-passed and added
            # to the forecast for the rest of the path, whose legs may meet the wind at other
            # angles than this one. Without a forecast the filter (20 s) starts from the first
            # measurement and the excess is taken to last; with one it starts from the forecast
            # (excess 0), and the excess is gusts (GUST_FILTER_S), which last only about
            # GUST_LENGTH_M / V: only their share of the time to go counts (``gust_share``).
            here, fc = 0.0, self._fc_wind
            excess_share = 1.0
            if fc.calm:
                k = dt / 20.0 if st.toa_started else 1.0
            else:
                k = dt / GUST_FILTER_S
                excess_share = gust_share(time_to_go, GUST_LENGTH_M / va)
                if va > fc.speed_mps:
                    here = groundspeed_mps(airspeed_mps=va, course_rad=tp.course_rad, wind=fc)
                    here -= va
            st.toa_started = True
            st.tailwind_mps += k * ((measured - here) - st.tailwind_mps)
            ahead = self.forecast_tailwind_mps(tp.remaining_m)
            target = toa_airspeed_mps(
                remaining_m=tp.remaining_m,
                time_to_go_s=time_to_go,
                tailwind_mps=ahead + excess_share * st.tailwind_mps,
                min_mps=af.min_speed_mps,
                max_mps=af.max_speed_mps,
                plan_mps=self.plan_speed_mps,
                catch_up_s=af.toa_catch_up_s,
            )
            st.airspeed_cmd_mps = slew(st.airspeed_cmd_mps, target, 0.5 * dt)
        elif not math.isfinite(time_to_go):
            st.airspeed_cmd_mps = self.plan_speed_mps

        # --- longitudinal: altitude → climb rate → pitch → elevator (+ nose down) ---
        climb = -s.v_down_mps
        max_climb = af.max_climb_mps
        x = af.alt_kp * (self.alt_cmd_m - s.alt_m)
        # speed before height at full throttle (TECS's underspeed priority): with no power left,
        # holding height in a downdraft (or climbing back) costs airspeed the time of arrival
        # needs; so the climb-rate command is held at or below −k·(shortfall − deadband) and
        # the aircraft sinks with the air until the airspeed comes back — down to
        # ``energy_band_m`` below the command at most: below that, height comes first again (a
        # vehicle on an altitude layer keeps the vertical separation)
        k = dt / POWER_TAU_S
        # (judged on the airspeed the speed loop holds: a gust is no energy to trade height for)
        short = st.underspeed_mps + (st.airspeed_cmd_mps - v_held - st.underspeed_mps) * k
        st.underspeed_mps = short
        sink = max_climb
        shortfall = 0.0  # of airspeed, that height gives way to
        if s.alt_m > self.alt_cmd_m - self.energy_band_m:
            if st.throttle_lp >= FULL_POWER and short > UNDERSPEED_DEADBAND_MPS:
                shortfall = short - UNDERSPEED_DEADBAND_MPS
            if va < af.min_speed_mps:
                # below the band (a gust reversing, faster than the throttle): the stall margin
                # before height at once, without waiting for the throttle's low-pass to say full
                shortfall = max(shortfall, af.min_speed_mps - va)
        if shortfall > 0.0:
            cap = -af.energy_kv * shortfall
            x = cap if x > cap else x
            sink = ENERGY_SINK_FACTOR * max_climb
        elif (
            st.throttle_lp <= IDLE_POWER
            and short < -UNDERSPEED_DEADBAND_MPS
            and s.alt_m < self.alt_cmd_m + self.energy_band_m
        ):
            # and the mirror at idle (TECS's overspeed): an updraft held at height, or a gust,
            # feeds the aircraft more energy than its drag takes with the motor off; it climbs
            # with the air at ≥ k·(excess − deadband) until the airspeed is back
            floor = af.energy_kv * (-short - UNDERSPEED_DEADBAND_MPS)
            x = floor if x < floor else x
        climb_cmd = -sink if x < -sink else max_climb if x > max_climb else x
        st.climb_cmd_mps = climb_cmd
        trim = self.trim
        if fbw:  # the FCS flies a load factor: the one that turns the flight path
            x = self._fbw_elevator(s, va, climb_cmd, kq)
        else:
            e_climb = climb_cmd - climb
            x = st.climb_int + e_climb * dt
            st.climb_int = -10.0 if x < -10.0 else 10.0 if x > 10.0 else x
            x = trim.pitch_rad + af.climb_kp * e_climb + af.climb_ki * st.climb_int
            theta_cmd = -theta_max if x < -theta_max else theta_max if x > theta_max else x
            e_theta = theta_cmd - s.pitch_rad
            x = st.pitch_int + kq * e_theta * dt  # rad·s at the reference q̄ (× pitch_ki: elevator)
            st.pitch_int = -0.3 if x < -0.3 else 0.3 if x > 0.3 else x
            # damp the pitch rate beyond that of a level coordinated turn, q = g·sinφ·tanφ/V: the
            # turn's own q is not a pitch oscillation, and damping it sags the nose through every
            # roll-in, which the loop then over-corrects with more g than the turn needs (and more
            # g at the same bank turns faster: n·g·sinφ/V)
            q_turn = G_MPS2 * sin_phi * math.tan(s.bank_rad) / va
            x = -(
                kq * (af.pitch_kp * e_theta - af.pitch_kd * (s.pitch_rate_rps - q_turn))
                + af.pitch_ki * st.pitch_int
            )
        elevator = -1.0 if x < -1.0 else 1.0 if x > 1.0 else x
        # airspeed → throttle (PI around the trimmed throttle, integrator clamped)
        e_v = st.airspeed_cmd_mps - v_held
        # the integrator in throttle units, bounded to what the throttle has left beyond the
        # proportional term (clamping anti-wind-up: it may take the throttle to idle or full —
        # an updraft held at height can need idle — and no further, so it has nothing to unwind
        # when the airspeed comes back, as it does when a long gust reverses)
        p = trim.throttle + af.speed_kp * e_v
        x = st.speed_int + af.speed_ki * e_v * dt
        lo, hi = -p if p > 0.0 else 0.0, 1.0 - p if p < 1.0 else 0.0
        st.speed_int = lo if x < lo else hi if x > hi else x
        x = p + st.speed_int
        throttle = 0.0 if x < 0.0 else 1.0 if x > 1.0 else x
        st.throttle_lp += (throttle - st.throttle_lp) * k
        return Command(
            aileron,
            elevator,
            rudder,
            throttle,
            st.bank_cmd_rad,
            st.airspeed_cmd_mps,
            self.alt_cmd_m,
            tp,
        )
