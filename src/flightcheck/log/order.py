"""The run log's message order: what is written when, so that a log is a function of the run alone.

The vehicles of a mission are flown in worker processes (or one after another in process) and
their chunks reach the writer in whatever order and size the machine's speed gives. ``Merge``
holds each vehicle's messages and releases, in one sorted batch, every message that no vehicle
can still precede: those earlier than ``HOLD_S`` before the last sample of every vehicle still
flying (a chunk's events are never more than a control step older than its samples). A batch is
sorted by (log_time, vehicle, kind: state, fix, then events and ends in the order they came), a
total order of the run's messages, so the sequence written is the same however the run was
delivered. ``chunk_cuts`` says where the MCAP chunks end: after ``CHUNK_STATES`` state samples
or ``CHUNK_SIM_S`` of simulated time, whichever comes first, always between two different
log_times (chunks never overlap in time). Both depend on the messages only, never on the clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

HOLD_S = 1.0  # a message is written once every flying vehicle has delivered this far past it
CHUNK_STATES = 8192  # state samples per MCAP chunk (about 1 MB before compression) …
CHUNK_SIM_S = 60.0  # … or this much simulated time, whichever comes first
STATE, FIX, OTHER = 0, 1, 2  # message kinds, in their order at equal log_time and vehicle
_NEVER = np.iinfo(np.int64).max


@dataclass
class _Held:
    """One vehicle's messages not yet released."""

    state_ns: list[np.ndarray] = field(default_factory=list)
    state_bytes: list[bytes] = field(default_factory=list)
    fix_ns: list[np.ndarray] = field(default_factory=list)
    fix_rows: list[np.ndarray] = field(default_factory=list)  # (n, k) per fix
    other: list[tuple[int, Any, Any]] = field(default_factory=list)  # (ns, sink, message)
    reached_ns: int = -_NEVER  # log_time of its last sample delivered
    ended: bool = False


class Batch(NamedTuple):
    """Released messages in log order (rows): log_time, kind, vehicle rank and a reference into
    ``state_bytes`` (k-th payload of ``state_size`` bytes), ``fix_rows`` or ``other``."""

    log_ns: np.ndarray
    kind: np.ndarray
    vehicle: np.ndarray
    ref: np.ndarray
    state_bytes: bytes
    state_size: int
    fix_rows: np.ndarray
    other: list[tuple[Any, Any]]  # (sink, message)


class Merge:
    """Holds the messages of ``n_vehicles`` vehicles; ``release`` gives those ready, in order."""

    def __init__(self, n_vehicles: int, state_size: int, *, hold_s: float = HOLD_S) -> None:
        self.held = [_Held() for _ in range(n_vehicles)]
        self.state_size = state_size
        self.hold_ns = round(hold_s * 1e9)
        self.released_ns = -_NEVER  # every message before this has been released
        self.last_ns = -_NEVER  # log_time of the last message released
        self.late = 0  # messages that came after their time was released (written later)

    def _clamp(self, ns: int) -> int:
        if ns < self.released_ns:
            self.late += 1
            return max(ns, self.last_ns)
        return ns

    def add_samples(
        self, v: int, log_ns: np.ndarray, payloads: bytes, fix_at: np.ndarray, fix_rows: np.ndarray
    ) -> None:
        """Samples of vehicle ``v`` in time order (``state_size`` bytes each), and the map fixes
        among them (``fix_at``: sample indices; ``fix_rows``: one row of values each)."""
        if not len(log_ns):
            return
        h = self.held[v]
        log_ns = np.asarray(log_ns, np.int64)
        if int(log_ns[0]) < self.released_ns:  # not for a vehicle's own samples in time order
            self.late += int(np.count_nonzero(log_ns < self.released_ns))
            log_ns = np.maximum(log_ns, self.last_ns)
        h.state_ns.append(log_ns)
        h.state_bytes.append(payloads)
        if len(fix_at):
            h.fix_ns.append(log_ns[fix_at])
            h.fix_rows.append(fix_rows)
        h.reached_ns = max(h.reached_ns, int(log_ns[-1]))

    def reach(self, v: int, log_ns: int) -> None:
        """Vehicle ``v`` has delivered samples up to ``log_ns`` (their ``add_samples`` may come
        later, before the next ``release``)."""
        h = self.held[v]
        h.reached_ns = max(h.reached_ns, log_ns)

    def add(self, v: int, log_ns: int, sink: Any, message: Any) -> None:
        """One other message (an event, an end) of vehicle ``v``; kept in the order added."""
        self.held[v].other.append((self._clamp(log_ns), sink, message))

    def end(self, v: int) -> None:
        """Vehicle ``v`` sends nothing more: it no longer holds the others back."""
        self.held[v].ended = True

    def ready_ns(self) -> int:
        """Every message before this log_time may be released."""
        flying = [h.reached_ns - self.hold_ns for h in self.held if not h.ended]
        return min(flying) if flying else _NEVER

    def release(self, *, everything: bool = False) -> Batch | None:
        """The messages ready now (``everything``: all held), sorted; None when there are none."""
        upto = _NEVER if everything else self.ready_ns()
        if upto <= self.released_ns and not everything:
            return None
        parts_ns, parts_kind, parts_v, parts_ref = [], [], [], []
        state_parts: list[bytes] = []
        fix_parts: list[np.ndarray] = []
        other: list[tuple[Any, Any]] = []
        n_states = n_fixes = 0
        size = self.state_size
        for v, h in enumerate(self.held):
            ns, data = _take(h.state_ns, h.state_bytes, upto, size)
            if len(ns):
                parts_ns.append(ns)
                parts_kind.append(np.full(len(ns), STATE, np.int8))
                parts_v.append(np.full(len(ns), v, np.int32))
                parts_ref.append(n_states + np.arange(len(ns)))
                state_parts.append(data)
                n_states += len(ns)
            ns, rows = _take(h.fix_ns, h.fix_rows, upto, 0)
            if len(ns):
                parts_ns.append(ns)
                parts_kind.append(np.full(len(ns), FIX, np.int8))
                parts_v.append(np.full(len(ns), v, np.int32))
                parts_ref.append(n_fixes + np.arange(len(ns)))
                fix_parts.append(rows)
                n_fixes += len(ns)
            if any(m[0] < upto for m in h.other):
                now = [m for m in h.other if m[0] < upto]
                h.other = [m for m in h.other if m[0] >= upto]
                parts_ns.append(np.array([m[0] for m in now], np.int64))
                parts_kind.append(np.full(len(now), OTHER, np.int8))
                parts_v.append(np.full(len(now), v, np.int32))
                # in the order added: that orders a vehicle's other messages at equal log_time
                parts_ref.append(len(other) + np.arange(len(now)))
                other += [(m[1], m[2]) for m in now]
        self.released_ns = upto
        if not parts_ns:
            return None
        log_ns = np.concatenate(parts_ns)
        if not len(log_ns):
            return None
        kind, veh, ref = (np.concatenate(p) for p in (parts_kind, parts_v, parts_ref))
        order = np.lexsort((ref, kind, veh, log_ns))
        self.last_ns = max(self.last_ns, int(log_ns[order[-1]]))
        fixes = np.concatenate(fix_parts) if fix_parts else np.zeros((0, 4))
        return Batch(
            log_ns[order], kind[order], veh[order], ref[order], b"".join(state_parts), size,
            fixes, other,
        )  # fmt: skip


def _take(times: list[np.ndarray], data: list[Any], upto: int, size: int) -> tuple[np.ndarray, Any]:
    """Remove and return the leading items with a time before ``upto`` from pieces in time order
    (``times[k]`` with ``data[k]``: bytes of ``size`` per item, or an array of rows when
    ``size`` is 0); only the pieces that go, and the one split, are touched."""
    k = 0
    while k < len(times) and (not len(times[k]) or int(times[k][-1]) < upto):
        k += 1  # whole pieces
    split = 0
    if k < len(times):
        split = int(np.searchsorted(times[k], upto, side="left"))
    go_t, go_d = times[:k], data[:k]
    if split:
        cut = split * size if size else split
        go_t, go_d = [*go_t, times[k][:split]], [*go_d, data[k][:cut]]
        times[k], data[k] = times[k][split:], data[k][cut:]
    del times[:k], data[:k]
    if not go_t:
        return np.zeros(0, np.int64), (b"" if size else None)
    if size:
        return np.concatenate(go_t), b"".join(go_d)
    return np.concatenate(go_t), np.concatenate(go_d)


@dataclass
class ChunkState:
    """The MCAP chunk being filled: its state samples and first log_time (None: empty)."""

    states: int = 0
    start_ns: int | None = None


def chunk_cuts(
    log_ns: np.ndarray,
    is_state: np.ndarray,
    chunk: ChunkState,
    *,
    max_states: int = CHUNK_STATES,
    max_span_s: float = CHUNK_SIM_S,
) -> list[int]:
    """Indices (into the sorted ``log_ns`` of one batch) after which the chunk ends; ``chunk``
    is carried from batch to batch. A chunk ends after the message that brings it to
    ``max_states`` state samples or ``max_span_s`` of log time, once the messages of that log
    time are all in: the next batch starts later than this one ends, so its end is such a place
    too. The cuts depend on the sequence of messages alone, not on how it was batched."""
    span_ns = round(max_span_s * 1e9)
    cuts: list[int] = []
    n = len(log_ns)
    counted = np.cumsum(is_state, dtype=np.int64)
    pos = 0
    while pos < n:
        if chunk.start_ns is None:
            chunk.start_ns = int(log_ns[pos])
        before = int(counted[pos - 1]) if pos else 0
        states = chunk.states + counted[pos:] - before
        over = np.nonzero((states >= max_states) | (log_ns[pos:] - chunk.start_ns >= span_ns))[0]
        if not len(over):
            chunk.states += int(counted[-1]) - before
            break
        i = pos + int(over[0])
        last = int(np.searchsorted(log_ns, log_ns[i], side="right")) - 1
        cuts.append(last)
        pos = last + 1
        chunk.states, chunk.start_ns = 0, None
    return cuts
