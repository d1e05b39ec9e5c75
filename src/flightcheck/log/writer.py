"""The MCAP run log writer: written incrementally with foxglove-sdk while a mission flies.

One file per run, one ``foxglove.Context`` per writer. Every message's ``log_time`` is
``EPOCH_NS`` + simulated time, so logs of the same scenario line up and are byte-stable.

Channels (protobuf encoding):

- ``/<vehicle>/state`` ``flightcheck.VehicleState``: every ``Trace`` column, one message per
  sample (see ``runlog_schema``); ``/<vehicle>/fix`` ``foxglove.LocationFix`` at ``fix_hz`` (maps
  in Foxglove and Rerun show the tracks with no configuration).
- ``/<vehicle>/events`` ``flightcheck.VehicleEvent`` and ``/<vehicle>/end``
  ``flightcheck.VehicleEnd``: the trace's events and end reason, machine-readable for ``review``.
- ``/events`` ``foxglove.Log``: re-plans, arrivals, ends, losses of separation and check
  violations at their times.
- ``/mission/separation`` ``flightcheck.Separation`` (missions of several vehicles): the closest
  pair once per second of flight (the exact minimum over it), written when the flight is done.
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
from datetime import UTC, datetime
from importlib import metadata as importlib_metadata
from typing import Any

import foxglove
import numpy as np
from foxglove import channels as fch
from foxglove import messages as fm
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from .. import __version__
from ..airframe import vehicle_airframe
from ..checks.separation import SeparationSeries, describe
from ..encounters import Encounter
from ..frame import LocalFrame
from ..palette import vehicle_rgb
from ..plan import MissionPlan, plan_to_dict
from ..scenario.model import Scenario
from ..trace import TRACE_COLUMNS, End, Trace
from ..verdict import MISSION_ID, Verdict, verdict_to_dict
from .maps import plan_geojson, plan_scene, zones_geojson, zones_scene
from .schema import (
    END_TYPE,
    EPOCH_NS,
    EVENT_TYPE,
    PLAN_ATTACHMENT,
    RUN_FORMAT,
    SCENARIO_ATTACHMENT,
    SEPARATION_TOPIC,
    SEPARATION_TYPE,
    STATE_TYPE,
    encode_end,
    encode_event,
    encode_separation,
    encode_states,
    schema_bytes,
)

_NOT_FLOWN = Trace.__dataclass_fields__["end"].default  # the end of a chunk that is not the last


def _ns(t_s: float) -> int:
    return EPOCH_NS + round(t_s * 1e9)


def _version(dist: str) -> str:
    try:
        return importlib_metadata.version(dist)
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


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
        self.separation: foxglove.Channel | None = None
        if len(self.scenario.vehicles) > 1:
            self.separation = custom(SEPARATION_TOPIC, SEPARATION_TYPE)
        for v in self.scenario.vehicles:
            self.state[v.id] = custom(f"/{v.id}/state", STATE_TYPE)
            self.fix[v.id] = fch.LocationFixChannel(f"/{v.id}/fix", context=ctx)
            self.vevents[v.id] = custom(f"/{v.id}/events", EVENT_TYPE)
            self.vend[v.id] = custom(f"/{v.id}/end", END_TYPE)
            self.plan_geo[v.id] = fch.GeoJsonChannel(f"/{v.id}/plan", context=ctx)
            self.plan_scene[v.id] = fch.SceneUpdateChannel(f"/{v.id}/plan/scene", context=ctx)

    def _log_static(self, plan: MissionPlan) -> None:
        frame = LocalFrame.at(self.scenario.origin)
        ts = fm.Timestamp(EPOCH_NS // 10**9, 0)
        self.zones.log(fm.GeoJson(geojson=zones_geojson(self.scenario, frame)), log_time=EPOCH_NS)
        self.zones_scene.log(zones_scene(self.scenario, ts), log_time=EPOCH_NS)
        for i, vp in enumerate(plan.vehicles):
            if vp.vehicle_id not in self.state:
                continue
            alt = self.scenario.vehicle(vp.vehicle_id).altitude_m
            if vp.altitude is not None:  # drawn at the altitude it cruises at
                alt = vp.altitude.cruise_m
            geojson = fm.GeoJson(geojson=plan_geojson(vp, frame))
            self.plan_geo[vp.vehicle_id].log(geojson, log_time=EPOCH_NS)
            scene = plan_scene(vp, alt, vehicle_rgb(i), ts)
            self.plan_scene[vp.vehicle_id].log(scene, log_time=EPOCH_NS)

    def _log_event(self, vid: str | None, t_s: float, text: str, level: Any) -> None:
        self.events.log(
            fm.Log(
                timestamp=fm.Timestamp(*divmod(_ns(t_s), 10**9)),
                level=level,
                message=text,
                name=vid or MISSION_ID,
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
                c: np.concatenate([getattr(ch, c) for ch in chunks]) for c in TRACE_COLUMNS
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

    def write_separation(
        self, series: SeparationSeries | None, losses: Sequence[Encounter]
    ) -> None:
        """The mission's separation over time (``/mission/separation``) and an ``/events``
        warning at the start of each loss of separation; after the flight, before the verdict."""
        self._drain()
        if series is not None and self.separation is not None:
            log = self.separation.log
            for t, payload in encode_separation(series):
                log(payload, log_time=_ns(t))
        for en in losses:
            text = (
                f"loss of separation: {describe(en.closest)} "
                f"(from t={en.t_start_s:.1f} to {en.t_end_s:.1f} s)"
            )
            self._log_event(None, en.t_start_s, text, fm.LogLevel.Warning)

    def write_verdict(self, verdict: Verdict) -> None:
        """The check violations as ``/events`` and the ``verdict`` record, after all the data
        (so a log cut anywhere before its end has no verdict)."""
        self._drain()
        for c in verdict.checks:
            if c.applicable and not c.passed:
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
