"""``flightcheck sweep SCENARIO --vary KEY=VALUES …``: the constraint study over a grid of runs.

Flies the grid (× ``--seeds``) on Dask and writes ``sweep.csv`` and ``sweep.parquet`` (one row
per run: the parameters, plan and flight metrics, pass/fail per check) and one PNG per varied key
into ``--out`` (with ``--logs`` also each point's scenario file and MCAP log under ``runs/``);
prints each run and where each check starts to fail. Every grid point is validated by the
scenario loader before anything flies. Exit 0 when every run flew (failing checks are the study's
result, not an error), 1 when a run did not complete (crash, time limit, lost worker), 2 on bad
input.
"""

from __future__ import annotations

import argparse
import os
import time

from ..errors import UsageError
from ._batchargs import add_batch_options, bind_of, check_batch_options
from ._common import EXIT_CHECK_FAILED, EXIT_OK, format_table


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="fly a grid of varied scenarios: where do the constraints bite?",
        description="Vary scenario keys (planner.turn_step_deg, airframe.max_bank_deg, "
        "wind.speed_mps, sim.follow, vehicle.<id>.altitude_m, …) over VALUES (START:STOP:STEP "
        "inclusive, or a,b,c), fly every combination and tabulate the results.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="the base scenario TOML file")
    p.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="KEY=VALUES",
        help="a key and its values (repeat for a grid)",
    )
    p.add_argument(
        "--seeds", type=int, metavar="N", help="fly each point with N seeds (wind.seed, sim.seed)"
    )
    p.add_argument("--out", default="out/sweep", metavar="DIR", help="default: out/sweep")
    p.add_argument(
        "--logs",
        action="store_true",
        help="also write each point's scenario (runs/NNNN.toml) and run log (runs/NNNN.mcap)",
    )
    add_batch_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..batch.engine import run_tasks
    from ..batch.flights import fly_tasks
    from ..batch.sweep import (
        bite_lines,
        build_grid,
        parse_vary,
        sweep_rows,
        write_case_files,
        write_table,
    )
    from ..batch.sweep_plot import plot_sweep
    from ..scenario.load import load_scenario

    check_batch_options(args)
    base = load_scenario(args.scenario)
    varies = [parse_vary(text, base) for text in args.vary]
    cases = build_grid(base, varies, args.seeds)
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise UsageError(f"--out {args.out}: not a folder")
    logs: list[str | None] = [None] * len(cases)
    if args.logs:
        runs_dir = os.path.abspath(os.path.join(args.out, "runs"))  # as seen by any worker
        cases = write_case_files(cases, runs_dir)
        logs = [os.path.join(runs_dir, f"{c.index:04d}.mcap") for c in cases]
    t0 = time.perf_counter()
    outcomes = run_tasks(
        fly_tasks([c.scenario for c in cases], logs),
        jobs=args.jobs,
        scheduler=args.scheduler,
        timeout_s=args.timeout,
        progress=True,
        bind=bind_of(args),
    )
    wall_s = time.perf_counter() - t0
    rows = sweep_rows(cases, outcomes)
    os.makedirs(args.out, exist_ok=True)
    write_table(rows, os.path.join(args.out, "sweep.csv"), os.path.join(args.out, "sweep.parquet"))
    plots = plot_sweep(rows, varies, args.out)
    keys = [v.key for v in varies] + (["seed"] if args.seeds else [])
    headers = ["run", *keys, "result", "failing / error"]
    table = [
        [
            r["index"],
            *(r[k] for k in keys),
            "pass" if r["passed"] else ("fail" if r["ok"] else "error"),
            r["failing"] if r["ok"] else r["error"],
        ]
        for r in rows
    ]
    print(format_table(headers, table))
    for line in bite_lines(rows, varies):
        print(line)
    n_err = sum(not r["ok"] for r in rows)
    print(
        f"{len(rows)} runs in {wall_s:.1f} s ({n_err} did not complete); table and "
        f"{len(plots)} plot(s) in {args.out}"
    )
    return EXIT_CHECK_FAILED if n_err else EXIT_OK
