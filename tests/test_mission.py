"""The mission layer: assignment (vs brute force), rendezvous speeds, loiter, re-planning."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from conftest import SCENARIOS_DIR, planned
from flightcheck import planner
from flightcheck.errors import InfeasibleError
from flightcheck.geometry import Arc, Line, Segment, Vec2
from flightcheck.mission import (
    assign_targets,
    plan_mission,
    planning_turn_radius_m,
    replan_vehicle,
    vehicle_airframe,
)
from flightcheck.plan import VehiclePlan
from flightcheck.scenario import Sam, Scenario, ScenarioError, parse_scenario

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
    zones = planner.zones_for(s.sams, s.planner.safety_margin)
    for i, v in enumerate(s.vehicles):
        r = planning_turn_radius_m(vehicle_airframe(s, v))
        graph = planner.TangentGraph(zones, s.radars, s.planner, min_turn_radius_m=r)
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
    s, plan = planned(SCENARIOS_DIR / "paper-fig15.toml")
    assert s.mission.rendezvous and len(plan.vehicles) == 6
    T = plan.rendezvous_time_s
    assert T is not None
    afs = [vehicle_airframe(s, s.vehicle(v.vehicle_id)) for v in plan.vehicles]
    assert math.isclose(
        T,
        max(
            original_length(v) / af.max_speed_mps for v, af in zip(plan.vehicles, afs, strict=True)
        ),
    )
    for v, af in zip(plan.vehicles, afs, strict=True):
        assert math.isclose(v.eta_s, T, rel_tol=1e-12)
        assert af.min_speed_mps - 1e-9 <= v.speed_mps <= af.max_speed_mps + 1e-9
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
    # T = 6000 m / 60 m/s = 100 s; the near vehicle would fly 3000 m (30 m/s) and one loiter
    # turn of ≥ 850 m radius needs more than 60 m/s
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
    assert math.isclose(max(v.speed_mps for v in plan.vehicles), 57.0)
    assert plan.rendezvous_time_s is not None
    assert math.isclose(plan.rendezvous_time_s, 20000.0 / 57.0)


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
    s, plan = planned(SCENARIOS_DIR / "paper-fig15.toml")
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
