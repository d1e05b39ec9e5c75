"""``flightcheck review RUN.mcap [RUN2.mcap …] [--json OUT]``: re-check runs from their logs alone.

Scenario and plan come from the log's attachments and the traces from ``/<vehicle>/state``; no
scenario file and no re-flight. Every check is recomputed. One log: its table of checks; several:
one row per run. A truncated or unfinished log is reviewed on what it holds, said in one line,
exit 1. A file that is not an MCAP, or not flightcheck's, is one ``error:`` line and exit 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..errors import InputError
from ._common import (
    EXIT_BAD_INPUT,
    EXIT_CHECK_FAILED,
    EXIT_OK,
    format_table,
    report_error,
    verdict_table,
    write_json,
)

if TYPE_CHECKING:
    from ..log.reader import RunLog
    from ..verdict import Verdict


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "review",
        help="recompute every check of runs from their MCAP logs",
        description="Read run logs (no scenario file, no re-flight), recompute every check and "
        "print the verdict. Exit 1 when a check fails or a log is truncated, 2 when a file is "
        "not a flightcheck run log.",
    )
    p.add_argument("logs", nargs="+", metavar="RUN.mcap", help="run log(s) written by fly -o")
    p.add_argument("--json", metavar="OUT", help="write the verdict(s) as JSON")
    p.set_defaults(func=run)


def truncated_line(log: RunLog) -> str:
    span = max((tr.duration_s for tr in log.traces), default=0.0)
    return (
        f"{log.path}: truncated log (the run did not finish writing): reviewed what it holds, "
        f"{span:.0f} s of flight"
    )


def review_log(log: RunLog) -> Verdict:
    from ..checks.suite import check_run

    return check_run(
        log.scenario, log.plan, log.traces, truncated=log.truncated, airframes=log.airframes
    )


def run(args: argparse.Namespace) -> int:
    from ..log.reader import read_run
    from ..verdict import verdict_to_dict

    paths: Sequence[str] = args.logs
    results: list[tuple[str, RunLog, Verdict]] = []
    code = EXIT_OK
    for path in paths:
        try:
            log = read_run(path)
        except (InputError, FileNotFoundError, IsADirectoryError) as exc:
            report_error(exc)
            code = EXIT_BAD_INPUT
            continue
        results.append((path, log, review_log(log)))
    if len(paths) == 1 and results:
        _, log, verdict = results[0]
        print(verdict_table(verdict))
        if log.truncated:
            print(truncated_line(log))
        elif log.verdict is not None and verdict_to_dict(log.verdict) != verdict_to_dict(verdict):
            print(f"{log.path}: note: the verdict the run wrote differs from this review")
    elif results:
        rows = []
        for path, log, verdict in results:
            state = "truncated" if log.truncated else ("pass" if verdict.passed else "FAIL")
            rows.append(
                (
                    path,
                    log.scenario.name,
                    state,
                    len(log.traces),
                    round(max((tr.duration_s for tr in log.traces), default=0.0), 1),
                    ", ".join(verdict.failing) or "-",
                )
            )
        headers = ("log", "scenario", "result", "vehicles", "flight s", "failing")
        print(format_table(headers, rows))
        for _, log, _ in results:
            if log.truncated:
                print(truncated_line(log), file=sys.stdout)
    if any(log.truncated or not v.passed for _, log, v in results) and code == EXIT_OK:
        code = EXIT_CHECK_FAILED
    if args.json and results:
        if len(paths) == 1:
            write_json(args.json, verdict_to_dict(results[0][2]))
        else:
            write_json(args.json, [dict(verdict_to_dict(v), log=p) for p, _, v in results])
    return code
