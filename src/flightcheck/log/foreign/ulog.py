"""PX4 ULog logs (``.ulg``) → ``ForeignLog``, with pyulog (``ULog(path, topics)``: only the
topics named are parsed, into numpy columns).

- positions: ``vehicle_global_position`` (lat, lon, alt AMSL) where logged; else
  ``vehicle_local_position`` x/y/z (north, east, down metres) around its reference point
  (ref_lat, ref_lon, ref_alt: the samples with ``xy_valid`` and ``xy_global``; each reference the
  EKF took, after a reset too, is its own frame), converted to WGS-84; else the GPS receiver's
  own fixes (``vehicle_gps_position``, else ``sensor_gps``, with a 3-D fix: ``raw_gps``);
- ground velocity: ``vehicle_local_position`` vx/vy (m/s north/east) where ``v_xy_valid``; else
  the GPS's vel_n_m_s/vel_e_m_s where ``vel_ned_valid``;
- attitude: ``vehicle_attitude`` q (Hamilton w, x, y, z; body FRD to NED) → roll and yaw; else
  the yaw alone from ``vehicle_local_position.heading``; body yaw rate from
  ``vehicle_angular_velocity.xyz[2]``;
- airspeed: ``airspeed_validated.true_airspeed_m_s``;
- what flew: ``vehicle_status.system_type`` (the MAV_TYPE) and ``is_vtol``; a VTOL is in
  fixed-wing flight where ``vehicle_type`` is 2 (``is_rotary_wing`` false in logs before it)
  and ``in_transition_mode`` is false;
- in the air: ``vehicle_land_detected.landed`` false; without it, ``vehicle_status.arming_state``
  armed (2).

ULog holds no mission waypoints. Times are ``timestamp`` (µs since boot); the UTC of t = 0 is the
log's ``boot_time_utc_us`` (newer PX4 writes it), else unknown. pyulog reads through a file that
notes a read cut short by the end of the file (``truncated``: pyulog itself stops there
silently); what pyulog prints is kept from the user, and a file it cannot read, or that holds
nothing before its cut, is one line: corrupt or cut.
"""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np

from ...frame import LocalFrame
from ...trace import FloatArray
from .records import (
    FORMAT_ULOG,
    UNKNOWN_KIND,
    VTOL,
    ForeignLog,
    ForeignLogError,
    Series,
    VehicleKind,
    first_line,
    increasing,
    mav_type_vehicle,
    quiet,
    series,
)

TOPICS = [
    "vehicle_global_position",
    "vehicle_local_position",
    "vehicle_gps_position",
    "sensor_gps",
    "vehicle_attitude",
    "vehicle_angular_velocity",
    "airspeed_validated",
    "vehicle_status",
    "vehicle_land_detected",
]
_GPS_TOPICS = ("vehicle_gps_position", "sensor_gps")
_ARMED = 2  # vehicle_status.arming_state ARMING_STATE_ARMED
_FIXED_WING = 2  # vehicle_status.vehicle_type VEHICLE_TYPE_FIXED_WING
Columns = dict[str, FloatArray]


class _NotingReads(io.BufferedReader):
    """The file pyulog reads: notes a read the end of the file cut short. pyulog reads each
    message as its 3-byte header, then its body; a whole file ends on a header read that finds
    nothing, a cut one inside a header or a body."""

    cut = False

    def read(self, size: int | None = -1) -> bytes:
        data = super().read(size)
        if size is not None and size > 0 and len(data) < size and (data or size != 3):
            self.cut = True
        return data


class _Topics:
    """The topics pyulog parsed (instance 0), each made float64 columns once, on first use."""

    def __init__(self, ulog: Any) -> None:
        self.ulog = ulog
        self._columns: dict[str, Columns | None] = {}

    def __call__(self, name: str) -> Columns | None:
        if name not in self._columns:
            self._columns[name] = None
            for d in getattr(self.ulog, "data_list", []):
                if d.name == name and d.multi_id == 0 and len(d.data["timestamp"]):
                    self._columns[name] = {
                        k: np.asarray(v, dtype=np.float64) for k, v in d.data.items()
                    }
                    break
        return self._columns[name]


def _rows(cols: Columns, keep: np.ndarray[Any, Any]) -> Columns:
    return {k: v[keep] for k, v in cols.items()}


def _flag(cols: Columns, name: str) -> np.ndarray[Any, np.dtype[np.bool_]]:
    """A boolean field of a topic; true throughout where the log's version has no such field."""
    return cols[name] > 0 if name in cols else np.ones(cols["timestamp"].shape, bool)


def _local_to_global(local: Columns) -> tuple[FloatArray, ...]:
    """Latitude, longitude, AMSL of local NED positions, each around its own reference."""
    n = local["x"].size
    lat, lon, alt = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    refs = np.column_stack((local["ref_lat"], local["ref_lon"], local["ref_alt"]))
    for ref in np.unique(refs, axis=0):
        rows = np.all(refs == ref, axis=1)
        frame = LocalFrame(float(ref[0]), float(ref[1]), float(ref[2]))
        lat[rows], lon[rows], alt[rows] = frame.geodetic_arrays(
            local["y"][rows], local["x"][rows], -local["z"][rows]
        )
    return lat, lon, alt


def _gps(topics: _Topics) -> tuple[str, Columns] | None:
    """The first GPS topic with 3-D fixes: (name, columns lat/lon/alt in degrees and metres)."""
    for name in _GPS_TOPICS:
        gps = topics(name)
        if gps is None:
            continue
        gps = _rows(gps, gps["fix_type"] >= 3)
        if not gps["timestamp"].size:
            continue
        if "latitude_deg" in gps:  # PX4 v1.14 on
            gps["lat"], gps["lon"] = gps["latitude_deg"], gps["longitude_deg"]
            gps["alt"] = gps["altitude_msl_m"]
        else:  # 1e-7 degrees, millimetres
            gps["lat"], gps["lon"], gps["alt"] = (
                gps["lat"] * 1e-7,
                gps["lon"] * 1e-7,
                gps["alt"] * 1e-3,
            )
        return name, gps
    return None


def _positions(topics: _Topics, notes: list[str]) -> tuple[tuple[FloatArray, ...], str] | None:
    """((t, lat, lon, alt), where from) of the position estimate; None when the log has none."""
    glob = topics("vehicle_global_position")
    if glob is not None:
        t_s = glob["timestamp"] * 1e-6
        return increasing(t_s, glob["lat"], glob["lon"], glob["alt"]), "vehicle_global_position"
    local = topics("vehicle_local_position")
    if local is None:
        return None
    local = _rows(local, _flag(local, "xy_valid") & _flag(local, "xy_global"))
    if not local["timestamp"].size:
        return None
    resets = np.unique(local.get("xy_reset_counter", np.zeros(1)))
    if resets.size > 1:
        notes.append(f"{resets.size - 1} EKF position resets in the log")
    lat, lon, alt = _local_to_global(local)
    return (
        increasing(local["timestamp"] * 1e-6, lat, lon, alt),
        "vehicle_local_position x/y/z around ref_lat/ref_lon/ref_alt",
    )


def _velocity(topics: _Topics, t: FloatArray, gps: Columns | None) -> tuple[Any, Any, str]:
    local = topics("vehicle_local_position")
    if local is not None:
        local = _rows(local, _flag(local, "v_xy_valid"))
    for cols, source, n, e in (
        (local, "vehicle_local_position.vx/vy", "vx", "vy"),
        (gps, "GPS vel_n_m_s/vel_e_m_s", "vel_n_m_s", "vel_e_m_s"),
    ):
        if cols is None:
            continue
        if "vel_ned_valid" in cols:
            cols = _rows(cols, cols["vel_ned_valid"] > 0)
        if cols["timestamp"].size >= 2:
            lt, lvn, lve = increasing(cols["timestamp"] * 1e-6, cols[n], cols[e])
            return np.interp(t, lt, lvn), np.interp(t, lt, lve), source
    return None, None, ""


def _attitude(topics: _Topics) -> tuple[Series | None, Series | None, Series | None]:
    """Roll, yaw and the body yaw rate."""
    roll = yaw = None
    att = topics("vehicle_attitude")
    local = topics("vehicle_local_position")
    if att is not None:
        w, x, y, z = (att[f"q[{i}]"] for i in range(4))
        ta = att["timestamp"] * 1e-6
        roll = series(
            ta, np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)), "vehicle_attitude.q"
        )
        yaw = series(ta, np.mod(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
                                math.tau), "vehicle_attitude.q")  # fmt: skip
    elif local is not None and "heading" in local:
        yaw = series(local["timestamp"] * 1e-6, np.mod(local["heading"], math.tau),
                     "vehicle_local_position.heading")  # fmt: skip
    rates = topics("vehicle_angular_velocity")
    yaw_rate = None
    if rates is not None:
        yaw_rate = series(rates["timestamp"] * 1e-6, rates["xyz[2]"], "vehicle_angular_velocity")
    return roll, yaw, yaw_rate


def _states(topics: _Topics) -> tuple[VehicleKind, Series | None, Series | None]:
    """What flew, when it was in the air, and (a VTOL) when in fixed-wing flight."""
    status = topics("vehicle_status")
    land = topics("vehicle_land_detected")
    kind, in_air, fw = UNKNOWN_KIND, None, None
    if land is not None:
        in_air = series(land["timestamp"] * 1e-6, 1.0 - (land["landed"] > 0),
                        "vehicle_land_detected.landed")  # fmt: skip
    if status is None:
        mav_type = topics.ulog.initial_parameters.get("MAV_TYPE")
        if mav_type is not None:
            kind = mav_type_vehicle(int(mav_type), "parameter MAV_TYPE")
        return kind, in_air, fw
    ts = status["timestamp"] * 1e-6
    if "system_type" in status:
        kind = mav_type_vehicle(int(status["system_type"][0]), "vehicle_status.system_type")
    if "is_vtol" in status and status["is_vtol"].any():
        kind = VehicleKind(VTOL, "vehicle_status.is_vtol")
    if kind.kind == VTOL:
        if "vehicle_type" in status:
            as_plane = status["vehicle_type"] == _FIXED_WING
        else:  # before vehicle_type
            as_plane = status.get("is_rotary_wing", np.ones(ts.shape)) == 0
        in_transition = status.get("in_transition_mode", np.zeros(ts.shape)) > 0
        fw = series(ts, 1.0 * (as_plane & ~in_transition),
                    "vehicle_status.vehicle_type, in_transition_mode")  # fmt: skip
    if in_air is None and "arming_state" in status:
        in_air = series(ts, 1.0 * (status["arming_state"] == _ARMED),
                        "vehicle_status.arming_state: armed")  # fmt: skip
    return kind, in_air, fw


def _parse(path: str) -> tuple[Any, bool, str]:
    """pyulog's parse of the topics, whether the file ends inside a message, and what is wrong
    with it ("" when nothing)."""
    from pyulog import ULog

    with quiet() as said:
        try:
            with _NotingReads(io.FileIO(path, "rb")) as fh:
                ulog = ULog(fh, TOPICS)
                cut = fh.cut
        except Exception as exc:  # pyulog raises plain exceptions on a broken file
            why = first_line(said.text()) or str(exc)
            raise ForeignLogError(f"{path}: corrupt or cut {FORMAT_ULOG} ({why})") from None
        printed = first_line(said.text())
    damage = ""
    if cut:
        damage = "cut: the file ends inside a message"
    elif ulog.file_corruption:
        damage = "damaged: pyulog skipped corrupt data"
    if damage and printed:
        damage += f"; pyulog: {printed}"
    return ulog, cut, damage


def read_ulog(path: str) -> ForeignLog:
    ulog, cut, damage = _parse(path)
    topics = _Topics(ulog)
    notes: list[str] = [damage] if damage else []
    found = _positions(topics, notes)
    gps = _gps(topics)
    if found is not None:
        (t, lat, lon, alt), source = found
    elif gps is not None:
        name, cols = gps
        t_s = cols["timestamp"] * 1e-6
        t, lat, lon, alt = increasing(t_s, cols["lat"], cols["lon"], cols["alt"])
        source = f"{name} (raw GPS, 3-D fix)"
        notes.append(f"positions are raw GPS ({name}): the log has no position estimate")
    elif damage:
        raise ForeignLogError(f"{path}: corrupt or cut {FORMAT_ULOG} ({damage}): no position")
    else:
        raise ForeignLogError(
            f"{path}: {FORMAT_ULOG} without a position: no vehicle_global_position, no "
            "vehicle_local_position with a global reference (xy_global), no GPS with a 3-D fix"
        )
    vn, ve, vsource = _velocity(topics, t, gps[1] if gps else None)
    roll, yaw, yaw_rate = _attitude(topics)
    asp = topics("airspeed_validated")
    airspeed = None
    if asp is not None:
        airspeed = series(asp["timestamp"] * 1e-6, asp["true_airspeed_m_s"],
                          "airspeed_validated.true_airspeed_m_s")  # fmt: skip
    kind, in_air, fw = _states(topics)
    boot_utc = float(ulog.msg_info_dict.get("boot_time_utc_us", 0) or 0)
    return ForeignLog(
        path=path,
        format=FORMAT_ULOG,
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
        yaw_rate=yaw_rate,
        airspeed=airspeed,
        mission=(),
        utc_start_s=boot_utc * 1e-6 if boot_utc > 0 else None,
        notes=tuple(notes),
        vehicle=kind,
        in_air=in_air,
        fixed_wing_flight=fw,
        raw_gps=found is None,
        truncated=cut,
    )
