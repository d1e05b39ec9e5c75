"""The mission layer: which vehicle flies to which target, how fast, and when it arrives.

On top of the planner's single-vehicle tangent-graph search (``planner.TangentGraph``) this module
owns the paper's §4–5 multi-vehicle part, made explicit:

- **Assignment** (§4): every vehicle's minimum-cost path to every target it may take is
  planned; pre-assigned targets are kept and the rest are assigned to minimise the total cost
  (``scipy.optimize.linear_sum_assignment``). With fewer free vehicles than open targets each
  vehicle gets its own target and the rest stay unserved; with more, every open target gets one
  vehicle and the extra vehicles join the target that is cheapest for them (``assign_targets``).
- **Rendezvous** (§5): every vehicle arrives at T, the longest of the vehicles' flight times at
  their *planning* top speed (maximum speed − ``mission.speed_reserve_mps``, the room the
  time-of-arrival controller keeps for gusts); each other vehicle's airspeed is solved so that
  its flight time equals T. A vehicle that cannot fly that slowly flies loiter circles (full
  turns, radius ≥ its minimum turn radius, tangent to one of its straight legs, clear of every
  safe circle) so that it still arrives at T at a speed within its range.
- **Timing**: every flight time is the path flown at constant airspeed in the scenario's steady
  ``[wind]``, through the wind triangle (``timing.PathTimer``, exact on lines and arcs).
- **Re-planning** (``replan_vehicle``): from any state, around the scenario's SAM sites plus the
  ones that popped up, keeping the arrival time where it can still be met.

Each vehicle's minimum turn radius is taken at its maximum speed: the time-of-arrival controller
may fly up to that speed, so the plan must be flyable there. ``VehiclePlan.speed_mps`` is the
planned airspeed and ``eta_s`` the wind-aware arrival time.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from . import planner, threat
from .airframe import Airframe, get_airframe
from .errors import InfeasibleError
from .geometry import Arc, Line, Segment, Vec2
from .plan import MissionPlan, VehiclePlan
from .scenario import Sam, Scenario, Vehicle
from .timing import PathTimer, SteadyWind, airspeed_for_time, circle_time_s

# Loitering vehicles aim for this fraction of the way from their minimum to their cruise speed, so
# that the time-of-arrival controller keeps room to slow down as well as to speed up.
LOITER_SPEED_FRACTION = 0.5
# Candidate tangent points per straight leg when placing loiter circles.
LOITER_SAMPLES_PER_LEG = 41
# Loiter circles keep this many capture radii between themselves and the target.
LOITER_TARGET_CLEARANCE = 3.0
# A popped-up SAM whose safe circle holds the vehicle is shrunk to range + this · (gap to range).
SHRINK_KEEP = 0.9
# Cost of an unreachable (vehicle, target) pair inside the assignment; dominates any real cost.
_UNREACHABLE = 1e15


def vehicle_airframe(scenario: Scenario, vehicle: Vehicle) -> Airframe:
    """The vehicle's airframe card with the scenario's ``[airframe]`` overrides applied."""
    from . import airframe as af

    overrides: dict[str, Any] = dict(scenario.airframe_overrides)
    resolve = getattr(af, "resolve_airframe", None)  # the flight helper's card loader, if any
    card: Airframe = (
        resolve(vehicle.airframe, overrides)
        if resolve is not None
        else dataclasses.replace(get_airframe(vehicle.airframe), **overrides)
    )
    if vehicle.turn_rate_limit_dps is not None:
        card = dataclasses.replace(card, turn_rate_limit_dps_given=vehicle.turn_rate_limit_dps)
    return card


def planning_turn_radius_m(airframe: Airframe) -> float:
    """Minimum turn radius the planner uses: the airframe's at its maximum speed."""
    return airframe.min_turn_radius_m(airframe.max_speed_mps)


# ------------------------------------------------------------------------------------------------
# Assignment
# ------------------------------------------------------------------------------------------------


def assign_targets(
    costs: np.ndarray[Any, np.dtype[np.float64]], preassigned: Sequence[int | None]
) -> tuple[int, ...]:
    """Target index for each vehicle (row) minimising the total cost; ``inf`` = unreachable.

    Pre-assigned vehicles keep their target. The free vehicles are assigned to the open targets
    (those nobody is pre-assigned to): with no more free vehicles than open targets, each takes a
    different open target (rectangular assignment; the rest stay unserved). With more free
    vehicles, every open target gets one of them and the others take their cheapest target of
    all: the total Σ c(v, f(v)) over maps f covering the open targets equals Σ_v min_t c(v, t) +
    Σ_matched (c(v, u) − min_t c(v, t)), so one rectangular assignment on the reduced costs is
    exact. A free vehicle that the assignment can only give an unreachable target takes its
    cheapest reachable one instead. Raises ``ValueError`` for a free vehicle that reaches nothing.
    """
    n_vehicles, n_targets = costs.shape
    result: list[int | None] = list(preassigned)
    free = [i for i in range(n_vehicles) if preassigned[i] is None]
    if not free:
        return tuple(int(t) for t in result if t is not None)
    taken = {t for t in preassigned if t is not None}
    open_t = [j for j in range(n_targets) if j not in taken]
    best = {i: float(np.min(costs[i])) for i in free}
    for i in free:
        if not math.isfinite(best[i]):
            raise ValueError(f"vehicle row {i} reaches no target")
    sub = costs[np.ix_(free, open_t)] if open_t else np.zeros((len(free), 0))
    if len(free) > len(open_t):
        sub = sub - np.array([[best[i]] for i in free])
    sub = np.where(np.isfinite(sub), sub, _UNREACHABLE)
    if open_t:
        rows, cols = linear_sum_assignment(sub)
        for r, c in zip(rows, cols, strict=True):
            if sub[r, c] < _UNREACHABLE:
                result[free[r]] = open_t[c]
    for i in free:
        if result[i] is None:
            result[i] = int(np.argmin(costs[i]))
    return tuple(int(t) for t in result if t is not None)


# ------------------------------------------------------------------------------------------------
# Planning
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Flyer:
    """What the planner needs to know about one vehicle."""

    index: int
    vehicle: Vehicle
    airframe: Airframe
    turn_radius_m: float
    top_mps: float  # planning top speed: maximum speed − the mission's speed reserve

    @property
    def start_course_rad(self) -> float | None:
        h = self.vehicle.heading_deg
        return None if h is None else math.radians(h) % (2 * math.pi)

    def label(self, scenario: Scenario) -> str:
        where = scenario.source_path or scenario.name
        return f'{where}: vehicle[{self.index}] "{self.vehicle.id}"'


def _flyers(scenario: Scenario) -> tuple[_Flyer, ...]:
    out = []
    reserve = scenario.mission.speed_reserve_mps
    wind = scenario.wind.speed_mps
    for i, v in enumerate(scenario.vehicles):
        af = vehicle_airframe(scenario, v)
        f = _Flyer(i, v, af, planning_turn_radius_m(af), af.max_speed_mps - reserve)
        if not 0.0 <= reserve < af.max_speed_mps - af.min_speed_mps:
            raise InfeasibleError(
                f"{f.label(scenario)}: mission.speed_reserve_mps = {reserve:g} m/s leaves no "
                f"planning speed in {af.min_speed_mps:g}..{af.max_speed_mps:g} m/s"
            )
        if wind >= af.min_speed_mps:  # the controller may slow to min speed, on any course
            raise InfeasibleError(
                f"{f.label(scenario)}: the {wind:g} m/s wind is not below its minimum airspeed "
                f"{af.min_speed_mps:g} m/s: some courses cannot be flown"
            )
        out.append(f)
    return tuple(out)


def steady_wind(scenario: Scenario) -> SteadyWind:
    """The scenario's steady ``[wind]`` (turbulence aside) as the timing uses it."""
    return SteadyWind.blowing_from(
        speed_mps=scenario.wind.speed_mps, from_deg=scenario.wind.from_deg
    )


class _Graphs:
    """Tangent graphs of one field, one per distinct minimum turn radius."""

    def __init__(self, scenario: Scenario, sams: Sequence[Sam]) -> None:
        self.scenario = scenario
        self.zones = planner.zones_for(tuple(sams), scenario.planner.safety_margin)
        self._graphs: dict[float, planner.TangentGraph] = {}

    def graph(self, turn_radius_m: float) -> planner.TangentGraph:
        if turn_radius_m not in self._graphs:
            self._graphs[turn_radius_m] = planner.TangentGraph(
                self.zones,
                self.scenario.radars,
                self.scenario.planner,
                min_turn_radius_m=turn_radius_m,
            )
        return self._graphs[turn_radius_m]

    def prepare(self, wanted: Sequence[tuple[_Flyer, Sequence[Vec2]]]) -> None:
        """Make the start legs of every (vehicle, goals) query at once (speed only: ``paths``
        returns exactly the same)."""
        by_radius: dict[float, list[tuple[Vec2, float | None, Sequence[Vec2]]]] = {}
        for f, goals in wanted:
            if goals:
                q = (f.vehicle.position_m, f.start_course_rad, goals)
                by_radius.setdefault(f.turn_radius_m, []).append(q)
        for radius, queries in by_radius.items():
            self.graph(radius).prepare(queries)

    def paths(
        self, flyer: _Flyer, start_m: Vec2, goals_m: Sequence[Vec2], course: float | None
    ) -> tuple[planner.Path | planner.NoPathError, ...]:
        """The cheapest path to each goal (one search), or why there is none."""
        return self.graph(flyer.turn_radius_m).shortest_each(
            start_m, goals_m, start_course_rad=course, max_length_m=flyer.airframe.range_m
        )


@dataclass(frozen=True)
class _Assignment:
    target_index: tuple[int, ...]  # per vehicle
    paths: tuple[planner.Path, ...]  # per vehicle


@functools.lru_cache(maxsize=32)
def _assign(scenario: Scenario) -> _Assignment:
    flyers = _flyers(scenario)
    graphs = _Graphs(scenario, scenario.sams)
    target_ids = [t.id for t in scenario.targets]
    n, m = len(flyers), len(target_ids)
    costs = np.full((n, m), np.inf)
    paths: dict[tuple[int, int], planner.Path] = {}
    reasons: dict[tuple[int, int], str] = {}
    pre: list[int | None] = []
    if not target_ids:
        raise InfeasibleError(f"{scenario.source_path or scenario.name}: no targets")
    graphs.prepare(
        [
            (f, [t.position_m for t in scenario.targets if f.vehicle.target in (None, t.id)])
            for f in flyers
        ]
    )
    for f in flyers:
        if f.vehicle.target is not None and f.vehicle.target not in target_ids:
            raise InfeasibleError(f'{f.label(scenario)}: no target "{f.vehicle.target}"')
        own = None if f.vehicle.target is None else target_ids.index(f.vehicle.target)
        pre.append(own)
        js = list(range(m)) if own is None else [own]
        goals = [scenario.targets[j].position_m for j in js]
        found = graphs.paths(f, f.vehicle.position_m, goals, f.start_course_rad)
        for j, p in zip(js, found, strict=True):
            if isinstance(p, planner.NoPathError):
                reasons[f.index, j] = str(p)
            else:
                paths[f.index, j] = p
                costs[f.index, j] = p.cost
        if own is not None and (f.index, own) not in paths:
            raise InfeasibleError(
                f'{f.label(scenario)}: no path to target "{target_ids[own]}" '
                f"({reasons[f.index, own]})"
            )
        if own is None and not np.isfinite(costs[f.index]).any():
            why = reasons.get((f.index, 0), "")
            raise InfeasibleError(f"{f.label(scenario)}: no path to any target ({why})")
    chosen = assign_targets(costs, pre)
    return _Assignment(chosen, tuple(paths[i, j] for i, j in enumerate(chosen)))


def plan_mission(scenario: Scenario) -> MissionPlan:
    """Assign targets, plan every vehicle's path and set speeds, ETAs and loiter turns."""
    flyers = _flyers(scenario)
    assignment = _assign(scenario)
    zones = planner.zones_for(scenario.sams, scenario.planner.safety_margin)
    wind = steady_wind(scenario)
    rendezvous_s: float | None = None
    if scenario.mission.rendezvous:  # the paper's rule, at the planning top speed, in the wind
        rendezvous_s = max(
            PathTimer.of(p.segments, wind).time_s(f.top_mps)
            for f, p in zip(flyers, assignment.paths, strict=True)
        )
    plans = []
    for f, j, path in zip(flyers, assignment.target_index, assignment.paths, strict=True):
        plans.append(
            _timed_plan(
                scenario,
                f,
                scenario.targets[j].id,
                path,
                zones=zones,
                t0_s=0.0,
                arrival_s=rendezvous_s,
                late_ok=False,
            )
        )
    return MissionPlan(scenario.name, tuple(plans), rendezvous_time_s=rendezvous_s)


def replan_vehicle(
    scenario: Scenario,
    vehicle_id: str,
    *,
    position_m: Vec2,
    course_rad: float,
    t_s: float,
    extra_sams: Sequence[Sam],
    arrival_time_s: float | None,
    target_id: str | None = None,
) -> VehiclePlan:
    """Plan again from the vehicle's current state around ``scenario.sams + extra_sams``.

    The target is ``target_id``, else the one ``plan_mission`` assigns. ``eta_s`` is absolute
    mission time, wind-aware like ``plan_mission``'s. With ``arrival_time_s`` the vehicle keeps
    that arrival time when it can at or below its planning top speed (slower, or with loiter
    circles when early); when it cannot, it flies at maximum speed and arrives as soon as
    possible. Without it the vehicle cruises. The range limit applies to the new path.
    An extra SAM whose safe circle already contains the vehicle (it popped up close by) has its
    safe circle shrunk to just inside the vehicle's distance (``SHRINK_KEEP``), as long as the
    vehicle is outside the SAM's true range; inside it there is no safe way out: infeasible.
    """
    flyers = _flyers(scenario)
    flyer = next((f for f in flyers if f.vehicle.id == vehicle_id), None)
    if flyer is None:
        raise InfeasibleError(f'{scenario.name}: no vehicle "{vehicle_id}"')
    if target_id is None:
        j = _assign(scenario).target_index[flyer.index]
        target_id = scenario.targets[j].id
    goal = scenario.target(target_id).position_m
    zones = list(planner.zones_for(scenario.sams, scenario.planner.safety_margin))
    for zone in planner.zones_for(tuple(extra_sams), scenario.planner.safety_margin):
        d = math.dist(zone.center_m, position_m)
        if d <= zone.range_m:
            raise InfeasibleError(
                f'{flyer.label(scenario)}: inside the range of SAM "{zone.sam_id}" at t = '
                f"{t_s:.1f} s ({d:.0f} m from it, range {zone.range_m:.0f} m)"
            )
        if d < zone.safe_radius_m:  # keep a tenth of the gap so the start stays off the circle
            shrunk = zone.range_m + SHRINK_KEEP * (d - zone.range_m)
            zone = dataclasses.replace(zone, safe_radius_m=shrunk)
        zones.append(zone)
    graph = planner.TangentGraph(
        tuple(zones),
        scenario.radars,
        scenario.planner,
        min_turn_radius_m=flyer.turn_radius_m,
    )
    try:
        path = graph.shortest(
            position_m,
            goal,
            start_course_rad=course_rad % (2 * math.pi),
            max_length_m=flyer.airframe.range_m,
        )
    except planner.NoPathError as exc:
        raise InfeasibleError(
            f'{flyer.label(scenario)}: re-plan at t = {t_s:.1f} s: no path to target "{target_id}"'
            f" ({exc})"
        ) from None
    return _timed_plan(
        scenario,
        flyer,
        target_id,
        path,
        zones=tuple(zones),
        t0_s=t_s,
        arrival_s=arrival_time_s,
        late_ok=True,
    )


# ------------------------------------------------------------------------------------------------
# Timing and loiter
# ------------------------------------------------------------------------------------------------


def _timed_plan(
    scenario: Scenario,
    flyer: _Flyer,
    target_id: str,
    path: planner.Path,
    *,
    zones: Sequence[planner.Zone],
    t0_s: float,
    arrival_s: float | None,
    late_ok: bool,
) -> VehiclePlan:
    """Airspeed, ETA and loiter for ``path`` flown from mission time ``t0_s`` in the wind."""
    af = flyer.airframe
    segments: tuple[Segment, ...] = tuple(path.segments)
    length = math.fsum(s.length_m for s in segments)
    timer = PathTimer.of(segments, steady_wind(scenario))
    threat = path.threat
    loiter_m = 0.0
    if arrival_s is None:
        speed, eta = af.cruise_mps, t0_s + timer.time_s(af.cruise_mps)
    else:
        time_left = arrival_s - t0_s
        if time_left <= 0 or timer.time_s(flyer.top_mps) > time_left * (1 + 1e-9):
            if not late_ok:  # plan_mission sets T so this cannot happen there
                raise InfeasibleError(f"{flyer.label(scenario)}: cannot arrive by {arrival_s} s")
            speed, eta = af.max_speed_mps, t0_s + timer.time_s(af.max_speed_mps)
        elif timer.time_s(af.min_speed_mps) >= time_left:
            speed = airspeed_for_time(
                time_left, timer, min_mps=af.min_speed_mps, max_mps=flyer.top_mps
            )
            eta = arrival_s
        else:
            speed, segments, added_threat = _loiter(
                scenario, flyer, segments, timer=timer, time_left_s=time_left, zones=zones
            )
            loiter_m = math.fsum(s.length_m for s in segments) - length
            threat += added_threat
            eta = arrival_s
    total = math.fsum(s.length_m for s in segments)
    if total > af.range_m:
        raise InfeasibleError(
            f"{flyer.label(scenario)}: path with loiter ({total:.0f} m) exceeds the range "
            f"of {af.name} ({af.range_m:.0f} m)"
        )
    k = scenario.planner.threat_weight
    step = math.radians(scenario.planner.turn_step_deg)
    return VehiclePlan(
        vehicle_id=flyer.vehicle.id,
        target_id=target_id,
        segments=segments,
        waypoints_m=tuple(planner.turning_waypoints(segments, step, clear_of=zones)),
        threat=threat,
        cost=k * threat + (1 - k) * total,
        speed_mps=speed,
        eta_s=eta,
        loiter_m=loiter_m,
    )


def _loiter(
    scenario: Scenario,
    flyer: _Flyer,
    segments: tuple[Segment, ...],
    *,
    timer: PathTimer,
    time_left_s: float,
    zones: Sequence[planner.Zone],
) -> tuple[float, tuple[Segment, ...], float]:
    """Airspeed, segments with one loiter arc (n full turns) inserted, and the threat it adds.

    At airspeed v the path takes t(v) (wind-aware), leaving a surplus S = time_left − t(v). A
    full turn of radius r takes r·c(v) in the wind (``timing.circle_time_s``: linear in r and
    independent of where the turn starts; 2πr/v in calm air), so S is absorbed by
    ``n = ⌊S / (r_min·c(v))⌋`` full turns on a circle of radius ``S / (n·c(v))`` ∈ [r_min, 2 r_min),
    tangent to a straight leg (so the joints stay G1; splitting a leg does not change its
    time), clear of every safe circle and away from the target. Of the clear places the one with
    the least added radar threat is taken (the first, nearest the start, among equals). The
    preferred speed is tried first; when no place is clear, other speeds up to the planning top
    speed (hence other radii) are tried, nearest first.
    """
    af = flyer.airframe
    r_min = flyer.turn_radius_m
    top = flyer.top_mps

    def surplus_s(v: float) -> float:
        return time_left_s - timer.time_s(v)

    def turn_s_per_m(v: float) -> float:
        return circle_time_s(radius_m=1.0, airspeed_mps=v, wind=timer.wind)

    def room_s(v: float) -> float:  # rises with v: what is left after one r_min turn
        return surplus_s(v) - r_min * turn_s_per_m(v)

    if room_s(top) < 0.0:
        raise InfeasibleError(
            f"{flyer.label(scenario)}: cannot lose {surplus_s(af.min_speed_mps):.1f} s"
            f" for the rendezvous: one loiter turn (radius {r_min:.0f} m) takes longer"
        )
    lo = af.min_speed_mps
    if room_s(lo) < 0.0:
        lo = float(brentq(room_s, lo, top, xtol=1e-12, rtol=1e-13))
    prefer = af.min_speed_mps + LOITER_SPEED_FRACTION * (af.cruise_mps - af.min_speed_mps)
    prefer = min(max(prefer, lo), top)
    others = sorted(np.linspace(lo, top, 9), key=lambda v: abs(v - prefer))
    radius = r_min
    for speed in (prefer, *(float(v) for v in others)):
        surplus, per_m = surplus_s(speed), turn_s_per_m(speed)
        turns = max(1, math.floor(surplus / (r_min * per_m) * (1 + 1e-12)))
        radius = surplus / (turns * per_m)
        place = _place_loiter(scenario, segments, radius, zones)
        if place is not None:
            i, p, side, per_turn = place
            seg = segments[i]
            c = _loiter_center(seg, p, side, radius)
            arc = Arc(
                center_m=c,
                radius_m=radius,
                start_angle_rad=math.atan2(p[1] - c[1], p[0] - c[0]),
                sweep_rad=2 * math.pi * turns,
                turn="left" if side > 0 else "right",
            )
            pieces: list[Segment] = [Line(seg.start_m, p), arc, Line(p, seg.end_m)]
            pieces = [s for s in pieces if s.length_m > 1e-9]
            return speed, (*segments[:i], *pieces, *segments[i + 1 :]), per_turn * turns
    raise InfeasibleError(
        f"{flyer.label(scenario)}: needs loiter turns for the rendezvous but no loiter circle "
        f"(radius {r_min:.0f}..{radius:.0f} m) on its legs clears the safe circles and the target"
    )


def _place_loiter(
    scenario: Scenario, segments: tuple[Segment, ...], radius: float, zones: Sequence[planner.Zone]
) -> tuple[int, Vec2, float, float] | None:
    """Leg index, tangent point, side (+1 left) and threat per turn of the best clear circle."""
    cands: list[tuple[int, Vec2, float]] = []
    for i, seg in enumerate(segments):
        if isinstance(seg, Line) and seg.length_m > 0:
            for f in np.linspace(0.0, 1.0, LOITER_SAMPLES_PER_LEG):
                p = seg.point_at(float(f) * seg.length_m)
                cands += [(i, p, 1.0), (i, p, -1.0)]
    if not cands:
        return None
    centers = np.array([_loiter_center(segments[i], p, side, radius) for i, p, side in cands])
    # keep the whole circle well outside the target's capture radius: loitering there would
    # count as arriving early
    goal = segments[-1].end_m
    away = radius + LOITER_TARGET_CLEARANCE * scenario.mission.capture_radius_m
    clear = np.hypot(centers[:, 0] - goal[0], centers[:, 1] - goal[1]) >= away
    for z in zones:
        gap = np.hypot(centers[:, 0] - z.center_m[0], centers[:, 1] - z.center_m[1])
        clear &= gap >= radius + z.safe_radius_m * (1 - 1e-12)
    if not clear.any():
        return None
    per_turn = _circle_threat(scenario, centers, radius)
    best = int(np.argmin(np.where(clear, per_turn, np.inf)))
    i, p, side = cands[best]
    return i, p, side, float(per_turn[best])


def _loiter_center(seg: Segment, p: Vec2, side: float, radius_m: float) -> Vec2:
    """Centre of the circle tangent to straight leg ``seg`` at ``p``, on its left (+1) or right."""
    assert isinstance(seg, Line)
    ux = (seg.end_m[0] - seg.start_m[0]) / seg.length_m
    uy = (seg.end_m[1] - seg.start_m[1]) / seg.length_m
    return (p[0] - side * radius_m * uy, p[1] + side * radius_m * ux)


def _circle_threat(
    scenario: Scenario, centers_m: np.ndarray[Any, np.dtype[np.float64]], radius_m: float
) -> np.ndarray[Any, np.dtype[np.float64]]:
    """Radar exposure of one full loiter turn around each centre (the planner's threat model).

    Loiter circles turn around no SAM site, so they add no SAM threat (see threat.py).
    """
    m = len(centers_m)
    if not scenario.radars:
        return np.zeros(m)
    return np.asarray(
        threat.radar_exposure_arcs(
            centers_m,
            np.full(m, radius_m),
            np.zeros(m),
            np.full(m, 2 * math.pi),
            np.ones(m),
            np.array([r.position_m for r in scenario.radars]),
            np.array([r.range_m for r in scenario.radars]),
            model=scenario.planner.threat_model,
            turn_step_rad=math.radians(scenario.planner.turn_step_deg),
        ),
        dtype=float,
    )
