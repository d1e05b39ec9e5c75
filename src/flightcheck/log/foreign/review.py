"""Foreign logs against a scenario: each log's ``Trace`` in the scenario's frame, which checks its
data cannot support, which of its samples the turn-rate and bank limits hold for, and the review
of several logs (several vehicles) at once.

``foreign_trace`` puts a ``ForeignLog`` in the scenario's local frame (``LocalFrame``, from
latitude, longitude and AMSL height) on the review's clock and fills the columns the checks
read: positions; course, ground speed and the ground-track rate from the logged ground velocity
(else the positions differenced; a course below ``STILL_MPS`` over the ground is noise and turns
at rate 0); heading, heading rate, bank and yaw rate from the attitude where logged (interpolated
onto the position samples), NaN where not; airspeed where logged, else the ground velocity minus
the scenario's steady wind; the clearances to the scenario's SAM sites; cross-track error and
segment against ``--plan``. Commands, sideslip and load factor are not logged: NaN. It ends
``log_ended``.

``in_flight`` names the samples a fixed-wing turn-rate or bank limit holds for
(``checks.common.InFlight``): in the air where the log records it, in fixed-wing flight where a
VTOL's log records it, and at least ``GATE_OF_MIN_SPEED`` × the airframe's minimum speed through
the air (slower, the course of the velocity is noise: a standing vehicle turns at hundreds of
degrees per second). ``unsupported_checks`` says what cannot be judged, also for what flew: a
rotorcraft (or a vehicle that does not fly) is held to no fixed-wing limit; a VTOL whose log does
not say when it flew as a fixed wing neither.

``review_foreign`` maps logs to vehicles (``--vehicle`` in log order; else log file names that
are vehicle ids; else the scenario's planned vehicles in order), puts every log on one clock when
all of them tell their UTC (t = 0 at the earliest first position; else each log from its own
first position), and checks them with ``checks.suite.check_run``, naming what cannot be judged
(``unsupported``): bank without attitude, tracking without ``--plan``, the envelope (a log does
not say how the flight ended), the rendezvous (a log does not mark the mission's start), a check
between vehicles (separation) when the logs are not on one clock, and turn rate and bank as
above. A log whose last message is cut makes the verdict ``truncated``; positions that are raw
GPS are said in every row of that vehicle.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...airframe import Airframe
from ...checks.common import InFlight
from ...checks.turn import air_velocity_mps
from ...errors import UsageError
from ...geometry import segment_point_distance, segment_points
from ...plan import MissionPlan, VehiclePlan
from ...planning.vehicles import steady_wind
from ...scenario.airframes import vehicle_airframe
from ...scenario.model import Scenario
from ...trace import End, EndReason, Event, FloatArray, Trace
from ...verdict import Verdict
from .read import read_foreign
from .records import NOT_AN_AIRCRAFT, ROTORCRAFT, UNKNOWN, VTOL, ForeignLog, Series

STILL_MPS = 1.0  # slower than this over the ground, the course is noise: its rate counts 0
FAR_M = 200e3  # a flight this far from the scenario's origin is probably not of that scenario
_CHUNK = 4096  # samples per block when finding the nearest piece of the planned path
GATE_OF_MIN_SPEED = 0.5  # judged at least this × the airframe's minimum speed through the air


@dataclass(frozen=True, eq=False)
class ForeignReview:
    """Logs reviewed together against one scenario."""

    scenario: Scenario
    plan: MissionPlan  # the reviewed vehicles only
    plan_given: bool  # from --plan (tracking is judged), else planned from the scenario
    logs: tuple[tuple[str, ForeignLog], ...]  # (vehicle id, log), in the order given
    traces: tuple[Trace, ...]
    unsupported: dict[str | None, dict[str, str]]
    in_flight: dict[str, InFlight]  # per vehicle: the samples turn rate and bank are judged on
    common_clock: bool  # every log told its UTC: one clock for all
    verdict: Verdict
    notes: tuple[str, ...]


def _at(t: FloatArray, s: Series | None, *, angle: bool = False) -> FloatArray:
    """``s`` at the times ``t`` (linear; angles unwrapped first), NaN without ``s``."""
    if s is None or s.t_s.size == 0:
        return np.full(t.shape, np.nan)
    v = np.unwrap(s.values) if angle else s.values
    out = np.interp(t, s.t_s, v) if s.t_s.size > 1 else np.full(t.shape, v[0])
    return np.mod(out, math.tau) if angle else out


def _held(t: FloatArray, s: Series) -> FloatArray:
    """A logged state at the times ``t``: each sample held until the next (the first also
    before it)."""
    i = np.searchsorted(s.t_s, t, side="right") - 1
    return s.values[np.maximum(i, 0)]


def _rate(t: FloatArray, angle: FloatArray) -> FloatArray:
    if t.size < 2 or not np.isfinite(angle).all():
        return np.full(t.shape, np.nan)
    return np.gradient(np.unwrap(angle), t)


def _xtrack(east: FloatArray, north: FloatArray, vplan: VehiclePlan) -> tuple[FloatArray, ...]:
    """Signed distance (+ right of track) to the nearest piece of the planned path, and the
    index of the segment that piece belongs to."""
    parts = [segment_points(s) for s in vplan.segments]
    a = np.vstack([p[:-1] for p in parts])
    b = np.vstack([p[1:] for p in parts])
    owner = np.concatenate([np.full(len(p) - 1, k) for k, p in enumerate(parts)])
    x = np.column_stack((east, north))
    best = np.zeros(x.shape[0], dtype=np.int64)
    for i in range(0, x.shape[0], _CHUNK):
        best[i : i + _CHUNK] = np.argmin(segment_point_distance(a, b, x[i : i + _CHUNK]), axis=0)
    pa, pb = a[best], b[best]
    dx, dy = pb[:, 0] - pa[:, 0], pb[:, 1] - pa[:, 1]
    ll = np.maximum(dx * dx + dy * dy, 1e-12)
    f = np.clip(((x[:, 0] - pa[:, 0]) * dx + (x[:, 1] - pa[:, 1]) * dy) / ll, 0.0, 1.0)
    dist = np.hypot(pa[:, 0] + f * dx - x[:, 0], pa[:, 1] + f * dy - x[:, 1])
    cross = dx * (x[:, 1] - pa[:, 1]) - dy * (x[:, 0] - pa[:, 0])  # > 0: left of the piece
    return np.where(cross > 0, -dist, dist), owner[best].astype(np.float64)


def _clearances(east: FloatArray, north: FloatArray, scenario: Scenario) -> tuple[FloatArray, ...]:
    """Distance to the nearest safe circle and to the nearest true SAM range (negative inside)."""
    if not scenario.sams:
        return np.full(east.shape, np.inf), np.full(east.shape, np.inf)
    c = np.array([s.position_m for s in scenario.sams])
    d = np.hypot(east[:, None] - c[None, :, 0], north[:, None] - c[None, :, 1])
    rng = np.array([s.range_m for s in scenario.sams])
    safe = np.array([s.safe_radius_m(scenario.planner.safety_margin) for s in scenario.sams])
    return np.min(d - safe[None, :], axis=1), np.min(d - rng[None, :], axis=1)


def foreign_trace(
    log: ForeignLog,
    scenario: Scenario,
    vehicle_id: str,
    *,
    plan: VehiclePlan | None,
    t_shift_s: float,
) -> Trace:
    """The ``Trace`` of ``log`` in the scenario's frame, time ``log.t_s + t_shift_s``."""
    frame = scenario.origin.local_frame()
    amsl = np.where(np.isfinite(log.amsl_m), log.amsl_m, scenario.origin.alt_m)
    east, north, _ = frame.to_enu_arrays(log.lat_deg, log.lon_deg, amsl)
    height = frame.height_m(amsl)  # above the origin's height (frame.py)
    t_log = log.t_s
    if log.vel_north_mps is not None and log.vel_east_mps is not None:
        vn, ve = log.vel_north_mps, log.vel_east_mps
    elif t_log.size >= 2:
        vn, ve = np.gradient(north, t_log), np.gradient(east, t_log)
    else:
        vn, ve = np.zeros(t_log.shape), np.zeros(t_log.shape)
    ground = np.hypot(vn, ve)
    course = np.mod(np.arctan2(ve, vn), math.tau)
    track_rate = np.where(ground >= STILL_MPS, _rate(t_log, course), 0.0)
    heading = _at(t_log, log.yaw, angle=True)
    wind = steady_wind(scenario)
    wn = wind.speed_mps * math.cos(wind.to_course_rad)
    we = wind.speed_mps * math.sin(wind.to_course_rad)
    airspeed = _at(t_log, log.airspeed)
    airspeed = np.where(np.isfinite(airspeed), airspeed, np.hypot(vn - wn, ve - we))
    safe, sam = _clearances(east, north, scenario)
    nan = np.full(t_log.shape, np.nan)
    xtrack, segment = _xtrack(east, north, plan) if plan is not None else (nan, nan)
    t = t_log + t_shift_s
    events = tuple(
        Event(c.t_s + t_shift_s, "mission", f"item {c.seq}: MAV_CMD {c.command} at "
              f"{c.lat_deg:.7f}, {c.lon_deg:.7f}, {c.alt_m:g} m")
        for c in log.mission
    )  # fmt: skip
    end = End(EndReason.LOG_ENDED, float(t[-1]), f"{log.format}: the log ends here")
    return Trace(
        vehicle_id=vehicle_id,
        t_s=t,
        east_m=east,
        north_m=north,
        alt_m=height,
        lat_deg=log.lat_deg,
        lon_deg=log.lon_deg,
        heading_rad=heading,
        course_rad=course,
        bank_rad=_at(t_log, log.roll),
        yaw_rate_rps=_at(t_log, log.yaw_rate),
        heading_rate_rps=_rate(t_log, heading),
        turn_rate_rps=track_rate,
        airspeed_mps=airspeed,
        groundspeed_mps=ground,
        beta_rad=nan,
        load_factor=nan,
        cmd_bank_rad=nan,
        cmd_airspeed_mps=nan,
        cmd_alt_m=nan,
        segment=segment,
        xtrack_m=xtrack,
        safe_clearance_m=safe,
        sam_clearance_m=sam,
        events=events,
        end=end,
    )


def unsupported_checks(log: ForeignLog, *, plan_given: bool) -> dict[str, str]:
    """The checks of one vehicle this log cannot support, and why."""
    out = {
        "envelope": "the log does not say how the flight ended (crash, stall and divergence are "
        "the simulator's ends; commands, sideslip and load factor are not logged)",
        "arrival_time": "the log does not mark the mission's start, from which the planned ETA "
        "counts",
    }
    if log.roll is None:
        out["bank"] = "the log has no attitude: no roll to judge"
    if not plan_given:
        out["tracking"] = "no --plan: the flight is not held to a plan"
    if log.t_s.size < 3:
        out["turn_rate"] = f"{log.t_s.size} positions: too few for a rate"
    kind = log.vehicle
    why = ""
    if kind.kind in (ROTORCRAFT, NOT_AN_AIRCRAFT):
        why = f"a {kind.text}: no fixed-wing turn-rate or bank limit holds for it"
    elif kind.kind == VTOL and log.fixed_wing_flight is None:
        why = f"a {kind.text} whose log does not say when it flew as a fixed wing"
    if why:
        out["turn_rate"] = out["bank"] = why
    return out


def in_flight(log: ForeignLog, trace: Trace, scenario: Scenario, af: Airframe) -> InFlight:
    """The samples of ``trace`` (of ``log``) a fixed-wing turn-rate or bank limit holds for."""
    gate = GATE_OF_MIN_SPEED * af.min_speed_mps
    va_e, va_n = air_velocity_mps(trace, steady_wind(scenario))
    mask = np.hypot(va_e, va_n) >= gate
    said = []
    if log.in_air is not None:
        mask &= _held(log.t_s, log.in_air) > 0
        said.append(f"in the air ({log.in_air.source})")
    if log.fixed_wing_flight is not None:
        mask &= _held(log.t_s, log.fixed_wing_flight) > 0
        said.append(f"in fixed-wing flight ({log.fixed_wing_flight.source})")
    said.append(
        f"at {gate:.1f} m/s or more through the air ({GATE_OF_MIN_SPEED:g} × the {af.name}'s "
        "minimum speed)"
    )
    return InFlight(mask, ", ".join(said))


def assign_vehicles(
    paths: Sequence[str], planned: Sequence[str], vehicle_ids: Sequence[str]
) -> list[str]:
    """The vehicle of each log (see the module docstring); a ``UsageError`` when it is unclear."""
    if vehicle_ids:
        if len(vehicle_ids) != len(paths):
            raise UsageError(f"--vehicle given {len(vehicle_ids)} times for {len(paths)} logs")
        out = list(vehicle_ids)
    else:
        stems = [os.path.splitext(os.path.basename(p))[0] for p in paths]
        if all(s in planned for s in stems):
            out = stems
        elif len(paths) <= len(planned):
            out = list(planned[: len(paths)])
        else:
            raise UsageError(
                f"{len(paths)} logs for {len(planned)} planned vehicles: name each log's vehicle "
                "with --vehicle"
            )
    for vid in out:
        if vid not in planned:
            raise UsageError(f"--vehicle {vid}: not a planned vehicle ({', '.join(planned)})")
    if len(set(out)) < len(out):
        raise UsageError(f"two logs for one vehicle ({', '.join(out)}): name them with --vehicle")
    return out


def _clock(logs: Sequence[ForeignLog]) -> tuple[list[float], bool, list[str]]:
    """Each log's time shift onto the review's clock, whether that is one clock (UTC) for all,
    and a note when it is not."""
    utc = [lg.utc_start_s for lg in logs]
    if all(u is not None for u in utc):
        known = [float(u) for u in utc if u is not None]
        first = min(range(len(logs)), key=lambda i: known[i] + float(logs[i].t_s[0]))
        # t = 0 at the first position of all; UTC differences first, so no second is rounded
        # to the UNIX time's precision (1e-7 s)
        t0 = float(logs[first].t_s[0])
        return [(u - known[first]) - t0 for u in known], True, []
    notes = []
    if len(logs) > 1:
        missing = ", ".join(lg.path for lg, u in zip(logs, utc, strict=True) if u is None)
        notes.append(f"not on one clock (no UTC in {missing}): each log from its own start")
    return [-float(lg.t_s[0]) for lg in logs], False, notes


def _notes_of(log: ForeignLog, trace: Trace) -> list[str]:
    notes = []
    far = float(np.median(np.hypot(trace.east_m, trace.north_m)))
    if far > FAR_M:
        notes.append(f"{log.path}: the flight is {far / 1000:.0f} km from the scenario's "
                     "origin: is it the right scenario?")  # fmt: skip
    if log.vehicle.kind == UNKNOWN:
        notes.append(f"{log.path}: the log does not say what flew: judged as the scenario's "
                     "fixed-wing airframe")  # fmt: skip
    return notes


def review_foreign(
    paths: Sequence[str],
    scenario: Scenario,
    *,
    plan: MissionPlan | None,
    vehicle_ids: Sequence[str] = (),
) -> ForeignReview:
    """Read every log, put them in the scenario's frame on one clock, check them."""
    from ...checks.suite import check_run

    plan_given = plan is not None
    if plan is None:
        from ...planning.mission import plan_mission

        plan = plan_mission(scenario)
    assigned = assign_vehicles(paths, [v.vehicle_id for v in plan.vehicles], vehicle_ids)
    logs = [read_foreign(p) for p in paths]  # every log read before anything is judged
    shifts, common, notes = _clock(logs)
    sub = MissionPlan(scenario.name, tuple(plan.vehicle(v) for v in assigned),
                      plan.rendezvous_time_s)  # fmt: skip
    traces, judged, caveats = [], {}, {}
    unsupported: dict[str | None, dict[str, str]] = {}
    for vid, lg, shift in zip(assigned, logs, shifts, strict=True):
        tr = foreign_trace(lg, scenario, vid, plan=sub.vehicle(vid) if plan_given else None,
                           t_shift_s=shift)  # fmt: skip
        traces.append(tr)
        unsupported[vid] = unsupported_checks(lg, plan_given=plan_given)
        judged[vid] = in_flight(lg, tr, scenario, vehicle_airframe(scenario, scenario.vehicle(vid)))
        if lg.raw_gps:
            caveats[vid] = "positions are raw GPS: the log has no position estimate"
        notes += _notes_of(lg, tr)
    unsupported[None] = {"rendezvous": "foreign logs do not mark the mission's start: arrival "
                         "times are not held to the plan's clock"}  # fmt: skip
    if len(logs) > 1 and not common:
        unsupported[None]["separation"] = "the logs are not on one clock (UTC)"
    verdict = check_run(scenario, sub, traces, truncated=any(lg.truncated for lg in logs),
                        unsupported=unsupported, in_flight=judged, caveats=caveats)  # fmt: skip
    return ForeignReview(
        scenario=scenario,
        plan=sub,
        plan_given=plan_given,
        logs=tuple(zip(assigned, logs, strict=True)),
        traces=tuple(traces),
        unsupported=unsupported,
        in_flight=judged,
        common_clock=common,
        verdict=verdict,
        notes=tuple(notes),
    )
