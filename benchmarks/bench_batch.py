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
and its run process started; the table, counts and plots included) and of 2: overhead = the
campaign's wall × workers / the in-process time − 1 (target ≤ 5 % with 1 worker; with 2 the
cores' contention is in it too, so Σ run time in the workers is printed beside it).

    .venv/bin/python benchmarks/bench_batch.py [--runs 8] [--scenario PATH] [--campaign]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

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


def campaign_overhead(path: str, runs: int) -> None:
    """A campaign's wall time against flying its runs in one process (see the docstring)."""
    import tempfile

    from flightcheck.batch.campaign import make_spec, run_campaign

    spec = make_spec(load_scenario(path), runs=runs, source=path)
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(runs):
        fly_job(FlyJob(spec.scenario(i)))
    alone_s, alone_cpu = time.perf_counter() - t0, time.process_time() - c0
    print(
        f"{runs} runs of {spec.base.name}: in one process {alone_s:.1f} s ({alone_cpu:.1f} s CPU)"
    )
    for jobs in (1, 2):
        with dask_client(jobs=jobs) as client, tempfile.TemporaryDirectory() as out:
            client.wait_for_workers(jobs)
            run_tasks([Task(i, "math:sqrt", 1.0) for i in range(jobs)], client=client)
            t1 = time.perf_counter()
            result = run_campaign(spec, out, client=client)
            wall = time.perf_counter() - t1
        print(
            f"campaign, {jobs} worker(s): wall {wall:.1f} s, Σ run {result.run_s:.1f} s, Σ run CPU "
            f"{result.cpu_s:.1f} s; per-run overhead vs one process "
            f"{wall * jobs / alone_s - 1:+.1%}, scheduling 1 − Σ run / (wall × workers) "
            f"{1 - result.run_s / (wall * jobs):.1%}"
        )
    print("target: per-run overhead vs one process <= 5 % (1 worker)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--scenario", default=str(REPO / "scenarios/paper-fig13-c172x.toml"))
    ap.add_argument("--campaign", action="store_true", help="a campaign's per-run overhead")
    args = ap.parse_args()
    if args.campaign:
        campaign_overhead(args.scenario, args.runs)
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
