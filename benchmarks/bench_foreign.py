"""Reading a 30-minute foreign autopilot log (issue 13: ≤ 2 s).

Three 30-minute fixed-wing flights (a 50 m/s lazy figure over the scenario's field) are written
and read back with ``log.foreign.read.read_foreign``, best of ``--repeat`` (the machine is
shared: the minimum is the least disturbed), in process, the reader's imports not counted
(printed apart):

- MAVLink telemetry log, as the tests write it (pymavlink's encoder): HEARTBEAT 1 Hz;
  GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD at 10 Hz; plus SYS_STATUS at 10 Hz and RAW_IMU at 50 Hz
  as filler the reader must skip (a ground station records far more than the reader wants);
- ArduPilot DataFlash: POS, ATT, XKF1 at 25 Hz, GPS at 12.5 Hz, IMU filler at 100 Hz;
- PX4 ULog (when ``shared/reallogs`` is there): the real fixed-wing log's topics tiled out to
  30 minutes with pyulog's own writer.

The review of the tlog (read, frame, every check) is timed too, and so is the command as a fresh
process (imports included).

    python benchmarks/bench_foreign.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import importlib
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _foreign_logs import flight_along, write_dataflash, write_tlog
from flightcheck.log.foreign.read import read_foreign
from flightcheck.log.foreign.review import review_foreign
from flightcheck.scenario.load import load_scenario

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "direct-line.toml"
REAL_ULOG = next(
    (p for p in (REPO.parent / "shared", REPO.parent.parent / "shared") if p.is_dir()),
    REPO.parent / "shared",
) / "reallogs" / "px4-fixedwing-ekf-selector-whipsaw.ulg"  # fmt: skip
MINUTES = 30.0


def figure(hz: float) -> object:
    t = np.arange(0.0, MINUTES * 60.0, 1.0 / hz)
    w = 2 * math.pi / 600.0  # a 10-minute lap
    x = 10000.0 + 4000.0 * np.sin(w * t)
    y = 3000.0 * np.sin(2 * w * t)
    return flight_along(t, x, y, up_m=1000.0)


def add_filler_tlog(path: Path) -> None:
    """Interleave SYS_STATUS (10 Hz) and RAW_IMU (50 Hz) records, as a GCS records them."""
    import struct

    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    data = path.read_bytes()
    filler = bytearray()
    t0 = int.from_bytes(data[:8], "big")
    for i in range(int(MINUTES * 60 * 50)):
        ts = t0 + i * 20_000
        filler += struct.pack(">Q", ts) + mav.raw_imu_encode(ts, 0, 0, 1000, 0, 0, 0, 0, 0, 0).pack(
            mav
        )
        if i % 5 == 0:
            filler += struct.pack(">Q", ts) + mav.sys_status_encode(
                0, 0, 0, 500, 12000, 10, 90, 0, 0, 0, 0, 0, 0
            ).pack(mav)
    path.write_bytes(data + bytes(filler))  # order does not matter to the reader's cost


def tiled_ulog(src: Path, dst: Path) -> bool:
    from pyulog import ULog

    ulog = ULog(str(src))
    span = (ulog.last_timestamp - ulog.start_timestamp) * 1e-6
    reps = math.ceil(MINUTES * 60.0 / span)
    for d in ulog.data_list:
        ts = d.data["timestamp"]
        d.data = {
            k: (
                np.concatenate([ts + r * int(span * 1e6) for r in range(reps)])
                if k == "timestamp"
                else np.tile(v, reps)
            )
            for k, v in d.data.items()
        }
    ulog.write_ulog(str(dst))
    return True


def best(fn: object, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    scenario = load_scenario(SCENARIO)
    for mod in ("pymavlink.dialects.v20.common", "pymavlink.DFReader", "pyulog"):
        t = time.perf_counter()
        importlib.import_module(mod)
        print(f"import {mod}: {time.perf_counter() - t:.2f} s")
    with tempfile.TemporaryDirectory() as tmp:
        logs: dict[str, Path] = {}
        tlog = Path(tmp) / "uav1.tlog"
        write_tlog(tlog, scenario.origin, figure(10.0))
        add_filler_tlog(tlog)
        logs["MAVLink tlog"] = tlog
        dflash = Path(tmp) / "uav1.bin"
        write_dataflash(dflash, scenario.origin, figure(25.0), imu_hz=100.0)
        logs["DataFlash"] = dflash
        if REAL_ULOG.exists():
            ulg = Path(tmp) / "uav1.ulg"
            tiled_ulog(REAL_ULOG, ulg)
            logs["PX4 ULog"] = ulg
        else:
            print(f"PX4 ULog: skipped ({REAL_ULOG} not on this machine)")
        print(f"\n{'log':14s} {'MB':>6s} {'positions':>10s} {'minutes':>8s} {'read s':>7s}")
        for name, path in logs.items():
            log = read_foreign(path)
            secs = best(lambda p=path: read_foreign(p), args.repeat)
            mb = path.stat().st_size / 1e6
            mins = log.duration_s / 60
            print(
                f"{name:14s} {mb:6.1f} {log.t_s.size:10d} {mins:8.1f} {secs:7.2f}  (target ≤ 2 s)"
            )
        secs = best(lambda: review_foreign([str(tlog)], scenario, plan=None), args.repeat)
        print(f"\nreview of the tlog in process (read, frame, every check): {secs:.2f} s")
        t = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-c", "import sys; from flightcheck.cli import main; "
             "sys.exit(main(sys.argv[1:]))", "review", str(tlog), "--scenario", str(SCENARIO)],
            capture_output=True,
            check=False,
        )  # fmt: skip
        secs = time.perf_counter() - t
        print(f"flightcheck review of the tlog as a command: {secs:.2f} s (exit {done.returncode})")


if __name__ == "__main__":
    main()
