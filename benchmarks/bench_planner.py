"""Planner timing: the paper's three scenarios and random fields of 25–200 SAM sites.

Prints, per case, the best of several in-process runs after a warm-up (60 for a paper scenario:
the machine is shared, and the best of many is what the code costs), and the peak memory.
For a paper scenario, "planner" is one tangent graph per turn radius, ``prepare`` with every
vehicle's start, plus, per vehicle, one ``shortest_each`` search to every target (what the
assignment needs); "mission.plan_mission" is the whole mission plan (assignment, speeds,
loiter) as the mission module does it. A random field is one graph plus one start→goal query
across it, with a start heading (Dubins start).
Targets: paper ≤ 20 ms, 100 sites ≤ 0.25 s, 200 sites ≤ 1.0 s, ≤ 500 MB.
Run: ``.venv/bin/python benchmarks/bench_planner.py``.
"""

from __future__ import annotations

import math
import os
import resource
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

from flightcheck.planning.graph import TangentGraph
from flightcheck.planning.paths import zones_for
from flightcheck.scenario.model import PlannerSettings, Radar, Sam, Scenario

ROOT = Path(__file__).resolve().parents[1]
C172_TURN_RADIUS_M = 62.0**2 / (9.80665 * math.tan(math.radians(30.0)))  # at 62 m/s, 30° bank


def best_of(fn: Callable[[], object], runs: int) -> tuple[float, float]:
    """Best wall time and best CPU time of ``runs`` calls, after one warm-up call."""
    fn()
    wall = cpu = math.inf
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def peak_mb(fn: Callable[[], object]) -> float:
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def scenario_planner(sc: Scenario) -> Callable[[], object]:
    try:
        from flightcheck.airframe import vehicle_airframe
        from flightcheck.planning.vehicles import planning_turn_radius_m

        radii = [planning_turn_radius_m(vehicle_airframe(sc, v)) for v in sc.vehicles]
    except ImportError:
        radii = [C172_TURN_RADIUS_M for _ in sc.vehicles]
    zones = zones_for(sc.sams, sc.planner.safety_margin)

    goals = [t.position_m for t in sc.targets]
    courses = [None if v.heading_deg is None else math.radians(v.heading_deg) for v in sc.vehicles]

    def run() -> object:
        graphs: dict[float, TangentGraph] = {}
        for r in radii:
            if r not in graphs:
                graphs[r] = TangentGraph(zones, sc.radars, sc.planner, min_turn_radius_m=r)
        for r, g in graphs.items():  # every vehicle's start legs in one pass, as mission does
            g.prepare(
                [
                    (v.position_m, c, goals)
                    for v, c, rv in zip(sc.vehicles, courses, radii, strict=True)
                    if rv == r
                ]
            )
        out = []
        for v, c, r in zip(sc.vehicles, courses, radii, strict=True):
            out.extend(graphs[r].shortest_each(v.position_m, goals, start_course_rad=c))
        return out

    return run


def random_field(n: int, seed: int = 0) -> Callable[[], object]:
    """n SAM sites (range 1.5–4 km, overlaps allowed) on a square sized for ~12 % cover, five
    radars, start and goal on opposite sides, start heading away from the goal."""
    rng = np.random.default_rng(seed)
    side = math.sqrt(n * math.pi * 3000.0**2 / 0.12)
    sams = []
    while len(sams) < n:
        p = (float(rng.uniform(0.05, 0.95) * side), float(rng.uniform(0, side)))
        sams.append(Sam(f"s{len(sams)}", p, float(rng.uniform(1500, 4000))))
    radars = [
        Radar(f"r{i}", (float(rng.uniform(0, side)), float(rng.uniform(0, side))), 15000.0)
        for i in range(5)
    ]
    zones = zones_for(sams, 0.1)
    start, goal = (-2000.0, side / 2), (side + 2000.0, side / 2)
    settings = PlannerSettings(threat_weight=0.5, threat_model="exact")

    def run() -> object:
        g = TangentGraph(zones, radars, settings, min_turn_radius_m=C172_TURN_RADIUS_M)
        return g.shortest(start, goal, start_course_rad=math.radians(270.0))

    return run


def main() -> int:
    rows: list[tuple[str, str, tuple[float, float], float]] = []
    try:
        from flightcheck.scenario.load import load_scenario
    except ImportError:
        load_scenario = None  # type: ignore[assignment]  # the loader is another helper's
    if load_scenario is not None:
        for name in ("paper-fig13", "paper-fig14", "paper-fig15"):
            path = ROOT / "scenarios" / f"{name}.toml"
            if not path.exists():
                continue
            sc = load_scenario(path)
            fn = scenario_planner(sc)
            label = f"{len(sc.vehicles)} UAV × {len(sc.targets)} tgt, {len(sc.sams)} SAM"
            rows.append((name, label + " (planner)", best_of(fn, 60), peak_mb(fn)))
            from flightcheck.planning import mission

            def whole(sc: Scenario = sc) -> object:
                mission.assignment.cache_clear()  # the module memoises per scenario
                return mission.plan_mission(sc)

            rows.append(
                (name, "mission.plan_mission (uncached)", best_of(whole, 60), peak_mb(whole))
            )
    for n in (25, 50, 100, 200):
        fn = random_field(n)
        rows.append((f"random-{n}", f"{n} SAM, 5 radars, 1 query", best_of(fn, 5), peak_mb(fn)))
    print(f"{'case':<14} {'what':<38} {'wall (best)':>12} {'CPU (best)':>12} {'peak traced':>12}")
    for case, what, (wall, cpu), mb in rows:
        print(f"{case:<14} {what:<38} {wall * 1e3:>9.1f} ms {cpu * 1e3:>9.1f} ms {mb:>9.1f} MB")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (wall times suffer)")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"process peak RSS: {rss:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
