"""MAVLink telemetry logs (``.tlog``: an 8-byte big-endian UNIX time in µs, then one MAVLink 1 or
2 packet, over and over) → ``ForeignLog``.

The records are framed here in one pass (start byte, payload length, message id: the cost of a
record that is not wanted is a few byte reads), and only the wanted messages are decoded, by
pymavlink's own ``MAVLink.decode`` (CRC checked; a bad packet is skipped and counted). Asking
pymavlink's ``recv_match`` for the same messages costs about three times as much: a 30-minute log
would not read in 2 s. Wanted, of the vehicle (the system of the first fixed-wing
``HEARTBEAT``, else of the first position):

- ``GLOBAL_POSITION_INT``: time_boot_ms, lat/lon (1e-7°), alt (mm AMSL), vx/vy (cm/s north/east);
- ``ATTITUDE``: roll, yaw (rad), yawspeed (rad/s);
- ``VFR_HUD``: airspeed (m/s; what the autopilot calls airspeed, for ArduPilot and PX4 the
  calibrated airspeed, equal to the true one near sea level);
- ``MISSION_ITEM_INT`` / ``MISSION_ITEM``: the mission as the link carried it;
- ``HEARTBEAT``: the vehicle type (MAV_TYPE 1 fixed wing) and autopilot.

Times are the autopilot's ``time_boot_ms`` (its own clock, without the link's jitter); the
tlog's time of the first position gives the UTC of t = 0.
"""

from __future__ import annotations

import math

import numpy as np

from .records import (
    FORMAT_TLOG,
    ForeignLog,
    ForeignLogError,
    LoggedCommand,
    increasing,
    series,
)

_HEARTBEAT, _ATTITUDE, _GLOBAL_POSITION_INT, _VFR_HUD = 0, 30, 33, 74
_MISSION_ITEM, _MISSION_ITEM_INT = 39, 73
_WANTED = frozenset((_HEARTBEAT, _ATTITUDE, _GLOBAL_POSITION_INT, _VFR_HUD, _MISSION_ITEM,
                     _MISSION_ITEM_INT))  # fmt: skip
MAV_TYPE_FIXED_WING = 1
_GCS_TYPE = 6  # MAV_TYPE_GCS: heartbeats of ground stations are not the vehicle's


def _frames(data: bytes) -> tuple[list[tuple[int, int, int, int]], int]:
    """(offset of the packet, its length, message id, system id) of every wanted record, and
    how many bytes had to be skipped to find the next record (a damaged log)."""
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
            break
        if msgid in wanted:
            out.append((pos + 8, length, msgid, sysid))
        pos += 8 + length
    return out, skipped


def read_tlog(path: str) -> ForeignLog:
    from pymavlink.dialects.v20 import common as mavlink

    with open(path, "rb") as fh:
        data = fh.read()
    frames, skipped = _frames(data)
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    decoded = []
    bad = 0
    for off, length, msgid, sysid in frames:
        try:
            msg = mav.decode(bytearray(data[off : off + length]))
        except Exception:  # pymavlink raises its own MAVError (or struct.error) on a bad packet
            bad += 1
            continue
        t_log = int.from_bytes(data[off - 8 : off], "big") * 1e-6
        decoded.append((msgid, sysid, t_log, msg))
    vehicle, kind = _vehicle(decoded)
    pos_t, lat, lon, alt, vn, ve, utc = [], [], [], [], [], [], None
    att_t, roll, yaw, yaw_rate, air_t, air = [], [], [], [], [], []
    mission: dict[int, LoggedCommand] = {}
    for msgid, sysid, t_log, m in decoded:
        if sysid != vehicle:
            continue
        if msgid == _GLOBAL_POSITION_INT:
            t = m.time_boot_ms * 1e-3
            if utc is None:
                utc = t_log - t
            pos_t.append(t)
            lat.append(m.lat * 1e-7)
            lon.append(m.lon * 1e-7)
            alt.append(m.alt * 1e-3)
            vn.append(m.vx * 1e-2)
            ve.append(m.vy * 1e-2)
        elif msgid == _ATTITUDE:
            att_t.append(m.time_boot_ms * 1e-3)
            roll.append(m.roll)
            yaw.append(m.yaw)
            yaw_rate.append(m.yawspeed)
        elif msgid == _VFR_HUD:  # no time of its own: the link's time on the boot clock
            air_t.append(t_log - utc if utc is not None else math.nan)
            air.append(m.airspeed)
        elif msgid in (_MISSION_ITEM, _MISSION_ITEM_INT):
            scale = 1e-7 if msgid == _MISSION_ITEM_INT else 1.0
            t = t_log - utc if utc is not None else 0.0
            mission[m.seq] = LoggedCommand(t, m.seq, m.command, m.x * scale, m.y * scale, m.z)
    if not pos_t and not decoded:
        raise ForeignLogError(f"{path}: {FORMAT_TLOG} without a MAVLink message pymavlink reads")
    t, la, lo, al, n_, e_ = increasing(*(np.array(c, np.float64) for c in
                                         (pos_t, lat, lon, alt, vn, ve)))  # fmt: skip
    valid = ~((la == 0.0) & (lo == 0.0))  # 0, 0: no position fix yet
    notes = [f"vehicle: system {vehicle}, {kind}"]
    if bad or skipped:
        notes.append(f"{bad} packets failed their CRC, {skipped} bytes skipped: damaged log")
    if not valid.all():
        notes.append(f"{int((~valid).sum())} positions at 0°, 0° (no fix) left out")
    return ForeignLog(
        path=path,
        format=FORMAT_TLOG,
        t_s=t[valid],
        lat_deg=la[valid],
        lon_deg=lo[valid],
        amsl_m=al[valid],
        position_source="GLOBAL_POSITION_INT",
        vel_north_mps=n_[valid],
        vel_east_mps=e_[valid],
        velocity_source="GLOBAL_POSITION_INT.vx/vy",
        roll=series(np.array(att_t), np.array(roll), "ATTITUDE.roll"),
        yaw=series(np.array(att_t), np.mod(np.array(yaw), 2 * math.pi), "ATTITUDE.yaw"),
        yaw_rate=series(np.array(att_t), np.array(yaw_rate), "ATTITUDE.yawspeed"),
        airspeed=series(np.array(air_t), np.array(air), "VFR_HUD.airspeed"),
        mission=tuple(mission[k] for k in sorted(mission)),
        utc_start_s=utc,
        notes=tuple(notes),
    )


def _vehicle(decoded: list[tuple[int, int, float, object]]) -> tuple[int, str]:
    """The system id of the vehicle, and what its heartbeat says it is."""
    beats = [(sysid, m) for msgid, sysid, _, m in decoded if msgid == _HEARTBEAT]
    for sysid, m in beats:
        if getattr(m, "type", None) == MAV_TYPE_FIXED_WING:
            return sysid, f"MAV_TYPE {MAV_TYPE_FIXED_WING} (fixed wing)"
    with_pos = [sysid for msgid, sysid, _, _ in decoded if msgid == _GLOBAL_POSITION_INT]
    sysid = with_pos[0] if with_pos else (decoded[0][1] if decoded else 1)
    types = sorted({int(getattr(m, "type", -1)) for s, m in beats if s == sysid} - {_GCS_TYPE})
    kind = f"MAV_TYPE {types[0]}, not a fixed wing" if types else "no HEARTBEAT"
    return sysid, kind
