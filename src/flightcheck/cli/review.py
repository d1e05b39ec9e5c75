"""``flightcheck review RUN.mcap [RUN2.mcap …] [--json OUT]``: re-check runs from their logs alone;
``flightcheck review LOG [LOG2 …] --scenario SCENARIO [--plan PLAN.json] [--vehicle ID …]``: check
flights that other autopilots logged (PX4 ULog, ArduPilot DataFlash, MAVLink tlog).

Run logs: scenario and plan come from the log's attachments and the traces from
``/<vehicle>/state``; no scenario file and no re-flight. Every check is recomputed. One log: its
table of checks; several: one row per run. A truncated or unfinished log is reviewed on what it
holds, said in one line, exit 1. A file that is not an MCAP, or not flightcheck's, is one
``error:`` line and exit 2.

Foreign logs (``log.foreign.review``): one vehicle per log, all checked together against the
scenario (and ``--plan``, else the scenario's own plan): one line per log (what it holds and
where from, what flew), the table with the checks the logs cannot support as ``n/a``, a line per
log whose last message is cut (truncated, as a run log's), notes; exit 1 when an applicable check
fails or a log is truncated. ``--json`` writes the verdict with a ``logs`` list.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..errors import InputError, UsageError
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
    from ..log.foreign.records import ForeignLog, Series
    from ..log.foreign.review import ForeignReview
    from ..log.reader import RunLog
    from ..plan import MissionPlan
    from ..verdict import Verdict


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "review",
        help="recompute every check of runs from their MCAP logs",
        description="Read run logs (no scenario file, no re-flight), recompute every check and "
        "print the verdict. Exit 1 when a check fails or a log is truncated, 2 when a file is "
        "not a flightcheck run log.",
    )
    p.add_argument(
        "logs",
        nargs="+",
        metavar="LOG",
        help="run log(s) written by fly -o (.mcap), or PX4 (.ulg), ArduPilot (.bin) or MAVLink "
        "(.tlog) logs with --scenario",
    )
    p.add_argument("--json", metavar="OUT", help="write the verdict(s) as JSON")
    p.add_argument(
        "--scenario", metavar="SCENARIO", help="the scenario foreign logs flew (required for them)"
    )
    p.add_argument(
        "--plan", metavar="PLAN.json", help="the plan they flew (tracking is judged against it)"
    )
    p.add_argument(
        "--vehicle",
        action="append",
        default=[],
        metavar="ID",
        help="the vehicle of each foreign log, once per log in order (default: log file names "
        "that are vehicle ids, else the planned vehicles in order)",
    )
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
    _refuse_mixed(args)
    if args.scenario:
        return run_foreign(args)
    if args.plan or args.vehicle:
        raise UsageError("--plan and --vehicle go with --scenario (foreign logs)")
    return run_logs(args)


def _refuse_mixed(args: argparse.Namespace) -> None:
    """A foreign log needs ``--scenario``; a run log carries its own."""
    from ..log.foreign.read import sniff

    for path in args.logs:
        kind = sniff(path) if os.path.isfile(path) else None
        if kind and not args.scenario:
            raise UsageError(f"{path}: a {kind}: review it with --scenario SCENARIO")
        if args.scenario and kind is None and os.path.isfile(path) and is_mcap(path):
            raise UsageError(
                f"{path}: a run log carries its scenario: review it without --scenario"
            )


def run_logs(args: argparse.Namespace) -> int:
    """Review flightcheck's own run logs (MCAP)."""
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
        _print_one(*results[0][1:])
    elif results:
        _print_many(results)
    if any(log.truncated or not v.passed for _, log, v in results) and code == EXIT_OK:
        code = EXIT_CHECK_FAILED
    if args.json and results:
        if len(paths) == 1:
            write_json(args.json, verdict_to_dict(results[0][2]))
        else:
            write_json(args.json, [dict(verdict_to_dict(v), log=p) for p, _, v in results])
    return code


def _print_one(log: RunLog, verdict: Verdict) -> None:
    from ..verdict import verdict_to_dict

    print(verdict_table(verdict))
    if log.truncated:
        print(truncated_line(log))
    elif log.verdict is not None and verdict_to_dict(log.verdict) != verdict_to_dict(verdict):
        print(f"{log.path}: note: the verdict the run wrote differs from this review")


def _print_many(results: Sequence[tuple[str, RunLog, Verdict]]) -> None:
    rows = []
    for path, log, verdict in results:
        state = "truncated" if log.truncated else ("pass" if verdict.passed else "FAIL")
        flight_s = round(max((tr.duration_s for tr in log.traces), default=0.0), 1)
        failing = ", ".join(verdict.failing) or "-"
        rows.append((path, log.scenario.name, state, len(log.traces), flight_s, failing))
    headers = ("log", "scenario", "result", "vehicles", "flight s", "failing")
    print(format_table(headers, rows))
    for _, log, _ in results:
        if log.truncated:
            print(truncated_line(log))


def is_mcap(path: str) -> bool:
    with open(path, "rb") as fh:
        return fh.read(8) == b"\x89MCAP0\r\n"


def log_line(vehicle_id: str, log: ForeignLog) -> str:
    """What one foreign log holds, and where each quantity came from."""
    parts = [
        f"{log.format}, {log.duration_s:.1f} s, {log.t_s.size} positions ({log.position_source})",
        f"velocity {log.velocity_source or 'from the positions'}",
        f"attitude {log.roll.source if log.roll else 'not logged'}",
        "airspeed " + (log.airspeed.source if log.airspeed else "ground velocity − wind"),
        f"{len(log.mission)} mission items",
        f"vehicle: {log.vehicle.text}",
        f"in the air: {log.in_air.source if log.in_air else 'not logged'}",
    ]
    return f"{vehicle_id}: {log.path}: " + "; ".join(parts + list(log.notes))


def foreign_truncated_line(log: ForeignLog) -> str:
    return (
        f"{log.path}: truncated log (its last message is cut): reviewed what it holds, "
        f"{log.duration_s:.0f} s"
    )


def logs_json(review: ForeignReview) -> list[dict[str, object]]:
    def source(s: Series | None) -> str | None:
        return s.source if s is not None else None

    return [
        {
            "vehicle": vid,
            "path": lg.path,
            "format": lg.format,
            "positions": int(lg.t_s.size),
            "duration_s": lg.duration_s,
            "position_source": lg.position_source,
            "raw_gps": lg.raw_gps,
            "velocity_source": lg.velocity_source,
            "attitude_source": source(lg.roll),
            "airspeed_source": source(lg.airspeed),
            "vehicle_type": lg.vehicle.kind,
            "vehicle_type_source": lg.vehicle.source,
            "in_air_source": source(lg.in_air),
            "fixed_wing_flight_source": source(lg.fixed_wing_flight),
            "judged_s": time_judged_s(review, vid),
            "mission_items": len(lg.mission),
            "utc_start_s": lg.utc_start_s,
            "truncated": lg.truncated,
            "notes": list(lg.notes),
        }
        for vid, lg in review.logs
    ]


def time_judged_s(review: ForeignReview, vehicle_id: str) -> float:
    """How long of the vehicle's flight the turn-rate and bank limits were held to."""
    from ..checks.common import time_above

    trace = next(tr for tr in review.traces if tr.vehicle_id == vehicle_id)
    return time_above(trace.t_s, review.in_flight[vehicle_id].mask)


def load_plan(path: str | None) -> MissionPlan | None:
    if path is None:
        return None
    from ..plan import plan_from_dict

    try:
        with open(path, encoding="utf-8") as fh:
            return plan_from_dict(json.load(fh))
    except (ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"{path}: not a flightcheck plan ({exc})") from None


def foreign_review(args: argparse.Namespace) -> ForeignReview:
    """The review of the foreign logs named by ``args`` (also ``view``'s)."""
    from ..log.foreign.review import review_foreign
    from ..scenario.load import load_scenario

    scenario = load_scenario(args.scenario)
    plan = load_plan(args.plan)
    if plan is not None and plan.scenario != scenario.name:
        raise UsageError(
            f'{args.plan}: the plan is of scenario "{plan.scenario}", not "{scenario.name}"'
        )
    return review_foreign(args.logs, scenario, plan=plan, vehicle_ids=args.vehicle)


def run_foreign(args: argparse.Namespace) -> int:
    from ..verdict import verdict_to_dict

    review = foreign_review(args)
    for vid, lg in review.logs:
        print(log_line(vid, lg))
    print(verdict_table(review.verdict))
    for _, lg in review.logs:
        if lg.truncated:
            print(foreign_truncated_line(lg))
    for note in review.notes:
        print(f"note: {note}")
    if args.json:
        write_json(args.json, dict(verdict_to_dict(review.verdict), logs=logs_json(review)))
    return EXIT_OK if review.verdict.passed else EXIT_CHECK_FAILED
