"""MAVLink telemetry logs (``.tlog``: an 8-byte big-endian UNIX time in µs, then one MAVLink 1 or
2 packet, over and over) → ``ForeignLog``.

The records are framed here in one pass (start byte, payload length, message id: the cost of a
record that is not wanted is a few byte reads), and only the wanted messages are decoded, by
pymavlink's own ``MAVLink.decode`` (CRC checked; a bad packet is skipped and counted). Asking
pymavlink's ``recv_match`` for the same messages costs about three times as much: a 30-minute log
would not read in 2 s. A file that ends inside a record is ``truncated``. Wanted, of the vehicle
(the system of the first fixed-wing or VTOL ``HEARTBEAT``, else of the first position):

- ``GLOBAL_POSITION_INT``: time_boot_ms, lat/lon (1e-7°), alt (mm AMSL), vx/vy (cm/s north/east);
  without one off 0°, 0° (no estimate), ``GPS_RAW_INT`` with a 3-D fix: the receiver's own
  (``raw_gps``), vel (cm/s) along cog (c°);
- ``ATTITUDE``: roll, yaw (rad), yawspeed (rad/s);
- ``VFR_HUD``: airspeed (m/s; what the autopilot calls airspeed, for ArduPilot and PX4 the
  calibrated airspeed, equal to the true one near sea level);
- ``MISSION_ITEM_INT`` / ``MISSION_ITEM``: the mission as the link carried it;
- ``HEARTBEAT``: what flew (``type``, the MAV_TYPE; an ArduPilot fixed wing whose
  ``PARAM_VALUE`` Q_ENABLE is set is a QuadPlane), whether armed and active (ArduPlane reports
  ``MAV_STATE_ACTIVE`` while flying, others while armed), and ArduPilot's flight mode
  (``custom_mode``: a QuadPlane is in fixed-wing flight in all but the Q-modes);
- ``EXTENDED_SYS_STATE``: ``landed_state`` (in the air: 2, 3, 4 — where the autopilot sends
  it, in place of the heartbeat's), ``vtol_state`` (4: fixed-wing flight; PX4's VTOLs).

Times are the autopilot's ``time_boot_ms`` (its own clock, without the link's jitter); the
tlog's time of the first position gives the UTC of t = 0, and messages without a boot time
(``VFR_HUD``, ``HEARTBEAT`` …) are put on that clock from their link time.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np

from .records import (
    FIXED_WING,
    FORMAT_TLOG,
    Q_MODES,
    UNKNOWN_KIND,
    VTOL,
    ForeignLog,
    ForeignLogError,
    LoggedCommand,
    Series,
    VehicleKind,
    increasing,
    mav_type_kind,
    mav_type_vehicle,
    series,
)

_HEARTBEAT, _PARAM_VALUE, _GPS_RAW_INT, _ATTITUDE, _GLOBAL_POSITION_INT = 0, 22, 24, 30, 33
_MISSION_ITEM, _MISSION_ITEM_INT, _VFR_HUD, _EXTENDED_SYS_STATE = 39, 73, 74, 245
_WANTED = frozenset((_HEARTBEAT, _PARAM_VALUE, _GPS_RAW_INT, _ATTITUDE, _GLOBAL_POSITION_INT,
                     _MISSION_ITEM, _MISSION_ITEM_INT, _VFR_HUD, _EXTENDED_SYS_STATE))  # fmt: skip
_ARMED = 128  # MAV_MODE_FLAG_SAFETY_ARMED
_FLYING_STATES = (4, 5, 6)  # MAV_STATE_ACTIVE, CRITICAL, EMERGENCY
_IN_AIR = (2, 3, 4)  # MAV_LANDED_STATE_IN_AIR, TAKEOFF, LANDING (0: undefined)
_VTOL_STATE_FW = 4  # MAV_VTOL_STATE_FW
_ARDUPILOT, _PX4 = 3, 12  # MAV_AUTOPILOT
_UNKNOWN_U16 = 65535  # GPS_RAW_INT vel, cog: not known
Decoded = tuple[int, int, float, Any]  # message id, system id, link time (UNIX s), message


def _frames(data: bytes) -> tuple[list[tuple[int, int, int, int]], int, bool]:
    """(offset of the packet, its length, message id, system id) of every wanted record, how
    many bytes had to be skipped to find the next record (a damaged log), and whether the file
    ends inside a record."""
    out: list[tuple[int, int, int, int]] = []
    n, pos, skipped = len(data), 0, 0
    wanted = _WANTED
    while pos + 16 <= n:
        stx = data[pos + 8]
        if stx == 0xFD:  # MAVLink 2: stx len incompat compat seq sys comp id(3)
            length = 12 + data[pos + 9] + (13 if data[pos + 10] & 1 else 0)
            msgid = data[pos + 15] | data[pos + 16] << 8 | data[pos + 17] << 16
            sysid = data[pos + 13]
        elif stx == 0xFE:  # MAVLink 1: stx len seq sys comp id
            length = 8 + data[pos + 9]
            msgid, sysid = data[pos + 13], data[pos + 11]
        else:
            pos += 1
            skipped += 1
            continue
        if pos + 8 + length > n:
            return out, skipped, True
        if msgid in wanted:
            out.append((pos + 8, length, msgid, sysid))
        pos += 8 + length
    return out, skipped, pos < n


def _decode(data: bytes, frames: list[tuple[int, int, int, int]]) -> tuple[list[Decoded], int]:
    """The wanted packets decoded (pymavlink checks each CRC), and how many failed."""
    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    decoded, bad = [], 0
    for off, length, msgid, sysid in frames:
        try:
            msg = mav.decode(bytearray(data[off : off + length]))
        except Exception:  # pymavlink raises its own MAVError (or struct.error) on a bad packet
            bad += 1
            continue
        decoded.append((msgid, sysid, int.from_bytes(data[off - 8 : off], "big") * 1e-6, msg))
    return decoded, bad


def _vehicle(decoded: list[Decoded]) -> int:
    """The system id of the vehicle: of the first fixed-wing or VTOL heartbeat, else of the
    first position, else of the first message."""
    for msgid, sysid, _, m in decoded:
        if msgid == _HEARTBEAT and mav_type_kind(m.type) in (FIXED_WING, VTOL):
            return sysid
    with_pos = (s for i, s, _, _ in decoded if i in (_GLOBAL_POSITION_INT, _GPS_RAW_INT))
    return next(with_pos, decoded[0][1] if decoded else 1)


class _Columns:
    """The vehicle's messages as columns, each message on the boot clock."""

    def __init__(self, decoded: list[Decoded], vehicle: int) -> None:
        mine = [d for d in decoded if d[1] == vehicle]
        timed = [(t, m.time_boot_ms * 1e-3) for i, _, t, m in mine if i == _GLOBAL_POSITION_INT]
        timed = timed or [(t, m.time_boot_ms * 1e-3) for i, _, t, m in mine if i == _ATTITUDE]
        # the UTC of t = 0 of the boot clock; without one, the link's own clock from the start
        self.utc: float | None = timed[0][0] - timed[0][1] if timed else None
        self.zero = self.utc if self.utc is not None else (mine[0][2] if mine else 0.0)
        self.rows: dict[int, list[tuple[float, ...]]] = defaultdict(list)
        self.params: dict[str, float] = {}
        self.mission: dict[int, LoggedCommand] = {}
        self.kind = UNKNOWN_KIND
        self.autopilot = -1
        for msgid, _, t_log, m in mine:
            self._take(msgid, t_log - self.zero, m)

    def _take(self, msgid: int, t: float, m: Any) -> None:
        take = _TAKE.get(msgid)
        if take is not None:
            self.rows[msgid].append(take(t, m))
        elif msgid == _HEARTBEAT and mav_type_kind(m.type) is not None:
            if self.kind is UNKNOWN_KIND:
                self.kind, self.autopilot = mav_type_vehicle(m.type, "HEARTBEAT.type"), m.autopilot
            armed_flying = bool(m.base_mode & _ARMED) and m.system_status in _FLYING_STATES
            self.rows[_HEARTBEAT].append((t, float(armed_flying), float(m.custom_mode)))
        elif msgid == _PARAM_VALUE:
            self.params[m.param_id] = m.param_value
        elif msgid in (_MISSION_ITEM, _MISSION_ITEM_INT):
            scale = 1e-7 if msgid == _MISSION_ITEM_INT else 1.0
            self.mission[m.seq] = LoggedCommand(t, m.seq, m.command, m.x * scale, m.y * scale, m.z)

    def column(self, msgid: int, k: int) -> np.ndarray[Any, np.dtype[np.float64]]:
        return np.array([r[k] for r in self.rows[msgid]], np.float64)


def _u16(v: int, scale: float) -> float:
    return math.nan if v == _UNKNOWN_U16 else v * scale


_TAKE: dict[int, Callable[[float, Any], tuple[float, ...]]] = {
    _GLOBAL_POSITION_INT: lambda t, m: (m.time_boot_ms * 1e-3, m.lat * 1e-7, m.lon * 1e-7,
                                        m.alt * 1e-3, m.vx * 1e-2, m.vy * 1e-2),
    _GPS_RAW_INT: lambda t, m: (t if m.fix_type >= 3 else math.nan, m.lat * 1e-7, m.lon * 1e-7,
                                m.alt * 1e-3, _u16(m.vel, 1e-2), math.radians(_u16(m.cog, 1e-2))),
    _ATTITUDE: lambda t, m: (m.time_boot_ms * 1e-3, m.roll, m.yaw, m.yawspeed),
    _VFR_HUD: lambda t, m: (t, m.airspeed),  # no time of its own: the link's, on the boot clock
    _EXTENDED_SYS_STATE: lambda t, m: (t, float(m.landed_state), float(m.vtol_state)),
}  # fmt: skip


def _positions(c: _Columns) -> tuple[tuple[Any, ...], str, str, list[str]]:
    """(t, lat, lon, alt, v north, v east), where the positions and the velocity come from, and
    notes: the position estimate off 0°, 0°, else the GPS's 3-D fixes."""
    t, la, lo, al, n_, e_ = increasing(*(c.column(_GLOBAL_POSITION_INT, k) for k in range(6)))
    valid = ~((la == 0.0) & (lo == 0.0))  # 0, 0: no position fix yet
    notes = [] if valid.all() else [f"{int((~valid).sum())} positions at 0°, 0° (no fix) left out"]
    raw = increasing(*(c.column(_GPS_RAW_INT, k) for k in range(6)))
    if valid.any() or not raw[0].size:
        found = tuple(x[valid] for x in (t, la, lo, al, n_, e_))
        return found, "GLOBAL_POSITION_INT", "GLOBAL_POSITION_INT.vx/vy", notes
    t, la, lo, al, v, cog = raw
    notes.append("positions are raw GPS (GPS_RAW_INT): the log has no position estimate")
    found = (t, la, lo, al, v * np.cos(cog), v * np.sin(cog))
    return found, "GPS_RAW_INT (raw GPS, 3-D fix)", "GPS_RAW_INT.vel/cog", notes


def _states(c: _Columns) -> tuple[VehicleKind, Series | None, Series | None]:
    """What flew, when in the air, and (a VTOL) when in fixed-wing flight."""
    kind = c.kind
    if kind.kind == FIXED_WING and c.autopilot == _ARDUPILOT and c.params.get("Q_ENABLE", 0) > 0:
        kind = VehicleKind(VTOL, f"{kind.source}, PARAM_VALUE Q_ENABLE (QuadPlane)")
    ess_t, landed, vtol = (c.column(_EXTENDED_SYS_STATE, k) for k in range(3))
    beat_t, flying, mode = (c.column(_HEARTBEAT, k) for k in range(3))
    if (landed > 0).any():
        in_air = series(ess_t[landed > 0], np.isin(landed[landed > 0], _IN_AIR),
                        "EXTENDED_SYS_STATE.landed_state")  # fmt: skip
    else:
        in_air = series(beat_t, flying, "HEARTBEAT: armed, MAV_STATE_ACTIVE")
    fw = None
    if kind.kind == VTOL and c.autopilot == _ARDUPILOT:
        fw = series(beat_t, ~np.isin(mode, list(Q_MODES)), "HEARTBEAT.custom_mode: not a Q-mode")
    elif kind.kind == VTOL and (vtol > 0).any():
        fw = series(
            ess_t[vtol > 0], vtol[vtol > 0] == _VTOL_STATE_FW, "EXTENDED_SYS_STATE.vtol_state"
        )
    return kind, in_air, fw


def read_tlog(path: str) -> ForeignLog:
    with open(path, "rb") as fh:
        data = fh.read()
    frames, skipped, cut = _frames(data)
    decoded, bad = _decode(data, frames)
    if not decoded:
        what = "corrupt or cut" if cut or skipped else "no MAVLink message pymavlink reads in a"
        raise ForeignLogError(f"{path}: {what} {FORMAT_TLOG}")
    vehicle = _vehicle(decoded)
    c = _Columns(decoded, vehicle)
    (t, lat, lon, alt, vn, ve), source, vsource, notes = _positions(c)
    kind, in_air, fw = _states(c)
    notes.insert(0, f"vehicle: system {vehicle}")
    if bad or skipped:
        notes.append(f"{bad} packets failed their CRC, {skipped} bytes skipped: damaged log")
    if cut:
        notes.append("cut: the file ends inside its last record")
    att_t, roll, yaw, yaw_rate = (c.column(_ATTITUDE, k) for k in range(4))
    return ForeignLog(
        path=path,
        format=FORMAT_TLOG,
        t_s=t,
        lat_deg=lat,
        lon_deg=lon,
        amsl_m=alt,
        position_source=source,
        vel_north_mps=vn,
        vel_east_mps=ve,
        velocity_source=vsource,
        roll=series(att_t, roll, "ATTITUDE.roll"),
        yaw=series(att_t, np.mod(yaw, 2 * math.pi), "ATTITUDE.yaw"),
        yaw_rate=series(att_t, yaw_rate, "ATTITUDE.yawspeed"),
        airspeed=series(c.column(_VFR_HUD, 0), c.column(_VFR_HUD, 1), "VFR_HUD.airspeed"),
        mission=tuple(c.mission[k] for k in sorted(c.mission)),
        utc_start_s=c.utc,
        notes=tuple(notes),
        vehicle=kind,
        in_air=in_air,
        fixed_wing_flight=fw,
        raw_gps=source != "GLOBAL_POSITION_INT",
        truncated=cut,
    )
