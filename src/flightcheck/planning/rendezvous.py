"""Rendezvous timing: each vehicle's airspeed, ETA and loiter turns for its path.

A vehicle with an arrival time to meet flies at the airspeed whose wind-aware flight time equals
it (``timing.airspeed_for_time``), within its planning speeds (the band less the mission's speed
reserve at both ends: ``PlanningVehicle``). One that is early even at its planning floor flies
loiter circles (full turns, radius ≥ ``LOITER_RADIUS_FACTOR`` × its planning turn radius,
tangent to one of its straight legs, clear of every safe circle and away from the target); with
less time to lose than one such turn takes, the reserve pays instead (``_lose_time``). Without
an arrival time it cruises. ``timed_plan`` makes the ``VehiclePlan`` of one path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..errors import InfeasibleError
from ..geometry import Arc, Line, Segment, Vec2
from ..plan import VehiclePlan
from ..scenario.model import Scenario
from . import threat
from .paths import Path, Zone, turning_waypoints
from .timing import PathTimer, airspeed_for_time, circle_time_s
from .vehicles import PlanningVehicle, steady_wind

# Loitering vehicles aim for this fraction of the way from their minimum to their cruise speed, so
# that the time-of-arrival controller keeps room to slow down as well as to speed up.
LOITER_SPEED_FRACTION = 0.5
# Candidate tangent points per straight leg when placing loiter circles.
LOITER_SAMPLES_PER_LEG = 41
# A loiter circle is flown for minutes, not the seconds of a planned arc: its radius is at least
# this × the planning turn radius, so gusts on top of its turn rate stay within the limit (the
# Aerosonde on minimum-radius loiters in a 10 m/s wind and light turbulence exceeded its
# turn-rate limit in 4 of 32 paper-fig15 runs: 11 °/s against 11.4 at a gust's airspeed).
LOITER_RADIUS_FACTOR = 1.5
# Loiter circles keep this many capture radii between themselves and the target.
LOITER_TARGET_CLEARANCE = 3.0


def timed_plan(
    scenario: Scenario,
    flyer: PlanningVehicle,
    target_id: str,
    path: Path,
    *,
    zones: Sequence[Zone],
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
        if time_left <= 0 or timer.time_s(flyer.top_speed_mps) > time_left * (1 + 1e-9):
            if not late_ok:  # plan_mission sets T so this cannot happen there
                raise InfeasibleError(f"{flyer.label(scenario)}: cannot arrive by {arrival_s} s")
            speed, eta = af.max_speed_mps, t0_s + timer.time_s(af.max_speed_mps)
        elif timer.time_s(flyer.floor_speed_mps) >= time_left * (1 - 1e-12):
            speed = airspeed_for_time(
                time_left, timer, min_mps=flyer.floor_speed_mps, max_mps=flyer.top_speed_mps
            )
            eta = arrival_s
        else:
            speed, segments, added_threat = _lose_time(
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
        waypoints_m=tuple(turning_waypoints(segments, step, clear_of=zones)),
        threat=threat,
        cost=k * threat + (1 - k) * total,
        speed_mps=speed,
        eta_s=eta,
        loiter_m=loiter_m,
    )


def _reserve_left_mps(flyer: PlanningVehicle, speed_mps: float) -> float:
    """The speed in hand at ``speed_mps`` on the tighter side: to the minimum or the maximum."""
    af = flyer.airframe
    return min(speed_mps - af.min_speed_mps, af.max_speed_mps - speed_mps)


def _lose_time(
    scenario: Scenario,
    flyer: PlanningVehicle,
    segments: tuple[Segment, ...],
    *,
    timer: PathTimer,
    time_left_s: float,
    zones: Sequence[Zone],
) -> tuple[float, tuple[Segment, ...], float]:
    """Speed, segments and added threat of a vehicle that is early even at its planning floor.

    Loiter turns within [floor, top] when one fits in the time to lose at the top speed. When
    less is left to lose than a loiter turn takes, the reserve pays for it: either flying slower
    than the floor (down to the minimum speed, no loiter) or one turn flown faster than the top
    (up to the maximum speed) — whichever leaves the more speed in hand either way.
    """
    af = flyer.airframe
    if _room_after_a_turn_s(flyer, timer, time_left_s, flyer.top_speed_mps) >= 0.0:
        return _loiter(scenario, flyer, segments, timer=timer, time_left_s=time_left_s, zones=zones)
    options: list[tuple[float, tuple[Segment, ...], float]] = []
    if timer.time_s(af.min_speed_mps) >= time_left_s:
        slower = airspeed_for_time(
            time_left_s, timer, min_mps=af.min_speed_mps, max_mps=flyer.floor_speed_mps
        )
        options.append((slower, segments, 0.0))
    try:
        options.append(
            _loiter(
                scenario,
                flyer,
                segments,
                timer=timer,
                time_left_s=time_left_s,
                zones=zones,
                top_mps=af.max_speed_mps,
            )
        )
    except InfeasibleError:
        if not options:
            raise
    return max(options, key=lambda o: _reserve_left_mps(flyer, o[0]))


def _loiter_radius_m(flyer: PlanningVehicle) -> float:
    """The least loiter radius: the planning turn radius × ``LOITER_RADIUS_FACTOR``."""
    return LOITER_RADIUS_FACTOR * flyer.turn_radius_m


def _room_after_a_turn_s(
    flyer: PlanningVehicle, timer: PathTimer, time_left_s: float, airspeed_mps: float
) -> float:
    """Time to lose at ``airspeed_mps`` less one least-radius loiter turn (rises with speed)."""
    turn_s_per_m = circle_time_s(radius_m=1.0, airspeed_mps=airspeed_mps, wind=timer.wind)
    surplus_s = time_left_s - timer.time_s(airspeed_mps)
    return surplus_s - _loiter_radius_m(flyer) * turn_s_per_m


def _loiter(
    scenario: Scenario,
    flyer: PlanningVehicle,
    segments: tuple[Segment, ...],
    *,
    timer: PathTimer,
    time_left_s: float,
    zones: Sequence[Zone],
    top_mps: float | None = None,
) -> tuple[float, tuple[Segment, ...], float]:
    """Airspeed, segments with one loiter arc (n full turns) inserted, and the threat it adds.

    At airspeed v the path takes t(v) (wind-aware), leaving a surplus S = time_left − t(v). A
    full turn of radius r takes r·c(v) in the wind (``timing.circle_time_s``: linear in r and
    independent of where the turn starts; 2πr/v in calm air), so S is absorbed by
    ``n = ⌊S / (r_min·c(v))⌋`` full turns on a circle of radius ``S / (n·c(v))`` ∈ [r_min, 2 r_min)
    (r_min: ``_loiter_radius_m``),
    tangent to a straight leg (so the joints stay G1; splitting a leg does not change its
    time), clear of every safe circle and away from the target. Of the clear places the one with
    the least added radar threat is taken (the first, nearest the start, among equals). The
    preferred speed is tried first; when no place is clear, other speeds up to the planning top
    speed (hence other radii) are tried, nearest first.
    """
    af = flyer.airframe
    r_min = _loiter_radius_m(flyer)
    top = flyer.top_speed_mps if top_mps is None else top_mps

    def surplus_s(v: float) -> float:
        return time_left_s - timer.time_s(v)

    def turn_s_per_m(v: float) -> float:
        return circle_time_s(radius_m=1.0, airspeed_mps=v, wind=timer.wind)

    def room_s(v: float) -> float:
        return _room_after_a_turn_s(flyer, timer, time_left_s, v)

    if room_s(top) < 0.0:
        raise InfeasibleError(
            f"{flyer.label(scenario)}: cannot lose {surplus_s(flyer.floor_speed_mps):.1f} s"
            f" for the rendezvous: one loiter turn (radius {r_min:.0f} m) takes longer"
        )
    lo = flyer.floor_speed_mps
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
                sweep_rad=math.tau * turns,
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
    scenario: Scenario, segments: tuple[Segment, ...], radius: float, zones: Sequence[Zone]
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
            np.full(m, math.tau),
            np.ones(m),
            np.array([r.position_m for r in scenario.radars]),
            np.array([r.range_m for r in scenario.radars]),
            model=scenario.planner.threat_model,
            turn_step_rad=math.radians(scenario.planner.turn_step_deg),
        ),
        dtype=float,
    )
