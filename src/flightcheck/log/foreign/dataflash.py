"""ArduPilot DataFlash logs (``.bin``) → ``ForeignLog``.

pymavlink's DataFlash reader (``DFReader.DFReader_binary``) indexes the file (its compiled
indexer: the offset of every message, by type), parses the FMT/UNIT/MULT records and sets the
clock from GPS time; its messages are then read here a whole type at a time with numpy (each
type's records are of one fixed layout, the ``DFFormat`` struct), since its per-message
``recv_match`` would take several seconds on a 30-minute log. Read:

- ``POS``: Lat/Lng (1e-7°), Alt (m AMSL): the EKF's position (else ``GPS``);
- ``XKF1``/``NKF1`` (core 0): VN/VE (m/s): the EKF's ground velocity (else ``GPS`` Spd/GCrs);
- ``ATT``: Roll, Yaw (°): the attitude; its rates are not logged (no yaw rate);
- ``ARSP`` (sensor 0): Airspeed (m/s), where an airspeed sensor is fitted;
- ``CMD``: the mission (CNum, CId, Lat, Lng, Alt);

all on TimeUS (µs since boot); the UTC of t = 0 is pymavlink's GPS time base, where GPS locked.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from ...trace import FloatArray
from .records import (
    FORMAT_DATAFLASH,
    ForeignLog,
    ForeignLogError,
    LoggedCommand,
    increasing,
    series,
)

_STRUCT = re.compile(r"(\d*)([a-zA-Z?])")


def _dtype(msg_struct: str, columns: list[str]) -> np.dtype[Any]:
    """The numpy record type of a DFFormat struct (``<QiiLf4s`` …), fields named by columns."""
    fields: list[tuple[Any, ...]] = []
    for (count, code), name in zip(_STRUCT.findall(msg_struct.lstrip("<")), columns, strict=True):
        if code == "s":
            fields.append((name, f"S{count or 1}"))
        elif count:  # an array, e.g. 32h
            fields.append((name, f"<{code}", (int(count),)))
        else:
            fields.append((name, f"<{code}"))
    return np.dtype(fields)


class _Messages:
    """The messages of a DataFlash log, a whole type at a time (numpy)."""

    def __init__(self, path: str) -> None:
        from pymavlink import DFReader

        try:
            self.reader = DFReader.DFReader_binary(path)
        except Exception as exc:  # pymavlink raises plain Exceptions on a broken file
            raise ForeignLogError(
                f"{path}: {FORMAT_DATAFLASH} pymavlink cannot read ({exc})"
            ) from None
        self.data = np.frombuffer(self.reader.data_map, dtype=np.uint8)

    def columns(self, name: str, *wanted: str) -> dict[str, FloatArray] | None:
        """The wanted columns (scaled by the format's multipliers) of every message ``name``,
        None when the log has none (or lacks a column)."""
        r = self.reader
        mtype = r.name_to_id.get(name)
        if mtype is None or not r.counts[mtype]:
            return None
        fmt = r.formats[mtype]
        if not all(c in fmt.colhash for c in wanted):
            return None
        ofs = np.asarray(r.offsets[mtype], dtype=np.int64)
        ofs = ofs[ofs + fmt.len <= self.data.size]  # a record cut by the end of the file
        dtype = _dtype(fmt.msg_struct, fmt.columns)
        if dtype.itemsize != fmt.len - 3:
            return None
        body = self.data[ofs[:, None] + 3 + np.arange(fmt.len - 3)[None, :]]
        rec = np.ascontiguousarray(body).view(dtype).reshape(-1)
        out = {}
        for c in wanted:
            mult = fmt.msg_mults[fmt.colhash[c]]
            out[c] = rec[c].astype(np.float64) * (mult if mult else 1.0)
        return out

    def time_s(self, cols: dict[str, FloatArray]) -> FloatArray:
        return cols["TimeUS"] * 1e-6


def _first_instance(cols: dict[str, FloatArray], key: str) -> dict[str, FloatArray]:
    if key not in cols:
        return cols
    keep = cols[key] == 0
    return {k: v[keep] for k, v in cols.items()}


def read_dataflash(path: str) -> ForeignLog:
    m = _Messages(path)
    notes: list[str] = []
    pos = m.columns("POS", "TimeUS", "Lat", "Lng", "Alt")
    source = "POS"
    if pos is None or not pos["TimeUS"].size:
        gps = m.columns("GPS", "TimeUS", "Status", "Lat", "Lng", "Alt")
        if gps is not None:
            fix = gps["Status"] >= 3
            pos = {k: v[fix] for k, v in gps.items()}
        source = "GPS (3D fix)"
    if pos is None:
        raise ForeignLogError(f"{path}: {FORMAT_DATAFLASH} without POS or GPS messages")
    t, lat, lon, alt = increasing(m.time_s(pos), pos["Lat"], pos["Lng"], pos["Alt"])
    vn = ve = None
    vsource = ""
    for name in ("XKF1", "NKF1"):
        ekf = m.columns(name, "TimeUS", "VN", "VE")
        if ekf is None:
            continue
        core = m.columns(name, "C")
        if core is not None:
            ekf = {k: v[core["C"] == 0] for k, v in ekf.items()}
        et, en, ee = increasing(m.time_s(ekf), ekf["VN"], ekf["VE"])
        if et.size >= 2:
            vn, ve, vsource = np.interp(t, et, en), np.interp(t, et, ee), f"{name}.VN/VE (core 0)"
            break
    if vn is None:
        gps = m.columns("GPS", "TimeUS", "Spd", "GCrs")
        if gps is not None and gps["TimeUS"].size >= 2:
            gt, spd, crs = increasing(m.time_s(gps), gps["Spd"], np.radians(gps["GCrs"]))
            vn = np.interp(t, gt, spd * np.cos(crs))
            ve = np.interp(t, gt, spd * np.sin(crs))
            vsource = "GPS.Spd/GCrs"
    att = m.columns("ATT", "TimeUS", "Roll", "Yaw")
    roll = yaw = None
    if att is not None:
        at = m.time_s(att)
        roll = series(at, np.radians(att["Roll"]), "ATT.Roll")
        yaw = series(at, np.radians(att["Yaw"]), "ATT.Yaw")
    arsp = m.columns("ARSP", "TimeUS", "Airspeed")
    airspeed = None
    if arsp is not None:
        inst = m.columns("ARSP", "I")
        if inst is not None:
            arsp = {k: v[inst["I"] == 0] for k, v in arsp.items()}
        airspeed = series(m.time_s(arsp), arsp["Airspeed"], "ARSP.Airspeed")
    cmd = m.columns("CMD", "TimeUS", "CNum", "CId", "Lat", "Lng", "Alt")
    mission: dict[int, LoggedCommand] = {}
    if cmd is not None:
        for i in range(cmd["CNum"].size):  # the last upload of each item counts
            seq = int(cmd["CNum"][i])
            mission[seq] = LoggedCommand(float(cmd["TimeUS"][i] * 1e-6), seq, int(cmd["CId"][i]),
                                         float(cmd["Lat"][i]), float(cmd["Lng"][i]),
                                         float(cmd["Alt"][i]))  # fmt: skip
    clock = getattr(m.reader, "clock", None)
    base = getattr(clock, "timebase", None)
    gps_any = m.columns("GPS", "Status")
    locked = gps_any is not None and bool((gps_any["Status"] >= 3).any())
    utc = float(base) if locked and base and math.isfinite(base) and base > 1e9 else None
    if utc is None:
        notes.append("no GPS time: the log's UTC is unknown")
    if source != "POS":
        notes.append("no POS messages: positions from GPS")
    return ForeignLog(
        path=path,
        format=FORMAT_DATAFLASH,
        t_s=t,
        lat_deg=lat,
        lon_deg=lon,
        amsl_m=alt,
        position_source=source,
        vel_north_mps=vn,
        vel_east_mps=ve,
        velocity_source=vsource,
        roll=roll,
        yaw=yaw,
        yaw_rate=None,
        airspeed=airspeed,
        mission=tuple(mission[k] for k in sorted(mission)),
        utc_start_s=utc,
        notes=tuple(notes),
    )
