"""Benchmark: a 6-vehicle, 30-minute run log (MCAP) → Rerun .rrd.

Targets (issue 5): the conversion (read the log, build the recording, write the .rrd) ≤ 3 s;
the .rrd ≤ 2 × the MCAP's size. The log is synthesized, not flown (30 minutes × 6 vehicles in
JSBSim would take minutes): each vehicle flies its plan exactly (``tests/_synthetic_run``) at
20 Hz, and the samples are written through the real log writer in one-second chunks, as
``fly_mission`` hands them over. Prints the figures; asserts nothing.

With ``--flown`` the log is a real flight instead: ``bench_log.py``'s six-UAV, 30-minute
scenario flown in JSBSim (a few minutes); ``--log RUN.mcap`` converts a given log.

    .venv/bin/python benchmarks/bench_view.py [--vehicles 6] [--minutes 30] [--flown | --log F]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _synthetic_run import fly_exactly, synthetic_run  # the test helper
from flightcheck.checks.suite import check_run
from flightcheck.log.reader import read_run
from flightcheck.log.writer import RunLogWriter
from flightcheck.scenario.load import parse_scenario
from flightcheck.scenario.model import Scenario
from flightcheck.trace import Trace
from flightcheck.view import recording as rerun_view


def scenario_toml(sc: Scenario) -> str:
    """The synthetic scenario as a TOML file (the log attaches it; ``read_run`` parses it)."""
    o = sc.origin
    out = [f'name = "{sc.name}"', "", "[origin]", f"lat_deg = {o.lat_deg}"]
    out += [f"lon_deg = {o.lon_deg}", f"alt_m = {o.alt_m}", ""]
    for s in sc.sams:
        out += ["[[sam]]", f'id = "{s.id}"', f"position_m = {list(s.position_m)}"]
        out += [f"range_m = {s.range_m}", ""]
    for r in sc.radars:
        out += ["[[radar]]", f'id = "{r.id}"', f"position_m = {list(r.position_m)}"]
        out += [f"range_m = {r.range_m}", ""]
    for v in sc.vehicles:
        out += ["[[vehicle]]", f'id = "{v.id}"', f"position_m = {list(v.position_m)}"]
        out += [f"heading_deg = {v.heading_deg}", f'target = "{v.target}"', ""]
    for t in sc.targets:
        out += ["[[target]]", f'id = "{t.id}"', f"position_m = {list(t.position_m)}", ""]
    for p in sc.popups:
        out += ["[[popup]]", f'id = "{p.id}"', f"position_m = {list(p.position_m)}"]
        out += [f"range_m = {p.range_m}", f"t_s = {p.t_s}", ""]
    return "\n".join(out)


def chunks(tr: Trace, seconds: float = 1.0) -> list[Trace]:
    """The trace in ``seconds``-long slices (events in theirs; the last one carries the end)."""
    edges = np.arange(tr.t_s[0], tr.t_s[-1] + seconds, seconds)
    idx = np.searchsorted(tr.t_s, edges)
    out = []
    for k, (a, b) in enumerate(itertools.pairwise(idx)):
        if b <= a:
            continue
        cols = {n: tr.column(n)[a:b] for n in tr.column_names()}
        t0, t1 = tr.t_s[a], tr.t_s[b - 1]
        evs = tuple(e for e in tr.events if t0 <= e.t_s <= t1)
        last = k == len(idx) - 2
        extra = {"end": tr.end} if last else {}
        out.append(Trace(vehicle_id=tr.vehicle_id, **cols, events=evs, **extra))
    return out


def synthesize(n_vehicles: int, minutes: float, mcap: Path) -> None:
    """A synthetic log: exact flights along a stretched synthetic field, via the real writer."""
    scale = 1.0  # stretch the field until the longest flight lasts the wanted time
    for _ in range(3):
        sc0, plan, tr0 = synthetic_run(n_vehicles, scale=scale)
        scale *= minutes * 60.0 / max(t.duration_s for t in tr0)
    vehicles = tuple(
        dataclasses.replace(v, target=plan.vehicles[i].target_id)
        for i, v in enumerate(sc0.vehicles)
    )
    toml = scenario_toml(dataclasses.replace(sc0, vehicles=vehicles))
    scenario = parse_scenario(toml, path="bench-view.toml")
    traces = tuple(fly_exactly(scenario, vp) for vp in plan.vehicles)
    print(f"{len(traces)} vehicles, {max(t.duration_s for t in traces) / 60:.1f} min (synthetic)")
    t = time.perf_counter()
    with RunLogWriter(mcap, scenario=scenario, scenario_toml=toml.encode(), plan=plan) as w:
        pieces = [chunks(tr) for tr in traces]
        for k in range(max(len(p) for p in pieces)):
            for p in pieces:
                if k < len(p):
                    w.write_chunk(p[k].vehicle_id, p[k])
        w.write_verdict(check_run(scenario, plan, traces))
    print(f"log written in {time.perf_counter() - t:.2f} s (not part of the target)")


def fly_big(tmp: Path, mcap: Path) -> None:
    """``bench_log.py``'s six-UAV, 30-minute scenario flown in JSBSim and logged."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_log import big_scenario_toml
    from flightcheck.run import run_scenario
    from flightcheck.scenario.load import load_scenario

    toml = tmp / "bench-6x30min.toml"
    toml.write_text(big_scenario_toml())
    t = time.perf_counter()
    r = run_scenario(load_scenario(toml), log_path=mcap)
    print(f"flown and logged in {time.perf_counter() - t:.0f} s (not part of the target)")
    print(f"{len(r.traces)} vehicles, {max(tr.duration_s for tr in r.traces) / 60:.1f} min")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=6)
    ap.add_argument("--minutes", type=float, default=30.0)
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--flown", action="store_true", help="fly a real 6-UAV 30-minute mission")
    src.add_argument("--log", metavar="RUN.mcap", help="convert this log")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        mcap, rrd = Path(tmp) / "run.mcap", Path(tmp) / "run.rrd"
        if args.log:
            mcap = Path(args.log)
        elif args.flown:
            fly_big(Path(tmp), mcap)
        else:
            synthesize(args.vehicles, args.minutes, mcap)
        n = sum(t.n_samples for t in read_run(mcap).traces)
        print(f"{n} state samples in the log")

        # pyarrow imports pandas on its first array of Python objects (any Rerun logging does it
        # once per process); timed apart, it is paid once by `flightcheck view`.
        ti = time.perf_counter()
        pa.array(["first use"])
        t_import = time.perf_counter() - ti
        t0 = time.perf_counter()
        run = read_run(mcap)
        t1 = time.perf_counter()
        rec = rerun_view.recording_from_log(run)
        t2 = time.perf_counter()
        rerun_view.save_rrd(rec, rrd)
        t3 = time.perf_counter()
        size_mcap, size_rrd = mcap.stat().st_size, rrd.stat().st_size

    total = t3 - t0
    print(f"read_run (MCAP → records)      {t1 - t0:6.2f} s")
    print(f"build_recording                {t2 - t1:6.2f} s")
    print(f"save_rrd (encode, write)       {t3 - t2:6.2f} s")
    print(f"conversion total               {total:6.2f} s   (target ≤ 3 s)")
    print(f"+ first-use import (pandas)    {t_import:6.2f} s   (once per process)")
    print(f"build + save only              {t3 - t1:6.2f} s")
    print(f"MCAP {size_mcap / 1e6:7.2f} MB  ({size_mcap / n:5.1f} B/sample)")
    print(
        f"rrd  {size_rrd / 1e6:7.2f} MB  ({size_rrd / n:5.1f} B/sample)  "
        f"= {size_rrd / size_mcap:.2f} × MCAP   (target ≤ 2)"
    )


if __name__ == "__main__":
    main()
