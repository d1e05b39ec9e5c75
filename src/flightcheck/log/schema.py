"""The run log's format: its clock, record names and its own protobuf schemas, built at run time
(no protoc): ``flightcheck.VehicleState``, ``flightcheck.VehicleEvent``, ``flightcheck.VehicleEnd``
and ``flightcheck.Separation`` (the closest pair of the mission, one message per second).

Every message's ``log_time`` is ``EPOCH_NS`` + simulated time.

``VehicleState`` has one field per ``Trace`` column, in column order (field number = position + 1),
proto2 ``optional`` so every field is always on the wire: a message is then a fixed layout of
tag + value pairs, which numpy encodes and decodes for a whole chunk at once (a log holds millions
of samples). Any other valid encoding of the message (fields missing or reordered, as another
writer may produce) is decoded with google.protobuf instead. Columns in ``DOUBLE_COLUMNS`` are
``double``; the rest are ``float`` (32-bit: 1e-7 relative, millimetres at 100 km, microradians),
which keeps a sample within the size budget. ``as_logged`` rounds a trace to exactly what the log
stores, so a verdict computed before writing equals the one ``review`` computes from the file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from ..trace import TRACE_COLUMNS, End, EndReason, Event, FloatArray, Trace

if TYPE_CHECKING:
    from .separation_stream import SecondMinimum

RUN_FORMAT = "flightcheck.run/1"  # the ``run`` metadata record's format
EPOCH_NS = 946_684_800 * 10**9  # 2000-01-01T00:00:00Z: log_time = EPOCH_NS + simulated time
SCENARIO_ATTACHMENT = "scenario.toml"
PLAN_ATTACHMENT = "plan.json"
PACKAGE = "flightcheck"
STATE_TYPE = "flightcheck.VehicleState"
EVENT_TYPE = "flightcheck.VehicleEvent"
END_TYPE = "flightcheck.VehicleEnd"
SEPARATION_TYPE = "flightcheck.Separation"
SEPARATION_TOPIC = "/mission/separation"
DOUBLE_COLUMNS = frozenset({"t_s", "lat_deg", "lon_deg"})
# Explicit mantissa bits each column keeps (float: 23, double: 52 = everything). Fewer bits are
# fewer bytes of noise for the compressor. 15 bits: 3e-5 relative (bank, rates, speeds, commands,
# clearances); positions keep the full float (mm at 100 km); lat/lon keep 36 bits (0.05 mm).
_FULL = {"t_s": 52, "east_m": 23, "north_m": 23, "alt_m": 23, "lat_deg": 36, "lon_deg": 36}

_F = descriptor_pb2.FieldDescriptorProto
# Separation: per second of flight, the closest pair within the vertical minimum ("near_*", left
# out when there is none) and the closest pair of all ("any_*"), with the minima they are held to
SEPARATION_FIELDS = (
    ("t_s", _F.TYPE_DOUBLE),
    ("near_a", _F.TYPE_STRING),
    ("near_b", _F.TYPE_STRING),
    ("near_horizontal_m", _F.TYPE_DOUBLE),
    ("near_vertical_m", _F.TYPE_DOUBLE),
    ("any_a", _F.TYPE_STRING),
    ("any_b", _F.TYPE_STRING),
    ("any_horizontal_m", _F.TYPE_DOUBLE),
    ("any_vertical_m", _F.TYPE_DOUBLE),
    ("min_separation_m", _F.TYPE_DOUBLE),
    ("min_vertical_separation_m", _F.TYPE_DOUBLE),
    ("lost", _F.TYPE_BOOL),  # a loss of separation in this second
)


@cache
def _file() -> descriptor_pb2.FileDescriptorProto:
    fdp = descriptor_pb2.FileDescriptorProto(
        name="flightcheck/run_log.proto", package=PACKAGE, syntax="proto2"
    )
    state = fdp.message_type.add(name="VehicleState")
    for i, col in enumerate(TRACE_COLUMNS, start=1):
        kind = _F.TYPE_DOUBLE if col in DOUBLE_COLUMNS else _F.TYPE_FLOAT
        state.field.add(name=col, number=i, type=kind, label=_F.LABEL_OPTIONAL)
    event = fdp.message_type.add(name="VehicleEvent")
    event.field.add(name="t_s", number=1, type=_F.TYPE_DOUBLE, label=_F.LABEL_OPTIONAL)
    event.field.add(name="kind", number=2, type=_F.TYPE_STRING, label=_F.LABEL_OPTIONAL)
    event.field.add(name="detail", number=3, type=_F.TYPE_STRING, label=_F.LABEL_OPTIONAL)
    end = fdp.message_type.add(name="VehicleEnd")
    end.field.add(name="t_s", number=1, type=_F.TYPE_DOUBLE, label=_F.LABEL_OPTIONAL)
    end.field.add(name="reason", number=2, type=_F.TYPE_STRING, label=_F.LABEL_OPTIONAL)
    end.field.add(name="detail", number=3, type=_F.TYPE_STRING, label=_F.LABEL_OPTIONAL)
    sep = fdp.message_type.add(name="Separation")
    for i, (name, kind) in enumerate(SEPARATION_FIELDS, start=1):
        sep.field.add(name=name, number=i, type=kind, label=_F.LABEL_OPTIONAL)
    return fdp


@cache
def schema_bytes() -> bytes:
    """The FileDescriptorSet every custom channel registers as its schema."""
    return descriptor_pb2.FileDescriptorSet(file=[_file()]).SerializeToString()


@cache
def message_class(type_name: str) -> Any:
    pool = descriptor_pool.DescriptorPool()
    pool.Add(_file())
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(type_name))


def _varint(v: int) -> bytes:
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        out.append(b | (0x80 if v else 0))
        if not v:
            return bytes(out)


@cache
def _layout() -> tuple[np.dtype[Any], dict[str, bytes]]:
    """The numpy record of one fixed-layout VehicleState, and each field's tag bytes."""
    spec: list[tuple[str, str]] = []
    tags: dict[str, bytes] = {}
    for i, col in enumerate(TRACE_COLUMNS, start=1):
        wire = 1 if col in DOUBLE_COLUMNS else 5  # 64-bit / 32-bit wire types
        tag = _varint((i << 3) | wire)
        tags[col] = tag
        spec.append((f"_tag{i}", f"V{len(tag)}"))
        spec.append((col, "<f8" if col in DOUBLE_COLUMNS else "<f4"))
    return np.dtype(spec), tags


def state_size() -> int:
    return _layout()[0].itemsize


def encode_states(trace: Trace) -> tuple[bytes, int]:
    """All samples of ``trace`` as back-to-back VehicleState messages, and the size of each."""
    dtype, tags = _layout()
    arr = np.empty(trace.n_samples, dtype)
    for i, col in enumerate(TRACE_COLUMNS, start=1):
        arr[f"_tag{i}"] = np.void(tags[col])
        arr[col] = stored(col, getattr(trace, col))
    return arr.tobytes(), dtype.itemsize


def mantissa_bits(col: str) -> int:
    return _FULL.get(col, 15)


def stored(col: str, values: FloatArray) -> np.ndarray:
    """``values`` as the log stores them: the column's type, rounded to its mantissa bits."""
    double = col in DOUBLE_COLUMNS
    out = np.asarray(values, dtype=np.float64 if double else np.float32).copy()
    drop = (52 if double else 23) - mantissa_bits(col)
    if drop > 0:
        bits = out.view(np.uint64 if double else np.uint32)
        one = np.uint64(1) if double else np.uint32(1)
        half = one << np.uint64(drop - 1) if double else one << np.uint32(drop - 1)
        mask = ~((half << one) - one)
        finite = np.isfinite(out)
        bits[finite] = (bits[finite] + half) & mask  # round to nearest (a carry is exact)
    return out


def decode_states(payloads: Sequence[bytes]) -> dict[str, FloatArray]:
    """VehicleState messages → float64 columns, sorted by time (stable)."""
    dtype, tags = _layout()
    size = dtype.itemsize
    arr = None
    if payloads and all(len(p) == size for p in payloads):
        arr = np.frombuffer(b"".join(payloads), dtype)
        for i, col in enumerate(TRACE_COLUMNS, start=1):
            if not np.all(arr[f"_tag{i}"] == np.void(tags[col])):
                arr = None
                break
    if arr is not None:
        cols = {c: arr[c].astype(np.float64) for c in TRACE_COLUMNS}
    else:
        cols = _decode_slow(payloads)
    order = np.argsort(cols["t_s"], kind="stable")
    if not np.all(order == np.arange(order.shape[0])):
        cols = {c: v[order] for c, v in cols.items()}
    return cols


def _decode_slow(payloads: Sequence[bytes]) -> dict[str, FloatArray]:
    cls = message_class(STATE_TYPE)
    cols = {c: np.full(len(payloads), np.nan) for c in TRACE_COLUMNS}
    msg = cls()
    for k, p in enumerate(payloads):
        msg.ParseFromString(p)
        for c in TRACE_COLUMNS:
            if msg.HasField(c):
                cols[c][k] = getattr(msg, c)
    return cols


def as_logged(trace: Trace) -> Trace:
    """``trace`` with every column rounded to the precision the log stores it at."""
    cols = {c: stored(c, getattr(trace, c)).astype(np.float64) for c in TRACE_COLUMNS}
    return Trace(vehicle_id=trace.vehicle_id, **cols, events=trace.events, end=trace.end)


def encode_event(ev: Event) -> bytes:
    out: bytes = message_class(EVENT_TYPE)(
        t_s=ev.t_s, kind=ev.kind, detail=ev.detail
    ).SerializeToString()
    return out


def decode_event(data: bytes) -> Event:
    m = message_class(EVENT_TYPE).FromString(data)
    return Event(t_s=float(m.t_s), kind=str(m.kind), detail=str(m.detail))


def encode_end(end: End) -> bytes:
    out: bytes = message_class(END_TYPE)(
        t_s=end.t_s, reason=str(end.reason), detail=end.detail
    ).SerializeToString()
    return out


def decode_end(data: bytes) -> End:
    m = message_class(END_TYPE).FromString(data)
    return End(reason=EndReason(m.reason), t_s=float(m.t_s), detail=str(m.detail))


def encode_second(sec: SecondMinimum, min_separation_m: float, min_vertical_m: float) -> bytes:
    """One ``Separation`` message: a second of the mission's separation (``separation_stream``)."""
    msg = message_class(SEPARATION_TYPE)(
        t_s=sec.t_s, min_separation_m=min_separation_m, min_vertical_separation_m=min_vertical_m
    )
    msg.lost = False
    if math.isfinite(sec.near_horizontal_m):
        msg.near_a, msg.near_b = sec.near_a, sec.near_b
        msg.near_horizontal_m, msg.near_vertical_m = sec.near_horizontal_m, sec.near_vertical_m
        msg.lost = sec.near_horizontal_m <= min_separation_m
    if math.isfinite(sec.any_horizontal_m):
        msg.any_a, msg.any_b = sec.any_a, sec.any_b
        msg.any_horizontal_m, msg.any_vertical_m = sec.any_horizontal_m, sec.any_vertical_m
    out: bytes = msg.SerializeToString()
    return out


def decode_separation(data: bytes) -> dict[str, Any]:
    """One ``Separation`` message as a dict of the fields it carries."""
    m = message_class(SEPARATION_TYPE).FromString(data)
    return {name: getattr(m, name) for name, _ in SEPARATION_FIELDS if m.HasField(name)}
