"""The MCAP run log reader: a log (complete, cut or unfinished) back into records.

``read_run`` scans the file linearly (``scan``; it never trusts the summary), so it reads a log
that a killed run left behind, and marks it ``truncated``; the scenario and plan come from the
log's attachments, the traces from ``/<vehicle>/state``, events and ends from their channels,
and the airframe cards the run flew with from the ``run`` record.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

from ..airframe import Airframe, airframe_from_record
from ..errors import InputError
from ..plan import MissionPlan, plan_from_dict
from ..scenario.load import parse_scenario
from ..scenario.model import Scenario
from ..trace import END_UNKNOWN, End, EndReason, Event, Trace
from ..verdict import Verdict, verdict_from_dict
from .scan import NotMcap, scan
from .schema import (
    END_TYPE,
    EVENT_TYPE,
    PLAN_ATTACHMENT,
    RUN_FORMAT,
    SCENARIO_ATTACHMENT,
    STATE_TYPE,
    decode_end,
    decode_event,
    decode_states,
)


class LogError(InputError):
    """The file is not an MCAP, or not a run log written by flightcheck."""


@dataclass(frozen=True, eq=False)
class RunLog:
    path: str
    scenario: Scenario
    scenario_toml: str
    plan: MissionPlan
    traces: tuple[Trace, ...]
    verdict: Verdict | None  # as written by the run; None when the log ends before it
    events: tuple[tuple[str, Event], ...]  # (vehicle id, event), all vehicles, by time
    metadata: dict[str, str] = field(default_factory=dict)  # the ``run`` record
    truncated: bool = False  # no footer or no verdict: the run did not finish writing
    airframes: dict[str, Airframe] = field(default_factory=dict)  # as flown (cards + overrides)


def _airframes(text: str) -> dict[str, Airframe]:
    """The cards the run flew with; a vehicle whose record no longer fits ``Airframe`` (the
    record changed since) is left out, and the review reads its card again."""
    out = {}
    try:
        records = json.loads(text)
    except ValueError:
        return {}
    for vid, d in records.items():
        try:
            out[vid] = airframe_from_record(d)
        except (TypeError, ValueError):
            continue
    return out


def read_run(path: str | os.PathLike[str]) -> RunLog:
    """Read a run log (complete, truncated or unfinished) back into records."""
    label = os.fspath(path)
    try:
        found = scan(label, (STATE_TYPE, EVENT_TYPE, END_TYPE))
    except NotMcap:
        raise LogError(f"{label}: not an MCAP file") from None
    meta, attach, clean = found.metadata, found.attachments, found.clean
    by_topic = {found.channels[cid].topic: data for cid, data in found.messages.items()}
    run = meta.get("run")
    if run is None or run.get("format") != RUN_FORMAT:
        raise LogError(f"{label}: not a flightcheck run log (no '{RUN_FORMAT}' run record)")
    if SCENARIO_ATTACHMENT not in attach or PLAN_ATTACHMENT not in attach:
        raise LogError(f"{label}: the log ends before its scenario and plan attachments")
    toml_text = attach[SCENARIO_ATTACHMENT].decode()
    scenario = parse_scenario(toml_text, path=f"{label}:{SCENARIO_ATTACHMENT}")
    try:
        plan = plan_from_dict(json.loads(attach[PLAN_ATTACHMENT]))
    except (ValueError, KeyError, TypeError) as exc:
        raise LogError(f"{label}:{PLAN_ATTACHMENT}: bad plan ({exc})") from None
    verdict = None
    if "verdict" in meta:
        verdict = verdict_from_dict(json.loads(meta["verdict"]["json"]))
    truncated = not clean or verdict is None
    traces = []
    all_events: list[tuple[str, Event]] = []
    planned = {vp.vehicle_id for vp in plan.vehicles}
    for v in scenario.vehicles:
        if v.id not in planned:
            continue
        cols = decode_states(by_topic.get(f"/{v.id}/state", []))
        evs = tuple(sorted((decode_event(b) for b in by_topic.get(f"/{v.id}/events", [])),
                           key=lambda e: e.t_s))  # fmt: skip
        ends = [decode_end(b) for b in by_topic.get(f"/{v.id}/end", [])]
        t_last = float(cols["t_s"][-1]) if cols["t_s"].size else 0.0
        end = ends[-1] if ends else End(EndReason.ERROR, t_last, END_UNKNOWN)
        if not ends:
            truncated = True
        traces.append(Trace(vehicle_id=v.id, **cols, events=evs, end=end))
        all_events += [(v.id, e) for e in evs]
    all_events.sort(key=lambda ve: ve[1].t_s)
    airframes = _airframes(run.get("airframes", "{}"))
    return RunLog(
        path=label,
        scenario=scenario,
        scenario_toml=toml_text,
        plan=plan,
        traces=tuple(traces),
        verdict=verdict,
        events=tuple(all_events),
        metadata=run,
        truncated=truncated,
        airframes=airframes,
    )
