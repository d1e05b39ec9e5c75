"""``review`` of real PX4 and ArduPilot logs (``tests/data``, provenance in its README): what flew
is read from the log, turn rate and bank are judged in fixed-wing flight only (a vehicle standing
still, carried, hovering or a rotorcraft is not held to a fixed-wing limit), cut logs are
truncated (at arbitrary byte offsets), positions without an estimate come from the GPS, and a
corrupt file is one line. The golden figures are computed here again, straight from pymavlink's
and pyulog's own records (not through flightcheck's readers).
"""

from __future__ import annotations

import json
import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest
from pymavlink import DFReader, mavutil
from pyulog import ULog

from flightcheck.airframe import G_MPS2, get_airframe
from flightcheck.checks.turn import check_turn_rate
from flightcheck.cli import main
from flightcheck.log.foreign.read import read_foreign
from flightcheck.log.foreign.records import ForeignLogError
from flightcheck.log.foreign.review import review_foreign
from flightcheck.planning.vehicles import steady_wind
from flightcheck.scenario.load import load_scenario

DATA = Path(__file__).parent / "data"
QUADPLANE = DATA / "arduplane-quadplane-sitl.tlog"
CARRIED = DATA / "arduplane-ground-carry.bin"
CUT_PLANE = DATA / "arduplane-cmac-prearm.bin"
COPTER = DATA / "arducopter-3.3-quad-raw-gps.bin"
VTOL_HOP = DATA / "px4-vtol-hop-raw-gps.ulg"
QUAD = DATA / "px4-quadrotor-motor-failure.ulg"
REAL = (QUADPLANE, CARRIED, CUT_PLANE, COPTER, VTOL_HOP, QUAD)
Q_MODES = {17, 18, 19, 20, 21, 22, 23, 25}  # ArduPlane's Q-modes (its mode numbers)
NEVER = {"envelope", "arrival_time", "tracking"}  # never judged of one foreign log (no --plan)


def _scenario(tmp_path: Path, log: Path) -> Path:
    """A one-vehicle scenario (the aerosonde: minimum speed 22 m/s) at the log's first position."""
    first = read_foreign(log)
    path = tmp_path / f"{log.stem}.toml"
    path.write_text(f"""
name = "{log.stem}"
[origin]
lat_deg = {float(first.lat_deg[0])!r}
lon_deg = {float(first.lon_deg[0])!r}
alt_m = {round(float(first.amsl_m[0]))}.0
[[vehicle]]
id = "uav1"
position_m = [0.0, 0.0]
heading_deg = 90.0
altitude_m = 100.0
airframe = "aerosonde"
target = "t1"
[[target]]
id = "t1"
position_m = [2000.0, 0.0]
""")
    return path


def _review(tmp_path: Path, log: Path) -> tuple[int, dict]:
    out = tmp_path / "verdict.json"
    code = main(["review", str(log), "--scenario", str(_scenario(tmp_path, log)), "--json",
                 str(out)])  # fmt: skip
    return code, json.loads(out.read_text())


def _row(doc: dict, check: str) -> dict:
    (row,) = [c for c in doc["checks"] if c["check"] == check]
    return row


# --- independent computations ---------------------------------------------------------------
def _held(t: np.ndarray, t_state: np.ndarray, state: np.ndarray) -> np.ndarray:
    return np.array([state[max(int(np.searchsorted(t_state, x, "right")) - 1, 0)] for x in t])


def _moving_mean(x: np.ndarray, t: np.ndarray, window_s: float) -> np.ndarray:
    """Centred mean over an odd number of samples about ``window_s`` long (cut at the ends)."""
    k = max(1, min(round(window_s / float(np.median(np.diff(t)))), len(x))) | 1
    return np.array([x[max(i - k // 2, 0) : i + k // 2 + 1].mean() for i in range(len(x))])


def _rates_in_runs(t: np.ndarray, course: np.ndarray, judged: np.ndarray, w: float) -> np.ndarray:
    """|course rate| over a centred window of ``w`` s, each window inside its run of judged
    samples (one sample short: towards the next); NaN outside the runs."""
    rate = np.full(t.shape, np.nan)
    i = 0
    while i < len(t):
        if not judged[i]:
            i += 1
            continue
        a = i
        while i + 1 < len(t) and judged[i + 1]:
            i += 1
        b = i
        theta = np.unwrap(course[a : b + 1])
        for j in range(a, b + 1):
            lo = min(k for k in range(a, j + 1) if t[k] >= t[j] - w / 2 - 1e-9)
            hi = max(k for k in range(j, b + 1) if t[k] <= t[j] + w / 2 + 1e-9)
            if lo == hi and hi < b:
                hi += 1
            elif lo == hi and lo > a:
                lo -= 1
            dt = t[hi] - t[lo]
            rate[j] = abs(theta[hi - a] - theta[lo - a]) / dt if dt > 0 else 0.0
        i += 1
    return rate


def _seconds(t: np.ndarray, mask: np.ndarray) -> float:
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    return float(dt[mask].sum())


def _tlog_flight(path: Path) -> dict[str, np.ndarray]:
    """The QuadPlane's positions on its boot clock with its heartbeat state held at each, from
    pymavlink's own reader."""
    conn = mavutil.mavlink_connection(str(path))
    pos, beats, att = [], [], []
    while (m := conn.recv_match(type=["GLOBAL_POSITION_INT", "HEARTBEAT", "ATTITUDE"])) is not None:
        if m.get_type() == "GLOBAL_POSITION_INT":
            pos.append((m._timestamp, m.time_boot_ms * 1e-3, m.vx * 1e-2, m.vy * 1e-2))
        elif m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1 and m.type == 1:
            flying = bool(m.base_mode & 128) and m.system_status in (4, 5, 6)
            beats.append((m._timestamp, flying, m.custom_mode not in Q_MODES))
        elif m.get_type() == "ATTITUDE":
            att.append((m.time_boot_ms * 1e-3, m.roll))
    p, b, a = np.array(pos), np.array(beats), np.array(att)
    zero = p[0, 0] - p[0, 1]  # the link's UNIX time at boot
    _, first = np.unique(p[:, 1], return_index=True)  # one sample per boot time
    p = p[first]
    t = p[:, 1]
    _, first = np.unique(a[:, 0], return_index=True)
    a = a[first]
    return {
        "t": t,
        "vn": p[:, 2],
        "ve": p[:, 3],
        "flying": _held(t, b[:, 0] - zero, b[:, 1]) > 0,
        "plane": _held(t, b[:, 0] - zero, b[:, 2]) > 0,
        "bank": np.interp(t, a[:, 0], a[:, 1]),
    }


def test_a_quadplane_is_judged_in_fixed_wing_flight_only(tmp_path: Path) -> None:
    log = read_foreign(QUADPLANE)
    assert log.vehicle.kind == "VTOL" and "Q_ENABLE" in log.vehicle.source
    code, doc = _review(tmp_path, QUADPLANE)
    assert code == 1 and set(doc["not_applicable"]) == NEVER
    af = get_airframe("aerosonde")
    fl = _tlog_flight(QUADPLANE)
    t, speed = fl["t"] - fl["t"][0], np.hypot(fl["vn"], fl["ve"])
    judged = fl["flying"] & fl["plane"] & (speed >= 0.5 * af.min_speed_mps)
    (entry,) = doc["logs"]
    assert entry["judged_s"] == pytest.approx(_seconds(t, judged), abs=1e-9)
    assert 60.0 < entry["judged_s"] < 100.0 and entry["vehicle_type"] == "VTOL"
    # turn rate: the flight path's (calm air: the ground velocity's course) over the roll-in time
    w = max(1.0, af.max_bank_deg / af.roll_rate_limit_dps)
    rate = _rates_in_runs(t, np.arctan2(fl["ve"], fl["vn"]), judged, w)
    va = _moving_mean(np.maximum(speed, 1.0), t, w)
    thr = G_MPS2 * math.tan(math.radians(af.max_bank_deg)) / va * 1.05
    worst = int(np.nanargmax(np.where(judged, rate / thr, np.nan)))
    turn = _row(doc, "turn_rate")
    assert not turn["passed"] and turn["t_s"] == pytest.approx(t[worst], abs=1e-9)
    assert turn["value"] == pytest.approx(math.degrees(rate[worst]), rel=1e-9)
    assert turn["limit"] == pytest.approx(math.degrees(thr[worst]), rel=1e-9)
    assert f"max flight-path turn rate {math.degrees(np.nanmax(rate)):.2f} deg/s" in turn["detail"]
    assert f"judged {_seconds(t, judged):.0f} s of {t[-1]:.0f} s" in turn["detail"]
    bank = _row(doc, "bank")
    smoothed = np.abs(_moving_mean(fl["bank"], t, 1.0))
    assert bank["value"] == pytest.approx(math.degrees(np.max(smoothed[judged])), rel=1e-9)
    assert not bank["passed"] and 45.0 < bank["value"] < 50.0  # CIRCLE at ArduPlane's 45°
    # judged whole, the hover and the landing would count: rates of hundreds of degrees/second
    review = review_foreign([str(QUADPLANE)], load_scenario(_scenario(tmp_path, QUADPLANE)),
                            plan=None)  # fmt: skip
    vehicle = review.scenario.vehicles[0]
    whole = check_turn_rate(review.traces[0], vehicle, af, wind=steady_wind(review.scenario))
    found = re.search(r"max flight-path turn rate ([0-9.]+) deg/s", whole.detail)
    assert math.degrees(np.nanmax(rate)) < 30.0 and found and float(found.group(1)) > 100.0


def test_a_plane_carried_on_the_ground_is_not_judged(tmp_path: Path) -> None:
    """ArduPlane's isFlying is set a fifth of the time it is carried: the speed says otherwise."""
    df = mavutil.mavlink_connection(str(CARRIED))
    flying, speeds = [], []
    while (m := df.recv_match(type=["STAT", "XKF1"])) is not None:
        if m.get_type() == "STAT":
            flying.append(m.isFlying)
        elif m.C == 0:
            speeds.append(math.hypot(m.VN, m.VE))
    assert 0.1 < np.mean(flying) < 0.5 and max(speeds) < 0.5 * 22.0
    _, doc = _review(tmp_path, CARRIED)
    for check in ("turn_rate", "bank"):
        row = _row(doc, check)
        assert row["status"] == "n/a" and row["passed"] is None and row["value"] is None
        assert row["detail"].startswith("no flight to judge") and "STAT.isFlying" in row["detail"]
    assert doc["logs"][0]["vehicle_type"] == "fixed wing" and doc["logs"][0]["judged_s"] == 0.0
    # judged whole, as before, the course of a walk passed for a turn of ~200 deg/s
    review = review_foreign([str(CARRIED)], load_scenario(_scenario(tmp_path, CARRIED)), plan=None)
    af = get_airframe("aerosonde")
    whole = check_turn_rate(review.traces[0], review.scenario.vehicles[0], af,
                            wind=steady_wind(review.scenario))  # fmt: skip
    assert whole.value > 100.0


@pytest.mark.parametrize(("log", "said"), [(QUAD, "vehicle_status.system_type 2 (quadrotor)"),
                                            (COPTER, 'MSG "APM:Copter V3.3-dev')])  # fmt: skip
def test_a_rotorcraft_is_held_to_no_fixed_wing_limit(log: Path, said: str, tmp_path: Path) -> None:
    if log.suffix == ".ulg":
        status = ULog(str(log), ["vehicle_status"]).get_dataset("vehicle_status").data
        assert set(status["system_type"]) == {2} and set(status["is_rotary_wing"]) == {1}
    _, doc = _review(tmp_path, log)
    assert set(doc["not_applicable"]) == NEVER | {"turn_rate", "bank"}
    for check in ("turn_rate", "bank"):
        assert _row(doc, check)["passed"] is None and said in _row(doc, check)["detail"]
        assert "rotorcraft" in _row(doc, check)["detail"]
    assert doc["logs"][0]["vehicle_type"] == "rotorcraft"


def test_raw_gps_where_the_log_has_no_position_estimate(tmp_path: Path) -> None:
    ulog = ULog(str(VTOL_HOP), ["vehicle_gps_position", "vehicle_local_position"])
    assert not ulog.get_dataset("vehicle_local_position").data["xy_valid"].any()
    gps = ulog.get_dataset("vehicle_gps_position").data
    fix = gps["fix_type"] >= 3
    log = read_foreign(VTOL_HOP)
    assert log.raw_gps and "vehicle_gps_position" in log.position_source
    assert np.array_equal(log.lat_deg, gps["lat"][fix] * 1e-7)
    assert np.array_equal(log.lon_deg, gps["lon"][fix] * 1e-7)
    assert np.array_equal(log.amsl_m, gps["alt"][fix] * 1e-3)
    df = DFReader.DFReader_binary(str(COPTER))
    fixes = []
    while (m := df.recv_match(type="GPS")) is not None:
        if m.Status >= 3:
            fixes.append((m.Lat, m.Lng))
    copter = read_foreign(COPTER)
    assert copter.raw_gps and copter.position_source.startswith("GPS")
    assert np.allclose(np.column_stack((copter.lat_deg, copter.lon_deg)), fixes, rtol=0, atol=1e-12)
    for log_path in (VTOL_HOP, COPTER):
        _, doc = _review(tmp_path, log_path)
        assert doc["logs"][0]["raw_gps"] is True
        judged = [c for c in doc["checks"] if c["status"] != "n/a"]
        assert judged and all("positions are raw GPS" in c["detail"] for c in judged)


def test_a_vtol_that_never_flew_as_a_plane_is_not_judged(tmp_path: Path) -> None:
    land = ULog(str(VTOL_HOP), ["vehicle_land_detected"]).get_dataset("vehicle_land_detected")
    assert not land.data["landed"].all()  # it did leave the ground (in multicopter flight)
    _, doc = _review(tmp_path, VTOL_HOP)
    for check in ("turn_rate", "bank"):
        detail = _row(doc, check)["detail"]
        assert _row(doc, check)["status"] == "n/a" and detail.startswith("no flight to judge")
        assert "in fixed-wing flight (vehicle_status.vehicle_type" in detail
    assert doc["logs"][0]["vehicle_type"] == "VTOL"


def test_a_cut_dataflash_log_is_truncated(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    df = DFReader.DFReader_binary(str(CUT_PLANE))
    last = max((df.offsets[m][-1], m) for m in range(256) if df.counts[m])
    assert last[0] + df.formats[last[1]].len > CUT_PLANE.stat().st_size  # its last record is cut
    code, doc = _review(tmp_path, CUT_PLANE)
    printed = capsys.readouterr().out
    assert code == 1 and doc["truncated"] is True and doc["passed"] is False
    assert doc["logs"][0]["truncated"] is True
    assert f"{CUT_PLANE}: truncated log (its last message is cut)" in printed


# --- cut at arbitrary byte offsets ----------------------------------------------------------
def _boundaries(path: Path) -> set[int]:
    """Every offset at which a whole message ends, found by walking the file's framing."""
    data = path.read_bytes()
    ends = {len(data)}
    if path.suffix == ".ulg":  # 16-byte header, then (uint16 size, uint8 type, body)…
        pos = 16
        while pos + 3 <= len(data):
            ends.add(pos)
            pos += 3 + struct.unpack_from("<H", data, pos)[0]
    elif path.suffix == ".tlog":  # 8-byte time, then a MAVLink 1 or 2 packet
        pos = 0
        while pos < len(data):
            ends.add(pos)
            v2 = data[pos + 8] == 0xFD
            pos += 8 + (12 + data[pos + 9] + (13 if data[pos + 10] & 1 else 0) if v2 else
                        8 + data[pos + 9])  # fmt: skip
    else:  # DataFlash: the records pymavlink indexed
        df = DFReader.DFReader_binary(str(path))
        for m in range(256):
            if df.counts[m]:
                ends.update(o + df.formats[m].len for o in df.offsets[m])
                ends.update(df.offsets[m])
    return ends


@pytest.mark.parametrize("log", REAL, ids=[p.name for p in REAL])
def test_a_log_cut_anywhere_is_truncated_or_one_line(log: Path, tmp_path: Path) -> None:
    data = log.read_bytes()
    ends = _boundaries(log)
    rng = np.random.default_rng(23)
    offsets = [int(x) for x in rng.integers(64, len(data), 5)]
    offsets += [min(e for e in ends if e > len(data) // 2)]  # one whole-message cut
    for at in offsets:
        cut = tmp_path / f"cut{log.suffix}"
        cut.write_bytes(data[:at])
        expect_cut = at not in ends
        try:
            got = read_foreign(cut)
        except ForeignLogError as exc:
            text = str(exc)
            assert "\n" not in text and text.startswith(str(cut)), text
            assert ("corrupt or cut" in text) == expect_cut, (at, text)
            continue
        assert got.truncated == expect_cut, (log.name, at)


def test_a_corrupt_ulog_is_one_line_and_nothing_on_stdout(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """pyulog prints "File corruption detected…" on stdout for a file cut in its definitions:
    the user sees one error line only, naming the file as corrupt or cut."""
    scenario = _scenario(tmp_path, VTOL_HOP)
    data = VTOL_HOP.read_bytes()
    for at in (200, 348, 1024, 5000):
        cut = tmp_path / f"cut-{at}.ulg"
        cut.write_bytes(data[:at])
        assert main(["review", str(cut), "--scenario", str(scenario)]) == 2
        out, err = capfd.readouterr()
        assert out == "", out
        assert err.count("\n") == 1 and err.startswith(f"error: {cut}: corrupt or cut PX4 ULog")
        assert "Traceback" not in err


def test_a_damaged_dataflash_log_says_so_and_nothing_leaks(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """pymavlink's compiled indexer writes "bad header …" to the process's stderr for every
    byte it skips: the review says the log is damaged in its own line instead; a file that is
    garbage after its first header is one error line."""
    scenario = _scenario(tmp_path, CARRIED)
    capfd.readouterr()
    data = CARRIED.read_bytes()
    garbled = tmp_path / "garbled.bin"
    garbled.write_bytes(data[:50_000] + np.random.default_rng(1).bytes(3000) + data[50_000:])
    assert main(["review", str(garbled), "--scenario", str(scenario)]) == 1  # the arrival fails
    out, err = capfd.readouterr()
    assert err == "" and "damaged: pymavlink skipped bad bytes (bad header" in out
    garbage = tmp_path / "garbage.bin"
    garbage.write_bytes(b"\xa3\x95\x80" + np.random.default_rng(2).bytes(5000))
    assert main(["review", str(garbage), "--scenario", str(scenario)]) == 2
    out, err = capfd.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith(f"error: {garbage}: corrupt or cut ArduPilot DataFlash")
