"""A linear scan of an MCAP file that keeps what a run log needs and survives a cut anywhere.

``review`` reads logs of hundreds of thousands of messages, and logs that a killed run left
without a summary. The mcap package's ``StreamReader`` reads such files too, but it parses every
message-index record and every field through small stream reads (about 4× slower on a run log).
This scan walks the records in file order, skips the index and summary records unparsed, and
parses only messages of the wanted schemas in the hot loop. The rare records (schema, channel,
metadata, attachment, chunk header) are parsed with the mcap package's own record classes, and
chunks are decompressed and CRC-checked by its helper. It stops at the first record that is cut
short or does not check out; everything before it stands.
"""

from __future__ import annotations

import struct
from collections.abc import Collection
from dataclasses import dataclass, field
from io import BytesIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Metadata, Schema
from mcap.stream_reader import get_chunk_data_stream

MAGIC = b"\x89MCAP0\r\n"
_HEAD = struct.Struct("<BQ")  # opcode, record length
_MSG_CHANNEL = struct.Struct("<H")
_MSG_HEADER = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


class NotMcap(ValueError):
    """The file does not start with the MCAP magic."""


class _Cut(Exception):
    """A record runs past the end of its buffer or does not check out."""


@dataclass
class Scan:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: dict[int, list[bytes]] = field(default_factory=dict)  # channel id → payloads
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    clean: bool = False  # the footer and the closing magic were read


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(BytesIO(body))


class _Scanner:
    def __init__(self, keep_schemas: Collection[str]) -> None:
        self.keep = frozenset(keep_schemas)
        self.out = Scan()

    def records(self, buf: bytes, pos: int, *, top: bool) -> None:
        n = len(buf)
        messages = self.out.messages
        while pos < n:
            if pos + 9 > n:
                raise _Cut
            op, length = _HEAD.unpack_from(buf, pos)
            body, end = pos + 9, pos + 9 + length
            if end > n:
                raise _Cut
            if op == Opcode.MESSAGE:
                (cid,) = _MSG_CHANNEL.unpack_from(buf, body)
                kept = messages.get(cid)
                if kept is not None:
                    kept.append(buf[body + _MSG_HEADER : end])
            elif op == Opcode.FOOTER and top:
                if buf[end : end + 8] == MAGIC:
                    self.out.clean = True
                return
            else:
                self.other(op, buf[body:end])
            pos = end

    def other(self, op: int, body: bytes) -> None:
        out = self.out
        try:
            if op == Opcode.CHUNK:
                chunk = Chunk.read(_stream(body))
                stream, size = get_chunk_data_stream(chunk, validate_crc=True)
                self.records(stream.read(size), 0, top=False)
            elif op == Opcode.SCHEMA:
                schema = Schema.read(_stream(body))
                out.schemas[schema.id] = schema
            elif op == Opcode.CHANNEL:
                channel = Channel.read(_stream(body))
                out.channels[channel.id] = channel
                schema = out.schemas.get(channel.schema_id)
                if schema is not None and schema.name in self.keep:
                    out.messages.setdefault(channel.id, [])
            elif op == Opcode.METADATA:
                meta = Metadata.read(_stream(body))
                out.metadata[meta.name] = dict(meta.metadata)
            elif op == Opcode.ATTACHMENT:
                att = Attachment.read(_stream(body))
                out.attachments[att.name] = bytes(att.data)
            # header, data end, indexes, statistics, summary offsets: nothing a review needs
        except _Cut:
            raise
        except Exception as exc:  # a bad record (or a chunk that fails its CRC): the cut
            raise _Cut from exc


def scan(path: str, keep_schemas: Collection[str]) -> Scan:
    """Every complete record of ``path`` up to the first damaged one; payloads are kept for the
    messages of channels whose schema is in ``keep_schemas``."""
    with open(path, "rb") as fh:
        data = fh.read()
    if not data.startswith(MAGIC):
        raise NotMcap(path)
    scanner = _Scanner(keep_schemas)
    try:
        scanner.records(data, len(MAGIC), top=True)
    except _Cut:
        scanner.out.clean = False
    return scanner.out
