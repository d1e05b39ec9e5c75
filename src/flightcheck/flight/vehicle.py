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
from .tracker import PathTracker, curvature_1pm, wrap_pi

ChunkCallback = Callable[[str, Trace], None]
# a chunk as the flight loop hands it on: (columns × samples) block, its events, the End if last
BlockSink = Callable[[np.ndarray, tuple[Event, ...], End | None], None]

# the energy priority sinks at most this share of the room a vehicle has on its layer (the
# plan's ``AltitudeProfile.hold_m``): the hold's own error in turbulence takes the rest
ENERGY_SHARE_OF_HOLD = 2.0 / 3.0
STALL_HOLD_S = 1.0  # alpha must stay past the stall this long to count as a stall
STALL_SPEED_FRACTION = 0.6  # or the airspeed below this fraction of the card's minimum speed
# what the flight loop reads each control step, in this order
STATE_PROPS: tuple[jp.Prop, ...] = (jp.LAT_DEG, jp.LON_DEG, jp.ALT_M, jp.AGL_M, jp.HEADING_RAD)
STATE_PROPS += (jp.BANK_RAD, jp.PITCH_RAD, jp.ROLL_RATE_RPS, jp.PITCH_RATE_RPS, jp.YAW_RATE_RPS)
STATE_PROPS += (jp.HEADING_RATE_RPS, jp.TAS_MPS, jp.V_NORTH_MPS, jp.V_EAST_MPS, jp.V_DOWN_MPS)
STATE_PROPS += (jp.ALPHA_RAD, jp.BETA_RAD, jp.NZ_PILOT, jp.WOW, jp.QBAR_PA)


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


class _FlightLoop:
    """The stepping loop of one vehicle (state kept on the instance for speed and clarity)."""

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
        self._circles: list[tuple[float, float, float, float]] = []
        self._circles_key: tuple[int, float] = (-1, math.nan)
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

    def _tracker(self, vp: VehiclePlan) -> PathTracker:
        return make_tracker(self.scenario, vp)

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
        p = self.props
        getters = [p.raw_getter(prop) for prop in STATE_PROPS]
        (g_lat, g_lon, g_h, g_agl, g_psi, g_phi, g_theta, g_pr, g_qr, g_rr, g_psidot) = (
            g for g, _ in getters[:11]
        )
        (g_va, g_vn, g_ve, g_vd, g_alpha, g_beta, g_nz, g_wow, g_qbar) = (
            g for g, _ in getters[11:]
        )
        # the unit factors as the loop applies them: feet for six, psf for q̄, 1 for the rest
        ft, psf = jp.FT_M, jp.PSF_PA
        units = [1.0, 1.0, ft, ft] + [1.0] * 7 + [ft] * 4 + [1.0] * 4 + [psf]
        assert [k for _, k in getters] == units
        set_ail, set_elev = p.writer(jp.AILERON_CMD), p.writer(jp.ELEVATOR_CMD)
        set_rud, set_thr = p.writer(jp.RUDDER_CMD), self.throttles.writer()
        set_wind(p, self.scenario.wind)  # as trimmed in (fdm.trim), and turbulence from the start
        run = self.fdm.run
        sim_time = self.fdm.get_sim_time
        to_enu, height_m = self.frame.enu_function(), self.frame.height_m
        steps = range(self.steps_per_ctrl)
        ctrl_dt, trace_every = self.ctrl_dt, self.trace_every
        isfinite, atan2, hypot = math.isfinite, math.atan2, math.hypot
        events = self.events
        ap = self.autopilot
        sens = Sensors()
        af = self.airframe
        capture = self.scenario.mission.capture_radius_m
        margin = self.scenario.planner.safety_margin
        stall_alpha = math.radians(af.stall_alpha_deg)
        stall_v = STALL_SPEED_FRACTION * af.min_speed_mps
        store_empty = self.store.empty if self.store is not None else None
        chunk_every = max(1, round(1.0 / (self.ctrl_dt * self.trace_every)))
        tx, ty = self.target
        alt_ramp_until = self.altitude.reach_s  # the altitude command ramps until then
        alt_command = self.altitude.command_m
        # where the room on the layer changes (into and out of each hold window), in order
        hold_edges = [t for window in self.altitude.holds_s for t in window]
        hold_at = self.altitude.hold_at_m
        prev_course = math.nan
        stall_time = 0.0
        best_d = math.inf
        best_t = 0.0
        segment = -1
        cmd: Command | None = None  # the last control step's (a ground contact's row keeps it)
        k = 0
        t = self._t()
        while True:
            if k > 0:
                for _ in steps:
                    run()
            t = float(sim_time())
            lat, lon, h, agl = g_lat(), g_lon(), g_h() * ft, g_agl() * ft
            psi, phi, theta, pr, qr, rr = g_psi(), g_phi(), g_theta(), g_pr(), g_qr(), g_rr()
            psidot, va, vn, ve = g_psidot(), g_va() * ft, g_vn() * ft, g_ve() * ft
            vd, alpha, beta, nz, wow = g_vd() * ft, g_alpha(), g_beta(), g_nz(), g_wow()
            if not isfinite(lat + lon + h + psi + phi + theta + va + vn + ve + vd + alpha):
                return End(EndReason.DIVERGED, t, "non-finite state")
            east, north, _ = to_enu(lat, lon, h)
            height = height_m(h)  # above the origin's height, not the tangent plane's up
            if agl <= 0.0 or wow > 0.5:
                self._record(
                    t,
                    east,
                    north,
                    height,
                    lat,
                    lon,
                    psi,
                    phi,
                    rr,
                    psidot,
                    0.0,
                    va,
                    vn,
                    ve,
                    beta,
                    nz,
                    ap.state.bank_cmd_rad,
                    margin,
                    # the last step's commands and tracked point (not NaN: the path it was on)
                    airspeed_cmd=math.nan if cmd is None else cmd.airspeed_cmd_mps,
                    alt_cmd=math.nan if cmd is None else cmd.alt_cmd_m,
                    segment=segment,
                    xtrack=math.nan if cmd is None else cmd.track.xtrack_m,
                )
                return End(EndReason.CRASHED, t, f"ground contact at {east:.0f}, {north:.0f} m")
            course = atan2(ve, vn)
            turn_rate = 0.0 if k == 0 else wrap_pi(course - prev_course) / ctrl_dt
            prev_course = course
            stall_time = stall_time + ctrl_dt if alpha > stall_alpha else 0.0
            if stall_time >= STALL_HOLD_S or va < stall_v:
                return End(
                    EndReason.STALLED, t, f"alpha {math.degrees(alpha):.1f}°, airspeed {va:.1f} m/s"
                )
            if store_empty is not None and k % trace_every == 0 and (why := store_empty()):
                events.append(Event(t, "fuel_exhausted", why))
                return End(EndReason.FUEL_EXHAUSTED, t, f"fuel exhausted at t={t:.1f} s: {why}")
            if self.popups and t >= self.popups[0].t_s:
                self._popup(t, east, north, course)
            sens.t_s, sens.east_m, sens.north_m, sens.alt_m = t, east, north, height
            sens.v_north_mps, sens.v_east_mps, sens.v_down_mps = vn, ve, vd
            sens.airspeed_mps, sens.bank_rad, sens.pitch_rad = va, phi, theta
            sens.roll_rate_rps, sens.pitch_rate_rps, sens.yaw_rate_rps = pr, qr, rr
            sens.beta_rad, sens.load_factor = beta, -nz  # JSBSim's n_z is −1 g in level flight
            sens.qbar_pa = g_qbar() * psf
            if alt_ramp_until > 0.0:
                ap.alt_cmd_m = alt_command(t)
                if t >= alt_ramp_until:
                    alt_ramp_until = 0.0
            if hold_edges and t >= hold_edges[0]:
                while hold_edges and t >= hold_edges[0]:
                    hold_edges.pop(0)
                ap.energy_band_m = ENERGY_SHARE_OF_HOLD * hold_at(t)
            cmd = ap.step(sens)
            set_ail(cmd.aileron)
            set_elev(cmd.elevator)
            set_rud(cmd.rudder)
            set_thr(cmd.throttle)
            tp = cmd.track
            if tp.segment != segment:
                segment = tp.segment
                seg = ap.tracker.segments[ap.tracker.index]
                events.append(Event(t, "segment", f"{segment} {seg.kind}"))
            if k % trace_every == 0:
                self._record(
                    t,
                    east,
                    north,
                    height,
                    lat,
                    lon,
                    psi,
                    phi,
                    rr,
                    psidot,
                    turn_rate,
                    va,
                    vn,
                    ve,
                    beta,
                    nz,
                    cmd.bank_cmd_rad,
                    margin,
                    cmd.airspeed_cmd_mps,
                    cmd.alt_cmd_m,
                    segment,
                    tp.xtrack_m,
                )
                if (
                    self.sink is not None
                    and self.n - self.sent >= chunk_every
                    and (not self.chunk_wall_s or time.perf_counter() >= self.next_emit_wall)
                ):
                    self._emit(None)
            d = hypot(east - tx, north - ty)
            # arrival is judged near the end of the path only: a loiter turn may pass the target
            if d <= capture and tp.remaining_m <= 2.0 * capture:
                if d < best_d:
                    best_d, best_t = d, t
                if d > best_d or ap.tracker.finished:
                    detail = f"{best_d:.0f} m from target {self.vp.target_id}"
                    self.events.append(Event(best_t, "arrived", detail))
                    return End(EndReason.ARRIVED, best_t, detail)
            if t >= self.timeout_s:
                return End(EndReason.TIMEOUT, t, f"not arrived after {t:.0f} s")
            k += 1

    def _record(
        self,
        t: float,
        east: float,
        north: float,
        height: float,
        lat: float,
        lon: float,
        psi: float,
        phi: float,
        r: float,
        psidot: float,
        turn_rate: float,
        va: float,
        vn: float,
        ve: float,
        beta: float,
        nz: float,
        bank_cmd: float,
        margin: float,
        airspeed_cmd: float = math.nan,
        alt_cmd: float = math.nan,
        segment: int = -1,
        xtrack: float = math.nan,
    ) -> None:
        if self.n >= self.buf.shape[0]:
            self.buf = np.concatenate([self.buf, np.full_like(self.buf, np.nan)])
        if self._circles_key != (len(self.sams), margin):
            self._circles = _sam_circles(self.sams, margin)
            self._circles_key = (len(self.sams), margin)
        safe, true = _clearances_of(east, north, self._circles)
        self.buf[self.n] = (
            t,
            east,
            north,
            height,
            lat,
            lon,
            psi % math.tau,
            math.atan2(ve, vn) % math.tau,
            phi,
            r,
            psidot,
            turn_rate,
            va,
            math.hypot(vn, ve),
            beta,
            -nz,
            bank_cmd,
            airspeed_cmd,
            alt_cmd,
            float(segment),
            xtrack,
            safe,
            true,
        )
        self.n += 1

    def _popup(self, t: float, east: float, north: float, course: float) -> None:
        while self.popups and t >= self.popups[0].t_s:
            popup = self.popups.pop(0)
            self.sams.append(popup.sam)
            self.extra_sams.append(popup.sam)
            self.events.append(Event(t, "popup", f"SAM {popup.id} range {popup.range_m:.0f} m"))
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
