"""Reproducible run logs: the same run gives the same bytes, in log_time order, cut anywhere.

- the writer's output is a function of the run alone: the same traces delivered in any chunking
  and any interleaving of the vehicles (a fast or a slow machine, workers or in process) give
  the same file, and a real turbulent two-vehicle mission flown in workers and again in process
  gives the same sha256;
- every chunk's messages are in log_time order and chunks do not overlap; nothing of the wall
  clock is in the file;
- a log cut at any byte has each vehicle's map track (``LocationFix``) up to within 1 s of its
  last state, and ``review`` calls it truncated.
"""

from __future__ import annotations

import hashlib
import itertools
import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.records import Attachment, Chunk, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk

from _runs import flown
from conftest import SCENARIOS_DIR
from flightcheck.cli import main
from flightcheck.log.order import FIX, STATE, ChunkState, Merge, chunk_cuts
from flightcheck.log.scan import Scan, scan
from flightcheck.log.schema import EPOCH_NS, STATE_TYPE, decode_states
from flightcheck.log.writer import RunLogWriter
from flightcheck.run import RunResult, run_scenario
from flightcheck.trace import Event, Trace

pytestmark = pytest.mark.slow  # flies JSBSim (shared runs, see _runs.py)

TWO = SCENARIOS_DIR / "loiter-rendezvous.toml"
SIX = SCENARIOS_DIR / "paper-fig15.toml"
TURBULENT = SCENARIOS_DIR / "fail-rendezvous-tight.toml"  # two vehicles, light turbulence
FIX_TYPE = "foxglove.LocationFix"


def _sha(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --------------------------------------------------------------------------------------------
# the order itself (no flight)


def test_merge_holds_a_vehicle_until_every_flying_one_is_past() -> None:
    m = Merge(2, state_size=1, hold_s=1.0)
    s = 10**9
    fix = np.array([[1.0, 2.0, 3.0, 4.0]])
    for a, b in ((0, 3), (3, 4), (4, 10)):  # in pieces, a map fix at 1 s
        at = np.array([1 - a]) if a <= 1 < b else np.zeros(0, int)
        rows = fix if len(at) else np.zeros((0, 4))
        m.add_samples(0, np.arange(a * s, b * s, s), b"a" * (b - a), at, rows)
    assert m.release() is None  # vehicle 1 has not delivered anything: nothing can go
    m.add_samples(1, np.arange(0, 4 * s, s), b"b" * 4, np.zeros(0, int), np.zeros((0, 4)))
    batch = m.release()  # both are past 2 s (3 s − the 1 s hold)
    assert batch is not None and batch.log_ns.tolist() == [0, 0, s, s, s]
    assert batch.vehicle.tolist() == [0, 1, 0, 0, 1]
    assert batch.kind.tolist() == [STATE, STATE, STATE, FIX, STATE]  # state, then its fix
    states = [r for r, k in zip(batch.ref.tolist(), batch.kind.tolist(), strict=True) if k == STATE]
    assert bytes(batch.state_bytes[r] for r in states) == b"abab"
    assert batch.fix_rows.tolist() == fix.tolist()
    m.add(1, 3 * s, "sink", "late-but-in-hold")  # within the hold: not late
    m.end(1)
    rest = m.release(everything=True)
    assert rest is not None and m.late == 0
    after = [2 * s, 2 * s, 3 * s, 3 * s, 3 * s, *(k * s for k in range(4, 10))]
    assert rest.log_ns.tolist() == after
    assert rest.other == [("sink", "late-but-in-hold")]
    m.add(0, 0, "sink", "after the fact")  # an end reported after everything went out
    assert m.late == 1 and m.release(everything=True) is not None


def test_chunk_cuts_fall_between_log_times_and_do_not_depend_on_batching() -> None:
    rng = np.random.default_rng(3)
    log_ns = np.sort(rng.integers(0, 300 * 10**9, 5000))
    log_ns[100:110] = log_ns[100]  # a run of equal log times
    is_state = rng.random(5000) < 0.8
    whole = ChunkState()
    cuts = chunk_cuts(log_ns, is_state, whole, max_states=700, max_span_s=40.0)
    assert cuts and all(log_ns[c] < log_ns[c + 1] for c in cuts if c + 1 < len(log_ns))
    for _ in range(5):  # the same sequence in random batches (split between log times)
        splits = sorted(rng.choice(np.nonzero(np.diff(log_ns))[0] + 1, 20, replace=False))
        state, got = ChunkState(), []
        for a, b in zip([0, *splits], [*splits, len(log_ns)], strict=True):
            got += [a + c for c in chunk_cuts(log_ns[a:b], is_state[a:b], state,
                                              max_states=700, max_span_s=40.0)]  # fmt: skip
        assert [c for c in got if c != len(log_ns) - 1] == [c for c in cuts if c != len(log_ns) - 1]


# --------------------------------------------------------------------------------------------
# the writer: the same traces in any delivery give the same bytes


def _pieces(tr: Trace, rng: random.Random) -> list[Trace]:
    """``tr`` cut into chunks of random size, each event in the chunk that reaches its time."""
    n = tr.n_samples
    cuts = sorted(rng.sample(range(1, n), rng.randint(1, min(40, n - 1)))) if n > 2 else []
    bounds = list(zip([0, *cuts], [*cuts, n], strict=True))
    ends = [tr.t_s[b - 1] for _, b in bounds]
    events: list[list[Event]] = [[] for _ in bounds]
    for ev in tr.events:
        k = next((i for i, t in enumerate(ends) if t >= ev.t_s), len(bounds) - 1)
        events[k].append(ev)
    out = []
    for i, (a, b) in enumerate(bounds):
        cols: dict[str, Any] = {c: tr.column(c)[a:b] for c in tr.column_names()}
        if i == len(bounds) - 1:
            cols["end"] = tr.end
        out.append(Trace(vehicle_id=tr.vehicle_id, events=tuple(events[i]), **cols))
    return out


def _write(run: RunResult, path: Path, order: list[Trace]) -> RunLogWriter:
    toml = Path(run.scenario.source_path).read_bytes()
    with RunLogWriter(path, scenario=run.scenario, scenario_toml=toml, plan=run.plan) as w:
        for piece in order:
            w.write_chunk(piece.vehicle_id, piece)
        w.write_verdict(run.verdict)
    return w


@pytest.mark.parametrize("scenario", [TWO, SIX], ids=["two", "six"])
def test_any_delivery_of_the_same_run_gives_the_same_bytes(scenario: Path, tmp_path: Path) -> None:
    run = flown(scenario)
    files = []
    for seed in range(4):
        rng = random.Random(seed)
        queues = [_pieces(tr, rng) for tr in run.traces]
        order: list[Trace] = []
        if seed == 0:  # one vehicle after another: in process
            order = [p for q in queues for p in q]
        else:  # workers at different speeds: any interleaving that keeps each vehicle's order
            while any(queues):
                q = rng.choice([q for q in queues if q])
                order.append(q.pop(0))
        path = tmp_path / f"{seed}.mcap"
        w = _write(run, path, order)
        assert w.late_messages == 0 and w.n_state_samples == sum(t.n_samples for t in run.traces)
        files.append(_sha(path))
    assert len(set(files)) == 1


def test_a_turbulent_mission_gives_the_same_bytes_in_workers_and_in_process(
    tmp_path: Path,
) -> None:
    """Flown twice — in worker processes (the shared run) and again one vehicle after another in
    this process — the same scenario and seed give the same log, byte for byte."""
    first = flown(TURBULENT)
    assert first.scenario.wind.turbulence != "none" and len(first.traces) == 2
    assert first.log_path is not None
    again = run_scenario(first.scenario, log_path=tmp_path / "again.mcap", processes=1)
    assert again.log_path is not None
    assert _sha(again.log_path) == _sha(first.log_path)


# --------------------------------------------------------------------------------------------
# what is in the file


@pytest.mark.parametrize("scenario", [TWO, SIX, TURBULENT], ids=["two", "six", "turbulent"])
def test_chunks_are_in_log_time_order_and_do_not_overlap(scenario: Path) -> None:
    run = flown(scenario)
    assert run.log_path is not None
    spans = []
    for rec in StreamReader(run.log_path, emit_chunks=True, validate_crcs=True).records:
        if isinstance(rec, Chunk):
            times = [r.log_time for r in breakup_chunk(rec, True) if isinstance(r, Message)]
            assert times == sorted(times)
            assert (times[0], times[-1]) == (rec.message_start_time, rec.message_end_time)
            spans.append((rec.message_start_time, rec.message_end_time))
        elif isinstance(rec, Metadata):
            assert not any("wall" in k or "utc" in k or "host" in k for k in rec.metadata)
        elif isinstance(rec, Attachment):
            assert rec.create_time == EPOCH_NS and rec.log_time == EPOCH_NS
    assert len(spans) >= 2
    assert all(a[1] < b[0] for a, b in itertools.pairwise(spans))  # strictly one after another


def test_wall_clock_only_when_asked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "run.mcap"
    scenario = str(SCENARIOS_DIR / "direct-line.toml")
    assert main(["fly", scenario, "-o", str(log), "--wall-clock"]) == 0
    capsys.readouterr()
    meta = scan(str(log), ()).metadata
    assert set(meta["wall"]) == {"start_utc", "duration_s", "host"}
    assert "wall" not in scan(str(flown(TWO).log_path), ()).metadata


# --------------------------------------------------------------------------------------------
# a cut log keeps its map


def _fix_times(found: Scan) -> dict[str, list[float]]:
    """Each vehicle's LocationFix times (s), decoded with the schema stored in the file."""
    out: dict[str, list[float]] = {}
    for cid, payloads in found.messages.items():
        ch = found.channels[cid]
        schema = found.schemas[ch.schema_id]
        if schema.name != FIX_TYPE:
            continue
        pool = descriptor_pool.DescriptorPool()
        for f in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            pool.Add(f)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(FIX_TYPE))
        stamps = [cls.FromString(p).timestamp for p in payloads]
        t0 = EPOCH_NS // 10**9
        out[ch.topic.split("/")[1]] = [ts.seconds - t0 + ts.nanos * 1e-9 for ts in stamps]
    return out


def test_a_log_cut_anywhere_keeps_each_vehicles_map_track(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = flown(SIX)
    assert run.log_path is not None
    data = Path(run.log_path).read_bytes()
    rng = np.random.default_rng(14)
    offsets = sorted({*np.linspace(0.02, 0.99, 25).tolist(), *rng.uniform(0.02, 0.99, 15).tolist()})
    cut = tmp_path / "cut.mcap"
    seen_states = 0
    for k, frac in enumerate(offsets):
        cut.write_bytes(data[: int(len(data) * frac)])
        found = scan(str(cut), (STATE_TYPE, FIX_TYPE))
        fixes = _fix_times(found)
        for cid, payloads in found.messages.items():
            ch = found.channels[cid]
            if found.schemas[ch.schema_id].name != STATE_TYPE or not payloads:
                continue
            vid = ch.topic.split("/")[1]
            last_state = float(decode_states(payloads)["t_s"][-1])
            seen_states += 1
            assert fixes.get(vid), f"{frac:.3f}: {vid} has states but no map track"
            assert max(fixes[vid]) >= last_state - 1.0, (frac, vid, last_state, max(fixes[vid]))
        if k % 10 == 5:  # and review calls it truncated
            assert main(["review", str(cut)]) == 1
            assert "truncated" in capsys.readouterr().out
    assert seen_states > 6 * len(offsets) // 2  # most cuts hold data of every vehicle
