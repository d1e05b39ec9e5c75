"""``flightcheck regress [SCENARIOS…|FOLDER]``: fly a suite, compare each verdict with ``[expect]``.

Every scenario is planned, flown, checked (and, with ``--out``, logged to ``<out>/<stem>.mcap``)
on Dask; a table shows each scenario's expectation and outcome, ``--junit`` writes a JUnit XML
report. With ``--out`` the suite's outcome is also ``<out>/regress.json``
(``flightcheck.regress/1``); ``--html DIR`` writes its report (``report``): ``DIR/index.html``
and each run's page beside its log (the logs go into DIR when there is no ``--out``). Exit 0 when
every scenario meets its expectation; 1 when one does not, or did not load, or its run failed
(crash, time limit, lost worker) — those are reported and the rest go on; 2 on bad input (a path
that does not exist, a folder with no scenarios, bad options).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from ..errors import UsageError
from ._batchargs import add_batch_options, bind_of, check_batch_options
from ._common import EXIT_CHECK_FAILED, EXIT_OK, format_table, write_json


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "regress",
        help="fly a suite of scenarios and compare every verdict with its [expect]",
        description="Fly every scenario (files, or the *.toml of folders; default scenarios/), "
        "check it and compare the verdict with its [expect] table (none: expected to pass). "
        "Exit 0 when every scenario meets its expectation, 1 otherwise, 2 on bad input.",
    )
    p.add_argument("paths", nargs="*", metavar="SCENARIO|FOLDER", default=["scenarios"])
    p.add_argument("--out", metavar="DIR", help="write each run's MCAP log into DIR")
    p.add_argument("--junit", metavar="FILE", help="write a JUnit XML report")
    p.add_argument(
        "--html",
        metavar="DIR",
        help="write the suite's report: DIR/index.html, and each run's page beside its log "
        "(the logs go to --out, else into DIR too)",
    )
    add_batch_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..batch.engine import run_tasks
    from ..batch.flights import fly_tasks
    from ..batch.outcome import REGRESS_FILE
    from ..batch.regress import (
        SUMMARY_HEADERS,
        CaseResult,
        collect,
        log_names,
        suite_document,
        summary_rows,
        write_junit,
    )

    check_batch_options(args)
    entries = collect(args.paths)
    if args.html and os.path.exists(args.html) and not os.path.isdir(args.html):
        raise UsageError(f"--html {args.html}: not a folder")
    if args.html:
        os.makedirs(args.html, exist_ok=True)
        args.out = args.out or args.html  # the pages need the logs
    if args.out:
        if os.path.exists(args.out) and not os.path.isdir(args.out):
            raise UsageError(f"--out {args.out}: not a folder")
        os.makedirs(args.out, exist_ok=True)
    if args.junit and os.path.isdir(args.junit):
        raise UsageError(f"--junit {args.junit}: is a folder")
    loaded = [(i, e) for i, e in enumerate(entries) if e.scenario is not None]
    names = log_names(entries)
    # absolute paths: the workers of an outside cluster need not share our working directory
    out_dir = os.path.abspath(args.out) if args.out else None
    logs = [os.path.join(out_dir, names[i]) if out_dir else None for i, _ in loaded]
    tasks = fly_tasks([e.scenario for _, e in loaded if e.scenario is not None], logs)
    t0 = time.perf_counter()
    outcomes = run_tasks(
        tasks,
        jobs=args.jobs,
        scheduler=args.scheduler,
        timeout_s=args.timeout,
        progress=True,
        bind=bind_of(args),
    )
    wall_s = time.perf_counter() - t0
    by_entry = {i: o for (i, _), o in zip(loaded, outcomes, strict=True)}
    results = []
    for i, e in enumerate(entries):
        o = by_entry.get(i)
        if o is None:
            results.append(CaseResult(e, None, e.load_error))
        else:
            results.append(CaseResult(e, o.value if o.ok else None, o.error, o.run_s, o.detail))
    print(format_table(SUMMARY_HEADERS, summary_rows(results)))
    met = sum(r.met for r in results)
    print(f"{met}/{len(results)} scenarios met their expectation ({wall_s:.1f} s)")
    if args.junit:
        write_junit(results, args.junit, time_s=wall_s)
        print(f"JUnit report: {args.junit}", file=sys.stderr)
    if out_dir:
        log_of = {i: os.path.join(out_dir, names[i]) for i, _ in loaded}
        kept = [names[i] if i in log_of and os.path.isfile(log_of[i]) else None
                for i in range(len(entries))]  # fmt: skip
        write_json(os.path.join(out_dir, REGRESS_FILE), suite_document(results, kept))
    if args.html and out_dir:
        from ..report.write import folder_report

        index = os.path.join(args.html, "index.html")
        written = folder_report(out_dir, index)  # each run's page beside its log
        print(f"report: {index} ({len(written) - 1} run pages)", file=sys.stderr)
    return EXIT_OK if met == len(results) else EXIT_CHECK_FAILED
