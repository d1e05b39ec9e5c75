"""What a run's page shows, gathered from its records: ``RunPage`` (header facts, verdict rows
with their place and time, events, figures).

``page_from_log`` reads a run log's records (``log.reader.RunLog``: the verdict it holds, or one
recomputed when it ends before it) and hashes the file; ``page_from_foreign`` takes the review
of other autopilots' logs; ``page_from_records`` serves both and a run still in memory. Verdict
rows are read through ``CheckResult.status`` and ``margin``, never from raw JSON, so a row the
data cannot support shows as n/a, never as a pass.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .. import __version__
from ..airframe import Airframe
from ..checks.separation import describe, flown_tracks, losses, separation_series
from ..encounters import Approach, closest
from ..errors import InputError
from ..palette import Rgb, hex_rgb, vehicle_rgb
from ..plan import MissionPlan
from ..scenario.airframes import vehicle_airframe
from ..scenario.model import Scenario
from ..trace import Event, Trace
from ..verdict import MISSION_ID, CheckResult, Verdict
from ..view.content import (
    LOSS_EVENT,
    event_rows,
    extent_of,
    limits_for,
    position_at,
    replans_from_events,
)
from .figures import Figure, Mark, map_figure, separation_figure, vehicle_figure
from .series import shared_arrays

if TYPE_CHECKING:  # the readers' records, for types only
    from ..log.foreign.review import ForeignReview
    from ..log.reader import RunLog


@dataclass(frozen=True)
class Row:
    """One verdict row as the table shows it (numbers already formatted)."""

    row_id: str
    subject: str
    check: str
    status: str  # "pass", "fail", "n/a"
    value: str
    limit: str
    unit: str
    margin: str
    t_s: str
    where: str
    detail: str
    mark: int | None  # index into ``RunPage.marks`` (failing rows with a time or a place)


@dataclass(frozen=True)
class EventLine:
    t_s: float
    subject: str
    level: str
    text: str
    mark: int | None


@dataclass(frozen=True)
class VehicleLine:
    vehicle_id: str
    colour: str
    airframe: str
    target: str
    planned: str
    end: str
    ok: bool


@dataclass(frozen=True, eq=False)
class RunPage:
    title: str
    description: str
    passed: bool
    truncated: bool
    summary: str  # "passed (44 checks)" / "FAILED 2 of 44 checks (turn_rate)"
    facts: tuple[tuple[str, str], ...]  # the header's (label, value) pairs
    vehicles: tuple[VehicleLine, ...]
    rows: tuple[Row, ...]
    events: tuple[EventLine, ...]
    marks: tuple[Mark, ...]
    figures: dict[str, Figure] = field(default_factory=dict)  # "map", "vehicle-<id>", "separation"
    notes: tuple[str, ...] = ()


def sha256_of(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _num(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else "–"


def _margin(c: CheckResult) -> str:
    m = c.margin
    return f"{m:+.4g}" if c.applicable and math.isfinite(m) else "–"


def _place(
    c: CheckResult, by_id: Mapping[str, Trace], near: Approach | None
) -> tuple[float, float] | None:
    if c.t_s is None:
        return None
    if c.vehicle is not None and c.vehicle in by_id and by_id[c.vehicle].n_samples:
        p = position_at(by_id[c.vehicle], c.t_s)
        return p if all(math.isfinite(v) for v in p) else None
    if c.check == "separation" and near is not None:
        return near.at_m
    return None


def _rows(
    verdict: Verdict, traces: Sequence[Trace], near: Approach | None
) -> tuple[list[Row], list[Mark]]:
    by_id = {tr.vehicle_id: tr for tr in traces}
    rows: list[Row] = []
    marks: list[Mark] = []
    for i, c in enumerate(verdict.checks):
        row_id = f"check-{i}"
        place = _place(c, by_id, near)
        mark = None
        if c.status == "fail" and (place is not None or c.t_s is not None):
            label = f"{c.subject} {c.check}: {_num(c.value)} vs {_num(c.limit)} {c.unit}"
            if c.t_s is not None:
                label += f" at t={c.t_s:.1f} s"
            mark = len(marks)
            marks.append(Mark(row_id, label, c.vehicle, c.t_s, *(place if place else (None, None))))
        rows.append(
            Row(
                row_id=row_id,
                subject=c.subject,
                check=c.check,
                status=c.status,
                value=_num(c.value) if c.applicable else "n/a",
                limit=_num(c.limit) if c.applicable else "",
                unit=c.unit,
                margin=_margin(c),
                t_s="" if c.t_s is None else f"{c.t_s:.1f}",
                where="" if place is None else f"({place[0]:.0f}, {place[1]:.0f})",
                detail=c.detail,
                mark=mark,
            )
        )
    return rows, marks


def _events(traces: Sequence[Trace], events: Iterable[Event], marks: list[Mark]) -> list[EventLine]:
    by_id = {tr.vehicle_id: tr for tr in traces}
    out: list[EventLine] = []
    for subject, items in event_rows(traces, events).items():
        for t_s, level, text in items:
            tr = by_id.get(subject)
            e, n = position_at(tr, t_s) if tr is not None else (math.nan, math.nan)
            placed = math.isfinite(e) and math.isfinite(n)
            marks.append(
                Mark(
                    f"event-{len(out)}",
                    f"{subject} {text}",
                    subject if tr is not None else None,
                    t_s,
                    e if placed else None,
                    n if placed else None,
                )
            )
            out.append(EventLine(t_s, subject, level, text, len(marks) - 1))
    out.sort(key=lambda ev: (ev.t_s, ev.subject))
    return out


def _summary(verdict: Verdict) -> str:
    n_na = sum(not c.applicable for c in verdict.checks)
    n_run = len(verdict.checks) - n_na
    if verdict.passed:
        text = f"passed ({n_run} checks)"
    else:
        n_fail = sum(c.status == "fail" for c in verdict.checks)
        text = f"FAILED {n_fail} of {n_run} checks"
        if verdict.failing:
            text += f" ({', '.join(verdict.failing)})"
        if verdict.truncated:
            text += "; the log is truncated"
    if n_na:
        text += f"; {n_na} not applicable ({', '.join(verdict.not_applicable)})"
    return text


def _weather(scenario: Scenario) -> str:
    w = scenario.wind
    if w.speed_mps == 0 and w.turbulence == "none":
        return "calm"
    text = f"{w.speed_mps:g} m/s from {w.from_deg:g}°" if w.speed_mps else "no steady wind"
    return f"{text}, turbulence {w.turbulence}"


def _vehicles(
    scenario: Scenario,
    plan: MissionPlan,
    traces: Sequence[Trace],
    colours: Mapping[str, Rgb],
    airframes: Mapping[str, Airframe],
) -> list[VehicleLine]:
    by_id = {tr.vehicle_id: tr for tr in traces}
    out = []
    for vp in plan.vehicles:
        vid = vp.vehicle_id
        tr = by_id.get(vid)
        af = airframes.get(vid)
        end = "not flown" if tr is None else f"{tr.end.reason.value} at t={tr.end.t_s:.1f} s"
        if tr is not None and tr.end.detail and not tr.end.ok:
            end += f" ({tr.end.detail})"
        out.append(
            VehicleLine(
                vehicle_id=vid,
                colour=hex_rgb(colours[vid]),
                airframe=af.name if af is not None else scenario.vehicle(vid).airframe,
                target=vp.target_id,
                planned=f"{vp.length_m / 1000:.1f} km at {vp.speed_mps:.1f} m/s, "
                f"ETA {vp.eta_s:.1f} s" + (f", loiter {vp.loiter_m:.0f} m" if vp.loiter_m else ""),
                end=end,
                ok=tr is not None and tr.end.ok,
            )
        )
    return out


def _airframes(scenario: Scenario, given: Mapping[str, Airframe]) -> dict[str, Airframe]:
    out = dict(given)
    for v in scenario.vehicles:
        if v.id not in out:
            try:
                out[v.id] = vehicle_airframe(scenario, v)
            except InputError:  # an unknown card: the plots lose its limit lines, not the page
                continue
    return out


def page_from_records(
    scenario: Scenario,
    plan: MissionPlan,
    traces: Sequence[Trace],
    verdict: Verdict,
    *,
    facts: Sequence[tuple[str, str]] = (),
    airframes: Mapping[str, Airframe] | None = None,
    notes: Sequence[str] = (),
    title: str | None = None,
) -> RunPage:
    """The page of a run: ``facts`` are the source's header lines (log, hash, versions)."""
    colours = {vp.vehicle_id: vehicle_rgb(i) for i, vp in enumerate(plan.vehicles)}
    for tr in traces:
        colours.setdefault(tr.vehicle_id, vehicle_rgb(len(colours)))
    cards = _airframes(scenario, airframes or {})
    tracks = flown_tracks(traces)
    v_min = scenario.mission.min_vertical_separation_m
    near = (closest(tracks, vertical_m=v_min) or closest(tracks)) if len(tracks) > 1 else None
    rows, marks = _rows(verdict, traces, near)
    lost = [
        Event(en.t_start_s, LOSS_EVENT, f"{describe(en.closest)} until t={en.t_end_s:.1f} s")
        for en in (losses(traces, scenario.mission) if len(tracks) > 1 else ())
    ]
    events = _events(traces, lost, marks)
    limits = limits_for(scenario, plan, verdict)
    figures: dict[str, Figure] = {
        "map": map_figure(
            scenario,
            plan,
            traces,
            colours=colours,
            extent=extent_of(scenario, plan, traces),
            marks=[m for m in marks if m.row_id.startswith("check-")],
            closest=near,
            replans=replans_from_events(scenario, plan, traces),
        )
    }
    for tr in traces:
        if tr.n_samples < 2:
            continue
        lim = limits.get(tr.vehicle_id)
        figures[f"vehicle-{tr.vehicle_id}"] = vehicle_figure(
            tr,
            scenario,
            plan,
            colour=colours[tr.vehicle_id],
            airframe=cards.get(tr.vehicle_id),
            limits={"bank": lim.bank_deg} if lim is not None and lim.bank_deg else {},
        )
    series = separation_series(traces, scenario.mission)
    if series is not None:
        figures["separation"] = separation_figure(series, near)
    header = [
        ("scenario file", scenario.source_path or "–"),
        ("weather", _weather(scenario)),
        ("seeds", f"sim {scenario.sim.seed}, wind {scenario.wind.seed}"),
        ("rendezvous", f"{plan.rendezvous_time_s:.1f} s" if plan.rendezvous_time_s else "none"),
        *facts,
        ("report", f"flightcheck {__version__}"),
    ]
    return RunPage(
        title=title or scenario.name,
        description=scenario.description,
        passed=verdict.passed,
        truncated=verdict.truncated,
        summary=_summary(verdict),
        facts=tuple(header),
        vehicles=tuple(_vehicles(scenario, plan, traces, colours, cards)),
        rows=tuple(rows),
        events=tuple(events),
        marks=tuple(marks),
        figures=figures,
        notes=tuple(notes),
    )


def page_from_log(run_log: RunLog) -> RunPage:
    """The page of a run log: its verdict (recomputed, and said so, when the log has none)."""
    verdict = run_log.verdict
    source = "written by the run"
    if verdict is None:
        from ..checks.suite import check_run

        verdict = check_run(
            run_log.scenario,
            run_log.plan,
            run_log.traces,
            truncated=run_log.truncated,
            airframes=run_log.airframes,
        )
        source = "recomputed from the log (it ends before its verdict)"
    meta = run_log.metadata or {}
    size = os.path.getsize(run_log.path)
    facts = [
        ("log", f"{run_log.path} ({size / 1e6:.2f} MB{', cut' if run_log.truncated else ''})"),
        ("log sha256", sha256_of(run_log.path)),
        ("verdict", source),
        ("flown by", ", ".join(f"{k} {meta[k]}" for k in ("flightcheck_version", "jsbsim_version")
                               if k in meta) or "–"),
    ]  # fmt: skip
    cut = "The log is truncated: the run did not finish writing it."
    notes = [cut] if run_log.truncated else []
    return page_from_records(
        run_log.scenario,
        run_log.plan,
        run_log.traces,
        verdict,
        facts=facts,
        airframes=run_log.airframes,
        notes=notes,
    )


def page_from_foreign(review: ForeignReview) -> RunPage:
    """The page of other autopilots' logs checked against a scenario (``review`` of them)."""
    facts: list[tuple[str, str]] = []
    for vid, lg in review.logs:
        attitude = lg.roll.source if lg.roll else "not logged"
        facts.append(
            (
                f"{vid} log",
                f"{lg.path}: {lg.format}, {lg.t_s.size} positions ({lg.position_source}); "
                f"attitude {attitude}; sha256 {sha256_of(lg.path)}",
            )
        )
    facts.append(("plan", "given (--plan)" if review.plan_given else "planned from the scenario"))
    facts.append(("verdict", "checked from the foreign logs"))
    return page_from_records(
        review.scenario,
        review.plan,
        review.traces,
        review.verdict,
        facts=facts,
        notes=review.notes,
        title=f"{review.scenario.name} (foreign logs)",
    )


def page_data(page: RunPage) -> dict[str, Any]:
    """What the page's script reads: the figures and the marks the links point to."""
    return {
        **shared_arrays(page.figures),
        "marks": [
            {"row": m.row_id, "label": m.label, "vehicle": m.vehicle, "t": m.t_s,
             "e": m.east_m, "n": m.north_m}
            for m in page.marks
        ],
        "mission": MISSION_ID,
    }  # fmt: skip
