"""Separation between vehicles, without flying: the exact closest approach of 4-D tracks (against
closed forms and a brute-force fine grid), the ``separation`` check on synthetic traces, conflicts
predicted at planning time, deconfliction by altitude layers, the scenario keys and the plan JSON.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import SCENARIO_FILES, SCENARIO_IDS, SCENARIOS_DIR, planned
from flightcheck.checks.separation import check_separation, separation_series
from flightcheck.cli import main
from flightcheck.encounters import Track, block_minima, closest, encounters
from flightcheck.errors import InfeasibleError
from flightcheck.geometry import Arc
from flightcheck.plan import AltitudeProfile, plan_from_dict, plan_to_dict
from flightcheck.planning.deconflict import LAYER_FACTOR
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.timing import path_time_s
from flightcheck.planning.trajectory import SAGITTA_M, planned_track
from flightcheck.planning.vehicles import steady_wind
from flightcheck.scenario.load import ScenarioError, load_scenario, parse_scenario
from flightcheck.scenario.model import Mission, Scenario
from flightcheck.trace import Trace

FAIL_SEPARATION = SCENARIOS_DIR / "fail-separation.toml"


def trace(vid: str, t: np.ndarray, east: np.ndarray, north: np.ndarray, alt: np.ndarray) -> Trace:
    """A trace with only time, position and altitude filled (what the check reads)."""
    zeros = {c: np.zeros(t.shape) for c in Trace.column_names()}
    zeros.update(t_s=t, east_m=east, north_m=north, alt_m=alt)
    return Trace(vehicle_id=vid, **zeros)


def straight(vid: str, t: np.ndarray, p0: tuple[float, float], v: tuple[float, float],
             alt: float | np.ndarray = 1000.0) -> Trace:  # fmt: skip
    return trace(vid, t, p0[0] + v[0] * t, p0[1] + v[1] * t, np.broadcast_to(alt, t.shape) + 0.0)


def deconflicted(scenario: Scenario, on: bool) -> Scenario:
    return dataclasses.replace(
        scenario, mission=dataclasses.replace(scenario.mission, deconflict=on)
    )


# --- the exact closest approach ----------------------------------------------------------------

xy = st.floats(-5000.0, 5000.0, allow_nan=False)
vel = st.floats(-80.0, 80.0, allow_nan=False)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    a0=st.tuples(xy, xy),
    b0=st.tuples(xy, xy),
    va=st.tuples(vel, vel),
    vb=st.tuples(vel, vel),
    dt_a=st.floats(0.5, 17.0),
    dt_b=st.floats(0.5, 17.0),
    offset=st.floats(0.0, 9.0),
)
def test_closest_approach_of_two_straight_tracks_is_the_closed_form(
    a0: tuple[float, float],
    b0: tuple[float, float],
    va: tuple[float, float],
    vb: tuple[float, float],
    dt_a: float,
    dt_b: float,
    offset: float,
) -> None:
    # two constant-velocity tracks sampled sparsely on different clocks: the closest approach
    # falls between samples, and is still exact
    ta = np.arange(0.0, 200.0, dt_a)
    tb = np.arange(offset, 200.0, dt_b)
    a, b = straight("a", ta, a0, va), straight("b", tb, b0, vb)
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    r0 = np.subtract(b0, a0)
    v = np.subtract(vb, va)
    vv = float(v @ v)
    t_star = float(np.clip(-(r0 @ v) / vv, lo, hi)) if vv > 0 else lo
    expected = float(np.hypot(*(r0 + v * t_star)))
    got = closest([Track.at_altitude("a", ta, a.east_m, a.north_m, a.alt_m),
                   Track.at_altitude("b", tb, b.east_m, b.north_m, b.alt_m)])  # fmt: skip
    assert got is not None
    assert got.horizontal_m == pytest.approx(expected, abs=1e-6)
    if vv > 1e-6 and expected > 1.0:
        assert got.t_s == pytest.approx(t_star, abs=1e-6)
    assert math.dist(got.a_m, got.b_m) == pytest.approx(got.horizontal_m, abs=1e-6)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), v_min=st.floats(5.0, 80.0), mixed=st.booleans())
def test_check_agrees_with_a_brute_force_fine_grid(seed: int, v_min: float, mixed: bool) -> None:
    # three wandering vehicles (piecewise-linear, climbing and descending through each other's
    # altitudes) sampled at 1 Hz on one clock, or each on its own; a 2 ms grid brute-forces
    # the same minimum
    rng = np.random.default_rng(seed)
    tracks = []
    for k in range(3):
        t = np.arange(0.0, 60.0 + 1e-9, 1.0)
        if mixed:
            t = np.arange(rng.uniform(0.0, 0.5), 60.0, rng.uniform(0.6, 1.7))
        e = np.cumsum(rng.normal(0.0, 40.0, t.shape)) + rng.uniform(-300, 300)
        n = np.cumsum(rng.normal(0.0, 40.0, t.shape)) + rng.uniform(-300, 300)
        alt = 1000.0 + np.cumsum(rng.normal(0.0, 6.0, t.shape))
        tracks.append(Track.at_altitude(f"v{k}", t, e, n, alt))
    fine = np.linspace(0.0, 60.0, 30_001)
    dt = fine[1] - fine[0]
    best_h, best_any = math.inf, math.inf
    speed = 0.0
    any_pair = np.full(fine.shape, np.inf)  # the closest pair at each fine moment
    for i in range(3):
        for j in range(i + 1, 3):
            a, b = tracks[i], tracks[j]
            both = (fine >= max(a.t_s[0], b.t_s[0])) & (fine <= min(a.t_s[-1], b.t_s[-1]))
            f = fine[both]

            def at(tr: Track, col: np.ndarray, f: np.ndarray = f) -> np.ndarray:
                return np.interp(f, tr.t_s, col)

            de = at(b, b.east_m) - at(a, a.east_m)
            dn = at(b, b.north_m) - at(a, a.north_m)
            dz = at(b, b.alt_lo_m) - at(a, a.alt_lo_m)
            h = np.hypot(de, dn)
            best_any = min(best_any, float(h.min()))
            any_pair[both] = np.minimum(any_pair[both], h)
            close = np.abs(dz) < v_min
            if close.any():
                best_h = min(best_h, float(h[close].min()))
            speed = max(speed, float(np.max(np.hypot(np.diff(de), np.diff(dn))) / dt))
    got_any = closest(tracks)
    assert got_any is not None
    assert got_any.horizontal_m <= best_any + 1e-9  # exact: never above any sampled moment
    assert best_any - got_any.horizontal_m <= speed * dt  # and within one fine step of it
    # the series: in every bin, the exact minimum of that bin
    series = block_minima(tracks, period_s=2.5)
    ends = np.append(series.t_s[1:], max(tr.t_s[-1] for tr in tracks))
    for t0, t1, h_bin in zip(series.t_s, ends, series.horizontal_m, strict=True):
        inside = (fine >= t0) & (fine <= t1) & np.isfinite(any_pair)
        if inside.sum() > 1:
            brute = float(any_pair[inside].min())
            assert h_bin <= brute + 1e-9 and brute - h_bin <= speed * dt + 1e-9
    got = closest(tracks, vertical_m=v_min)
    if math.isinf(best_h):
        # the grid saw no vertically close moment: the exact answer may find a sliver of one
        assert got is None or got.vertical_m <= v_min
        return
    assert got is not None and got.vertical_m <= v_min + 1e-9
    assert got.horizontal_m <= best_h + 1e-9
    # the vertical window's edges move by at most one fine step on the grid
    assert best_h - got.horizontal_m <= speed * dt + 1e-9
    lost = encounters(tracks, horizontal_m=got.horizontal_m + 25.0, vertical_m=v_min)
    assert min(en.closest.horizontal_m for en in lost) == pytest.approx(got.horizontal_m)
    bm = block_minima(tracks, period_s=0.7, vertical_m=v_min)
    assert float(np.min(bm.horizontal_m)) == pytest.approx(got.horizontal_m)


def test_encounter_window_is_the_closed_form() -> None:
    # head-on at 100 m/s closing speed, 3 m apart laterally: within 150 m for 2·√(150²−3²)/100 s
    t = np.arange(0.0, 100.0001, 0.05)
    a = Track.at_altitude("a", t, 50.0 * t, 0.0 * t, 1000.0 + 0.0 * t)
    b = Track.at_altitude("b", t, 5000.0 - 50.0 * t, 3.0 + 0.0 * t, 1000.0 + 0.0 * t)
    (en,) = encounters([a, b], horizontal_m=150.0, vertical_m=30.0)
    half = math.sqrt(150.0**2 - 3.0**2) / 100.0
    assert en.t_start_s == pytest.approx(50.0 - half, abs=1e-9)
    assert en.t_end_s == pytest.approx(50.0 + half, abs=1e-9)
    assert en.closest.horizontal_m == pytest.approx(3.0) and en.closest.t_s == pytest.approx(50.0)
    # the same pair climbing through 30 m vertically: only the part of the window below it
    c = Track.at_altitude("c", t, 5000.0 - 50.0 * t, 3.0 + 0.0 * t, 1000.0 + 20.0 * (t - 49.5))
    (en,) = encounters([a, c], horizontal_m=150.0, vertical_m=30.0)
    assert en.t_start_s == pytest.approx(50.0 - half, abs=1e-9)
    assert en.t_end_s == pytest.approx(51.0, abs=1e-9)  # 20 m/s · (t − 49.5) = 30 m at t = 51
    assert en.closest.vertical_m == pytest.approx(10.0)  # at t = 50


# --- the check ---------------------------------------------------------------------------------

T = np.arange(0.0, 200.0 + 1e-9, 0.05)
SEP = Mission()  # 150 m, 30 m


def test_close_horizontally_but_separated_vertically_passes() -> None:
    a = straight("a", T, (0.0, 0.0), (50.0, 0.0), 1000.0)
    b = straight("b", T, (10000.0, 2.0), (-50.0, 0.0), 1040.0)  # 2 m apart at t = 100 s
    r = check_separation([a, b], SEP)
    assert r.passed and r.vehicle is None and r.subject == "mission" and r.limit == 150.0
    assert r.value == pytest.approx(2.0) and r.t_s == pytest.approx(100.0)
    assert r.detail.startswith("never within 30 m vertically")
    assert "a–b" in r.detail and "40 m vertically" in r.detail


def test_a_pair_at_the_same_altitude_fails() -> None:
    a = straight("a", T, (0.0, 0.0), (50.0, 0.0))
    b = straight("b", T, (10000.0, 2.0), (-50.0, 0.0))
    far = straight("c", T, (0.0, 9000.0), (50.0, 0.0))
    r = check_separation([a, b, far], SEP)
    assert not r.passed and r.value == pytest.approx(2.0) and r.t_s == pytest.approx(100.0)
    assert "lost separation 1 time(s)" in r.detail and "a–b 2.0 m apart at t=100.0 s" in r.detail
    assert "near (5000, 1) m" in r.detail


def test_vertically_close_pair_far_away_passes_with_its_distance() -> None:
    a = straight("a", T, (0.0, 0.0), (50.0, 0.0), 1000.0)
    b = straight("b", T, (0.0, 500.0), (50.0, 0.0), 1010.0)  # parallel, 500 m apart
    c = straight("c", T, (0.0, 100.0), (50.0, 0.0), 1200.0)  # 100 m from a, 190 m above
    r = check_separation([a, b, c], SEP)
    assert r.passed and r.value == pytest.approx(500.0)  # c is vertically clear of both
    assert "a–b" in r.detail


def test_a_vehicle_counts_only_while_it_flies() -> None:
    # b lands (its trace ends) at t = 40 s, before a reaches where b stopped
    a = straight("a", T, (0.0, 0.0), (50.0, 0.0))
    tb = T[T <= 40.0]
    b = straight("b", tb, (4000.0, 0.0), (0.0, 0.0))
    r = check_separation([a, b], SEP)
    assert r.passed and r.value == pytest.approx(2000.0) and r.t_s == pytest.approx(40.0)


def test_series_holds_the_exact_minimum_of_each_second() -> None:
    a = straight("a", T, (0.0, 0.0), (50.0, 0.0))
    b = straight("b", T, (10000.0, 2.0), (-50.0, 0.0))
    s = separation_series([a, b], SEP)
    assert s is not None and s.t_s[0] == 0.0 and np.allclose(np.diff(s.t_s), 1.0)
    k = int(np.argmin(s.near.horizontal_m))
    assert s.t_s[k] == pytest.approx(99.0) or s.t_s[k] == pytest.approx(100.0)
    assert s.near.horizontal_m[k] == pytest.approx(2.0)
    assert (s.near.pair_a[k], s.near.pair_b[k]) == ("a", "b")
    assert np.array_equal(s.near.horizontal_m, s.any.horizontal_m)


# --- prediction and deconfliction --------------------------------------------------------------


def test_planned_track_times_are_the_plan_s_timing() -> None:
    # the 4-D track ends at the ETA, in calm air and in wind, loiter turns included
    for name in ("paper-fig15.toml", "loiter-rendezvous.toml"):
        sc, plan = planned(SCENARIOS_DIR / name)
        for vp in plan.vehicles:
            assert vp.altitude is not None
            tr = planned_track(vp, steady_wind(sc), vp.altitude, settle_s=0.0)
            assert tr.t_s[-1] == pytest.approx(vp.eta_s, rel=1e-9)
            assert math.dist((tr.east_m[-1], tr.north_m[-1]), vp.end_m) < 1e-6
            assert np.all(np.diff(tr.t_s) > 0)
    text = (SCENARIOS_DIR / "paper-fig14.toml").read_text()
    sc = parse_scenario(text + "\n[wind]\nspeed_mps = 10.0\nfrom_deg = 60.0\n", "w.toml")
    for vp in plan_mission(sc).vehicles:
        assert vp.altitude is not None
        tr = planned_track(vp, steady_wind(sc), vp.altitude, settle_s=0.0)
        flown = path_time_s(vp.segments, airspeed_mps=vp.speed_mps, wind=steady_wind(sc))
        assert tr.t_s[-1] == pytest.approx(flown, rel=1e-9)


def test_paper_plan_predicts_the_head_on_conflict() -> None:
    sc = load_scenario(FAIL_SEPARATION)
    assert not sc.mission.deconflict
    plan = plan_mission(sc)
    assert plan.conflicts is not None and plan.resolved == ()
    (en,) = plan.conflicts
    assert {en.closest.a, en.closest.b} == {"west", "east"}
    assert en.closest.horizontal_m < 1e-6 and en.closest.vertical_m == 0.0
    # they meet at the top of the SAM's safe circle (both paths are mirror images in x = 4000)
    sam = sc.sams[0]
    top = (sam.position_m[0], sam.position_m[1] + sam.safe_radius_m(sc.planner.safety_margin))
    assert math.dist(en.closest.at_m, top) < 1.0
    # when the west vehicle reaches the top along its path (calm air: length / speed)
    west = plan.vehicle("west")
    (k,) = [
        i
        for i, g in enumerate(west.segments)
        if isinstance(g, Arc) and g.center_m == sam.position_m
    ]
    arc = west.segments[k]
    assert isinstance(arc, Arc)
    to_top = math.fsum(g.length_m for g in west.segments[:k]) + arc.radius_m * abs(
        math.pi / 2 - arc.start_angle_rad
    )
    # (to the planned track's chords: within SAGITTA_M / speed)
    assert en.closest.t_s == pytest.approx(to_top / west.speed_mps, abs=SAGITTA_M / 50.0)
    assert all(vp.altitude == AltitudeProfile(1000.0, 1000.0) for vp in plan.vehicles)


def test_deconfliction_layers_the_pair_and_keeps_every_path_speed_and_eta() -> None:
    sc = deconflicted(load_scenario(FAIL_SEPARATION), True)
    off, on = plan_mission(deconflicted(sc, False)), plan_mission(sc)
    assert on.conflicts == () and on.resolved == off.conflicts
    for a, b in zip(off.vehicles, on.vehicles, strict=True):
        assert (a.segments, a.waypoints_m, a.speed_mps, a.eta_s) == (
            b.segments, b.waypoints_m, b.speed_mps, b.eta_s)  # fmt: skip
    west, east = on.vehicles
    v_min = sc.mission.min_vertical_separation_m
    hold = (LAYER_FACTOR * v_min - v_min) / 2  # each of a near pair: (60 m − 30 m) / 2
    assert west.altitude is not None and west.deconfliction == ""
    assert (west.altitude.start_m, west.altitude.cruise_m, west.altitude.rate_mps) == (
        1000.0, 1000.0, 0.0)  # fmt: skip
    assert east.altitude is not None and west.altitude.hold_m == east.altitude.hold_m == hold == 15
    # each holds its room from a lead before the near encounter (climb back a step, settle) on
    (w0, w1), (e0, e1) = west.altitude.holds_s[0], east.altitude.holds_s[0]
    assert w0 == e0 and w1 == e1 and 0.0 <= w0 < w1 and w1 < west.eta_s
    assert west.altitude.hold_at_m(0.5 * (w0 + w1)) == hold
    assert west.altitude.hold_at_m(w1) == math.inf
    step = LAYER_FACTOR * sc.mission.min_vertical_separation_m
    assert east.altitude is not None and east.altitude.cruise_m == 1000.0 + step
    assert east.altitude.rate_mps > 0 and east.altitude.reach_s == step / east.altitude.rate_mps
    assert east.deconfliction.startswith("layer +1: flies at 1060 m")
    assert "west" in east.deconfliction and "loss of separation in the paper's plan" in (
        east.deconfliction
    )


def test_vehicles_sharing_a_target_arrive_on_different_layers() -> None:
    # three vehicles, one target, a rendezvous: they all reach the same point at the same time
    text = (
        'name = "shared"\n'
        '[[vehicle]]\nid = "a"\nposition_m = [0.0, 0.0]\n'
        '[[vehicle]]\nid = "b"\nposition_m = [0.0, 6000.0]\n'
        '[[vehicle]]\nid = "c"\nposition_m = [0.0, -6000.0]\n'
        '[[target]]\nid = "t"\nposition_m = [15000.0, 0.0]\n'
        "[mission]\nrendezvous = true\n"
    )
    sc = parse_scenario(text, "shared.toml")
    off = plan_mission(deconflicted(sc, False))
    assert off.conflicts and all(en.closest.t_s == pytest.approx(off.rendezvous_time_s, abs=0.1)
                                 for en in off.conflicts)  # fmt: skip
    on = plan_mission(sc)
    assert on.conflicts == ()
    cruise = [vp.altitude.cruise_m for vp in on.vehicles if vp.altitude is not None]
    assert len(set(cruise)) == 3  # three layers
    step = LAYER_FACTOR * sc.mission.min_vertical_separation_m
    assert min(abs(x - y) for i, x in enumerate(cruise) for y in cruise[i + 1 :]) >= step - 1e-9


def test_an_unresolvable_conflict_is_infeasible_naming_the_pair(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # side by side 100 m apart at the start, same altitude: no layer can be reached in time
    path = tmp_path / "tight.toml"
    path.write_text(
        'name = "tight"\n'
        '[[vehicle]]\nid = "u1"\nposition_m = [0.0, 0.0]\nheading_deg = 90.0\ntarget = "t1"\n'
        '[[vehicle]]\nid = "u2"\nposition_m = [0.0, 100.0]\nheading_deg = 90.0\ntarget = "t2"\n'
        '[[target]]\nid = "t1"\nposition_m = [12000.0, 0.0]\n'
        '[[target]]\nid = "t2"\nposition_m = [12000.0, 100.0]\n',
        encoding="utf-8",
    )
    out = tmp_path / "plan.json"
    assert main(["plan", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    head = f'error: {path}: vehicle[0] "u1" and vehicle[1] "u2": predicted loss of separation'
    assert len(err) == 1 and err[0].startswith(head + " at t = 0.0 s")
    assert "cannot be resolved" in err[0] and not out.exists()
    with pytest.raises(InfeasibleError):
        plan_mission(load_scenario(path))
    # with deconfliction off it is the paper's plan, and the conflict is listed
    path.write_text(path.read_text() + "[mission]\ndeconflict = false\n", encoding="utf-8")
    assert main(["plan", str(path)]) == 0
    printed = capsys.readouterr().out
    assert "deconfliction off" in printed and "predicted losses of separation (1):" in printed
    assert "u1–u2: 100.0 m apart at t = 0.0 s" in printed


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=SCENARIO_IDS)
def test_deconfliction_changes_nothing_but_altitudes(path: Path) -> None:
    sc = load_scenario(path)
    on, off = plan_mission(deconflicted(sc, True)), plan_mission(deconflicted(sc, False))
    assert on.rendezvous_time_s == off.rendezvous_time_s
    for a, b in zip(on.vehicles, off.vehicles, strict=True):
        assert (a.segments, a.waypoints_m, a.speed_mps, a.eta_s, a.loiter_m, a.target_id) == (
            b.segments, b.waypoints_m, b.speed_mps, b.eta_s, b.loiter_m, b.target_id)  # fmt: skip
        assert b.altitude == AltitudeProfile(sc.vehicle(b.vehicle_id).altitude_m,
                                             sc.vehicle(b.vehicle_id).altitude_m)  # fmt: skip
        if not off.conflicts and not a.deconfliction:  # nothing to resolve: nothing changed
            assert a.altitude is not None and b.altitude is not None
            assert (a.altitude.start_m, a.altitude.cruise_m) == (
                b.altitude.start_m,
                b.altitude.cruise_m,
            )
    assert on.conflicts == ()  # every shipped scenario deconflicts


# --- the scenario keys and the plan JSON -------------------------------------------------------


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("min_separation_m = 0.0", "mission.min_separation_m: must be > 0"),
        ("min_vertical_separation_m = -5", "mission.min_vertical_separation_m: must be > 0"),
        ('min_separation_m = "far"', "mission.min_separation_m: must be a number"),
        ("deconflict = 1", "mission.deconflict: must be true or false"),
        ("min_seperation_m = 100.0", 'unknown key (did you mean "min_separation_m"?)'),
    ],
)
def test_separation_keys_are_strict(table: str, message: str) -> None:
    text = FAIL_SEPARATION.read_text().replace("deconflict = false\n", f"{table}\n")
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(text, "x.toml")
    assert str(exc.value).endswith(message) and str(exc.value).startswith("x.toml: mission.")


def test_defaults_and_the_reserved_mission_id() -> None:
    m = load_scenario(SCENARIOS_DIR / "paper-fig15.toml").mission
    assert (m.min_separation_m, m.min_vertical_separation_m, m.deconflict) == (150.0, 30.0, True)
    text = FAIL_SEPARATION.read_text().replace('id = "west"', 'id = "mission"')
    with pytest.raises(ScenarioError, match=r'vehicle\[0\]\.id: "mission" is reserved'):
        parse_scenario(text.replace('"west"', '"mission"'), "x.toml")


def test_plan_json_round_trips_and_old_plans_load() -> None:
    sc = deconflicted(load_scenario(FAIL_SEPARATION), True)
    for plan in (plan_mission(sc), plan_mission(deconflicted(sc, False))):
        doc = json.loads(json.dumps(plan_to_dict(plan), allow_nan=False))
        assert plan_from_dict(doc) == plan
    old = plan_to_dict(plan_mission(sc))
    del old["separation"]
    for v in old["vehicles"]:
        del v["altitude"], v["deconfliction"]
    back = plan_from_dict(old)
    assert back.conflicts is None and back.resolved == ()
    assert all(vp.altitude is None and vp.deconfliction == "" for vp in back.vehicles)


# --- the log's separation stream -------------------------------------------------------------


def _stream_of(traces: list[Trace], cuts: list[list[int]]) -> tuple[list, list]:
    """Feed ``traces`` to a ``SeparationStream`` in the chunks ``cuts`` say (per vehicle, the
    sample indices where a chunk ends), interleaved vehicle by vehicle; what it gives in all."""
    from flightcheck.log.separation_stream import SeparationStream

    stream = SeparationStream([tr.vehicle_id for tr in traces], SEP)
    seconds: list = []
    starts: list = []
    bounds = [[0, *c, tr.n_samples] for tr, c in zip(traces, cuts, strict=True)]
    for step in range(max(len(b) for b in bounds) - 1):
        for v, (tr, b) in enumerate(zip(traces, bounds, strict=True)):
            if step + 1 < len(b):
                s = slice(b[step], b[step + 1])
                stream.add(v, tr.t_s[s], tr.east_m[s], tr.north_m[s], tr.alt_m[s])
                if step + 2 == len(b):
                    stream.end(v)
            got = stream.advance()
            seconds += got[0]
            starts += got[1]
    return seconds, starts


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_the_log_stream_is_exact_and_the_same_however_delivered(seed: int) -> None:
    """Two vehicles meeting head-on at the same altitude and a third well above: the stream's
    minimum over its seconds is the check's (exact between samples), its one loss starts where
    the closed form says (|r| = 150 m), and any chunking of the samples gives the same stream."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 120.0, 0.05)
    a = straight("a", t, (-3000.0, 0.0), (50.0, 0.0))
    b = straight("b", t, (3000.0, 37.0), (-50.0, 0.0))
    c = straight("c", t[:1500], (0.0, -100.0), (0.0, 10.0), alt=1100.0)  # ends early, above
    traces = [a, b, c]
    whole = _stream_of(traces, [[], [], []])
    cuts = [sorted(rng.choice(np.arange(1, tr.n_samples), 5, replace=False).tolist())
            for tr in traces]  # fmt: skip
    assert _stream_of(traces, cuts) == whole
    seconds, starts = whole
    assert [s.t_s for s in seconds] == [float(k) for k in range(len(seconds))]
    near = min(s.near_horizontal_m for s in seconds)
    assert near == pytest.approx(check_separation(traces, SEP).value, abs=1e-9) == 37.0
    (loss,) = starts  # a and b close at 100 m/s: |r| = 150 m when the along gap is √(150² − 37²)
    assert (loss.a, loss.b) == ("a", "b")
    assert loss.t_s == pytest.approx((6000.0 - math.sqrt(150.0**2 - 37.0**2)) / 100.0, abs=1e-9)
    assert loss.horizontal_m == pytest.approx(150.0, abs=1e-6) and loss.vertical_m == 0.0
