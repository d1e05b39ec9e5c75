"""Planner: clearance, continuity and G1 over random fields, optimality against an independent
visibility-graph bracket, the k trade-off, Dubins start, enlargement, turning steps, range."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from flightcheck.geometry import Arc, Line, circumscribed_vertices
from flightcheck.planning.graph import TangentGraph, plan_path
from flightcheck.planning.paths import NoPathError, Path, Zone, turning_waypoints, zones_for
from flightcheck.planning.search import range_constrained_route
from flightcheck.scenario.model import PlannerSettings, Radar, Sam

TOL = 1e-6


# --- independent checks (written here, not borrowed from the planner) ------------------------
def line_min_dist(line: Line, c) -> float:
    p, q, x = np.array(line.start_m), np.array(line.end_m), np.array(c, float)
    v = q - p
    t = 0.0 if not v.any() else float(np.clip(np.dot(x - p, v) / np.dot(v, v), 0, 1))
    return float(np.hypot(*(p + t * v - x)))


def arc_min_dist(arc: Arc, c) -> float:
    """Closest approach of an arc to point c: the radial point if its angle is swept, else an
    end point."""
    x = np.array(c, float) - np.array(arc.center_m)
    dc = float(np.hypot(*x))
    if dc > 0:
        phi = math.atan2(x[1], x[0])
        t = (arc.sign * (phi - arc.start_angle_rad)) % (2 * math.pi)
        if t <= arc.sweep_rad or arc.sweep_rad >= 2 * math.pi:
            return abs(dc - arc.radius_m)
    ends = [arc.start_m, arc.end_m]
    return min(math.hypot(e[0] - c[0], e[1] - c[1]) for e in ends) if dc > 0 else arc.radius_m


def angdiff(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def check_path(path: Path, start, goal, zones, *, k: float, min_r: float = 0.0, course=None):
    segs = path.segments
    assert segs
    assert math.dist(segs[0].start_m, start) < TOL
    assert math.dist(segs[-1].end_m, goal) < TOL
    for a, b in itertools.pairwise(segs):
        assert math.dist(a.end_m, b.start_m) < TOL * 10
        assert angdiff(a.course_at(a.length_m), b.course_at(0.0)) < 1e-6  # G1
    for seg in segs:
        for z in zones:
            d = (
                line_min_dist(seg, z.center_m)
                if isinstance(seg, Line)
                else arc_min_dist(seg, z.center_m)
            )
            assert d >= z.safe_radius_m - TOL, (seg, z)
        if isinstance(seg, Arc):
            assert seg.radius_m >= min_r - TOL
            assert 0 < seg.sweep_rad < 2 * math.pi + 1e-9
    if course is not None:
        assert angdiff(segs[0].course_at(0.0), course) < 1e-9
    # SAM threat: r·sweep·(1 + r/R)⁻² on every arc round a site (docs/model.md), nothing else
    sam = 0.0
    for seg in segs:
        for z in zones:  # the zone whose (maybe enlarged) circle the arc runs on, once
            if (
                isinstance(seg, Arc)
                and seg.center_m == z.center_m
                and seg.radius_m == pytest.approx(max(z.safe_radius_m, min_r))
            ):
                if seg.radius_m <= 2 * z.safe_radius_m:
                    sam += seg.length_m / (1 + seg.radius_m / z.range_m) ** 2
                break
    assert path.sam_threat == pytest.approx(sam, rel=1e-9, abs=1e-9)
    assert path.length_m == pytest.approx(math.fsum(s.length_m for s in segs), rel=1e-12)
    expect = path.length_m if k == 0 else k * path.threat + (1 - k) * path.length_m
    assert path.cost == pytest.approx(expect, rel=1e-12)  # k = 0: the length even if threat = ∞
    assert path.waypoints_m[0] == pytest.approx(start)
    assert path.waypoints_m[-1] == pytest.approx(goal)


# --- random fields ---------------------------------------------------------------------------
@st.composite
def fields(draw, max_n: int = 7, overlap: bool = True):
    n = draw(st.integers(1, max_n))
    sams = []
    for i in range(n):
        x = draw(st.floats(5000, 45000))
        y = draw(st.floats(-15000, 15000))
        r = draw(st.floats(1000, 6000))
        sams.append(Sam(f"s{i}", (x, y), r))
    zones = zones_for(sams, 0.1)
    if not overlap:
        for a, b in itertools.combinations(zones, 2):
            assume(math.dist(a.center_m, b.center_m) > a.safe_radius_m + b.safe_radius_m)
    start = (draw(st.floats(-5000, 0)), draw(st.floats(-10000, 10000)))
    goal = (draw(st.floats(50000, 55000)), draw(st.floats(-10000, 10000)))
    for z in zones:
        for p in (start, goal):
            assume(math.dist(p, z.center_m) > z.safe_radius_m + 1.0)
    nr = draw(st.integers(0, 3))
    radars = [
        Radar(
            f"r{j}",
            (draw(st.floats(0, 50000)), draw(st.floats(-20000, 20000))),
            draw(st.floats(3000, 15000)),
        )
        for j in range(nr)
    ]
    for r in radars:  # a leg from a radar has infinite exposure: no finite path starts on one
        for p in (start, goal):
            assume(math.dist(p, r.position_m) > 1.0)
    return zones, radars, start, goal


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    fields(),
    st.sampled_from([0.0, 0.3, 0.7]),
    st.sampled_from(["exact", "paper"]),
    st.sampled_from([0.0, 800.0]),
)
def test_random_fields_clear_continuous_g1(field, k, model, min_r):
    zones, radars, start, goal = field
    s = PlannerSettings(threat_weight=k, threat_model=model)
    try:
        path = plan_path(
            start, goal, zones=zones, radars=radars, settings=s, min_turn_radius_m=min_r
        )
    except NoPathError as err:
        event("no path")
        assert "no path" in str(err) or "within" in str(err)
        return
    event(f"{sum(isinstance(x, Arc) for x in path.segments)} arcs")
    check_path(path, start, goal, zones, k=k, min_r=min_r)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(fields(max_n=6, overlap=False), st.sampled_from([0.0, 0.6]))
def test_random_separate_circles_clear_continuous_g1(field, k):
    zones, radars, start, goal = field
    path = plan_path(
        start,
        goal,
        zones=zones,
        radars=radars,
        settings=PlannerSettings(threat_weight=k),
        min_turn_radius_m=0.0,
    )
    check_path(path, start, goal, zones, k=k)  # separate circles never wall the goal in


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(fields(max_n=5), st.floats(0, 2 * math.pi), st.sampled_from([0.0, 0.5]))
def test_random_fields_dubins_start(field, course, k):
    zones, radars, start, goal = field
    min_r = 600.0
    s = PlannerSettings(threat_weight=k)
    try:
        path = plan_path(
            start,
            goal,
            zones=zones,
            radars=radars,
            settings=s,
            min_turn_radius_m=min_r,
            start_course_rad=course,
        )
    except NoPathError:
        return
    check_path(path, start, goal, zones, k=k, min_r=min_r, course=course)
    first = path.segments[0]
    assert isinstance(first, Arc) or angdiff(first.course_at(0), course) < 1e-9
    if isinstance(first, Arc):
        assert first.radius_m == pytest.approx(min_r)


# --- optimality against a visibility graph over inscribed / circumscribed polygons -----------
def polygon(center, r, n, circumscribed):
    ang = (np.arange(n) + 0.5) * 2 * math.pi / n
    rv = r / math.cos(math.pi / n) if circumscribed else r
    return np.asarray(center)[None, :] + rv * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def visibility_length(start, goal, polys) -> float:
    """Shortest path among convex polygons (may touch, never cross their interiors)."""
    nodes = np.vstack([np.array([start, goal], float), *polys])
    P = nodes[:, None, :]
    D = nodes[None, :, :] - P  # segment i→j direction
    blocked = np.zeros((len(nodes), len(nodes)), bool)
    for poly in polys:
        t0 = np.zeros(blocked.shape)
        t1 = np.ones(blocked.shape)
        for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            e = b - a
            nrm = np.array([e[1], -e[0]]) / np.hypot(*e)  # outward for CCW polygons
            c = nrm @ a - 1e-7  # open half-plane: strictly inside
            num = c - P[..., 0] * nrm[0] - P[..., 1] * nrm[1]  # inside where num > t·den
            den = D[..., 0] * nrm[0] + D[..., 1] * nrm[1]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = num / den
            t0 = np.where(den < 0, np.maximum(t0, t), t0)
            t1 = np.where(den > 0, np.minimum(t1, t), t1)
            t1 = np.where((den == 0) & (num <= 0), -1.0, t1)
        blocked |= t1 - t0 > 1e-12
    L = np.hypot(D[..., 0], D[..., 1])
    L[blocked] = 0
    np.fill_diagonal(L, 0)
    g = sp.csr_array(np.where(blocked, 0, L))
    return float(dijkstra(g, indices=0)[1])


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(fields(max_n=4))
def test_k0_length_is_optimal_within_polygon_bracket(field):
    zones, _, start, goal = field
    s = PlannerSettings(threat_weight=0.0)
    try:
        path = plan_path(start, goal, zones=zones, radars=[], settings=s, min_turn_radius_m=0.0)
    except NoPathError:
        return
    n = 64
    lower = visibility_length(
        start, goal, [polygon(z.center_m, z.safe_radius_m, n, False) for z in zones]
    )
    upper = visibility_length(
        start, goal, [polygon(z.center_m, z.safe_radius_m, n, True) for z in zones]
    )
    assert lower - 1e-6 <= path.length_m <= upper + 1e-6
    assert upper - lower < 0.01 * path.length_m  # the bracket itself is meaningful


def test_single_circle_closed_form():
    z = zones_for([Sam("s", (5000.0, 0.0), 1000.0)], 0.1)
    path = plan_path(
        (0.0, 0.0),
        (10000.0, 0.0),
        zones=z,
        radars=[],
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=0.0,
    )
    r, d = 1100.0, 5000.0
    expect = 2 * math.sqrt(d * d - r * r) + 2 * r * math.asin(r / d)
    assert path.length_m == pytest.approx(expect, rel=1e-12)
    assert [s.kind for s in path.segments] == ["line", "arc", "line"]


# --- the k trade-off -------------------------------------------------------------------------
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(fields(max_n=6))
def test_threat_falls_and_length_rises_with_k(field):
    zones, radars, start, goal = field
    assume(radars)
    prev = None
    for k in (0.0, 0.2, 0.5, 0.8, 0.95):
        graph = TangentGraph(zones, radars, PlannerSettings(threat_weight=k), min_turn_radius_m=0)
        try:
            path = graph.shortest(start, goal)
        except NoPathError:
            return
        if prev is not None:
            assert path.threat <= prev.threat * (1 + 1e-9) + 1e-9
            assert path.length_m >= prev.length_m * (1 - 1e-9) - 1e-9
        prev = path


def test_k_trade_off_changes_the_route():
    zones = zones_for([Sam("s", (10000.0, 0.0), 2000.0)], 0.1)
    radars = [Radar("r", (10000.0, 4000.0), 6000.0)]  # above the circle: the north way is hot
    lengths, threats = [], []
    for k in (0.0, 0.9):
        p = plan_path(
            (0.0, 500.0),
            (20000.0, 500.0),
            zones=zones,
            radars=radars,
            settings=PlannerSettings(threat_weight=k),
            min_turn_radius_m=0.0,
        )
        lengths.append(p.length_m)
        threats.append(p.threat)
        centre_y = [s.point_at(s.length_m / 2)[1] for s in p.segments if isinstance(s, Arc)]
        assert centre_y and (centre_y[0] > 0) == (k == 0.0)  # north when short, south when safe
    assert threats[1] < threats[0] and lengths[1] > lengths[0]


# --- overlapping circles: no arc inside another circle (claim 3) -----------------------------
def test_wall_of_overlapping_circles_goes_round():
    sams = [Sam(f"w{i}", (20000.0, -16000.0 + 4000.0 * i), 2500.0) for i in range(9)]
    zones = zones_for(sams, 0.1)
    path = plan_path(
        (0.0, 0.0),
        (40000.0, 0.0),
        zones=zones,
        radars=[],
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=0.0,
    )
    check_path(path, (0.0, 0.0), (40000.0, 0.0), zones, k=0.0)
    top = max(max(s.start_m[1], s.end_m[1]) for s in path.segments)
    bottom = min(min(s.start_m[1], s.end_m[1]) for s in path.segments)
    assert top > 16000.0 or bottom < -16000.0  # round an end of the wall


def test_walled_in_goal_is_no_path():
    ring = [
        Sam(f"r{i}", (20000.0 + 6000 * math.cos(a), 6000 * math.sin(a)), 2500.0)
        for i, a in enumerate(np.linspace(0, 2 * math.pi, 10, endpoint=False))
    ]
    with pytest.raises(NoPathError, match="no path"):
        plan_path(
            (0.0, 0.0),
            (20000.0, 0.0),
            zones=zones_for(ring, 0.1),
            radars=[],
            settings=PlannerSettings(),
            min_turn_radius_m=0.0,
        )


def test_start_inside_safe_circle_is_no_path():
    z = zones_for([Sam("s", (0.0, 0.0), 1000.0)], 0.1)
    with pytest.raises(NoPathError, match='safe circle of SAM "s"'):
        plan_path(
            (1050.0, 0.0),
            (9000.0, 0.0),
            zones=z,
            radars=[],
            settings=PlannerSettings(),
            min_turn_radius_m=0.0,
        )


# --- turning limits --------------------------------------------------------------------------
def test_small_circle_is_flown_at_the_minimum_radius():
    z = zones_for([Sam("s", (5000.0, 0.0), 200.0)], 0.1)
    path = plan_path(
        (0.0, 0.0),
        (10000.0, 0.0),
        zones=z,
        radars=[],
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=700.0,
    )
    arcs = [s for s in path.segments if isinstance(s, Arc)]
    assert arcs and all(a.radius_m == pytest.approx(700.0) for a in arcs)
    check_path(path, (0.0, 0.0), (10000.0, 0.0), z, k=0.0, min_r=700.0)


def test_enlarged_circle_must_clear_the_others_or_no_arc():
    # two small sites 900 m apart: enlarged to 1000 m each circle runs inside the other
    z = zones_for([Sam("a", (5000.0, 0.0), 100.0), Sam("b", (5900.0, 0.0), 100.0)], 0.0)
    path = plan_path(
        (0.0, 0.0),
        (11000.0, 0.0),
        zones=z,
        radars=[],
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=1000.0,
    )
    check_path(path, (0.0, 0.0), (11000.0, 0.0), z, k=0.0, min_r=1000.0)
    for seg in path.segments:
        if isinstance(seg, Arc):
            for c in ((5000.0, 0.0), (5900.0, 0.0)):
                assert arc_min_dist(seg, c) >= 1000.0 - TOL  # clear of the enlarged circles


def test_goal_inside_start_turn_circle_turns_the_other_way():
    # heading north, goal 300 m west: inside the left (CCW) turn circle of radius 600
    path = plan_path(
        (0.0, 0.0),
        (-300.0, 0.0),
        zones=(),
        radars=[],
        settings=PlannerSettings(),
        min_turn_radius_m=600.0,
        start_course_rad=0.0,
    )
    first = path.segments[0]
    assert isinstance(first, Arc) and first.turn == "right"
    check_path(path, (0.0, 0.0), (-300.0, 0.0), (), k=0.5, min_r=600.0, course=0.0)


def test_start_heading_away_from_goal():
    z = zones_for([Sam("s", (8000.0, 3000.0), 2000.0)], 0.1)
    path = plan_path(
        (0.0, 0.0),
        (16000.0, 0.0),
        zones=z,
        radars=[],
        settings=PlannerSettings(),
        min_turn_radius_m=550.0,
        start_course_rad=math.radians(270.0),
    )
    assert isinstance(path.segments[0], Arc) and path.segments[0].sweep_rad > math.pi / 2
    check_path(path, (0.0, 0.0), (16000.0, 0.0), z, k=0.5, min_r=550.0, course=3 * math.pi / 2)


# --- turning steps ---------------------------------------------------------------------------
@pytest.mark.parametrize("step_deg", [3.0, 10.0, 25.0])
def test_turning_waypoints_step_and_outside(step_deg):
    z = zones_for([Sam("a", (6000.0, 1000.0), 2000.0), Sam("b", (14000.0, -1500.0), 2500.0)], 0.1)
    s = PlannerSettings(threat_weight=0.0, turn_step_deg=step_deg)
    path = plan_path(
        (0.0, 0.0), (20000.0, 500.0), zones=z, radars=[], settings=s, min_turn_radius_m=0.0
    )
    wp = np.array(path.waypoints_m)
    assert np.allclose(wp[0], (0, 0)) and np.allclose(wp[-1], (20000, 500))
    assert np.array_equal(wp, np.array(turning_waypoints(path.segments, math.radians(step_deg))))
    vertices = [
        circumscribed_vertices(a, math.radians(step_deg))
        for a in path.segments
        if isinstance(a, Arc)
    ]
    assert np.allclose(wp[1:-1], np.vstack(vertices), rtol=0, atol=1e-6)
    heading = np.arctan2(np.diff(wp[:, 1]), np.diff(wp[:, 0]))
    turns = [angdiff(a, b) for a, b in itertools.pairwise(heading)]
    assert max(turns) <= math.radians(step_deg) + 1e-9
    n_arcs_steps = sum(
        math.ceil(a.sweep_rad / math.radians(step_deg) - 1e-12)
        for a in path.segments
        if isinstance(a, Arc)
    )
    assert len(wp) == 2 + n_arcs_steps
    for a, b in itertools.pairwise(wp):
        for zz in z:
            assert line_min_dist(Line(tuple(a), tuple(b)), zz.center_m) >= zz.safe_radius_m - TOL


# --- range -----------------------------------------------------------------------------------
def range_field():
    zones = zones_for([Sam("s", (10000.0, 0.0), 2000.0)], 0.1)
    radars = [Radar("r", (10000.0, 3500.0), 9000.0)]
    return zones, radars


def test_range_beyond_shortest_is_no_path():
    zones, radars = range_field()
    with pytest.raises(NoPathError, match="beyond the airframe's range"):
        plan_path(
            (0.0, 500.0),
            (20000.0, 500.0),
            zones=zones,
            radars=radars,
            settings=PlannerSettings(),
            min_turn_radius_m=0.0,
            max_length_m=15000.0,
        )


def test_range_limits_the_cheapest_path():
    zones, radars = range_field()
    s = PlannerSettings(threat_weight=0.9)
    free = plan_path(
        (0.0, 500.0),
        (20000.0, 500.0),
        zones=zones,
        radars=radars,
        settings=s,
        min_turn_radius_m=0.0,
    )
    short = plan_path(
        (0.0, 500.0),
        (20000.0, 500.0),
        zones=zones,
        radars=radars,
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=0.0,
    )
    assert free.length_m > short.length_m + 1.0  # the cheap way is the long way
    limit = 0.5 * (free.length_m + short.length_m)
    capped = plan_path(
        (0.0, 500.0),
        (20000.0, 500.0),
        zones=zones,
        radars=radars,
        settings=s,
        min_turn_radius_m=0.0,
        max_length_m=limit,
    )
    assert capped.length_m <= limit
    assert capped.cost >= free.cost - 1e-9
    check_path(capped, (0.0, 500.0), (20000.0, 500.0), zones, k=0.9)
    # with a cap just above the free path's length the answer is the free path
    loose = plan_path(
        (0.0, 500.0),
        (20000.0, 500.0),
        zones=zones,
        radars=radars,
        settings=s,
        min_turn_radius_m=0.0,
        max_length_m=free.length_m + 1e-3,
    )
    assert loose.cost == pytest.approx(free.cost)


def test_range_constrained_search_matches_dijkstra_when_loose():
    """The label-setting search, run with a cap that does not bind, finds Dijkstra's cost."""
    zones = zones_for(
        [Sam(f"s{i}", (8000.0 * i, 3000.0 * (-1) ** i), 2000.0) for i in range(1, 5)], 0.1
    )
    radars = [Radar("r", (16000.0, 0.0), 8000.0), Radar("q", (30000.0, 5000.0), 6000.0)]
    g = TangentGraph(zones, radars, PlannerSettings(threat_weight=0.6), min_turn_radius_m=0.0)
    best = g.shortest((0.0, 0.0), (42000.0, 0.0))
    q = g.query((0.0, 0.0), [(42000.0, 0.0)], None)
    e = q.edges
    k = g.field.threat_weight
    cost = k * (e.radar + e.sam) + (1 - k) * e.length
    route = range_constrained_route(e.u, e.v, cost, e.length, q.n_nodes, 0, 1, best.length_m + 1.0)
    assert route.edges is not None
    assert float(np.sum(cost[list(route.edges)])) == pytest.approx(best.cost, rel=1e-9)


# --- the graph is reused across queries ------------------------------------------------------
def test_graph_reuse_matches_plan_path():
    zones = zones_for(
        [Sam(f"s{i}", (7000.0 * i, 2500.0 * (-1) ** i), 1800.0) for i in range(1, 6)], 0.1
    )
    radars = [Radar("r", (20000.0, 6000.0), 9000.0)]
    s = PlannerSettings(threat_weight=0.4)
    g = TangentGraph(zones, radars, s, min_turn_radius_m=500.0)
    for goal in [(45000.0, 0.0), (45000.0, 8000.0), (30000.0, -9000.0)]:
        a = g.shortest((0.0, 0.0), goal, start_course_rad=1.0)
        b = plan_path(
            (0.0, 0.0),
            goal,
            zones=zones,
            radars=radars,
            settings=s,
            min_turn_radius_m=500.0,
            start_course_rad=1.0,
        )
        assert a == b
        check_path(a, (0.0, 0.0), goal, zones, k=0.4, min_r=500.0, course=1.0)


def test_zone_record():
    (z,) = zones_for([Sam("s", (1.0, 2.0), 1000.0)], 0.25)
    assert z == Zone("s", (1.0, 2.0), 1000.0, 1250.0)


def test_arc_never_runs_inside_an_overlapping_circle():
    # the short way hugs the big circle's top, where a small circle overlaps it: go round both
    zones = (
        Zone("big", (0.0, 0.0), 5000.0, 5000.0),
        Zone("cap", (0.0, 5200.0), 800.0, 800.0),
        Zone("cup", (0.0, -5100.0), 900.0, 900.0),
    )
    path = plan_path(
        (-20000.0, 0.0),
        (20000.0, 1.0),
        zones=zones,
        radars=[],
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=0.0,
    )
    check_path(path, (-20000.0, 0.0), (20000.0, 1.0), zones, k=0.0)
    assert any(isinstance(s, Arc) and s.center_m == (0.0, 5200.0) for s in path.segments)
    assert not any(isinstance(s, Arc) and s.center_m == (0.0, 0.0) for s in path.segments)
    lower = visibility_length(
        (-20000.0, 0.0),
        (20000.0, 1.0),
        [polygon(z.center_m, z.safe_radius_m, 96, False) for z in zones],
    )
    upper = visibility_length(
        (-20000.0, 0.0),
        (20000.0, 1.0),
        [polygon(z.center_m, z.safe_radius_m, 96, True) for z in zones],
    )
    assert lower - 1e-6 <= path.length_m <= upper + 1e-6


def test_shortest_each_matches_shortest():
    zones = zones_for(
        [Sam(f"s{i}", (7000.0 * i, 2500.0 * (-1) ** i), 1800.0) for i in range(1, 6)], 0.1
    )
    radars = [Radar("r", (20000.0, 6000.0), 9000.0)]
    g = TangentGraph(zones, radars, PlannerSettings(threat_weight=0.4), min_turn_radius_m=500.0)
    goals = [(45000.0, 0.0), (7000.0, -2500.0), (30000.0, -9000.0), (300.0, -200.0)]
    each = g.shortest_each((0.0, 0.0), goals, start_course_rad=2.0, max_length_m=60000.0)
    assert isinstance(each[1], NoPathError)  # inside a safe circle
    for goal, got in zip(goals, each, strict=True):
        try:
            one = g.shortest((0.0, 0.0), goal, start_course_rad=2.0, max_length_m=60000.0)
        except NoPathError as err:
            assert isinstance(got, NoPathError) and str(got) == str(err)
            continue
        assert got == one


def test_range_constrained_search_against_enumeration():
    """Every simple path of a small graph, enumerated: the capped search returns the cheapest
    one within the cap, for several caps."""
    sams = [
        Sam("a", (8000.0, 1500.0), 2000.0),
        Sam("b", (15000.0, -1500.0), 1800.0),
        Sam("c", (12000.0, 5000.0), 1500.0),
    ]
    zones = zones_for(sams, 0.1)
    radars = [Radar("r", (9000.0, 4500.0), 3000.0), Radar("q", (15000.0, -4500.0), 2500.0)]
    g = TangentGraph(zones, radars, PlannerSettings(threat_weight=0.8), min_turn_radius_m=0.0)
    q = g.query((0.0, 0.0), [(23000.0, 0.0)], None)
    e = q.edges
    k = g.field.threat_weight
    cost = k * (e.radar + e.sam) + (1 - k) * e.length
    out: dict[int, list[int]] = {}
    for i, u in enumerate(e.u):
        out.setdefault(int(u), []).append(i)
    found: list[tuple[float, float]] = []

    def walk(node, seen, c, ln):
        if node == 1:
            found.append((c, ln))
            return
        for i in out.get(node, []):
            w = int(e.v[i])
            if w not in seen:
                seen.add(w)
                walk(w, seen, c + cost[i], ln + e.length[i])
                seen.remove(w)

    walk(0, {0}, 0.0, 0.0)
    assert len(found) >= 100
    lengths = sorted(ln for _, ln in found)
    for cap in lengths[:: max(1, len(lengths) // 8)]:
        best = min(c for c, ln in found if ln <= cap + 1e-9)
        route = range_constrained_route(e.u, e.v, cost, e.length, q.n_nodes, 0, 1, cap + 1e-9)
        assert route.edges is not None
        ids = list(route.edges)
        assert float(np.sum(e.length[ids])) <= cap + 1e-6
        assert float(np.sum(cost[ids])) == pytest.approx(best, rel=1e-12)


def test_start_and_goal_on_a_circle_boundary():
    """A start on a safe circle (as after flying part of an arc) may follow that circle."""
    z = zones_for([Sam("s", (0.0, 0.0), 1000.0)], 0.0)
    start = (1000.0 * math.cos(2.5), 1000.0 * math.sin(2.5))
    goal = (1000.0 * math.cos(0.5), 1000.0 * math.sin(0.5))
    path = plan_path(
        start,
        goal,
        zones=z,
        radars=[],
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=0.0,
    )
    check_path(path, start, goal, z, k=0.0)
    assert [s.kind for s in path.segments] == ["arc"]
    assert path.length_m == pytest.approx(2000.0)
    same = plan_path(
        start,
        start,
        zones=z,
        radars=[],
        settings=PlannerSettings(),
        min_turn_radius_m=300.0,
        start_course_rad=1.0,
    )
    assert same.length_m == 0.0 and same.cost == 0.0


def test_weave_between_circles_uses_an_inner_bitangent():
    zones = zones_for(
        [Sam("a", (10000.0, 1200.0), 2000.0), Sam("b", (20000.0, -1200.0), 2000.0)], 0.0
    )
    start, goal = (0.0, 0.0), (30000.0, 0.0)
    path = plan_path(
        start,
        goal,
        zones=zones,
        radars=[],
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=0.0,
    )
    check_path(path, start, goal, zones, k=0.0)
    arcs = [s for s in path.segments if isinstance(s, Arc)]
    assert [a.turn for a in arcs] in (["left", "right"], ["right", "left"])  # an S: inner tangent
    lower = visibility_length(
        start, goal, [polygon(z.center_m, z.safe_radius_m, 128, False) for z in zones]
    )
    upper = visibility_length(
        start, goal, [polygon(z.center_m, z.safe_radius_m, 128, True) for z in zones]
    )
    assert lower - 1e-6 <= path.length_m <= upper + 1e-6


def quad_exposure(path: Path, radars) -> float:
    """Σ over segments and radars of ∫ (R/d)⁴ ds by adaptive quadrature."""
    from scipy.integrate import quad

    total = 0.0
    for seg in path.segments:
        for r in radars:

            def f(s_m, seg=seg, r=r):
                x = seg.point_at(s_m)
                return (r.range_m / math.hypot(x[0] - r.position_m[0], x[1] - r.position_m[1])) ** 4

            total += quad(f, 0.0, seg.length_m, limit=500, epsrel=1e-10, epsabs=0)[0]
    return total


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(fields(max_n=5), st.sampled_from([0.0, 0.5]), st.sampled_from([None, 1.0]))
def test_reported_exact_radar_threat_is_the_integral_along_the_path(field, k, course):
    zones, radars, start, goal = field
    assume(radars)
    try:
        path = plan_path(
            start,
            goal,
            zones=zones,
            radars=radars,
            settings=PlannerSettings(threat_weight=k, threat_model="exact"),
            min_turn_radius_m=500.0,
            start_course_rad=course,
        )
    except NoPathError:
        return
    for r in radars:  # a radar (almost) on the path: the integral diverges, quad cannot judge
        for seg in path.segments:
            dist = line_min_dist if isinstance(seg, Line) else arc_min_dist
            assume(dist(seg, r.position_m) > 10.0)
    assert path.radar_threat == pytest.approx(quad_exposure(path, radars), rel=1e-6)


def test_no_path_names_the_enlarged_circles():
    # small sites 1.5 km apart round the goal: clear at their own size, a wall once enlarged
    ring = [
        Sam(f"r{i}", (20000.0 + 1600 * math.cos(a), 1600 * math.sin(a)), 100.0)
        for i, a in enumerate(np.linspace(0, 2 * math.pi, 8, endpoint=False))
    ]
    zones = zones_for(ring, 0.0)
    path = plan_path(
        (0.0, 0.0),
        (20000.0, 0.0),
        zones=zones,
        radars=[],
        settings=PlannerSettings(),
        min_turn_radius_m=0.0,
    )
    check_path(path, (0.0, 0.0), (20000.0, 0.0), zones, k=0.5)
    with pytest.raises(NoPathError, match="enlarged to the minimum turn radius 900 m"):
        plan_path(
            (0.0, 0.0),
            (20000.0, 0.0),
            zones=zones,
            radars=[],
            settings=PlannerSettings(),
            min_turn_radius_m=900.0,
        )


def test_turning_waypoints_keep_out_of_a_circle_the_arc_passes_closely():
    """The arc squeezes through a 5 m gap; the polygon's bulge (17 m at 10°) would clip the
    other circle, so the steps next to the gap are refined until the polyline is clear."""
    zones = (
        Zone("i", (0.0, 0.0), 4000.0, 4400.0),
        Zone("j", (0.0, 8805.0), 4000.0, 4400.0),
        Zone("under", (0.0, -5000.0), 3000.0, 3300.0),
    )
    start, goal = (-20000.0, 0.0), (20000.0, 0.0)
    path = plan_path(
        start,
        goal,
        zones=zones,
        radars=[],
        settings=PlannerSettings(threat_weight=0.0),
        min_turn_radius_m=0.0,
    )
    check_path(path, start, goal, zones, k=0.0)
    step = math.radians(10.0)
    plain = turning_waypoints(path.segments, step)
    assert path.waypoints_m == turning_waypoints(path.segments, step, clear_of=zones)
    assert len(path.waypoints_m) > len(plain)

    def deepest(wp):
        return max(
            z.safe_radius_m - line_min_dist(Line(a, b), z.center_m)
            for a, b in itertools.pairwise(wp)
            for z in zones
        )

    assert deepest(plain) > 1.0  # the plain polygon clips "j"
    assert deepest(path.waypoints_m) <= 1e-3
    heading = np.arctan2(*np.diff(np.array(path.waypoints_m), axis=0).T[::-1])
    assert max(angdiff(a, b) for a, b in itertools.pairwise(heading)) <= step + 1e-9


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    fields(max_n=6),
    st.lists(st.floats(0, 2 * math.pi) | st.none(), min_size=1, max_size=4),
    st.sampled_from([0.0, 0.5, 1.0]),
)
def test_prepare_changes_no_result(field, courses, k):
    """``TangentGraph.prepare`` (several starts' legs in one pass) returns bit-for-bit what
    the queries return one at a time, for point and Dubins starts alike."""
    zones, radars, start, goal = field
    settings_ = PlannerSettings(threat_weight=k, threat_model="exact")
    starts = [(start[0], start[1] + 700.0 * i) for i in range(len(courses))]
    goals = [goal, (goal[0] + 500.0, goal[1] - 3000.0), starts[0]]
    queries = [(s, c, goals) for s, c in zip(starts, courses, strict=True)]

    def run(prepared: bool) -> list:
        g = TangentGraph(zones, radars, settings_, min_turn_radius_m=400.0)
        if prepared:
            g.prepare(queries)
        return [
            g.shortest_each(s, gs, start_course_rad=c, max_length_m=200000.0)
            for s, c, gs in queries
        ]

    for one, batch in zip(run(False), run(True), strict=True):
        for a, b in zip(one, batch, strict=True):
            if isinstance(a, NoPathError):
                assert isinstance(b, NoPathError) and str(a) == str(b)
            else:
                assert a == b and a.waypoints_m == b.waypoints_m
