"""Vectorised geometry: directed tangents, segment/arc clearance, turning-step polygons."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flightcheck.geometry import (
    Arc,
    Line,
    arc_point_distance,
    arc_step_count,
    arcs_clear,
    circumscribed_vertices,
    directed_tangents,
    points_clear,
    polyline_length_m,
    segment_point_distance,
    segment_points,
    segments_clear,
)

coord = st.floats(-10000, 10000)
radius = st.floats(0, 3000)
sign = st.sampled_from([1.0, -1.0])


@settings(max_examples=200, deadline=None)
@given(coord, coord, radius, sign, coord, coord, radius, sign)
def test_directed_tangent_touches_both_circles_with_the_right_turn(x1, y1, r1, s1, x2, y2, r2, s2):
    c1, c2 = np.array([[x1, y1]]), np.array([[x2, y2]])
    t = directed_tangents(c1, np.array([r1]), np.array([s1]), c2, np.array([r2]), np.array([s2]))
    d = math.hypot(x2 - x1, y2 - y1)
    rho = s1 * r1 - s2 * r2
    h2 = d * d - rho * rho
    point_on_circle = (r1 == 0 or r2 == 0) and h2 > -1e-9 * d * d
    assert bool(t.valid[0]) == ((h2 > 0 or point_on_circle) and d > 0)
    if not t.valid[0] or t.length_m[0] < 1e-3:
        return
    p1, p2 = t.p1_m[0], t.p2_m[0]
    u = (p2 - p1) / np.hypot(*(p2 - p1))
    assert np.hypot(*(p2 - p1)) == pytest.approx(t.length_m[0], rel=1e-9, abs=1e-6)
    for c, r, s, p, a in (
        (c1[0], r1, s1, p1, t.angle1_rad[0]),
        (c2[0], r2, s2, p2, t.angle2_rad[0]),
    ):
        n = p - c
        assert np.hypot(*n) == pytest.approx(r, abs=1e-6)  # on the circle
        if r > 1e-3:
            assert abs(np.dot(n, u)) < 1e-6 * max(1.0, r)  # tangent there
            cross = n[0] * u[1] - n[1] * u[0]
            assert np.sign(cross) == s  # CCW travel has the centre on the left
            assert math.cos(a) * r + c[0] == pytest.approx(p[0], abs=1e-6)
            assert math.sin(a) * r + c[1] == pytest.approx(p[1], abs=1e-6)


def test_four_bitangents_of_a_pair():
    c1, c2 = np.array([0.0, 0.0]), np.array([10000.0, 0.0])
    combos = [(1, 1), (-1, -1), (1, -1), (-1, 1)]
    t = directed_tangents(
        np.tile(c1, (4, 1)),
        np.full(4, 2000.0),
        np.array([a for a, _ in combos], float),
        np.tile(c2, (4, 1)),
        np.full(4, 1000.0),
        np.array([b for _, b in combos], float),
    )
    assert t.valid.all()
    outer = math.sqrt(10000.0**2 - 1000.0**2)
    inner = math.sqrt(10000.0**2 - 3000.0**2)
    assert t.length_m == pytest.approx([outer, outer, inner, inner])
    # overlapping circles: outer tangents only
    t = directed_tangents(
        np.tile(c1, (4, 1)),
        np.full(4, 6000.0),
        np.array([a for a, _ in combos], float),
        np.tile(c2, (4, 1)),
        np.full(4, 5000.0),
        np.array([b for _, b in combos], float),
    )
    assert t.valid.tolist() == [True, True, False, False]


@settings(max_examples=50, deadline=None)
@given(
    coord, coord, coord, coord, st.lists(st.tuples(coord, coord, radius), min_size=1, max_size=6)
)
def test_segment_clearance_matches_dense_sampling(px, py, qx, qy, circles):
    p, q = np.array([[px, py]]), np.array([[qx, qy]])
    c = np.array([[x, y] for x, y, _ in circles])
    r = np.array([rr for _, _, rr in circles])
    dist = segment_point_distance(p, q, c)[0]
    pts = p + np.linspace(0, 1, 20001)[:, None] * (q - p)
    dense = np.min(np.hypot(pts[:, None, 0] - c[None, :, 0], pts[:, None, 1] - c[None, :, 1]), 0)
    L = math.hypot(qx - px, qy - py)
    assert np.all(dist <= dense + 1e-9)
    assert np.all(dense - dist <= L / 20000 + 1e-9)
    clear = segments_clear(p, q, c, r)[0]
    assert clear == bool(np.all(dist >= r - 1e-7))


@settings(max_examples=50, deadline=None)
@given(
    coord,
    coord,
    st.floats(10, 5000),
    st.floats(-7, 7),
    st.floats(0.001, 7.0),
    sign,
    st.lists(st.tuples(coord, coord), min_size=1, max_size=5),
)
def test_arc_distance_matches_dense_sampling(cx, cy, r, a0, sweep, sg, points):
    x = np.array(points)
    d = arc_point_distance(np.array([[cx, cy]]), [r], [a0], [sweep], [sg], x)[0]
    ang = a0 + sg * np.linspace(0, min(sweep, 2 * math.pi), 20001)
    pts = np.stack([cx + r * np.cos(ang), cy + r * np.sin(ang)], axis=1)
    dense = np.min(np.hypot(pts[:, None, 0] - x[None, :, 0], pts[:, None, 1] - x[None, :, 1]), 0)
    assert np.all(d <= dense + 1e-9)
    assert np.all(dense - d <= r * min(sweep, 2 * math.pi) / 20000 + 1e-9)


def test_arcs_and_points_clear():
    # an arc round the origin of radius 1000 from 0 to 90°, a circle of radius 100 at 45°
    c = np.array([[1000 * math.cos(math.pi / 4), 1000 * math.sin(math.pi / 4)]])
    assert not arcs_clear(np.zeros((1, 2)), [1000.0], [0.0], [math.pi / 2], [1.0], c, [100.0])[0]
    assert arcs_clear(np.zeros((1, 2)), [1000.0], [0.0], [math.pi / 2], [-1.0], c, [100.0])[0]
    # touching is allowed
    c2 = np.array([[1100.0, 0.0]])
    assert arcs_clear(np.zeros((1, 2)), [1000.0], [-0.5], [1.0], [1.0], c2, [100.0])[0]
    assert points_clear(
        np.array([[0.0, 0.0], [150.0, 0.0]]), np.zeros((1, 2)), [100.0]
    ).tolist() == [
        False,
        True,
    ]


@pytest.mark.parametrize("sweep_deg", [0.5, 10.0, 37.0, 180.0, 359.0, 720.0])
@pytest.mark.parametrize("step_deg", [5.0, 10.0, 30.0])
def test_circumscribed_vertices(sweep_deg, step_deg):
    arc = Arc((100.0, -50.0), 2000.0, 0.3, math.radians(sweep_deg), "right")
    v = circumscribed_vertices(arc, math.radians(step_deg))
    n = arc_step_count(arc.sweep_rad, math.radians(step_deg))
    assert len(v) == n == max(1, math.ceil(sweep_deg / step_deg - 1e-9))
    theta = arc.sweep_rad / n
    rr = np.hypot(v[:, 0] - 100.0, v[:, 1] + 50.0)
    assert rr == pytest.approx(2000.0 / math.cos(theta / 2))
    # the polyline start → vertices → end follows the tangents: start and end courses kept,
    # each vertex turns by θ, and no chord enters the circle
    poly = np.vstack([arc.start_m, v, arc.end_m])
    heading = np.arctan2(np.diff(poly[:, 1]), np.diff(poly[:, 0]))
    c0 = math.pi / 2 - arc.course_at(0.0)
    c1 = math.pi / 2 - arc.course_at(arc.length_m)
    assert abs((heading[0] - c0 + math.pi) % (2 * math.pi) - math.pi) < 1e-9
    assert abs((heading[-1] - c1 + math.pi) % (2 * math.pi) - math.pi) < 1e-9
    for a, b in itertools.pairwise(heading):
        assert abs((b - a + math.pi) % (2 * math.pi) - math.pi) == pytest.approx(theta)
    d = segment_point_distance(poly[:-1], poly[1:], np.array([[100.0, -50.0]]))[:, 0]
    assert np.all(d >= 2000.0 - 1e-6)


def test_segment_points_and_polyline():
    """n equal chords of an arc of radius r and sweep θ are 2·n·r·sin(θ/2n) long, each within
    the sagitta r·(1 − cos(θ/2n)) of the arc."""
    arc = Arc((0.0, 0.0), 1000.0, 0.0, math.pi, "left")
    pts = segment_points(arc, max_sagitta_m=0.01)
    n = len(pts) - 1
    assert pts[0] == pytest.approx(arc.start_m) and pts[-1] == pytest.approx(arc.end_m)
    half = arc.sweep_rad / (2 * n)
    assert polyline_length_m(pts) == pytest.approx(2 * n * arc.radius_m * math.sin(half), rel=1e-12)
    assert arc.radius_m * (1 - math.cos(half)) <= 0.01
    assert polyline_length_m(pts) == pytest.approx(arc.length_m, rel=1e-5)
    line = Line((0.0, 0.0), (300.0, 400.0))
    assert polyline_length_m(segment_points(line)) == pytest.approx(500.0)
