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

Metadata ``run`` (format, versions, scenario name and sha256, seeds) first, and ``verdict`` (the
``flightcheck.verdict/2`` JSON) last; attachments ``scenario.toml`` and ``plan.json``, byte for
byte. Nothing from the wall clock (dates, durations, host names) is in the file unless asked for
(``wall_clock=True``, ``fly --wall-clock``: a ``wall`` record before the verdict).

The same scenario and seed give the same bytes, however fast the machine and whether the vehicles
fly in worker processes or in process: messages are released in log_time order by ``order.Merge``
(each vehicle's held until every vehicle still flying has delivered past them) and chunks are cut
by ``order.chunk_cuts`` (state samples or simulated time, never the clock), so each chunk is in
log_time order, chunks do not overlap, and a vehicle's states, map fixes and events are
interleaved in time. The end-of-run messages (check violations) are logged at the last message's
log_time, their own time in their body. A killed run leaves every chunk finished before it;
``read_run`` scans the file linearly (``runlog_scan``; it never trusts the summary), so it reads
such a log and marks it ``truncated``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import socket
import time
from datetime import UTC, datetime
from importlib import metadata as importlib_metadata
from typing import Any

import foxglove
import numpy as np
from foxglove import channels as fch
from foxglove import messages as fm
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from .. import __version__
from ..palette import vehicle_rgb
from ..plan import MissionPlan, plan_to_dict
from ..scenario.airframes import vehicle_airframe
from ..scenario.model import Scenario
from ..trace import TRACE_COLUMNS, End, Trace
from ..verdict import MISSION_ID, Verdict, verdict_to_dict
from .maps import plan_geojson, plan_scene, zones_geojson, zones_scene
from .order import FIX, STATE, Batch, ChunkState, Merge, chunk_cuts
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
    encode_second,
    encode_states,
    schema_bytes,
    state_size,
    stored,
)
from .separation_stream import PERIOD_S, SeparationStream

_SEPARATION_COLUMNS = ("t_s", "east_m", "north_m", "alt_m")
_NOT_FLOWN = Trace.__dataclass_fields__["end"].default  # the end of a chunk that is not the last
RELEASE_S = 30.0  # simulated seconds freed between two writes (fewer, larger batches: cheaper)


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
        compression: str = "zstd",
        compression_level: int = 0,
        message_indexes: bool = True,
        wall_clock: bool = False,
    ) -> None:
        self.path = os.fspath(path)
        # only asked for: the wall-clock start, duration and host, as a ``wall`` record at the end
        self._wall_start = (time.time(), time.perf_counter()) if wall_clock else None
        self.scenario = scenario
        self.fix_period_s = 1.0 / fix_hz
        self.ctx = foxglove.Context()
        comp = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4}[compression]
        opts = MCAPWriteOptions(
            compression=comp,
            profile="",
            chunk_size=None,  # chunks end where ``order.chunk_cuts`` says, nowhere else
            compression_threads=0,
            compression_level=compression_level,
            emit_message_indexes=message_indexes,
        )
        self.writer = foxglove.open_mcap(
            self.path, allow_overwrite=True, context=self.ctx, writer_options=opts
        )
        self._closed = False
        self._rank = {v.id: i for i, v in enumerate(scenario.vehicles)}
        # one slot per vehicle, and the mission's (separation) last: it never holds the others
        self._merge = Merge(len(scenario.vehicles) + 1, state_size())
        self._mission_rank = len(scenario.vehicles)
        self._merge.end(self._mission_rank)
        self._separation = SeparationStream([v.id for v in scenario.vehicles], scenario.mission)
        self._raw: list[list[Trace]] = [[] for _ in scenario.vehicles]  # samples not yet encoded
        self._released_ns = -(2**63)
        self._chunk = ChunkState()
        self._fix_slot: dict[str, float] = {}  # last fix period a LocationFix was logged in
        self.n_state_samples = 0  # written to the file so far
        self.n_chunks = 0  # MCAP chunks finished so far
        self.ended: set[str] = set()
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
                "epoch_ns": str(EPOCH_NS),
                "vehicles": ",".join(v.id for v in scenario.vehicles),
                "airframes": cards,
            },
        )
        plan_json = json.dumps(plan_to_dict(plan), indent=1).encode()
        for name, media, data in (
            (SCENARIO_ATTACHMENT, "application/toml", scenario_toml),
            (PLAN_ATTACHMENT, "application/json", plan_json),
        ):
            self.writer.attach(
                log_time=EPOCH_NS, create_time=EPOCH_NS, name=name, media_type=media, data=data
            )
        self._make_channels()
        self.writer.flush()  # a log killed from here on has its run record and attachments
        self._log_static(plan)  # the first chunk's first messages (t = 0)
        self._chunk.start_ns = EPOCH_NS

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
        # the states are most of the messages: logged on the SDK's typed base channel (bytes
        # only), without the wrapper's per-call encoding checks
        self._state_log = [self.state[v.id].base.log for v in self.scenario.vehicles]
        self._fix_log = [self.fix[v.id].log for v in self.scenario.vehicles]
        self._ids = [v.id for v in self.scenario.vehicles]

    def _log_static(self, plan: MissionPlan) -> None:
        frame = self.scenario.origin.local_frame()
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

    @staticmethod
    def _log_message(vid: str | None, t_s: float, text: str, level: Any) -> Any:
        return fm.Log(
            timestamp=fm.Timestamp(*divmod(_ns(t_s), 10**9)),
            level=level,
            message=text,
            name=vid or MISSION_ID,
        )

    def write_chunk(self, vehicle_id: str, chunk: Trace) -> None:
        """Take a slice of a vehicle's trace (its new samples, events and, last, its end).

        Samples are held with the events until every vehicle still flying has delivered past
        them (``order.Merge``); every ``RELEASE_S`` of simulated time that frees, they are
        encoded (many at a time) and written in log_time order, each MCAP chunk finished where
        ``order.chunk_cuts`` says. (When they are written does not change what is written.)
        """
        v = self._rank[vehicle_id]
        if chunk.n_samples:
            self._raw[v].append(chunk)
            self._merge.reach(v, _ns(float(chunk.t_s[-1])))
            self._separation.add(  # at the precision the log stores (what review judges)
                v, *(stored(c, getattr(chunk, c)).astype(np.float64) for c in _SEPARATION_COLUMNS)
            )
        for ev in chunk.events:
            self._merge.add(v, _ns(ev.t_s), self.vevents[vehicle_id].log, encode_event(ev))
            if ev.kind != "segment":
                text = f"{ev.kind}: {ev.detail}" if ev.detail else ev.kind
                msg = self._log_message(vehicle_id, ev.t_s, text, fm.LogLevel.Info)
                self._merge.add(v, _ns(ev.t_s), self.events.log, msg)
        if chunk.end != _NOT_FLOWN:
            self.end_vehicle(vehicle_id, chunk.end)
        self._release()

    def _release(self, *, everything: bool = False) -> None:
        """Encode the held samples and write what is ready, once ``RELEASE_S`` more is."""
        ready = self._merge.ready_ns()
        if not everything and ready - self._released_ns < RELEASE_S * 1e9:
            return
        for v, chunks in enumerate(self._raw):
            if chunks:
                cols: dict[str, Any] = {
                    c: np.concatenate([getattr(ch, c) for ch in chunks]) for c in TRACE_COLUMNS
                }
                self._add_states(v, self._ids[v], Trace(vehicle_id=self._ids[v], **cols))
                chunks.clear()
        self._add_separation()
        self._write(self._merge.release(everything=everything))
        self._released_ns = ready

    def _add_states(self, v: int, vehicle_id: str, tr: Trace) -> None:
        payloads, _ = encode_states(tr)
        times = EPOCH_NS + np.round(tr.t_s * 1e9).astype(np.int64)
        # LocationFix at fix_hz: the first sample at or after each multiple of the fix period
        slot = np.floor(tr.t_s / self.fix_period_s)
        last = self._fix_slot.get(vehicle_id, -math.inf)
        first_in_slot = np.nonzero(
            slot > np.maximum.accumulate(np.concatenate(([last], slot[:-1])))
        )[0]
        rows = np.stack(
            [tr.lat_deg, tr.lon_deg, tr.alt_m, tr.heading_rad], axis=1
        )[first_in_slot]  # fmt: skip
        self._merge.add_samples(v, times, payloads, first_in_slot, rows)
        self._fix_slot[vehicle_id] = max(last, float(slot[-1]))

    def _write(self, batch: Batch | None) -> None:
        """Log a released batch in its order, finishing the MCAP chunk at each cut."""
        if batch is None:
            return
        cuts = chunk_cuts(batch.log_ns, batch.kind == STATE, self._chunk)
        lt, kind, veh = batch.log_ns.tolist(), batch.kind.tolist(), batch.vehicle.tolist()
        ref, data, size = batch.ref.tolist(), batch.state_bytes, batch.state_size
        fixes, other = batch.fix_rows.tolist(), batch.other
        state_log, fix_log, ids = self._state_log, self._fix_log, self._ids
        bounds = [c + 1 for c in cuts]
        for i, (start, stop) in enumerate(zip([0, *bounds], [*bounds, len(lt)], strict=True)):
            part = slice(start, stop)
            for t, k, v, r in zip(lt[part], kind[part], veh[part], ref[part], strict=True):
                if k == STATE:
                    state_log[v](data[r * size : (r + 1) * size], t)
                elif k == FIX:
                    lat, lon, alt, heading = fixes[r]
                    fix = fm.LocationFix(
                        timestamp=fm.Timestamp(*divmod(t, 10**9)),
                        frame_id=ids[v],
                        latitude=lat,
                        longitude=lon,
                        altitude=alt,
                        heading=heading,
                    )
                    fix_log[v](fix, log_time=t)
                else:
                    sink, msg = other[r]
                    sink(msg, log_time=t)
            self.n_state_samples += kind[start:stop].count(STATE)
            if i < len(bounds):
                self.flush()

    def end_vehicle(self, vehicle_id: str, end: End) -> None:
        """Log the vehicle's end (once; later calls are ignored)."""
        if vehicle_id in self.ended:
            return
        self.ended.add(vehicle_id)
        v = self._rank[vehicle_id]
        self._merge.add(v, _ns(end.t_s), self.vend[vehicle_id].log, encode_end(end))
        level = fm.LogLevel.Info if end.ok else fm.LogLevel.Error
        text = f"end: {end.reason}" + (f" ({end.detail})" if end.detail else "")
        msg = self._log_message(vehicle_id, end.t_s, text, level)
        self._merge.add(v, _ns(end.t_s), self.events.log, msg)
        self._merge.end(v)
        self._separation.end(v)

    @property
    def late_messages(self) -> int:
        """Messages that reached the writer after their log_time had been written (logged at
        the last log_time written instead): 0 for a flight loop that keeps its promise."""
        return self._merge.late

    def flush(self) -> None:
        """Finish the MCAP chunk and flush the file (at each of ``order.chunk_cuts``)."""
        self.writer.flush()
        self.n_chunks += 1

    def _add_separation(self) -> None:
        """The mission's separation for every second now complete (at its end) and an
        ``/events`` warning where a loss of separation starts (``separation_stream``)."""
        if self.separation is None:
            return
        seconds, starts = self._separation.advance()
        m, log = self._mission_rank, self.separation.log
        h_min, v_min = self._separation.h_min, self._separation.v_min
        for sec in seconds:
            self._merge.add(m, _ns(sec.t_s + PERIOD_S), log, encode_second(sec, h_min, v_min))
        for st in starts:
            text = (
                f"loss of separation: {st.a}–{st.b} {st.horizontal_m:.1f} m apart, "
                f"{st.vertical_m:.0f} m vertically, near ({round(st.at_m[0]) + 0}, "
                f"{round(st.at_m[1]) + 0}) m (minima {h_min:g} m, {v_min:g} m)"
            )
            msg = self._log_message(None, st.t_s, text, fm.LogLevel.Warning)
            self._merge.add(m, _ns(st.t_s), self.events.log, msg)

    def write_verdict(self, verdict: Verdict) -> None:
        """The check violations as ``/events`` and the ``verdict`` record, after all the data
        (so a log cut anywhere before its end has no verdict). The violations are logged at the
        last message's log_time (each says its own time in its ``timestamp``)."""
        self._release(everything=True)
        at = max(self._merge.last_ns, EPOCH_NS)
        for c in verdict.checks:
            if c.applicable and not c.passed:
                t = c.t_s if c.t_s is not None and math.isfinite(c.t_s) else 0.0
                text = f"check {c.check} failed: {c.value:.4g} {c.unit} (limit {c.limit:.4g}); "
                msg = self._log_message(c.vehicle, t, text + c.detail, fm.LogLevel.Warning)
                self.events.log(msg, log_time=at)
        if self._wall_start is not None:
            start, t0 = self._wall_start
            self.writer.write_metadata(
                "wall",
                {
                    "start_utc": datetime.fromtimestamp(start, UTC).isoformat(timespec="seconds"),
                    "duration_s": f"{time.perf_counter() - t0:.3f}",
                    "host": socket.gethostname(),
                },
            )
        self.writer.write_metadata(
            "verdict", {"json": json.dumps(verdict_to_dict(verdict), allow_nan=False)}
        )

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._release(everything=True)
            self.writer.close()

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
