"""``flightcheck fly SCENARIO [-o run.mcap|run.npz] [--json verdict.json] [--processes N]``.

Plans, flies every vehicle in JSBSim and checks the run (``run.run_scenario``); exit 1 when a
check fails. ``-o run.mcap`` writes the MCAP run log (the same scenario and seed give the same
bytes; ``--wall-clock`` adds the date, duration and host), ``--json`` the verdict, ``--rrd
x.rrd`` a Rerun recording of the run (``view.recording``) at the end.

Prints one row per vehicle (how it ended, arrival time against its ETA, the largest flight-path
turn rate against its limit as the ``turn_rate`` check judges it, the smallest clearance to a true
SAM range). ``-o x.npz`` saves
the traces (columns ``<vehicle>/<column>``, events and ends as JSON); the file is written to a
temporary name and renamed when complete. A progress bar is shown when stderr is a terminal.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..errors import UsageError
from ._common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    add_memory_budget_option,
    apply_memory_budget,
    format_table,
    temp_beside,
    verdict_table,
    write_json,
)

if TYPE_CHECKING:
    from ..plan import MissionPlan
    from ..run import RunResult
    from ..scenario.model import Scenario
    from ..trace import Trace


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "fly",
        help="plan a scenario and fly every vehicle in JSBSim",
        description="Plan the mission, fly every vehicle under the autopilot in JSBSim and print "
        "how each flight ended. Exit 2 on bad input or an infeasible mission.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML file")
    p.add_argument(
        "-o", "--output", metavar="OUT", help="write the MCAP run log (.mcap) or the traces (.npz)"
    )
    p.add_argument("--json", metavar="OUT", help="write the verdict (flightcheck.verdict/2)")
    p.add_argument(
        "--rrd", metavar="OUT.rrd", help="write a Rerun recording of the run (review layout)"
    )
    p.add_argument(
        "--html", metavar="OUT.html", help="write the run's report: one self-contained page"
    )
    p.add_argument(
        "--processes", type=int, metavar="N", help="worker processes (default: one per vehicle)"
    )
    p.add_argument(
        "--wall-clock",
        action="store_true",
        help="record the wall-clock start, duration and host name in the log (by default the "
        "log holds nothing of the clock: the same scenario and seed give the same bytes)",
    )
    add_memory_budget_option(p)
    p.set_defaults(func=run)


def arrival_time_s(trace: Trace) -> float | None:
    """When the vehicle arrived (its ``arrived`` end), else None."""
    return trace.end.t_s if trace.end.ok else None


def flight_rows(
    scenario: Scenario, plan: MissionPlan, traces: Sequence[Trace]
) -> list[tuple[object, ...]]:
    """Per vehicle: end, arrival vs ETA, max turn rate vs limit (the ``turn_rate`` check's:
    the flight path against the steady air, limit + tolerance), min true-SAM clearance."""
    import numpy as np

    from ..checks.turn import check_turn_rate
    from ..planning.vehicles import steady_wind
    from ..scenario.airframes import vehicle_airframe

    rows: list[tuple[object, ...]] = []
    for tr in traces:
        vp = plan.vehicle(tr.vehicle_id)
        af = vehicle_airframe(scenario, scenario.vehicle(tr.vehicle_id))
        arrived = arrival_time_s(tr)
        turn_dps, limit_dps, clearance = math.nan, math.nan, math.nan
        if tr.n_samples:
            vehicle = scenario.vehicle(tr.vehicle_id)
            turn = check_turn_rate(tr, vehicle, af, wind=steady_wind(scenario))
            turn_dps, limit_dps = turn.value, turn.limit
            clearance = float(np.nanmin(tr.sam_clearance_m))
        rows.append(
            (
                tr.vehicle_id,
                tr.end.reason.value,
                arrived if arrived is not None else "-",
                vp.eta_s,
                f"{arrived - vp.eta_s:+.2f}" if arrived is not None else "-",
                turn_dps,
                limit_dps,
                clearance if math.isfinite(clearance) else "-",
            )
        )
    return rows


def flight_table(scenario: Scenario, plan: MissionPlan, traces: Sequence[Trace]) -> str:
    """The per-vehicle table ``fly`` prints, plus the detail of every run that did not arrive."""
    headers = (
        "vehicle",
        "end",
        "arrived s",
        "ETA s",
        "Δ s",
        "max turn °/s",
        "limit °/s",
        "min SAM clearance m",
    )
    lines = [format_table(headers, flight_rows(scenario, plan, traces))]
    lines += [
        f"{t.vehicle_id}: {t.end.reason.value}: {t.end.detail}" for t in traces if not t.end.ok
    ]
    return "\n".join(lines)


def save_npz(path: str, traces: Sequence[Trace]) -> None:
    """Write the traces to ``path`` atomically (temporary file in the same folder, renamed)."""
    import numpy as np

    arrays: dict[str, np.ndarray] = {}
    meta = []
    for tr in traces:
        for name in tr.column_names():
            arrays[f"{tr.vehicle_id}/{name}"] = tr.column(name)
        meta.append(
            {
                "vehicle": tr.vehicle_id,
                "end": {"reason": tr.end.reason.value, "t_s": tr.end.t_s, "detail": tr.end.detail},
                "events": [{"t_s": e.t_s, "kind": e.kind, "detail": e.detail} for e in tr.events],
            }
        )
    arrays["meta_json"] = np.array(json.dumps(meta))
    tmp = temp_beside(path, ".npz")
    try:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)  # type: ignore[arg-type]  # numpy's stub is narrow
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_html(result: RunResult, path: str) -> None:
    """The run's page: from its log when there is one (its hash in the header), else from the
    records in memory."""
    from ..report import write

    if result.log_path:
        write.log_report(result.log_path, path)
        return
    from ..report.render import write_page
    from ..report.run_page import page_from_records

    page = page_from_records(
        result.scenario,
        result.plan,
        result.traces,
        result.verdict,
        facts=[("log", "not written (fly -o RUN.mcap keeps one)")],
    )
    write_page(path, write.run_html(page))


def check_output(path: str | None) -> None:
    if not path:
        return
    if not path.endswith((".npz", ".mcap")):
        raise UsageError(f"{path}: -o: the output must be a .mcap or .npz file")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise UsageError(f"{path}: no such directory {parent}")


def run(args: argparse.Namespace) -> int:
    apply_memory_budget(args.memory_budget)
    check_output(args.output)
    if args.processes is not None and args.processes < 1:
        raise UsageError("--processes: must be ≥ 1")
    if args.json and not os.path.isdir(os.path.dirname(os.path.abspath(args.json))):
        raise UsageError(f"{args.json}: --json: no such directory")
    if args.rrd and not args.rrd.endswith(".rrd"):
        raise UsageError(f"{args.rrd}: --rrd: the file must end in .rrd")
    if args.rrd and not os.path.isdir(os.path.dirname(os.path.abspath(args.rrd))):
        raise UsageError(f"{args.rrd}: --rrd: no such directory")
    if args.html and not args.html.endswith((".html", ".htm")):
        raise UsageError(f"{args.html}: --html: the page must end in .html")
    if args.html and not os.path.isdir(os.path.dirname(os.path.abspath(args.html))):
        raise UsageError(f"{args.html}: --html: no such directory")
    from ..run import run_scenario
    from ..scenario.load import load_scenario
    from ..verdict import verdict_to_dict

    scenario = load_scenario(args.scenario)
    # plan → fly → check (→ MCAP log): the pipeline regress and sweep share (run.run_scenario)
    mcap = args.output if args.output and args.output.endswith(".mcap") else None
    result = run_scenario(
        scenario,
        log_path=mcap,
        processes=args.processes,
        progress=sys.stderr.isatty(),
        wall_clock=args.wall_clock,
    )
    plan, traces = result.plan, result.traces
    print(flight_table(scenario, plan, traces))
    print()
    print(verdict_table(result.verdict))
    if args.output and mcap is None:
        save_npz(args.output, traces)
        print(f"traces: {args.output}")
    if mcap:
        print(f"log: {mcap}")
    if args.json:
        write_json(args.json, verdict_to_dict(result.verdict))
        print(f"verdict: {args.json}")
    if args.rrd:
        from ..view import recording  # Rerun is imported only when a recording is asked for

        rec = recording.recording_from_run(
            result.scenario,
            result.plan,
            result.traces,
            result.verdict,
            log_path=result.log_path,
        )
        recording.save_rrd(rec, args.rrd)
        print(f"rerun: {args.rrd}")
    if args.html:
        write_html(result, args.html)
        print(f"report: {args.html}")
    return EXIT_OK if result.verdict.passed else EXIT_CHECK_FAILED
