"""Batch throughput on Dask: 1 worker against 2, the scheduling overhead, and a campaign's.

Flies the same ≥ 8 runs (scenarios/paper-fig13-c172x.toml, one run per seed) on a local cluster
of 1 and then 2 worker processes and prints, for each: wall time of the batch (cluster already
up and its run processes started), the sum of the in-worker run times, throughput, and the
overhead 1 − Σ run time / (wall × workers); then the same runs on a plain process pool of 1 and
2 processes, a reference for what the cores gave at the time. Targets (issue 6 §5): 2 workers ≥
1.7 × the throughput of 1, overhead ≤ 5 %. The machine must be otherwise idle for the figures to
mean anything (the last line, run wall / run CPU, says how busy it was).

``--campaign`` measures ``flightcheck campaign``'s per-run overhead instead: the runs of a
campaign (``--runs``, the scenario's seeds dispersed as every campaign does) flown one after
the other in this process, then by ``run_campaign`` on a local cluster of 1 worker (cluster up
and its run process started) and of 2. Per run: the time from the first recorded run to the
last, × workers / (runs − 1), against the in-process time per run (target ≤ 5 % with 1
worker; with 2 the cores' contention is in it too, so Σ run time in the workers and their CPU
are printed beside it); and the whole campaign's wall (start-up, table, plots, summary).

    .venv/bin/python benchmarks/bench_batch.py [--runs 8] [--scenario PATH] [--campaign]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from flightcheck.batch.campaign import CampaignResult, CampaignSpec, make_spec, run_campaign
from flightcheck.batch.engine import Task, dask_client, run_tasks
from flightcheck.batch.flights import FlyJob, fly_job, fly_tasks
from flightcheck.batch.sweep import with_seed
from flightcheck.scenario.load import load_scenario

REPO = Path(__file__).resolve().parents[1]


def measure(tasks: list[Task], jobs: int) -> dict[str, float]:
    t0 = time.perf_counter()
    with dask_client(jobs=jobs) as client:
        client.wait_for_workers(jobs)
        start_s = time.perf_counter() - t0
        # start every worker's run process before the clock runs
        run_tasks([Task(i, "math:sqrt", 1.0) for i in range(jobs)], client=client)
        t1 = time.perf_counter()
        outcomes = run_tasks(tasks, client=client)
        wall_s = time.perf_counter() - t1
    failed = [o.error for o in outcomes if not o.ok]
    if failed:
        raise SystemExit(f"a run failed: {failed[0]}")
    busy_s = sum(o.run_s for o in outcomes)
    cpu_s = sum(o.cpu_s for o in outcomes)
    return {
        "cpu_s": cpu_s,
        "jobs": jobs,
        "start_s": start_s,
        "wall_s": wall_s,
        "busy_s": busy_s,
        "runs_per_min": 60.0 * len(tasks) / wall_s,
        "overhead": 1.0 - busy_s / (wall_s * jobs),
        "idle_ms_per_run": 1000.0 * (wall_s * jobs - busy_s) / len(tasks),
    }


def _timed_fly(job: object) -> float:
    t0 = time.perf_counter()
    fly_job(job)  # type: ignore[arg-type]  # a FlyJob
    return time.perf_counter() - t0


def bare(tasks: list[Task], jobs: int) -> float:
    """Wall time of the same runs on a plain process pool (no Dask): what the cores allow now."""
    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as pool:
        list(pool.map(_timed_fly, [tasks[0].payload] * jobs))  # warm: imports in every process
        t0 = time.perf_counter()
        list(pool.map(_timed_fly, [t.payload for t in tasks]))
        return time.perf_counter() - t0


def _campaign_once(
    spec: CampaignSpec, client: Any, jobs: int
) -> tuple[float, float, CampaignResult]:
    """(per-run time × workers in the steady state, whole wall, result) of one campaign."""
    marks: list[float] = []

    def mark(index: int, outcome: object, tallies: object) -> None:
        marks.append(time.perf_counter())

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        result = run_campaign(spec, out, client=client, on_record=mark)
        wall = time.perf_counter() - t0
    return (marks[-1] - marks[0]) * jobs / (len(marks) - 1), wall, result


def campaign_overhead(path: str, runs: int, repeat: int) -> None:
    """A campaign's time per run against flying its runs in one process (see the docstring)."""
    spec = make_spec(load_scenario(path), runs=runs, source=path)
    alone, cycles, walls = [], [], []
    with dask_client(jobs=1) as client:
        client.wait_for_workers(1)
        run_tasks([Task(0, "math:sqrt", 1.0)], client=client)
        for _ in range(repeat):  # alternated, so that a neighbour's load falls on both alike
            t0 = time.perf_counter()
            for i in range(runs):
                fly_job(FlyJob(spec.scenario(i)))
            alone.append((time.perf_counter() - t0) / runs)
            cycle, wall, _ = _campaign_once(spec, client, 1)
            cycles.append(cycle)
            walls.append(wall / runs)
    best = min(alone)
    print(f"{runs} runs of {spec.base.name}, best of {repeat}, alternated:")
    print(f"  one process: {best:.3f} s a run (each pass: {', '.join(f'{a:.3f}' for a in alone)})")
    print(
        f"  campaign, 1 worker: {min(cycles):.3f} s a run in the steady state "
        f"({min(cycles) / best - 1:+.1%}; each pass: {', '.join(f'{c:.3f}' for c in cycles)}); "
        f"{min(walls):.3f} s a run with start-up, table, plots and summary "
        f"({min(walls) / best - 1:+.1%})"
    )
    print("  target: per-run overhead vs one process <= 5 %")
    with dask_client(jobs=2) as client:
        client.wait_for_workers(2)
        run_tasks([Task(i, "math:sqrt", 1.0) for i in range(2)], client=client)
        cycle, wall, result = _campaign_once(spec, client, 2)
    print(
        f"  campaign, 2 workers: {cycle / 2:.3f} s a run ({best / (cycle / 2):.2f}x one process), "
        f"Σ run {result.run_s:.1f} s for {result.cpu_s:.1f} s CPU"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--scenario", default=str(REPO / "scenarios/paper-fig13-c172x.toml"))
    ap.add_argument("--campaign", action="store_true", help="a campaign's per-run overhead")
    ap.add_argument("--repeat", type=int, default=3, help="--campaign: passes, alternated")
    args = ap.parse_args()
    if args.campaign:
        campaign_overhead(args.scenario, args.runs, args.repeat)
        return
    base = load_scenario(args.scenario)
    tasks = fly_tasks([with_seed(base, i) for i in range(args.runs)])
    print(f"{args.runs} runs of {base.name}")
    rows = [measure(tasks, 1), measure(tasks, 2)]
    heads = ("workers", "start s", "wall s", "Σ run s", "Σ CPU s", "runs/min", "overhead")
    print("  ".join(f"{h:>8}" for h in heads))
    for r in rows:
        print(
            f"{r['jobs']:>8.0f}  {r['start_s']:>8.1f}  {r['wall_s']:>8.1f}  {r['busy_s']:>8.1f}  "
            f"{r['cpu_s']:>8.1f}  "
            f"{r['runs_per_min']:>8.1f}  {r['overhead']:>8.1%}"
        )
    speedup = rows[1]["runs_per_min"] / rows[0]["runs_per_min"]
    print(f"speed-up 2 vs 1 worker: {speedup:.2f}x (target >= 1.70x)")
    b1, b2 = bare(tasks, 1), bare(tasks, 2)
    print(
        f"reference, plain process pool: 1 process {b1:.1f} s, 2 processes {b2:.1f} s, "
        f"speed-up {b1 / b2:.2f}x (what the cores gave at the time)"
    )
    worst = max(r["overhead"] for r in rows)
    print(f"scheduling overhead: {worst:.1%} at worst (target <= 5 %)")
    print(
        "worker time not spent in a run, per run: "
        + ", ".join(f"{r['idle_ms_per_run']:.0f} ms ({r['jobs']:.0f} worker)" for r in rows)
        + " — the tail (one worker finishing while the other idles) included"
    )
    contention = rows[1]["busy_s"] / max(rows[1]["cpu_s"], 1e-9)
    print(
        f"run wall / run CPU with 2 workers: {contention:.2f} "
        "(≈ 1 on an idle machine; more means other processes shared the cores)"
    )


if __name__ == "__main__":
    main()
