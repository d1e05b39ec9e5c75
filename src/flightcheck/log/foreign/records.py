"""The records of a foreign autopilot's log (``ForeignLog``, ``Series``, ``LoggedCommand``,
``VehicleKind``), the format names and the error, and the helpers every reader uses (sorted
series, what a MAVLink ``MAV_TYPE`` is, a library kept quiet); the readers are ``ulog``,
``dataflash`` and ``tlog``, chosen by ``read.read_foreign``.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import os
import sys
import tempfile
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import IO

import numpy as np
import numpy.typing as npt

from ...errors import InputError
from ...trace import FloatArray

FORMAT_ULOG = "PX4 ULog"
FORMAT_DATAFLASH = "ArduPilot DataFlash"
FORMAT_TLOG = "MAVLink telemetry log"


class ForeignLogError(InputError):
    """The file is no flight log flightcheck reads, or holds nothing to check."""


FIXED_WING = "fixed wing"
VTOL = "VTOL"  # flies as a multirotor and as a fixed wing: judged in fixed-wing flight only
ROTORCRAFT = "rotorcraft"  # multirotor or helicopter: no fixed-wing turn-rate or bank limit
NOT_AN_AIRCRAFT = "not an aircraft"  # rover, boat, submarine
UNKNOWN = "unknown"  # the log does not say: judged as the scenario's fixed-wing airframe
Q_MODES = frozenset((17, 18, 19, 20, 21, 22, 23, 25))  # ArduPlane's VTOL flight modes (QHOVER…)

_MAV_TYPES = {  # MAVLink MAV_TYPE → kind (the vehicles; components such as a GCS are left out)
    1: FIXED_WING,
    **dict.fromkeys((2, 3, 4, 13, 14, 15, 29, 35, 43), ROTORCRAFT),
    **dict.fromkeys(range(19, 26), VTOL),
    **dict.fromkeys((10, 11, 12), NOT_AN_AIRCRAFT),
}
MAV_TYPE_NAMES = {1: "fixed wing", 2: "quadrotor", 3: "coaxial", 4: "helicopter", 10: "rover",
                  11: "boat", 12: "submarine", 13: "hexarotor", 14: "octorotor", 15: "tricopter",
                  19: "VTOL duo-rotor tailsitter", 20: "VTOL quad-rotor tailsitter",
                  21: "VTOL tiltrotor", 22: "VTOL fixed-rotor", 23: "VTOL tailsitter",
                  24: "VTOL tiltwing", 29: "dodecarotor", 35: "decarotor",
                  43: "multirotor"}  # fmt: skip


def mav_type_kind(mav_type: int) -> str | None:
    """The kind of a vehicle of MAVLink type ``mav_type``, None for a component (GCS, gimbal…)."""
    return _MAV_TYPES.get(mav_type)


@dataclass(frozen=True)
class VehicleKind:
    """What flew, as the log says: ``FIXED_WING``, ``VTOL``, ``ROTORCRAFT``, ``NOT_AN_AIRCRAFT``
    or ``UNKNOWN``, and where the log says it."""

    kind: str
    source: str

    @property
    def text(self) -> str:
        return f"{self.kind} ({self.source})"


UNKNOWN_KIND = VehicleKind(UNKNOWN, "not in the log")


def mav_type_vehicle(mav_type: int, source: str) -> VehicleKind:
    """``VehicleKind`` of a MAVLink ``MAV_TYPE`` read from ``source`` (e.g. ``HEARTBEAT.type``)."""
    name = MAV_TYPE_NAMES.get(mav_type, "")
    said = f"{source} {mav_type}" + (f" ({name})" if name else "")
    return VehicleKind(mav_type_kind(mav_type) or UNKNOWN, said)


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
    vehicle: VehicleKind = UNKNOWN_KIND
    # states the log records, each a step function (held from each sample to the next) of 1/0:
    in_air: Series | None = None  # 1 in the air (landed/in-air state, else armed and flying)
    fixed_wing_flight: Series | None = None  # a VTOL's: 1 in fixed-wing flight (no transition)
    raw_gps: bool = False  # the positions are the GPS receiver's (no position estimate logged)
    truncated: bool = False  # the log's last message is cut (the file ends inside it)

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


def series(t_s: FloatArray, values: npt.ArrayLike, source: str) -> Series | None:
    """A ``Series`` of the finite samples, or None when there are none."""
    t, v = increasing(np.asarray(t_s, np.float64), np.asarray(values, np.float64))
    ok = np.isfinite(v)
    return Series(t[ok], v[ok], source) if ok.any() else None


class LibrarySaid:
    """What a library printed (and warned) inside ``quiet``: Python's prints and its C code's
    writes to the process's stdout and stderr alike."""

    def __init__(self, sink: IO[bytes]) -> None:
        self._sink = sink
        self._python = io.StringIO()

    def text(self) -> str:
        _flush_c_stdio()
        self._sink.seek(0)
        return self._python.getvalue() + self._sink.read().decode("utf-8", "replace")


def _flush_c_stdio() -> None:
    with contextlib.suppress(OSError, AttributeError):  # no C library to flush: nothing buffered
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def quiet() -> Iterator[LibrarySaid]:
    """Run a reader library with what it prints kept from the user (pyulog prints to stdout,
    pymavlink's compiled DataFlash indexer writes to the process's stderr): the file
    descriptors 1 and 2 go to a temporary file meanwhile, for an error line to quote."""
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile() as sink:
        said = LibrarySaid(sink)
        saved = [os.dup(1), os.dup(2)]
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            with (
                contextlib.redirect_stdout(said._python),
                contextlib.redirect_stderr(said._python),
                warnings.catch_warnings(),
            ):
                warnings.simplefilter("ignore")
                yield said
        finally:
            _flush_c_stdio()
            for fd, copy in zip((1, 2), saved, strict=True):
                os.dup2(copy, fd)
                os.close(copy)


def first_line(text: str) -> str:
    """The first non-empty line of what a library said ("" when nothing)."""
    return next((ln.strip() for ln in text.splitlines() if ln.strip()), "")
