"""Campaigns: memory against the number of runs, and the sequential decisions' error rates.

**Memory** (``--memory``): ``flightcheck campaign`` of 100 and then 1000 runs of a tiny
one-vehicle scenario written here (an Aerosonde flying 1.5 km past one SAM site in light
turbulence, the wind speed and direction dispersed, about 0.15 s a run), each in a fresh process
on ``--jobs`` local workers; the peak resident memory (RSS) of the command's own process and of
its whole process tree (scheduler, workers, run processes), sampled every 0.1 s, and the wall
time; and the command's RSS when the table on disk first holds ≥ 100, ≥ 500 and ≥ 1000 rows (it
grows by row groups of 256: rows 256 and 512 are flights under way, the start-up behind; the
last is the table closed, the plots about to be drawn). Target: 1000 runs need no more
memory than 100 (the rows are streamed to disk). Dask's own logs (bounded deques of 1000 to
10 000 entries in the scheduler, which lives in the command's process) fill over the first
thousand tasks.

**Sequential** (``--sequential``): Bernoulli draws only, no flying. For requirements P = 0.5,
0.9, 0.99 at 95 % confidence, ``--sims`` campaigns whose runs pass with probability p_true, each
looked at after every run up to ``--max-runs`` (the confidence sequence of ``batch.stats``):
how often it decides met and not met, and the median run at which it does; beside it the
fixed-n Clopper–Pearson interval re-checked every 10 runs (what ``--until-decided`` must not do).

    .venv/bin/python benchmarks/bench_campaign.py --memory [--runs 100,1000] [--jobs 2]
    .venv/bin/python benchmarks/bench_campaign.py --sequential [--sims 4000]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from flightcheck.batch.stats import clopper_pearson, sequential_status

TINY = """\
name = "bench-campaign"
description = "One Aerosonde, 1.5 km past one SAM site, light turbulence (bench_campaign.py)."

[[sam]]
id = "sam1"
position_m = [800.0, 400.0]
range_m = 250.0

[[vehicle]]
id = "uav1"
position_m = [0.0, 0.0]
altitude_m = 300.0
airframe = "aerosonde"
target = "t1"

[[target]]
id = "t1"
position_m = [1500.0, 0.0]

[wind]
speed_mps = 5.0
turbulence = "light"
"""


def _tree_rss(root: int) -> tuple[int, int]:
    """RSS of ``root`` and of it with all its descendants, bytes."""
    import psutil

    try:
        proc = psutil.Process(root)
        own = proc.memory_info().rss
        total = own
        for child in proc.children(recursive=True):
            with contextlib.suppress(psutil.Error):
                total += child.memory_info().rss
        return own, total
    except psutil.Error:
        return 0, 0


MARKS = (100, 500, 1000)  # rows on disk at which the command's RSS is noted


def _rows(csv: Path) -> int:
    try:
        with open(csv, "rb") as fh:
            return max(0, sum(1 for _ in fh) - 1)
    except FileNotFoundError:
        return 0


def fly_campaign(runs: int, jobs: int, folder: Path) -> tuple[float, int, int, int, dict[int, int]]:
    """(wall s, exit code, peak own RSS, peak tree RSS, own RSS at MARKS rows) of one campaign
    in a fresh process."""
    scenario = folder / "tiny.toml"
    scenario.write_text(TINY)
    cmd = [
        str(Path(sys.executable).parent / "flightcheck"), "campaign", str(scenario),
        "--runs", str(runs),
        "--disperse", "wind.speed_mps=uniform(0,10)", "--disperse", "wind.from_deg=uniform(0,360)",
        "--require", "all>=0.9", "--jobs", str(jobs), "--out", str(folder / f"c{runs}"),
    ]  # fmt: skip
    peak = [0, 0]
    at: dict[int, int] = {}
    csv = folder / f"c{runs}" / "campaign.csv"
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def sample() -> None:
        k = 0
        while proc.poll() is None:
            own, total = _tree_rss(proc.pid)
            peak[0], peak[1] = max(peak[0], own), max(peak[1], total)
            k += 1
            if k % 10 == 0:  # once a second: count the rows on disk
                n = _rows(csv)
                for mark in MARKS:
                    if n >= mark and mark not in at and mark <= runs:
                        at[mark] = own
            time.sleep(0.1)

    watcher = threading.Thread(target=sample, daemon=True)
    watcher.start()
    code = proc.wait()
    watcher.join()
    return time.perf_counter() - t0, code, peak[0], peak[1], at


def memory(runs: list[int], jobs: int) -> None:
    mb = 1 / 2**20
    marks = "  ".join(f"at {m:>4} rows" for m in MARKS)
    print(f"{'runs':>6}  {'wall s':>7}  {'exit':>4}  {'peak command MB':>15}  "
          f"{'peak tree MB':>12}  command MB {marks}")  # fmt: skip
    for n in runs:
        with tempfile.TemporaryDirectory() as tmp:
            wall, code, own, tree, at = fly_campaign(n, jobs, Path(tmp))
        cells = "  ".join(f"{at[m] * mb:>12.0f}" if m in at else f"{'-':>12}" for m in MARKS)
        print(
            f"{n:>6}  {wall:>7.1f}  {code:>4}  {own * mb:>15.0f}  {tree * mb:>12.0f}  "
            f"{'':>10} {cells}"
        )


def _first(passes: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
    n = np.arange(1, passes.shape[1] + 1)
    status = sequential_status(passes, n[None, :], p, 0.95)
    decided = status != 0
    first = np.where(decided.any(axis=1), decided.argmax(axis=1), -1)
    return np.where(first >= 0, status[np.arange(len(first)), first], 0), first + 1


def _naive(passes: np.ndarray, p: float) -> tuple[float, float]:
    met = not_met = 0
    for row in passes[:400]:
        bounds = [clopper_pearson(int(row[i]), i + 1, 0.95) for i in range(9, len(row), 10)]
        met += any(lo >= p for lo, _ in bounds)
        not_met += any(hi < p for _, hi in bounds)
    n = min(len(passes), 400)
    return met / n, not_met / n


def sequential(sims: int, max_runs: int) -> None:
    rng = np.random.default_rng(1)
    print(
        f"confidence sequence at 95 %, a look after every run up to {max_runs} runs, "
        f"{sims} simulated campaigns per row; naive: Clopper–Pearson every 10 runs (400 each)"
    )
    print(f"{'P':>5} {'p_true':>7} {'met':>7} {'not met':>8} {'median n':>9}   naive met / not met")
    for p in (0.5, 0.9, 0.99):
        for p_true in sorted({p, p - (1 - p) / 2, min(1 - (1 - p) / 10, 0.9995), 1.0}):
            passes = np.cumsum(rng.random((sims, max_runs)) < p_true, axis=1, dtype=np.int32)
            side, at = _first(passes, p)
            med = np.median(at[side != 0]) if np.any(side != 0) else float("nan")
            naive = _naive(passes, p) if p_true == p else None
            tail = f"   {naive[0]:.3f} / {naive[1]:.3f}" if naive else ""
            print(
                f"{p:>5g} {p_true:>7g} {np.mean(side == 1):>7.3f} {np.mean(side == -1):>8.3f} "
                f"{med:>9.0f}{tail}"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--memory", action="store_true")
    ap.add_argument("--sequential", action="store_true")
    ap.add_argument("--runs", default="100,1000")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--sims", type=int, default=4000)
    ap.add_argument("--max-runs", type=int, default=3000)
    args = ap.parse_args()
    if not (args.memory or args.sequential):
        ap.error("say --memory or --sequential (or both)")
    if args.sequential:
        sequential(args.sims, args.max_runs)
    if args.memory:
        memory([int(n) for n in args.runs.split(",")], args.jobs)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
