"""Benchmark: the report page of the demo's log (``make demo`` writes ``out/run.mcap``: paper-fig15,
6 vehicles, 19 minutes).

Targets (the report's): ``flightcheck report out/run.mcap`` ≤ 3 s in a fresh process; the page
≤ 5 MB; first paint ≤ 2 s in headless Chromium. Prints, over ``--repeat`` runs each (median
and range): the wall time of the command in a fresh process, the page's size and what in it is
the plotly.js bundle, and in headless Chromium (offline, from ``file://``) the first contentful
paint and the time until every plot is drawn. Asserts nothing.

    .venv/bin/python benchmarks/bench_report.py [--log out/run.mcap] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flightcheck.report.browser import find_chromium, open_page
from flightcheck.report.render import PLOTLY_JS

REPO = Path(__file__).resolve().parents[1]


def _spread(xs: list[float], unit: str, scale: float = 1.0) -> str:
    xs = [x * scale for x in xs]
    return f"{statistics.median(xs):.2f} {unit} (range {min(xs):.2f}–{max(xs):.2f}, n={len(xs)})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", default=str(REPO / "out" / "run.mcap"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    if not os.path.isfile(args.log):
        sys.exit(f"{args.log}: no such log (make demo writes out/run.mcap)")
    exe = Path(sys.executable).with_name("flightcheck")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; load {os.getloadavg()[0]:.2f}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "report.html"
        walls, cpus = [], []
        for _ in range(args.repeat):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run([str(exe), "report", args.log, "--out", str(page)], check=True,
                           stdout=subprocess.DEVNULL)  # fmt: skip
            walls.append(time.perf_counter() - t0)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        size = page.stat().st_size
        bundle = PLOTLY_JS.stat().st_size
        print(f"flightcheck report {args.log} (fresh process): wall {_spread(walls, 's')}")
        print(f"  its CPU time (user + sys; wall on an idle machine): {_spread(cpus, 's')}")
        print(f"page: {size / 1e6:.2f} MB (the plotly.js basic bundle {bundle / 1e6:.2f} MB)")
        if find_chromium() is None:
            print("headless Chromium: not installed (Debian: apt-get install chromium)")
            return
        paints, plots = [], []
        for _ in range(args.repeat):
            visit = open_page(page)
            if visit.errors:
                print(f"page errors: {visit.errors}")
            paints.append(visit.first_paint_ms or float("nan"))
            plots.append(visit.plots_ms or float("nan"))
        print(f"headless Chromium first contentful paint: {_spread(paints, 's', 1e-3)}")
        print(f"headless Chromium every plot drawn: {_spread(plots, 's', 1e-3)}")


if __name__ == "__main__":
    main()
