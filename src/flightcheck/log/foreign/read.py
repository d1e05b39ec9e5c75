"""Flight logs of other autopilots: what one holds (``ForeignLog``), and which reader reads it.

``read_foreign(path)`` tells the format by the file's first bytes — PX4 ULog (``ULog`` magic,
``ulog``, pyulog), ArduPilot DataFlash (``0xA3 0x95`` and a FMT record,
``dataflash``, pymavlink's DataFlash reader), MAVLink telemetry log (an 8-byte time then a
MAVLink 1 or 2 packet, ``tlog``, pymavlink) — and returns the log's flight in SI on its
own clock: positions (WGS-84 latitude, longitude, AMSL height), the ground velocity where logged,
attitude, airspeed and mission items where the log has them, and where each came from.
``foreign_trace`` makes the ``Trace`` the checks take of it. A file that is none of these, or
holds no position, is a ``ForeignLogError`` (one line, exit 2).
"""

from __future__ import annotations

import os

from .records import (
    FORMAT_DATAFLASH,
    FORMAT_TLOG,
    FORMAT_ULOG,
    ForeignLog,
    ForeignLogError,
)

ULOG_MAGIC = b"ULog\x01\x12\x35"
DATAFLASH_HEAD = b"\xa3\x95\x80"  # message header + the FMT type: every DataFlash log starts so
MAVLINK_STX = (0xFE, 0xFD)  # MAVLink 1, MAVLink 2 start bytes


def sniff(path: str) -> str | None:
    """The foreign format of ``path`` by its first bytes, or None (an MCAP or anything else)."""
    with open(path, "rb") as fh:
        head = fh.read(32)
    if head.startswith(ULOG_MAGIC):
        return FORMAT_ULOG
    if head.startswith(DATAFLASH_HEAD):
        return FORMAT_DATAFLASH
    if len(head) >= 10 and head[8] in MAVLINK_STX:
        return FORMAT_TLOG
    return None


def read_foreign(path: str | os.PathLike[str]) -> ForeignLog:
    """Read a PX4 ULog, ArduPilot DataFlash or MAVLink telemetry log (told by its content)."""
    label = os.fspath(path)
    kind = sniff(label)
    if kind == FORMAT_ULOG:
        from .ulog import read_ulog

        log = read_ulog(label)
    elif kind == FORMAT_DATAFLASH:
        from .dataflash import read_dataflash

        log = read_dataflash(label)
    elif kind == FORMAT_TLOG:
        from .tlog import read_tlog

        log = read_tlog(label)
    else:
        raise ForeignLogError(
            f"{label}: not a flight log (an MCAP run log, a PX4 ULog, an ArduPilot DataFlash "
            ".bin or a MAVLink .tlog)"
        )
    if log.t_s.size == 0:
        what = f"corrupt or cut {kind} (the file ends inside a message)" if log.truncated else (
            f"{kind} without a position")  # fmt: skip
        raise ForeignLogError(f"{label}: {what} ({log.position_source})")
    return log
