"""Separation between vehicles, flown: the flight matches the plan's prediction, the check bites
on the must-fail scenario and passes every deconflicted mission, in calm air (the session's
shared runs, ``tests/_runs.py``) and in light turbulence in a 10 m/s wind; the run log carries the
separation channel and its events, and the Rerun recording shows them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from _runs import flown
from conftest import SCENARIO_FILES, SCENARIO_IDS, SCENARIOS_DIR
from flightcheck.checks.separation import flown_tracks
from flightcheck.checks.suite import check_run
from flightcheck.encounters import pair_minima
from flightcheck.flight.fleet import fly_mission
from flightcheck.log.scan import scan
from flightcheck.log.schema import SEPARATION_TOPIC, SEPARATION_TYPE, as_logged, decode_separation
from flightcheck.plan import MissionPlan
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.trajectory import planned_track
from flightcheck.planning.vehicles import steady_wind
from flightcheck.run import RunResult
from flightcheck.scenario.load import parse_scenario
from flightcheck.scenario.model import Scenario
from flightcheck.trace import Trace
from flightcheck.verdict import CheckResult
from flightcheck.view import recording as rerun_view
from test_rerun_view import Rrd

pytestmark = pytest.mark.slow  # flies JSBSim

FAIL = SCENARIOS_DIR / "fail-separation.toml"
MULTI = [
    (p, i)
    for p, i in zip(SCENARIO_FILES, SCENARIO_IDS, strict=True)
    if p.read_text().count("[[vehicle]]") > 1
]
# The plan's closest approach of a pair against the flown one (docs/mission.md, measured by
# benchmarks/bench_separation.py): within 0.5 m in calm air, within 91 m in light turbulence in
# a 10 m/s wind (timing errors of a few seconds); the bounds asserted are those, rounded up.
CALM_BOUND_M = 2.0
TURBULENT_BOUND_M = 100.0
WINDY = '\n[wind]\nspeed_mps = 10.0\nfrom_deg = 180.0\nturbulence = "light"\nseed = 5\n'


def separation(checks: Any) -> CheckResult:
    (row,) = [c for c in checks if c.check == "separation"]
    assert row.vehicle is None
    return row


def assert_prediction_holds(
    scenario: Scenario, plan: MissionPlan, traces: tuple[Trace, ...], bound_m: float
) -> int:
    """Every pair the plan brings within 2 km: planned vs flown closest approach within
    ``bound_m``; returns how many pairs were compared."""
    wind = steady_wind(scenario)
    tracks = []
    for vp in plan.vehicles:
        assert vp.altitude is not None
        tracks.append(planned_track(vp, wind, vp.altitude, settle_s=0.0))
    planned = pair_minima(tracks)
    got = pair_minima(list(flown_tracks(traces)))
    compared = 0
    for pair, h in planned.items():
        if h < 2000.0:
            assert abs(got[pair] - h) <= bound_m, (sorted(pair), h, got[pair])
            compared += 1
    return compared


# --- calm air: the session's shared runs -------------------------------------------------------


@pytest.mark.parametrize(("path", "name"), MULTI, ids=[i for _, i in MULTI])
def test_calm_flight_separation_as_planned(path: Path, name: str) -> None:
    run = flown(path)
    row = separation(run.verdict.checks)
    must_fail = "separation" in run.scenario.expect.failing
    assert row.passed is not must_fail, row.detail
    assert_prediction_holds(run.scenario, run.plan, run.traces, CALM_BOUND_M)
    if must_fail:  # the loss the plan predicted is the one flown: same pair, place and time
        assert run.plan.conflicts
        (en,) = run.plan.conflicts
        assert row.value == pytest.approx(en.closest.horizontal_m, abs=CALM_BOUND_M)
        assert row.t_s == pytest.approx(en.closest.t_s, abs=0.5)
        assert "west–east" in row.detail and "lost separation 1 time(s)" in row.detail


def test_fig15_on_the_c172x_keeps_the_pair_it_layered_apart_vertically() -> None:
    run = flown(SCENARIOS_DIR / "paper-fig15-c172x.toml")
    assert run.plan.conflicts == ()
    moved = [vp for vp in run.plan.vehicles if vp.deconfliction]
    assert [vp.vehicle_id for vp in moved] == ["uav4"]
    by_id = {tr.vehicle_id: tr for tr in run.traces}
    a, b = by_id["uav3"], by_id["uav4"]
    ma = (a.t_s >= 200.0) & (a.t_s <= 260.0)  # they pass 254 m apart at t = 231 s
    mb = (b.t_s >= 200.0) & (b.t_s <= 260.0)
    assert ma.any() and np.array_equal(a.t_s[ma], b.t_s[mb])
    assert np.all(b.alt_m[mb] - a.alt_m[ma] > 45.0)  # 60 m layers, each held within 7.5 m
    row = separation(run.verdict.checks)
    assert row.passed and row.value > 300.0  # the closest pairs left at one altitude


def test_the_log_carries_the_separation_channel_and_events() -> None:
    run = flown(FAIL)
    assert run.log_path is not None
    found = scan(run.log_path, (SEPARATION_TYPE,))
    (cid,) = [c for c, ch in found.channels.items() if ch.topic == SEPARATION_TOPIC]
    msgs = [decode_separation(b) for b in found.messages[cid]]
    span = max(tr.duration_s for tr in run.traces)
    assert abs(len(msgs) - span) <= 2  # one a second of flight
    assert [m["t_s"] for m in msgs] == sorted(m["t_s"] for m in msgs)
    lost = [m for m in msgs if m["lost"]]
    assert lost and all(m["near_horizontal_m"] <= 150.0 for m in lost)
    assert {(m["near_a"], m["near_b"]) for m in lost} == {("west", "east")}
    worst = min(m["near_horizontal_m"] for m in msgs if "near_horizontal_m" in m)
    assert worst == pytest.approx(separation(run.verdict.checks).value)
    assert all(m["min_separation_m"] == 150.0 for m in msgs)
    # one /events warning at the loss, at its start
    events = scan(run.log_path, ("foxglove.Log",))
    (eid,) = [c for c, ch in events.channels.items() if ch.topic == "/events"]
    texts = [b for b in events.messages[eid] if b"loss of separation" in b]
    assert len(texts) == 1 and b"west" in texts[0] and b"east" in texts[0]


def test_rerun_shows_the_separation_and_marks_the_closest_approach(tmp_path: Path) -> None:
    run = flown(FAIL)
    rec = rerun_view.recording_from_run(
        run.scenario, run.plan, run.traces, run.verdict, log_path=run.log_path
    )
    path = tmp_path / "sep.rrd"
    rerun_view.save_rrd(rec, path)
    rrd = Rrd(path)
    span = max(tr.duration_s for tr in run.traces)
    assert abs(rrd.rows("/series/mission/separation") - span) <= 2
    assert rrd.rows("/series/mission/limits/separation") == 2
    labels = rrd.instances("/map/enu/separation/closest", "labels")
    assert any(lab.startswith("closest approach: west–east") for lab in labels)
    pts = np.array(rrd.instances("/map/enu/separation/closest", "positions"))
    row = separation(run.verdict.checks)
    assert float(np.hypot(*(pts[0] - pts[1]))) == pytest.approx(row.value, abs=1e-3)
    texts = rrd.instances("/log/mission", "text")
    assert any(t.startswith("loss of separation: west–east") for t in texts)
    assert any(t.startswith("check separation FAIL") for t in texts)
    assert "TimeSeries" in rrd.blueprint_views


# --- light turbulence in a 10 m/s wind ---------------------------------------------------------


def _fly(text: str, name: str) -> RunResult:
    sc = parse_scenario(text + WINDY, f"{name}.toml")
    plan = plan_mission(sc)
    traces = tuple(as_logged(tr) for tr in fly_mission(sc, plan))
    return RunResult(sc, plan, traces, check_run(sc, plan, traces), None)


@pytest.fixture(scope="module")
def turbulent() -> dict[str, RunResult]:
    text = FAIL.read_text()
    return {
        "fail-separation": _fly(text, "fail-separation"),
        "fail-separation+deconflict": _fly(text.replace("deconflict = false\n", ""), "on"),
        "paper-fig15-c172x": _fly(
            (SCENARIOS_DIR / "paper-fig15-c172x.toml").read_text(), "paper-fig15-c172x"
        ),
    }


def test_in_turbulence_the_must_fail_still_fails_and_only_on_separation(
    turbulent: dict[str, RunResult],
) -> None:
    run = turbulent["fail-separation"]
    assert run.verdict.failing == ("separation",), [c for c in run.verdict.checks if not c.passed]
    assert separation(run.verdict.checks).value < 25.0  # head-on, within the tracking limits
    assert_prediction_holds(run.scenario, run.plan, run.traces, TURBULENT_BOUND_M)


@pytest.mark.parametrize("name", ["fail-separation+deconflict", "paper-fig15-c172x"])
def test_in_turbulence_deconflicted_missions_pass(
    turbulent: dict[str, RunResult], name: str
) -> None:
    run = turbulent[name]
    row = separation(run.verdict.checks)
    assert row.passed, row.detail
    assert run.verdict.passed, [c for c in run.verdict.checks if not c.passed]
    assert run.plan.conflicts == ()
    assert assert_prediction_holds(run.scenario, run.plan, run.traces, TURBULENT_BOUND_M) > 0
    held = 0
    for tr in run.traces:  # while near another, a vehicle holds its layer within its room
        vp = run.plan.vehicle(tr.vehicle_id)
        assert vp.altitude is not None
        if not vp.altitude.holds_s:
            continue  # near nobody: free to give up height for airspeed (docs/flight.md)
        assert vp.altitude.hold_m == 15.0  # (60 m layers − 30 m minimum) / 2
        holding = np.isfinite([vp.altitude.hold_at_m(t) for t in tr.t_s.tolist()])
        level = holding & (tr.t_s > vp.altitude.reach_s + 12.0)
        assert level.any()
        assert np.max(np.abs(tr.alt_m[level] - vp.altitude.cruise_m)) < vp.altitude.hold_m
        held += 1
    assert held >= 2
    assert math.isfinite(row.value)
