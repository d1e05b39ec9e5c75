"""Planner timing: the paper's three scenarios and random fields of 25–200 SAM sites; the memory
budget: the largest field that plans within 2 GB.

Prints, per case, the best of several in-process runs after a warm-up (60 for a paper scenario:
the machine is shared, and the best of many is what the code costs), and the peak memory.
For a paper scenario, "planner" is one tangent graph per turn radius, ``prepare`` with every
vehicle's start, plus, per vehicle, one ``shortest_each`` search to every target (what the
assignment needs); "mission.plan_mission" is the whole mission plan (assignment, speeds,
loiter) as the mission module does it. A random field is one graph plus one start→goal query
across it, with a start heading (Dubins start).
Targets: paper ≤ 20 ms, 100 sites ≤ 0.25 s, 200 sites ≤ 1.0 s, ≤ 500 MB.

Memory budget (``--budget-only`` runs just this part): with a 2 GB budget, the largest random
field (the generator above, about 12 % of the square covered) the planner accepts is found from
its bound (``planning.budget``), then planned (graph + the query) in a fresh process each: its
wall time and peak RSS; the next size is refused (one line: its time and peak RSS); the worst
case, a sparse field (0.05 % cover: nearly every bitangent clear) at the same limit, shows the
bound holds; and 20 000 sites under the default budget (a quarter of the machine) are refused.
Run: ``.venv/bin/python benchmarks/bench_planner.py [--budget-only | --skip-budget]``.
"""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from flightcheck.geometry import Vec2
from flightcheck.planning.budget import FieldTooLarge, gib, graph_bytes
from flightcheck.planning.field import live_circles
from flightcheck.planning.graph import TangentGraph
from flightcheck.planning.paths import Zone, zones_for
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
        from flightcheck.planning.vehicles import planning_turn_radius_m
        from flightcheck.scenario.airframes import vehicle_airframe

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


def random_field(n: int, seed: int = 0, cover: float = 0.12) -> Callable[[], object]:
    """n SAM sites (range 1.5–4 km, overlaps allowed) on a square sized for ``cover`` (about
    12 %), five radars, start and goal on opposite sides, start heading away from the goal."""
    zones, radars, start, goal, settings = _random_field(n, seed, cover)

    def run() -> object:
        g = TangentGraph(zones, radars, settings, min_turn_radius_m=C172_TURN_RADIUS_M)
        return g.shortest(start, goal, start_course_rad=math.radians(270.0))

    return run


def _random_field(
    n: int, seed: int = 0, cover: float = 0.12
) -> tuple[tuple[Zone, ...], list[Radar], Vec2, Vec2, PlannerSettings]:
    rng = np.random.default_rng(seed)
    side = math.sqrt(n * math.pi * 3000.0**2 / cover)
    sams: list[Sam] = []
    while len(sams) < n:
        p = (float(rng.uniform(0.05, 0.95) * side), float(rng.uniform(0, side)))
        sams.append(Sam(f"s{len(sams)}", p, float(rng.uniform(1500, 4000))))
    radars = [
        Radar(f"r{i}", (float(rng.uniform(0, side)), float(rng.uniform(0, side))), 15000.0)
        for i in range(5)
    ]
    zones = tuple(zones_for(sams, 0.1))
    start, goal = (-2000.0, side / 2), (side + 2000.0, side / 2)
    settings = PlannerSettings(threat_weight=0.5, threat_model="exact")
    return zones, radars, start, goal, settings


def field_bound(n: int, cover: float) -> int:
    """The bound of the random field's graph without its overlap markers (they add < 1 %)."""
    zones = _random_field(n, 0, cover)[0]
    centers = np.array([z.center_m for z in zones])
    radii = np.maximum([z.safe_radius_m for z in zones], C172_TURN_RADIUS_M)
    return graph_bytes(len(live_circles(centers, radii)), 0)


def one_field(n: int, cover: float, budget: int) -> None:
    """(In a fresh process) plan the random field under ``budget``; print the figures as JSON."""
    os.environ["FLIGHTCHECK_MEMORY_BUDGET"] = str(budget)
    t0 = time.perf_counter()
    try:
        zones, radars, start, goal, settings = _random_field(n, 0, cover)
        g = TangentGraph(zones, radars, settings, min_turn_radius_m=C172_TURN_RADIUS_M)
        path = g.shortest(start, goal, start_course_rad=math.radians(270.0))
        result = f"planned, {path.length_m / 1000:.0f} km, {len(g.base.bitangents.length_m)} legs"
    except FieldTooLarge as exc:
        result = "refused: " + str(exc).split(", over")[0].split("make ")[-1]
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({"n": n, "cover": cover, "wall_s": wall, "rss": rss, "result": result}))


def _child(n: int, cover: float, budget: int) -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, __file__, "--one-field", str(n), str(cover), str(budget)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    figures: dict[str, Any] = json.loads(out.splitlines()[-1])
    return figures


def budget_section(budget: int = 2 * 2**30) -> None:
    print(f"memory budget {gib(budget)}: the largest field that plans (each in a fresh process)")
    lo, hi = 10, 20_000  # the bench's field: the largest n whose bound fits the budget
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if field_bound(mid, 0.12) <= budget else (lo, mid)
    rows = [_child(lo, 0.12, budget), _child(lo + 1, 0.12, budget)]
    lo_s, hi_s = 10, 20_000  # the worst case: a sparse field, nearly every bitangent clear
    while hi_s - lo_s > 1:
        mid = (lo_s + hi_s) // 2
        lo_s, hi_s = (mid, hi_s) if field_bound(mid, 0.0005) <= budget else (lo_s, mid)
    rows.append(_child(lo_s, 0.0005, budget))
    default = int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") * 0.25)
    rows.append(_child(20_000, 0.12, default))
    print(f"  {'sites':>6} {'cover':>6} {'budget':>8} {'wall':>8} {'peak RSS':>9}  result")
    for r, b in zip(rows, [budget, budget, budget, default], strict=True):
        print(
            f"  {r['n']:>6} {r['cover'] * 100:>5.2f}% {gib(b):>8} "
            f"{r['wall_s']:>7.1f}s {gib(r['rss']):>9}  {r['result']}"
        )
    print(
        f"  largest field that plans within {gib(budget)}: {lo} sites of the bench's random "
        f"field ({lo_s} of a sparse one)"
    )


def main() -> int:
    if sys.argv[1:2] == ["--one-field"]:
        one_field(int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]))
        return 0
    if "--budget-only" in sys.argv:
        budget_section()
        return 0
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
    if "--skip-budget" not in sys.argv:
        budget_section()
    return 0


if __name__ == "__main__":
    sys.exit(main())
