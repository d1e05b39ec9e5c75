"""Flights in JSBSim: closed-form turns, holds, determinism, every end reason, the §6 figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flightcheck.airframe import G_MPS2, shipped_aircraft
from flightcheck.checks.suite import check_run
from flightcheck.cli import main
from flightcheck.flight import autopilot
from flightcheck.flight.fleet import fly_mission
from flightcheck.flight.vehicle import fly_vehicle
from flightcheck.geometry import Arc, Line, Segment
from flightcheck.plan import MissionPlan, VehiclePlan
from flightcheck.planning.mission import plan_mission
from flightcheck.scenario.airframes import vehicle_airframe
from flightcheck.scenario.load import load_scenario, parse_scenario
from flightcheck.scenario.model import Scenario, Target, Vehicle, Wind
from flightcheck.trace import EndReason, Trace

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def hand_plan(
    segments: tuple[Segment, ...],
    *,
    speed_mps: float = 50.0,
    eta_s: float | None = None,
    target_m: tuple[float, float] | None = None,
    altitude_m: float = 1000.0,
    wind: Wind | None = None,
    overrides: tuple[tuple[str, float], ...] = (),
) -> tuple[Scenario, MissionPlan]:
    length = math.fsum(s.length_m for s in segments)
    vp = VehiclePlan(
        "u1",
        "t1",
        segments,
        (segments[0].start_m, segments[-1].end_m),
        0.0,
        0.0,
        speed_mps,
        eta_s if eta_s is not None else length / speed_mps,
    )
    sc = Scenario(
        name="hand",
        vehicles=(Vehicle("u1", segments[0].start_m, None, altitude_m, target="t1"),),
        targets=(Target("t1", target_m or segments[-1].end_m),),
        wind=wind or Wind(),
        airframe_overrides=overrides,
    )
    return sc, MissionPlan("hand", (vp,), None)


def straight(length_m: float = 2000.0) -> tuple[Segment, ...]:
    return (Line((0.0, 0.0), (length_m, 0.0)),)


# --------------------------------------------------------------------------------------------
# Closed form: a steady coordinated turn

BANK_DEG, SPEED = 25.0, 50.0
RADIUS = SPEED**2 / (G_MPS2 * math.tan(math.radians(BANK_DEG)))


@pytest.fixture(scope="module")
def turn() -> Trace:
    arc = Arc((0.0, RADIUS), RADIUS, -math.pi / 2, 2.6 * math.pi, "left")
    sc, plan = hand_plan((Line((-1500.0, 0.0), (0.0, 0.0)), arc), speed_mps=SPEED)
    return fly_vehicle(sc, plan, "u1")


@pytest.mark.slow
def test_steady_turn_rate_is_g_tan_phi_over_v(turn: Trace) -> None:
    steady = turn.t_s > turn.t_s[np.argmax(turn.segment == 1)] + 15.0
    rate = -turn.heading_rate_rps[steady]  # a left turn: heading decreases
    bank = -turn.bank_rad[steady]
    v = turn.airspeed_mps[steady]
    # the flown turn obeys g·tanφ/V sample by sample (coordinated), and φ is the commanded one
    assert np.mean(rate) == pytest.approx(np.mean(G_MPS2 * np.tan(bank) / v), rel=0.02)
    assert np.mean(rate) == pytest.approx(
        G_MPS2 * math.tan(math.radians(BANK_DEG)) / SPEED, rel=0.02
    )
    assert np.degrees(np.max(np.abs(turn.beta_rad[steady]))) < 0.5  # β ≈ 0


@pytest.mark.slow
def test_full_circle_takes_two_pi_v_over_g_tan_phi(turn: Trace) -> None:
    on_arc = turn.segment == 1
    t = turn.t_s[on_arc]
    heading = np.unwrap(turn.heading_rad[on_arc])
    start = np.argmax(t > t[0] + 10.0)
    end = np.argmax(heading < heading[start] - 2 * math.pi)
    assert end > start
    period = t[end] - t[start]
    assert period == pytest.approx(
        2 * math.pi * SPEED / (G_MPS2 * math.tan(math.radians(BANK_DEG))), rel=0.02
    )


@pytest.mark.slow
def test_altitude_held_in_the_turn(turn: Trace) -> None:
    assert turn.end.reason is EndReason.ARRIVED
    assert np.max(np.abs(turn.alt_m - 1000.0)) <= 15.0


# --------------------------------------------------------------------------------------------
# Determinism


@pytest.mark.slow
def test_same_scenario_and_seed_same_trace() -> None:
    segs = (
        Line((0.0, 0.0), (1500.0, 0.0)),
        Arc((1500.0, 700.0), 700.0, -math.pi / 2, math.pi / 2, "left"),
    )
    sc, plan = hand_plan(segs, wind=Wind(8.0, 30.0, "light", 11))
    a, b = fly_vehicle(sc, plan, "u1"), fly_vehicle(sc, plan, "u1")
    assert a.end == b.end and a.events == b.events
    for name in Trace.column_names():
        np.testing.assert_array_equal(a.column(name), b.column(name), err_msg=name)
    sc2, plan2 = hand_plan(segs, wind=Wind(8.0, 30.0, "light", 12))
    c = fly_vehicle(sc2, plan2, "u1")
    assert not np.array_equal(a.beta_rad[: c.n_samples], c.beta_rad[: a.n_samples])


# --------------------------------------------------------------------------------------------
# Every end reason


@pytest.mark.slow
def test_end_timeout() -> None:
    sc, plan = hand_plan(straight(1000.0), target_m=(0.0, 30000.0))  # the plan misses the target
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.TIMEOUT
    assert tr.end.t_s == pytest.approx(1.5 * plan.vehicles[0].eta_s + 60.0, abs=0.1)


def _fault(monkeypatch: pytest.MonkeyPatch, after_s: float, **surfaces: float) -> None:
    """From ``after_s`` on, the autopilot's surface commands are replaced (an injected fault)."""
    real = autopilot.Autopilot.step

    def step(self: autopilot.Autopilot, s: autopilot.Sensors) -> autopilot.Command:
        cmd = real(self, s)
        return cmd._replace(**surfaces) if s.t_s >= after_s else cmd

    monkeypatch.setattr(autopilot.Autopilot, "step", step)


@pytest.mark.slow
def test_end_crashed(monkeypatch: pytest.MonkeyPatch) -> None:
    _fault(monkeypatch, 2.0, elevator=1.0)  # full nose-down from 300 m
    sc, plan = hand_plan(straight(20000.0), altitude_m=300.0)
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.CRASHED
    assert tr.alt_m[-1] <= 5.0 and tr.n_samples > 0
    # the ground-contact sample keeps the path it was on (it recorded NaN and segment -1, and
    # the tracking check said "RMS nan m")
    assert np.isfinite(tr.xtrack_m[-1]) and tr.segment[-1] == tr.segment[-2] >= 0
    verdict = check_run(sc, plan, [tr])
    assert all("nan" not in c.detail for c in verdict.checks)
    assert not any(math.isnan(c.value) for c in verdict.checks if c.applicable)


@pytest.mark.slow
def test_end_diverged(monkeypatch: pytest.MonkeyPatch) -> None:
    _fault(monkeypatch, 1.0, aileron=math.nan)  # a NaN written to the aileron
    sc, plan = hand_plan(straight())
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.DIVERGED
    assert np.isfinite(tr.east_m).all()  # nothing non-finite reaches the trace


@pytest.mark.slow
def test_end_stalled() -> None:
    sc, plan = hand_plan(straight(20000.0), overrides=(("pitch_kp", -3.0),))  # reversed sense
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.STALLED


def test_end_trim_failed() -> None:
    sc, plan = hand_plan(straight(), speed_mps=15.0)  # below the c172x's trimmable speeds
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.TRIM_FAILED
    assert "u1" in tr.end.detail and "15.0 m/s" in tr.end.detail
    assert tr.n_samples == 0


def test_end_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(self: autopilot.Autopilot, s: autopilot.Sensors) -> autopilot.Command:
        raise ZeroDivisionError("injected")

    monkeypatch.setattr(autopilot.Autopilot, "step", boom)
    sc, plan = hand_plan(straight())
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.ERROR and "injected" in tr.end.detail


# --------------------------------------------------------------------------------------------
# Bad [wind], [[popup]], [sim]: one line, exit 2


@pytest.mark.parametrize(
    "table",
    [
        "[wind]\nspeed_mps = -3.0",
        '[wind]\nturbulence = "gale"',
        '[[popup]]\nid = "p1"\nposition_m = [5000.0]\nrange_m = 1000.0\nt_s = 10.0',
        '[[popup]]\nid = "p1"\nposition_m = [5000.0, 0.0]\nrange_m = 1000.0\nt_s = -1.0',
        "[sim]\ndt_s = 0.0",
        '[sim]\nfollow = "zigzag"',
        "[sim]\ntrace_hz = 1.0",
    ],
)
def test_bad_tables_exit_2(table: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text((SCENARIOS / "direct-line.toml").read_text() + "\n" + table + "\n")
    assert main(["fly", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}")


# --------------------------------------------------------------------------------------------
# Issue 3 §6 on the paper scenarios


def _captured(tr: Trace) -> np.ndarray:
    """Samples after the path was first captured: |xtrack| < 5 m (every segment after that)."""
    first = int(np.argmax(np.abs(tr.xtrack_m) < 5.0))
    return np.arange(tr.n_samples) >= first


CALM_CHUNKS: dict[str, list[Trace]] = {}  # what the calm flight's workers streamed


@pytest.fixture(scope="module")
def calm() -> tuple[Scenario, MissionPlan, tuple[Trace, ...]]:
    sc = load_scenario(SCENARIOS / "paper-fig15.toml")
    plan = plan_mission(sc)
    CALM_CHUNKS.clear()
    traces = fly_mission(
        sc, plan, on_chunk=lambda vid, ch: CALM_CHUNKS.setdefault(vid, []).append(ch)
    )
    return sc, plan, traces


@pytest.mark.slow
def test_calm_paper_flight_meets_issue_targets(calm) -> None:  # type: ignore[no-untyped-def]
    sc, plan, traces = calm
    arrivals = []
    for tr in traces:
        vp = plan.vehicle(tr.vehicle_id)
        af = vehicle_airframe(sc, sc.vehicle(tr.vehicle_id))
        assert tr.end.reason is EndReason.ARRIVED, tr.end
        is_arc = np.array([isinstance(vp.segments[int(i)], Arc) for i in tr.segment])
        ok = _captured(tr)
        assert ok.mean() > 0.95  # the plan starts where the vehicle is: captured at once
        xt = np.abs(tr.xtrack_m)
        assert np.max(xt[ok & ~is_arc], initial=0.0) <= 25.0
        assert np.max(xt[ok & is_arc], initial=0.0) <= 50.0
        limit = np.radians([af.turn_rate_limit_dps(v) for v in tr.airspeed_mps])
        assert np.all(np.abs(tr.turn_rate_rps) <= 1.05 * limit)
        assert np.all(tr.sam_clearance_m > 0.0)
        assert abs(tr.end.t_s - vp.eta_s) <= 2.0
        arrivals.append(tr.end.t_s)
    assert max(arrivals) - min(arrivals) <= sc.mission.arrival_tolerance_s


@pytest.mark.slow
def test_parallel_flight_equals_in_process_flight(calm) -> None:  # type: ignore[no-untyped-def]
    sc, plan, traces = calm
    again = fly_vehicle(sc, plan, traces[-1].vehicle_id)
    for name in Trace.column_names():
        np.testing.assert_array_equal(again.column(name), traces[-1].column(name), err_msg=name)


@pytest.mark.slow
def test_worker_chunks_add_up_to_the_trace(calm) -> None:  # type: ignore[no-untyped-def]
    # the workers' chunks (one block per ~0.25 s of wall time) rebuild every trace exactly, in
    # order, events included; each but the last holds at least a simulated second; the last
    # one carries the End
    _, _, traces = calm
    for tr in traces:
        chunks = CALM_CHUNKS[tr.vehicle_id]
        for name in Trace.column_names():
            got = np.concatenate([c.column(name) for c in chunks])
            np.testing.assert_array_equal(got, tr.column(name), err_msg=name)
        assert [e for c in chunks for e in c.events] == list(tr.events)
        assert all(c.duration_s >= 0.9 for c in chunks[:-1])
        assert chunks[-1].end == tr.end
        assert all(c.end.detail == "not flown" for c in chunks[:-1])


@pytest.mark.slow
def test_windy_paper_flight_stays_clear_and_on_time() -> None:
    text = (SCENARIOS / "paper-fig13.toml").read_text()
    text += '\n[wind]\nspeed_mps = 10.0\nfrom_deg = 90.0\nturbulence = "light"\nseed = 7\n'
    sc = parse_scenario(text, "fig13-wind")
    plan = plan_mission(sc)
    chunks: list[Trace] = []
    (tr,) = fly_mission(sc, plan, on_chunk=lambda vid, ch: chunks.append(ch))
    assert tr.end.reason is EndReason.ARRIVED
    assert np.all(tr.sam_clearance_m > 0.0)
    assert abs(tr.end.t_s - plan.vehicles[0].eta_s) <= 2.0  # issue 10: light turbulence, ±2 s
    # streamed chunks of ~1 s add up to the trace; the last one carries the end
    assert sum(c.n_samples for c in chunks) == tr.n_samples
    assert chunks[-1].end == tr.end
    np.testing.assert_array_equal(np.concatenate([c.t_s for c in chunks]), tr.t_s)


@pytest.mark.slow
@pytest.mark.parametrize("from_deg", [90.0, 180.0])
def test_windy_rendezvous_holds(from_deg: float) -> None:
    # issue 3 §6, issue 10 §3: 10 m/s of wind with light turbulence — never inside a true range,
    # every arrival within 2 s of its ETA, the rendezvous within 2 s too
    text = (SCENARIOS / "paper-fig14.toml").read_text()
    text += f'\n[wind]\nspeed_mps = 10.0\nfrom_deg = {from_deg}\nturbulence = "light"\nseed = 3\n'
    sc = parse_scenario(text, "fig14-wind")
    plan = plan_mission(sc)
    traces = fly_mission(sc, plan)
    assert len(traces) == 2
    for tr in traces:
        assert tr.end.reason is EndReason.ARRIVED, tr.end
        assert np.all(tr.sam_clearance_m > 0.0)
        assert abs(tr.end.t_s - plan.vehicle(tr.vehicle_id).eta_s) <= 2.0
    spread = max(t.end.t_s for t in traces) - min(t.end.t_s for t in traces)
    assert spread <= 2.0


@pytest.mark.slow
def test_popup_replans_and_stays_clear() -> None:
    text = (SCENARIOS / "direct-line.toml").read_text()
    text += (
        '\n[[popup]]\nid = "pop1"\nposition_m = [9000.0, 2250.0]\nrange_m = 1500.0\nt_s = 30.0\n'
    )
    sc = parse_scenario(text, "popup")
    plan = plan_mission(sc)
    (tr,) = fly_mission(sc, plan)
    kinds = [e.kind for e in tr.events]
    assert "popup" in kinds and "replan" in kinds
    assert tr.end.reason is EndReason.ARRIVED
    d = np.hypot(tr.east_m - 9000.0, tr.north_m - 2250.0)
    assert np.min(d[tr.t_s >= 30.0]) > 1500.0


@pytest.mark.slow
def test_waypoint_mode_flies_fly_by_turns() -> None:
    text = (SCENARIOS / "paper-fig13.toml").read_text() + '\n[sim]\nfollow = "waypoints"\n'
    sc = parse_scenario(text, "fig13-waypoints")
    plan = plan_mission(sc)
    (tr,) = fly_mission(sc, plan)
    af = vehicle_airframe(sc, sc.vehicles[0])
    assert tr.end.reason is EndReason.ARRIVED
    assert int(np.max(tr.segment)) == len(plan.vehicles[0].waypoints_m) - 2  # legs, not arcs
    limit = np.radians([af.turn_rate_limit_dps(v) for v in tr.airspeed_mps])
    assert np.all(np.abs(tr.turn_rate_rps) <= 1.05 * limit)
    assert np.all(tr.sam_clearance_m > 0.0)


@pytest.mark.slow
def test_waypoint_mode_with_the_limiter_holds_a_low_turn_rate_limit() -> None:
    # 10° turning steps flown by, the limiter on, a vehicle limit of 4 °/s (tighter than the
    # 30° bank allows): the heading rate and the ground-track rate stay within the limit + 5 %,
    # judged as checks.py judges them (1 s centred average). Before the roll-rate rudder
    # feed-forward the sideslip built up in each roll-in swung the nose to ~4.9 °/s.
    from flightcheck.checks.common import SMOOTH_WINDOW_S, smooth
    from flightcheck.checks.suite import check_run

    text = (Path(__file__).parent / "data" / "study-turn-step.toml").read_text()
    text = text.replace("limit_turn_rate = false", "limit_turn_rate = true")
    sc = parse_scenario(text, "waypoints-limited")
    assert sc.sim.limit_turn_rate and sc.vehicles[0].turn_rate_limit_dps == 4.0
    plan = plan_mission(sc)
    tr = fly_vehicle(sc, plan, "uav1")
    assert tr.end.reason is EndReason.ARRIVED
    limit = math.radians(4.0)
    heading = np.abs(smooth(tr.heading_rate_rps, tr.t_s, SMOOTH_WINDOW_S))
    ground = np.abs(smooth(tr.turn_rate_rps, tr.t_s, SMOOTH_WINDOW_S))
    assert np.max(heading) <= 1.05 * limit
    assert np.max(ground) <= 1.05 * limit
    assert np.max(ground) >= 0.8 * limit  # the turns do use the limit: the test can bite
    assert np.max(np.abs(tr.beta_rad)) < math.radians(0.5)  # coordinated through the roll-ins
    (rate,) = [c for c in check_run(sc, plan, (tr,)).checks if c.check == "turn_rate"]
    assert rate.passed, rate.detail


@pytest.mark.slow
def test_steady_crosswind_crab_angle_and_groundspeed() -> None:
    # eastbound in 10 m/s from the north: the nose points asin(10/V) north of the track and the
    # ground speed is √(V² − 10²)
    sc, plan = hand_plan(straight(6000.0), wind=Wind(10.0, 0.0, "none", 0))
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.ARRIVED
    steady = tr.t_s > 40.0
    v_air = np.mean(tr.airspeed_mps[steady])
    crab = math.pi / 2 - np.mean(tr.heading_rad[steady])
    assert math.degrees(crab) == pytest.approx(math.degrees(math.asin(10 / v_air)), abs=0.3)
    assert np.mean(tr.groundspeed_mps[steady]) == pytest.approx(
        math.sqrt(v_air**2 - 10.0**2), abs=0.3
    )
    assert np.max(np.abs(tr.xtrack_m[steady])) < 5.0


def _arc_offsets(radius_m: float, wind: Wind) -> tuple[np.ndarray, np.ndarray]:
    """Distance from the centre minus the radius while on a 270° left arc (all, and from 15 s
    after its entry to 5 s before its end)."""
    arc = Arc((2000.0, radius_m), radius_m, -math.pi / 2, 1.5 * math.pi, "left")
    exit_line = Line(arc.end_m, (arc.end_m[0], arc.end_m[1] - 2000.0))
    sc, plan = hand_plan((Line((0.0, 0.0), (2000.0, 0.0)), arc, exit_line), wind=wind)
    tr = fly_vehicle(sc, plan, "u1")
    assert tr.end.reason is EndReason.ARRIVED
    on = tr.segment == 1
    d = np.hypot(tr.east_m[on] - 2000.0, tr.north_m[on] - radius_m) - radius_m
    t = tr.t_s[on]
    return d, d[(t > t[0] + 15.0) & (t < t[-1] - 5.0)]


@pytest.mark.slow
def test_arcs_are_centred_and_a_bank_limited_arc_is_pushed_outside() -> None:
    # calm air: no steady inward bias on an arc (steady state within a metre, entry transient
    # under a metre inside)
    d, core = _arc_offsets(1500.0, Wind())
    assert abs(float(np.mean(core))) < 1.0 and float(np.min(d)) > -1.0
    # 20 m/s from the north on a 600 m arc: downwind the 30° bank cannot give the ground-track
    # rate (it would need ~40°), and the track is pushed outside the arc, not inside
    d, _ = _arc_offsets(600.0, Wind(20.0, 0.0, "none", 0))
    assert float(np.max(d)) > 20.0 and float(np.min(d)) > -1.5


@pytest.mark.slow
def test_margin_zero_in_a_crosswind_fails_clearance_and_its_twin_passes() -> None:
    from flightcheck.run import run_scenario

    failing = run_scenario(load_scenario(SCENARIOS / "fail-margin-crosswind.toml"))
    assert failing.verdict.failing == ("nfz_clearance",)
    (worst,) = [c for c in failing.verdict.checks if c.check == "nfz_clearance"]
    assert -2.0 < worst.value < 0.0  # inside the true range, by the arc-entry transient
    twin = load_scenario(Path(__file__).parent / "data" / "margin-crosswind-ok.toml")
    assert twin.wind == failing.scenario.wind and twin.planner.safety_margin == 0.1
    passing = run_scenario(twin)
    assert passing.verdict.passed, passing.verdict.failing
    assert twin.expect.passed
    (clear,) = [c for c in passing.verdict.checks if c.check == "nfz_clearance"]
    assert clear.value > 100.0


def test_a_dead_worker_is_an_error_run_not_a_crash() -> None:
    from concurrent.futures import Future
    from concurrent.futures.process import BrokenProcessPool

    from flightcheck.flight.fleet import trace_of_worker

    fut: Future[Trace] = Future()
    fut.set_exception(BrokenProcessPool("terminated abruptly"))
    tr = trace_of_worker(fut, "u1")
    assert tr.end.reason is EndReason.ERROR and "terminated abruptly" in tr.end.detail
    assert tr.vehicle_id == "u1" and tr.n_samples == 0


def test_a_card_with_its_own_model_folder_flies(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import shutil

    import jsbsim

    models = tmp_path / "mine" / "models"
    shutil.copytree(Path(jsbsim.get_default_root_dir()) / "aircraft" / "c172x", models / "mine")
    (models / "mine" / "c172x.xml").rename(models / "mine" / "mine.xml")
    text = (shipped_aircraft() / "c172x" / "airframe.toml").read_text()
    text = text.replace('jsbsim = "c172x"', 'jsbsim = "mine"\ndir = "models"')
    (tmp_path / "mine" / "airframe.toml").write_text(text)
    monkeypatch.setenv("FLIGHTCHECK_AIRCRAFT_PATH", str(tmp_path))
    segs = straight(800.0)
    vp = VehiclePlan("u1", "t1", segs, (segs[0].start_m, segs[-1].end_m), 0.0, 0.0, 50.0, 16.0)
    sc = Scenario(
        name="mine",
        vehicles=(Vehicle("u1", (0.0, 0.0), None, 1000.0, airframe="mine", target="t1"),),
        targets=(Target("t1", segs[-1].end_m),),
    )
    tr = fly_vehicle(sc, MissionPlan("mine", (vp,), None), "u1")
    assert tr.end.reason is EndReason.ARRIVED
