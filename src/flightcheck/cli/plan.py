"""``flightcheck plan SCENARIO [-o plan.json] [--png plan.png]``: plan, print the table, write.

The table gives each vehicle's path, speed, ETA, loiter, altitude and the fuel (or battery) its
path uses of what it has; below it the rendezvous time (and what a vehicle's fuel changed of
it), the fuel reserve kept, unserved targets and the separation between vehicles: the losses of
separation predicted for the paper's plan, what deconfliction changed (per vehicle, and why),
and those left.

Outputs are written to temporary files next to their destination and renamed only when the
whole plan (and figure) succeeded, so bad input or an infeasible mission leaves nothing behind.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..errors import UsageError
from ._common import (
    EXIT_OK,
    add_memory_budget_option,
    apply_memory_budget,
    format_table,
    write_all,
)

if TYPE_CHECKING:
    from ..encounters import Encounter
    from ..plan import MissionPlan, VehiclePlan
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
    fuel = _fuel_cells(scenario, plan)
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
            _altitude(scenario, v),
            fuel[v.vehicle_id],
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
        "altitude m",
        "fuel used/has",
    )
    lines = [format_table(headers, rows)]
    if plan.rendezvous_time_s is not None:
        lines.append(f"rendezvous: every vehicle arrives at T = {plan.rendezvous_time_s:.1f} s")
    else:
        lines.append("rendezvous: none (each vehicle cruises)")
    lines += [f"  {v.vehicle_id}: {v.fuel}" for v in plan.vehicles if v.fuel]
    lines.append(
        f"fuel: the plan keeps {scenario.mission.fuel_reserve_for():.0%} of each vehicle's "
        "usable fuel (or battery) in reserve; its path may use the rest"
    )
    served = {v.target_id for v in plan.vehicles}
    unserved = [t.id for t in scenario.targets if t.id not in served]
    if unserved:
        lines.append(f"unserved targets (fewer vehicles than targets): {', '.join(unserved)}")
    lines += separation_lines(scenario, plan)
    return "\n".join(lines)


def _fuel_cells(scenario: Scenario, plan: MissionPlan) -> dict[str, str]:
    """Per vehicle: its path's use and its usable store (``-``: its card has no endurance)."""
    from ..planning.fuel import fuel_use
    from ..planning.vehicles import planning_vehicles

    flyers = {f.vehicle.id: f for f in planning_vehicles(scenario)}
    cells = {}
    for v in plan.vehicles:
        use = fuel_use(scenario, flyers[v.vehicle_id], v)
        if use is None:
            cells[v.vehicle_id] = "-"
            continue
        e = use.endurance
        cells[v.vehicle_id] = f"{e.shown(use.path):.1f}/{e.shown(e.usable):.0f} {e.unit}"
    return cells


def _altitude(scenario: Scenario, v: VehiclePlan) -> float:
    if v.altitude is None:  # a plan without altitudes flies the scenario's
        return scenario.vehicle(v.vehicle_id).altitude_m
    return v.altitude.cruise_m


def _encounter(en: Encounter) -> str:
    a = en.closest
    e, n = a.at_m
    return (
        f"{a.pair}: {a.horizontal_m:.1f} m apart at t = {a.t_s:.1f} s near "
        f"({round(e) + 0}, {round(n) + 0}) m, {a.vertical_m:.0f} m vertically "
        f"(within the minima from t = {en.t_start_s:.1f} to {en.t_end_s:.1f} s)"
    )


def separation_lines(scenario: Scenario, plan: MissionPlan) -> list[str]:
    """The predicted losses of separation, and what deconfliction did about them."""
    if len(plan.vehicles) < 2 or plan.conflicts is None:
        return []
    m = scenario.mission
    head = (
        f"separation: {m.min_separation_m:g} m horizontally or {m.min_vertical_separation_m:g} m "
        f"vertically; deconfliction {'on' if m.deconflict else 'off'}"
    )
    lines = [head]
    if plan.resolved:
        lines.append("  predicted for the paper's plan, resolved by altitude layers:")
        lines += [f"    {_encounter(en)}" for en in plan.resolved]
    lines += [f"  {v.vehicle_id}: {v.deconfliction}" for v in plan.vehicles if v.deconfliction]
    if plan.conflicts:
        lines.append(f"  predicted losses of separation ({len(plan.conflicts)}):")
        lines += [f"    {_encounter(en)}" for en in plan.conflicts]
    else:
        lines.append("  no loss of separation predicted")
    return lines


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
    write_all(writers)
    print(plan_table(scenario, plan))
    for path, _ in writers:
        print(f"wrote {path}")
    return EXIT_OK
