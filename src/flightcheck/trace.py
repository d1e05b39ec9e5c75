"""Flight traces: what one vehicle did, as numpy columns with units in their names.

A ``Trace`` is pure data (no JSBSim): the flight module fills it, the checks read it, the MCAP
log stores it column for column and ``review`` rebuilds it. ``End`` says why the run ended, as
Gymnasium separates terminated from truncated: ``arrived`` is success, ``timeout`` a truncation,
the rest failures; a log cut before a vehicle's end gives it the end ``END_UNKNOWN``. A trace read
from another autopilot's log (``log.foreign``) ends ``log_ended``, and its columns the log does
not hold (commands, sideslip, load factor; attitude where not logged) are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import StrEnum

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
END_UNKNOWN = "unknown: log truncated before the end"  # End.detail of a vehicle cut off


class EndReason(StrEnum):
    ARRIVED = "arrived"  # within the capture radius of the target
    TIMEOUT = "timeout"  # 1.5 × ETA + 60 s passed
    CRASHED = "crashed"  # ground contact
    DIVERGED = "diverged"  # NaN or non-finite state
    STALLED = "stalled"  # airspeed below stall / angle of attack past the stall
    FUEL_EXHAUSTED = "fuel_exhausted"  # an engine starved: no usable fuel (or battery) left
    TRIM_FAILED = "trim_failed"  # the initial condition could not be trimmed
    ERROR = "error"  # anything else that went wrong inside the run (detail says what)
    LOG_ENDED = (
        "log_ended"  # a foreign autopilot's log: it ends, and does not say how the flight did
    )


@dataclass(frozen=True)
class End:
    reason: EndReason
    t_s: float
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.reason is EndReason.ARRIVED


@dataclass(frozen=True)
class Event:
    t_s: float
    kind: str  # "segment", "replan", "popup", "arrived", "end", ...
    detail: str = ""


@dataclass(frozen=True, eq=False)
class Trace:
    """One vehicle's flight, sampled at the trace rate (≥ 20 Hz). All columns have equal length."""

    vehicle_id: str
    t_s: FloatArray
    east_m: FloatArray
    north_m: FloatArray
    alt_m: FloatArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    heading_rad: FloatArray  # true heading of the nose, CW from north
    course_rad: FloatArray  # ground-track course, CW from north
    bank_rad: FloatArray
    yaw_rate_rps: FloatArray  # body yaw rate r
    heading_rate_rps: FloatArray  # d(heading)/dt
    turn_rate_rps: FloatArray  # ground-track turn rate d(course)/dt
    airspeed_mps: FloatArray  # true airspeed
    groundspeed_mps: FloatArray
    beta_rad: FloatArray  # sideslip
    load_factor: FloatArray  # n_z in g
    cmd_bank_rad: FloatArray
    cmd_airspeed_mps: FloatArray
    cmd_alt_m: FloatArray
    segment: FloatArray  # index of the active plan segment (as float for a uniform column type)
    xtrack_m: FloatArray  # signed cross-track error to the active segment (+ right of track)
    safe_clearance_m: FloatArray  # distance to the nearest safe circle (negative inside)
    sam_clearance_m: FloatArray  # distance to the nearest true SAM range (negative inside)
    events: tuple[Event, ...] = ()
    end: End = End(EndReason.ERROR, 0.0, "not flown")

    @classmethod
    def column_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls) if f.name not in ("vehicle_id", "events", "end"))

    def column(self, name: str) -> FloatArray:
        if name not in self.column_names():
            raise KeyError(name)
        arr: FloatArray = getattr(self, name)
        return arr

    @property
    def n_samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if self.n_samples else 0.0


TRACE_COLUMNS = Trace.column_names()  # the columns of every trace, in order
