"""The mission layer: assignment (vs brute force), wind-aware timing (vs closed forms and
quadrature), rendezvous speeds with the speed reserve, loiter, re-planning."""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from conftest import SCENARIOS_DIR, planned
from flightcheck.errors import InfeasibleError
from flightcheck.geometry import Arc, Line, Segment, Vec2
from flightcheck.plan import VehiclePlan
from flightcheck.planning.graph import TangentGraph
from flightcheck.planning.mission import assign_targets, plan_mission, replan_vehicle
from flightcheck.planning.paths import zones_for
from flightcheck.planning.rendezvous import LOITER_RADIUS_FACTOR
from flightcheck.planning.timing import (
    PathTimer,
    SteadyWind,
    UnflyableError,
    airspeed_for_time,
    circle_time_s,
    groundspeed_mps,
    path_time_s,
)
from flightcheck.planning.vehicles import planning_turn_radius_m, steady_wind
from flightcheck.scenario.airframes import vehicle_airframe
from flightcheck.scenario.load import ScenarioError, parse_scenario
from flightcheck.scenario.model import Sam, Scenario

TWO_PI = 2 * math.pi


# --- helpers -----------------------------------------------------------------------------------


def sams(*items: tuple[str, Vec2, float]) -> str:
    return "".join(
        f'[[sam]]\nid = "{s}"\nposition_m = [{p[0]}, {p[1]}]\nrange_m = {r}\n' for s, p, r in items
    )


def field(body: str, *, name: str = "t") -> Scenario:
    return parse_scenario(f'name = "{name}"\n' + body, f"{name}.toml")


def vehicles(*items: tuple[str, Vec2, str | None]) -> str:
    out = ""
    for vid, pos, target in items:
        out += f'[[vehicle]]\nid = "{vid}"\nposition_m = [{pos[0]}, {pos[1]}]\n'
        out += f'target = "{target}"\n' if target else ""
    return out


def targets(*items: tuple[str, Vec2]) -> str:
    return "".join(f'[[target]]\nid = "{t}"\nposition_m = [{p[0]}, {p[1]}]\n' for t, p in items)


def distance_to_segment(seg: Segment, p: Vec2) -> float:
    """Exact distance from point ``p`` to a line or an arc."""
    if isinstance(seg, Line):
        (ax, ay), (bx, by) = seg.start_m, seg.end_m
        L2 = (bx - ax) ** 2 + (by - ay) ** 2
        t = (
            0.0
            if L2 == 0
            else max(0.0, min(1.0, ((p[0] - ax) * (bx - ax) + (p[1] - ay) * (by - ay)) / L2))
        )
        return math.hypot(ax + t * (bx - ax) - p[0], ay + t * (by - ay) - p[1])
    c, r = seg.center_m, seg.radius_m
    d = math.hypot(p[0] - c[0], p[1] - c[1])
    ang = math.atan2(p[1] - c[1], p[0] - c[0])
    lo = seg.start_angle_rad if seg.turn == "left" else seg.start_angle_rad - seg.sweep_rad
    if seg.sweep_rad >= TWO_PI or (ang - lo) % TWO_PI <= seg.sweep_rad:
        return abs(d - r)
    return min(math.dist(seg.start_m, p), math.dist(seg.end_m, p))


def assert_clear(segments: Sequence[Segment], sam_list: Sequence[Sam], margin: float) -> None:
    for seg in segments:
        for sam in sam_list:
            gap = distance_to_segment(seg, sam.position_m) - sam.safe_radius_m(margin)
            assert gap >= -1e-6, f"{seg} enters the safe circle of {sam.id} by {-gap} m"


def assert_g1(segments: Sequence[Segment], start: Vec2, goal: Vec2) -> None:
    assert math.dist(segments[0].start_m, start) < 1e-6
    assert math.dist(segments[-1].end_m, goal) < 1e-6
    for a, b in itertools.pairwise(segments):
        assert math.dist(a.end_m, b.start_m) < 1e-6
        turn = (b.course_at(0.0) - a.course_at(a.length_m) + math.pi) % TWO_PI - math.pi
        assert abs(turn) < 1e-6


def original_length(vp: VehiclePlan) -> float:
    return vp.length_m - vp.loiter_m


def top_speed(s: Scenario, vehicle_id: str) -> float:
    """The planning top speed: maximum speed minus the mission's speed reserve."""
    af = vehicle_airframe(s, s.vehicle(vehicle_id))
    return af.max_speed_mps - s.mission.speed_reserve_for(af.min_speed_mps, af.max_speed_mps)


def with_tables(path: str, extra: str) -> Scenario:
    """A shipped scenario with ``extra`` TOML appended (new tables or a replaced [mission])."""
    text = (SCENARIOS_DIR / path).read_text(encoding="utf-8")
    if "[mission]" in extra:
        text = text[: text.index("[mission]")]
    return parse_scenario(text + "\n" + extra, path)


# --- wind-aware timing -------------------------------------------------------------------------


def gs_by_vectors(airspeed_mps: float, course_rad: float, wind: SteadyWind) -> float:
    """Ground speed g along the track u: |g·u − W| = V solved numerically (independent check)."""
    from scipy.optimize import brentq

    u = (math.sin(course_rad), math.cos(course_rad))
    we = wind.speed_mps * math.sin(wind.to_course_rad)
    wn = wind.speed_mps * math.cos(wind.to_course_rad)
    return float(
        brentq(
            lambda g: math.hypot(g * u[0] - we, g * u[1] - wn) - airspeed_mps,
            0.0,
            airspeed_mps + wind.speed_mps + 1.0,
            xtol=1e-13,
        )
    )


def quad_time_s(seg: Segment, airspeed_mps: float, wind: SteadyWind) -> float:
    """∫ ds / gs(course(s)) by adaptive quadrature, with the vector ground speed."""
    total, step = 0.0, 2 * math.pi * seg.radius_m if isinstance(seg, Arc) else seg.length_m
    s0 = 0.0
    while s0 < seg.length_m:  # one turn at a time keeps quad accurate on loiter arcs
        s1 = min(s0 + step, seg.length_m)
        part, _ = quad(
            lambda x: 1.0 / gs_by_vectors(airspeed_mps, seg.course_at(x), wind),
            s0,
            s1,
            epsabs=0.0,
            epsrel=1e-11,
            limit=200,
        )
        total, s0 = total + part, s1
    return total


EAST_WIND = SteadyWind.blowing_from(speed_mps=10.0, from_deg=90.0)  # blows towards the west


def test_groundspeed_is_the_wind_triangle() -> None:
    v, w = 50.0, 10.0
    east, west, north = math.radians(90.0), math.radians(270.0), 0.0
    assert math.isclose(groundspeed_mps(airspeed_mps=v, course_rad=east, wind=EAST_WIND), v - w)
    assert math.isclose(groundspeed_mps(airspeed_mps=v, course_rad=west, wind=EAST_WIND), v + w)
    cross = math.sqrt(v * v - w * w)  # crab asin(w/V) to hold the track
    assert math.isclose(groundspeed_mps(airspeed_mps=v, course_rad=north, wind=EAST_WIND), cross)
    rng = np.random.default_rng(5)
    for _ in range(200):
        wind = SteadyWind.blowing_from(
            speed_mps=float(rng.uniform(0, 30)), from_deg=float(rng.uniform(-360, 720))
        )
        va, course = float(rng.uniform(31, 70)), float(rng.uniform(-7, 7))
        got = groundspeed_mps(airspeed_mps=va, course_rad=course, wind=wind)
        assert math.isclose(got, gs_by_vectors(va, course, wind), rel_tol=1e-10)
    with pytest.raises(UnflyableError):
        groundspeed_mps(airspeed_mps=10.0, course_rad=east, wind=EAST_WIND)


def test_line_times_are_closed_forms() -> None:
    leg = (Line((0.0, 0.0), (10000.0, 0.0)),)  # due east
    v, w = 50.0, 10.0
    calm = path_time_s(leg, airspeed_mps=v, wind=SteadyWind())
    assert calm == 10000.0 / v
    head = path_time_s(leg, airspeed_mps=v, wind=EAST_WIND)
    tail = path_time_s(
        leg, airspeed_mps=v, wind=SteadyWind.blowing_from(speed_mps=w, from_deg=270.0)
    )
    cross = path_time_s(leg, airspeed_mps=v, wind=SteadyWind.blowing_from(speed_mps=w, from_deg=0))
    assert math.isclose(head, 10000.0 / (v - w), rel_tol=1e-12)
    assert math.isclose(tail, 10000.0 / (v + w), rel_tol=1e-12)
    assert math.isclose(cross, 10000.0 / math.sqrt(v * v - w * w), rel_tol=1e-12)
    assert head + tail > 2 * calm  # out and back in a wind always takes longer


ARCS = (
    Arc((0.0, 0.0), 900.0, 0.3, 1.1, "left"),
    Arc((100.0, -50.0), 1200.0, 2.0, 2.5, "right"),
    Arc((0.0, 0.0), 850.0, -1.0, math.pi, "left"),
    Arc((0.0, 0.0), 1000.0, 0.7, 2.5 * 2 * math.pi, "right"),  # a loiter of 2.5 turns
)


@pytest.mark.parametrize("arc", ARCS, ids=["left", "right", "half", "loiter"])
@pytest.mark.parametrize("from_deg", [0.0, 37.0, 90.0, 200.0])
def test_arc_time_matches_quadrature(arc: Arc, from_deg: float) -> None:
    for w in (0.0, 8.0, 25.0):
        wind = SteadyWind.blowing_from(speed_mps=w, from_deg=from_deg)
        got = path_time_s((arc,), airspeed_mps=45.0, wind=wind)
        assert math.isclose(got, quad_time_s(arc, 45.0, wind), rel_tol=1e-9)


def test_full_circle_in_wind() -> None:
    r, v, w = 1000.0, 45.0, 12.0
    wind = SteadyWind.blowing_from(speed_mps=w, from_deg=123.0)
    one = circle_time_s(radius_m=r, airspeed_mps=v, wind=wind)
    by_course, _ = quad(
        lambda c: r / gs_by_vectors(v, c, wind), 0.0, 2 * math.pi, epsabs=0, epsrel=1e-12
    )
    assert math.isclose(one, by_course, rel_tol=1e-10)
    # wherever it starts and whichever way it turns: a full turn sees every course once
    for start in (0.0, 1.0, 2.5, -2.0):
        for turn in ("left", "right"):
            circle = Arc((5.0, 7.0), r, start, 2 * math.pi, turn)
            assert math.isclose(path_time_s((circle,), airspeed_mps=v, wind=wind), one)
            three = Arc((5.0, 7.0), r, start, 6 * math.pi, turn)
            assert math.isclose(path_time_s((three,), airspeed_mps=v, wind=wind), 3 * one)
    calm = circle_time_s(radius_m=r, airspeed_mps=v, wind=SteadyWind())
    assert math.isclose(calm, 2 * math.pi * r / v, rel_tol=1e-14)
    assert one > calm  # a closed loop in wind always takes longer
    assert circle_time_s(radius_m=2 * r, airspeed_mps=v, wind=wind) == pytest.approx(2 * one)


def test_path_time_is_additive_monotone_and_invertible() -> None:
    wind = SteadyWind.blowing_from(speed_mps=9.0, from_deg=300.0)
    arc = Arc((0.0, 0.0), 900.0, 0.2, 2.0, "right")
    half_a = Arc((0.0, 0.0), 900.0, 0.2, 0.8, "right")
    half_b = Arc((0.0, 0.0), 900.0, 0.2 - 0.8, 1.2, "right")
    assert math.isclose(half_b.start_m[0], half_a.end_m[0], abs_tol=1e-9)
    whole = path_time_s((arc,), airspeed_mps=50.0, wind=wind)
    parts = path_time_s((half_a, half_b), airspeed_mps=50.0, wind=wind)
    assert math.isclose(whole, parts, rel_tol=1e-12)
    timer = PathTimer.of((Line((0.0, 0.0), (3000.0, 4000.0)), arc), wind)
    times = [timer.time_s(v) for v in np.linspace(40.0, 62.0, 23)]
    assert all(a > b for a, b in itertools.pairwise(times))
    for v in (40.0, 47.3, 58.0):
        assert math.isclose(
            airspeed_for_time(timer.time_s(v), timer, min_mps=40.0, max_mps=58.0), v, rel_tol=1e-11
        )
    assert airspeed_for_time(1.0, timer, min_mps=40.0, max_mps=58.0) == 58.0  # too late: max
    assert airspeed_for_time(1e6, timer, min_mps=40.0, max_mps=58.0) == 40.0  # too early: min
    with pytest.raises(UnflyableError):
        timer.time_s(9.0)


# --- assignment --------------------------------------------------------------------------------


def brute_force(costs: np.ndarray, pre: Sequence[int | None]) -> float:
    n, m = costs.shape
    free = [i for i in range(n) if pre[i] is None]
    open_t = [j for j in range(m) if j not in {t for t in pre if t is not None}]
    best = math.inf
    for choice in itertools.product(range(m), repeat=len(free)):
        if len(free) <= len(open_t):
            if len(set(choice)) < len(choice) or not set(choice) <= set(open_t):
                continue
        elif not set(open_t) <= set(choice):
            continue
        best = min(best, sum(costs[i, j] for i, j in zip(free, choice, strict=True)))
    return best + sum(costs[i, t] for i, t in enumerate(pre) if t is not None)


def test_assignment_is_optimal_against_brute_force() -> None:
    rng = np.random.default_rng(2)
    for _ in range(300):
        n, m = int(rng.integers(1, 5)), int(rng.integers(1, 5))
        costs = rng.uniform(1.0, 100.0, (n, m))
        pre = [int(rng.integers(m)) if rng.random() < 0.3 else None for _ in range(n)]
        got = assign_targets(costs, pre)
        assert all(got[i] == t for i, t in enumerate(pre) if t is not None)
        free = [i for i in range(n) if pre[i] is None]
        open_t = {j for j in range(m)} - {t for t in pre if t is not None}
        chosen = {got[i] for i in free}
        if len(free) <= len(open_t):
            assert len(chosen) == len(free) and chosen <= open_t  # one distinct open target each
        else:
            assert open_t <= chosen  # every open target served
        total = sum(costs[i, j] for i, j in enumerate(got))
        assert math.isclose(total, brute_force(costs, pre), rel_tol=1e-12)


def test_assignment_avoids_unreachable_pairs() -> None:
    inf = math.inf
    costs = np.array([[1.0, inf], [2.0, 50.0]])
    assert assign_targets(costs, [None, None]) == (0, 1)
    # vehicle 1 reaches only target 0, which vehicle 0 is pre-assigned to: it joins it
    assert assign_targets(np.array([[1.0, 3.0], [2.0, inf]]), [0, None]) == (0, 0)
    with pytest.raises(ValueError):
        assign_targets(np.array([[inf, inf]]), [None])


def test_preassigned_targets_are_kept() -> None:
    body = vehicles(("u1", (0, 0), None), ("u2", (0, 8000), None))
    body += targets(("t1", (20000, 0)), ("t2", (20000, 8000)))
    free = plan_mission(field(body))
    assert [v.target_id for v in free.vehicles] == ["t1", "t2"]  # the uncrossed pairing
    crossed = plan_mission(
        field(
            body.replace("[0, 0]\n", '[0, 0]\ntarget = "t2"\n', 1).replace(
                "[0, 8000]\n", '[0, 8000]\ntarget = "t1"\n', 1
            )
        )
    )
    assert [v.target_id for v in crossed.vehicles] == ["t2", "t1"]
    assert sum(v.cost for v in crossed.vehicles) > sum(v.cost for v in free.vehicles)


def _pair_costs(s: Scenario) -> np.ndarray:
    """Every vehicle → target path cost, planned directly with the planner."""
    out = np.zeros((len(s.vehicles), len(s.targets)))
    zones = zones_for(s.sams, s.planner.safety_margin)
    for i, v in enumerate(s.vehicles):
        r = planning_turn_radius_m(vehicle_airframe(s, v))
        graph = TangentGraph(zones, s.radars, s.planner, min_turn_radius_m=r)
        for j, t in enumerate(s.targets):
            out[i, j] = graph.shortest(v.position_m, t.position_m).cost
    return out


def test_fewer_vehicles_than_targets_each_gets_its_own_cheapest_set() -> None:
    body = vehicles(("u1", (0, 0), None), ("u2", (0, 9000), None))
    body += targets(("t1", (20000, -3000)), ("t2", (18000, 4000)), ("t3", (21000, 12000)))
    body += sams(("s1", (10000, 2000), 2000.0))
    s = field(body)
    plan = plan_mission(s)
    got = [v.target_id for v in plan.vehicles]
    assert len(set(got)) == 2
    costs = _pair_costs(s)
    best = min(costs[0, a] + costs[1, b] for a, b in itertools.permutations(range(3), 2))
    assert math.isclose(sum(v.cost for v in plan.vehicles), best, rel_tol=1e-9)


def test_more_vehicles_than_targets_all_fly_and_all_targets_served() -> None:
    body = vehicles(("u1", (0, 0), None), ("u2", (0, 5000), None), ("u3", (0, 10000), None))
    body += targets(("t1", (20000, 1000)), ("t2", (20000, 9000)))
    plan = plan_mission(field(body))
    got = [v.target_id for v in plan.vehicles]
    assert len(got) == 3 and set(got) == {"t1", "t2"}
    assert got[0] == "t1" and got[2] == "t2"


# --- rendezvous and loiter ---------------------------------------------------------------------


def test_rendezvous_all_arrive_at_T_within_speed_range() -> None:
    s, plan = planned(SCENARIOS_DIR / "paper-fig15-c172x.toml")
    assert s.mission.rendezvous and len(plan.vehicles) == 6
    # the default: a share of each vehicle's band, the c172x's 4 m/s of its 40–62 m/s
    assert s.mission.speed_reserve_mps is None
    assert math.isclose(s.mission.speed_reserve_for(40.0, 62.0), 0.18 * 22.0)
    T = plan.rendezvous_time_s
    assert T is not None
    afs = [vehicle_airframe(s, s.vehicle(v.vehicle_id)) for v in plan.vehicles]
    # calm air: the paper's rule at the planning top speed
    assert math.isclose(
        T,
        max(
            original_length(v) / (af.max_speed_mps - 0.18 * (af.max_speed_mps - af.min_speed_mps))
            for v, af in zip(plan.vehicles, afs, strict=True)
        ),
    )
    for v, af in zip(plan.vehicles, afs, strict=True):
        assert math.isclose(v.eta_s, T, rel_tol=1e-12)
        top = af.max_speed_mps - 0.18 * (af.max_speed_mps - af.min_speed_mps)
        assert af.min_speed_mps - 1e-9 <= v.speed_mps <= top + 1e-9
        assert math.isclose(v.speed_mps * T, v.length_m, rel_tol=1e-9)
        assert_clear(v.segments, s.sams, s.planner.safety_margin)
    assert {v.target_id for v in plan.vehicles} == {t.id for t in s.targets}


def test_loiter_makes_the_near_vehicle_arrive_at_T() -> None:
    s, plan = planned(SCENARIOS_DIR / "loiter-rendezvous.toml")
    T = plan.rendezvous_time_s
    assert T is not None
    near = plan.vehicle("uav2")
    af = vehicle_airframe(s, s.vehicle("uav2"))
    assert original_length(near) / T < af.min_speed_mps  # slowing down alone cannot do it
    assert near.loiter_m > 0
    assert math.isclose(near.eta_s, T) and math.isclose(near.speed_mps * T, near.length_m)
    assert af.min_speed_mps <= near.speed_mps <= af.max_speed_mps
    loiters = [g for g in near.segments if isinstance(g, Arc) and g.sweep_rad >= TWO_PI - 1e-9]
    assert loiters
    assert math.isclose(sum(g.length_m for g in loiters), near.loiter_m, rel_tol=1e-9)
    r_min = planning_turn_radius_m(af)
    for g in loiters:
        turns = g.sweep_rad / TWO_PI
        assert abs(turns - round(turns)) < 1e-9  # whole turns: it leaves on its own tangent
        assert g.radius_m >= r_min - 1e-9
        for sam in s.sams:  # the whole circle, not just the flown part
            assert (
                math.dist(g.center_m, sam.position_m)
                >= g.radius_m + sam.safe_radius_m(s.planner.safety_margin) - 1e-6
            )
    assert_g1(near.segments, s.vehicle("uav2").position_m, s.target("t2").position_m)
    assert_clear(near.segments, s.sams, s.planner.safety_margin)
    # the waypoints were recomputed: they walk round the loiter too
    loiter = loiters[0]
    around = [
        w
        for w in near.waypoints_m
        if abs(math.dist(w, loiter.center_m) - loiter.radius_m) < loiter.radius_m * 0.05
    ]
    assert len(around) >= round(TWO_PI / math.radians(s.planner.turn_step_deg))


def test_loiter_impossible_is_infeasible_naming_the_vehicle() -> None:
    # T = 6000 m / 58 m/s = 103 s; the near vehicle would fly 3000 m (29 m/s) and one loiter
    # turn of ≥ 850 m radius needs more than the 58 m/s planning top speed
    body = vehicles(("far", (0, 0), "t1"), ("near", (0, 5000), "t2"))
    body += targets(("t1", (6000, 0)), ("t2", (3000, 5000)))
    with pytest.raises(InfeasibleError, match=r'vehicle\[1\] "near": cannot lose'):
        plan_mission(field(body))


def test_loiter_with_no_clear_place_is_infeasible() -> None:
    # the near vehicle's leg runs down a corridor between two walls of overlapping safe circles
    # (1900 m from the leg to the centres): no circle of radius ≥ r_min tangent to it is clear
    walls = [
        (f"{side}{k}", (-2000.0 + 2000.0 * k, 5000.0 + sign * 1900.0), 1000.0)
        for side, sign in (("n", 1.0), ("s", -1.0))
        for k in range(7)
    ]
    body = vehicles(("far", (0, -10000), "t1"), ("near", (0, 5000), "t2"))
    body += targets(("t1", (30000, -10000)), ("t2", (8000, 5000))) + sams(*walls)
    s = field(body)
    assert planning_turn_radius_m(vehicle_airframe(s, s.vehicles[1])) > 800.0
    with pytest.raises(InfeasibleError, match=r'vehicle\[1\] "near": needs loiter turns'):
        plan_mission(s)


def test_without_rendezvous_each_vehicle_cruises() -> None:
    body = vehicles(("u1", (0, 0), "t1"), ("u2", (0, 5000), "t2"))
    body += targets(("t1", (20000, 0)), ("t2", (8000, 5000)))
    s = field(body + "[mission]\nrendezvous = false\n")
    plan = plan_mission(s)
    assert plan.rendezvous_time_s is None
    for v in plan.vehicles:
        cruise = vehicle_airframe(s, s.vehicle(v.vehicle_id)).cruise_mps
        assert v.speed_mps == cruise and v.loiter_m == 0
        assert math.isclose(v.eta_s, v.length_m / cruise)


def test_unreachable_target_is_infeasible() -> None:
    ring = [
        (f"s{i}", (10000 + 3000 * math.cos(a), 3000 * math.sin(a)), 1200.0)
        for i, a in enumerate(np.linspace(0, TWO_PI, 9)[:-1])
    ]
    body = vehicles(("u1", (0, 0), "t1")) + targets(("t1", (10000, 0))) + sams(*ring)
    with pytest.raises(InfeasibleError, match=r'vehicle\[0\] "u1": no path to target "t1"'):
        plan_mission(field(body))


def test_beyond_range_is_infeasible() -> None:
    body = vehicles(("u1", (0, 0), None)) + targets(("t1", (20000, 0)))
    with pytest.raises(InfeasibleError, match=r'vehicle\[0\] "u1": no path to any target'):
        plan_mission(field(body + "[airframe]\nrange_m = 15000.0\n"))


def test_airframe_overrides_reach_the_plan() -> None:
    body = vehicles(("u1", (0, 0), "t1"), ("u2", (0, 5000), "t2"))
    body += targets(("t1", (20000, 0)), ("t2", (17000, 5000)))
    s = field(body + "[airframe]\nmax_speed_mps = 57.0\nmax_bank_deg = 20.0\n")
    af = vehicle_airframe(s, s.vehicles[0])
    assert af.max_speed_mps == 57.0 and af.max_bank_deg == 20.0
    plan = plan_mission(s)
    top = 57.0 - 0.18 * (57.0 - 40.0)  # the reserve is a share of the overridden band
    assert math.isclose(max(v.speed_mps for v in plan.vehicles), top)
    assert plan.rendezvous_time_s is not None
    assert math.isclose(plan.rendezvous_time_s, 20000.0 / top)


# --- rendezvous in wind and the speed reserve ---------------------------------------------------


def windy(path: str, *, speed_mps: float, from_deg: float) -> Scenario:
    return with_tables(path, f"[wind]\nspeed_mps = {speed_mps}\nfrom_deg = {from_deg}\n")


@pytest.mark.parametrize("from_deg", [None, 0.0, 90.0, 180.0, 270.0])
def test_the_rendezvous_keeps_the_reserve_at_the_bottom_of_the_band_too(
    from_deg: float | None,
) -> None:
    """No vehicle is planned below min speed + the reserve (paper-fig15's Aerosondes: half the
    band, so the floor is the top speed, 25 m/s): one with more time to lose loiters. One with
    less to lose than a loiter turn takes pays from the reserve — slower than the floor with no
    loiter, or one loiter turn faster than the top — never outside [min, max], and whichever
    leaves more speed in hand both ways."""
    name = "paper-fig15.toml"
    s = planned(SCENARIOS_DIR / name)[0]
    if from_deg is not None:
        s = windy(name, speed_mps=10.0, from_deg=from_deg)
    plan = plan_mission(s)
    T = plan.rendezvous_time_s
    assert T is not None
    wind = steady_wind(s)
    loitering = 0
    for v in plan.vehicles:
        af = vehicle_airframe(s, s.vehicle(v.vehicle_id))
        top = top_speed(s, v.vehicle_id)
        reserve = af.max_speed_mps - top
        floor = min(af.min_speed_mps + reserve, top)
        assert math.isclose(v.eta_s, T, rel_tol=1e-12)
        flown = path_time_s(v.segments, airspeed_mps=v.speed_mps, wind=wind)
        assert math.isclose(flown, T, rel_tol=1e-9)
        loitering += v.loiter_m > 0.0
        if floor - 1e-9 <= v.speed_mps <= top + 1e-9:
            continue
        # paid from the reserve: less to lose at the top speed than one loiter turn takes
        assert af.min_speed_mps - 1e-9 <= v.speed_mps <= af.max_speed_mps + 1e-9
        r_loiter = LOITER_RADIUS_FACTOR * planning_turn_radius_m(af, wind.speed_mps)
        one_turn = r_loiter * circle_time_s(radius_m=1.0, airspeed_mps=top, wind=wind)
        original = [g for g in v.segments if not (isinstance(g, Arc) and g.sweep_rad >= 6.28)]
        at_top = path_time_s(tuple(original), airspeed_mps=top, wind=wind)
        assert T - at_top < one_turn
        if v.speed_mps > top:  # one turn, faster: flying slower instead would leave less
            slower = airspeed_for_time(
                T,
                PathTimer.of(tuple(original), wind),
                min_mps=af.min_speed_mps,
                max_mps=floor,
            )
            assert min(slower - af.min_speed_mps, af.max_speed_mps - slower) <= min(
                v.speed_mps - af.min_speed_mps, af.max_speed_mps - v.speed_mps
            )
    assert loitering >= 3  # fig15's six paths differ by more than a turn


@pytest.mark.parametrize("from_deg", [0.0, 90.0, 180.0, 270.0, 45.0])
@pytest.mark.parametrize("name", ["paper-fig14.toml", "paper-fig15.toml"])
def test_rendezvous_in_wind_all_arrive_at_T(name: str, from_deg: float) -> None:
    s = windy(name, speed_mps=10.0, from_deg=from_deg)
    plan = plan_mission(s)
    T = plan.rendezvous_time_s
    assert T is not None
    wind = steady_wind(s)
    assert math.isclose(wind.speed_mps, 10.0)
    # T is the longest wind-aware time at the planning top speed (the paper's rule, in wind)
    expected = max(
        path_time_s(v.segments, airspeed_mps=top_speed(s, v.vehicle_id), wind=wind)
        for v in plan.vehicles
        if v.loiter_m == 0
    )
    assert math.isclose(T, expected, rel_tol=1e-12)
    for v in plan.vehicles:
        af = vehicle_airframe(s, s.vehicle(v.vehicle_id))
        assert v.eta_s == T
        assert af.min_speed_mps - 1e-9 <= v.speed_mps <= af.max_speed_mps + 1e-9
        # above the planning top speed only to fly one loiter turn (the reserve pays for it)
        assert v.speed_mps <= top_speed(s, v.vehicle_id) + 1e-9 or v.loiter_m > 0.0
        flown = path_time_s(v.segments, airspeed_mps=v.speed_mps, wind=wind)
        assert math.isclose(flown, T, rel_tol=1e-9)
        assert_clear(v.segments, s.sams, s.planner.safety_margin)
    assert any(math.isclose(v.speed_mps, top_speed(s, v.vehicle_id)) for v in plan.vehicles)
    calm = plan_mission(with_tables(name, ""))
    assert calm.rendezvous_time_s is not None
    if from_deg == 90.0:  # the targets lie east: a headwind
        assert T - calm.rendezvous_time_s > 20.0
    if from_deg == 270.0:
        assert calm.rendezvous_time_s - T > 20.0


@pytest.mark.parametrize("from_deg", [0.0, 90.0, 270.0])
def test_loiter_in_wind_arrives_at_T(from_deg: float) -> None:
    s = windy("loiter-rendezvous.toml", speed_mps=10.0, from_deg=from_deg)
    plan = plan_mission(s)
    T = plan.rendezvous_time_s
    assert T is not None
    near = plan.vehicle("uav2")
    af = vehicle_airframe(s, s.vehicle("uav2"))
    assert near.loiter_m > 0 and near.eta_s == T
    assert af.min_speed_mps <= near.speed_mps <= top_speed(s, "uav2")
    wind = steady_wind(s)
    assert math.isclose(
        path_time_s(near.segments, airspeed_mps=near.speed_mps, wind=wind), T, rel_tol=1e-9
    )
    loiters = [g for g in near.segments if isinstance(g, Arc) and g.sweep_rad >= TWO_PI - 1e-9]
    assert loiters and all(g.radius_m >= planning_turn_radius_m(af) - 1e-9 for g in loiters)
    assert_g1(near.segments, s.vehicle("uav2").position_m, s.target("t2").position_m)
    assert_clear(near.segments, s.sams, s.planner.safety_margin)


def test_calm_air_with_no_reserve_is_the_papers_rule() -> None:
    s = with_tables("paper-fig15.toml", "[mission]\nspeed_reserve_mps = 0.0\n")
    assert s.mission.rendezvous and s.mission.speed_reserve_mps == 0.0
    plan = plan_mission(s)
    T = plan.rendezvous_time_s
    assert T is not None
    maxes = {
        v.vehicle_id: vehicle_airframe(s, s.vehicle(v.vehicle_id)).max_speed_mps
        for v in plan.vehicles
    }
    longest = max(plan.vehicles, key=lambda v: original_length(v) / maxes[v.vehicle_id])
    assert math.isclose(T, original_length(longest) / maxes[longest.vehicle_id], rel_tol=1e-12)
    assert longest.speed_mps == maxes[longest.vehicle_id]
    for v in plan.vehicles:
        assert v.eta_s == T
        assert math.isclose(v.speed_mps, v.length_m / T, rel_tol=1e-9)


def test_without_rendezvous_the_cruise_eta_is_wind_aware() -> None:
    body = vehicles(("u1", (0, 0), "t1")) + targets(("t1", (20000, 0)))
    s = field(body + "[wind]\nspeed_mps = 10.0\nfrom_deg = 90.0\n")
    (vp,) = plan_mission(s).vehicles
    cruise = vehicle_airframe(s, s.vehicles[0]).cruise_mps
    assert vp.speed_mps == cruise
    assert math.isclose(vp.eta_s, 20000.0 / (cruise - 10.0), rel_tol=1e-12)  # a pure headwind


def test_replan_in_wind_keeps_T_with_wind_aware_timing() -> None:
    s = windy("paper-fig14-c172x.toml", speed_mps=10.0, from_deg=180.0)
    plan = plan_mission(s)
    T = plan.rendezvous_time_s
    assert T is not None
    old = min(plan.vehicles, key=lambda v: v.speed_mps)
    pos, course, _ = _state(old, 0.4)
    flown = path_time_s(old.segments, airspeed_mps=old.speed_mps, wind=steady_wind(s))
    t_s = 0.4 * flown  # roughly where it is: any time that leaves T reachable will do
    new = replan_vehicle(
        s,
        old.vehicle_id,
        position_m=pos,
        course_rad=course,
        t_s=t_s,
        extra_sams=[],
        arrival_time_s=T,
    )
    assert new.eta_s == T
    assert math.isclose(
        t_s + path_time_s(new.segments, airspeed_mps=new.speed_mps, wind=steady_wind(s)), T
    )
    assert new.speed_mps <= top_speed(s, old.vehicle_id) + 1e-9


def test_speed_reserve_is_validated() -> None:
    body = vehicles(("u1", (0, 0), None)) + targets(("t1", (20000, 0)))
    for value, message in (
        ("-1.0", "mission.speed_reserve_mps: must be >= 0"),
        ('"4"', "mission.speed_reserve_mps: must be a number"),
        ("22.0", "mission.speed_reserve_mps: must be below the speed range of vehicle[0]"),
    ):
        with pytest.raises(ScenarioError, match=re.escape(f"t.toml: {message}")):
            field(body + f"[mission]\nspeed_reserve_mps = {value}\n")
    # the range the check uses is the card's with the [airframe] overrides
    with pytest.raises(ScenarioError, match="speed_reserve_mps: must be below"):
        field(body + "[mission]\nspeed_reserve_mps = 12.0\n[airframe]\nmax_speed_mps = 52.0\n")
    ok = field(body + "[mission]\nspeed_reserve_mps = 21.5\n")
    assert plan_mission(ok).vehicles[0].speed_mps == 50.0  # no rendezvous: it cruises
    for value, message in (
        ("1.0", "mission.speed_reserve_share: must be within [0, 1)"),
        ("-0.1", "mission.speed_reserve_share: must be within [0, 1)"),
    ):
        with pytest.raises(ScenarioError, match=re.escape(f"t.toml: {message}")):
            field(body + f"[mission]\nspeed_reserve_share = {value}\n")
    both = re.escape("mission.speed_reserve_share: give speed_reserve_mps")
    with pytest.raises(ScenarioError, match=both):
        field(body + "[mission]\nspeed_reserve_mps = 2.0\nspeed_reserve_share = 0.5\n")


def test_the_speed_reserve_is_relative_to_each_vehicles_band() -> None:
    """Two vehicles with different bands: the planning top speed is each one's v_max − share·band
    (the rendezvous time is the slower one's flight time at its own top speed)."""
    body = vehicles(("u1", (0, 0), "t1")) + 'airframe = "c172x"\n'  # 40–62 m/s
    body += vehicles(("u2", (0, 4000), "t2")) + 'airframe = "c182"\n'  # 48–68 m/s
    body += targets(("t1", (20000, 0)), ("t2", (20000, 4000)))
    s = field(body + "[mission]\nspeed_reserve_share = 0.5\n")
    assert math.isclose(top_speed(s, "u1"), 62.0 - 0.5 * 22.0)
    assert math.isclose(top_speed(s, "u2"), 68.0 - 0.5 * 20.0)
    plan = plan_mission(s)
    assert plan.rendezvous_time_s is not None
    # equal straight legs: the c172x at its 51 m/s top speed sets T; the c182 slows to meet it
    assert math.isclose(plan.rendezvous_time_s, 20000.0 / 51.0, rel_tol=0.01)
    assert math.isclose(plan.vehicle("u2").speed_mps, 51.0, rel_tol=0.01)


def test_wind_not_below_the_minimum_airspeed_is_infeasible() -> None:
    body = vehicles(("u1", (0, 0), None)) + targets(("t1", (20000, 0)))
    s = field(body + "[wind]\nspeed_mps = 40.0\nfrom_deg = 10.0\n")
    with pytest.raises(InfeasibleError) as err:
        plan_mission(s)
    text = str(err.value)
    assert "\n" not in text
    assert 'vehicle[0] "u1": the 40 m/s wind is not below its minimum airspeed 40 m/s' in text


# --- re-planning -------------------------------------------------------------------------------


def _state(vp: VehiclePlan, fraction: float) -> tuple[Vec2, float, float]:
    """Position, course and mission time ``fraction`` of the way along a plan."""
    s_m = fraction * vp.length_m
    for seg in vp.segments:
        if s_m <= seg.length_m:
            return seg.point_at(s_m), seg.course_at(s_m), fraction * vp.length_m / vp.speed_mps
        s_m -= seg.length_m
    raise AssertionError


def test_replan_mid_flight_avoids_the_new_sam_and_keeps_T() -> None:
    s, plan = planned(SCENARIOS_DIR / "paper-fig15-c172x.toml")  # a vehicle below its top speed
    T = plan.rendezvous_time_s
    assert T is not None
    old = min(plan.vehicles, key=lambda v: v.speed_mps)  # the one with time to spare
    pos, course, t_s = _state(old, 0.3)
    ahead, _, _ = _state(old, 0.6)
    popup = Sam("pop1", ahead, 1000.0)
    assert any(
        distance_to_segment(g, ahead) < popup.safe_radius_m(s.planner.safety_margin)
        for g in old.segments
    )  # the old path runs through it
    new = replan_vehicle(
        s,
        old.vehicle_id,
        position_m=pos,
        course_rad=course,
        t_s=t_s,
        extra_sams=[popup],
        arrival_time_s=T,
    )
    assert new.target_id == old.target_id
    assert_g1(new.segments, pos, s.target(old.target_id).position_m)
    assert abs((new.segments[0].course_at(0.0) - course + math.pi) % TWO_PI - math.pi) < 1e-6
    assert_clear(new.segments, (*s.sams, popup), s.planner.safety_margin)
    af = vehicle_airframe(s, s.vehicle(old.vehicle_id))
    assert new.length_m > old.length_m * 0.7 + 1.0  # it did go round
    assert math.isclose(new.eta_s, T)
    assert af.min_speed_mps <= new.speed_mps <= af.max_speed_mps
    assert math.isclose(t_s + new.length_m / new.speed_mps, T)


def test_replan_too_late_flies_max_speed() -> None:
    s, plan = planned(SCENARIOS_DIR / "paper-fig14.toml")
    old = plan.vehicle("uav1")
    pos, course, t_s = _state(old, 0.5)
    new = replan_vehicle(
        s,
        "uav1",
        position_m=pos,
        course_rad=course,
        t_s=t_s,
        extra_sams=[],
        arrival_time_s=t_s + 10.0,
    )
    af = vehicle_airframe(s, s.vehicle("uav1"))
    assert new.speed_mps == af.max_speed_mps
    assert math.isclose(new.eta_s, t_s + new.length_m / af.max_speed_mps)
    cruise = replan_vehicle(
        s, "uav1", position_m=pos, course_rad=course, t_s=t_s, extra_sams=[], arrival_time_s=None
    )
    assert cruise.speed_mps == af.cruise_mps


def test_replan_with_a_sam_popping_up_next_to_the_vehicle() -> None:
    body = vehicles(("u1", (0, 0), "t1")) + targets(("t1", (20000, 0)))
    s = field(body)
    # 1800 m away: outside its range (1700 m) but inside its safe circle (1870 m)
    near = Sam("pop", (6000.0, 1800.0), 1700.0)
    new = replan_vehicle(
        s,
        "u1",
        position_m=(6000.0, 0.0),
        course_rad=math.pi / 2,
        t_s=100.0,
        extra_sams=[near],
        arrival_time_s=None,
    )
    for seg in new.segments:
        assert distance_to_segment(seg, near.position_m) >= near.range_m
    inside = Sam("pop", (6000.0, 1500.0), 1700.0)
    with pytest.raises(InfeasibleError, match='inside the range of SAM "pop"'):
        replan_vehicle(
            s,
            "u1",
            position_m=(6000.0, 0.0),
            course_rad=math.pi / 2,
            t_s=100.0,
            extra_sams=[inside],
            arrival_time_s=None,
        )


def test_field_without_any_sam_is_one_straight_leg() -> None:
    s = parse_scenario(
        'name = "open"\n' + vehicles(("u1", (0, 0), None)) + targets(("t1", (20000, 0))), "o.toml"
    )
    plan = plan_mission(s)
    assert plan.vehicles[0].segments == (Line((0.0, 0.0), (20000.0, 0.0)),)


# --- the shipped edge cases do what they are there for -----------------------------------------


def test_direct_line_is_one_straight_leg() -> None:
    s, plan = planned(SCENARIOS_DIR / "direct-line.toml")
    (vp,) = plan.vehicles
    assert vp.segments == (Line(s.vehicles[0].position_m, s.targets[0].position_m),)


def test_wall_is_flown_round_its_southern_end() -> None:
    s, plan = planned(SCENARIOS_DIR / "wall.toml")
    (vp,) = plan.vehicles
    margin = s.planner.safety_margin
    south = min(sam.position_m[1] - sam.safe_radius_m(margin) for sam in s.sams)
    lowest = min(seg.point_at(f * seg.length_m)[1] for seg in vp.segments for f in (0, 0.5, 1))
    assert lowest <= south + 1.0
    assert_clear(vp.segments, s.sams, margin)
    assert_g1(vp.segments, s.vehicles[0].position_m, s.targets[0].position_m)


def test_heading_away_starts_with_a_minimum_radius_turn() -> None:
    s, plan = planned(SCENARIOS_DIR / "heading-away.toml")
    (vp,) = plan.vehicles
    v = s.vehicles[0]
    first = vp.segments[0]
    assert isinstance(first, Arc)
    assert v.heading_deg is not None
    heading = math.radians(v.heading_deg)
    assert abs((first.course_at(0.0) - heading + math.pi) % TWO_PI - math.pi) < 1e-9
    assert first.radius_m >= planning_turn_radius_m(vehicle_airframe(s, v)) - 1e-9
    assert first.sweep_rad > math.radians(120)  # it really turns round
    assert_g1(vp.segments, v.position_m, s.targets[0].position_m)


# --- random fields -----------------------------------------------------------------------------

coords = st.floats(min_value=-8000.0, max_value=8000.0, allow_nan=False)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    sites=st.lists(
        st.tuples(st.floats(6000.0, 22000.0), coords, st.floats(min_value=800.0, max_value=2200.0)),
        min_size=1,
        max_size=6,
    ),
    starts=st.lists(st.tuples(st.floats(0.0, 20000.0), coords), min_size=2, max_size=3),
    goals=st.lists(coords, min_size=1, max_size=3),
)
def test_random_rendezvous_fields(
    sites: list[tuple[float, float, float]],
    starts: list[tuple[float, float]],
    goals: list[float],
) -> None:
    """Every vehicle arrives at T within its speed range, clear of every safe circle, G1;
    or the mission is infeasible with one line naming a vehicle."""
    body = sams(*[(f"s{i}", (x, y), r) for i, (x, y, r) in enumerate(sites)])
    body += vehicles(*[(f"u{i}", p, None) for i, p in enumerate(starts)])
    body += targets(*[(f"t{i}", (30000.0, y)) for i, y in enumerate(goals)])
    try:
        s = field(body)
    except ScenarioError:  # a start or target inside a safe circle: not this test's subject
        assume(False)
        return
    try:
        plan = plan_mission(s)
    except InfeasibleError as exc:
        assert "\n" not in str(exc) and "vehicle[" in str(exc)
        event("infeasible")
        return
    event("loiter" if any(vp.loiter_m > 0 for vp in plan.vehicles) else "no loiter")
    T = plan.rendezvous_time_s
    assert T is not None
    for vp in plan.vehicles:
        v = s.vehicle(vp.vehicle_id)
        af = vehicle_airframe(s, v)
        assert math.isclose(vp.eta_s, T)
        assert af.min_speed_mps - 1e-9 <= vp.speed_mps <= af.max_speed_mps + 1e-9
        assert math.isclose(vp.speed_mps * T, vp.length_m, rel_tol=1e-9)
        assert_clear(vp.segments, s.sams, s.planner.safety_margin)
        assert_g1(vp.segments, v.position_m, s.target(vp.target_id).position_m)
        for g in vp.segments:
            if isinstance(g, Arc) and g.sweep_rad >= TWO_PI - 1e-9:  # a loiter circle
                for sam in s.sams:
                    assert (
                        math.dist(g.center_m, sam.position_m)
                        >= g.radius_m + sam.safe_radius_m(s.planner.safety_margin) - 1e-6
                    )
    assert len({vp.target_id for vp in plan.vehicles}) == min(len(starts), len(goals))
