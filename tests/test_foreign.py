"""``review``/``view`` of other autopilots' logs: MAVLink telemetry logs written by pymavlink's own
encoder and DataFlash logs packed as ArduPilot packs them (a clean flight passes; one that
crosses into a SAM range fails ``nfz_clearance`` by the depth of the incursion; one that turns
too fast fails ``turn_rate``), checks a log cannot support reported not applicable, several logs
on one clock, and the real PX4 and ArduPlane logs of ``shared/reallogs`` (skipped without them).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from _foreign_logs import (
    flight_along,
    parked_then,
    straight,
    write_dataflash,
    write_tlog,
    write_ulog,
)
from conftest import REPO_DIR
from flightcheck.airframe import get_airframe
from flightcheck.checks.turn import check_turn_rate
from flightcheck.cli import main
from flightcheck.log.foreign.read import read_foreign
from flightcheck.log.foreign.review import review_foreign
from flightcheck.plan import plan_to_dict
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.vehicles import steady_wind
from flightcheck.scenario.load import load_scenario, parse_scenario
from flightcheck.verdict import verdict_from_dict

# shared/ lies beside the repository (a clone, CI's too) or beside the worktrees' folder
REAL_LOGS = next(
    (p for p in (REPO_DIR.parent / "shared" / "reallogs", REPO_DIR.parent.parent / "shared" /
                 "reallogs") if p.is_dir()),
    REPO_DIR.parent / "shared" / "reallogs",
)  # fmt: skip
SCENARIO = """
name = "foreign"
[origin]
lat_deg = 31.25
lon_deg = 32.30
alt_m = 20.0
[[sam]]
id = "sam1"
position_m = [5000.0, 1500.0]
range_m = 1000.0
[[vehicle]]
id = "uav1"
position_m = [0.0, 0.0]
heading_deg = 90.0
altitude_m = 1000.0
airframe = "c172x"
target = "t1"
[[target]]
id = "t1"
position_m = [10000.0, 0.0]
"""
NA = {"envelope", "arrival_time"}  # never supported by a foreign log (and the rendezvous, with one)


@pytest.fixture
def scenario_path(tmp_path: Path) -> Path:
    path = tmp_path / "foreign.toml"
    path.write_text(SCENARIO)
    return path


def _dip(depth_m: float) -> object:
    """Straight east, dipping towards the SAM so as to pass ``depth_m`` inside its range."""
    t = np.arange(0.0, 200.0, 0.1)
    x = 50.0 * t
    y_min = 1500.0 - (1000.0 - depth_m)
    return flight_along(t, x, y_min * np.exp(-(((x - 5000.0) / 1500.0) ** 2)), up_m=1000.0)


def _circle(rate_dps: float) -> object:
    """Straight east with one full turn at ``rate_dps`` (50 m/s) on the way."""
    w, v = math.radians(rate_dps), 50.0
    r = v / w
    t = np.arange(0.0, 200.0, 0.1)
    t_turn = 2 * math.pi / w
    t1 = 60.0  # the turn starts here, at (3000, 0), to the left (north)
    s = np.clip(t - t1, 0.0, t_turn)
    a = w * s
    x = np.where(t < t1, v * t, np.where(t < t1 + t_turn, 3000.0 + r * np.sin(a),
                                         3000.0 + v * (t - t1 - t_turn)))  # fmt: skip
    y = np.where((t >= t1) & (t < t1 + t_turn), r * (1 - np.cos(a)), 0.0)
    return flight_along(t, x, y, up_m=1000.0)


def _review(tmp_path: Path, scenario_path: Path, log: Path, *extra: str) -> tuple[int, dict]:
    out = tmp_path / "verdict.json"
    code = main(["review", str(log), "--scenario", str(scenario_path), "--json", str(out), *extra])
    return code, json.loads(out.read_text())


def _check(doc: dict, name: str) -> dict:
    (row,) = [c for c in doc["checks"] if c["check"] == name]
    return row


def test_a_clean_flight_passes_with_what_the_log_cannot_show_not_applicable(
    tmp_path: Path, scenario_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = load_scenario(scenario_path)
    log = tmp_path / "clean.tlog"
    write_tlog(log, scenario.origin, straight(0.0, 10000.0), mission=((16, 0.0, 0.0),
               (16, 10000.0, 0.0)))  # fmt: skip
    code, doc = _review(tmp_path, scenario_path, log)
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert doc["passed"] and doc["failing"] == []
    assert set(doc["not_applicable"]) == NA | {"tracking"}  # no --plan
    for name in NA | {"tracking"}:
        row = _check(doc, name)
        assert row["status"] == "n/a" and row["passed"] is None and row["value"] is None
    for name in ("turn_rate", "bank", "nfz_clearance", "arrival"):
        assert _check(doc, name)["passed"] is True and _check(doc, name)["status"] == "pass"
    assert _check(doc, "nfz_clearance")["value"] == pytest.approx(500.0, abs=0.5)
    assert _check(doc, "arrival")["value"] < 10.0
    verdict = verdict_from_dict(doc)
    assert verdict.passed and set(verdict.not_applicable) == NA | {"tracking"}
    (entry,) = doc["logs"]
    assert entry["format"] == "MAVLink telemetry log" and entry["mission_items"] == 2
    assert entry["attitude_source"] == "ATTITUDE.roll"
    assert "n/a" in printed and "not applicable" in printed.splitlines()[-1]

    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(plan_to_dict(plan_mission(scenario))))
    code, doc = _review(tmp_path, scenario_path, log, "--plan", str(plan))
    assert code == 0 and set(doc["not_applicable"]) == NA
    assert _check(doc, "tracking")["passed"] and _check(doc, "tracking")["value"] < 1.0


def test_a_flight_into_a_sam_range_fails_by_the_depth(tmp_path: Path, scenario_path: Path) -> None:
    scenario = load_scenario(scenario_path)
    log = tmp_path / "dip.tlog"
    write_tlog(log, scenario.origin, _dip(300.0))
    code, doc = _review(tmp_path, scenario_path, log)
    assert code == 1 and doc["failing"] == ["nfz_clearance"]
    assert _check(doc, "nfz_clearance")["value"] == pytest.approx(-300.0, abs=1.0)


def test_a_flight_that_turns_too_fast_fails_turn_rate(tmp_path: Path, scenario_path: Path) -> None:
    scenario = load_scenario(scenario_path)
    log = tmp_path / "circle.tlog"
    write_tlog(log, scenario.origin, _circle(20.0))
    code, doc = _review(tmp_path, scenario_path, log)
    assert code == 1 and "turn_rate" in doc["failing"]
    row = _check(doc, "turn_rate")
    assert row["value"] == pytest.approx(20.0, rel=0.02)
    limit = math.degrees(9.80665 * math.tan(math.radians(30.0)) / 50.0) * 1.05  # c172x, 30°
    assert row["limit"] == pytest.approx(limit, rel=0.01)
    gentle = tmp_path / "gentle.tlog"
    write_tlog(gentle, scenario.origin, _circle(4.0))  # inside the limit: passes
    code, doc = _review(tmp_path, scenario_path, gentle)
    assert _check(doc, "turn_rate")["passed"] and _check(doc, "bank")["passed"]


def test_only_flight_is_judged(tmp_path: Path, scenario_path: Path) -> None:
    """30 s standing on the ground (the course of centimetre jitter turns at hundreds of degrees
    per second) before a gentle turn: judged in flight only, the detail says how much; the
    ground alone is nothing to judge."""
    scenario = load_scenario(scenario_path)
    fl = parked_then(_circle(4.0), 30.0)
    for armed_on_the_ground in (False, True):  # left out by the heartbeat, else by the speed
        log = tmp_path / f"parked-{armed_on_the_ground}.tlog"
        write_tlog(log, scenario.origin, fl, disarmed_until_s=-1.0 if armed_on_the_ground else 30.0)
        code, doc = _review(tmp_path, scenario_path, log)
        assert code == 1  # the arrival: the target lies beyond the end of the log
        turn, bank = _check(doc, "turn_rate"), _check(doc, "bank")
        assert turn["passed"] and bank["passed"] and doc["failing"] == ["arrival"], turn["detail"]
        assert "max heading rate 4.0" in turn["detail"]  # the nose's too, in flight only
        assert turn["value"] == pytest.approx(4.0, rel=0.02) and turn["t_s"] > 30.0
        assert "judged 200 s of 230 s: " in turn["detail"] and "20.0 m/s or more" in turn["detail"]
        assert "in the air (HEARTBEAT: armed, MAV_STATE_ACTIVE)" in turn["detail"]
        assert doc["logs"][0]["judged_s"] == pytest.approx(200.0, abs=0.2)
    review = review_foreign([str(log)], scenario, plan=None)
    whole = check_turn_rate(review.traces[0], scenario.vehicles[0], get_airframe("c172x"),
                            wind=steady_wind(scenario))  # fmt: skip
    assert not whole.passed and whole.value > 50.0  # judged whole, the ground fails it
    ground = tmp_path / "ground.tlog"
    taxi = parked_then(straight(0.0, 20.0, speed=0.5), 30.0)  # then 40 s of taxiing at 0.5 m/s
    write_tlog(ground, scenario.origin, taxi, disarmed_until_s=999.0)
    _, doc = _review(tmp_path, scenario_path, ground)
    for name in ("turn_rate", "bank"):
        row = _check(doc, name)
        assert row["status"] == "n/a" and row["detail"].startswith("no flight to judge: the log ")


def test_a_vtol_is_judged_as_a_plane_only(tmp_path: Path, scenario_path: Path) -> None:
    """The 20 °/s turn (too fast for the c172x's 30°) flown as a multicopter is not judged; as a
    plane it fails."""
    scenario = load_scenario(scenario_path)
    fl = _circle(20.0)  # the turn from t = 60 s to 78 s
    hover = (fl.t_s >= 55.0) & (fl.t_s <= 85.0)
    write_ulog(tmp_path / "mc.ulg", scenario.origin, fl, vtol_as_plane=~hover)
    code, doc = _review(tmp_path, scenario_path, tmp_path / "mc.ulg")
    turn = _check(doc, "turn_rate")
    assert turn["passed"] and _check(doc, "bank")["passed"], turn["detail"]
    assert "in fixed-wing flight (vehicle_status.vehicle_type" in turn["detail"]
    assert doc["logs"][0]["vehicle_type"] == "VTOL"
    write_ulog(tmp_path / "fw.ulg", scenario.origin, fl, vtol_as_plane=np.ones(fl.t_s.shape, bool))
    code, doc = _review(tmp_path, scenario_path, tmp_path / "fw.ulg")
    assert code == 1 and {"turn_rate", "bank"} <= set(doc["failing"])
    assert _check(doc, "turn_rate")["value"] == pytest.approx(20.0, rel=0.02)


def test_dataflash_reads_as_the_tlog_does(tmp_path: Path, scenario_path: Path) -> None:
    scenario = load_scenario(scenario_path)
    fl = _dip(300.0)
    write_dataflash(tmp_path / "dip.bin", scenario.origin, fl, mission=((16, 0.0, 0.0),))
    write_tlog(tmp_path / "dip.tlog", scenario.origin, fl)
    a, b = read_foreign(tmp_path / "dip.bin"), read_foreign(tmp_path / "dip.tlog")
    assert a.format == "ArduPilot DataFlash" and a.t_s.size == b.t_s.size == fl.t_s.size
    assert np.allclose(a.lat_deg, b.lat_deg, atol=2e-7) and np.allclose(a.lon_deg, b.lon_deg)
    assert np.allclose(a.vel_north_mps, b.vel_north_mps, atol=0.01)
    assert a.roll is not None and np.allclose(a.roll.values, fl.bank_rad, atol=2e-4)
    assert a.utc_start_s is not None and [c.command for c in a.mission] == [16]
    code, doc = _review(tmp_path, scenario_path, tmp_path / "dip.bin")
    assert code == 1 and doc["failing"] == ["nfz_clearance"]
    assert _check(doc, "nfz_clearance")["value"] == pytest.approx(-300.0, abs=1.0)


def test_ulog_local_positions_around_their_reference(tmp_path: Path, scenario_path: Path) -> None:
    scenario = load_scenario(scenario_path)
    fl = _circle(20.0)
    write_ulog(tmp_path / "circle.ulg", scenario.origin, fl)
    log = read_foreign(tmp_path / "circle.ulg")
    assert log.format == "PX4 ULog" and "vehicle_local_position" in log.position_source
    trace = review_foreign([str(tmp_path / "circle.ulg")], scenario, plan=None).traces[0]
    assert np.allclose(trace.east_m, fl.east_m, atol=0.01)  # NED around the origin, back to ENU
    assert np.allclose(trace.north_m, fl.north_m, atol=0.01)
    assert np.allclose(trace.bank_rad, fl.bank_rad, atol=1e-6)  # from the quaternion
    assert log.utc_start_s is not None and log.airspeed is not None
    code, doc = _review(tmp_path, scenario_path, tmp_path / "circle.ulg")
    assert code == 1 and {"turn_rate", "bank"} <= set(doc["failing"])  # (and short of t1)
    assert _check(doc, "turn_rate")["value"] == pytest.approx(20.0, rel=0.02)


def test_several_logs_several_vehicles_on_one_clock(tmp_path: Path) -> None:
    text = (
        SCENARIO.replace('name = "foreign"', 'name = "two"')
        + """
[[vehicle]]
id = "uav2"
position_m = [0.0, -2000.0]
heading_deg = 90.0
altitude_m = 1000.0
airframe = "c172x"
target = "t2"
[[target]]
id = "t2"
position_m = [10000.0, -2000.0]
[mission]
rendezvous = true
"""
    )
    scenario = parse_scenario(text, path="two.toml")
    write_tlog(tmp_path / "uav2.tlog", scenario.origin, straight(0.0, 10000.0, y=-2000.0),
               utc0_s=1.7e9 + 5.0, sysid=2)  # fmt: skip
    write_tlog(tmp_path / "uav1.tlog", scenario.origin, straight(0.0, 10000.0), utc0_s=1.7e9)
    review = review_foreign([str(tmp_path / "uav2.tlog"), str(tmp_path / "uav1.tlog")], scenario,
                            plan=None)  # fmt: skip
    by_id = {tr.vehicle_id: tr for tr in review.traces}
    assert review.common_clock and by_id["uav1"].t_s[0] == 0.0
    assert by_id["uav2"].t_s[0] == pytest.approx(5.0)
    assert by_id["uav2"].north_m.mean() == pytest.approx(-2000.0, abs=0.01)
    assert review.verdict.passed
    mission = [c for c in review.verdict.checks if c.vehicle is None]
    assert [(c.check, c.applicable) for c in mission] == [
        ("rendezvous", False),
        ("separation", True),
    ]
    # 2 km apart across track; uav2 starts 5 s later on its clock, so 5 s × 50 m/s behind (the
    # tlog's positions are whole 1e-7 degrees: about a centimetre)
    separation = mission[1].value
    assert mission[1].passed and separation == pytest.approx(math.hypot(2000.0, 250.0), abs=0.05)
    assert set(review.verdict.not_applicable) == {
        "envelope",
        "arrival_time",
        "rendezvous",
        "tracking",
    }


@pytest.mark.parametrize("content", [b"not a log at all\n", b"\x89MCAP0\r\n"])
def test_a_file_that_is_not_a_log_is_one_line_exit_2(
    content: bytes, tmp_path: Path, scenario_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "x.tlog"
    bad.write_bytes(content)
    assert main(["review", str(bad), "--scenario", str(scenario_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err


def test_a_foreign_log_needs_its_scenario(
    tmp_path: Path, scenario_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "clean.tlog"
    write_tlog(log, load_scenario(scenario_path).origin, straight(0.0, 1000.0))
    assert main(["review", str(log)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {log}: a MAVLink telemetry log: review it with --scenario SCENARIO"]


def test_view_shows_a_foreign_log(tmp_path: Path, scenario_path: Path) -> None:
    log = tmp_path / "circle.tlog"
    write_tlog(log, load_scenario(scenario_path).origin, _circle(20.0))
    out = tmp_path / "foreign.rrd"
    assert main(["view", str(log), "--scenario", str(scenario_path), "--save", str(out)]) == 0
    assert out.stat().st_size > 10_000


# --- the real logs (shared/reallogs: not in the repository, so skipped where absent) ---------
def _real(name: str) -> Path:
    path = REAL_LOGS / name
    if not path.exists():
        pytest.skip(f"{path}: the real autopilot logs of shared/reallogs are not on this machine")
    return path


def test_real_px4_ulog_local_positions_without_attitude(tmp_path: Path) -> None:
    log = read_foreign(_real("px4-fixedwing-ekf-selector-whipsaw.ulg"))
    assert log.format == "PX4 ULog" and "vehicle_local_position" in log.position_source
    assert log.t_s.size > 4000 and 400 < log.duration_s < 500
    assert np.all(np.abs(log.lat_deg - 41.901) < 0.01) and np.all(
        np.abs(log.lon_deg + 87.705) < 0.01
    )
    assert log.roll is None and log.airspeed is None and log.yaw is not None  # heading only
    assert log.vehicle.kind == "fixed wing" and "system_type 1" in log.vehicle.source
    assert log.in_air is not None and "arming_state" in log.in_air.source and not log.truncated
    text = SCENARIO.replace("31.25", "41.901").replace("32.30", "-87.705").replace("20.0", "180.0")
    review = review_foreign([str(log.path)], parse_scenario(text, path="px4.toml"), plan=None)
    assert set(review.verdict.not_applicable) == NA | {"bank", "tracking"}
    assert {c.check for c in review.verdict.checks if c.applicable} == {
        "turn_rate", "nfz_clearance", "arrival"}  # fmt: skip


def test_real_arduplane_dataflash_logs() -> None:
    cmac = read_foreign(_real("arduplane-cmac-prearm.bin"))
    assert [c.command for c in cmac.mission] == [16, 22, 16, 16, 16, 16, 177, 189, 16, 16, 16, 21]
    assert cmac.position_source == "POS" and abs(cmac.lat_deg[0] + 35.3626) < 1e-3
    assert cmac.truncated and cmac.vehicle.kind == "fixed wing"  # cut at 64 KiB
    carry = read_foreign(_real("arduplane-ground-carry.bin"))
    assert carry.t_s.size > 900 and carry.roll is not None and carry.airspeed is None
    assert carry.vel_north_mps is not None
    assert np.hypot(carry.vel_north_mps, carry.vel_east_mps).max() < 3.0  # carried on the ground
    assert (
        not carry.truncated and carry.in_air is not None and carry.in_air.source == "STAT.isFlying"
    )
