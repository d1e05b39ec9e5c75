"""``flightcheck export``: QGroundControl plans and QGC WPL 110 missions of every shipped scenario.

pymavlink's own loader reads every ``.waypoints`` file; the ``.plan`` round-trips (its waypoints,
back in the local frame, lie on the planned path within the turning-step bound); no leg between
waypoints enters a SAM range, and no loiter circle does either.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import mavwp

from conftest import SCENARIOS_DIR, planned, scenario_files
from flightcheck.cli import main
from flightcheck.export.mission import is_loiter
from flightcheck.geometry import Arc, arc_point_distance, segment_point_distance, segments_clear
from flightcheck.plan import plan_to_dict
from flightcheck.planning.timing import PathTimer
from flightcheck.planning.vehicles import steady_wind


def _export(scenario_path: Path, out: Path, *extra: str) -> dict[str, tuple[dict[str, Any], str]]:
    assert main(["export", str(scenario_path), "--out", str(out), *extra]) == 0
    return {
        p.stem: (json.loads(p.read_text()), p.with_suffix(".waypoints").read_text())
        for p in sorted(out.glob("*.plan"))
    }


def _distance_to_path(points: np.ndarray, segments: Any) -> np.ndarray:
    """Distance of each point (n, 2) to the nearest segment of the path (exact lines and arcs)."""
    d = np.full(len(points), np.inf)
    for seg in segments:
        if isinstance(seg, Arc):
            row = arc_point_distance(seg.center_m, seg.radius_m, seg.start_angle_rad,
                                     seg.sweep_rad, seg.sign, points)[0]  # fmt: skip
        else:
            row = segment_point_distance(np.array([seg.start_m]), np.array([seg.end_m]), points)[0]
        d = np.minimum(d, row)
    return d


def _turning_step_bound_m(segments: Any, step_deg: float) -> float:
    """How far a turning-step vertex may lie off its arc: r·(1/cos(θ/2) − 1), θ ≤ the step."""
    step = math.radians(step_deg)
    bounds = [s.radius_m * (1 / math.cos(step / 2) - 1) for s in segments if isinstance(s, Arc)]
    return max(bounds, default=0.0)


@scenario_files()
def test_export_round_trips_and_keeps_out_of_every_sam_range(
    scenario_path: Path, tmp_path: Path
) -> None:
    scenario, plan = planned(scenario_path)
    files = _export(scenario_path, tmp_path)
    assert set(files) == {v.vehicle_id for v in plan.vehicles}
    frame = scenario.origin.local_frame()
    centres = np.array([s.position_m for s in scenario.sams]).reshape(-1, 2)
    ranges = np.array([s.range_m for s in scenario.sams])
    for vp in plan.vehicles:
        doc, wpl = files[vp.vehicle_id]
        mission = doc["mission"]
        assert (doc["fileType"], doc["version"], mission["version"]) == ("Plan", 1, 2)
        assert (mission["firmwareType"], mission["vehicleType"]) == (3, 1)
        assert mission["cruiseSpeed"] == pytest.approx(vp.speed_mps)
        assert doc["rallyPoints"]["points"] == []
        home = mission["plannedHomePosition"]
        [en] = frame.en_of_lat_lon(home[0], home[1])
        assert math.dist(en, vp.start_m) < 1e-3 and home[2] == scenario.origin.alt_m
        fence = doc["geoFence"]["circles"]
        assert len(fence) == len(scenario.sams) and not any(c["inclusion"] for c in fence)
        for c, sam in zip(fence, scenario.sams, strict=True):
            [en] = frame.en_of_lat_lon(*c["circle"]["center"])
            assert math.dist(en, sam.position_m) < 1e-3
            assert c["circle"]["radius"] == sam.safe_radius_m(scenario.planner.safety_margin)
        items = mission["items"]
        speed = [it for it in items if it["command"] == 178]
        assert len(speed) == 1 and speed[0]["params"][1] == pytest.approx(vp.speed_mps)
        nav = [it for it in items if it["command"] in (16, 18, 19)]
        alt = vp.altitude.cruise_m if vp.altitude else scenario.vehicle(vp.vehicle_id).altitude_m
        assert all(it["frame"] == 3 and it["params"][6] == alt for it in nav)  # rel. home

        # pymavlink's own reader: home + every item, the same numbers as the .plan
        path = tmp_path / f"{vp.vehicle_id}.waypoints"
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(path)) == len(items) + 1
        assert wpl.startswith("QGC WPL 110\n")
        for k, it in enumerate(items, start=1):
            w = loader.wp(k)
            assert (w.command, w.frame) == (it["command"], it["frame"])
            assert (w.x, w.y, w.z) == pytest.approx(it["params"][4:], abs=1e-9)

        # round trip: the waypoints lie on the planned path within the turning-step bound
        wps = [it["params"] for it in nav if it["command"] == 16]
        back = frame.en_of_lat_lon([p[4] for p in wps], [p[5] for p in wps])
        bound = _turning_step_bound_m(vp.segments, scenario.planner.turn_step_deg)
        assert np.all(_distance_to_path(back, vp.segments) <= bound + 1e-3)
        assert math.dist(back[0], vp.start_m) < 1e-3 and math.dist(back[-1], vp.end_m) < 1e-3
        if not any(is_loiter(s) for s in vp.segments):  # exactly the waypoints the plan flies
            assert np.allclose(back, np.array(vp.waypoints_m), atol=1e-3)

        # no leg between consecutive waypoints enters a SAM range (nor a loiter circle)
        assert segments_clear(back[:-1], back[1:], centres, ranges).all()
        for it in nav:
            if it["command"] == 18:
                [(e, n)] = frame.en_of_lat_lon(it["params"][4], it["params"][5])
                gap = np.hypot(centres[:, 0] - e, centres[:, 1] - n) - ranges
                assert np.all(gap >= abs(it["params"][2]))


def test_loiter_for_px4_is_timed_and_for_ardupilot_counted(tmp_path: Path) -> None:
    path = SCENARIOS_DIR / "loiter-rendezvous.toml"
    scenario, plan = planned(path)
    loiters = [(vp, s) for vp in plan.vehicles for s in vp.segments if is_loiter(s)]
    assert loiters, "the scenario is meant to loiter"
    ardu = _export(path, tmp_path / "a")
    px4 = _export(path, tmp_path / "p", "--firmware", "px4")
    for vp, arc in loiters:
        assert isinstance(arc, Arc)
        [a] = [it for it in ardu[vp.vehicle_id][0]["mission"]["items"] if it["command"] == 18]
        [p] = [it for it in px4[vp.vehicle_id][0]["mission"]["items"] if it["command"] == 19]
        assert px4[vp.vehicle_id][0]["mission"]["firmwareType"] == 12
        assert a["params"][0] == round(arc.sweep_rad / math.tau) >= 1
        t = PathTimer.of((arc,), steady_wind(scenario)).time_s(vp.speed_mps)
        assert p["params"][0] == pytest.approx(t) and t > 0
        sign = 1 if arc.turn == "right" else -1  # MAVLink: positive radius = clockwise
        assert a["params"][2] == p["params"][2] == pytest.approx(sign * arc.radius_m)
        assert a["params"][1] == a["params"][3] == 1  # leave on the tangent to the next point


def test_export_of_a_plan_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = SCENARIOS_DIR / "paper-fig13.toml"
    _, plan = planned(path)
    plan_json = tmp_path / "plan.json"
    plan_json.write_text(json.dumps(plan_to_dict(plan)))
    from_plan = tmp_path / "from-plan"
    assert main(["export", str(plan_json), "--scenario", str(path), "--out", str(from_plan)]) == 0
    direct = _export(path, tmp_path / "direct")
    for vid, (doc, wpl) in direct.items():
        assert (from_plan / f"{vid}.waypoints").read_text() == wpl
        assert json.loads((from_plan / f"{vid}.plan").read_text()) == doc
    capsys.readouterr()


@pytest.mark.parametrize(
    "case",
    ["plan-without-scenario", "plan-of-another-scenario", "infeasible", "out-is-a-file"],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    scenario = SCENARIOS_DIR / "direct-line.toml"
    plan_json = tmp_path / "plan.json"
    plan_json.write_text(json.dumps(plan_to_dict(planned(SCENARIOS_DIR / "paper-fig13.toml")[1])))
    if case == "plan-without-scenario":
        argv = [str(plan_json)]
    elif case == "plan-of-another-scenario":
        argv = [str(plan_json), "--scenario", str(scenario)]
    elif case == "infeasible":
        bad = tmp_path / "infeasible.toml"
        bad.write_text(scenario.read_text() + '\n[[sam]]\nid = "s9"\nposition_m = [20000.0, '
                       '5000.0]\nrange_m = 2000.0\n')  # fmt: skip
        argv = [str(bad)]
    else:
        out.write_text("")
        argv = [str(scenario)]
    assert main(["export", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert not out.exists() or out.is_file()
