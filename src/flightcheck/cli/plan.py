"""``flightcheck plan SCENARIO [-o plan.json] [--png plan.png]``: plan, print the table, write.

Outputs are written to temporary files next to their destination and renamed only when the
whole plan (and figure) succeeded, so bad input or an infeasible mission leaves nothing behind.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..errors import UsageError
from ._common import EXIT_OK, add_memory_budget_option, apply_memory_budget, format_table

if TYPE_CHECKING:
    from ..plan import MissionPlan
    from ..scenario.model import Scenario


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "plan",
        help="plan a scenario: print the table, write the plan JSON and the figure",
        description="Plan every vehicle's path around the SAM sites and radars, assign targets "
        "and set speeds for the rendezvous. Exit 2 on bad input or an infeasible mission.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML file")
    p.add_argument("-o", "--output", metavar="PLAN_JSON", help="write the plan JSON here")
    p.add_argument("--png", metavar="PLAN_PNG", help="write the plan figure here")
    add_memory_budget_option(p)
    p.set_defaults(func=run)


def plan_table(scenario: Scenario, plan: MissionPlan) -> str:
    """The plan as a text table, with the rendezvous time and any unserved targets."""
    rows = [
        (
            v.vehicle_id,
            v.target_id,
            v.length_m / 1000.0,
            v.threat,
            v.cost,
            v.speed_mps,
            v.eta_s,
            v.loiter_m,
        )
        for v in plan.vehicles
    ]
    headers = (
        "vehicle",
        "target",
        "length km",
        "threat",
        "cost",
        "speed m/s",
        "ETA s",
        "loiter added m",
    )
    lines = [format_table(headers, rows)]
    if plan.rendezvous_time_s is not None:
        lines.append(f"rendezvous: every vehicle arrives at T = {plan.rendezvous_time_s:.1f} s")
    else:
        lines.append("rendezvous: none (each vehicle cruises)")
    served = {v.target_id for v in plan.vehicles}
    unserved = [t.id for t in scenario.targets if t.id not in served]
    if unserved:
        lines.append(f"unserved targets (fewer vehicles than targets): {', '.join(unserved)}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    apply_memory_budget(args.memory_budget)
    outputs = [p for p in (args.output, args.png) if p]
    for path in outputs:
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            raise UsageError(f"{path}: no such directory {parent}")
    if args.output and args.png and os.path.abspath(args.output) == os.path.abspath(args.png):
        raise UsageError(f"{args.output}: -o and --png name the same file")
    for path in outputs:
        if os.path.abspath(path) == os.path.abspath(args.scenario):
            raise UsageError(f"{path}: would overwrite the scenario file")
    from ..plan import plan_to_dict
    from ..planning.mission import plan_mission
    from ..scenario.load import load_scenario

    scenario = load_scenario(args.scenario)
    plan = plan_mission(scenario)
    writers: list[tuple[str, Callable[[str], None]]] = []
    if args.output:
        text = json.dumps(plan_to_dict(plan), indent=2, allow_nan=False) + "\n"

        def write_json(tmp: str) -> None:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(text)

        writers.append((args.output, write_json))
    if args.png:
        from ..view.plan_figure import plot_plan  # matplotlib only when a figure is asked for

        writers.append((args.png, lambda tmp: plot_plan(scenario, plan, tmp)))
    _write_all(writers)
    print(plan_table(scenario, plan))
    for path, _ in writers:
        print(f"wrote {path}")
    return EXIT_OK


def _write_all(writers: list[tuple[str, Callable[[str], None]]]) -> None:
    """Write every output to a temporary file beside it, then rename them all (or none)."""
    temps: list[tuple[str, str]] = []
    try:
        for dest, write in writers:
            fd, tmp = tempfile.mkstemp(
                dir=os.path.dirname(os.path.abspath(dest)), prefix=".tmp-", suffix=".part"
            )
            os.close(fd)
            temps.append((tmp, dest))
            write(tmp)
        for tmp, dest in temps:
            os.replace(tmp, dest)
        temps.clear()
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
