"""What a reviewer is told about a run in Rerun: limits, violation marks, the separation between
vehicles (over time against its limit, the closest approach on the map), text log, properties.

Violations come straight from the samples where the rule is the sample's own (inside a true SAM
range) and otherwise from the verdict's failed checks (marked at the time and place of their
worst point): the turn-rate and bank checks smooth and add a tolerance, so raw samples above a
line are not the check's violations.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import rerun as rr

from .. import __version__
from ..checks.separation import describe, flown_tracks, separation_series
from ..encounters import closest
from ..frame import LocalFrame
from ..geometry import Vec2
from ..palette import REPLAN_RGB, SAM_RANGE_RGB, VIOLATION_RGB
from ..scenario.model import Scenario
from ..trace import Event, Trace
from ..verdict import MISSION_ID, Verdict
from .content import ERROR, INFO, event_rows, position_at
from .layout import ORDER_MARK, TIMELINE

SEPARATION_SERIES = f"series/{MISSION_ID}/separation"
SEPARATION_LIMIT = f"series/{MISSION_ID}/limits/separation"


def _sparse(idx: npt.NDArray[np.intp], at_most: int = 2000) -> npt.NDArray[np.intp]:
    return idx if len(idx) <= at_most else idx[:: math.ceil(len(idx) / at_most)]


def log_violations(
    rec: rr.RecordingStream,
    traces: Sequence[Trace],
    verdict: Verdict | None,
) -> None:
    """Where the flown track broke a rule, straight from the samples and from the verdict."""
    for tr in traces:
        vid = tr.vehicle_id
        en = np.column_stack((tr.east_m, tr.north_m))
        inside = np.flatnonzero(tr.sam_clearance_m < 0.0)
        if len(inside):
            rec.log(
                f"map/enu/violations/{vid}/nfz",
                rr.Points2D(
                    en[_sparse(inside)],
                    colors=[VIOLATION_RGB],
                    radii=rr.Radius.ui_points(2.5),
                    draw_order=[ORDER_MARK],
                ),
                static=True,
            )
    if verdict is None:
        return
    by_id = {tr.vehicle_id: tr for tr in traces}
    marks: dict[str, list[tuple[Vec2, str]]] = {}
    for c in verdict.checks:
        if c.passed or not c.applicable or c.vehicle not in by_id or c.t_s is None:
            continue
        pos = position_at(by_id[c.vehicle], c.t_s)
        label = f"{c.check}: {c.value:.4g} vs {c.limit:.4g} {c.unit} at t={c.t_s:.1f} s"
        marks.setdefault(c.vehicle, []).append((pos, label))
    for vid, items in marks.items():
        rec.log(
            f"map/enu/violations/{vid}/checks",
            rr.Points2D(
                np.array([p for p, _ in items], dtype=np.float64),
                colors=[VIOLATION_RGB],
                labels=[lab for _, lab in items],
                radii=rr.Radius.ui_points(6.0),
                draw_order=[ORDER_MARK + 1],
            ),
            static=True,
        )


def log_separation(
    rec: rr.RecordingStream, scenario: Scenario, traces: Sequence[Trace], geo: LocalFrame
) -> bool:
    """The separation between vehicles over time against its limit, and the closest approach
    the check judged on the maps; False (nothing logged) with fewer than two vehicles."""
    series = separation_series(traces, scenario.mission)
    if series is None:
        return False
    h_min, v_min = series.min_separation_m, series.min_vertical_separation_m
    values = np.column_stack((series.near.horizontal_m, series.any.horizontal_m))
    values = np.where(np.isfinite(values), values, np.nan)  # no pair there: a gap in the line
    rec.log(
        SEPARATION_SERIES,
        rr.SeriesLines(
            colors=[VIOLATION_RGB, REPLAN_RGB],
            names=[
                f"closest pair within {v_min:g} m vertically (m)",
                "closest pair at any altitude (m)",
            ],
        ),
        static=True,
    )
    rec.send_columns(
        SEPARATION_SERIES,
        indexes=[rr.TimeColumn(TIMELINE, duration=series.t_s)],
        columns=rr.Scalars.columns(scalars=values),
    )
    t_ends = np.array([series.t_s[0], series.t_s[-1]]) if series.t_s.size else np.zeros(2)
    rec.log(
        SEPARATION_LIMIT,
        rr.SeriesLines(colors=[SAM_RANGE_RGB], names=["separation minimum (m)"], widths=[1.0]),
        static=True,
    )
    rec.send_columns(
        SEPARATION_LIMIT,
        indexes=[rr.TimeColumn(TIMELINE, duration=t_ends)],
        columns=rr.Scalars.columns(scalars=np.full((2, 1), h_min)),
    )
    tracks = flown_tracks(traces)
    near = closest(tracks, vertical_m=v_min) or closest(tracks)
    if near is not None:
        lost = near.horizontal_m <= h_min and near.vertical_m < v_min
        rgb = VIOLATION_RGB if lost else REPLAN_RGB
        label = f"closest approach: {describe(near)}"
        ends = np.array([near.a_m, near.b_m], dtype=np.float64)
        rec.log(
            "map/enu/separation/closest",
            rr.LineStrips2D(
                [ends], colors=[rgb], radii=rr.Radius.ui_points(1.5), draw_order=ORDER_MARK
            ),
            rr.Points2D(
                ends,
                colors=[rgb],
                labels=[label, ""],
                radii=rr.Radius.ui_points(5.0),
                draw_order=[ORDER_MARK + 1],
            ),
            static=True,
        )
        rec.log(
            "geo/separation/closest",
            rr.GeoPoints(lat_lon=geo.lat_lon(ends), colors=[rgb], radii=rr.Radius.ui_points(6)),
            static=True,
        )
    return True


def log_text(
    rec: rr.RecordingStream,
    traces: Sequence[Trace],
    verdict: Verdict | None,
    events: Iterable[Event],
) -> None:
    rows = event_rows(traces, events)
    mission = rows[MISSION_ID]
    t_end = max((float(tr.t_s[-1]) for tr in traces if tr.n_samples), default=0.0)
    if verdict is not None:
        for c in verdict.checks:
            level = INFO if c.passed or not c.applicable else ERROR
            word = {"pass": "pass", "fail": "FAIL", "n/a": "not applicable"}[c.status]
            text = f"check {c.check} {word}: {c.value:.4g} (limit {c.limit:.4g}) {c.unit}"
            if not c.applicable:
                text = f"check {c.check} {word}"
            if c.detail:
                text += f" — {c.detail}"
            key = c.vehicle if c.vehicle in rows else MISSION_ID
            rows[key].append((c.t_s if c.t_s is not None else t_end, level, text))
        verdict_level = INFO if verdict.passed else ERROR
        word = "passed" if verdict.passed else "FAILED"
        trunc = " (log truncated)" if verdict.truncated else ""
        mission.append((t_end, verdict_level, f"verdict: {word}{trunc}"))
    for key, items in rows.items():
        if not items:
            continue
        items.sort(key=lambda r: r[0])
        rec.send_columns(
            f"log/{key}",
            indexes=[rr.TimeColumn(TIMELINE, duration=np.array([r[0] for r in items]))],
            columns=rr.TextLog.columns(text=[r[2] for r in items], level=[r[1] for r in items]),
        )


# --- recording properties ----------------------------------------------------------------------


def plain(v: Any) -> str:
    """Property values as text: ``AnyValues`` fixes a field's type per process, so one type."""
    return v if isinstance(v, str) else str(v)


def _versions() -> dict[str, str]:
    out = {"flightcheck": __version__, "rerun_sdk": rr.__version__}
    try:
        from importlib.metadata import version

        out["jsbsim"] = version("jsbsim")
    except Exception:  # the version is informative only; absent is fine
        pass
    return out


def log_properties(
    rec: rr.RecordingStream,
    scenario: Scenario,
    verdict: Verdict | None,
    extra: Mapping[str, Mapping[str, Any]] | None,
) -> None:
    groups: dict[str, dict[str, Any]] = {
        "scenario": {
            "name": scenario.name,
            "description": scenario.description,
            "source": scenario.source_path,
            "vehicles": ", ".join(v.id for v in scenario.vehicles),
            "sams": ", ".join(s.id for s in scenario.sams),
            "radars": ", ".join(r.id for r in scenario.radars),
            "popups": ", ".join(p.id for p in scenario.popups),
        },
        "versions": dict(_versions()),
        "run": {"seed": str(scenario.sim.seed), "wind_seed": str(scenario.wind.seed)},
    }
    if verdict is not None:
        failing = list(verdict.failing)
        groups["verdict"] = {
            "passed": bool(verdict.passed),
            "failing": ", ".join(failing) if failing else "-",
            "truncated": bool(verdict.truncated),
            "checks": len(verdict.checks),
            "not_applicable": ", ".join(verdict.not_applicable) or "-",
        }
    else:
        groups["verdict"] = {"failing": "no verdict in the run"}
    for name, fields in (extra or {}).items():
        groups[name] = {**groups.get(name, {}), **{k: plain(v) for k, v in fields.items()}}
    for name, fields in groups.items():
        rec.send_property(name, rr.AnyValues(**fields))
