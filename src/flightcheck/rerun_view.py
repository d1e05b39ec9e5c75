"""A run as a Rerun recording with its review layout (blueprint) embedded.

``build_recording`` turns the records of a run (scenario, plan, traces, verdict, events) into a
``rr.RecordingStream`` whose data is buffered until a sink is attached: ``save_rrd`` writes it to
an ``.rrd`` file, the ``view`` command spawns or serves a viewer on it. ``recording_from_log``
does the same for a run read back from its MCAP log.

Entity layout (every time-varying entity is on the one ``sim_time`` timeline, seconds of flight):

- ``map/enu/…`` local 2-D map in ``(east, north)`` metres. Rerun's 2-D view is y-down, so the
  view's origin is ``map`` and ``map/enu`` carries a static y-mirror transform: the data keep
  their true coordinates (hover shows east/north) and north is drawn up.
  ``sams/<id>/{range,safe,site}``, ``radars/<id>/{ring,site}``, ``targets``,
  ``popups/<id>/{range,safe,site}`` (from their time on), ``vehicles/<id>/{plan,waypoints,track,
  position,heading,replans,replan}``, ``violations/<id>/{nfz,turn_rate,checks}``.
- ``geo/…`` the same zones, plans and tracks as ``GeoLineStrings``/``GeoPoints`` for the map view.
- ``series/<id>/{turn_rate,bank,airspeed,altitude,xtrack,clearance}`` scalar plots, each with a
  ``limit`` child where there is a limit.
- ``log/<id>`` and ``log/mission``: text log of events and check results.
- Recording properties ``scenario``, ``versions``, ``run``, ``verdict``.

Colours, polylines and the blueprint live in ``rerun_layout``; limit lines, violation marks and
the text log in ``rerun_marks``.
"""

from __future__ import annotations

import hashlib
import math
import uuid
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pymap3d
import rerun as rr

from . import __version__
from .geometry import Vec2
from .plan import MissionPlan, VehiclePlan
from .rerun_layout import (
    ORDER_MARK,
    ORDER_PLAN,
    ORDER_TRACK,
    ORDER_ZONE,
    RADAR_RGB,
    REPLAN_RGB,
    SAM_RANGE_RGB,
    SAM_SAFE_RGB,
    TARGET_RGB,
    TIMELINE,
    Extent,
    FloatArray,
    Rgb,
    circle_points,
    extent_of,
    make_blueprint,
    path_points,
    tint,
    vehicle_rgb,
)
from .rerun_marks import Limits, VerdictLike, limits_for, log_text, log_violations, position_at
from .scenario import Scenario
from .trace import Event, Trace

APP_ID = "flightcheck"


@dataclass(frozen=True)
class Replan:
    """A new plan a vehicle took up at ``t_s`` (drawn from that time on)."""

    vehicle_id: str
    t_s: float
    plan: VehiclePlan


class _Geo:
    """Local east/north → (lat, lon) around the scenario's origin (WGS-84, pymap3d)."""

    def __init__(self, scenario: Scenario) -> None:
        o = scenario.origin
        self.lat0, self.lon0, self.h0 = o.lat_deg, o.lon_deg, o.alt_m

    def lat_lon(self, en: FloatArray) -> FloatArray:
        lat, lon, _ = pymap3d.enu2geodetic(
            en[:, 0], en[:, 1], np.zeros(len(en)), self.lat0, self.lon0, self.h0
        )
        return np.column_stack((np.asarray(lat, dtype=np.float64), np.asarray(lon)))


def default_recording_id(scenario: Scenario, traces: Sequence[Trace]) -> str:
    """A recording id fixed by the run's content: the same run gives the same id, two runs two."""
    h = hashlib.sha256(scenario.name.encode())
    for tr in traces:
        h.update(tr.vehicle_id.encode())
        for col in (tr.t_s, tr.east_m, tr.north_m):
            h.update(np.ascontiguousarray(col, dtype=np.float64).tobytes())
    return str(uuid.UUID(bytes=h.digest()[:16]))


def build_recording(
    scenario: Scenario,
    plan: MissionPlan,
    traces: Sequence[Trace],
    *,
    verdict: VerdictLike | None = None,
    events: Iterable[Event] = (),
    replans: Iterable[Replan] = (),
    properties: Mapping[str, Mapping[str, Any]] | None = None,
    recording_id: str | None = None,
    recording_name: str | None = None,
) -> rr.RecordingStream:
    """The run as a recording (data buffered until a sink is set), with its blueprint.

    ``events`` are mission-level events (those of each trace are logged with its vehicle);
    ``properties`` adds or overrides recording-property groups (name → {field: value}).
    """
    rec = rr.RecordingStream(
        APP_ID,
        recording_id=recording_id or default_recording_id(scenario, traces),
        send_properties=True,
    )
    # Only ``sim_time``: no wall-clock log_time/log_tick, so the same run gives the same file.
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    colours = {v.vehicle_id: vehicle_rgb(i) for i, v in enumerate(plan.vehicles)}
    for tr in traces:
        colours.setdefault(tr.vehicle_id, vehicle_rgb(len(colours)))
    geo = _Geo(scenario)
    limits = limits_for(scenario, plan, verdict)
    extent = extent_of(scenario, plan, traces)

    rec.send_recording_name(recording_name or scenario.name)
    _log_properties(rec, scenario, verdict, properties)
    rec.log("map/enu", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    _log_zones(rec, scenario, geo)
    _log_plans(rec, plan, colours, geo)
    for tr in traces:
        _log_trace(rec, tr, colours[tr.vehicle_id], geo, limits.get(tr.vehicle_id), extent)
    _log_replans(rec, traces, replans, colours, geo)
    log_violations(rec, traces, verdict, limits)
    log_text(rec, traces, verdict, events, limits)
    vids = [tr.vehicle_id for tr in traces]
    t_end = max((float(tr.t_s[-1]) for tr in traces if tr.n_samples), default=0.0)
    bp = make_blueprint(vids, extent, lat_deg=scenario.origin.lat_deg, t_end_s=t_end)
    rec.send_blueprint(bp)
    return rec


def recording_from_log(run_log: Any, *, recording_id: str | None = None) -> rr.RecordingStream:
    """``build_recording`` over a ``runlog.RunLog`` (its metadata become recording properties)."""
    meta = dict(getattr(run_log, "metadata", {}) or {})
    props: dict[str, Mapping[str, Any]] = {}
    if meta:
        props["run"] = {str(k): _plain(v) for k, v in meta.items()}
    if getattr(run_log, "truncated", False):
        props.setdefault("run", {})
        props["run"] = {**props["run"], "log_truncated": True}
    return build_recording(
        run_log.scenario,
        run_log.plan,
        tuple(run_log.traces),
        verdict=run_log.verdict,
        events=tuple(getattr(run_log, "events", ()) or ()),
        replans=tuple(getattr(run_log, "replans", ()) or ()),
        properties=props,
        recording_id=recording_id,
    )


def save_rrd(rec: rr.RecordingStream, path: str | Path) -> None:
    """Write the recording (with its blueprint) to ``path`` and wait until it is on disk."""
    rec.save(str(path))
    rec.flush()
    rec.disconnect()


def _plain(v: Any) -> Any:
    return v if isinstance(v, str | bool | int | float) else str(v)


def _versions() -> dict[str, str]:
    out = {"flightcheck": __version__, "rerun_sdk": rr.__version__}
    try:
        from importlib.metadata import version

        out["jsbsim"] = version("jsbsim")
    except Exception:  # the version is informative only; absent is fine
        pass
    return out


def _log_properties(
    rec: rr.RecordingStream,
    scenario: Scenario,
    verdict: VerdictLike | None,
    extra: Mapping[str, Mapping[str, Any]] | None,
) -> None:
    groups: dict[str, dict[str, Any]] = {
        "scenario": {
            "name": scenario.name,
            "description": scenario.description,
            "source": scenario.source_path,
            "vehicles": len(scenario.vehicles),
            "sams": len(scenario.sams),
            "radars": len(scenario.radars),
            "popups": len(scenario.popups),
        },
        "versions": dict(_versions()),
        "run": {"seed": scenario.sim.seed, "wind_seed": scenario.wind.seed},
    }
    if verdict is not None:
        failing = sorted({c.check for c in verdict.checks if not c.passed})
        groups["verdict"] = {
            "passed": bool(verdict.passed),
            "failing": ", ".join(failing) if failing else "-",
            "truncated": bool(verdict.truncated),
            "checks": len(verdict.checks),
        }
    else:
        groups["verdict"] = {"passed": "unknown (no verdict in the run)"}
    for name, fields in (extra or {}).items():
        groups[name] = {**groups.get(name, {}), **{k: _plain(v) for k, v in fields.items()}}
    for name, fields in groups.items():
        rec.send_property(name, rr.AnyValues(**fields))


def _ring(
    rec: rr.RecordingStream,
    geo: _Geo,
    path: str,
    center_m: Vec2,
    radius_m: float,
    rgb: Rgb,
    *,
    width_pt: float,
    static: bool = True,
) -> None:
    pts = circle_points(center_m, radius_m)
    rec.log(
        f"map/enu/{path}",
        rr.LineStrips2D(
            [pts], colors=[rgb], radii=rr.Radius.ui_points(width_pt), draw_order=ORDER_ZONE
        ),
        static=static,
    )
    rec.log(
        f"geo/{path}",
        rr.GeoLineStrings(
            lat_lon=[geo.lat_lon(pts)], colors=[rgb], radii=rr.Radius.ui_points(width_pt)
        ),
        static=static,
    )


def _site(
    rec: rr.RecordingStream,
    geo: _Geo,
    path: str,
    pos_m: Vec2,
    label: str,
    rgb: Rgb,
    *,
    static: bool = True,
) -> None:
    en = np.array([pos_m], dtype=np.float64)
    rec.log(
        f"map/enu/{path}",
        rr.Points2D(
            en,
            colors=[rgb],
            labels=[label],
            radii=rr.Radius.ui_points(4.0),
            draw_order=[ORDER_MARK],
        ),
        static=static,
    )
    rec.log(
        f"geo/{path}",
        rr.GeoPoints(lat_lon=geo.lat_lon(en), colors=[rgb], radii=rr.Radius.ui_points(4.0)),
        static=static,
    )


def _log_zones(rec: rr.RecordingStream, scenario: Scenario, geo: _Geo) -> None:
    margin = scenario.planner.safety_margin
    for sam in scenario.sams:
        _ring(
            rec, geo, f"sams/{sam.id}/range", sam.position_m, sam.range_m, SAM_RANGE_RGB, width_pt=2
        )
        safe = sam.safe_radius_m(margin)
        _ring(rec, geo, f"sams/{sam.id}/safe", sam.position_m, safe, SAM_SAFE_RGB, width_pt=1)
        _site(rec, geo, f"sams/{sam.id}/site", sam.position_m, sam.id, SAM_RANGE_RGB)
    for radar in scenario.radars:
        _ring(
            rec,
            geo,
            f"radars/{radar.id}/ring",
            radar.position_m,
            radar.range_m,
            RADAR_RGB,
            width_pt=1,
        )
        _site(rec, geo, f"radars/{radar.id}/site", radar.position_m, radar.id, RADAR_RGB)
    if scenario.targets:
        en = np.array([t.position_m for t in scenario.targets], dtype=np.float64)
        rec.log(
            "map/enu/targets",
            rr.Points2D(
                en,
                colors=[TARGET_RGB],
                labels=[t.id for t in scenario.targets],
                radii=rr.Radius.ui_points(5.0),
                draw_order=[ORDER_MARK],
            ),
            static=True,
        )
        rec.log(
            "geo/targets",
            rr.GeoPoints(
                lat_lon=geo.lat_lon(en), colors=[TARGET_RGB], radii=rr.Radius.ui_points(5)
            ),
            static=True,
        )
    # Pop-up sites appear at their time: temporal entities with nothing before ``t_s``.
    for pop in scenario.popups:
        rec.set_time(TIMELINE, duration=pop.t_s)
        p = f"popups/{pop.id}"
        _ring(
            rec,
            geo,
            f"{p}/range",
            pop.position_m,
            pop.range_m,
            SAM_RANGE_RGB,
            width_pt=2,
            static=False,
        )
        safe = pop.sam.safe_radius_m(margin)
        _ring(rec, geo, f"{p}/safe", pop.position_m, safe, SAM_SAFE_RGB, width_pt=1, static=False)
        label = f"{pop.id} (pop-up, t={pop.t_s:.0f} s)"
        _site(rec, geo, f"{p}/site", pop.position_m, label, SAM_RANGE_RGB, static=False)
    rec.reset_time()


def _log_path(
    rec: rr.RecordingStream,
    geo: _Geo,
    vid: str,
    name: str,
    vp: VehiclePlan,
    rgb: Rgb,
    *,
    static: bool,
) -> None:
    pts = path_points(vp.segments)
    label = f"{vid} {name}: {vp.length_m / 1000:.1f} km, ETA {vp.eta_s:.0f} s"
    rec.log(
        f"map/enu/vehicles/{vid}/{name}",
        rr.LineStrips2D(
            [pts],
            colors=[rgb],
            radii=rr.Radius.ui_points(1.0),
            labels=[label],
            show_labels=False,
            draw_order=ORDER_PLAN,
        ),
        static=static,
    )
    rec.log(
        f"geo/vehicles/{vid}/{name}",
        rr.GeoLineStrings(lat_lon=[geo.lat_lon(pts)], colors=[rgb], radii=rr.Radius.ui_points(1)),
        static=static,
    )


def _log_plans(
    rec: rr.RecordingStream, plan: MissionPlan, colours: Mapping[str, Rgb], geo: _Geo
) -> None:
    for vp in plan.vehicles:
        rgb = tint(colours[vp.vehicle_id])
        _log_path(rec, geo, vp.vehicle_id, "plan", vp, rgb, static=True)
        if vp.waypoints_m:
            rec.log(
                f"map/enu/vehicles/{vp.vehicle_id}/waypoints",
                rr.Points2D(
                    np.array(vp.waypoints_m, dtype=np.float64),
                    colors=[rgb],
                    radii=rr.Radius.ui_points(1.5),
                    draw_order=[ORDER_PLAN],
                ),
                static=True,
            )


def _log_trace(
    rec: rr.RecordingStream,
    tr: Trace,
    rgb: Rgb,
    geo: _Geo,
    limit: Limits | None,
    extent: Extent,
) -> None:
    vid = tr.vehicle_id
    if tr.n_samples == 0:
        return
    en = np.column_stack((tr.east_m, tr.north_m))
    latlon = np.column_stack((tr.lat_deg, tr.lon_deg))
    times = [rr.TimeColumn(TIMELINE, duration=tr.t_s)]

    # Whole flown track, static: the reviewer sees all of it at any time cursor.
    rec.log(
        f"map/enu/vehicles/{vid}/track",
        rr.LineStrips2D([en], colors=[rgb], radii=rr.Radius.ui_points(1.5), draw_order=ORDER_TRACK),
        static=True,
    )
    rec.log(
        f"geo/vehicles/{vid}/track",
        rr.GeoLineStrings(lat_lon=[latlon], colors=[rgb], radii=rr.Radius.ui_points(1.5)),
        static=True,
    )
    # Position and heading at the time cursor.
    p = f"map/enu/vehicles/{vid}/position"
    rec.log(
        p,
        rr.Points2D.from_fields(
            colors=[rgb], radii=rr.Radius.ui_points(5.0), labels=[vid], draw_order=ORDER_MARK
        ),
        static=True,
    )
    rec.send_columns(p, indexes=times, columns=rr.Points2D.columns(positions=en))
    arrow_m = 0.04 * extent.size_m
    vec = arrow_m * np.column_stack((np.sin(tr.heading_rad), np.cos(tr.heading_rad)))
    h = f"map/enu/vehicles/{vid}/heading"
    rec.log(
        h,
        rr.Arrows2D.from_fields(
            colors=[rgb], radii=rr.Radius.ui_points(1.5), draw_order=ORDER_MARK
        ),
        static=True,
    )
    rec.send_columns(h, indexes=times, columns=rr.Arrows2D.columns(origins=en, vectors=vec))
    g = f"geo/vehicles/{vid}/position"
    rec.log(g, rr.GeoPoints.from_fields(colors=[rgb], radii=rr.Radius.ui_points(6.0)), static=True)
    rec.send_columns(g, indexes=times, columns=rr.GeoPoints.columns(positions=latlon))

    # Time series (degrees for angles: what a reviewer reads against the card).
    deg = math.degrees(1.0)
    n = tr.n_samples
    series: list[tuple[str, list[str], FloatArray]] = [
        (
            "turn_rate",
            ["ground-track turn rate (deg/s)", "heading rate (deg/s)"],
            np.column_stack((tr.turn_rate_rps * deg, tr.heading_rate_rps * deg)),
        ),
        (
            "bank",
            ["bank (deg)", "bank command (deg)"],
            np.column_stack((tr.bank_rad * deg, tr.cmd_bank_rad * deg)),
        ),
        (
            "airspeed",
            ["true airspeed (m/s)", "airspeed command (m/s)", "groundspeed (m/s)"],
            np.column_stack((tr.airspeed_mps, tr.cmd_airspeed_mps, tr.groundspeed_mps)),
        ),
        (
            "altitude",
            ["altitude (m)", "altitude command (m)"],
            np.column_stack((tr.alt_m, tr.cmd_alt_m)),
        ),
        ("xtrack", ["cross-track error (m, + right)"], tr.xtrack_m.reshape(n, 1)),
        (
            "clearance",
            ["clearance to nearest SAM range (m)", "clearance to nearest safe circle (m)"],
            np.column_stack((tr.sam_clearance_m, tr.safe_clearance_m)),
        ),
    ]
    for name, labels, values in series:
        path = f"series/{vid}/{name}"
        shades = [rgb, tint(rgb, 0.55), tint(rgb, 0.8)][: len(labels)]
        rec.log(path, rr.SeriesLines(colors=shades, names=labels), static=True)
        rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=values))

    t_ends = np.array([tr.t_s[0], tr.t_s[-1]])
    lines: list[tuple[str, str, float]] = [("clearance", "SAM range edge", 0.0)]
    if limit is not None and limit.turn_rate_dps is not None:
        lines.append(("turn_rate", "turn-rate limit (deg/s)", limit.turn_rate_dps))
    if limit is not None and limit.bank_deg is not None:
        lines.append(("bank", "bank limit (deg)", limit.bank_deg))
    for name, label, value in lines:
        path = f"series/{vid}/{name}/limit"
        both = value != 0.0
        rec.log(
            path,
            rr.SeriesLines(
                colors=[SAM_RANGE_RGB] * (2 if both else 1),
                names=[f"+{label}", f"−{label}"] if both else [label],
                widths=[1.0] * (2 if both else 1),
            ),
            static=True,
        )
        vals = np.array([[value, -value]] * 2) if both else np.array([[value]] * 2)
        rec.send_columns(
            path,
            indexes=[rr.TimeColumn(TIMELINE, duration=t_ends)],
            columns=rr.Scalars.columns(scalars=vals),
        )


def _log_replans(
    rec: rr.RecordingStream,
    traces: Sequence[Trace],
    replans: Iterable[Replan],
    colours: Mapping[str, Rgb],
    geo: _Geo,
) -> None:
    by_id = {tr.vehicle_id: tr for tr in traces}
    for tr in traces:
        evs = sorted((e for e in tr.events if e.kind == "replan"), key=lambda e: e.t_s)
        # Each marker set holds every re-plan so far, so all of them stay visible after theirs.
        for i, ev in enumerate(evs):
            rec.set_time(TIMELINE, duration=ev.t_s)
            pts = np.array([position_at(tr, e.t_s) for e in evs[: i + 1]], dtype=np.float64)
            rec.log(
                f"map/enu/vehicles/{tr.vehicle_id}/replans",
                rr.Points2D(
                    pts,
                    colors=[REPLAN_RGB],
                    radii=rr.Radius.ui_points(4.0),
                    labels=[f"re-plan t={e.t_s:.0f} s" for e in evs[: i + 1]],
                    draw_order=[ORDER_MARK],
                ),
            )
    for rp in sorted(replans, key=lambda r: r.t_s):
        if rp.vehicle_id not in by_id:
            continue
        rec.set_time(TIMELINE, duration=rp.t_s)
        rgb = tint(colours.get(rp.vehicle_id, REPLAN_RGB), 0.2)
        _log_path(rec, geo, rp.vehicle_id, "replan", rp.plan, rgb, static=False)
    rec.reset_time()
