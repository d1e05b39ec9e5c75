"""The records of a foreign autopilot's log (``ForeignLog``, ``Series``, ``LoggedCommand``), the
format names and the error, and two helpers every reader uses; the readers are
``ulog``, ``dataflash`` and ``tlog``, chosen by ``read.read_foreign``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...trace import FloatArray

FORMAT_ULOG = "PX4 ULog"
FORMAT_DATAFLASH = "ArduPilot DataFlash"
FORMAT_TLOG = "MAVLink telemetry log"


class ForeignLogError(InputError):
    """The file is no flight log flightcheck reads, or holds nothing to check."""


@dataclass(frozen=True, eq=False)
class Series:
    """One logged quantity on its own clock (seconds of the log), e.g. the roll at 50 Hz."""

    t_s: FloatArray
    values: FloatArray
    source: str  # the log's message and field, e.g. "ATTITUDE.roll"


@dataclass(frozen=True)
class LoggedCommand:
    """A mission item the log holds (DataFlash CMD, MAVLink MISSION_ITEM(_INT))."""

    t_s: float
    seq: int
    command: int  # MAV_CMD
    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass(frozen=True, eq=False)
class ForeignLog:
    """What another autopilot's log holds of a flight, in SI, on the log's clock."""

    path: str
    format: str  # FORMAT_ULOG, FORMAT_DATAFLASH or FORMAT_TLOG
    t_s: FloatArray  # position samples: seconds of the log's clock (increasing)
    lat_deg: FloatArray
    lon_deg: FloatArray
    amsl_m: FloatArray  # height above mean sea level (NaN where unknown)
    position_source: str
    vel_north_mps: FloatArray | None = None  # ground velocity at the position samples
    vel_east_mps: FloatArray | None = None  # (None: the positions are differenced)
    velocity_source: str = ""
    roll: Series | None = None  # bank, rad (None: the log has no attitude)
    yaw: Series | None = None  # true heading of the nose, rad CW from north
    yaw_rate: Series | None = None  # body yaw rate r, rad/s
    airspeed: Series | None = None  # m/s
    mission: tuple[LoggedCommand, ...] = ()
    utc_start_s: float | None = None  # UNIX time of the log's t = 0, where the log tells it
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if self.t_s.size else 0.0


def increasing(t_s: FloatArray, *columns: FloatArray) -> tuple[FloatArray, ...]:
    """``t_s`` and ``columns`` sorted by time, with repeated times (and NaN times) dropped."""
    ok = np.isfinite(t_s)
    t = t_s[ok]
    order = np.argsort(t, kind="stable")
    t = t[order]
    keep = np.concatenate(([True], np.diff(t) > 0)) if t.size else np.zeros(0, bool)
    return (t[keep], *(c[ok][order][keep] for c in columns))


def series(t_s: FloatArray, values: FloatArray, source: str) -> Series | None:
    """A ``Series`` of the finite samples, or None when there are none."""
    t, v = increasing(np.asarray(t_s, np.float64), np.asarray(values, np.float64))
    ok = np.isfinite(v)
    return Series(t[ok], v[ok], source) if ok.any() else None
