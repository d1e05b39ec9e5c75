"""The checks on synthetic traces with closed-form answers: each passes and fails as it should."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from flightcheck.checks.common import TOLERANCE
from flightcheck.checks.suite import check_run
from flightcheck.geometry import Line
from flightcheck.plan import MissionPlan, VehiclePlan
from flightcheck.scenario.airframes import vehicle_airframe
from flightcheck.scenario.model import (
    Mission,
    PlannerSettings,
    Popup,
    Sam,
    Scenario,
    Target,
    Vehicle,
)
from flightcheck.trace import END_UNKNOWN, End, EndReason, Event, Trace
from flightcheck.verdict import CheckResult, Verdict, verdict_from_dict, verdict_to_dict

G = 9.80665
HZ = 20.0


def make_trace(
    vid: str,
    *,
    duration_s: float,
    speed_mps: float = 50.0,
    start_m: tuple[float, float] = (0.0, 0.0),
    course0_rad: float = math.pi / 2,
    rate_rps: float | np.ndarray = 0.0,
    xtrack_m: float | np.ndarray = 0.0,
    end: End | None = None,
    events: tuple[Event, ...] = (),
    hz: float = HZ,
) -> Trace:
    """A coordinated, level, calm-air flight at constant speed with the given turn rate."""
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / hz)
    n = t.shape[0]
    rate = np.broadcast_to(np.asarray(rate_rps, dtype=float), (n,)).copy()
    course = course0_rad + np.concatenate(([0.0], np.cumsum(rate[:-1]) / hz))
    east = start_m[0] + np.concatenate(([0.0], np.cumsum(speed_mps * np.sin(course[:-1]) / hz)))
    north = start_m[1] + np.concatenate(([0.0], np.cumsum(speed_mps * np.cos(course[:-1]) / hz)))
    full = np.full(n, 1.0)
    return Trace(
        vehicle_id=vid,
        t_s=t,
        east_m=east,
        north_m=north,
        alt_m=1000.0 * full,
        lat_deg=0.0 * full,
        lon_deg=0.0 * full,
        heading_rad=course,
        course_rad=course,
        bank_rad=np.arctan(speed_mps * rate / G),
        yaw_rate_rps=rate.copy(),
        heading_rate_rps=rate.copy(),
        turn_rate_rps=rate.copy(),
        airspeed_mps=speed_mps * full,
        groundspeed_mps=speed_mps * full,
        beta_rad=0.0 * full,
        load_factor=1.0 / np.cos(np.arctan(speed_mps * rate / G)),
        cmd_bank_rad=0.0 * full,
        cmd_airspeed_mps=speed_mps * full,
        cmd_alt_m=1000.0 * full,
        segment=0.0 * full,
        xtrack_m=np.broadcast_to(np.asarray(xtrack_m, dtype=float), (n,)).copy(),
        safe_clearance_m=1e4 * full,
        sam_clearance_m=1e4 * full,
        events=events,
        end=end if end is not None else End(EndReason.ARRIVED, float(t[-1])),
    )


def scenario_for(
    *,
    sams: tuple[Sam, ...] = (),
    popups: tuple[Popup, ...] = (),
    vehicles: tuple[Vehicle, ...] = (Vehicle("uav1", (0.0, 0.0)),),
    targets: tuple[Target, ...] = (Target("t1", (5000.0, 0.0)),),
    mission: Mission | None = None,
    margin: float = 0.2,
) -> Scenario:
    return Scenario(
        name="synthetic",
        planner=PlannerSettings(safety_margin=margin),
        sams=sams,
        popups=popups,
        vehicles=vehicles,
        targets=targets,
        mission=mission or Mission(),
    )


def plan_for(
    sc: Scenario, eta_s: dict[str, float] | None = None, speed_mps: float = 50.0
) -> MissionPlan:
    vps = []
    for v in sc.vehicles:
        goal = sc.targets[0].position_m
        vps.append(
            VehiclePlan(
                vehicle_id=v.id,
                target_id=sc.targets[0].id,
                segments=(Line(v.position_m, goal),),
                waypoints_m=(v.position_m, goal),
                threat=0.0,
                cost=0.0,
                speed_mps=speed_mps,
                eta_s=(eta_s or {}).get(v.id, 100.0),
            )
        )
    return MissionPlan(sc.name, tuple(vps), rendezvous_time_s=None)


def result(v: Verdict, check: str, vehicle: str | None = "uav1") -> CheckResult:
    (r,) = [c for c in v.checks if c.check == check and c.vehicle == vehicle]
    return r


# ---------------------------------------------------------------------------------------------
# straight, on-track, arrived: everything passes


def test_straight_run_passes_everything() -> None:
    sc = scenario_for()
    tr = make_trace("uav1", duration_s=100.0)  # 5000 m east, exactly onto the target
    v = check_run(sc, plan_for(sc), [tr])
    assert v.passed and v.failing == ()
    assert {c.check for c in v.checks} == {
        "turn_rate",
        "bank",
        "nfz_clearance",
        "tracking",
        "arrival",
        "envelope",
        "arrival_time",
    }
    assert result(v, "arrival").value == pytest.approx(0.0, abs=1e-6)


# ---------------------------------------------------------------------------------------------
# turn rate and bank


def test_turn_rate_closed_form_steady_turn() -> None:
    sc = scenario_for()
    af = vehicle_airframe(sc, sc.vehicles[0])
    v_mps = 50.0
    limit = G * math.tan(math.radians(af.max_bank_deg)) / v_mps  # derived limit at 50 m/s
    ok = make_trace("uav1", duration_s=60.0, speed_mps=v_mps, rate_rps=0.95 * limit)
    r = result(check_run(sc, plan_for(sc), [ok]), "turn_rate")
    assert r.passed
    assert r.value == pytest.approx(math.degrees(0.95 * limit), rel=1e-9)
    assert r.limit == pytest.approx(math.degrees(limit) * (1 + TOLERANCE), rel=1e-9)

    bad = make_trace("uav1", duration_s=60.0, speed_mps=v_mps, rate_rps=1.2 * limit)
    r = result(check_run(sc, plan_for(sc), [bad]), "turn_rate")
    assert not r.passed
    assert r.value == pytest.approx(math.degrees(1.2 * limit), rel=1e-9)
    assert "above limit for 60.0 s" in r.detail and "first at t=0.0 s" in r.detail


def test_turn_rate_limit_is_per_sample_airspeed() -> None:
    """At 40 m/s and the maximum bank the vehicle turns at g·tanφ/40: within its limit there,
    although above the limit evaluated at a faster planned speed."""
    sc = scenario_for()
    af = vehicle_airframe(sc, sc.vehicles[0])
    slow = 40.0
    rate = G * math.tan(math.radians(af.max_bank_deg)) / slow
    tr = make_trace("uav1", duration_s=30.0, speed_mps=slow, rate_rps=rate)
    v = check_run(sc, plan_for(sc, speed_mps=55.0), [tr])
    assert result(v, "turn_rate").passed
    assert rate > af.turn_rate_limit_dps(55.0) * math.pi / 180 * (1 + TOLERANCE)


def test_turn_rate_vehicle_override_bites() -> None:
    veh = (Vehicle("uav1", (0.0, 0.0), turn_rate_limit_dps=5.0),)
    sc = scenario_for(vehicles=veh)
    tr = make_trace("uav1", duration_s=30.0, rate_rps=math.radians(6.0))
    r = result(check_run(sc, plan_for(sc), [tr]), "turn_rate")
    assert not r.passed and r.limit == pytest.approx(5.0 * (1 + TOLERANCE))
    assert r.value == pytest.approx(6.0)


def test_short_spike_is_smoothed_but_sustained_turn_is_not() -> None:
    sc = scenario_for()
    af = vehicle_airframe(sc, sc.vehicles[0])
    lim = G * math.tan(math.radians(af.max_bank_deg)) / 50.0
    rate = np.zeros(int(30 * HZ) + 1)
    rate[200:202] = 3.0 * lim  # 0.1 s of nose jitter: averages to 0.3 × limit over 1 s
    tr = make_trace("uav1", duration_s=30.0, rate_rps=rate)
    assert result(check_run(sc, plan_for(sc), [tr]), "turn_rate").passed
    rate[200:260] = 1.5 * lim  # 3 s turn above the limit
    tr = make_trace("uav1", duration_s=30.0, rate_rps=rate)
    r = result(check_run(sc, plan_for(sc), [tr]), "turn_rate")
    assert not r.passed and r.value == pytest.approx(math.degrees(1.5 * lim))


def test_airframes_as_flown_replace_the_cards() -> None:
    """A review judges against the card the run had (recorded in the log), not today's."""
    sc = scenario_for()
    af = vehicle_airframe(sc, sc.vehicles[0])
    tr = make_trace("uav1", duration_s=20.0, rate_rps=G * math.tan(math.radians(20.0)) / 50.0)
    assert result(check_run(sc, plan_for(sc), [tr]), "bank").passed
    strict = dataclasses.replace(af, max_bank_deg=15.0)
    v = check_run(sc, plan_for(sc), [tr], airframes={"uav1": strict})
    assert not result(v, "bank").passed and result(v, "bank").limit == pytest.approx(15.75)


def test_bank_limit() -> None:
    sc = scenario_for()
    af = vehicle_airframe(sc, sc.vehicles[0])
    phi = math.radians(af.max_bank_deg)
    ok = make_trace("uav1", duration_s=20.0, rate_rps=G * math.tan(phi) / 50.0)
    r = result(check_run(sc, plan_for(sc), [ok]), "bank")
    assert r.passed and r.value == pytest.approx(af.max_bank_deg, rel=1e-6)
    steep = make_trace("uav1", duration_s=20.0, rate_rps=G * math.tan(1.2 * phi) / 50.0)
    r = result(check_run(sc, plan_for(sc), [steep]), "bank")
    assert not r.passed and r.value == pytest.approx(1.2 * af.max_bank_deg, rel=1e-6)


# ---------------------------------------------------------------------------------------------
# clearance


def test_nfz_clearance_exact_between_samples() -> None:
    """A straight pass at 1000 m from a SAM: the clearance is 1000 − range exactly, although no
    sample lies abeam the centre (0.5 Hz samples, 100 m apart, offset by 37 m)."""
    sc = scenario_for(sams=(Sam("s1", (37.0 + 50.0, 1000.0), 900.0),), margin=0.2)
    tr = make_trace("uav1", duration_s=100.0, start_m=(37.0 - 2500.0, 0.0), hz=0.5)
    r = result(check_run(sc, plan_for(sc), [tr]), "nfz_clearance")
    assert r.passed and r.value == pytest.approx(100.0, abs=1e-9)
    # safe radius 1080, closest 1000: (1080 − 1000) / (1080 − 900) of the margin used
    assert f"{80 / 180:.1%} of the safety margin used" in r.detail
    assert r.t_s == pytest.approx((2500.0 + 50.0) / 50.0)

    sc = scenario_for(sams=(Sam("s1", (87.0, 1000.0), 1100.0),))
    r = result(check_run(sc, plan_for(sc), [tr]), "nfz_clearance")
    assert not r.passed and r.value == pytest.approx(-100.0, abs=1e-9)


def test_popup_counts_from_its_time() -> None:
    # the track passes 200 m from the pop-up centre at t = 50 s (east = 2500)
    popup_late = Popup("p1", (2500.0, 200.0), 500.0, t_s=80.0)
    sc = scenario_for(popups=(popup_late,))
    tr = make_trace("uav1", duration_s=100.0)
    r = result(check_run(sc, plan_for(sc), [tr]), "nfz_clearance")
    # from t = 80 s the vehicle is at east ≥ 4000: distance hypot(1500, 200) − 500
    assert r.passed and r.value == pytest.approx(math.hypot(1500.0, 200.0) - 500.0, rel=1e-9)
    popup_early = Popup("p1", (2500.0, 200.0), 500.0, t_s=10.0)
    sc = scenario_for(popups=(popup_early,))
    r = result(check_run(sc, plan_for(sc), [tr]), "nfz_clearance")
    assert not r.passed and r.value == pytest.approx(-300.0, abs=1e-9)
    assert "closest to p1" in r.detail


# ---------------------------------------------------------------------------------------------
# arrival, envelope, tracking


def test_arrival_and_envelope() -> None:
    sc = scenario_for()
    short = make_trace("uav1", duration_s=80.0, end=End(EndReason.TIMEOUT, 80.0))  # 1000 m short
    v = check_run(sc, plan_for(sc), [short])
    assert not result(v, "arrival").passed
    assert result(v, "arrival").value == pytest.approx(1000.0, rel=1e-9)
    assert not result(v, "envelope").passed and "timeout" in result(v, "envelope").detail
    assert v.failing == ("arrival", "envelope")
    assert v.not_applicable == ("arrival_time",)  # no arrival: no arrival time to judge
    assert not v.passed and math.isnan(result(v, "arrival_time").value)

    crashed = make_trace("uav1", duration_s=100.0, end=End(EndReason.CRASHED, 100.0, "ground"))
    v = check_run(sc, plan_for(sc), [crashed])
    assert result(v, "arrival").passed and v.failing == ("envelope",) and not v.passed
    assert v.not_applicable == ("arrival_time",)

    starved = End(EndReason.FUEL_EXHAUSTED, 60.0, "fuel exhausted at t=60.0 s: engine 0 starved")
    v = check_run(sc, plan_for(sc), [make_trace("uav1", duration_s=60.0, end=starved)])
    env = result(v, "envelope")
    assert not env.passed and env.detail.startswith("fuel_exhausted: fuel exhausted at t=60.0 s")

    tr = make_trace("uav1", duration_s=100.0)
    tr.alt_m[10] = math.nan
    v = check_run(sc, plan_for(sc), [tr])
    assert v.failing == ("envelope",) and "alt_m" in result(v, "envelope").detail


def test_tracking_excludes_capture_and_replan_transients() -> None:
    sc = scenario_for()
    n = int(100 * HZ) + 1
    t = np.arange(n) / HZ
    x = np.full(n, 5.0)
    x[t < 10.0] = 300.0 * (1.0 - t[t < 10.0] / 10.0)  # initial capture: 300 m → 0
    x[(t >= 50.0) & (t < 55.0)] = 150.0  # the re-plan's transient
    replan = (Event(50.0, "replan", "pop-up p1"),)
    tr = make_trace("uav1", duration_s=100.0, xtrack_m=x, events=replan)
    r = result(check_run(sc, plan_for(sc), [tr]), "tracking")
    # counted from capture (|x| ≤ 12.5 m, half the leg limit): the ramp's tail, then 5 m
    assert r.passed and 5.0 < r.value <= 12.5 and r.t_s is not None and r.t_s < 10.0
    x[t >= 70.0] = 60.0  # after capture, off by 60 m: beyond the arc limit too
    tr = make_trace("uav1", duration_s=100.0, xtrack_m=x, events=replan)
    r = result(check_run(sc, plan_for(sc), [tr]), "tracking")
    assert not r.passed and r.value == pytest.approx(60.0) and r.t_s == pytest.approx(70.0)
    x[t >= 70.0] = 30.0  # 30 m on a leg before any re-plan fails the leg limit
    tr = make_trace("uav1", duration_s=100.0, xtrack_m=x)
    assert not result(check_run(sc, plan_for(sc), [tr]), "tracking").passed


def test_tracking_never_carries_nan() -> None:
    """A sample without a cross-track error is not counted (the ground-contact sample of a crashed
    run recorded NaN, and argmax took it: ``tracking: RMS nan m``); none counted: not judged."""
    sc = scenario_for()
    n = int(100 * HZ) + 1
    x = np.full(n, 5.0)
    x[-1] = math.nan
    crashed = End(EndReason.CRASHED, 100.0, "ground contact")
    tr = make_trace("uav1", duration_s=100.0, xtrack_m=x, end=crashed)
    r = result(check_run(sc, plan_for(sc), [tr]), "tracking")
    assert r.passed and r.value == pytest.approx(5.0) and "RMS 5.0 m" in r.detail
    tr = make_trace("uav1", duration_s=100.0, xtrack_m=np.full(n, math.nan), end=crashed)
    r = result(check_run(sc, plan_for(sc), [tr]), "tracking")
    assert not r.applicable and "ends before the path was captured" in r.detail


# ---------------------------------------------------------------------------------------------
# rendezvous


def test_rendezvous_spread_and_eta() -> None:
    veh = (Vehicle("a", (0.0, 0.0)), Vehicle("b", (0.0, 500.0)))
    sc = scenario_for(vehicles=veh, mission=Mission(rendezvous=True, arrival_tolerance_s=5.0))
    plan = plan_for(sc, eta_s={"a": 100.0, "b": 100.0})
    a = make_trace("a", duration_s=100.0)
    b = make_trace("b", duration_s=103.0, start_m=(-150.0, 0.0))
    v = check_run(sc, plan, [a, b])
    spread = result(v, "rendezvous", None)
    assert spread.passed and spread.value == pytest.approx(3.0)
    assert result(v, "arrival_time", "b").value == pytest.approx(3.0)
    late = make_trace("b", duration_s=108.0, start_m=(-400.0, 0.0))
    v = check_run(sc, plan, [a, late])
    assert not result(v, "rendezvous", None).passed
    assert result(v, "rendezvous", None).value == pytest.approx(8.0)
    assert not result(v, "arrival_time", "b").passed and result(v, "arrival_time", "a").passed
    assert v.failing == ("arrival_time", "rendezvous")
    lost = make_trace("b", duration_s=50.0, end=End(EndReason.STALLED, 50.0))
    v = check_run(sc, plan, [a, lost])
    spread = result(v, "rendezvous", None)
    assert "not arrived: b" in spread.detail and not spread.applicable  # no spread to show
    assert {"arrival", "envelope"} <= set(v.failing) and not v.passed  # b's rows say why


# ---------------------------------------------------------------------------------------------
# truncated logs and JSON


def test_truncated_trace_checks_what_is_there() -> None:
    sc = scenario_for(sams=(Sam("s1", (2500.0, 300.0), 400.0),))  # crossed at t = 50 s
    tr = make_trace("uav1", duration_s=60.0, end=End(EndReason.ERROR, 60.0, END_UNKNOWN))
    v = check_run(sc, plan_for(sc), [tr], truncated=True)
    assert v.truncated and not v.passed
    assert {c.check for c in v.checks} == {"turn_rate", "bank", "nfz_clearance", "tracking"}
    assert v.failing == ("nfz_clearance",)
    early = make_trace("uav1", duration_s=20.0, end=End(EndReason.ERROR, 20.0, END_UNKNOWN))
    v = check_run(sc, plan_for(sc), [early], truncated=True)
    assert v.failing == () and not v.passed


def test_verdict_json_round_trip() -> None:
    sc = scenario_for(sams=(Sam("s1", (2500.0, 300.0), 400.0),))
    v = check_run(sc, plan_for(sc), [make_trace("uav1", duration_s=90.0)])
    d = verdict_to_dict(v)
    text = json.dumps(d, allow_nan=False)  # strict JSON
    back = verdict_from_dict(json.loads(text))
    assert verdict_to_dict(back) == d
    assert d["format"] == "flightcheck.verdict/2" and d["passed"] is False
    # 500 m short (and 10 s before its ETA), through s1
    assert d["failing"] == ["arrival", "arrival_time", "nfz_clearance"]
    assert d["not_applicable"] == []
    for row in d["checks"]:
        assert row["status"] == ("pass" if row["passed"] else "fail")
        assert isinstance(row["passed"], bool) and row["value"] is not None
    with pytest.raises(ValueError):
        verdict_from_dict({"format": "other"})


def test_verdict_json_na_rows_are_null_and_version_1_still_reads() -> None:
    na = CheckResult("uav1", "bank", False, math.nan, math.nan, "", None, "no attitude", False)
    ok = CheckResult("uav1", "turn_rate", True, 3.0, 6.0, "deg/s", 12.0, "fine")
    d = verdict_to_dict(Verdict("s", (ok, na)))
    assert d["passed"] is True and d["failing"] == [] and d["not_applicable"] == ["bank"]
    assert d["checks"][1] == {
        "vehicle": "uav1",
        "check": "bank",
        "status": "n/a",
        "passed": None,
        "value": None,
        "limit": None,
        "unit": "",
        "t_s": None,
        "detail": "no attitude",
    }
    assert d["checks"][0]["status"] == "pass" and d["checks"][0]["passed"] is True
    # the /1 form of the same verdict: n/a rows "passed": false beside "status": "n/a"
    v1 = {
        "format": "flightcheck.verdict/1",
        "scenario": "s",
        "passed": True,
        "truncated": False,
        "failing": [],
        "not_applicable": ["bank"],
        "checks": [
            {k: v for k, v in d["checks"][0].items() if k != "status"},
            dict(d["checks"][1], passed=False),
        ],
    }
    back = verdict_from_dict(v1)
    assert back == Verdict("s", back.checks) and verdict_to_dict(back) == d
    assert back.passed and back.not_applicable == ("bank",) and not back.checks[1].applicable
