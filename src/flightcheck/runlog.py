"""The MCAP run log: written incrementally with foxglove-sdk while a mission flies, read back whole.

One file per run, one ``foxglove.Context`` per writer. Every message's ``log_time`` is
``EPOCH_NS`` + simulated time, so logs of the same scenario line up and are byte-stable.

Channels (protobuf encoding):

- ``/<vehicle>/state`` ``flightcheck.VehicleState``: every ``Trace`` column, one message per
  sample (see ``runlog_schema``); ``/<vehicle>/fix`` ``foxglove.LocationFix`` at ``fix_hz`` (maps
  in Foxglove and Rerun show the tracks with no configuration).
- ``/<vehicle>/events`` ``flightcheck.VehicleEvent`` and ``/<vehicle>/end``
  ``flightcheck.VehicleEnd``: the trace's events and end reason, machine-readable for ``review``.
- ``/events`` ``foxglove.Log``: re-plans, arrivals, ends and check violations at their times.
- ``/<vehicle>/plan`` ``foxglove.GeoJSON`` (+ ``/<vehicle>/plan/scene`` ``foxglove.SceneUpdate``)
  and ``/scenario/zones`` ``foxglove.GeoJSON`` (+ ``/scenario/zones/scene``), logged once at t=0.

Metadata ``run`` (format, versions, scenario name and sha256, seeds, wall start time) first, and
``verdict`` (the ``flightcheck.verdict/1`` JSON) last; attachments ``scenario.toml`` and
``plan.json``, byte for byte. The writer finishes the current chunk and flushes the file about once
a wall-clock second, so a killed run leaves a log short only of its last second; ``read_run``
scans the file linearly (``runlog_scan``; it never trusts the summary), so it reads such a log and
marks it ``truncated``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata as importlib_metadata
from typing import Any

import foxglove
import numpy as np
import pymap3d
from foxglove import channels as fch
from foxglove import messages as fm
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from . import __version__
from .airframe import Airframe
from .checks import END_UNKNOWN, Verdict, vehicle_airframe, verdict_from_dict, verdict_to_dict
from .errors import InputError
from .plan import MissionPlan, plan_from_dict, plan_to_dict
from .runlog_scan import NotMcap, scan
from .runlog_schema import (
    COLUMNS,
    END_TYPE,
    EVENT_TYPE,
    STATE_TYPE,
    decode_end,
    decode_event,
    decode_states,
    encode_end,
    encode_event,
    encode_states,
    schema_bytes,
)
from .scenario import Scenario, parse_scenario
from .trace import End, EndReason, Event, Trace

RUN_FORMAT = "flightcheck.run/1"
EPOCH_NS = 946_684_800 * 10**9  # 2000-01-01T00:00:00Z: log_time = EPOCH_NS + simulated time
SCENARIO_ATTACHMENT = "scenario.toml"
PLAN_ATTACHMENT = "plan.json"
_NOT_FLOWN = Trace.__dataclass_fields__["end"].default  # the end of a chunk that is not the last


class LogError(InputError):
    """The file is not an MCAP, or not a run log written by flightcheck."""


def _ns(t_s: float) -> int:
    return EPOCH_NS + round(t_s * 1e9)


def _version(dist: str) -> str:
    try:
        return importlib_metadata.version(dist)
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


# ---------------------------------------------------------------------------------------------
# geometry for the map and the 3D panel


def _circle_local(center: tuple[float, float], radius: float, n: int = 72) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return np.column_stack((center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)))


def _plan_local(segments: Sequence[Any], step_m: float = 50.0) -> np.ndarray:
    pts: list[tuple[float, float]] = []
    for seg in segments:
        n = max(2, math.ceil(seg.length_m / step_m) + 1)
        pts += [seg.point_at(s) for s in np.linspace(0.0, seg.length_m, n)]
    return np.asarray(pts, dtype=float).reshape(-1, 2)


class _Geo:
    """Local (east, north) metres → [lon, lat] around the scenario's origin (GeoJSON order)."""

    def __init__(self, scenario: Scenario) -> None:
        self.o = scenario.origin

    def lonlat(self, en: np.ndarray) -> list[list[float]]:
        lat, lon, _ = pymap3d.enu2geodetic(
            en[:, 0], en[:, 1], 0.0, self.o.lat_deg, self.o.lon_deg, self.o.alt_m
        )
        return [
            [float(x), float(y)]
            for x, y in zip(np.atleast_1d(lon), np.atleast_1d(lat), strict=True)
        ]


def _feature(geom_type: str, coords: Any, **props: Any) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": geom_type, "coordinates": coords},
        "properties": props,
    }


def _zones_geojson(scenario: Scenario, geo: _Geo) -> str:
    feats = []
    margin = scenario.planner.safety_margin
    for s in scenario.sams:
        feats.append(
            _feature("Polygon", [geo.lonlat(_circle_local(s.position_m, s.range_m))],
                     name=s.id, kind="sam", range_m=s.range_m, color="#d62728")
        )  # fmt: skip
        feats.append(
            _feature("LineString", geo.lonlat(_circle_local(s.position_m, s.safe_radius_m(margin))),
                     name=f"{s.id} safe", kind="safe", color="#ff7f0e")
        )  # fmt: skip
    for p in scenario.popups:
        feats.append(
            _feature("Polygon", [geo.lonlat(_circle_local(p.position_m, p.range_m))],
                     name=p.id, kind="popup", appears_s=p.t_s, color="#9467bd")
        )  # fmt: skip
    for r in scenario.radars:
        feats.append(
            _feature("LineString", geo.lonlat(_circle_local(r.position_m, r.range_m)),
                     name=r.id, kind="radar", color="#1f77b4")
        )  # fmt: skip
    for t in scenario.targets:
        feats.append(
            _feature("Point", geo.lonlat(np.asarray([t.position_m]))[0], name=t.id, kind="target")
        )
    return json.dumps({"type": "FeatureCollection", "features": feats})


def _color(hex_rgb: str, a: float = 1.0) -> fm.Color:
    v = int(hex_rgb.lstrip("#"), 16)
    return fm.Color(r=(v >> 16) / 255, g=((v >> 8) & 255) / 255, b=(v & 255) / 255, a=a)


def _line(pts: np.ndarray, z: float, color: fm.Color, thickness: float = 3.0) -> fm.LinePrimitive:
    return fm.LinePrimitive(
        type=fm.LinePrimitiveLineType.LineStrip,
        thickness=thickness,
        scale_invariant=True,
        points=[fm.Point3(x=float(x), y=float(y), z=z) for x, y in pts],
        color=color,
    )


def _zones_scene(scenario: Scenario, ts: fm.Timestamp) -> fm.SceneUpdate:
    ents = []
    margin = scenario.planner.safety_margin
    h = max((v.altitude_m for v in scenario.vehicles), default=1000.0) * 1.5
    sites = [(s.id, s.position_m, s.range_m, "#d62728") for s in scenario.sams]
    sites += [(p.id, p.position_m, p.range_m, "#9467bd") for p in scenario.popups]
    for sid, pos, rng, col in sites:
        pose = fm.Pose(
            position=fm.Vector3(x=pos[0], y=pos[1], z=h / 2), orientation=fm.Quaternion(w=1.0)
        )
        cyl = fm.CylinderPrimitive(
            pose=pose,
            size=fm.Vector3(x=2 * rng, y=2 * rng, z=h),
            bottom_scale=1.0,
            top_scale=1.0,
            color=_color(col, 0.25),
        )
        ents.append(fm.SceneEntity(timestamp=ts, frame_id="local", id=sid, cylinders=[cyl]))
    for s in scenario.sams:
        ring = _circle_local(s.position_m, s.safe_radius_m(margin))
        ents.append(
            fm.SceneEntity(timestamp=ts, frame_id="local", id=f"{s.id}/safe",
                           lines=[_line(ring, 0.0, _color("#ff7f0e"))])
        )  # fmt: skip
    for r in scenario.radars:
        ring = _circle_local(r.position_m, r.range_m)
        ents.append(
            fm.SceneEntity(timestamp=ts, frame_id="local", id=r.id,
                           lines=[_line(ring, 0.0, _color("#1f77b4"))])
        )  # fmt: skip
    return fm.SceneUpdate(entities=ents)


# ---------------------------------------------------------------------------------------------
# writer


class RunLogWriter:
    """Writes one run's MCAP log as the mission flies; ``write_chunk`` is ``fly_mission``'s
    ``on_chunk``. Use as a context manager, or call ``close``."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        scenario: Scenario,
        scenario_toml: bytes,
        plan: MissionPlan,
        fix_hz: float = 2.0,
        flush_interval_s: float = 1.0,
        compression: str = "zstd",
        compression_level: int = 0,
        message_indexes: bool = True,
    ) -> None:
        self.path = os.fspath(path)
        self.scenario = scenario
        self.fix_period_s = 1.0 / fix_hz
        self.flush_interval_s = flush_interval_s
        self.ctx = foxglove.Context()
        comp = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4}[compression]
        opts = MCAPWriteOptions(
            compression=comp,
            profile="",
            compression_threads=0,
            compression_level=compression_level,
            emit_message_indexes=message_indexes,
        )
        self.writer = foxglove.open_mcap(
            self.path, allow_overwrite=True, context=self.ctx, writer_options=opts
        )
        self._closed = False
        self._pending: dict[str, list[Trace]] = {}
        self._fix_slot: dict[str, float] = {}  # last fix period a LocationFix was logged in
        self.n_state_samples = 0
        self.ended: set[str] = set()
        wall = datetime.now(UTC)
        cards = json.dumps(
            {v.id: dataclasses.asdict(vehicle_airframe(scenario, v)) for v in scenario.vehicles}
        )
        self.writer.write_metadata(
            "run",
            {
                "format": RUN_FORMAT,
                "flightcheck_version": __version__,
                "jsbsim_version": _version("jsbsim"),
                "scenario": scenario.name,
                "scenario_sha256": hashlib.sha256(scenario_toml).hexdigest(),
                "sim_seed": str(scenario.sim.seed),
                "wind_seed": str(scenario.wind.seed),
                "wall_start_utc": wall.isoformat(timespec="seconds"),
                "epoch_ns": str(EPOCH_NS),
                "vehicles": ",".join(v.id for v in scenario.vehicles),
                "airframes": cards,
            },
        )
        wall_ns = time.time_ns()
        plan_json = json.dumps(plan_to_dict(plan), indent=1).encode()
        for name, media, data in (
            (SCENARIO_ATTACHMENT, "application/toml", scenario_toml),
            (PLAN_ATTACHMENT, "application/json", plan_json),
        ):
            self.writer.attach(
                log_time=EPOCH_NS, create_time=wall_ns, name=name, media_type=media, data=data
            )
        self._make_channels()
        self._log_static(plan)
        self.writer.flush()
        self._last_flush = time.monotonic()

    def _make_channels(self) -> None:
        ctx = self.ctx
        fds = schema_bytes()

        def custom(topic: str, type_name: str) -> foxglove.Channel:
            schema = foxglove.Schema(name=type_name, encoding="protobuf", data=fds)
            return foxglove.Channel(topic, schema=schema, message_encoding="protobuf", context=ctx)

        self.events = fch.LogChannel("/events", context=ctx)
        self.zones = fch.GeoJsonChannel("/scenario/zones", context=ctx)
        self.zones_scene = fch.SceneUpdateChannel("/scenario/zones/scene", context=ctx)
        self.state: dict[str, foxglove.Channel] = {}
        self.fix: dict[str, Any] = {}
        self.vevents: dict[str, foxglove.Channel] = {}
        self.vend: dict[str, foxglove.Channel] = {}
        self.plan_geo: dict[str, Any] = {}
        self.plan_scene: dict[str, Any] = {}
        for v in self.scenario.vehicles:
            self.state[v.id] = custom(f"/{v.id}/state", STATE_TYPE)
            self.fix[v.id] = fch.LocationFixChannel(f"/{v.id}/fix", context=ctx)
            self.vevents[v.id] = custom(f"/{v.id}/events", EVENT_TYPE)
            self.vend[v.id] = custom(f"/{v.id}/end", END_TYPE)
            self.plan_geo[v.id] = fch.GeoJsonChannel(f"/{v.id}/plan", context=ctx)
            self.plan_scene[v.id] = fch.SceneUpdateChannel(f"/{v.id}/plan/scene", context=ctx)

    def _log_static(self, plan: MissionPlan) -> None:
        geo = _Geo(self.scenario)
        ts = fm.Timestamp(EPOCH_NS // 10**9, 0)
        self.zones.log(fm.GeoJson(geojson=_zones_geojson(self.scenario, geo)), log_time=EPOCH_NS)
        self.zones_scene.log(_zones_scene(self.scenario, ts), log_time=EPOCH_NS)
        for vp in plan.vehicles:
            if vp.vehicle_id not in self.state:
                continue
            pts = _plan_local(vp.segments)
            alt = self.scenario.vehicle(vp.vehicle_id).altitude_m
            gj = {
                "type": "FeatureCollection",
                "features": [
                    _feature("LineString", geo.lonlat(pts), name=vp.vehicle_id, kind="plan",
                             eta_s=vp.eta_s, length_m=vp.length_m),
                    _feature("MultiPoint", geo.lonlat(np.asarray(vp.waypoints_m, dtype=float)),
                             name=f"{vp.vehicle_id} waypoints", kind="waypoints"),
                ],
            }  # fmt: skip
            self.plan_geo[vp.vehicle_id].log(fm.GeoJson(geojson=json.dumps(gj)), log_time=EPOCH_NS)
            ent = fm.SceneEntity(
                timestamp=ts,
                frame_id="local",
                id=f"{vp.vehicle_id}/plan",
                lines=[_line(pts, alt, _color("#2ca02c"))],
            )
            self.plan_scene[vp.vehicle_id].log(fm.SceneUpdate(entities=[ent]), log_time=EPOCH_NS)

    def _log_event(self, vid: str | None, t_s: float, text: str, level: Any) -> None:
        self.events.log(
            fm.Log(
                timestamp=fm.Timestamp(*divmod(_ns(t_s), 10**9)),
                level=level,
                message=text,
                name=vid or "mission",
            ),
            log_time=_ns(t_s),
        )

    def write_chunk(self, vehicle_id: str, chunk: Trace) -> None:
        """Take a slice of a vehicle's trace (its new samples, events and, last, its end).

        Samples are held until the next flush (about once a wall-clock second) and encoded
        then, many at a time: what a killed process loses is the same unflushed second.
        """
        if chunk.n_samples:
            self._pending.setdefault(vehicle_id, []).append(chunk)
        for ev in chunk.events:
            self.vevents[vehicle_id].log(encode_event(ev), log_time=_ns(ev.t_s))
            if ev.kind != "segment":
                text = f"{ev.kind}: {ev.detail}" if ev.detail else ev.kind
                self._log_event(vehicle_id, ev.t_s, text, fm.LogLevel.Info)
        if chunk.end != _NOT_FLOWN:
            self.end_vehicle(vehicle_id, chunk.end)
        self.maybe_flush()

    def _drain(self) -> None:
        """Encode and log every held sample."""
        pending, self._pending = self._pending, {}
        for vehicle_id, chunks in pending.items():
            cols: dict[str, Any] = {
                c: np.concatenate([getattr(ch, c) for ch in chunks]) for c in COLUMNS
            }
            self._log_states(vehicle_id, Trace(vehicle_id=vehicle_id, **cols))

    def _log_states(self, vehicle_id: str, tr: Trace) -> None:
        payloads, size = encode_states(tr)
        log = self.state[vehicle_id].log
        times = (EPOCH_NS + np.round(tr.t_s * 1e9).astype(np.int64)).tolist()
        for k, lt in enumerate(times):
            log(payloads[k * size : (k + 1) * size], log_time=lt)
        # LocationFix at fix_hz: the first sample at or after each multiple of the fix period
        slot = np.floor(tr.t_s / self.fix_period_s)
        last = self._fix_slot.get(vehicle_id, -math.inf)
        first_in_slot = np.nonzero(
            slot > np.maximum.accumulate(np.concatenate(([last], slot[:-1])))
        )[0]
        fix = self.fix[vehicle_id]
        for k in first_in_slot.tolist():
            lt = times[k]
            fix.log(
                fm.LocationFix(
                    timestamp=fm.Timestamp(*divmod(lt, 10**9)),
                    frame_id=vehicle_id,
                    latitude=float(tr.lat_deg[k]),
                    longitude=float(tr.lon_deg[k]),
                    altitude=float(tr.alt_m[k]),
                    heading=float(tr.heading_rad[k]),
                ),
                log_time=lt,
            )
        if tr.n_samples:
            self._fix_slot[vehicle_id] = max(last, float(slot[-1]))
        self.n_state_samples += tr.n_samples

    def end_vehicle(self, vehicle_id: str, end: End) -> None:
        """Log the vehicle's end (once; later calls are ignored)."""
        if vehicle_id in self.ended:
            return
        self.ended.add(vehicle_id)
        self.vend[vehicle_id].log(encode_end(end), log_time=_ns(end.t_s))
        level = fm.LogLevel.Info if end.ok else fm.LogLevel.Error
        text = f"end: {end.reason}" + (f" ({end.detail})" if end.detail else "")
        self._log_event(vehicle_id, end.t_s, text, level)

    def maybe_flush(self) -> None:
        now = time.monotonic()
        if now - self._last_flush >= self.flush_interval_s:
            self.flush()
            self._last_flush = now

    def flush(self) -> None:
        """Log every held sample, finish the MCAP chunk and flush the file."""
        self._drain()
        self.writer.flush()

    def write_verdict(self, verdict: Verdict) -> None:
        """The check violations as ``/events`` and the ``verdict`` record, after all the data
        (so a log cut anywhere before its end has no verdict)."""
        self._drain()
        for c in verdict.checks:
            if not c.passed:
                t = c.t_s if c.t_s is not None and math.isfinite(c.t_s) else 0.0
                text = f"check {c.check} failed: {c.value:.4g} {c.unit} (limit {c.limit:.4g}); "
                self._log_event(c.vehicle, t, text + c.detail, fm.LogLevel.Warning)
        self.writer.write_metadata(
            "verdict", {"json": json.dumps(verdict_to_dict(verdict), allow_nan=False)}
        )

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._drain()
            self.writer.close()

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------------
# reader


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
    known = {f.name for f in dataclasses.fields(Airframe)}
    out = {}
    try:
        records = json.loads(text)
    except ValueError:
        return {}
    for vid, d in records.items():
        try:
            out[vid] = Airframe(**{k: v for k, v in d.items() if k in known})
        except TypeError:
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
