"""Flights in weather, in JSBSim: trimmed in the steady wind from t = 0, a steady turn in a steady
wind against its closed forms, the turn-rate check biting on real violations calm and in
turbulence, and the time of arrival held in moderate turbulence."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from flightcheck.airframe import G_MPS2, get_airframe
from flightcheck.checks.suite import check_run
from flightcheck.checks.turn import air_velocity_mps, turn_rate_window_s, window_rate_rps
from flightcheck.flight import jsbsim_props as jp
from flightcheck.flight.fdm import InitialCondition, set_wind, trim, wind_ned_mps
from flightcheck.flight.fleet import fly_mission
from flightcheck.flight.vehicle import fly_vehicle
from flightcheck.geometry import Arc, Line, Segment
from flightcheck.plan import MissionPlan, VehiclePlan
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.timing import SteadyWind, air_turn_rate_rps, path_time_s
from flightcheck.planning.vehicles import planning_turn_radius_m
from flightcheck.scenario.load import parse_scenario
from flightcheck.scenario.model import Scenario, SimSettings, Target, Vehicle, Wind
from flightcheck.trace import EndReason, Trace

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
AF = get_airframe("c172x")
V = 50.0


def steady(wind: Wind) -> SteadyWind:
    return SteadyWind.blowing_from(speed_mps=wind.speed_mps, from_deg=wind.from_deg)


def plan_for(
    segments: tuple[Segment, ...],
    wind: Wind,
    *,
    limit_dps: float | None = None,
    limit_turn_rate: bool = True,
) -> tuple[Scenario, MissionPlan]:
    """One vehicle on a hand-made plan at 50 m/s, timed in the wind (so the ETA asks nothing
    more of the start than the plan does)."""
    eta = path_time_s(segments, airspeed_mps=V, wind=steady(wind))
    vp = VehiclePlan("u1", "t1", segments, (segments[0].start_m, segments[-1].end_m), 0, 0, V, eta)
    sc = Scenario(
        name="weather",
        vehicles=(Vehicle("u1", segments[0].start_m, None, 1000.0, turn_rate_limit_dps=limit_dps),),
        targets=(Target("t1", segments[-1].end_m),),
        wind=wind,
        sim=SimSettings(limit_turn_rate=limit_turn_rate),
    )
    return sc, MissionPlan("weather", (vp,), None)


def path_rate_rps(tr: Trace, wind: Wind) -> np.ndarray:
    """The turn-rate check's quantity: the flight path's turn rate against the steady air."""
    ve, vn = air_velocity_mps(tr, steady(wind))
    return window_rate_rps(np.arctan2(ve, vn), tr.t_s, turn_rate_window_s(AF))


# ---------------------------------------------------------------------------------------------
# Trimmed in the steady wind from t = 0


def test_the_trim_moves_with_the_air() -> None:
    """After ``fdm.trim`` the aircraft flies the trimmed airspeed with the wind set, and its
    ground velocity is its air velocity plus the wind (JSBSim's initial-condition wind alone
    would have it felt twice)."""
    wind = Wind(10.0, 30.0)
    north, east = wind_ned_mps(wind)
    ic = InitialCondition(31.25, 32.3, 1000.0, 0.0, math.radians(90.0), V, 0.0, north, east)
    trimmed = trim(AF, ic, 1.0 / 120.0, 0)
    fdm, props = trimmed.fdm, trimmed.props
    assert props.get(jp.TAS_MPS) == pytest.approx(V, abs=0.01)
    assert props.get(jp.WIND_NORTH_MPS) == pytest.approx(north, abs=1e-9)
    assert props.get(jp.WIND_EAST_MPS) == pytest.approx(east, abs=1e-9)
    psi = props.get(jp.HEADING_RAD)
    air = np.array([math.cos(psi), math.sin(psi)]) * V  # (north, east), β ≈ 0 after the trim
    ground = np.array([props.get(jp.V_NORTH_MPS), props.get(jp.V_EAST_MPS)])
    np.testing.assert_allclose(ground - (north, east), air, atol=0.05)
    set_wind(props, wind)
    for _ in range(1200):  # 10 s on the trimmed controls: still trimmed, in the air mass
        fdm.run()
    assert props.get(jp.TAS_MPS) == pytest.approx(V, abs=0.05)
    assert props.get(jp.ALT_M) == pytest.approx(1000.0, abs=0.5)


START_WINDS = [Wind(10.0, d) for d in (0.0, 90.0, 180.0, 270.0)]
LINE = (Line((0.0, 0.0), (2200.0, 0.0)),)
R = 1000.0  # a Dubins start: a right turn from east to south-east and on
ARC = (Arc((0.0, -R), R, math.pi / 2, math.radians(130.0), "right"),)


def _start_excursions(segments: tuple[Segment, ...], wind: Wind) -> tuple[float, float]:
    """Largest airspeed error and flight-path turn-rate error in the first 30 s (the rate
    against what following the plan in this steady wind needs there)."""
    sc, plan = plan_for(segments, wind)
    tr = fly_vehicle(sc, plan, "u1")
    first = tr.t_s <= 30.0
    assert tr.t_s[first][-1] > 29.0
    need = np.zeros(tr.n_samples)
    if isinstance(segments[0], Arc):
        kappa = -segments[0].sign / R
        need = np.array(
            [
                air_turn_rate_rps(
                    course_rad=c, curvature_1pm=kappa, airspeed_mps=V, wind=steady(wind)
                )
                for c in tr.course_rad
            ]
        )
    rate_error = np.abs(path_rate_rps(tr, wind) - need)[first]
    return float(np.max(np.abs(tr.airspeed_mps[first] - V))), float(np.max(rate_error))


@pytest.mark.parametrize("segments", [LINE, ARC], ids=["line", "arc"])
def test_the_first_30_s_in_a_steady_wind_are_as_steady_as_in_calm_air(
    segments: tuple[Segment, ...],
) -> None:
    calm_speed, calm_rate = _start_excursions(segments, Wind())
    assert calm_speed < 0.5 and calm_rate < math.radians(0.5)
    for wind in START_WINDS:
        speed, rate = _start_excursions(segments, wind)
        assert speed <= calm_speed + 0.5, wind
        assert math.degrees(rate) <= math.degrees(calm_rate) + 0.5, wind


def test_a_steady_coordinated_turn_in_a_steady_wind_has_its_closed_forms() -> None:
    """Trimmed in a 25° turn at 50 m/s in a 10 m/s wind and left alone for one turn: the flight
    path turns against the steady air at g·tanφ/V; over the ground it turns between
    ω·V/(V + w) downwind and ω·V/(V − w) upwind, and 360° when the air-relative path has."""
    wind = Wind(10.0, 300.0)
    north, east = wind_ned_mps(wind)
    phi = math.radians(25.0)
    ic = InitialCondition(31.25, 32.3, 1000.0, 0.0, 0.0, V, phi, north, east)
    trimmed = trim(AF, ic, 1.0 / 120.0, 0)
    fdm, props = trimmed.fdm, trimmed.props
    set_wind(props, wind)
    omega = G_MPS2 * math.tan(phi) / V
    t, course, gs, bank, tas = [], [], [], [], []
    for k in range(int(2 * math.pi / omega * 120) + 240):
        if k % 6 == 0:
            vn, ve = props.get(jp.V_NORTH_MPS), props.get(jp.V_EAST_MPS)
            t.append(fdm.get_sim_time())
            course.append(math.atan2(ve, vn))
            gs.append(math.hypot(vn, ve))
            bank.append(props.get(jp.BANK_RAD))
            tas.append(props.get(jp.TAS_MPS))
        fdm.run()
    t_s, course_rad, gs_mps = np.array(t), np.array(course), np.array(gs)
    ve, vn = gs_mps * np.sin(course_rad) - steady(wind).east_mps, gs_mps * np.cos(course_rad)
    vn -= steady(wind).north_mps
    air = np.unwrap(np.arctan2(ve, vn))
    rate = window_rate_rps(air, t_s, 2.0)
    inner = (t_s > 2.0) & (t_s < t_s[-1] - 2.0)
    # the bank and airspeed drift a little (JSBSim's α̇ is that of the ground velocity: in a
    # wind turning in the body axes it is not zero), so the closed form is taken per sample
    want = G_MPS2 * np.tan(np.array(bank)) / np.array(tas)
    np.testing.assert_allclose(rate[inner], want[inner], rtol=0.03)
    assert float(np.mean(rate[inner])) == pytest.approx(omega, rel=0.02)
    ground = window_rate_rps(course_rad, t_s, 2.0)[inner]
    assert float(np.max(ground)) == pytest.approx(omega * V / (V - 10.0), rel=0.04)
    assert float(np.min(ground)) == pytest.approx(omega * V / (V + 10.0), rel=0.04)
    full = int(np.argmax(air - air[0] >= 2 * math.pi))  # the air-relative path closes 360°
    assert full > 0
    assert np.unwrap(course_rad)[full] - course_rad[0] == pytest.approx(2 * math.pi, abs=0.02)


# ---------------------------------------------------------------------------------------------
# The check bites on what the limit forbids, calm and in turbulence

TIGHT = (
    Line((0.0, 0.0), (500.0, 0.0)),
    Arc((500.0, -500.0), 500.0, math.pi / 2, math.pi, "right"),  # V/R = 5.73 °/s at 50 m/s
    Line((500.0, -1000.0), (0.0, -1000.0)),
)


@pytest.mark.slow
@pytest.mark.parametrize("turbulence", ["none", "moderate"])
def test_a_planned_arc_tighter_than_the_limit_fails(turbulence: str) -> None:
    """A 500 m arc at 50 m/s (5.73 °/s) for a vehicle declared at 5 °/s, flown with the limiter
    lifted: the flight path turns at about 5.7 °/s and ``turn_rate`` fails, calm and in a 10 m/s
    wind with moderate turbulence."""
    wind = Wind(10.0, 45.0, turbulence, 3)  # type: ignore[arg-type]
    sc, plan = plan_for(TIGHT, wind, limit_dps=5.0, limit_turn_rate=False)
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.ARRIVED
    (rate,) = [c for c in check_run(sc, plan, (tr,)).checks if c.check == "turn_rate"]
    assert not rate.passed and rate.limit == pytest.approx(5.25)
    assert rate.value > 5.4


@pytest.mark.slow
def test_the_limiter_holds_the_limit_and_the_track_runs_wide() -> None:
    """The same arc with the limiter: the autopilot turns at the limit, not beyond; what the
    limit does not allow is not flown (the track runs wide of the arc, and tracking says so)."""
    sc, plan = plan_for(TIGHT, Wind(), limit_dps=5.0)
    tr = fly_vehicle(sc, plan, "u1")
    verdict = check_run(sc, plan, (tr,))
    (rate,) = [c for c in verdict.checks if c.check == "turn_rate"]
    assert rate.passed and rate.value > 4.8  # at the limit, not above it
    (track,) = [c for c in verdict.checks if c.check == "tracking"]
    assert not track.passed


@pytest.mark.slow
def test_a_declared_limit_below_the_flown_turn_fails_and_above_passes() -> None:
    """The same flown turn (limiter lifted, 25° of bank on a 547 m arc: 5.24 °/s) judged against
    declared limits either side of it."""
    radius = V**2 / (G_MPS2 * math.tan(math.radians(25.0)))
    arc = Arc((0.0, radius), radius, -math.pi / 2, 2.0, "left")
    out = arc.course_at(arc.length_m)
    exit_leg = Line(
        arc.end_m, (arc.end_m[0] + 600 * math.sin(out), arc.end_m[1] + 600 * math.cos(out))
    )
    segs = (Line((-800.0, 0.0), (0.0, 0.0)), arc, exit_leg)
    sc, plan = plan_for(segs, Wind(), limit_turn_rate=False)
    tr = fly_vehicle(sc, plan, "u1")
    flown = math.degrees(G_MPS2 * math.tan(math.radians(25.0)) / V)
    for declared, passes in ((flown * 0.9, False), (flown * 1.1, True)):
        vehicle = dataclasses.replace(sc.vehicles[0], turn_rate_limit_dps=declared)
        judged = dataclasses.replace(sc, vehicles=(vehicle,))
        (rate,) = [c for c in check_run(judged, plan, (tr,)).checks if c.check == "turn_rate"]
        assert rate.passed is passes, (declared, rate.detail)
        assert (
            flown * 0.98 < rate.value < flown * 1.08
        )  # the steady turn, and the roll-in's overshoot


# ---------------------------------------------------------------------------------------------
# Time of arrival in turbulence


@pytest.mark.slow
def test_time_of_arrival_holds_in_moderate_turbulence() -> None:
    """paper-fig14 (the c172x) in 10 m/s from the east (a headwind), moderate turbulence, the seed
    of the hardest case of bench_verdicts: every arrival within 3 s of the ETA, the rendezvous
    within 3 s, and every check passes."""
    text = (SCENARIOS / "paper-fig14-c172x.toml").read_text()
    text += '\n[wind]\nspeed_mps = 10.0\nfrom_deg = 90.0\nturbulence = "moderate"\nseed = 5\n'
    sc = parse_scenario(text, "fig14-moderate")
    plan = plan_mission(sc)
    traces = fly_mission(sc, plan)
    arrivals = []
    for tr in traces:
        assert tr.end.reason is EndReason.ARRIVED, tr.end
        assert abs(tr.end.t_s - plan.vehicle(tr.vehicle_id).eta_s) <= 3.0
        arrivals.append(tr.end.t_s)
    assert max(arrivals) - min(arrivals) <= 3.0
    verdict = check_run(sc, plan, traces)
    assert verdict.passed, [c.detail for c in verdict.checks if not c.passed]


@pytest.mark.slow
def test_a_replan_keeps_the_eta_and_rolls_into_its_first_turn() -> None:
    """A pop-up on a mission without rendezvous: the re-plan keeps the vehicle's ETA (it flies
    to it, rendezvous or not) and starts a roll-in ahead on its present course, so its first turn
    is rolled into like a planned arc — within the planning share of the bank, not at the limit."""
    text = (SCENARIOS / "direct-line.toml").read_text()
    text += (
        '\n[[popup]]\nid = "pop1"\nposition_m = [9000.0, 2250.0]\nrange_m = 1500.0\nt_s = 30.0\n'
    )
    sc = parse_scenario(text, "popup")
    assert not sc.mission.rendezvous
    plan = plan_mission(sc)
    (tr,) = fly_mission(sc, plan)
    (replan,) = [e for e in tr.events if e.kind == "replan"]
    assert f"eta {plan.vehicles[0].eta_s:.1f} s" in replan.detail
    verdict = check_run(sc, plan, (tr,))
    assert verdict.passed, [c.detail for c in verdict.checks if not c.passed]
    # the re-planned arcs' bank at the plan speed is 16.7°; begun wings level on the arc the
    # recapture took 25.9° (30° for a vehicle at its top speed)
    after = tr.t_s > 30.0
    radius = planning_turn_radius_m(AF)
    planned = math.degrees(math.atan(plan.vehicles[0].speed_mps ** 2 / (G_MPS2 * radius)))
    assert np.degrees(np.max(np.abs(tr.bank_rad[after]))) < planned + 3.0
