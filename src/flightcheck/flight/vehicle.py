"""One vehicle in JSBSim: its initial condition, the flight loop and how its run ends.

``fly_vehicle`` has ``fdm`` build and trim one vehicle's JSBSim instance at the scenario's initial
condition and flies the plan under ``autopilot.Autopilot``, its altitude command following the
plan's ``AltitudeProfile`` (a deconfliction layer: a ramp from the start altitude, then the
layer). JSBSim steps at ``sim.dt_s``, the autopilot runs every ``round(1 / (dt·control_hz))``
steps (40 Hz by default) and the trace samples every ``floor(control_hz / trace_hz)`` control
steps (20 Hz by default). Pop-up SAM sites trigger ``mission.replan_vehicle`` from the current
state. The run ends ``arrived``, ``timeout`` (1.5 × ETA + 60 s), ``crashed``, ``diverged``,
``stalled``, ``fuel_exhausted`` (an engine starved or the battery spent, ``fuel.Store``, looked at
every trace sample; also a ``fuel_exhausted`` event), ``trim_failed`` or ``error`` — never an
exception out of the loop. A start turn that would not trim is flown from a level trim (a
``trim`` event says why). The trace is handed on in chunks as it is flown
(``fly_vehicle_blocks``: (columns × samples) blocks, what ``fleet`` streams from its workers).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..airframe import G_MPS2, Airframe
from ..errors import InfeasibleError
from ..frame import LocalFrame
from ..geometry import Arc, Line
from ..plan import AltitudeProfile, MissionPlan, VehiclePlan
from ..planning.mission import replan_vehicle
from ..planning.timing import air_course_rad, air_turn_rate_rps
from ..planning.vehicles import planning_turn_radius_m, steady_wind
from ..scenario.airframes import vehicle_airframe
from ..scenario.model import Sam, Scenario, Vehicle
from ..trace import TRACE_COLUMNS, End, EndReason, Event, Trace
from . import jsbsim_props as jp
from .autopilot import Autopilot, Command, Sensors, Trim
from .fdm import InitialCondition, TrimError, Trimmed, set_wind, trim, wind_ned_mps
from .fuel import open_store
from .jsbsim_props import FT_M, PSF_PA
from .tracker import PathTracker, TrackPoint, curvature_1pm, wrap_pi

ChunkCallback = Callable[[str, Trace], None]
# a chunk as the flight loop hands it on: (columns × samples) block, its events, the End if last
BlockSink = Callable[[np.ndarray, tuple[Event, ...], End | None], None]

# the energy priority sinks at most this share of the room a vehicle has on its layer (the
# plan's ``AltitudeProfile.hold_m``): the hold's own error in turbulence takes the rest
ENERGY_SHARE_OF_HOLD = 2.0 / 3.0
STALL_HOLD_S = 1.0  # alpha must stay past the stall this long to count as a stall
STALL_SPEED_FRACTION = 0.6  # or the airspeed below this fraction of the card's minimum speed
# what the flight loop reads each control step, in this order (feet for h and the speeds)
STATE_PROPS: tuple[jp.Prop, ...] = (jp.LAT_DEG, jp.LON_DEG, jp.ALT_M, jp.HEADING_RAD, jp.BANK_RAD)
STATE_PROPS += (jp.PITCH_RAD, jp.ROLL_RATE_RPS, jp.PITCH_RATE_RPS, jp.YAW_RATE_RPS)
STATE_PROPS += (jp.HEADING_RATE_RPS, jp.TAS_MPS, jp.V_NORTH_MPS, jp.V_EAST_MPS, jp.V_DOWN_MPS)
STATE_PROPS += (jp.ALPHA_RAD, jp.BETA_RAD, jp.NZ_PILOT)
_STATE_UNITS = [1.0, 1.0, jp.FT_M] + [1.0] * 7 + [jp.FT_M] * 4 + [1.0] * 3
# below this height the loop also reads AGL and weight on wheels (the ground query), each step
GROUND_QUERY_BELOW_M = 100.0


def make_tracker(scenario: Scenario, vp: VehiclePlan) -> PathTracker:
    """The path the autopilot follows: the plan's segments, or its waypoint legs."""
    if scenario.sim.follow == "waypoints" and len(vp.waypoints_m) >= 2:
        return PathTracker.for_waypoints(vp.waypoints_m)
    return PathTracker(vp.segments)


def initial_condition(
    scenario: Scenario, vehicle: Vehicle, vp: VehiclePlan, frame: LocalFrame, af: Airframe
) -> InitialCondition:
    """Where and how the vehicle starts: on the plan's first segment at the plan's airspeed, in
    steady flight in the air mass of the scenario's steady wind.

    The nose is crabbed so that the ground track runs along the segment (``air_course_rad``);
    on an arc (a Dubins start) the bank is that of the coordinated turn whose air-relative rate
    bends the ground track to the arc there (``air_turn_rate_rps``; g·tanφ = κ·V² in calm air),
    within the autopilot's bank limit.
    """
    east, north = vp.start_m
    height = altitude_profile(vp, vehicle).start_m  # above the origin's height (frame.py)
    lat, lon, _ = frame.to_geodetic(east, north, height)
    alt = frame.h0 + height
    first = make_tracker(scenario, vp).segments[0]  # what the autopilot flies first
    wind = steady_wind(scenario)
    v = vp.speed_mps
    course = heading = first.course_at(0.0)
    windy = not wind.calm and v > wind.speed_mps
    if windy:
        heading = air_course_rad(course_rad=course, airspeed_mps=v, wind=wind)
    bank = 0.0
    if isinstance(first, Arc):  # start in the turn the plan begins with (a Dubins start)
        kappa = curvature_1pm(first)
        if windy:
            rate = air_turn_rate_rps(
                course_rad=course, curvature_1pm=kappa, airspeed_mps=v, wind=wind
            )
            bank = math.atan(rate * v / G_MPS2)
        else:
            bank = math.atan(kappa * v**2 / G_MPS2)
        bank = max(-af.max_bank_rad(v), min(af.max_bank_rad(v), bank))
    wind_north, wind_east = wind_ned_mps(scenario.wind)
    return InitialCondition(
        lat_deg=lat,
        lon_deg=lon,
        alt_msl_m=alt,
        terrain_m=scenario.origin.alt_m,
        heading_rad=heading,
        airspeed_mps=v,
        bank_rad=bank,
        wind_north_mps=wind_north,
        wind_east_mps=wind_east,
    )


def altitude_profile(vp: VehiclePlan, vehicle: Vehicle) -> AltitudeProfile:
    """The altitude the vehicle flies against time: its plan's, or (a plan that has none) the
    scenario's altitude throughout."""
    if vp.altitude is None:
        return AltitudeProfile(vehicle.altitude_m, vehicle.altitude_m)
    return vp.altitude


def replan_lead_m(af: Airframe, speed_mps: float) -> float:
    """How far ahead a re-planned path starts: the distance the arc feed-forward leads a planned
    turn by (half a roll-in to the planning bank, plus the roll loop's lag), at ``speed_mps``."""
    bank = math.atan(speed_mps**2 / (G_MPS2 * planning_turn_radius_m(af)))
    return speed_mps * (0.5 * math.degrees(bank) / af.roll_rate_limit_dps + af.roll_lag_s)


def _timeout_s(eta_s: float) -> float:
    return 1.5 * eta_s + 60.0


def _sam_circles(sams: Sequence[Sam], margin: float) -> list[tuple[float, float, float, float]]:
    """(east, north, range, safe radius) of each site, for ``_clearances_of``."""
    return [(*sam.position_m, sam.range_m, sam.safe_radius_m(margin)) for sam in sams]


def _clearances_of(
    e: float, n: float, circles: Sequence[tuple[float, float, float, float]]
) -> tuple[float, float]:
    """(safe, true) clearance of (e, n) to the nearest site's safe and true circles."""
    safe = true = math.inf
    hypot = math.hypot
    for x, y, r, r_safe in circles:
        d = hypot(e - x, n - y)
        v = d - r
        if v < true:
            true = v
        v = d - r_safe
        if v < safe:
            safe = v
    return safe, true


def _slice(
    vehicle_id: str, buf: np.ndarray, a: int, b: int, events: Sequence[Event], end: End | None
) -> Trace:
    cols: dict[str, Any] = {name: buf[a:b, i].copy() for i, name in enumerate(TRACE_COLUMNS)}
    extra: dict[str, Any] = {} if end is None else {"end": end}
    return Trace(vehicle_id=vehicle_id, events=tuple(events), **cols, **extra)


def empty_trace(vehicle_id: str, end: End, events: Sequence[Event]) -> Trace:
    return _slice(vehicle_id, np.zeros((0, len(TRACE_COLUMNS))), 0, 0, events, end)


def block_trace(
    vehicle_id: str, block: np.ndarray, events: Sequence[Event], end: End | None
) -> Trace:
    """A chunk's Trace slice from its (columns × samples) block (columns are views of rows)."""
    cols: dict[str, Any] = {name: block[i] for i, name in enumerate(TRACE_COLUMNS)}
    extra: dict[str, Any] = {} if end is None else {"end": end}
    return Trace(vehicle_id=vehicle_id, events=tuple(events), **cols, **extra)


def _chunk_sink(vehicle_id: str, on_chunk: ChunkCallback | None) -> BlockSink | None:
    if on_chunk is None:
        return None

    def sink(block: np.ndarray, events: tuple[Event, ...], end: End | None) -> None:
        on_chunk(vehicle_id, block_trace(vehicle_id, block, events, end))

    return sink


def fly_vehicle(
    scenario: Scenario, plan: MissionPlan, vehicle_id: str, *, on_chunk: ChunkCallback | None = None
) -> Trace:
    """Fly one vehicle's plan in JSBSim; the whole trace (also streamed as chunks of about one
    simulated second to ``on_chunk``)."""
    return fly_vehicle_blocks(scenario, plan, vehicle_id, _chunk_sink(vehicle_id, on_chunk), 0.0)


def fly_vehicle_blocks(
    scenario: Scenario,
    plan: MissionPlan,
    vehicle_id: str,
    sink: BlockSink | None,
    chunk_wall_s: float,
) -> Trace:
    """``fly_vehicle`` with the chunks as blocks, at least ``chunk_wall_s`` of wall time apart."""
    vehicle = scenario.vehicle(vehicle_id)
    vp = plan.vehicle(vehicle_id)
    airframe = vehicle_airframe(scenario, vehicle)
    frame = scenario.origin.local_frame()
    sim = scenario.sim
    try:  # a plan the loop cannot start on (e.g. nothing of non-zero length) is a failed run
        ic = initial_condition(scenario, vehicle, vp, frame, airframe)
    except (ValueError, ArithmeticError, IndexError) as exc:
        detail = f"vehicle {vehicle_id}: cannot start the flight: {type(exc).__name__}: {exc}"
        return _not_started(vehicle_id, End(EndReason.ERROR, 0.0, detail), sink)
    try:
        trimmed = trim(airframe, ic, sim.dt_s, scenario.wind.seed or sim.seed)
    except TrimError as exc:
        end = End(
            EndReason.TRIM_FAILED,
            0.0,
            f"vehicle {vehicle_id}: trim failed at {ic.describe()}: {exc}",
        )
        return _not_started(vehicle_id, end, sink)
    loop = _FlightLoop(scenario, vp, vehicle, airframe, frame, trimmed, sink, chunk_wall_s)
    return loop.run()


def _not_started(vehicle_id: str, end: End, sink: BlockSink | None) -> Trace:
    """The trace (and last chunk) of a flight that ended before its first step."""
    events = (Event(0.0, "end", end.detail),)
    if sink is not None:
        sink(np.zeros((len(TRACE_COLUMNS), 0)), events, end)
    return empty_trace(vehicle_id, end, events)


@dataclass(slots=True)
class _Reading(Sensors):
    """The state read each control step: the autopilot's ``Sensors`` and what only the loop's
    end conditions and trace read (SI)."""

    lat_deg: float = 0.0
    lon_deg: float = 0.0
    heading_rad: float = 0.0
    heading_rate_rps: float = 0.0
    alpha_rad: float = 0.0
    course_rad: float = 0.0  # of the ground track
    turn_rate_rps: float = 0.0  # of the ground track since the last control step (0 on the first)


# what a sample records where the autopilot has commanded nothing (a crash read before its step)
_NO_TRACK = TrackPoint(-1, math.nan, math.nan, math.nan, 0.0, math.nan)


class _FlightLoop:
    """The stepping loop of one vehicle: per control step, its phases in order (``_loop``)."""

    def __init__(
        self,
        scenario: Scenario,
        vp: VehiclePlan,
        vehicle: Vehicle,
        airframe: Airframe,
        frame: LocalFrame,
        trimmed: Trimmed,
        sink: BlockSink | None,
        chunk_wall_s: float = 0.0,
    ) -> None:
        self.scenario, self.vp, self.vehicle, self.airframe = scenario, vp, vehicle, airframe
        self.frame, self.fdm, self.props, self.sink = frame, trimmed.fdm, trimmed.props, sink
        self.throttles = trimmed.throttles
        self.store = open_store(trimmed.props, airframe, len(trimmed.throttles.engines))
        self.chunk_wall_s = chunk_wall_s
        sim = scenario.sim
        self.steps_per_ctrl = max(1, round(1.0 / (sim.dt_s * sim.control_hz)))
        self.ctrl_dt = self.steps_per_ctrl * sim.dt_s
        self.trace_every = max(1, math.floor((1.0 / self.ctrl_dt) / sim.trace_hz + 1e-9))
        self.target = scenario.target(vp.target_id).position_m
        self.sams: list[Sam] = list(scenario.sams)
        self.extra_sams: list[Sam] = []
        self.popups = sorted(scenario.popups, key=lambda p: p.t_s)
        self.timeout_s = _timeout_s(vp.eta_s)
        self.events: list[Event] = []
        state = trimmed.state
        if trimmed.failures:  # a fallback trim: the start turn (or wings-level) would not trim
            detail = f"{state.mode} trim after: " + "; ".join(trimmed.failures)
            self.events.append(Event(0.0, "trim", detail))
        self.altitude = altitude_profile(vp, vehicle)
        self.autopilot = Autopilot(
            airframe=airframe,
            tracker=self._tracker(vp),
            alt_cmd_m=self.altitude.command_m(0.0),
            trim=Trim(
                pitch_rad=state.pitch_rad,
                throttle=state.throttle,
                bank_rad=state.bank_rad,
                aileron=state.aileron,
                rudder=state.rudder,
            ),
            plan_speed_mps=vp.speed_mps,
            dt_s=self.ctrl_dt,
            eta_s=vp.eta_s,
            limit_turn_rate=sim.limit_turn_rate,
            wind=steady_wind(scenario),  # the plan's timing wind, for the ToA law's forecast
            energy_band_m=ENERGY_SHARE_OF_HOLD * self.altitude.hold_at_m(0.0),
        )
        self._open_io()
        self._open_phases()

    def _tracker(self, vp: VehiclePlan) -> PathTracker:
        return make_tracker(self.scenario, vp)

    def _open_io(self) -> None:
        """The cached property nodes the loop reads and writes, through their cheapest path."""
        p = self.props
        assert [k for k in (prop.to_si for prop in STATE_PROPS)] == _STATE_UNITS
        self._read_raw = p.raw_reader(STATE_PROPS)
        self._get_agl, self._get_wow = p.raw_getter(jp.AGL_M)[0], p.raw_getter(jp.WOW)[0]
        # an unscheduled card's gains ignore q̄: not read (NaN, "not measured")
        scheduled = self.airframe.qbar_ref_pa > 0.0
        self._get_qbar = p.raw_getter(jp.QBAR_PA)[0] if scheduled else None
        self._sim_time = self.fdm.get_sim_time
        self._set_ail, self._set_elev = p.writer(jp.AILERON_CMD), p.writer(jp.ELEVATOR_CMD)
        self._set_rud, self._set_thr = p.writer(jp.RUDDER_CMD), self.throttles.writer()
        self._to_enu, self._height_m = self.frame.enu_function(), self.frame.height_m

    def _open_phases(self) -> None:
        """Each phase's per-flight constants and memory."""
        af, scenario = self.airframe, self.scenario
        self.now = _Reading()
        self._prev_course = math.nan  # the ground track's course at the last control step
        self._stall_alpha = math.radians(af.stall_alpha_deg)
        self._stall_v = STALL_SPEED_FRACTION * af.min_speed_mps
        self._stall_time = 0.0
        self._next_popup_s = self.popups[0].t_s if self.popups else math.inf
        # the altitude command ramps until reach_s; the room on the layer changes into and out
        # of each hold window, in order; _altitude_due_s is when either next needs a look
        self._ramp_until_s = self.altitude.reach_s
        self._hold_edges = [t for window in self.altitude.holds_s for t in window]
        self._altitude_due_s = self._altitude_next_s()
        self._segment = -1
        self._margin = scenario.planner.safety_margin
        self._circles = _sam_circles(self.sams, self._margin)
        self._chunk_every = max(1, round(1.0 / (self.ctrl_dt * self.trace_every)))
        self._capture = scenario.mission.capture_radius_m
        self._best_d, self._best_t = math.inf, 0.0
        self._store_empty = self.store.empty if self.store is not None else None
        self._last_cmd: Command | None = None  # the last step's (a ground contact's row keeps it)

    def run(self) -> Trace:
        rows = int((self.timeout_s + 10.0) / (self.ctrl_dt * self.trace_every)) + 2
        self.buf = np.full((rows, len(TRACE_COLUMNS)), np.nan)
        self.n = 0
        self.sent = 0
        self.sent_events = 0
        self.next_emit_wall = time.perf_counter() + self.chunk_wall_s
        try:
            end = self._loop()
        except Exception as exc:  # a failed run is a result, never a crash of the tool
            end = End(EndReason.ERROR, self._t(), f"{type(exc).__name__}: {exc}")
        self.events.append(Event(end.t_s, "end", f"{end.reason.value}: {end.detail}"))
        return self._finish(end)

    def _t(self) -> float:
        return float(self.fdm.get_sim_time())

    def _loop(self) -> End:
        """Step JSBSim to the next control step, then: read the state, the end conditions,
        pop-ups, the altitude command, the autopilot, the command write, events, the trace
        record, the arrival."""
        set_wind(self.props, self.scenario.wind)  # as trimmed in (fdm.trim), turbulence from t=0
        s, ap, run, steps = self.now, self.autopilot, self.fdm.run, range(self.steps_per_ctrl)
        read, ended, write, arrived = self._read_state, self._ended, self._write, self._arrival
        record, trace_every = self._record, self.trace_every
        k = 0
        while True:
            if k > 0:
                for _ in steps:
                    run()
            if not read():
                return End(EndReason.DIVERGED, s.t_s, "non-finite state")
            sample = k % trace_every == 0  # a trace sample (and a look at the fuel) this step
            end = ended(sample)
            if end is not None:
                return end
            t = s.t_s
            if t >= self._next_popup_s:
                self._popup(t, s.east_m, s.north_m, s.course_rad)
            if t >= self._altitude_due_s:
                self._altitude_command(t)
            cmd = ap.step(s)
            write(cmd)
            if cmd.track.segment != self._segment:
                self._segment_event(t, cmd.track.segment)
            if sample:
                record(cmd)
            end = arrived(cmd.track)
            if end is not None:
                return end
            k += 1

    # --- the phases ---------------------------------------------------------------------------

    def _read_state(self) -> bool:
        """The state in SI into ``now`` (the autopilot's sensors and the loop's own); False
        when it is not finite (nothing but the time read then)."""
        s = self.now
        (lat, lon, h, psi, phi, theta, pr, qr, rr, psidot, va, vn, ve, vd, alpha, beta, nz) = (
            self._read_raw()
        )
        h, va, vn, ve, vd = h * FT_M, va * FT_M, vn * FT_M, ve * FT_M, vd * FT_M
        s.t_s = self._sim_time()  # a float already
        if not math.isfinite(lat + lon + h + psi + phi + theta + va + vn + ve + vd + alpha):
            return False
        s.east_m, s.north_m, _ = self._to_enu(lat, lon, h)
        s.alt_m = self._height_m(h)  # above the origin's height, not the tangent plane's up
        s.lat_deg, s.lon_deg, s.heading_rad, s.heading_rate_rps = lat, lon, psi, psidot
        s.v_north_mps, s.v_east_mps, s.v_down_mps, s.airspeed_mps = vn, ve, vd, va
        s.bank_rad, s.pitch_rad, s.alpha_rad, s.beta_rad = phi, theta, alpha, beta
        s.roll_rate_rps, s.pitch_rate_rps, s.yaw_rate_rps = pr, qr, rr
        s.load_factor = -nz  # JSBSim's n_z is −1 g in level flight
        get_qbar = self._get_qbar
        s.qbar_pa = math.nan if get_qbar is None else get_qbar() * PSF_PA
        course = math.atan2(ve, vn)
        prev, self._prev_course = self._prev_course, course
        s.turn_rate_rps = 0.0 if prev != prev else wrap_pi(course - prev) / self.ctrl_dt
        s.course_rad = course
        return True

    def _ended(self, sample: bool) -> End | None:
        """Ground contact (recorded: the sample the crash is seen in), a stall, or (looked at on
        a trace sample's step) the fuel or battery spent."""
        s = self.now
        # the terrain is flat at the origin's height (initial_condition): well above it the
        # ground cannot be in contact, and its query (the dearest property read) is skipped
        if s.alt_m < GROUND_QUERY_BELOW_M and (
            self._get_agl() * FT_M <= 0.0 or self._get_wow() > 0.5
        ):
            s.turn_rate_rps = 0.0
            self._record(self._crash_command())
            return End(
                EndReason.CRASHED, s.t_s, f"ground contact at {s.east_m:.0f}, {s.north_m:.0f} m"
            )
        self._stall_time = (
            self._stall_time + self.ctrl_dt if s.alpha_rad > self._stall_alpha else 0.0
        )
        if self._stall_time >= STALL_HOLD_S or s.airspeed_mps < self._stall_v:
            detail = f"alpha {math.degrees(s.alpha_rad):.1f}°, airspeed {s.airspeed_mps:.1f} m/s"
            return End(EndReason.STALLED, s.t_s, detail)
        if sample and self._store_empty is not None and (why := self._store_empty()):
            self.events.append(Event(s.t_s, "fuel_exhausted", why))
            return End(EndReason.FUEL_EXHAUSTED, s.t_s, f"fuel exhausted at t={s.t_s:.1f} s: {why}")
        return None

    def _crash_command(self) -> Command:
        """What a sample records of the commands when the crash is read before the step: the
        bank command, and the last step's airspeed and altitude commands and tracked point (the
        path it was on; NaN before the first step)."""
        nan, last = math.nan, self._last_cmd
        bank_cmd = self.autopilot.state.bank_cmd_rad
        if last is None:
            track = _NO_TRACK._replace(segment=self._segment)
            return Command(nan, nan, nan, nan, bank_cmd, nan, nan, track)
        track = _NO_TRACK._replace(segment=self._segment, xtrack_m=last.track.xtrack_m)
        return Command(nan, nan, nan, nan, bank_cmd, last.airspeed_cmd_mps, last.alt_cmd_m, track)

    def _altitude_next_s(self) -> float:
        if self._ramp_until_s > 0.0:
            return 0.0  # every step while it ramps
        return self._hold_edges[0] if self._hold_edges else math.inf

    def _altitude_command(self, t: float) -> None:
        """The altitude command along the plan's profile, and the energy priority's room."""
        ap = self.autopilot
        if self._ramp_until_s > 0.0:
            ap.alt_cmd_m = self.altitude.command_m(t)
            if t >= self._ramp_until_s:
                self._ramp_until_s = 0.0
        edges = self._hold_edges
        if edges and t >= edges[0]:
            while edges and t >= edges[0]:
                edges.pop(0)
            ap.energy_band_m = ENERGY_SHARE_OF_HOLD * self.altitude.hold_at_m(t)
        self._altitude_due_s = self._altitude_next_s()

    def _write(self, cmd: Command) -> None:
        self._last_cmd = cmd
        self._set_ail(cmd.aileron)
        self._set_elev(cmd.elevator)
        self._set_rud(cmd.rudder)
        self._set_thr(cmd.throttle)

    def _segment_event(self, t: float, segment: int) -> None:
        self._segment = segment
        tracker = self.autopilot.tracker
        self.events.append(Event(t, "segment", f"{segment} {tracker.segments[tracker.index].kind}"))

    def _record(self, cmd: Command) -> None:
        """One trace sample of ``now`` and the step's command (and its chunk, when due)."""
        s, tp = self.now, cmd.track
        if self.n >= self.buf.shape[0]:
            self.buf = np.concatenate([self.buf, np.full_like(self.buf, np.nan)])
        safe, true = _clearances_of(s.east_m, s.north_m, self._circles)
        self.buf[self.n] = (
            s.t_s,
            s.east_m,
            s.north_m,
            s.alt_m,
            s.lat_deg,
            s.lon_deg,
            s.heading_rad % math.tau,
            s.course_rad % math.tau,
            s.bank_rad,
            s.yaw_rate_rps,
            s.heading_rate_rps,
            s.turn_rate_rps,
            s.airspeed_mps,
            math.hypot(s.v_north_mps, s.v_east_mps),
            s.beta_rad,
            s.load_factor,
            cmd.bank_cmd_rad,
            cmd.airspeed_cmd_mps,
            cmd.alt_cmd_m,
            float(tp.segment),
            tp.xtrack_m,
            safe,
            true,
        )
        self.n += 1
        if (
            self.sink is not None
            and self.n - self.sent >= self._chunk_every
            and (not self.chunk_wall_s or time.perf_counter() >= self.next_emit_wall)
        ):
            self._emit(None)

    def _arrival(self, tp: TrackPoint) -> End | None:
        """Arrived (at the closest approach to the target), or timed out."""
        s = self.now
        tx, ty = self.target
        d = math.hypot(s.east_m - tx, s.north_m - ty)
        capture = self._capture
        # arrival is judged near the end of the path only: a loiter turn may pass the target
        if d <= capture and tp.remaining_m <= 2.0 * capture:
            if d < self._best_d:
                self._best_d, self._best_t = d, s.t_s
            if d > self._best_d or self.autopilot.tracker.finished:
                detail = f"{self._best_d:.0f} m from target {self.vp.target_id}"
                self.events.append(Event(self._best_t, "arrived", detail))
                return End(EndReason.ARRIVED, self._best_t, detail)
        if s.t_s >= self.timeout_s:
            return End(EndReason.TIMEOUT, s.t_s, f"not arrived after {s.t_s:.0f} s")
        return None

    def _popup(self, t: float, east: float, north: float, course: float) -> None:
        while self.popups and t >= self.popups[0].t_s:
            popup = self.popups.pop(0)
            self.sams.append(popup.sam)
            self.extra_sams.append(popup.sam)
            self.events.append(Event(t, "popup", f"SAM {popup.id} range {popup.range_m:.0f} m"))
        self._next_popup_s = self.popups[0].t_s if self.popups else math.inf
        self._circles = _sam_circles(self.sams, self._margin)  # it counts in the clearance now
        # the new path starts a roll-in ahead (``replan_lead_m``): on a straight lead-in along the
        # present course, so that its first turn is rolled into as a planned arc is, not begun
        # wings level on the arc (which cost a recapture at the limit, in calm air too)
        lead = replan_lead_m(self.airframe, self.vp.speed_mps)
        ahead = (east + lead * math.sin(course), north + lead * math.cos(course))
        try:
            new = replan_vehicle(
                self.scenario,
                self.vehicle.id,
                position_m=ahead,
                course_rad=course % math.tau,
                t_s=t + lead / max(self.vp.speed_mps, 1.0),
                extra_sams=tuple(self.extra_sams),
                arrival_time_s=self._arrival_goal(),
                target_id=self.vp.target_id,
            )
        except InfeasibleError as exc:
            self.events.append(Event(t, "replan_failed", str(exc)))
            return
        here = (east, north)
        new = dataclasses.replace(
            new,
            segments=(Line(here, ahead), *new.segments),
            waypoints_m=(here, *new.waypoints_m),
            altitude=self.vp.altitude,  # a re-plan keeps the layer
        )
        self.autopilot.replace_path(self._tracker(new), eta_s=new.eta_s, speed_mps=new.speed_mps)
        self.vp = new
        self.timeout_s = max(self.timeout_s, _timeout_s(new.eta_s))
        self.events.append(
            Event(
                t,
                "replan",
                f"{len(new.segments)} segments, {new.length_m:.0f} m, eta {new.eta_s:.1f} s",
            )
        )

    def _arrival_goal(self) -> float:
        """A re-plan keeps the vehicle's ETA, rendezvous or not: every vehicle flies to its ETA."""
        return self.vp.eta_s

    def _emit(self, end: End | None) -> None:
        assert self.sink is not None
        block = np.ascontiguousarray(self.buf[self.sent : self.n].T)  # one copy, row per column
        events = tuple(self.events[self.sent_events :])
        self.sent, self.sent_events = self.n, len(self.events)
        if self.chunk_wall_s:
            self.next_emit_wall = time.perf_counter() + self.chunk_wall_s
        self.sink(block, events, end)

    def _finish(self, end: End) -> Trace:
        if self.sink is not None:
            self._emit(end)
        return _slice(self.vehicle.id, self.buf, 0, self.n, self.events, end)
