"""Foreign autopilot logs written for the tests (and the benchmark): flights given in the local
frame, written as a MAVLink telemetry log by pymavlink's own encoder (a fixed-wing HEARTBEAT at
1 Hz; GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD at the sample rate) or as an ArduPilot DataFlash
log (FMT records, then POS, ATT, XKF1, GPS and CMD messages, packed as ArduPilot packs them).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flightcheck.scenario.model import Origin

G = 9.80665


@dataclass(frozen=True)
class Flight:
    """A flight in the local frame: positions, ground velocity, bank, nose heading, airspeed."""

    t_s: np.ndarray
    east_m: np.ndarray
    north_m: np.ndarray
    up_m: np.ndarray
    vel_east_mps: np.ndarray
    vel_north_mps: np.ndarray
    bank_rad: np.ndarray
    heading_rad: np.ndarray
    airspeed_mps: np.ndarray


def flight_along(t_s: np.ndarray, east: np.ndarray, north: np.ndarray, *, up_m: float) -> Flight:
    """A coordinated flight in calm air along the given track: velocity by differencing, bank
    from the turn rate (tan φ = V·ω/g), nose along the track."""
    ve, vn = np.gradient(east, t_s), np.gradient(north, t_s)
    course = np.unwrap(np.arctan2(ve, vn))
    omega = np.gradient(course, t_s)
    v = np.hypot(ve, vn)
    return Flight(
        t_s,
        east,
        north,
        np.full(t_s.shape, up_m),
        ve,
        vn,
        np.arctan(v * omega / G),
        np.mod(course, math.tau),
        v,
    )


def straight(
    x0: float,
    x1: float,
    *,
    speed: float = 50.0,
    hz: float = 10.0,
    y: float = 0.0,
    up_m: float = 1000.0,
) -> Flight:
    t = np.arange(0.0, (x1 - x0) / speed, 1.0 / hz)
    return flight_along(t, x0 + speed * t, np.full(t.shape, y), up_m=up_m)


def parked_then(fl: Flight, parked_s: float, *, seed: int = 0) -> Flight:
    """``parked_s`` of standing at the start first (positions jittering by a centimetre, as a
    receiver's do: velocities of a few cm/s in any direction), then ``fl``, later by as much."""
    rng = np.random.default_rng(seed)
    tp = np.arange(0.0, parked_s, 0.1)
    jitter = rng.normal(0.0, 0.01, (2, tp.size))
    t = np.concatenate((tp, fl.t_s + parked_s))
    east = np.concatenate((fl.east_m[0] + jitter[0], fl.east_m))
    north = np.concatenate((fl.north_m[0] + jitter[1], fl.north_m))
    moving = flight_along(t, east, north, up_m=0.0)
    up = np.concatenate((np.zeros(tp.size), fl.up_m))  # on the ground, at the origin's height
    bank = np.where(t < parked_s, 0.0, moving.bank_rad)
    return Flight(t, east, north, up, moving.vel_east_mps, moving.vel_north_mps, bank,
                  moving.heading_rad, moving.airspeed_mps)  # fmt: skip


def write_tlog(
    path: Path,
    origin: Origin,
    fl: Flight,
    *,
    utc0_s: float = 1.7e9,
    sysid: int = 1,
    mission: tuple[tuple[int, float, float], ...] = (),
    disarmed_until_s: float = -math.inf,
) -> None:
    """``fl`` as a MAVLink 2 telemetry log, ``mission`` (command, east, north) as
    MISSION_ITEM_INT messages before the flight; the heartbeats say disarmed and standing by
    before ``disarmed_until_s``."""
    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    frame = origin.local_frame()
    lat, lon, h = frame.geodetic_arrays(fl.east_m, fl.north_m, fl.up_m)
    out = bytearray()

    def put(t: float, msg: object) -> None:
        out.extend(struct.pack(">Q", round((utc0_s + t) * 1e6)))
        out.extend(msg.pack(mav))  # type: ignore[attr-defined]

    for seq, (cmd, e, n) in enumerate(mission):
        la, lo, _ = frame.to_geodetic(e, n, 0.0)
        put(
            0.0,
            mav.mission_item_int_encode(
                255, 0, seq, 3, cmd, 0, 1, 0, 0, 0, 0, round(la * 1e7), round(lo * 1e7), 1000.0
            ),
        )
    last_beat = -math.inf
    for i, t in enumerate(fl.t_s):
        if t - last_beat >= 1.0:
            # MAV_TYPE 1 fixed wing, ArduPilot; armed (128) in AUTO (custom mode 10), active (4);
            # else disarmed, standby (3)
            armed = t >= disarmed_until_s
            put(t, mav.heartbeat_encode(1, 3, 128 | 1 if armed else 1, 10, 4 if armed else 3))
            last_beat = t
        ms = round(t * 1000)
        put(
            t,
            mav.global_position_int_encode(
                ms,
                round(lat[i] * 1e7),
                round(lon[i] * 1e7),
                round(h[i] * 1000),
                round((h[i] - origin.alt_m) * 1000),
                round(fl.vel_north_mps[i] * 100),
                round(fl.vel_east_mps[i] * 100),
                0,
                round(math.degrees(fl.heading_rad[i]) * 100),
            ),
        )
        put(
            t,
            mav.attitude_encode(
                ms, fl.bank_rad[i], 0.0, _pi_wrap(fl.heading_rad[i]), 0.0, 0.0, 0.0
            ),
        )
        put(
            t,
            mav.vfr_hud_encode(
                fl.airspeed_mps[i],
                float(np.hypot(fl.vel_east_mps[i], fl.vel_north_mps[i])),
                round(math.degrees(fl.heading_rad[i])) % 360,
                50,
                h[i],
                0.0,
            ),
        )
    path.write_bytes(bytes(out))


def _pi_wrap(a: float) -> float:
    return (a + math.pi) % math.tau - math.pi


# --- DataFlash -----------------------------------------------------------------------------
_FORMATS = {  # type: (name, format, columns)
    0x80: ("FMT", "BBnNZ", "Type,Length,Name,Format,Columns"),
    201: ("POS", "QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt"),
    202: ("ATT", "QccccCCCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw"),
    203: ("XKF1", "QBff", "TimeUS,C,VN,VE"),
    204: ("GPS", "QBIHBcLLefff", "TimeUS,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ"),
    205: ("CMD", "QHHHffffLLf", "TimeUS,CTot,CNum,CId,Prm1,Prm2,Prm3,Prm4,Lat,Lng,Alt"),
    206: ("IMU", "QIffffff", "TimeUS,TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"),
}
_STRUCT = {
    "B": "B",
    "n": "4s",
    "N": "16s",
    "Z": "64s",
    "Q": "Q",
    "L": "i",
    "f": "f",
    "c": "h",
    "C": "H",
    "I": "I",
    "H": "H",
    "e": "i",
}


def _packer(fmt: str) -> struct.Struct:
    return struct.Struct("<" + "".join(_STRUCT[c] for c in fmt))


def write_dataflash(
    path: Path,
    origin: Origin,
    fl: Flight,
    *,
    boot_s: float = 30.0,
    mission: tuple[tuple[int, float, float], ...] = (),
    imu_hz: float = 0.0,
) -> None:
    """``fl`` as an ArduPilot DataFlash log (TimeUS from ``boot_s`` on; GPS week 2300)."""
    frame = origin.local_frame()
    lat, lon, h = frame.geodetic_arrays(fl.east_m, fl.north_m, fl.up_m)
    packers = {k: _packer(f) for k, (_, f, _) in _FORMATS.items()}
    out = bytearray()

    def put(mtype: int, *values: object) -> None:
        out.extend(b"\xa3\x95" + bytes([mtype]) + packers[mtype].pack(*values))

    for k, (name, f, cols) in _FORMATS.items():
        put(0x80, k, 3 + packers[k].size, name.encode(), f.encode(), cols.encode())
    for seq, (cmd, e, n) in enumerate(mission):
        la, lo, _ = frame.to_geodetic(e, n, 0.0)
        put(
            205,
            round(boot_s * 1e6),
            len(mission),
            seq,
            cmd,
            0.0,
            0.0,
            0.0,
            0.0,
            round(la * 1e7),
            round(lo * 1e7),
            1000.0,
        )
    next_imu = 0.0
    for i, t in enumerate(fl.t_s):
        us = round((boot_s + t) * 1e6)
        while imu_hz and next_imu <= t:  # filler at the IMU's rate, as a real log has
            put(
                206,
                round((boot_s + next_imu) * 1e6),
                round(next_imu * 1e3),
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                -G,
            )
            next_imu += 1.0 / imu_hz
        put(201, us, round(lat[i] * 1e7), round(lon[i] * 1e7), float(h[i]), 0.0, 0.0)
        put(
            202,
            us,
            0,
            round(math.degrees(fl.bank_rad[i]) * 100),
            0,
            0,
            0,
            round(math.degrees(fl.heading_rad[i]) * 100) % 36000,
            0,
            0,
        )
        put(203, us, 0, float(fl.vel_north_mps[i]), float(fl.vel_east_mps[i]))
        if i % 2 == 0:
            spd = float(np.hypot(fl.vel_east_mps[i], fl.vel_north_mps[i]))
            crs = math.degrees(math.atan2(fl.vel_east_mps[i], fl.vel_north_mps[i])) % 360
            put(
                204,
                us,
                3,
                round(t * 1000) + 100_000_000,
                2300,
                12,
                80,
                round(lat[i] * 1e7),
                round(lon[i] * 1e7),
                round(h[i] * 100),
                spd,
                crs,
                0.0,
            )
    path.write_bytes(bytes(out))


# --- ULog ----------------------------------------------------------------------------------
_ULOG_TOPICS = {  # name: (msg id, fields)
    "vehicle_local_position": (
        0,
        [
            ("uint64_t", "timestamp"),
            ("float", "x"),
            ("float", "y"),
            ("float", "z"),
            ("float", "vx"),
            ("float", "vy"),
            ("float", "vz"),
            ("float", "heading"),
            ("double", "ref_lat"),
            ("double", "ref_lon"),
            ("float", "ref_alt"),
            ("bool", "xy_valid"),
            ("bool", "xy_global"),
            ("uint8_t", "xy_reset_counter"),
        ],
    ),
    "vehicle_attitude": (1, [("uint64_t", "timestamp"), ("float[4]", "q")]),
    "airspeed_validated": (2, [("uint64_t", "timestamp"), ("float", "true_airspeed_m_s")]),
    "vehicle_status": (
        3,
        [
            ("uint64_t", "timestamp"),
            ("uint8_t", "vehicle_type"),
            ("bool", "is_vtol"),
            ("bool", "in_transition_mode"),
            ("uint8_t", "system_type"),
            ("uint8_t", "arming_state"),
        ],
    ),
}
_ULOG_PACK = {
    "uint64_t": "Q",
    "float": "f",
    "double": "d",
    "bool": "B",
    "uint8_t": "B",
    "float[4]": "4f",
}


def write_ulog(
    path: Path,
    origin: Origin,
    fl: Flight,
    *,
    boot_s: float = 20.0,
    utc_boot_s: float = 1.7e9,
    vtol_as_plane: np.ndarray | None = None,
) -> None:
    """``fl`` as a PX4 ULog (ULog file format, version 1): vehicle_local_position around the
    origin as its reference, vehicle_attitude (quaternion of roll and yaw), airspeed_validated;
    with ``vtol_as_plane`` (per sample), vehicle_status of a standard VTOL (MAV_TYPE 22), armed,
    flying as a plane (vehicle_type 2) where true, as a multicopter (1) elsewhere."""
    topics = {n: v for n, v in _ULOG_TOPICS.items()
              if n != "vehicle_status" or vtol_as_plane is not None}  # fmt: skip

    def msg(kind: bytes, body: bytes) -> bytes:
        return struct.pack("<HB", len(body), kind[0]) + body

    out = bytearray(b"ULog\x01\x12\x35\x01" + struct.pack("<Q", round(boot_s * 1e6)))
    out += msg(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
    key = b"uint64_t boot_time_utc_us"
    out += msg(b"I", bytes([len(key)]) + key + struct.pack("<Q", round(utc_boot_s * 1e6)))
    for name, (_, fields) in topics.items():
        out += msg(b"F", (name + ":" + "".join(f"{t} {n};" for t, n in fields)).encode())
    for name, (mid, _) in topics.items():
        out += msg(b"A", struct.pack("<BH", 0, mid) + name.encode())
    packers = {
        n: struct.Struct("<H" + "".join(_ULOG_PACK[t] for t, _ in f))
        for n, (_, f) in topics.items()
    }
    for i, t in enumerate(fl.t_s):
        us = round((boot_s + t) * 1e6)
        yaw, roll = float(fl.heading_rad[i]), float(fl.bank_rad[i])
        out += msg(
            b"D",
            packers["vehicle_local_position"].pack(
                0,
                us,
                fl.north_m[i],
                fl.east_m[i],
                -(fl.up_m[i]),
                fl.vel_north_mps[i],
                fl.vel_east_mps[i],
                0.0,
                _pi_wrap(yaw),
                origin.lat_deg,
                origin.lon_deg,
                origin.alt_m,
                1,
                1,
                0,
            ),
        )
        cr, sr, cy, sy = (
            math.cos(roll / 2),
            math.sin(roll / 2),
            math.cos(yaw / 2),
            math.sin(yaw / 2),
        )
        out += msg(
            b"D", packers["vehicle_attitude"].pack(1, us, cr * cy, sr * cy, sr * sy, cr * sy)
        )
        out += msg(b"D", packers["airspeed_validated"].pack(2, us, fl.airspeed_mps[i]))
        if vtol_as_plane is not None:
            kind = 2 if vtol_as_plane[i] else 1
            out += msg(b"D", packers["vehicle_status"].pack(3, us, kind, 1, 0, 22, 2))
    path.write_bytes(bytes(out))
