"""The mission layer: which vehicle flies to which target, how fast, and when it arrives.

On top of the planner's single-vehicle tangent-graph search (``TangentGraph``) this module
owns the paper's §4–5 multi-vehicle part, made explicit:

- **Assignment** (§4): every vehicle's minimum-cost path to every target it may take is
  planned; pre-assigned targets are kept and the rest are assigned to minimise the total cost
  (``scipy.optimize.linear_sum_assignment``). With fewer free vehicles than open targets each
  vehicle gets its own target and the rest stay unserved; with more, every open target gets one
  vehicle and the extra vehicles join the target that is cheapest for them (``assign_targets``).
- **Rendezvous** (§5): every vehicle arrives at T, the longest of the vehicles' flight times at
  their *planning* top speed (maximum speed − its speed reserve,
  ``Mission.speed_reserve_for``, the room the time-of-arrival controller keeps for gusts); each
  other vehicle's airspeed is solved so that its flight time equals T. A vehicle that cannot fly
  that slowly flies loiter circles (full turns, radius ≥ its minimum turn radius, tangent to one
  of its straight legs, clear of every safe circle) so that it still arrives at T at a speed
  within its range.
- **Timing**: every flight time is the path flown at constant airspeed in the scenario's steady
  ``[wind]``, through the wind triangle (``timing.PathTimer``, exact on lines and arcs).
- **Re-planning** (``replan_vehicle``): from any state, around the scenario's SAM sites plus the
  ones that popped up, keeping the arrival time where it can still be met.
- **Separation** (``deconflict``): the plan's predicted conflicts between vehicles, resolved by
  altitude layers unless ``[mission] deconflict = false``; paths, speeds and ETAs stay as above.
- **Fuel** (``fuel``): every vehicle's path at its planned speed and altitude must leave the
  mission's fuel reserve unused, else the plan is refused (one line); a rendezvous vehicle that
  would not at its planning top speed flies slower and the rendezvous is later (said in its
  plan's ``fuel``).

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
from scipy.optimize import linear_sum_assignment

from ..errors import InfeasibleError
from ..geometry import Vec2
from ..plan import MissionPlan, VehiclePlan
from ..scenario.model import Sam, Scenario
from . import deconflict, fuel
from .budget import FieldTooLarge, memory_budget_bytes
from .graph import TangentGraph
from .paths import NoPathError, Path, zones_for
from .rendezvous import timed_plan
from .timing import PathTimer
from .vehicles import PlanningVehicle, planning_vehicles, steady_wind

# A popped-up SAM whose safe circle holds the vehicle is shrunk to range + this · (gap to range).
SHRINK_KEEP = 0.9
# Cost of an unreachable (vehicle, target) pair inside the assignment; dominates any real cost.
_UNREACHABLE = 1e15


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


class _Graphs:
    """Tangent graphs of one field, one per distinct minimum turn radius."""

    def __init__(self, scenario: Scenario, sams: Sequence[Sam]) -> None:
        self.scenario = scenario
        self.zones = zones_for(tuple(sams), scenario.planner.safety_margin)
        self._graphs: dict[float, TangentGraph] = {}

    def graph(self, turn_radius_m: float) -> TangentGraph:
        if turn_radius_m not in self._graphs:
            # the graphs of one field share the memory budget
            used = sum(g.bound_bytes for g in self._graphs.values())
            try:
                self._graphs[turn_radius_m] = TangentGraph(
                    self.zones,
                    self.scenario.radars,
                    self.scenario.planner,
                    min_turn_radius_m=turn_radius_m,
                    memory_budget_bytes=memory_budget_bytes() - used,
                )
            except FieldTooLarge as exc:
                where = self.scenario.source_path or self.scenario.name
                raise FieldTooLarge(f"{where}: {exc}") from None
        return self._graphs[turn_radius_m]

    def prepare(self, wanted: Sequence[tuple[PlanningVehicle, Sequence[Vec2]]]) -> None:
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
        self, flyer: PlanningVehicle, start_m: Vec2, goals_m: Sequence[Vec2], course: float | None
    ) -> tuple[Path | NoPathError, ...]:
        """The cheapest path to each goal (one search), or why there is none."""
        return self.graph(flyer.turn_radius_m).shortest_each(
            start_m, goals_m, start_course_rad=course, max_length_m=flyer.airframe.range_m
        )


@dataclass(frozen=True)
class Assignment:
    """Which target each vehicle flies to, and the cheapest path there (per vehicle)."""

    target_index: tuple[int, ...]
    paths: tuple[Path, ...]


@functools.lru_cache(maxsize=32)
def assignment(scenario: Scenario) -> Assignment:
    """Every vehicle's cheapest path to every target it may take, and the optimal assignment
    (memoised per scenario: ``plan_mission`` and every re-plan ask for it)."""
    flyers = planning_vehicles(scenario)
    graphs = _Graphs(scenario, scenario.sams)
    target_ids = [t.id for t in scenario.targets]
    n, m = len(flyers), len(target_ids)
    costs = np.full((n, m), np.inf)
    paths: dict[tuple[int, int], Path] = {}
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
            if isinstance(p, NoPathError):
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
    return Assignment(chosen, tuple(paths[i, j] for i, j in enumerate(chosen)))


def plan_mission(scenario: Scenario) -> MissionPlan:
    """Assign targets, plan every vehicle's path and set speeds, ETAs and loiter turns."""
    flyers = planning_vehicles(scenario)
    assigned = assignment(scenario)
    zones = zones_for(scenario.sams, scenario.planner.safety_margin)
    wind = steady_wind(scenario)
    rendezvous_s: float | None = None
    if scenario.mission.rendezvous:  # the paper's rule, at the planning top speed, in the wind
        rendezvous_s = max(
            PathTimer.of(p.segments, wind).time_s(f.top_speed_mps)
            for f, p in zip(flyers, assigned.paths, strict=True)
        )
    fuel_notes: dict[str, str] = {}
    if rendezvous_s is not None:  # later, where a vehicle's fuel needs a slower speed
        segments = [p.segments for p in assigned.paths]
        rendezvous_s, fuel_notes = fuel.rendezvous_time_for_fuel(
            scenario, flyers, segments, rendezvous_s
        )
    plans = []
    for f, j, path in zip(flyers, assigned.target_index, assigned.paths, strict=True):
        vp = timed_plan(
            scenario,
            f,
            scenario.targets[j].id,
            path,
            zones=zones,
            t0_s=0.0,
            arrival_s=rendezvous_s,
            late_ok=False,
        )
        note = fuel_notes.get(f.vehicle.id, "")
        plans.append(dataclasses.replace(vp, fuel=note) if note else vp)
    sep = deconflict.predict(scenario, flyers, plans)
    fuel.check_fuel(scenario, flyers, sep.plans)
    return MissionPlan(
        scenario.name,
        sep.plans,
        rendezvous_time_s=rendezvous_s,
        conflicts=sep.conflicts,
        resolved=sep.resolved,
    )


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
    flyers = planning_vehicles(scenario)
    flyer = next((f for f in flyers if f.vehicle.id == vehicle_id), None)
    if flyer is None:
        raise InfeasibleError(f'{scenario.name}: no vehicle "{vehicle_id}"')
    if target_id is None:
        j = assignment(scenario).target_index[flyer.index]
        target_id = scenario.targets[j].id
    goal = scenario.target(target_id).position_m
    zones = list(zones_for(scenario.sams, scenario.planner.safety_margin))
    for zone in zones_for(tuple(extra_sams), scenario.planner.safety_margin):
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
    graph = TangentGraph(
        tuple(zones),
        scenario.radars,
        scenario.planner,
        min_turn_radius_m=flyer.turn_radius_m,
    )
    try:
        path = graph.shortest(
            position_m,
            goal,
            start_course_rad=course_rad % math.tau,
            max_length_m=flyer.airframe.range_m,
        )
    except NoPathError as exc:
        raise InfeasibleError(
            f'{flyer.label(scenario)}: re-plan at t = {t_s:.1f} s: no path to target "{target_id}"'
            f" ({exc})"
        ) from None
    return timed_plan(
        scenario,
        flyer,
        target_id,
        path,
        zones=tuple(zones),
        t0_s=t_s,
        arrival_s=arrival_time_s,
        late_ok=True,
    )
