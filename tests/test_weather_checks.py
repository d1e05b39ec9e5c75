"""The checks in weather, on synthetic traces with closed-form answers: the flight-path turn rate
in a steady wind (a coordinated turn in the air mass, its trochoid over the ground), yaw gusts and
sideslip that do not count, what the window does, and the arrival time on every mission."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flightcheck.airframe import G_MPS2, get_airframe
from flightcheck.checks.common import TOLERANCE
from flightcheck.checks.suite import check_run
from flightcheck.checks.turn import window_rate_rps
from flightcheck.geometry import Line
from flightcheck.plan import MissionPlan, VehiclePlan
from flightcheck.planning.timing import SteadyWind, air_course_rad, air_turn_rate_rps
from flightcheck.planning.vehicles import planning_turn_radius_m
from flightcheck.scenario.model import Mission, Scenario, Target, Vehicle, Wind
from flightcheck.trace import End, EndReason, Trace
from flightcheck.verdict import CheckResult

HZ = 20.0
V = 50.0  # airspeed
AF = get_airframe("c172x")
LIMIT = G_MPS2 * math.tan(math.radians(AF.max_bank_deg)) / V  # derived limit at 50 m/s


def air_turn(
    *,
    rate_rps: float,
    wind: Wind,
    duration_s: float = 60.0,
    airspeed_mps: float = V,
    yaw_wobble_rps: float = 0.0,
    end_s: float | None = None,
) -> Trace:
    """A steady coordinated turn at ``rate_rps`` through the air mass of a steady ``wind``.

    The air-relative velocity turns at a constant rate; over the ground the vehicle flies the
    trochoid V_a(t) + w, integrated exactly. ``yaw_wobble_rps`` swings the nose (heading and
    heading rate) sinusoidally at 0.5 Hz without touching the velocity: yaw gusts and sideslip.
    """
    steady = SteadyWind.blowing_from(speed_mps=wind.speed_mps, from_deg=wind.from_deg)
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / HZ)
    chi0, v, w = 0.3, airspeed_mps, rate_rps
    chi = chi0 + w * t
    va_e, va_n = v * np.sin(chi), v * np.cos(chi)
    vg_e, vg_n = va_e + steady.east_mps, va_n + steady.north_mps
    if w:
        east = v / w * (np.cos(chi0) - np.cos(chi)) + steady.east_mps * t
        north = v / w * (np.sin(chi) - np.sin(chi0)) + steady.north_mps * t
    else:
        east, north = va_e * t + steady.east_mps * t, va_n * t + steady.north_mps * t
    gs = np.hypot(vg_e, vg_n)
    f = 0.5
    wobble = yaw_wobble_rps * np.sin(2 * math.pi * f * t)
    heading = chi - yaw_wobble_rps / (2 * math.pi * f) * (np.cos(2 * math.pi * f * t) - 1.0)
    ground_rate = w * (va_e * vg_e + va_n * vg_n) / gs**2  # the closed form (docs)
    bank = np.arctan(v * w / G_MPS2)
    full = np.ones_like(t)
    return Trace(
        vehicle_id="uav1",
        t_s=t,
        east_m=east,
        north_m=north,
        alt_m=1000.0 * full,
        lat_deg=0.0 * full,
        lon_deg=0.0 * full,
        heading_rad=heading % math.tau,
        course_rad=np.arctan2(vg_e, vg_n) % math.tau,
        bank_rad=bank * full,
        yaw_rate_rps=(w + wobble) * full,
        heading_rate_rps=(w + wobble) * full,
        turn_rate_rps=ground_rate,
        airspeed_mps=v * full,
        groundspeed_mps=gs,
        beta_rad=(chi - heading) * full,
        load_factor=full / math.cos(bank),
        cmd_bank_rad=bank * full,
        cmd_airspeed_mps=v * full,
        cmd_alt_m=1000.0 * full,
        segment=0.0 * full,
        xtrack_m=0.0 * full,
        safe_clearance_m=1e4 * full,
        sam_clearance_m=1e4 * full,
        end=End(EndReason.ARRIVED, float(t[-1]) if end_s is None else end_s),
    )


def setup(
    wind: Wind, *, eta_s: float = 60.0, tolerance_s: float = 5.0, limit_dps: float | None = None
) -> tuple[Scenario, MissionPlan]:
    sc = Scenario(
        name="weather",
        vehicles=(Vehicle("uav1", (0.0, 0.0), turn_rate_limit_dps=limit_dps),),
        targets=(Target("t1", (0.0, 0.0)),),  # the checks judged here do not look at it
        mission=Mission(arrival_tolerance_s=tolerance_s),
        wind=wind,
    )
    vp = VehiclePlan(
        "uav1", "t1", (Line((0.0, 0.0), (1.0, 0.0)),), ((0.0, 0.0), (1.0, 0.0)), 0.0, 0.0, V, eta_s
    )
    return sc, MissionPlan("weather", (vp,), None)


def result(sc: Scenario, plan: MissionPlan, tr: Trace, check: str) -> CheckResult:
    (r,) = [c for c in check_run(sc, plan, [tr]).checks if c.check == check]
    return r


WINDS = [Wind(10.0, d) for d in (0.0, 90.0, 225.0)]


@pytest.mark.parametrize("wind", WINDS, ids=lambda w: f"from{w.from_deg:g}")
def test_a_steady_turn_in_a_steady_wind_is_judged_at_its_air_relative_rate(wind: Wind) -> None:
    sc, plan = setup(wind)
    ok = air_turn(rate_rps=0.95 * LIMIT, wind=wind)
    r = result(sc, plan, ok, "turn_rate")
    assert r.passed
    assert r.value == pytest.approx(math.degrees(0.95 * LIMIT), rel=1e-9)
    assert r.limit == pytest.approx(math.degrees(LIMIT) * (1 + TOLERANCE), rel=1e-9)
    # over the ground the same turn reaches ω·V/(V − w) upwind: 1.19 × the limit, passed
    ground = np.degrees(window_rate_rps(ok.course_rad, ok.t_s, 1.0))
    assert np.max(np.abs(ground)) == pytest.approx(
        math.degrees(0.95 * LIMIT) * V / (V - 10.0), rel=2e-3
    )
    bad = air_turn(rate_rps=1.2 * LIMIT, wind=wind)
    r = result(sc, plan, bad, "turn_rate")
    assert not r.passed and r.value == pytest.approx(math.degrees(1.2 * LIMIT), rel=1e-9)


def test_the_ground_track_of_a_turn_in_wind_has_its_closed_form() -> None:
    """χ̇_g = ω·(V_a·V_g)/|V_g|², between ω·V/(V + w) downwind and ω·V/(V − w) upwind, and a
    full air-relative circle turns the ground track through exactly 360° in 2π/ω."""
    w, period = 10.0, 62.8  # a whole number of samples
    omega = 2 * math.pi / period
    tr = air_turn(rate_rps=omega, wind=Wind(w, 30.0), duration_s=period)
    numeric = np.gradient(np.unwrap(tr.course_rad), tr.t_s)
    inner = slice(2, -2)
    np.testing.assert_allclose(numeric[inner], tr.turn_rate_rps[inner], rtol=2e-3, atol=1e-5)
    assert np.max(tr.turn_rate_rps) == pytest.approx(omega * V / (V - w), rel=1e-3)
    assert np.min(tr.turn_rate_rps) == pytest.approx(omega * V / (V + w), rel=1e-3)
    turned = np.unwrap(tr.course_rad)[-1] - tr.course_rad[0]
    assert turned == pytest.approx(2 * math.pi, rel=1e-9)


def test_the_wind_matters_a_turn_judged_as_if_in_calm_air_fails() -> None:
    """The same trace judged without its steady wind, against a fixed limit: the velocity over
    the ground turns faster upwind (ω·V/(V − w)) than the air-relative velocity, and that would
    be a false alarm. (Against the derived limit g·tanφ/V it would pass either way: that limit
    is one on the lateral acceleration, the same in every frame moving with the steady air.)"""
    wind = Wind(10.0, 90.0)
    tr = air_turn(rate_rps=0.95 * LIMIT, wind=wind)
    sc, plan = setup(wind, limit_dps=math.degrees(LIMIT))
    assert result(sc, plan, tr, "turn_rate").passed
    calm, _ = setup(Wind(), limit_dps=math.degrees(LIMIT))
    assert not result(calm, plan, tr, "turn_rate").passed


def test_yaw_gusts_and_sideslip_do_not_count() -> None:
    """The nose swings at 0.5 Hz with a heading rate of ±3 × the limit (a sideslip of ±1.9 × the
    limit's radians per second) while the velocity turns steadily at 0.9 × the limit: passed,
    and the detail says how far the heading rate went."""
    wind = Wind(8.0, 200.0)
    tr = air_turn(rate_rps=0.9 * LIMIT, wind=wind, yaw_wobble_rps=3.0 * LIMIT)
    assert np.max(np.abs(tr.heading_rate_rps)) > 3.5 * LIMIT
    sc, plan = setup(wind)
    r = result(sc, plan, tr, "turn_rate")
    assert r.passed and r.value == pytest.approx(math.degrees(0.9 * LIMIT), rel=1e-9)
    assert "max heading rate" in r.detail
    ratio = float(r.detail.split("deg/s (")[-1].split(" of the limit")[0])
    assert ratio > 1.5  # the nose, smoothed over 1 s, still well above the limit


def test_a_declared_limit_below_what_is_flown_fails() -> None:
    wind = Wind(10.0, 0.0)
    sc, plan = setup(wind, limit_dps=4.0)
    tr = air_turn(rate_rps=math.radians(5.0), wind=wind)
    r = result(sc, plan, tr, "turn_rate")
    assert not r.passed
    assert r.value == pytest.approx(5.0, rel=1e-9) and r.limit == pytest.approx(4.2)
    assert "above limit for" in r.detail


def test_the_derived_limit_is_at_the_speed_through_the_air() -> None:
    """At 40 m/s through the air and the maximum bank the path turns at g·tanφ/40: within the
    limit, whatever the ground speed in a 15 m/s wind."""
    slow = 40.0
    rate = G_MPS2 * math.tan(math.radians(AF.max_bank_deg)) / slow
    wind = Wind(15.0, 270.0)
    tr = air_turn(rate_rps=rate, wind=wind, airspeed_mps=slow)
    sc, plan = setup(wind)
    assert result(sc, plan, tr, "turn_rate").passed
    assert rate > LIMIT * (1 + TOLERANCE)  # above the limit at 50 m/s: the test can bite


def test_the_window_mean_rate_closed_forms() -> None:
    """A steady rate comes out exactly; a rate A·sin(2πft) comes out as A·sin(2πft)·sinc(πfT);
    a turn of Δχ shorter than the window T reads Δχ/T."""
    t = np.arange(0.0, 30.0 + 1e-9, 1.0 / HZ)
    assert np.allclose(window_rate_rps(0.07 * t, t, 1.0), 0.07, rtol=1e-12)
    for f in (0.25, 0.5, 1.0, 2.0):
        a = 0.1
        angle = -a / (2 * math.pi * f) * np.cos(2 * math.pi * f * t)
        got = window_rate_rps(angle, t, 1.0)
        want = a * np.sin(2 * math.pi * f * t) * np.sinc(f * 1.0)  # np.sinc(x) = sin(πx)/(πx)
        inner = (t >= 0.5) & (t <= t[-1] - 0.5)
        np.testing.assert_allclose(got[inner], want[inner], atol=1e-12)
    step = np.clip((t - 10.0) / 0.5, 0.0, 1.0) * math.radians(10.0)  # 10° in 0.5 s
    assert np.max(window_rate_rps(step, t, 1.0)) == pytest.approx(math.radians(10.0), rel=1e-9)


def test_the_closed_forms_of_the_wind_triangle_in_a_turn() -> None:
    """``air_course_rad`` crabs so that V_a + w runs along the course; ``air_turn_rate_rps`` is the
    air-relative rate of a ground-track curvature κ, κ·V in calm air; the planning radius keeps
    the turn reserve on every course of a steady wind (largest need: downwind)."""
    wind = SteadyWind.blowing_from(speed_mps=10.0, from_deg=40.0)
    for course in np.linspace(0.0, 2 * math.pi, 13):
        chi_a = air_course_rad(course_rad=course, airspeed_mps=V, wind=wind)
        ve, vn = V * math.sin(chi_a) + wind.east_mps, V * math.cos(chi_a) + wind.north_mps
        assert math.atan2(ve, vn) % math.tau == pytest.approx(course % math.tau, abs=1e-12)
        # a trochoid at air rate ω has ground curvature κ = ω·(V_a·V_g)/|V_g|³ here
        omega = 0.05
        kappa = (
            omega * (V * math.sin(chi_a) * ve + V * math.cos(chi_a) * vn) / math.hypot(ve, vn) ** 3
        )
        assert air_turn_rate_rps(
            course_rad=course, curvature_1pm=kappa, airspeed_mps=V, wind=wind
        ) == pytest.approx(omega, rel=1e-12)
    calm = SteadyWind()
    assert air_turn_rate_rps(
        course_rad=1.0, curvature_1pm=1e-3, airspeed_mps=V, wind=calm
    ) == pytest.approx(V * 1e-3, rel=1e-12)
    af = AF
    r = planning_turn_radius_m(af, 10.0)
    assert planning_turn_radius_m(af, 0.0) == af.min_turn_radius_m(af.max_speed_mps)
    v = af.max_speed_mps
    need = max(
        air_turn_rate_rps(
            course_rad=c,
            curvature_1pm=1.0 / r,
            airspeed_mps=v,
            wind=SteadyWind(10.0, 0.3),
        )
        for c in [*np.linspace(0.0, 2 * math.pi, 721), 0.3]  # 0.3: downwind
    )
    capability = min(
        math.radians(af.turn_rate_limit_dps(v)),
        G_MPS2 * math.tan(math.radians(af.max_bank_deg)) / v,
    )
    assert need == pytest.approx((1.0 - af.turn_reserve) * capability, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# the arrival time, on every mission


def test_the_arrival_time_is_held_on_a_mission_without_rendezvous() -> None:
    """paper-fig13 in wind once arrived 100.8 s late and passed: no mission has no ETA now."""
    wind = Wind()
    sc, plan = setup(wind, eta_s=60.0)
    assert not sc.mission.rendezvous
    tr = air_turn(rate_rps=0.0, wind=wind, duration_s=60.0)
    on_time = result(sc, plan, tr, "arrival_time")
    assert on_time.passed and on_time.value == pytest.approx(0.0)
    late = dataclasses.replace(tr, end=End(EndReason.ARRIVED, 160.8))
    r = result(sc, plan, late, "arrival_time")
    assert not r.passed and r.value == pytest.approx(100.8) and r.limit == 5.0
    assert "+100.8 s" in r.detail
    strict, _ = setup(wind, eta_s=60.0, tolerance_s=2.0)  # the scenario's tolerance
    assert not result(strict, plan, dataclasses.replace(tr, end=End(EndReason.ARRIVED, 57.5)),
                      "arrival_time").passed  # fmt: skip
    assert result(strict, plan, dataclasses.replace(tr, end=End(EndReason.ARRIVED, 58.5)),
                  "arrival_time").passed  # fmt: skip
