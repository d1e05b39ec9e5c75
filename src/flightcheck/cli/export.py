"""``flightcheck export SCENARIO|PLAN.json --out DIR [--firmware ardupilot|px4]``: QGC missions.

Per planned vehicle, ``DIR/<vehicle>.plan`` (QGroundControl's Plan JSON, with the SAM sites'
safe circles as exclusion fences) and ``DIR/<vehicle>.waypoints`` (the same mission as ``QGC WPL
110`` text); see ``export.mission`` for the items and ``export.qgc`` for the files. From a
scenario the mission is planned here; a plan JSON (``flightcheck plan -o``) is exported as it is,
with its scenario (``--scenario``: the plan holds no origin, sites or altitudes). Everything is
planned and checked before anything is written, then all files are written at once (temporary
names, renamed at the end): bad input is one line, exit 2, and leaves nothing behind.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable

from ..errors import UsageError
from ._common import EXIT_OK, format_table, write_all

FIRMWARE_CHOICES = ("ardupilot", "px4")  # export.mission.FIRMWARES (not imported: --help is fast)


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "export",
        help="write each vehicle's plan as a QGroundControl mission (.plan and .waypoints)",
        description="Export the plan of every vehicle as a QGroundControl plan (DIR/<vehicle>.plan"
        ", with the SAM sites as exclusion fences) and a QGC WPL 110 file (DIR/<vehicle>."
        "waypoints). Altitudes are relative to home (the start, on the ground at the origin's "
        "altitude). Exit 2 on bad input or an infeasible mission; nothing is then written.",
    )
    p.add_argument("input", metavar="SCENARIO|PLAN.json", help="scenario TOML, or a plan JSON")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write into (created)")
    p.add_argument(
        "--firmware",
        choices=FIRMWARE_CHOICES,
        default="ardupilot",
        help="the autopilot the mission is for (default ardupilot): firmwareType, and the "
        "loiter command (ArduPilot LOITER_TURNS, PX4 LOITER_TIME)",
    )
    p.add_argument(
        "--scenario", metavar="SCENARIO", help="the scenario of a PLAN.json (required with one)"
    )
    p.set_defaults(func=run)


def _inputs(args: argparse.Namespace) -> tuple[str, str | None]:
    """(scenario path, plan path or None) from the arguments."""
    if args.input.endswith(".json"):
        if not args.scenario:
            raise UsageError(
                f"{args.input}: a plan needs its scenario (--scenario SCENARIO): the plan holds "
                "no origin, SAM sites or altitudes"
            )
        return args.scenario, args.input
    if args.scenario:
        raise UsageError(f"{args.input}: --scenario goes with a PLAN.json input only")
    return args.input, None


def run(args: argparse.Namespace) -> int:
    out = os.path.abspath(args.out)
    if os.path.exists(out) and not os.path.isdir(out):
        raise UsageError(f"{args.out}: --out: not a folder")
    if not os.path.isdir(os.path.dirname(out)):
        raise UsageError(f"{args.out}: --out: no such folder {os.path.dirname(out)}")
    scenario_path, plan_path = _inputs(args)

    from ..export.mission import missions
    from ..export.qgc import plan_document, wpl_text
    from ..plan import MissionPlan, plan_from_dict
    from ..planning.mission import plan_mission
    from ..scenario.load import load_scenario

    scenario = load_scenario(scenario_path)
    plan: MissionPlan
    if plan_path is None:
        plan = plan_mission(scenario)
    else:
        try:
            with open(plan_path, encoding="utf-8") as fh:
                plan = plan_from_dict(json.load(fh))
        except (ValueError, KeyError, TypeError) as exc:
            raise UsageError(f"{plan_path}: not a flightcheck plan ({exc})") from None
        if plan.scenario != scenario.name:
            raise UsageError(
                f'{plan_path}: the plan is of scenario "{plan.scenario}", not "{scenario.name}"'
            )
        known = {v.id for v in scenario.vehicles}
        for vp in plan.vehicles:
            if vp.vehicle_id not in known:
                raise UsageError(f'{plan_path}: vehicle "{vp.vehicle_id}" is not in the scenario')
    found = missions(scenario, plan, args.firmware)
    writers: list[tuple[str, Callable[[str], None]]] = []
    for m in found:
        plan_text = json.dumps(plan_document(m, scenario), indent=4, allow_nan=False) + "\n"
        writers.append((os.path.join(out, f"{m.vehicle_id}.plan"), _text_writer(plan_text)))
        writers.append((os.path.join(out, f"{m.vehicle_id}.waypoints"), _text_writer(wpl_text(m))))
    os.makedirs(out, exist_ok=True)
    write_all(writers)
    rows = [
        (m.vehicle_id, len(m.items), round(m.cruise_mps, 2), m.alt_rel_m, f"{m.vehicle_id}.plan")
        for m in found
    ]
    print(format_table(("vehicle", "items", "speed m/s", "alt m (rel. home)", "file"), rows))
    print(
        f"{args.firmware} missions, altitudes relative to home (MAV_FRAME_GLOBAL_RELATIVE_ALT; "
        f"home = the start, on the ground at {scenario.origin.alt_m:g} m AMSL); "
        f"{len(scenario.sams)} SAM safe circles as exclusion fences"
    )
    for path, _ in writers:
        print(f"wrote {path}")
    return EXIT_OK


def _text_writer(text: str) -> Callable[[str], None]:
    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    return write
