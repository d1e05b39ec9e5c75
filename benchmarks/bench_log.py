"""Cost of the MCAP run log: overhead on ``fly``, bytes per state sample, ``review`` of a big log.

Targets (issue 4 §5): logging adds ≤ 15 % to the time of ``fly``; ≤ 120 bytes per vehicle state
sample on disk; ``review`` of a 6-vehicle 30-minute log ≤ 5 s.

1. Overhead: each scenario (one vehicle: wall.toml; six: paper-fig15-c172x.toml) is flown with
   and without a log, alternately, ``--repeat`` times; the fastest wall time of each is compared
   (the machine is shared, the minimum is the least disturbed), and so is the CPU time of the
   parent and its worker processes together (steadier on a loaded machine: what logging costs in
   work, whatever the other jobs take of the cores). The writer's own CPU time and the number of
   chunks it was handed are printed too (the rest of the difference is the chunks' transport).
2. A real 6-vehicle, 30-simulated-minute mission (about 99 km each, a few SAM sites on the way)
   is flown with a log; its bytes per sample, and the time of ``review`` on it: in process
   (``read_run`` + ``check_run``) and as the command (a fresh interpreter, imports included).

    python benchmarks/bench_log.py [--repeat 3] [--skip-overhead] [--skip-big]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flightcheck import run as run_module
from flightcheck.checks.suite import check_run
from flightcheck.log.reader import read_run
from flightcheck.log.writer import RunLogWriter
from flightcheck.run import RunResult, run_scenario
from flightcheck.scenario.load import load_scenario
from flightcheck.scenario.model import Scenario

REPO = Path(__file__).resolve().parents[1]
OVERHEAD_SCENARIOS = ("wall.toml", "paper-fig15-c172x.toml")


def big_scenario_toml(n_vehicles: int = 6, length_m: float = 112_000.0) -> str:
    """Six UAVs in lanes 4 km apart flying ~30 minutes east, around SAM sites on the way."""
    out = [
        'name = "bench-6x30min"',
        'description = "benchmark: six UAVs, about 30 minutes each"',
        "[origin]\nlat_deg = 31.25\nlon_deg = 32.30\nalt_m = 0.0",
    ]
    for k in range(n_vehicles):
        north = 4000.0 * k
        out.append(
            f'[[vehicle]]\nid = "uav{k + 1}"\nposition_m = [0.0, {north}]\nheading_deg = 90.0\n'
            f'altitude_m = 1000.0\nairframe = "c172x"\ntarget = "t{k + 1}"'
        )
        out.append(f'[[target]]\nid = "t{k + 1}"\nposition_m = [{length_m}, {north}]')
    for j, east in enumerate((25_000.0, 50_000.0, 75_000.0)):
        for k in range(n_vehicles):
            north = 4000.0 * k + (1200.0 if (j + k) % 2 else -1200.0)
            out.append(f'[[sam]]\nid = "s{j}_{k}"\nposition_m = [{east}, {north}]\nrange_m = 900.0')
    return "\n\n".join(out) + "\n"


class TimedWriter(RunLogWriter):
    """The writer, counting the CPU time of its own work (thread time: not inflated by the
    flight's workers competing for the cores)."""

    busy_s = 0.0
    chunks = 0

    def __init__(self, *args: object, **kwargs: object) -> None:
        t0 = time.thread_time()
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]  # same signature
        TimedWriter.busy_s += time.thread_time() - t0

    def write_chunk(self, vehicle_id: str, chunk: object) -> None:
        t0 = time.thread_time()
        super().write_chunk(vehicle_id, chunk)  # type: ignore[arg-type]  # a Trace
        TimedWriter.busy_s += time.thread_time() - t0
        TimedWriter.chunks += 1

    def close(self) -> None:
        t0 = time.thread_time()
        super().close()
        TimedWriter.busy_s += time.thread_time() - t0


def _cpu_s() -> float:
    """CPU time of this process and of its reaped children (the flight's worker processes)."""
    own, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _timed(sc: Scenario, log: Path | None) -> tuple[float, float, RunResult]:
    """Wall and CPU time of one run (with a log when ``log`` is given)."""
    w0, c0 = time.perf_counter(), _cpu_s()
    out = run_scenario(sc, log_path=log)
    return time.perf_counter() - w0, _cpu_s() - c0, out


def overhead(repeat: int, tmp: Path) -> None:
    print(f"logging overhead on fly (plan + fly + check; best of {repeat} runs each)")
    summary = []
    for name in OVERHEAD_SCENARIOS:
        sc = load_scenario(REPO / "scenarios" / name)
        bare, logged, bare_cpu, logged_cpu, busy = [], [], [], [], []
        size = n = chunks = 0
        log = tmp / f"{Path(name).stem}.mcap"
        for _ in range(repeat):
            wall, cpu, _ = _timed(sc, None)
            bare.append(wall)
            bare_cpu.append(cpu)
            TimedWriter.busy_s, TimedWriter.chunks = 0.0, 0
            wall, cpu, r = _timed(sc, log)
            logged.append(wall)
            logged_cpu.append(cpu)
            busy.append(TimedWriter.busy_s)
            chunks = TimedWriter.chunks
            size, n = os.path.getsize(log), sum(t.n_samples for t in r.traces)
        b, w = min(bare), min(logged)
        bc, wc = min(bare_cpu), min(logged_cpu)
        print(
            f"  {name} — {len(sc.vehicles)} vehicle(s), {n} samples, {chunks} chunks:\n"
            f"    wall: without log {b:6.2f} s, with log {w:6.2f} s, "
            f"overhead {100 * (w - b) / b:+5.1f} % (target ≤ 15 %)\n"
            f"    CPU (parent + workers): without log {bc:6.2f} s, with log {wc:6.2f} s, "
            f"overhead {100 * (wc - bc) / bc:+5.1f} %\n"
            f"    {size / n:5.1f} B/sample; the writer's own CPU {min(busy):.2f} s "
            f"({100 * min(busy) / b:.1f} % of the wall time without log)"
        )
        summary.append(
            f"{len(sc.vehicles)} vehicle(s) {100 * (w - b) / b:+.1f} % wall, "
            f"{100 * (wc - bc) / bc:+.1f} % CPU"
        )
    print("  overhead (target ≤ 15 %): " + "; ".join(summary))


def big(tmp: Path) -> None:
    path = tmp / "bench-6x30min.toml"
    path.write_text(big_scenario_toml())
    sc = load_scenario(path)
    log = tmp / "bench-6x30min.mcap"
    print("6-vehicle 30-minute mission (real flight, logged):")
    t0 = time.perf_counter()
    r = run_scenario(sc, log_path=log)
    fly_s = time.perf_counter() - t0
    n = sum(t.n_samples for t in r.traces)
    sim = max(t.duration_s for t in r.traces)
    size = os.path.getsize(log)
    print(
        f"  flown in {fly_s:.1f} s: {n} state samples, {sim / 60:.1f} simulated minutes, "
        f"{size / 1e6:.1f} MB, {size / n:.1f} B/sample (target ≤ 120); verdict "
        f"{'passed' if r.verdict.passed else 'failed ' + ', '.join(r.verdict.failing)}"
    )
    best_read = best_all = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        rl = read_run(log)
        t1 = time.perf_counter()
        check_run(rl.scenario, rl.plan, rl.traces, truncated=rl.truncated)
        t2 = time.perf_counter()
        best_read, best_all = min(best_read, t1 - t0), min(best_all, t2 - t0)
    print(f"  review in process: read {best_read:.2f} s, read + check {best_all:.2f} s")
    exe = Path(sys.executable).with_name("flightcheck")
    t0 = time.perf_counter()
    proc = subprocess.run([exe, "review", log], capture_output=True, text=True)
    cli_s = time.perf_counter() - t0
    print(
        f"  flightcheck review (fresh process, imports included): {cli_s:.2f} s, exit "
        f"{proc.returncode} (target ≤ 5 s)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-overhead", action="store_true")
    ap.add_argument("--skip-big", action="store_true")
    args = ap.parse_args()
    run_module.RunLogWriter = TimedWriter  # type: ignore[misc]  # time the writer's own work
    with tempfile.TemporaryDirectory(prefix="bench-log-") as d:
        if not args.skip_overhead:
            overhead(args.repeat, Path(d))
        if not args.skip_big:
            big(Path(d))


if __name__ == "__main__":
    main()
