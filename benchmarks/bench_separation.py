"""Separation between vehicles: how fast the check is, and how well the plan predicts the flight.

Targets (issue 11): the ``separation`` check ≤ 5 % of ``review`` for 6 vehicles × 30 minutes, and
it scales to 20 vehicles; with deconfliction on, every multi-vehicle scenario passes
``separation`` in calm air and in light turbulence (no false alarm), the must-fail scenario fails
it in both (no miss), and the plan's predicted closest approach of each pair agrees with the
flown one within a stated bound.

1. ``--speed``: the bench_log 6-vehicle 30-minute mission is flown and logged once; ``review``
   in process (``read_run`` + ``check_run``) and the separation check alone are timed on it
   (best of several). Then synthetic exact traces of 6, 10 and 20 vehicles × 30 minutes at
   20 Hz — converging lanes (every pair within metres of another at some moment) and a formation
   (lanes 4 km apart flown exactly alike: nothing prunes, the worst case) — on one clock and on
   staggered clocks (each pair's samples merged), time the check alone.
2. ``--quality``: every multi-vehicle scenario of ``scenarios/`` (and fail-separation with
   deconfliction on) is flown in calm air and in light turbulence in a 10 m/s wind from 0°, 90°,
   180° and 270° (``--seeds`` seeds each); per run the verdict of ``separation``, per pair the
   planned closest horizontal approach against the flown one, and per vehicle the largest
   altitude error from its commanded profile after the level-off.

    python benchmarks/bench_separation.py [--speed] [--quality] [--seeds 2]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from flightcheck.checks.separation import check_separation, flown_tracks, separation_series
from flightcheck.checks.suite import check_run
from flightcheck.encounters import Track, closest, pair_minima
from flightcheck.errors import InputError
from flightcheck.log.reader import read_run
from flightcheck.plan import MissionPlan
from flightcheck.planning.deconflict import PROTECT_FACTOR
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.trajectory import planned_track
from flightcheck.planning.vehicles import steady_wind
from flightcheck.run import run_scenario
from flightcheck.scenario.load import load_scenario, parse_scenario
from flightcheck.scenario.model import Mission, Scenario
from flightcheck.trace import Trace

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_log import big_scenario_toml  # noqa: E402  # a sibling script of this folder


def best_of(fn: Callable[[], object], runs: int) -> float:
    fn()
    best = math.inf
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def synthetic(n: int, *, minutes: float = 30.0, hz: float = 20.0, stagger: bool = False
              ) -> list[Trace]:  # fmt: skip
    """n vehicles on lanes that converge to the middle and fan out again (55 m/s, 1000 m)."""
    out = []
    for k in range(n):
        t = np.arange(0.0, minutes * 60.0, 1.0 / hz) + (k * 0.013 if stagger else 0.0)
        y0 = 4000.0 * (k - (n - 1) / 2)
        x = 55.0 * t
        y = y0 * np.abs(np.cos(math.pi * t / t[-1])) + 200.0 * np.sin(t / 60.0 + k)
        full = np.full(t.shape, 1.0)
        cols = {c: 0.0 * full for c in Trace.column_names()}
        cols.update(t_s=t, east_m=x, north_m=y, alt_m=1000.0 + 60.0 * (k % 2) * full)
        out.append(Trace(vehicle_id=f"v{k}", **cols))
    return out


def formation(n: int, *, minutes: float = 30.0, hz: float = 20.0, stagger: bool = False
              ) -> list[Trace]:  # fmt: skip
    """n vehicles in lanes 4 km apart flying alike (tracking noise of 0.3 m): the distance
    hardly changes, so no bin can be pruned for the neighbouring pairs (the worst case of the
    branch and bound)."""
    out = []
    rng = np.random.default_rng(n)
    for k in range(n):
        t = np.arange(0.0, minutes * 60.0, 1.0 / hz) + (k * 0.013 if stagger else 0.0)
        cols = {c: 0.0 * t for c in Trace.column_names()}
        y = 4000.0 * k + 100.0 * np.sin(t / 50.0) + rng.normal(0.0, 0.3, t.shape)
        cols.update(t_s=t, east_m=55.0 * t, north_m=y, alt_m=1000.0 + 0.0 * t)
        out.append(Trace(vehicle_id=f"v{k}", **cols))
    return out


def speed(tmp: Path) -> None:
    path = tmp / "bench-6x30min.toml"
    path.write_text(big_scenario_toml())
    sc = load_scenario(path)
    log = tmp / "bench-6x30min.mcap"
    t0 = time.perf_counter()
    run_scenario(sc, log_path=log)
    print(f"6-vehicle 30-minute mission flown and logged in {time.perf_counter() - t0:.0f} s")
    run_log = read_run(log)
    n = sum(tr.n_samples for tr in run_log.traces)

    def review() -> object:
        lg = read_run(log)
        return check_run(lg.scenario, lg.plan, lg.traces, airframes=lg.airframes)

    t_review = best_of(review, 5)
    t_sep = best_of(lambda: check_separation(run_log.traces, sc.mission), 20)
    print(
        f"  review in process {t_review * 1e3:.0f} ms ({n} samples); separation check "
        f"{t_sep * 1e3:.1f} ms = {100 * t_sep / t_review:.1f} % of review (target ≤ 5 %)"
    )
    t_series = best_of(lambda: separation_series(run_log.traces, sc.mission), 5)
    print(f"  separation series for the log (1 Hz, exact per second): {t_series * 1e3:.1f} ms")
    mission = Mission()
    for kind, make in (("converging", synthetic), ("formation", formation)):
        for n_veh in (6, 10, 20):
            for stagger in (False, True):
                traces = make(n_veh, stagger=stagger)
                t_check = best_of(lambda traces=traces: check_separation(traces, mission), 3)
                row = check_separation(traces, mission)
                clock = "staggered clocks" if stagger else "one clock"
                print(
                    f"  {kind:<10} {n_veh:>2} vehicles × 30 min, {clock:<16}: check "
                    f"{t_check * 1e3:7.1f} ms ({n_veh * (n_veh - 1) // 2} pairs; "
                    f"{row.value:.0f} m)"
                )


def _variant(sc_text: str, name: str, extra: str) -> Scenario:
    return parse_scenario(sc_text + extra, f"{name}")


def _planned_minima(sc: Scenario) -> tuple[dict[frozenset[str], float], MissionPlan]:
    plan = plan_mission(sc)
    wind = steady_wind(sc)
    tracks: list[Track] = []
    for vp in plan.vehicles:
        assert vp.altitude is not None
        tracks.append(planned_track(vp, wind, vp.altitude, settle_s=0.0))
    return pair_minima(tracks), plan


def quality(seeds: int) -> None:
    files = [p for p in sorted((REPO / "scenarios").glob("*.toml"))]
    cases: list[tuple[str, str]] = []
    for p in files:
        text = p.read_text()
        sc = load_scenario(p)
        if len(sc.vehicles) < 2:
            continue
        cases.append((p.stem, text))
        if not sc.mission.deconflict:
            cases.append((p.stem + "+deconflict", text.replace("deconflict = false", "")))
    weathers = [("calm", "")]
    for d in (0, 90, 180, 270):
        for s in range(seeds):
            weathers.append(
                (f"light {d}° s{s}",
                 f'\n[wind]\nspeed_mps = 10.0\nfrom_deg = {d}.0\nturbulence = "light"\n'
                 f"seed = {11 + s}\n")
            )  # fmt: skip
    worst_dev = 0.0
    worst_alt = 0.0
    failures: list[str] = []
    print("prediction vs flight (pairs within 2 km planned; horizontal closest approach, m):")
    for name, text in cases:
        for wname, extra in weathers:
            body = text
            if "[wind]" in text and extra:
                continue  # the scenario has its own wind
            sc = _variant(body, f"{name}.toml", extra)
            try:
                planned, plan = _planned_minima(sc)
            except InputError as exc:  # e.g. a rendezvous the wind makes impossible
                print(f"  {name:<28} {wname:<14} infeasible: {str(exc).split(': ', 1)[1]}")
                continue
            t0 = time.perf_counter()
            traces = [tr for tr in run_scenario(sc).traces if tr.n_samples]
            wall = time.perf_counter() - t0
            flown = {tr.vehicle_id: tr for tr in traces}
            row = check_separation(traces, sc.mission)
            devs = []
            for pair, h_plan in planned.items():
                a, b = sorted(pair)
                if h_plan > 2000.0 or a not in flown or b not in flown:
                    continue
                c = closest(list(flown_tracks([flown[a], flown[b]])))
                if c is None:
                    continue
                devs.append((c.horizontal_m - h_plan, a, b, h_plan, c.horizontal_m))
            dev = max((abs(d[0]) for d in devs), default=0.0)
            worst_dev = max(worst_dev, dev)
            alt_err = 0.0
            for vp in plan.vehicles:
                tr = flown.get(vp.vehicle_id)
                if tr is None or vp.altitude is None:
                    continue
                level = vp.altitude.reach_s + 12.0
                m = tr.t_s > level
                if m.any():
                    alt_err = max(
                        alt_err, float(np.max(np.abs(tr.alt_m[m] - vp.altitude.cruise_m)))
                    )
            worst_alt = max(worst_alt, alt_err)
            expect_fail = name == "fail-separation"
            ok = (not row.passed) if expect_fail else row.passed
            if not ok:
                failures.append(f"{name} {wname}: {row.detail}")
            pairs = "; ".join(
                f"{a}–{b} {hp:.0f}→{hf:.0f}"
                for _, a, b, hp, hf in sorted(devs, key=lambda d: d[3])[:3]
            )
            print(
                f"  {name:<28} {wname:<14} separation {'pass' if row.passed else 'FAIL'} "
                f"{row.value:8.1f} m  |flown−planned| ≤ {dev:5.1f} m  alt err ≤ {alt_err:4.1f} m"
                f"  [{pairs}]  ({wall:.0f} s)"
            )
    print(
        f"worst |flown − planned| closest approach: {worst_dev:.1f} m (margin kept: "
        f"{(PROTECT_FACTOR - 1) * Mission().min_separation_m:.0f} m); worst altitude error "
        f"after level-off: {worst_alt:.1f} m (margin kept: "
        f"{Mission().min_vertical_separation_m:g} m)"
    )
    print(f"verdicts not as expected: {len(failures)}")
    for f in failures:
        print("  " + f)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", action="store_true")
    ap.add_argument("--quality", action="store_true")
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args()
    both = not (args.speed or args.quality)
    with tempfile.TemporaryDirectory() as tmp:
        if args.speed or both:
            speed(Path(tmp))
        if args.quality or both:
            quality(args.seeds)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (wall times suffer)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
