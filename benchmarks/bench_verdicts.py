"""Verdict quality: the false-alarm rate of each check, the catch rate of the must-fail scenarios.

**False alarms.** paper-fig13, fig14 and fig15 — flown by the Aerosonde (the default files) and
by the c172x (their ``-c172x`` copies) — are flown as planned — correct flights by construction:
the plan keeps every margin and the autopilot flies within its limits — in a steady wind of
``--wind`` m/s from each of ``--directions``, with turbulence none ("calm"), light and moderate,
``--seeds`` seeds each (a calm flight is the same for every seed: it is flown once per
direction), and in still air. Every check a run fails is a false alarm; the table gives, per
airframe and weather, the share of runs failing each check (targets: ≤ 1 % in light and ≤ 2 % in
moderate turbulence, for every check). It also gives the time-of-arrival figures of the
rendezvous missions (fig14, fig15): the largest |arrival − ETA| and rendezvous spread, and the
share of runs with every arrival within ±3 s (moderate) / ±2 s (light) and a spread ≤ 3 s.

**Catches.** Every ``scenarios/fail-*.toml`` (each with its turbulent twins) is flown over
``--seeds`` seeds (once when it has no turbulence); a run catches when every check its
``[expect]`` names fails, and matches when exactly those fail. Target: 100 %.

The runs go through the batch engine (Dask, ``--jobs`` single-threaded workers, each run in its
own process). A full pass is about 470 flights (20–30 min); on the shared 2-core machine run
it niced:

    nice -n 10 .venv/bin/python benchmarks/bench_verdicts.py --jobs 2 [--seeds 8] [--json out.json]

``--only false-alarms|catches`` runs one half; ``--scenarios``, ``--levels`` and ``--directions``
narrow the grid (for a quick look; the figures in the README are the full grid).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from flightcheck.batch.engine import run_tasks
from flightcheck.batch.flights import RunSummary, fly_tasks
from flightcheck.scenario.load import load_scenario
from flightcheck.scenario.model import Scenario, Turbulence, Wind
from flightcheck.verdict import CHECK_NAMES, rows_with_nan

REPO = Path(__file__).resolve().parents[1]
PAPER = ("paper-fig13", "paper-fig14", "paper-fig15")  # the Aerosonde (the default airframe)
PAPER_C172X = tuple(f"{name}-c172x" for name in PAPER)  # the same missions flown by the c172x
LEVELS: dict[str, Turbulence] = {"calm": "none", "light": "light", "moderate": "moderate"}
TOA_TARGET_S = {"light": 2.0, "moderate": 3.0}  # issue 10 §3; spread ≤ 3 s for both
SPREAD_TARGET_S = 3.0
FALSE_ALARM_TARGET = {"light": 0.01, "moderate": 0.02}


@dataclass(frozen=True)
class Case:
    group: str  # "false-alarm" or "catch"
    scenario: Scenario
    file: str  # the scenario file's stem
    airframe: str  # the vehicles' airframes, ","-joined
    weather: str  # "still", "calm", "light", "moderate" (false alarms); the file's (catches)
    from_deg: float | None
    seed: int


def _airframes(scenario: Scenario) -> str:
    return ",".join(sorted({v.airframe for v in scenario.vehicles}))


def weather_cases(
    names: Sequence[str],
    levels: Sequence[str],
    directions: Sequence[float],
    wind: float,
    seeds: int,
) -> list[Case]:
    cases = []
    for name in names:
        base = load_scenario(REPO / "scenarios" / f"{name}.toml")
        cases.append(Case("false-alarm", base, name, _airframes(base), "still", None, 0))
        for level in levels:
            for d in directions:
                for k in range(1 if level == "calm" else seeds):
                    w = Wind(speed_mps=wind, from_deg=d, turbulence=LEVELS[level], seed=1 + k)
                    sc = dataclasses.replace(base, wind=w, name=f"{name}-{level}-{d:g}-s{1 + k}")
                    cases.append(Case("false-alarm", sc, name, _airframes(sc), level, d, 1 + k))
    return cases


def catch_cases(seeds: int) -> list[Case]:
    cases = []
    for path in sorted((REPO / "scenarios").glob("fail-*.toml")):
        base = load_scenario(path)
        turbulent = base.wind.turbulence != "none"
        for k in range(seeds if turbulent else 1):
            # the file's own seed first (seeds 0 and 1 give the same flight: 1 stands in for 0)
            seed = max(base.wind.seed, 1) + k
            w = dataclasses.replace(base.wind, seed=seed) if turbulent else None
            sc = dataclasses.replace(base, wind=w) if w is not None else base
            cases.append(
                Case("catch", sc, path.stem, _airframes(sc), base.wind.turbulence, None, seed)
            )
    return cases


def _pct(n: int, d: int) -> str:
    return f"{100.0 * n / d:.1f} %" if d else "-"


def false_alarm_table(rows: list[tuple[Case, RunSummary | None, str]]) -> str:
    checks = [c for c in CHECK_NAMES]
    head = "| airframe | weather | runs | " + " | ".join(f"`{c}`" for c in checks) + " | any |"
    lines = [head, "|" + "---|" * (len(checks) + 4)]
    for airframe in sorted({c.airframe for c, _, _ in rows}):
        for w in ("still", "calm", "light", "moderate"):
            mine = [(c, s) for c, s, _ in rows if c.weather == w and c.airframe == airframe]
            if not mine:
                continue
            n = len(mine)
            cells = []
            for check in checks:
                bad = sum(1 for _, s in mine if s is None or s.check_passed(check) is False)
                cells.append(f"{bad} ({_pct(bad, n)})" if bad else "0")
            anyf = sum(1 for _, s in mine if s is None or not s.passed)
            lines.append(
                f"| {airframe} | {w} | {n} | "
                + " | ".join(cells)
                + f" | {anyf} ({_pct(anyf, n)}) |"
            )
    return "\n".join(lines)


def toa_table(rows: list[tuple[Case, RunSummary | None, str]]) -> str:
    lines = [
        "| weather | scenario | runs | max \\|arrival − ETA\\| | max spread | within target |",
        "|---|---|---|---|---|---|",
    ]
    names = sorted({c.file for c, _, _ in rows})
    for w in ("still", "calm", "light", "moderate"):
        for name in names:
            mine = [s for c, s, _ in rows if c.weather == w and c.file == name]
            if not mine:
                continue
            solo = not next(c for c, _, _ in rows if c.file == name).scenario.mission.rendezvous
            errs = [s.arrival_error_s if s is not None else math.nan for s in mine]
            spreads = [s.arrival_spread_s if s is not None else math.nan for s in mine]
            target = TOA_TARGET_S.get(w)
            within = "-"
            if target is not None:
                ok = sum(
                    1
                    for e, sp in zip(errs, spreads, strict=True)
                    if e <= target and (solo or sp <= SPREAD_TARGET_S)
                )
                within = f"{ok}/{len(mine)} (±{target:g} s" + (
                    ")" if solo else f", spread ≤ {SPREAD_TARGET_S:g} s)"
                )
            spread = "-" if solo else f"{_nanmax(spreads):.2f} s"
            lines.append(
                f"| {w} | {name} | {len(mine)} | {_nanmax(errs):.2f} s | {spread} | {within} |"
            )
    return "\n".join(lines)


def _nanmax(x: Sequence[float]) -> float:
    if any(math.isnan(v) for v in x):
        return math.nan
    return max(x) if x else math.nan


def catch_table(rows: list[tuple[Case, RunSummary | None, str]]) -> str:
    lines = [
        "| scenario | turbulence | runs | must fail | caught | exactly those |",
        "|---|---|---|---|---|---|",
    ]
    for name in sorted({c.file for c, _, _ in rows}):
        mine = [(c, s) for c, s, _ in rows if c.file == name]
        expect = set(mine[0][0].scenario.expect.failing)
        caught = sum(1 for _, s in mine if s is not None and expect <= set(s.verdict.failing))
        exact = sum(1 for _, s in mine if s is not None and expect == set(s.verdict.failing))
        n = len(mine)
        lines.append(
            f"| `{name}` | {mine[0][0].weather} | {n} | {', '.join(sorted(expect))} | "
            f"{caught}/{n} ({_pct(caught, n)}) | {exact}/{n} |"
        )
    return "\n".join(lines)


def details(rows: list[tuple[Case, RunSummary | None, str]]) -> list[str]:
    """One line per unexpected outcome: a false alarm, or a must-fail run that did not catch."""
    out = []
    for c, s, err in rows:
        if s is None:
            out.append(f"{c.scenario.name}: run error: {err}")
            continue
        if c.group == "false-alarm" and not s.passed:
            bad = [f"{r.vehicle}/{r.check}: {r.detail}" for r in s.verdict.checks if not r.passed]
            out.append(f"{c.scenario.name}: " + " | ".join(bad))
        if c.group == "catch" and not set(c.scenario.expect.failing) <= set(s.verdict.failing):
            out.append(f"{c.scenario.name} seed {c.seed}: fails {list(s.verdict.failing)}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--wind", type=float, default=10.0, help="steady wind speed, m/s")
    ap.add_argument("--directions", default="0,90,180,270")
    ap.add_argument("--levels", default="calm,light,moderate")
    ap.add_argument("--scenarios", default=",".join(PAPER + PAPER_C172X))
    ap.add_argument("--only", choices=("false-alarms", "catches"))
    ap.add_argument("--json", help="write every run's outcome here")
    args = ap.parse_args()
    cases: list[Case] = []
    if args.only != "catches":
        cases += weather_cases(
            args.scenarios.split(","),
            args.levels.split(","),
            [float(d) for d in args.directions.split(",")],
            args.wind,
            args.seeds,
        )
    if args.only != "false-alarms":
        cases += catch_cases(args.seeds)
    print(f"{len(cases)} runs on {args.jobs} workers ...", flush=True)
    t0 = time.perf_counter()
    outcomes = run_tasks(fly_tasks([c.scenario for c in cases]), jobs=args.jobs, progress=True)
    wall = time.perf_counter() - t0
    cpu = sum(o.cpu_s for o in outcomes)
    rows = [(c, o.value if o.ok else None, o.error) for c, o in zip(cases, outcomes, strict=True)]
    fa = [r for r in rows if r[0].group == "false-alarm"]
    ca = [r for r in rows if r[0].group == "catch"]
    if fa:
        print("\nFalse alarms (runs failing each check; every run is a correct flight):\n")
        print(false_alarm_table(fa))
        for level, target in FALSE_ALARM_TARGET.items():
            print(f"target {level}: ≤ {target:.0%} for every check")
        print("\nTime of arrival:\n")
        print(toa_table(fa))
    if ca:
        print("\nCatches (must-fail scenarios and their turbulent twins):\n")
        print(catch_table(ca))
    lines = details(rows)
    if lines:
        print("\nUnexpected outcomes:")
        for line in lines:
            print("  " + line)
    nan_rows = [
        f"{c.scenario.name}: {r.subject} {r.check}: {r.detail}"
        for c, s, _ in rows
        if s is not None
        for r in rows_with_nan(s.verdict)
    ]
    print(f"\nverdict rows carrying NaN: {len(nan_rows)}" + "".join(f"\n  {x}" for x in nan_rows))
    print(
        f"\n{len(rows)} runs in {wall / 60:.1f} min wall, {cpu / 60:.1f} min run CPU "
        f"(wall × workers / CPU = {wall * args.jobs / cpu if cpu else math.nan:.2f}: "
        "above 1 means the machine was busy)"
    )
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                [
                    {
                        "name": c.scenario.name,
                        "group": c.group,
                        "file": c.file,
                        "airframe": c.airframe,
                        "weather": c.weather,
                        "from_deg": c.from_deg,
                        "seed": c.seed,
                        "error": err,
                        "passed": s.passed if s else None,
                        "failing": list(s.verdict.failing) if s else None,
                        "arrival_error_s": s.arrival_error_s if s else None,
                        "arrival_spread_s": s.arrival_spread_s if s else None,
                        "max_turn_rate_dps": s.max_turn_rate_dps if s else None,
                        "turn_rate_limit_dps": s.turn_rate_limit_dps if s else None,
                        "checks": [dataclasses.asdict(r) for r in s.verdict.checks] if s else [],
                    }
                    for c, s, err in rows
                ],
                indent=1,
                allow_nan=True,
            )
        )


if __name__ == "__main__":
    main()
