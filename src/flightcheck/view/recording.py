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
  heading,replans,replan}`` (``heading``: an arrow at the position, one per sample; ``replan``:
  the re-planned path from its time on), ``violations/<id>/{nfz,checks}``.
- ``geo/…`` the same zones, plans and tracks as ``GeoLineStrings``/``GeoPoints`` for the map view
  (``geo/vehicles/<id>/position`` at ``GEO_MARKER_HZ``).
- ``series/<id>/samples``: every plotted quantity of a vehicle as the columns of one scalar entity
  (``rerun_layout.PLOTS`` order; each plot shows its own columns), one row per sample;
  ``series/<id>/limits/{turn_rate,bank,clearance}`` the limit lines.
- ``series/mission/separation`` (several vehicles): the closest horizontal distance per second
  of flight, of the pairs within the vertical minimum and of any pair, against its limit
  ``series/mission/limits/separation``; ``map/enu/separation/closest`` (and ``geo/…``) marks the
  closest approach the ``separation`` check judged: the two vehicles and the line between them.
- ``log/<id>`` and ``log/mission``: text log of events and check results.
- Recording properties ``scenario``, ``versions``, ``run``, ``verdict``.

Plots, drawing order and the blueprint live in ``layout``; limit lines, violation marks and the
text log in ``annotations``; colours in ``palette``, polylines in ``geometry``.
"""

from __future__ import annotations

import hashlib
import math
import uuid
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr

from ..checks.separation import describe, losses
from ..frame import LocalFrame
from ..geometry import Vec2, circle_points, path_points
from ..palette import (
    RADAR_RGB,
    REPLAN_RGB,
    SAM_RANGE_RGB,
    SAM_SAFE_RGB,
    TARGET_RGB,
    Rgb,
    tint,
    vehicle_rgb,
)
from ..plan import MissionPlan, VehiclePlan
from ..scenario.model import Scenario
from ..trace import Event, Trace
from ..verdict import Verdict
from .annotations import log_properties, log_separation, log_text, log_violations, plain
from .content import (
    LOSS_EVENT,
    PLOTS,
    Extent,
    Limits,
    Replan,
    extent_of,
    limits_for,
    position_at,
    replans_from_events,
)
from .layout import ORDER_MARK, ORDER_PLAN, ORDER_TRACK, ORDER_ZONE, TIMELINE, make_blueprint

if TYPE_CHECKING:  # the readers' records, for types only (no MCAP import at run time here)
    from ..log.foreign.review import ForeignReview
    from ..log.reader import RunLog

APP_ID = "flightcheck"


def application_id(scenario: Scenario) -> str:
    """One application per scenario: the viewer keeps one blueprint per application, so runs of
    one scenario share their layout and runs of different scenarios keep their own."""
    return f"{APP_ID}-{scenario.name}"


GEO_MARKER_HZ = 5.0  # rate of the vehicle marker on the geographic map


def _sample_dt(tr: Trace) -> float:
    return float(np.median(np.diff(tr.t_s))) if tr.n_samples > 1 else 1.0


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
    verdict: Verdict | None = None,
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
        application_id(scenario),
        recording_id=recording_id or default_recording_id(scenario, traces),
        send_properties=True,
    )
    # Only ``sim_time``: no wall-clock log_time/log_tick, so the same run gives the same file.
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    colours = {v.vehicle_id: vehicle_rgb(i) for i, v in enumerate(plan.vehicles)}
    for tr in traces:
        colours.setdefault(tr.vehicle_id, vehicle_rgb(len(colours)))
    geo = scenario.origin.local_frame()
    limits = limits_for(scenario, plan, verdict)
    extent = extent_of(scenario, plan, traces)

    rec.send_recording_name(recording_name or scenario.name)
    log_properties(rec, scenario, verdict, properties)
    rec.log("map/enu", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    _log_zones(rec, scenario, geo)
    _log_plans(rec, plan, colours, geo)
    for tr in traces:
        _log_trace(rec, tr, colours[tr.vehicle_id], geo, limits.get(tr.vehicle_id), extent)
    _log_replans(rec, traces, replans, colours, geo)
    log_violations(rec, traces, verdict)
    separated = log_separation(rec, scenario, traces, geo)
    lost = tuple(
        Event(en.t_start_s, LOSS_EVENT, f"{describe(en.closest)} until t={en.t_end_s:.1f} s")
        for en in (losses(traces, scenario.mission) if separated else ())
    )
    log_text(rec, traces, verdict, (*events, *lost))
    vids = [tr.vehicle_id for tr in traces]
    t_end = max((float(tr.t_s[-1]) for tr in traces if tr.n_samples), default=0.0)
    bp = make_blueprint(
        vids, extent, lat_deg=scenario.origin.lat_deg, t_end_s=t_end, separation=separated
    )
    rec.send_blueprint(bp)
    return rec


def recording_from_log(run_log: RunLog, *, recording_id: str | None = None) -> rr.RecordingStream:
    """``build_recording`` over a ``runlog.RunLog`` (its metadata become recording properties).

    A log that ends before its verdict (a killed or unfinished run) is checked here, as
    ``review`` does, so its violations still show; the ``verdict`` property says so.
    """
    props: dict[str, dict[str, Any]] = {"run": {}, "verdict": {}}
    props["run"] = {str(k): plain(v) for k, v in dict(run_log.metadata or {}).items()}
    truncated = bool(run_log.truncated)
    props["run"]["log_truncated"] = "yes" if truncated else "no"
    verdict = run_log.verdict
    if verdict is None:
        from ..checks.suite import check_run

        verdict = check_run(run_log.scenario, run_log.plan, run_log.traces, truncated=truncated)
        props["verdict"]["source"] = "recomputed from the log (it has no verdict)"
    else:
        props["verdict"]["source"] = "written by the run"
    return build_recording(
        run_log.scenario,
        run_log.plan,
        tuple(run_log.traces),
        verdict=verdict,
        events=(),  # the log's events are its traces' (logged per vehicle)
        replans=replans_from_events(run_log.scenario, run_log.plan, run_log.traces),
        properties=props,
        recording_id=recording_id,
    )


def recording_from_foreign(review: ForeignReview) -> rr.RecordingStream:
    """``build_recording`` over the review of foreign logs (their checks, what each log held)."""
    logs = {
        vid: f"{lg.path}: {lg.format}, {lg.t_s.size} positions ({lg.position_source}); attitude "
        f"{lg.roll.source if lg.roll else 'not logged'}"
        for vid, lg in review.logs
    }
    props: dict[str, dict[str, Any]] = {
        "logs": logs,
        "verdict": {"source": "checked from the foreign logs"},
    }
    return build_recording(
        review.scenario,
        review.plan,
        review.traces,
        verdict=review.verdict,
        properties=props,
        recording_name=f"{review.scenario.name} (foreign logs)",
    )


def recording_from_run(
    scenario: Scenario,
    plan: MissionPlan,
    traces: Sequence[Trace],
    verdict: Verdict,
    *,
    log_path: str | None = None,
) -> rr.RecordingStream:
    """``build_recording`` over what a run just made (what ``fly --rrd`` writes at the end):
    its scenario, plan, traces and verdict, and the log it wrote, if any."""
    props: dict[str, dict[str, Any]] = {"verdict": {"source": "written by the run"}}
    if log_path:
        props["run"] = {"log": str(log_path)}
    return build_recording(
        scenario,
        plan,
        tuple(traces),
        verdict=verdict,
        replans=replans_from_events(scenario, plan, traces),
        properties=props,
    )


def log_recording_id(path: str | Path) -> str:
    """The recording id of a run log: fixed by the file (path, size, mtime), distinct per file."""
    p = Path(path).resolve()
    st = p.stat()
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"{p.as_uri()}#{st.st_size}:{st.st_mtime_ns}"))


def spawn_viewer(rec: rr.RecordingStream, *, bind: str = "127.0.0.1", port: int = 9876) -> None:
    """Send the recording to the native viewer on ``port`` (started, listening on ``bind``, if
    none is listening there) and flush."""
    from .servers import native_viewer

    rec.connect_grpc(native_viewer(bind=bind, port=port))
    rec.flush()


def save_rrd(rec: rr.RecordingStream, path: str | Path) -> None:
    """Write the recording (with its blueprint) to ``path`` and wait until it is on disk."""
    rec.save(str(path))
    rec.flush()
    rec.disconnect()


def _ring(
    rec: rr.RecordingStream,
    geo: LocalFrame,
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
    geo: LocalFrame,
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


def _log_zones(rec: rr.RecordingStream, scenario: Scenario, geo: LocalFrame) -> None:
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
    geo: LocalFrame,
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
            radii=rr.Radius.ui_points(0.6),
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
    rec: rr.RecordingStream, plan: MissionPlan, colours: Mapping[str, Rgb], geo: LocalFrame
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
    geo: LocalFrame,
    limit: Limits | None,
    extent: Extent,
) -> None:
    if tr.n_samples == 0:
        return
    _log_track(rec, tr, rgb, extent)
    _log_series(rec, tr, rgb)
    _log_limit_lines(rec, tr, limit)


def _log_track(rec: rr.RecordingStream, tr: Trace, rgb: Rgb, extent: Extent) -> None:
    """The flown track on both maps, and the vehicle's position and heading at the cursor."""
    vid = tr.vehicle_id
    en = np.column_stack((tr.east_m, tr.north_m))
    latlon = np.column_stack((tr.lat_deg, tr.lon_deg))
    times = [rr.TimeColumn(TIMELINE, duration=tr.t_s)]

    # Whole flown track, static: the reviewer sees all of it at any time cursor.
    rec.log(
        f"map/enu/vehicles/{vid}/track",
        rr.LineStrips2D([en], colors=[rgb], radii=rr.Radius.ui_points(2.0), draw_order=ORDER_TRACK),
        static=True,
    )
    rec.log(
        f"geo/vehicles/{vid}/track",
        rr.GeoLineStrings(lat_lon=[latlon], colors=[rgb], radii=rr.Radius.ui_points(1.5)),
        static=True,
    )
    # Position and heading at the time cursor: an arrow from the position along the heading.
    arrow_m = 0.04 * extent.size_m
    vec = arrow_m * np.column_stack((np.sin(tr.heading_rad), np.cos(tr.heading_rad)))
    h = f"map/enu/vehicles/{vid}/heading"
    rec.log(
        h,
        rr.Arrows2D.from_fields(
            colors=[rgb],
            radii=rr.Radius.ui_points(2.0),
            labels=[vid],
            draw_order=ORDER_MARK,
        ),
        static=True,
    )
    rec.send_columns(h, indexes=times, columns=rr.Arrows2D.columns(origins=en, vectors=vec))
    # On the geographic map the marker moves at GEO_MARKER_HZ (a cue; the track is exact).
    step = max(1, round(1.0 / (GEO_MARKER_HZ * _sample_dt(tr))))
    g = f"geo/vehicles/{vid}/position"
    rec.log(g, rr.GeoPoints.from_fields(colors=[rgb], radii=rr.Radius.ui_points(6.0)), static=True)
    rec.send_columns(
        g,
        indexes=[rr.TimeColumn(TIMELINE, duration=tr.t_s[::step])],
        columns=rr.GeoPoints.columns(positions=latlon[::step]),
    )


def _log_series(rec: rr.RecordingStream, tr: Trace, rgb: Rgb) -> None:
    """Time series, all in one entity per vehicle (one row id and time per sample, not six);
    each plot shows its own columns (blueprint ``visible_series``). Angles in degrees."""
    deg = math.degrees(1.0)
    columns = {
        "turn_rate": (tr.turn_rate_rps * deg, tr.heading_rate_rps * deg),
        "bank": (tr.bank_rad * deg, tr.cmd_bank_rad * deg),
        "airspeed": (tr.airspeed_mps, tr.cmd_airspeed_mps, tr.groundspeed_mps),
        "altitude": (tr.alt_m, tr.cmd_alt_m),
        "xtrack": (tr.xtrack_m,),
        "clearance": (tr.sam_clearance_m, tr.safe_clearance_m),
    }
    values = np.column_stack([c for plot in PLOTS for c in columns[plot.key]])
    shades = [rgb, tint(rgb, 0.55), tint(rgb, 0.8)]
    path = f"series/{tr.vehicle_id}/samples"
    rec.log(
        path,
        rr.SeriesLines(
            colors=[shades[i] for plot in PLOTS for i in range(len(plot.series))],
            names=[name for plot in PLOTS for name in plot.series],
        ),
        static=True,
    )
    times = [rr.TimeColumn(TIMELINE, duration=tr.t_s)]
    rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=values))


def _log_limit_lines(rec: rr.RecordingStream, tr: Trace, limit: Limits | None) -> None:
    """The limit lines of the plots (± a limit), over the flight's span."""
    t_ends = np.array([tr.t_s[0], tr.t_s[-1]])
    lines: list[tuple[str, str, float]] = [("clearance", "SAM range edge", 0.0)]
    if limit is not None and limit.turn_rate_dps is not None:
        lines.append(("turn_rate", "turn-rate limit (deg/s)", limit.turn_rate_dps))
    if limit is not None and limit.bank_deg is not None:
        lines.append(("bank", "bank limit (deg)", limit.bank_deg))
    for name, label, value in lines:
        path = f"series/{tr.vehicle_id}/limits/{name}"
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
    geo: LocalFrame,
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
