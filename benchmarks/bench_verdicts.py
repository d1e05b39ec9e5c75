"""Verdict quality: the false-alarm rate of each check, the catch rate of the must-fail scenarios.

Every count comes from ``flightcheck campaign`` (its library function ``run_campaign``, on one
local cluster; each campaign's equivalent command is printed, and its folder — table, summary,
the failing runs as ``fail/NNNN.toml`` to replay with ``flightcheck fly`` — is kept under
``--out``).

**False alarms.** paper-fig13, fig14 and fig15 — flown by the Aerosonde (the default files) and
by the c172x (their ``-c172x`` copies) — are flown as planned — correct flights by construction:
the plan keeps every margin and the autopilot flies within its limits — in a steady wind of
``--wind`` m/s from one of ``--directions`` drawn per run, with light and moderate turbulence:
a campaign of ``--runs`` runs per file and level, the turbulence and simulation seeds drawn per
run from ``--seed``. Calm (no turbulence) flights are the same for every seed: each direction is
flown once, and still air once. Every check a run fails is a false alarm; the table gives, per
airframe and weather, the runs and the share failing each check, with the 95 % Clopper–Pearson
upper bound of "any" (targets: ≤ 1 % in light and ≤ 2 % in moderate turbulence, for every
check). It also gives the time-of-arrival figures of the rendezvous missions (fig14, fig15): the
largest |arrival − ETA| and rendezvous spread, and the share of runs with every arrival within
±3 s (moderate) / ±2 s (light) and a spread ≤ 3 s.

**Catches.** Every ``scenarios/fail-*.toml`` is a campaign of ``--catch-runs`` runs (seeds drawn;
one run when it has no turbulence); a run catches when every check its ``[expect]`` names
fails, and matches when exactly those fail. Target: 100 %.

A full pass (``--runs 32``: 96 runs per airframe and turbulence level, as many as the grid of
four directions × 8 seeds before it; ``--runs 100`` gives 300) is about 470 flights (20–30 min);
on the shared 2-core machine run it niced:

    nice -n 10 .venv/bin/python benchmarks/bench_verdicts.py --jobs 2 [--runs 32] [--out DIR]

``--only false-alarms|catches`` runs one half; ``--scenarios`` and ``--levels`` narrow it.
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from flightcheck.batch.campaign import check_draws, make_spec, run_campaign
from flightcheck.batch.engine import dask_client
from flightcheck.batch.stats import clopper_pearson
from flightcheck.scenario.load import load_scenario
from flightcheck.verdict import CHECK_NAMES, rows_with_nan

REPO = Path(__file__).resolve().parents[1]
PAPER = ("paper-fig13", "paper-fig14", "paper-fig15")  # the Aerosonde (the default airframe)
PAPER_C172X = tuple(f"{name}-c172x" for name in PAPER)  # the same missions flown by the c172x
LEVELS = ("calm", "light", "moderate")
TOA_TARGET_S = {"light": 2.0, "moderate": 3.0}  # issue 10 §3; spread ≤ 3 s for both
SPREAD_TARGET_S = 3.0
FALSE_ALARM_TARGET = {"light": 0.01, "moderate": 0.02}
WEATHERS = ("still", "calm", "light", "moderate")


@dataclass(frozen=True)
class Study:
    """One campaign: a scenario file, its dispersions, its runs."""

    group: str  # "false-alarm" or "catch"
    file: str  # the scenario file's stem
    weather: str  # "still", "calm", "light", "moderate" (false alarms); the file's (catches)
    disperse: tuple[str, ...]
    runs: int
    seed: int
    name: str  # its folder under --out

    def command(self, out: Path) -> str:
        disperse = " ".join(f"--disperse '{d}'" for d in self.disperse)
        return (
            f"flightcheck campaign scenarios/{self.file}.toml --runs {self.runs} "
            f"--seed {self.seed} {disperse} --out {out / self.name}"
        ).replace("  ", " ")


@dataclass
class Done:
    """A study flown: its summary.json document, its table's rows, the file's airframe(s)."""

    study: Study
    summary: dict[str, Any]
    rows: list[dict[str, Any]]
    airframe: str
    expect: tuple[str, ...] = ()
    rendezvous: bool = False
    nan_rows: tuple[str, ...] = ()  # verdict rows carrying NaN (none should)


def false_alarm_studies(
    names: Sequence[str], levels: Sequence[str], directions: str, wind: float, runs: int, seed: int
) -> list[Study]:
    out = []
    for name in names:
        out.append(Study("false-alarm", name, "still", (), 1, seed, f"{name}-still"))
        for level in levels:
            steady = (f"wind.speed_mps={wind:g}",)
            if level == "calm":
                for d in directions.split(","):
                    dis = (*steady, "wind.turbulence=none", f"wind.from_deg={d}")
                    out.append(Study("false-alarm", name, "calm", dis, 1, seed, f"{name}-calm-{d}"))
                continue
            dis = (*steady, f"wind.turbulence={level}", f"wind.from_deg=choice({directions})")
            out.append(Study("false-alarm", name, level, dis, runs, seed, f"{name}-{level}"))
    return out


def catch_studies(runs: int, seed: int) -> list[Study]:
    out = []
    for path in sorted((REPO / "scenarios").glob("fail-*.toml")):
        turbulence = load_scenario(path).wind.turbulence
        n = runs if turbulence != "none" else 1
        out.append(Study("catch", path.stem, turbulence, (), n, seed, path.stem))
    return out


def fly(studies: Sequence[Study], out: Path, jobs: int) -> tuple[list[Done], float]:
    """Every study as a campaign on one local cluster; the results and the run CPU time."""
    done, cpu = [], 0.0
    with dask_client(jobs=jobs) as client:
        for study in studies:
            source = REPO / "scenarios" / f"{study.file}.toml"
            base = load_scenario(source)
            spec = make_spec(
                base, study.disperse, runs=study.runs, seed=study.seed, source=str(source)
            )
            check_draws(spec)
            folder = out / study.name
            print(f"  {study.command(out)}", flush=True)
            nan: list[str] = []

            def look(index: int, outcome: Any, tallies: Any, nan: list[str] = nan) -> None:
                if outcome.ok:
                    nan.extend(
                        f"{index}: {r.subject} {r.check}: {r.detail}"
                        for r in rows_with_nan(outcome.value.verdict)
                    )

            result = run_campaign(
                spec,
                str(folder),
                client=client,
                plots=False,
                fail_logs=study.group != "catch",
                on_record=look,
            )
            cpu += result.cpu_s
            rows = pq.read_table(folder / "campaign.parquet").to_pylist()
            airframe = ",".join(sorted({v.airframe for v in base.vehicles}))
            expect = tuple(base.expect.failing)
            done.append(
                Done(study, result.summary, rows, airframe, expect, base.mission.rendezvous)
            )
    return done, cpu


def _pct(n: int, d: int) -> str:
    return f"{100.0 * n / d:.1f} %" if d else "-"


def _fails(d: Done, check: str) -> int:
    """Runs that failed ``check`` (a run that did not complete fails every check)."""
    entry = next((c for c in d.summary["checks"] if c["check"] == check), None)
    if entry is None:
        return d.summary["errors"]
    return int(entry["fails"])


def false_alarm_table(done: Sequence[Done]) -> str:
    head = "| airframe | weather | runs | " + " | ".join(f"`{c}`" for c in CHECK_NAMES)
    lines = [head + " | any | any, 95 % upper bound |", "|" + "---|" * (len(CHECK_NAMES) + 5)]
    for airframe in sorted({d.airframe for d in done}):
        for w in WEATHERS:
            mine = [d for d in done if d.study.weather == w and d.airframe == airframe]
            if not mine:
                continue
            n = sum(d.summary["runs"] for d in mine)
            cells = []
            for check in CHECK_NAMES:
                bad = sum(_fails(d, check) for d in mine)
                cells.append(f"{bad} ({_pct(bad, n)})" if bad else "0")
            anyf = sum(_fails(d, "all") for d in mine)
            upper = clopper_pearson(n - anyf, n, 0.95)[0]
            lines.append(
                f"| {airframe} | {w} | {n} | " + " | ".join(cells)
                + f" | {anyf} ({_pct(anyf, n)}) | {100.0 * (1.0 - upper):.1f} % |"
            )  # fmt: skip
    return "\n".join(lines)


def _nanmax(x: Sequence[float | None]) -> float:
    """The largest, NaN when one is missing (a vehicle that did not arrive)."""
    values = [math.nan if v is None else v for v in x]
    return math.nan if not values or any(math.isnan(v) for v in values) else max(values)


def toa_table(done: Sequence[Done]) -> str:
    lines = [
        "| weather | scenario | runs | max \\|arrival − ETA\\| | max spread | within target |",
        "|---|---|---|---|---|---|",
    ]
    for w in WEATHERS:
        for name in sorted({d.study.file for d in done}):
            mine = [d for d in done if d.study.weather == w and d.study.file == name]
            if not mine:
                continue
            solo = not mine[0].rendezvous
            rows = [r for d in mine for r in d.rows]
            errs = [r["arrival_error_s"] for r in rows]
            spreads = [r["arrival_spread_s"] for r in rows]
            target = TOA_TARGET_S.get(w)
            within = "-"
            if target is not None:
                ok = sum(
                    1
                    for e, sp in zip(errs, spreads, strict=True)
                    if e is not None
                    and e <= target
                    and (solo or (sp or math.inf) <= SPREAD_TARGET_S)
                )
                within = f"{ok}/{len(rows)} (±{target:g} s" + (
                    ")" if solo else f", spread ≤ {SPREAD_TARGET_S:g} s)"
                )
            spread = "-" if solo else f"{_nanmax(spreads):.2f} s"
            lines.append(
                f"| {w} | {name} | {len(rows)} | {_nanmax(errs):.2f} s | {spread} | {within} |"
            )
    return "\n".join(lines)


def _failing(row: dict[str, Any]) -> set[str]:
    return set(row["failing"].split(";")) - {""} if row["ok"] else set()


def catch_table(done: Sequence[Done]) -> str:
    lines = [
        "| scenario | turbulence | runs | must fail | caught | exactly those |",
        "|---|---|---|---|---|---|",
    ]
    for d in sorted(done, key=lambda d: d.study.file):
        expect = set(d.expect)
        caught = sum(1 for r in d.rows if r["ok"] and expect <= _failing(r))
        exact = sum(1 for r in d.rows if r["ok"] and expect == _failing(r))
        n = len(d.rows)
        lines.append(
            f"| `{d.study.file}` | {d.study.weather} | {n} | {', '.join(sorted(expect))} | "
            f"{caught}/{n} ({_pct(caught, n)}) | {exact}/{n} |"
        )
    return "\n".join(lines)


def details(done: Sequence[Done], out: Path) -> list[str]:
    """One line per unexpected outcome: a false alarm, or a must-fail run that did not catch."""
    lines = []
    for d in done:
        for r in d.rows:
            where = f"{d.study.name} run {r['index']}"
            toml = out / d.study.name / "fail" / f"{r['index']:04d}.toml"
            replay = f"(flightcheck fly {toml})"
            if not r["ok"]:
                lines.append(f"{where}: run error: {r['error']} {replay}")
            elif d.study.group == "false-alarm" and not r["passed"]:
                lines.append(f"{where}: fails {r['failing']} {replay}")
            elif d.study.group == "catch" and not set(d.expect) <= _failing(r):
                lines.append(f"{where}: fails {sorted(_failing(r))}, not all of {list(d.expect)}")
    return lines


def report(done: Sequence[Done], out: Path) -> None:
    fa = [d for d in done if d.study.group == "false-alarm"]
    ca = [d for d in done if d.study.group == "catch"]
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
    lines = details(done, out)
    if lines:
        print("\nUnexpected outcomes:")
        for line in lines:
            print("  " + line)
    nan_rows = [f"{d.study.name} run {row}" for d in done for row in d.nan_rows]
    print(f"\nverdict rows carrying NaN: {len(nan_rows)}" + "".join(f"\n  {x}" for x in nan_rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=32, help="per file and turbulence level")
    ap.add_argument("--catch-runs", type=int, default=8, help="per turbulent must-fail file")
    ap.add_argument("--seed", type=int, default=1, help="every campaign's --seed")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--wind", type=float, default=10.0, help="steady wind speed, m/s")
    ap.add_argument("--directions", default="0,90,180,270")
    ap.add_argument("--levels", default=",".join(LEVELS))
    ap.add_argument("--scenarios", default=",".join(PAPER + PAPER_C172X))
    ap.add_argument("--only", choices=("false-alarms", "catches"))
    ap.add_argument("--out", help="keep every campaign's folder here (default: a temporary one)")
    args = ap.parse_args()
    studies: list[Study] = []
    if args.only != "catches":
        names, levels = args.scenarios.split(","), args.levels.split(",")
        studies += false_alarm_studies(
            names, levels, args.directions, args.wind, args.runs, args.seed
        )
    if args.only != "false-alarms":
        studies += catch_studies(args.catch_runs, args.seed)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-verdicts-"))
    runs = sum(s.runs for s in studies)
    print(f"{runs} runs in {len(studies)} campaigns on {args.jobs} workers:", flush=True)
    t0 = time.perf_counter()
    try:
        done, cpu = fly(studies, out, args.jobs)
        wall = time.perf_counter() - t0
        report(done, out)
    finally:
        if not args.out:
            shutil.rmtree(out, ignore_errors=True)
    print(
        f"\n{runs} runs in {wall / 60:.1f} min wall, {cpu / 60:.1f} min run CPU "
        f"(wall × workers / CPU = {wall * args.jobs / cpu if cpu else math.nan:.2f}: "
        "above 1 means the machine was busy)"
    )


if __name__ == "__main__":
    main()
