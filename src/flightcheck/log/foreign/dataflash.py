"""ArduPilot DataFlash logs (``.bin``) → ``ForeignLog``.

pymavlink's DataFlash reader (``DFReader.DFReader_binary``) indexes the file (its compiled
indexer: the offset of every message, by type), parses the FMT/UNIT/MULT records and sets the
clock from GPS time; its messages are then read here a whole type at a time with numpy (each
type's records are of one fixed layout, the ``DFFormat`` struct), since its per-message
``recv_match`` would take several seconds on a 30-minute log. Read:

- ``POS``: Lat/Lng (1e-7°), Alt (m AMSL): the EKF's position (0°, 0°: no estimate yet); else
  ``GPS`` with a 3-D fix (Status ≥ 3): the receiver's own, ``raw_gps``;
- ``XKF1``/``NKF1`` (core 0): VN/VE (m/s): the EKF's ground velocity (else ``GPS`` Spd/GCrs);
- ``ATT``: Roll, Yaw (°): the attitude; its rates are not logged (no yaw rate);
- ``ARSP`` (sensor 0): Airspeed (m/s), where an airspeed sensor is fitted;
- ``CMD``: the mission (CNum, CId, Lat, Lng, Alt);
- what flew: the firmware's ``MSG`` ("ArduPlane V4.2.3", "ArduCopter …", "APM:Copter …"); an
  ArduPlane with the parameter ``Q_ENABLE`` set is a QuadPlane (VTOL), in fixed-wing flight in
  every ``MODE`` but the Q-modes;
- in the air: ``STAT.isFlying`` (ArduPlane); else the ``EV`` events NOT_LANDED (in the air),
  LAND_COMPLETE, ARMED and DISARMED (on the ground);

all on TimeUS (µs since boot; TimeMS in logs before it, and GPS's T there); the UTC of t = 0 is
pymavlink's GPS time base, where GPS locked. A log whose last record the file cuts short is
``truncated``; block-logging padding after the last record is not a cut.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from ...trace import FloatArray
from .records import (
    FIXED_WING,
    FORMAT_DATAFLASH,
    NOT_AN_AIRCRAFT,
    Q_MODES,
    ROTORCRAFT,
    UNKNOWN_KIND,
    VTOL,
    ForeignLog,
    ForeignLogError,
    LoggedCommand,
    Series,
    VehicleKind,
    first_line,
    increasing,
    quiet,
    series,
)

_STRUCT = re.compile(r"(\d*)([a-zA-Z?])")
_HEAD = b"\xa3\x95"
_FIRMWARE = re.compile(r"\b(Ardu\w+|APM:\w+|AntennaTracker)\b")
_FIRMWARE_KINDS = {
    "ArduPlane": FIXED_WING,
    "APM:Plane": FIXED_WING,
    "ArduCopter": ROTORCRAFT,
    "APM:Copter": ROTORCRAFT,
    "ArduHeli": ROTORCRAFT,
    "ArduRover": NOT_AN_AIRCRAFT,
    "APM:Rover": NOT_AN_AIRCRAFT,
    "ArduSub": NOT_AN_AIRCRAFT,
    "AntennaTracker": NOT_AN_AIRCRAFT,
}
_EV_IN_AIR = {10: 0.0, 11: 0.0, 18: 0.0, 28: 1.0}  # ARMED, DISARMED, LAND_COMPLETE, NOT_LANDED
Columns = dict[str, FloatArray]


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
    """The messages of a DataFlash log, a whole type at a time (numpy), and whether its last
    record is cut."""

    def __init__(self, path: str) -> None:
        from pymavlink import DFReader

        with quiet() as said:
            try:
                self.reader = DFReader.DFReader_binary(path)
            except Exception as exc:  # pymavlink raises plain Exceptions on a broken file
                why = first_line(said.text()) or str(exc) or type(exc).__name__
                raise ForeignLogError(
                    f"{path}: corrupt or cut {FORMAT_DATAFLASH} ({why})"
                ) from None
            self.complaint = first_line(said.text())  # e.g. "bad header 0x0879 at 50035"
        self.data = np.frombuffer(self.reader.data_map, dtype=np.uint8)
        self.cut = self._last_record_cut()

    def _last_record_cut(self) -> bool:
        r = self.reader
        typed = [m for m in range(256) if r.counts[m] and m in r.formats]
        if not typed:
            return False
        last = max(typed, key=lambda m: r.offsets[m][-1])
        end = r.offsets[last][-1] + r.formats[last].len
        if end > self.data.size:  # the file ends inside the last record
            return True
        whole = max(r.offsets[m][-1] + r.formats[m].len for m in typed)  # after: a record's
        tail = self.data[whole : whole + 2].tobytes()  # start (cut), or padding, or nothing
        return bool(tail) and tail == _HEAD[: len(tail)]

    def _records(self, name: str) -> tuple[Any, np.ndarray[Any, Any], Any] | None:
        r = self.reader
        mtype = r.name_to_id.get(name)
        if mtype is None or not r.counts[mtype]:
            return None
        fmt = r.formats[mtype]
        ofs = np.asarray(r.offsets[mtype], dtype=np.int64)
        ofs = ofs[ofs + fmt.len <= self.data.size]  # a record cut by the end of the file
        dtype = _dtype(fmt.msg_struct, fmt.columns)
        if dtype.itemsize != fmt.len - 3 or not ofs.size:
            return None
        body = self.data[ofs[:, None] + 3 + np.arange(fmt.len - 3)[None, :]]
        return fmt, ofs, np.ascontiguousarray(body).view(dtype).reshape(-1)

    def columns(self, name: str, *wanted: str) -> Columns | None:
        """The wanted columns (scaled by the format's multipliers) of every message ``name``,
        and its time ``t_s`` (seconds since boot); None when the log has none (or lacks a
        column)."""
        got = self._records(name)
        if got is None:
            return None
        fmt, ofs, rec = got
        if not all(c in fmt.colhash for c in wanted):
            return None
        out = {"t_s": self._time_s(name, fmt, ofs, rec)}
        for c in wanted:
            mult = fmt.msg_mults[fmt.colhash[c]]
            out[c] = rec[c].astype(np.float64) * (mult if mult else 1.0)
        return out

    def strings(self, name: str, column: str) -> list[str]:
        got = self._records(name)
        if got is None or column not in got[0].colhash:
            return []
        return [bytes(b).split(b"\0")[0].decode("utf-8", "replace") for b in got[2][column]]

    def _time_s(self, name: str, fmt: Any, ofs: np.ndarray[Any, Any], rec: Any) -> FloatArray:
        if "TimeUS" in fmt.colhash:
            return np.asarray(rec["TimeUS"] * 1e-6, np.float64)
        if name == "GPS" and "T" in fmt.colhash:  # TimeMS is the GPS week's time there
            return np.asarray(rec["T"] * 1e-3, np.float64)
        if "TimeMS" in fmt.colhash:
            return np.asarray(rec["TimeMS"] * 1e-3, np.float64)
        ref = self.columns("ATT") if name != "ATT" else None  # untimed: the ATT around it
        ref_ofs = self._records("ATT")
        if ref is None or ref_ofs is None:
            return np.full(ofs.shape, np.nan)
        return np.interp(ofs, ref_ofs[1], ref["t_s"])


def _first_instance(cols: Columns | None, m: _Messages, name: str, key: str) -> Columns | None:
    inst = m.columns(name, key)
    if cols is None or inst is None:
        return cols
    return {k: v[inst[key] == 0] for k, v in cols.items()}


def _positions(m: _Messages) -> tuple[tuple[FloatArray, ...], str] | None:
    """((t, lat, lon, alt), where from) of POS (its estimates), else of GPS fixes; None."""
    pos = m.columns("POS", "Lat", "Lng", "Alt")
    if pos is not None:
        pos = {k: v[(pos["Lat"] != 0) | (pos["Lng"] != 0)] for k, v in pos.items()}
        if pos["t_s"].size:
            return increasing(pos["t_s"], pos["Lat"], pos["Lng"], pos["Alt"]), "POS"
    gps = _first_instance(m.columns("GPS", "Status", "Lat", "Lng", "Alt"), m, "GPS", "I")
    if gps is not None:
        gps = {k: v[gps["Status"] >= 3] for k, v in gps.items()}
        if gps["t_s"].size:
            found = increasing(gps["t_s"], gps["Lat"], gps["Lng"], gps["Alt"])
            return found, "GPS (raw GPS, 3-D fix)"
    return None


def _velocity(m: _Messages, t: FloatArray) -> tuple[Any, Any, str]:
    for name in ("XKF1", "NKF1"):
        ekf = _first_instance(m.columns(name, "VN", "VE"), m, name, "C")
        if ekf is None:
            continue
        et, en, ee = increasing(ekf["t_s"], ekf["VN"], ekf["VE"])
        if et.size >= 2:
            return np.interp(t, et, en), np.interp(t, et, ee), f"{name}.VN/VE (core 0)"
    gps = m.columns("GPS", "Spd", "GCrs")
    if gps is not None and gps["t_s"].size >= 2:
        gt, spd, crs = increasing(gps["t_s"], gps["Spd"], np.radians(gps["GCrs"]))
        return np.interp(t, gt, spd * np.cos(crs)), np.interp(t, gt, spd * np.sin(crs)), (
            "GPS.Spd/GCrs")  # fmt: skip
    return None, None, ""


def _mission(m: _Messages) -> tuple[LoggedCommand, ...]:
    cmd = m.columns("CMD", "CNum", "CId", "Lat", "Lng", "Alt")
    mission: dict[int, LoggedCommand] = {}
    if cmd is not None:
        for i in range(cmd["CNum"].size):  # the last upload of each item counts
            seq = int(cmd["CNum"][i])
            mission[seq] = LoggedCommand(float(cmd["t_s"][i]), seq, int(cmd["CId"][i]),
                                         float(cmd["Lat"][i]), float(cmd["Lng"][i]),
                                         float(cmd["Alt"][i]))  # fmt: skip
    return tuple(mission[k] for k in sorted(mission))


def _utc(m: _Messages) -> float | None:
    base = getattr(getattr(m.reader, "clock", None), "timebase", None)
    gps = m.columns("GPS", "Status")
    locked = gps is not None and bool((gps["Status"] >= 3).any())
    return float(base) if locked and base and math.isfinite(base) and base > 1e9 else None


def _kind(m: _Messages) -> VehicleKind:
    """What flew: the firmware's MSG, and a QuadPlane's Q_ENABLE."""
    said = next((t for t in m.strings("MSG", "Message") if _FIRMWARE.search(t)), None)
    if said is None:
        return UNKNOWN_KIND
    firmware = _FIRMWARE.search(said).group(1)  # type: ignore[union-attr]  # found just above
    kind = VehicleKind(_FIRMWARE_KINDS.get(firmware, UNKNOWN_KIND.kind), f'MSG "{said}"')
    if kind.kind == FIXED_WING:
        names, values = m.strings("PARM", "Name"), m.columns("PARM", "Value")
        q = [v for n, v in zip(names, values["Value"] if values else [], strict=False)
             if n == "Q_ENABLE"]  # fmt: skip
        if q and q[-1] > 0:
            kind = VehicleKind(VTOL, f'MSG "{said}", parameter Q_ENABLE {q[-1]:g} (QuadPlane)')
    return kind


def _in_air(m: _Messages) -> Series | None:
    stat = m.columns("STAT", "isFlying")
    if stat is not None:
        return series(stat["t_s"], stat["isFlying"] > 0, "STAT.isFlying")
    ev = m.columns("EV", "Id")
    if ev is not None:
        known = np.isin(ev["Id"], list(_EV_IN_AIR))
        values = np.array([_EV_IN_AIR.get(int(i), 0.0) for i in ev["Id"][known]])
        return series(ev["t_s"][known], values,
                      "EV: NOT_LANDED, until LAND_COMPLETE or DISARMED")  # fmt: skip
    return None


def _fixed_wing_flight(m: _Messages) -> Series | None:
    mode = m.columns("MODE", "Mode")
    if mode is None:
        return None
    as_plane = ~np.isin(mode["Mode"], list(Q_MODES))
    return series(mode["t_s"], 1.0 * as_plane, "MODE: not a Q-mode")


def read_dataflash(path: str) -> ForeignLog:
    m = _Messages(path)
    found = _positions(m)
    if found is None:
        what = f"corrupt or cut {FORMAT_DATAFLASH} (the file ends inside a record)" if m.cut else (
            f"{FORMAT_DATAFLASH} without a position")  # fmt: skip
        raise ForeignLogError(f"{path}: {what}: no POS estimate, no GPS with a 3-D fix")
    (t, lat, lon, alt), source = found
    vn, ve, vsource = _velocity(m, t)
    att = m.columns("ATT", "Roll", "Yaw")
    arsp = _first_instance(m.columns("ARSP", "Airspeed"), m, "ARSP", "I")
    utc = _utc(m)
    kind = _kind(m)
    notes = [] if utc is not None else ["no GPS time: the log's UTC is unknown"]
    if source != "POS":
        notes.append("positions are raw GPS (GPS, 3-D fix): the log has no POS estimate")
    if m.cut:
        notes.append("cut: the file ends inside its last record")
    if m.complaint:
        notes.append(f"damaged: pymavlink skipped bad bytes ({m.complaint} …)")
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
        roll=series(att["t_s"], np.radians(att["Roll"]), "ATT.Roll") if att else None,
        yaw=series(att["t_s"], np.radians(att["Yaw"]), "ATT.Yaw") if att else None,
        yaw_rate=None,
        airspeed=series(arsp["t_s"], arsp["Airspeed"], "ARSP.Airspeed") if arsp else None,
        mission=_mission(m),
        utc_start_s=utc,
        notes=tuple(notes),
        vehicle=kind,
        in_air=_in_air(m),
        fixed_wing_flight=_fixed_wing_flight(m) if kind.kind == VTOL else None,
        raw_gps=source != "POS",
        truncated=m.cut,
    )
