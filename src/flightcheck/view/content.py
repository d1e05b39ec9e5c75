"""What a review shows of a run, whatever draws it: the Rerun recording and the HTML report.

The plots and their series (``PLOTS``), the box that holds the field (``extent_of``), each
vehicle's turn-rate and bank limits (``limits_for``), where a vehicle was at a time
(``position_at``), the re-planned paths (``replans_from_events``) and the event rows with their
levels (``event_rows``). No Rerun, no HTML here: ``annotations``/``layout``/``recording`` draw
these in Rerun, ``report`` on a web page.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..errors import InfeasibleError, InputError
from ..geometry import Vec2, path_points
from ..plan import MissionPlan, VehiclePlan
from ..scenario.airframes import vehicle_airframe
from ..scenario.model import Scenario
from ..trace import Event, Trace
from ..verdict import MISSION_ID, Verdict

# Levels of an event row (Rerun's standard text-log level names).
ERROR, WARN, INFO, DEBUG = "ERROR", "WARN", "INFO", "DEBUG"
LOSS_EVENT = "loss of separation"  # the mission's event at each loss of separation


@dataclass(frozen=True)
class Plot:
    """One time-series plot per vehicle: its key, its title and the series it shows."""

    key: str
    title: str
    series: tuple[str, ...]


# The per-vehicle plots, in order (Rerun: the columns of ``series/<id>/samples``).
PLOTS: tuple[Plot, ...] = (
    Plot(
        "turn_rate",
        "turn rate (deg/s): ground track, heading; ±limit",
        ("ground-track turn rate (deg/s)", "heading rate (deg/s)"),
    ),
    Plot("bank", "bank (deg): flown, command; ±limit", ("bank (deg)", "bank command (deg)")),
    Plot(
        "airspeed",
        "speed (m/s): true airspeed, command, groundspeed",
        ("true airspeed (m/s)", "airspeed command (m/s)", "groundspeed (m/s)"),
    ),
    Plot("altitude", "altitude (m): flown, command", ("altitude (m)", "altitude command (m)")),
    Plot("xtrack", "cross-track error (m, + right of track)", ("cross-track error (m)",)),
    Plot(
        "clearance",
        "clearance (m): to SAM range, to safe circle; 0",
        ("clearance to nearest SAM range (m)", "clearance to nearest safe circle (m)"),
    ),
)


@dataclass(frozen=True)
class Extent:
    """The east/north box that holds every zone, plan and track."""

    east_min: float
    east_max: float
    north_min: float
    north_max: float

    @property
    def size_m(self) -> float:
        return max(self.east_max - self.east_min, self.north_max - self.north_min, 1.0)


def extent_of(scenario: Scenario, plan: MissionPlan, traces: Sequence[Trace]) -> Extent:
    es: list[float] = []
    ns: list[float] = []

    def add_circle(c: Vec2, r: float) -> None:
        es.extend((c[0] - r, c[0] + r))
        ns.extend((c[1] - r, c[1] + r))

    for s in scenario.sams:
        add_circle(s.position_m, s.safe_radius_m(scenario.planner.safety_margin))
    for p in scenario.popups:
        add_circle(p.position_m, p.sam.safe_radius_m(scenario.planner.safety_margin))
    for t in scenario.targets:
        add_circle(t.position_m, 0.0)
    for v in scenario.vehicles:
        add_circle(v.position_m, 0.0)
    for vp in plan.vehicles:
        pts = path_points(vp.segments)
        if len(pts):
            es.extend((float(pts[:, 0].min()), float(pts[:, 0].max())))
            ns.extend((float(pts[:, 1].min()), float(pts[:, 1].max())))
    for tr in traces:
        if tr.n_samples:
            es.extend((float(np.nanmin(tr.east_m)), float(np.nanmax(tr.east_m))))
            ns.extend((float(np.nanmin(tr.north_m)), float(np.nanmax(tr.north_m))))
    if not es:
        return Extent(-1000.0, 1000.0, -1000.0, 1000.0)
    return Extent(min(es), max(es), min(ns), max(ns))


@dataclass(frozen=True)
class Limits:
    """A vehicle's turn-rate and bank limits (None: unknown, no line drawn)."""

    turn_rate_dps: float | None
    bank_deg: float | None


def limits_for(scenario: Scenario, plan: MissionPlan, verdict: Verdict | None) -> dict[str, Limits]:
    """Per-vehicle turn-rate and bank limits: the verdict's (what the check used), else the card."""
    out: dict[str, Limits] = {}
    from_verdict: dict[tuple[str, str], float] = {}
    for c in verdict.checks if verdict is not None else ():
        if c.vehicle is not None and c.check in ("turn_rate", "bank") and math.isfinite(c.limit):
            from_verdict.setdefault((c.vehicle, c.check), float(c.limit))
    for v in scenario.vehicles:
        turn = from_verdict.get((v.id, "turn_rate"))
        bank = from_verdict.get((v.id, "bank"))
        if turn is None or bank is None:
            card_turn, card_bank = _card_limits(scenario, plan, v.id)
            turn = turn if turn is not None else card_turn
            bank = bank if bank is not None else card_bank
        out[v.id] = Limits(turn_rate_dps=turn, bank_deg=bank)
    return out


def _card_limits(
    scenario: Scenario, plan: MissionPlan, vehicle_id: str
) -> tuple[float | None, float | None]:
    """The limits from the airframe card (with the scenario's overrides), at the planned speed."""
    v = scenario.vehicle(vehicle_id)
    try:
        af = vehicle_airframe(scenario, v)
    except InputError:  # an unknown card only loses the limit lines, not the view
        return (v.turn_rate_limit_dps, None)
    if v.turn_rate_limit_dps is not None:
        return (v.turn_rate_limit_dps, af.max_bank_deg)
    try:
        speed = plan.vehicle(vehicle_id).speed_mps
    except StopIteration:
        speed = af.cruise_mps
    return (af.turn_rate_limit_dps(speed), af.max_bank_deg)


def position_at(tr: Trace, t_s: float) -> Vec2:
    """Where the vehicle was at ``t_s`` (interpolated; NaN for an empty trace)."""
    if tr.n_samples == 0:
        return (math.nan, math.nan)
    return (float(np.interp(t_s, tr.t_s, tr.east_m)), float(np.interp(t_s, tr.t_s, tr.north_m)))


def runs(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``[start, stop)`` index ranges where ``mask`` is true."""
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


@dataclass(frozen=True)
class Replan:
    """A new plan a vehicle took up at ``t_s`` (drawn from that time on)."""

    vehicle_id: str
    t_s: float
    plan: VehiclePlan


def replans_from_events(
    scenario: Scenario, plan: MissionPlan, traces: Sequence[Trace]
) -> tuple[Replan, ...]:
    """The re-planned paths, recomputed at each ``replan`` event from the logged state.

    The log keeps the event, not the new path; the planner is deterministic, so the path is
    planned again from the trace's position and course at that time, around the sites that had
    popped up by then (as the flight did). A re-plan that fails now is left out.
    """
    out: list[Replan] = []
    for tr in traces:
        if tr.n_samples == 0 or not any(e.kind == "replan" for e in tr.events):
            continue
        from ..planning.mission import replan_vehicle  # the planner (scipy) only when re-planned

        try:
            vp = plan.vehicle(tr.vehicle_id)
        except StopIteration:
            continue
        for ev in sorted((e for e in tr.events if e.kind == "replan"), key=lambda e: e.t_s):
            i = min(int(np.searchsorted(tr.t_s, ev.t_s)), tr.n_samples - 1)
            try:
                new = replan_vehicle(
                    scenario,
                    tr.vehicle_id,
                    position_m=position_at(tr, ev.t_s),
                    course_rad=float(tr.course_rad[i]) % math.tau,
                    t_s=ev.t_s,
                    extra_sams=tuple(p.sam for p in scenario.popups if p.t_s <= ev.t_s),
                    arrival_time_s=vp.eta_s if scenario.mission.rendezvous else None,
                    target_id=vp.target_id,
                )
            except InfeasibleError:
                continue
            out.append(Replan(tr.vehicle_id, ev.t_s, new))
            vp = new
    return tuple(out)


def event_level(ev: Event) -> str:
    """How much an event matters: ``ERROR``, ``WARN``, ``INFO`` or ``DEBUG``."""
    if ev.kind == "end" and not ev.detail.startswith("arrived"):
        return ERROR
    if ev.kind == LOSS_EVENT:
        return ERROR
    if ev.kind == "replan_failed":  # the vehicle keeps a plan that crosses the new site
        return ERROR
    if ev.kind in ("popup", "replan"):
        return WARN
    if ev.kind == "segment":
        return DEBUG
    return INFO


EventRow = tuple[float, str, str]  # (t_s, level, text)


def event_rows(traces: Sequence[Trace], events: Iterable[Event]) -> dict[str, list[EventRow]]:
    """Per vehicle (and ``MISSION_ID`` for ``events``): its events, its end, and each stretch
    inside a true SAM range straight from the samples, as ``(t_s, level, text)`` rows."""
    rows: dict[str, list[EventRow]] = {}
    for tr in traces:
        out = rows.setdefault(tr.vehicle_id, [])
        out += [(e.t_s, event_level(e), f"{e.kind}: {e.detail}".rstrip(": ")) for e in tr.events]
        if not any(e.kind == "end" for e in tr.events):  # the flight may log its end itself
            level = INFO if tr.end.ok else ERROR
            detail = f" ({tr.end.detail})" if tr.end.detail else ""
            out.append((tr.end.t_s, level, f"end: {tr.end.reason.value}{detail}"))
        if tr.n_samples == 0:
            continue
        for a, b in runs(tr.sam_clearance_m < 0.0):
            depth = -float(np.min(tr.sam_clearance_m[a:b]))
            dur = float(tr.t_s[b - 1] - tr.t_s[a])
            msg = f"inside a SAM range for {dur:.1f} s, {depth:.0f} m deep at worst"
            out.append((float(tr.t_s[a]), ERROR, msg))
    mission = rows.setdefault(MISSION_ID, [])
    mission += [(e.t_s, event_level(e), f"{e.kind}: {e.detail}".rstrip(": ")) for e in events]
    return rows
