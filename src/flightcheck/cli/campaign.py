"""``flightcheck campaign SCENARIO --runs N [--disperse KEY=DIST …] [--require "CHECK>=P" …]``.

Monte Carlo: flies N runs of the scenario with dispersed values on Dask (``batch.campaign``),
prints each check's pass rate with its Clopper–Pearson interval (per vehicle too, with more than
one) and each requirement's decision, and writes into ``--out`` the table
(``campaign.parquet``/``.csv``), ``summary.json``, plots, and every failing run as
``fail/NNNN.toml`` with its log ``fail/NNNN.mcap`` (``flightcheck fly fail/NNNN.toml``
reproduces it). Exit 0 when every requirement is met (without one: when every run flew), 1 when
one is not met or undecided (a run did not complete), 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from ._batchargs import add_batch_options, bind_of, check_batch_options
from ._common import EXIT_CHECK_FAILED, EXIT_OK, format_table


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "campaign",
        help="Monte Carlo: how often does each check hold, with what confidence?",
        description="Fly RUNS runs of SCENARIO with dispersed values (wind.speed_mps=normal(10,2), "
        "vehicle.*.heading_deg=+normal(0,5), airframe.max_bank_deg=*uniform(0.9,1.1), "
        "wind.from_deg=choice(0,90,180,270), …; the turbulence and simulation seeds vary in "
        "every run), estimate each check's pass probability with a Clopper–Pearson interval, "
        "and decide each --require.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="the base scenario TOML file")
    p.add_argument(
        "--runs", type=int, required=True, metavar="N", help="runs (at most, with --until-decided)"
    )
    p.add_argument(
        "--disperse",
        action="append",
        default=[],
        metavar="KEY=DIST",
        help="normal(mu,sigma), uniform(lo,hi), choice(a,b,…) or a value; +DIST / *DIST perturb "
        "the file's value; DIST[lo,hi] truncates (repeat for more keys)",
    )
    p.add_argument(
        "--require",
        action="append",
        default=[],
        metavar="CHECK>=P",
        help='a pass probability to decide, e.g. "turn_rate>=0.99", "uav1.arrival_time>=0.95", '
        '"all>=0.9" (repeat for more)',
    )
    p.add_argument("--confidence", type=float, default=0.95, metavar="C", help="default 0.95")
    p.add_argument(
        "--until-decided",
        action="store_true",
        help="stop as soon as every requirement is decided, by a confidence sequence valid "
        "however often it is looked at (docs/batch.md)",
    )
    p.add_argument(
        "--seed", type=int, default=0, metavar="S", help="draws every run's values (default 0)"
    )
    p.add_argument("--out", default="out/campaign", metavar="DIR", help="default: out/campaign")
    add_batch_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..batch.campaign import check_draws, make_spec, run_campaign
    from ..batch.engine import dask_client
    from ..scenario.load import load_scenario

    check_batch_options(args)
    base = load_scenario(args.scenario)
    spec = make_spec(
        base,
        args.disperse,
        args.require,
        runs=args.runs,
        confidence=args.confidence,
        until_decided=args.until_decided,
        seed=args.seed,
        source=args.scenario,
    )
    check_draws(spec)
    t0 = time.perf_counter()
    with dask_client(args.jobs, args.scheduler, bind_of(args)) as client:
        result = run_campaign(spec, args.out, client=client, timeout_s=args.timeout, progress=True)
    print(summary_text(result.summary, args.out, time.perf_counter() - t0))
    if spec.requirements:
        return EXIT_OK if result.requirements_met else EXIT_CHECK_FAILED
    return EXIT_OK if result.summary["errors"] == 0 else EXIT_CHECK_FAILED


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100.0 * x:.1f}"


def _rate_rows(rates: list[dict[str, Any]], vehicle: bool) -> list[list[object]]:
    return [
        [
            *([r["vehicle"]] if vehicle else []),
            r["check"],
            r["runs"],
            r["judged"],
            r["not_applicable"],
            r["passes"],
            _pct(r["pass_rate"]),
            f"[{_pct(r['ci_low'])}, {_pct(r['ci_high'])}]",
        ]
        for r in rates
    ]


def summary_text(doc: dict[str, Any], out_dir: str, wall_s: float) -> str:
    """What the command prints: the tables, the decisions, where the files are."""
    conf = f"{doc['confidence']:.0%}"
    lines = [
        f"{doc['scenario']}: {doc['runs']} runs (--seed {doc['seed']}), {doc['failed_runs']} "
        f"failed a check or did not complete, {doc['errors']} did not complete",
    ]
    heads = ["check", "runs", "judged", "n/a", "passes", "pass %", f"{conf} interval %"]
    lines.append(format_table(heads, _rate_rows(doc["checks"], vehicle=False)))
    vehicles = {r["vehicle"] for r in doc["vehicle_checks"]}
    if len(vehicles) > 1:
        lines += ["", format_table(["vehicle", *heads], _rate_rows(doc["vehicle_checks"], True))]
    if doc["requirements"]:
        rows = [
            [
                r["require"],
                r["decision"],
                r["runs"],
                r["passes"],
                f"[{_pct(r['low'])}, {_pct(r['high'])}]",
                "-" if r["decided_at_run"] is None else r["decided_at_run"],
            ]
            for r in doc["requirements"]
        ]
        heads = ["requirement", "decision", "judged", "passes", f"{conf} bounds %", "decided at"]
        lines += ["", f"requirements ({doc['method']}):", format_table(heads, rows)]
    failures = doc["failures"]
    lines += [
        "",
        f"{doc['runs']} of {doc['runs_requested']} runs ({doc['stopped']}) in {wall_s:.1f} s; "
        f"table, summary.json and {len(doc['files']['plots'])} plot(s) in {out_dir}",
    ]
    if failures:
        first = os.path.join(out_dir, failures[0]["scenario"])
        lines.append(
            f"{len(failures)} failing run(s) in {os.path.join(out_dir, 'fail')}: fly one again "
            f"with `flightcheck fly {first}`"
        )
    return "\n".join(lines)
