"""One run, the pipeline ``fly``, ``regress`` and ``sweep`` share: plan → fly → check → log.

The plan is made, and every card's start-up checked against its JSBSim model, before the log is
opened, so bad input or an infeasible mission writes nothing.
The log is written straight to its final path (not renamed at the end): a run that is killed
leaves a log that ``review`` reads as truncated, short only of its last second. The verdict is
computed on the traces exactly as the log stores them (``log.schema.as_logged``), so the
verdict ``review`` recomputes from the file equals this one, whether or not a log is written.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

from .checks.suite import check_run
from .errors import UsageError
from .flight.fdm import check_model
from .flight.fleet import fly_mission
from .log.schema import as_logged
from .log.writer import RunLogWriter
from .plan import MissionPlan
from .planning.mission import plan_mission
from .scenario.airframes import vehicle_airframe
from .scenario.load import parse_scenario
from .scenario.model import Scenario
from .trace import Trace
from .verdict import Verdict


@dataclass(frozen=True, eq=False)
class RunResult:
    scenario: Scenario
    plan: MissionPlan
    traces: tuple[Trace, ...]  # at the log's storage precision (what was checked)
    verdict: Verdict
    log_path: str | None


def scenario_bytes(scenario: Scenario) -> bytes:
    """The scenario file's bytes (for the log), checked to still say what ``scenario`` says."""
    if not scenario.source_path:
        raise UsageError("a run log needs a scenario loaded from a file (it attaches the TOML)")
    with open(scenario.source_path, "rb") as fh:
        raw = fh.read()
    again = parse_scenario(raw.decode("utf-8"), path=scenario.source_path)
    if dataclasses.replace(again, source_path="") != dataclasses.replace(scenario, source_path=""):
        raise UsageError(f"{scenario.source_path}: the file changed since it was loaded")
    return raw


def run_scenario(
    scenario: Scenario,
    *,
    log_path: str | os.PathLike[str] | None = None,
    processes: int | None = None,
    progress: bool = False,
    wall_clock: bool = False,
) -> RunResult:
    """Plan, fly every vehicle, check; with ``log_path``, log it all to one MCAP file (with
    ``wall_clock``, the wall-clock start, duration and host in it too: then not reproducible)."""
    plan = plan_mission(scenario)  # raises InfeasibleError before anything is written
    for vehicle in scenario.vehicles:  # a card's start-up names, against its model (exit 2)
        check_model(vehicle_airframe(scenario, vehicle))
    writer = None
    if log_path is not None:
        toml = scenario_bytes(scenario)
        writer = RunLogWriter(
            log_path, scenario=scenario, scenario_toml=toml, plan=plan, wall_clock=wall_clock
        )
    try:
        traces = fly_mission(
            scenario,
            plan,
            on_chunk=writer.write_chunk if writer is not None else None,
            processes=processes,
            progress=progress,
        )
        logged = tuple(as_logged(tr) for tr in traces)
        verdict = check_run(scenario, plan, logged)
        if writer is not None:
            for tr in logged:  # a vehicle whose last chunk did not carry its end
                writer.end_vehicle(tr.vehicle_id, tr.end)
            writer.write_verdict(verdict)
    finally:
        if writer is not None:
            writer.close()
    return RunResult(
        scenario=scenario,
        plan=plan,
        traces=logged,
        verdict=verdict,
        log_path=None if log_path is None else os.fspath(log_path),
    )
