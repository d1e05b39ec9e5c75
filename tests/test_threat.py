"""Radar exposure (3-point rule and exact integrals) and SAM threat, against quadrature."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from flightcheck.planning.threat import radar_exposure_arcs, radar_exposure_lines, sam_threat_arcs


def quad_line(p, q, radar, R):
    p, q, radar = map(np.asarray, (p, q, radar))
    L = float(np.hypot(*(q - p)))

    def f(s):
        x = p + (q - p) * s / L
        return (R / np.hypot(*(x - radar))) ** 4

    # the peak sits at the foot of the perpendicular: give quad that point
    u = (q - p) / L
    s0 = float(np.dot(radar - p, u))
    pts = [s0] if 0 < s0 < L else None
    val, _ = quad(f, 0, L, points=pts, limit=400, epsabs=0, epsrel=1e-12)
    return val


def quad_arc(c, r, a0, sweep, sign, radar, R):
    c, radar = np.asarray(c, float), np.asarray(radar, float)

    def f(t):
        a = a0 + sign * t
        x = c + r * np.array([math.cos(a), math.sin(a)])
        return r * (R / np.hypot(*(x - radar))) ** 4

    val, _ = quad(f, 0, sweep, limit=400, epsabs=0, epsrel=1e-12)
    return val


coord = st.floats(-20000, 20000)


@settings(max_examples=60, deadline=None)
@given(coord, coord, coord, coord, coord, coord, st.floats(1000, 30000))
def test_exact_line_matches_quadrature(px, py, qx, qy, rx, ry, R):
    p, q, radar = (px, py), (qx, qy), (rx, ry)
    L = math.hypot(qx - px, qy - py)
    h = abs((qx - px) * (ry - py) - (qy - py) * (rx - px)) / max(L, 1e-300)
    if L < 1.0 or min(h, math.hypot(rx - px, ry - py), math.hypot(rx - qx, ry - qy)) < 10.0:
        return  # a radar on the leg: the integral diverges (not a quadrature case)
    got = radar_exposure_lines(np.array([p]), np.array([q]), np.array([radar]), [R], model="exact")
    assert got[0] == pytest.approx(quad_line(p, q, radar, R), rel=1e-8)


def test_exact_line_far_radar_and_on_axis():
    # radar on the extension of the leg: h = 0, ∫ R⁴/s⁴ = R⁴/3·(1/a³ − 1/b³)
    got = radar_exposure_lines(
        np.array([[1000.0, 0.0]]),
        np.array([[3000.0, 0.0]]),
        np.zeros((1, 2)),
        [5000.0],
        model="exact",
    )
    assert got[0] == pytest.approx(5000.0**4 / 3 * (1 / 1000.0**3 - 1 / 3000.0**3), rel=1e-12)
    # radar on the leg itself: infinite exposure
    got = radar_exposure_lines(
        np.array([[-1000.0, 0.0]]),
        np.array([[3000.0, 0.0]]),
        np.zeros((1, 2)),
        [5000.0],
        model="exact",
    )
    assert math.isinf(got[0])


@pytest.mark.parametrize("h_m", [2.2e-313, 1e-200, 1e-120, 0.0])
def test_a_leg_a_hair_off_a_radar_passes_over_it(h_m: float) -> None:
    """A leg passing so close that h² underflows (hypothesis found h = 2.2e-313) is over the
    radar: infinite exposure, never NaN; from the other side too."""
    for y in (h_m, -h_m):
        got = radar_exposure_lines(
            np.array([[-1.0, y]]), np.array([[5.0, y]]), np.zeros((1, 2)), [1000.0], model="exact"
        )
        assert math.isinf(got[0]) and got[0] > 0
    # 1e-90 m off: huge but finite, ∫ R⁴/(s² + h²)² ds over both sides of the foot point, the
    # leg ≫ h: π·R⁴/(2h³)
    got = radar_exposure_lines(
        np.array([[-1.0, 1e-90]]),
        np.array([[5.0, 1e-90]]),
        np.zeros((1, 2)),
        [1000.0],
        model="exact",
    )
    assert got[0] == pytest.approx(math.pi * 1000.0**4 / (2 * 1e-270), rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    coord,
    coord,
    st.floats(300, 10000),
    st.floats(-7, 7),
    st.floats(0.01, 6.2),
    st.sampled_from([1.0, -1.0]),
    coord,
    coord,
    st.floats(1000, 30000),
)
def test_exact_arc_matches_quadrature(cx, cy, r, a0, sweep, sign, rx, ry, R):
    dist_to_circle = abs(math.hypot(rx - cx, ry - cy) - r)
    if dist_to_circle < 0.02 * r:
        return  # radar (almost) on the circle: near-singular, see the dedicated test
    got = radar_exposure_arcs(
        np.array([[cx, cy]]),
        [r],
        [a0],
        [sweep],
        [sign],
        np.array([[rx, ry]]),
        [R],
        model="exact",
        turn_step_rad=0.1,
    )
    assert got[0] == pytest.approx(quad_arc((cx, cy), r, a0, sweep, sign, (rx, ry), R), rel=1e-7)


def test_exact_arc_near_circle_and_centre():
    c, r, R = (0.0, 0.0), 4000.0, 10000.0
    for radar in [(4050.0, 0.0), (3950.0, 0.0), (0.0, 0.0), (4000.0 * 0.7071, -4000.0 * 0.7071)]:
        for a0, sweep, sign in [(-0.3, 0.6, 1.0), (0.5, 2.0, 1.0), (1.0, 4.0, -1.0)]:
            if radar == (4000.0 * 0.7071, -4000.0 * 0.7071):
                a0, sweep, sign = 0.2, 1.0, 1.0  # close to the circle, arc away from it
            got = radar_exposure_arcs(
                np.array([c]),
                [r],
                [a0],
                [sweep],
                [sign],
                np.array([radar]),
                [R],
                model="exact",
                turn_step_rad=0.1,
            )
            assert got[0] == pytest.approx(quad_arc(c, r, a0, sweep, sign, radar, R), rel=1e-6)
    # radar at the centre: (R/r)⁴ · length
    got = radar_exposure_arcs(
        np.array([c]),
        [r],
        [0.3],
        [1.5],
        [1.0],
        np.array([c]),
        [R],
        model="exact",
        turn_step_rad=0.1,
    )
    assert got[0] == pytest.approx((R / r) ** 4 * r * 1.5, rel=1e-12)


def test_paper_rule_is_off_near_a_leg_and_agrees_far_away():
    p, q = np.array([[0.0, 0.0]]), np.array([[10000.0, 0.0]])
    near = np.array([[5000.0 + 10000 / 3, 300.0]])  # abreast of none of the three points
    exact = radar_exposure_lines(p, q, near, [8000.0], model="exact")[0]
    paper = radar_exposure_lines(p, q, near, [8000.0], model="paper")[0]
    assert exact > 2 * paper or paper > 2 * exact
    near = np.array([[5000.0, 100.0]])  # right beside the middle point
    exact = radar_exposure_lines(p, q, near, [8000.0], model="exact")[0]
    paper = radar_exposure_lines(p, q, near, [8000.0], model="paper")[0]
    assert paper > 2 * exact
    far = np.array([[5000.0, 80000.0]])
    exact = radar_exposure_lines(p, q, far, [8000.0], model="exact")[0]
    paper = radar_exposure_lines(p, q, far, [8000.0], model="paper")[0]
    assert paper == pytest.approx(exact, rel=1e-3)

    # arcs: the rule per turning step agrees far away, and is off near the arc
    def arc(radar, model):
        return radar_exposure_arcs(
            np.zeros((1, 2)),
            [5000.0],
            [0.0],
            [1.2],
            [1.0],
            np.array([radar]),
            [8000.0],
            model=model,
            turn_step_rad=math.radians(10),
        )[0]

    far_radar = (0.0, 60000.0)
    assert arc(far_radar, "paper") == pytest.approx(arc(far_radar, "exact"), rel=1e-3)
    near_radar = (5020.0 * math.cos(0.3), 5020.0 * math.sin(0.3))
    e, pp = arc(near_radar, "exact"), arc(near_radar, "paper")
    assert e > 2 * pp


def test_exposure_is_vectorised_and_additive():
    rng = np.random.default_rng(3)
    p = rng.uniform(-5000, 5000, (7, 2))
    q = rng.uniform(-5000, 5000, (7, 2))
    radars = rng.uniform(-20000, 20000, (4, 2)) + 30000
    R = rng.uniform(5000, 15000, 4)
    both = radar_exposure_lines(p, q, radars, R, model="exact")
    one_by_one = [
        sum(
            radar_exposure_lines(
                p[i : i + 1], q[i : i + 1], radars[j : j + 1], R[j : j + 1], model="exact"
            )[0]
            for j in range(4)
        )
        for i in range(7)
    ]
    assert both == pytest.approx(one_by_one, rel=1e-12)
    # splitting a leg in two adds up (exact model)
    mid = 0.37 * p + 0.63 * q
    halves = radar_exposure_lines(p, mid, radars, R, model="exact") + radar_exposure_lines(
        mid, q, radars, R, model="exact"
    )
    assert halves == pytest.approx(both, rel=1e-9)


def test_sam_threat_form():
    # an arc round its own site on the safe circle: r·sweep·(1 + r/R)⁻²
    got = sam_threat_arcs(
        np.array([4400.0]), np.array([1.0]), np.array([4000.0]), np.array([4400.0])
    )
    assert got[0] == pytest.approx(4400.0 / 2.1**2)
    # beyond the diameter D: no threat; a circle that is no SAM's: none either
    assert sam_threat_arcs([9000.0], [1.0], [4000.0], [4400.0])[0] == 0.0
    assert sam_threat_arcs([500.0], [1.0], [0.0], [0.0])[0] == 0.0


@pytest.mark.parametrize("delta_m", [-30.0, -0.5, 1e-3, 0.5, 30.0])
@pytest.mark.parametrize("psi", [-0.5, 0.4, 1.7])
def test_exact_arc_radar_close_to_the_circle(delta_m, psi):
    """Near the circle the closed form cancels; the series in tan(φ/2) takes over."""
    r, R = 5000.0, 8000.0
    radar = ((r + delta_m) * math.cos(psi), (r + delta_m) * math.sin(psi))
    got = radar_exposure_arcs(
        np.zeros((1, 2)),
        [r],
        [0.0],
        [1.0],
        [1.0],
        np.array([radar]),
        [R],
        model="exact",
        turn_step_rad=0.1,
    )[0]

    # substitute t = ψ + (|δ|/r)·tan u: smooth in u even for a razor-sharp peak at t = ψ
    w = abs(delta_m) / r

    def f(u):
        t = psi + w * math.tan(u)
        d = math.hypot(r * math.cos(t) - radar[0], r * math.sin(t) - radar[1])
        return r * (R / d) ** 4 * w / math.cos(u) ** 2

    lo, hi = math.atan((0.0 - psi) / w), math.atan((1.0 - psi) / w)
    cuts = [lo, 0.0, hi] if lo < 0 < hi else [lo, hi]
    ref = sum(
        quad(f, a, b, limit=1000, epsabs=0, epsrel=1e-10)[0] for a, b in itertools.pairwise(cuts)
    )
    assert got == pytest.approx(ref, rel=1e-7)
