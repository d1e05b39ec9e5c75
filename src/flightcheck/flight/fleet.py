"""Every vehicle of a mission: one JSBSim per vehicle, in spawned worker processes.

``fly_mission`` flies every vehicle, in spawned worker processes when there is more than one, and
streams chunks to ``on_chunk`` in the parent: in process, about one simulated second each; from a
worker, whatever was flown in the last ``WORKER_CHUNK_WALL_S`` of wall time (many simulated
seconds at a few hundred times real time), sent as one contiguous (columns × samples) float64
array plus its events — a handful of queue messages per wall second, not one per simulated
second of 23 separately pickled arrays. Without ``on_chunk`` (and no progress bar) the workers
send nothing until their whole trace. A worker that dies is that vehicle's ``error`` run.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue as queue_mod
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from ..errors import InputError
from ..plan import MissionPlan
from ..scenario.model import Scenario
from ..trace import End, EndReason, Event, Trace
from .fdm import silence_jsbsim
from .vehicle import ChunkCallback, block_trace, empty_trace, fly_vehicle, fly_vehicle_blocks

WORKER_CHUNK_WALL_S = 0.25  # a worker sends its new samples at most this often (wall clock)


_STREAM: Any = None  # the worker's queue to the parent (set by the pool initializer)


def _init_worker(stream: Any) -> None:
    global _STREAM
    _STREAM = stream
    silence_jsbsim()


def _worker(scenario: Scenario, plan: MissionPlan, vehicle_id: str, stream: bool) -> Trace:
    def send(block: np.ndarray, events: tuple[Event, ...], end: End | None) -> None:
        _STREAM.put((vehicle_id, block, events, end))  # one array: one pickled buffer

    sink = send if stream else None
    return fly_vehicle_blocks(scenario, plan, vehicle_id, sink, WORKER_CHUNK_WALL_S)


def fly_mission(
    scenario: Scenario,
    plan: MissionPlan,
    *,
    on_chunk: ChunkCallback | None = None,
    processes: int | None = None,
    progress: bool = False,
) -> tuple[Trace, ...]:
    """Fly every vehicle of the plan; traces in plan order.

    With more than one vehicle (and ``processes`` ≠ 1) each vehicle flies in a spawned worker
    process that builds its own JSBSim. ``on_chunk(vehicle_id, chunk)`` runs in the calling
    process about once per simulated second per vehicle in process, about every
    ``WORKER_CHUNK_WALL_S`` of wall time per worker (with every sample flown since); a vehicle's
    last chunk carries its End.
    ``progress`` shows a tqdm bar of simulated seconds on stderr.
    """
    ids = [v.vehicle_id for v in plan.vehicles]
    bar = _progress_bar(plan) if progress else None

    def deliver(vehicle_id: str, chunk: Trace) -> None:
        if bar is not None and chunk.n_samples:
            bar.update(float(chunk.t_s[-1] - chunk.t_s[0]) + 1.0 / scenario.sim.trace_hz)
        if on_chunk is not None:
            on_chunk(vehicle_id, chunk)

    stream = on_chunk is not None or bar is not None
    n_proc = len(ids) if processes is None else max(1, processes)
    n_proc = (
        min(n_proc, len(ids), os.cpu_count() or 1) if processes is None else min(n_proc, len(ids))
    )
    try:
        if len(ids) <= 1 or n_proc <= 1:
            return tuple(
                fly_vehicle(scenario, plan, vid, on_chunk=deliver if stream else None)
                for vid in ids
            )
        return _fly_parallel(scenario, plan, ids, n_proc, deliver if stream else None)
    finally:
        if bar is not None:
            bar.close()


def _fly_parallel(
    scenario: Scenario,
    plan: MissionPlan,
    ids: Sequence[str],
    n_proc: int,
    deliver: ChunkCallback | None,
) -> tuple[Trace, ...]:
    ctx = mp.get_context("spawn")
    stream = ctx.Queue()
    with ProcessPoolExecutor(
        max_workers=n_proc, mp_context=ctx, initializer=_init_worker, initargs=(stream,)
    ) as pool:
        futures = [pool.submit(_worker, scenario, plan, vid, deliver is not None) for vid in ids]
        open_ids = set(ids) if deliver is not None else set()
        while open_ids:
            try:
                vid, block, events, end = stream.get(timeout=0.2)
            except queue_mod.Empty:
                failed = [f for f in futures if f.done() and f.exception() is not None]
                if failed:
                    break
                continue
            assert deliver is not None
            deliver(vid, block_trace(vid, block, events, end))
            if end is not None:
                open_ids.discard(vid)
        traces = tuple(trace_of_worker(f, vid) for f, vid in zip(futures, ids, strict=True))
    stream.close()
    return traces


def trace_of_worker(future: Any, vehicle_id: str) -> Trace:
    """A worker's trace; a worker that died (or raised) is that vehicle's ``error`` run."""
    try:
        trace: Trace = future.result()
    except InputError:
        raise
    except Exception as exc:
        end = End(EndReason.ERROR, 0.0, f"worker process failed: {type(exc).__name__}: {exc}")
        return empty_trace(vehicle_id, end, (Event(0.0, "end", f"error: {end.detail}"),))
    return trace


def _progress_bar(plan: MissionPlan) -> Any:
    from tqdm import tqdm

    total = sum(v.eta_s for v in plan.vehicles)
    return tqdm(
        total=round(total),
        unit="sim s",
        desc="flying",
        leave=False,
        bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}<{remaining}]",
    )
