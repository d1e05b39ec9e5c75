"""The MCAP run log: exact round trip, outside readers (mcap, rerun), size, truncation, SIGKILL."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.records import Channel as McapChannel
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader

from _runs import flown
from conftest import SCENARIOS_DIR
from flightcheck.cli import main
from flightcheck.log.reader import LogError, read_run
from flightcheck.log.scan import scan
from flightcheck.log.schema import (
    EPOCH_NS,
    as_logged,
    decode_states,
    encode_states,
    message_class,
    state_size,
)
from flightcheck.plan import plan_to_dict
from flightcheck.scenario.airframes import vehicle_airframe
from flightcheck.trace import Trace
from flightcheck.verdict import verdict_to_dict

pytestmark = pytest.mark.slow  # flies JSBSim (each scenario once per session, see _runs.py)

TWO = SCENARIOS_DIR / "loiter-rendezvous.toml"  # two vehicles, rendezvous: parallel workers
SIX = SCENARIOS_DIR / "paper-fig15.toml"  # six vehicles
LONG = SCENARIOS_DIR / "wall.toml"  # one vehicle, about 500 s
RERUN = Path(sys.executable).with_name("rerun")


def test_round_trip_is_exact() -> None:
    run = flown(TWO)
    assert run.log_path is not None
    log = read_run(run.log_path)
    assert not log.truncated
    assert log.scenario_toml.encode() == TWO.read_bytes()
    assert log.scenario.name == run.scenario.name and log.scenario.vehicles == run.scenario.vehicles
    assert log.plan == run.plan
    assert log.verdict is not None and verdict_to_dict(log.verdict) == verdict_to_dict(run.verdict)
    assert [t.vehicle_id for t in log.traces] == [t.vehicle_id for t in run.traces]
    for got, want in zip(log.traces, run.traces, strict=True):
        for c in Trace.column_names():
            np.testing.assert_array_equal(getattr(got, c), getattr(want, c), err_msg=c)
        assert got.events == want.events and got.end == want.end
    for v in run.scenario.vehicles:
        assert log.airframes[v.id] == vehicle_airframe(run.scenario, v)
    meta = log.metadata
    assert meta["scenario"] == run.scenario.name and meta["jsbsim_version"] != "unknown"
    import hashlib

    assert meta["scenario_sha256"] == hashlib.sha256(TWO.read_bytes()).hexdigest()


def test_opens_with_the_python_mcap_reader() -> None:
    run = flown(TWO)
    assert run.log_path is not None
    with open(run.log_path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
        assert topics["/uav1/fix"] == "foxglove.LocationFix"
        assert topics["/uav2/state"] == "flightcheck.VehicleState"
        assert topics["/scenario/zones"] == "foxglove.GeoJSON"
        assert topics["/events"] == "foxglove.Log"
        names = {a.name for a in reader.iter_attachments()}
        assert names == {"scenario.toml", "plan.json"}
        plan_att = next(a for a in reader.iter_attachments() if a.name == "plan.json")
        assert json.loads(plan_att.data) == json.loads(json.dumps(plan_to_dict(run.plan)))
        # decode the state with google.protobuf from the schema stored in the file
        schema, _, msg = next(iter(reader.iter_messages(topics=["/uav2/state"])))
        fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
        pool = descriptor_pool.DescriptorPool()
        for f in fds.file:
            pool.Add(f)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
        state = cls.FromString(msg.data)
        tr = run.traces[1]
        assert state.t_s == tr.t_s[0] and state.east_m == pytest.approx(tr.east_m[0])
        assert msg.log_time == EPOCH_NS + round(tr.t_s[0] * 1e9)
        n_state = sum(1 for _ in reader.iter_messages(topics=["/uav2/state"]))
        assert n_state == tr.n_samples


@pytest.mark.skipif(not RERUN.exists(), reason="rerun CLI not installed")
def test_rerun_reads_the_location_fixes(tmp_path: Path) -> None:
    run = flown(TWO)
    assert run.log_path is not None
    info = subprocess.run(
        [RERUN, "mcap", "info", run.log_path], capture_output=True, text=True, check=True
    ).stdout
    fix_lines = [ln for ln in info.splitlines() if "/fix" in ln]
    assert len(fix_lines) == 2 and all("foxglove.LocationFix" in ln for ln in fix_lines)
    rrd = tmp_path / "run.rrd"
    subprocess.run(
        [RERUN, "mcap", "convert", run.log_path, "-o", rrd], capture_output=True, check=True
    )
    printed = subprocess.run(
        [RERUN, "rrd", "print", rrd], capture_output=True, text=True, check=True
    ).stdout
    for vid in ("uav1", "uav2"):  # decoded into Rerun's map archetype, not raw bytes
        rows = [ln for ln in printed.splitlines() if f"/{vid}/fix" in ln and "GeoPoints" in ln]
        assert rows, f"/{vid}/fix not decoded as GeoPoints"


@pytest.mark.parametrize("fraction", [1.0, 0.6])
def test_scan_agrees_with_the_mcap_package(fraction: float, tmp_path: Path) -> None:
    """The fast linear scan keeps exactly the messages the mcap package's StreamReader reads."""
    run = flown(TWO)
    assert run.log_path is not None
    path = tmp_path / "log.mcap"
    data = Path(run.log_path).read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])
    found = scan(str(path), ("flightcheck.VehicleState",))
    mine = {found.channels[c].topic: p for c, p in found.messages.items()}
    theirs: dict[str, list[bytes]] = {t: [] for t in mine}
    channels: dict[int, str] = {}
    try:
        for rec in StreamReader(str(path), validate_crcs=True).records:
            if isinstance(rec, McapChannel):
                channels[rec.id] = rec.topic
            elif isinstance(rec, McapMessage) and channels.get(rec.channel_id) in theirs:
                theirs[channels[rec.channel_id]].append(rec.data)
    except Exception:  # the library stops at the cut with an error; what it read stands
        assert fraction < 1.0
    assert mine == theirs and found.clean == (fraction == 1.0)
    assert sum(map(len, mine.values())) > 0


def test_bytes_per_state_sample() -> None:
    run = flown(SIX)
    assert run.log_path is not None
    n = sum(t.n_samples for t in run.traces)
    per_sample = os.path.getsize(run.log_path) / n
    assert per_sample <= 120.0, f"{per_sample:.1f} B per state sample"


def test_fixed_layout_is_protobuf_and_falls_back() -> None:
    run = flown(TWO)
    tr = run.traces[0]
    data, size = encode_states(tr)
    assert size == state_size() and len(data) == size * tr.n_samples
    cls = message_class("flightcheck.VehicleState")
    k = tr.n_samples // 2
    m = cls.FromString(data[k * size : (k + 1) * size])
    logged = as_logged(tr)
    for c in Trace.column_names():
        assert getattr(m, c) == getattr(logged, c)[k], c
    # another writer's encoding (fields left out, reordered) decodes through google.protobuf
    other = cls(t_s=1.5, bank_rad=0.25, east_m=10.0).SerializeToString()
    cols = decode_states([other])
    assert cols["t_s"][0] == 1.5 and cols["bank_rad"][0] == 0.25 and cols["east_m"][0] == 10.0
    assert np.isnan(cols["north_m"][0])


@pytest.mark.parametrize("fraction", [0.5, 0.9])
def test_cut_log_reviews_as_truncated(
    fraction: float, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = flown(LONG)
    assert run.log_path is not None
    data = Path(run.log_path).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    log = read_run(cut)
    assert log.truncated and log.verdict is None
    (tr,) = log.traces
    full = run.traces[0]
    assert 0 < tr.n_samples < full.n_samples
    np.testing.assert_array_equal(tr.east_m, full.east_m[: tr.n_samples])  # an exact prefix
    capsys.readouterr()
    assert main(["review", str(cut)]) == 1
    out = capsys.readouterr().out
    assert sum("truncated" in ln for ln in out.splitlines()) == 1


# The run under test finishes a chunk, says so on stdout and waits to be killed: the kill comes
# after a flush the test has seen, however fast or slow the machine (no poll, no guess).
_KILL_AFTER_FLUSH = """
import sys, time
from flightcheck.log import writer
finish = writer.RunLogWriter.flush
def flush(self):
    finish(self)
    if self.n_state_samples:
        print("flushed", self.n_state_samples, flush=True)
        time.sleep(3600)
writer.RunLogWriter.flush = flush
from flightcheck.cli import main
main(["fly", sys.argv[1], "-o", sys.argv[2]])
"""


def test_killed_writer_leaves_a_reviewable_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log_path = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-c", _KILL_AFTER_FLUSH, str(LONG), str(log_path)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        said = next((ln.split() for ln in proc.stdout if ln.startswith("flushed")), None)
        assert said, f"the run ended without flushing a chunk (exit {proc.poll()})"
        assert proc.poll() is None  # it is waiting in its flush
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=60)
        if proc.stdout is not None:
            proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    flushed = int(said[1])
    log = read_run(log_path)
    assert log.truncated and log.verdict is None
    (tr,) = log.traces
    assert tr.n_samples == flushed > 0  # exactly what was flushed before the kill
    full = flown(LONG).traces[0]
    np.testing.assert_array_equal(tr.east_m, full.east_m[:flushed])  # an exact prefix
    capsys.readouterr()
    assert main(["review", str(log_path)]) == 1
    assert "truncated" in capsys.readouterr().out


def test_not_a_flightcheck_log_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("hello\n")
    assert main(["review", str(text)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {text}: not an MCAP file"]
    from mcap.writer import Writer

    other = tmp_path / "other.mcap"
    with open(other, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema(name="x", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/x", message_encoding="json", schema_id=sid)
        w.add_message(cid, log_time=1, data=b"{}", publish_time=1)
        w.finish()
    with pytest.raises(LogError):
        read_run(other)
    assert main(["review", str(other)]) == 2
    assert "not a flightcheck run log" in capsys.readouterr().err
    # several logs: one row each, the bad one reported, exit 2 overall
    run = flown(TWO)
    assert run.log_path is not None
    copy = tmp_path / "copy.mcap"
    shutil.copy(run.log_path, copy)
    assert main(["review", run.log_path, str(copy), str(other)]) == 2
    captured = capsys.readouterr()
    rows = [ln for ln in captured.out.splitlines() if "loiter-rendezvous" in ln]
    assert len(rows) == 2 and "not a flightcheck run log" in captured.err
