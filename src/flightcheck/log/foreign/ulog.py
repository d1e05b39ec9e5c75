"""PX4 ULog logs (``.ulg``) → ``ForeignLog``, with pyulog (``ULog(path, topics)``: only the
topics named are parsed, into numpy columns).

- positions: ``vehicle_global_position`` (lat, lon, alt AMSL) where logged; else
  ``vehicle_local_position`` x/y/z (north, east, down metres) around its reference point
  (ref_lat, ref_lon, ref_alt: the samples with ``xy_global``; each reference the EKF took, after
  a reset too, is its own frame), converted to WGS-84;
- ground velocity: ``vehicle_local_position`` vx/vy (m/s north/east);
- attitude: ``vehicle_attitude`` q (Hamilton w, x, y, z; body FRD to NED) → roll and yaw; else
  the yaw alone from ``vehicle_local_position.heading``; body yaw rate from
  ``vehicle_angular_velocity.xyz[2]``;
- airspeed: ``airspeed_validated.true_airspeed_m_s``.

ULog holds no mission waypoints. Times are ``timestamp`` (µs since boot); the UTC of t = 0 is the
log's ``boot_time_utc_us`` (newer PX4 writes it), else unknown.
"""

from __future__ import annotations

import math

import numpy as np

from ...frame import LocalFrame
from ...trace import FloatArray
from .records import FORMAT_ULOG, ForeignLog, ForeignLogError, increasing, series

TOPICS = [
    "vehicle_global_position",
    "vehicle_local_position",
    "vehicle_attitude",
    "vehicle_angular_velocity",
    "airspeed_validated",
]


def _data(ulog: object, name: str) -> dict[str, FloatArray] | None:
    for d in getattr(ulog, "data_list", []):
        if d.name == name and d.multi_id == 0:
            return {k: np.asarray(v, dtype=np.float64) for k, v in d.data.items()}
    return None


def _local_to_global(local: dict[str, FloatArray]) -> tuple[FloatArray, ...]:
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


def read_ulog(path: str) -> ForeignLog:
    from pyulog import ULog

    try:
        ulog = ULog(path, TOPICS)
    except Exception as exc:  # pyulog raises plain exceptions on a broken file
        raise ForeignLogError(f"{path}: {FORMAT_ULOG} pyulog cannot read ({exc})") from None
    notes: list[str] = []
    glob = _data(ulog, "vehicle_global_position")
    local = _data(ulog, "vehicle_local_position")
    vn = ve = None
    vsource = ""
    if glob is not None and glob["timestamp"].size:
        t, lat, lon, alt = increasing(
            glob["timestamp"] * 1e-6, glob["lat"], glob["lon"], glob["alt"]
        )
        source = "vehicle_global_position"
    elif local is not None:
        ok = (local.get("xy_valid", 1) > 0) & (local.get("xy_global", 1) > 0)
        local = {k: v[ok] for k, v in local.items()}
        if not local["timestamp"].size:
            raise ForeignLogError(
                f"{path}: {FORMAT_ULOG}: vehicle_local_position has no global reference "
                "(xy_global false): its positions cannot be placed in the scenario"
            )
        lat, lon, alt = _local_to_global(local)
        t, lat, lon, alt = increasing(local["timestamp"] * 1e-6, lat, lon, alt)
        source = "vehicle_local_position x/y/z around ref_lat/ref_lon/ref_alt"
        resets = local.get("xy_reset_counter")
        if resets is not None and np.unique(resets).size > 1:
            notes.append(f"{np.unique(resets).size - 1} EKF position resets in the log")
    else:
        raise ForeignLogError(f"{path}: {FORMAT_ULOG} without vehicle_global/local_position")
    if local is not None and local["timestamp"].size >= 2:
        lt, lvx, lvy = increasing(local["timestamp"] * 1e-6, local["vx"], local["vy"])
        vn, ve = np.interp(t, lt, lvx), np.interp(t, lt, lvy)
        vsource = "vehicle_local_position.vx/vy"
    roll = yaw = yaw_rate = None
    att = _data(ulog, "vehicle_attitude")
    if att is not None and att["timestamp"].size:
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
    rates = _data(ulog, "vehicle_angular_velocity")
    if rates is not None:
        yaw_rate = series(rates["timestamp"] * 1e-6, rates["xyz[2]"], "vehicle_angular_velocity")
    asp = _data(ulog, "airspeed_validated")
    airspeed = None
    if asp is not None:
        airspeed = series(asp["timestamp"] * 1e-6, asp["true_airspeed_m_s"],
                          "airspeed_validated.true_airspeed_m_s")  # fmt: skip
    boot_utc = float(ulog.msg_info_dict.get("boot_time_utc_us", 0) or 0)
    utc = boot_utc * 1e-6 if boot_utc > 0 else None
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
        utc_start_s=utc,
        notes=tuple(notes),
    )
