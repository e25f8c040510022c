"""Reading a musclerun log: :func:`read_log`, :func:`log_summary`, :func:`check_musclerun_log`.

A finished file is read through its summary, chunk and message indexes; an unfinished one
(writer killed before :meth:`~musclerun.record.LogWriter.close`) is scanned record by
record and recovered from the chunks that reached the disk. The selected topics are
decoded by :mod:`musclerun.record.decode`.
"""

from __future__ import annotations

import functools
import io
import math
import os
import re
import struct
import warnings
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)

from musclerun.errors import LogFormatError
from musclerun.record.decode import InconsistentStream, Log, Stream, decode_stream, lengths_metadata
from musclerun.record.layout import (
    FOOTER_RECORD_LEN,
    MAGIC,
    MESSAGE_ENCODING,
    MESSAGE_HEAD,
    MESSAGE_HEAD_LEN,
    OP_ATTACHMENT,
    OP_ATTACHMENT_INDEX,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_FOOTER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    RECORD_HEAD,
    SCHEMA_ENCODING,
)

_SCHEMA_LINE_RE = re.compile(r"^float64\[\]\s+([a-z][a-z0-9_]*)$")


class LogRecoveryWarning(UserWarning):
    """An unfinished or damaged log was read: only the messages that reached the disk."""


class _Corrupt(Exception):
    """Internal: a record of the file cannot be parsed."""


@dataclass
class _Raw:
    """What a pass over the file collected, before decoding."""

    complete: bool = False
    indexed: bool = False  # read through the summary and indexes
    problem: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    blobs: dict[int, list[bytes]] = field(default_factory=dict)  # concatenated msg records
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    metadata_names: list[str] = field(default_factory=list)
    attachments: dict[str, bytes] = field(default_factory=dict)
    attachment_names: list[str] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)  # messages per channel id
    start_ns: int | None = None
    end_ns: int | None = None


class _Selection:
    """Which channels to collect message bytes for."""

    def __init__(self, topics: set[str] | None, collect: bool) -> None:
        self.topics = topics
        self.collect = collect
        self.ids: set[int] = set()

    def add_channel(self, channel: Channel, schemas: dict[int, Schema]) -> None:
        if not self.collect:
            return
        if self.topics is None:
            if _field_names(schemas.get(channel.schema_id), channel) is not None:
                self.ids.add(channel.id)
        elif channel.topic in self.topics:
            self.ids.add(channel.id)


def _field_names(schema: Schema | None, channel: Channel) -> list[str] | None:
    """Field names of a musclerun stream (ros2msg of float64[] fields), else None."""
    if (
        schema is None
        or schema.encoding != SCHEMA_ENCODING
        or channel.message_encoding != MESSAGE_ENCODING
    ):
        return None
    names = _schema_field_names(bytes(schema.data))
    return list(names) if names is not None else None


@functools.lru_cache(maxsize=256)
def _schema_field_names(data: bytes) -> tuple[str, ...] | None:
    """The field names of a ros2msg schema of float64[] fields only, else None (parsed once
    per schema text: a log asks for each of its channels several times)."""
    try:
        text = data.decode()
    except UnicodeDecodeError:
        return None
    names: list[str] = []
    for raw_line in text.splitlines():
        line = raw_line.split("#", 1)[0].strip()
        if not line:
            continue
        m = _SCHEMA_LINE_RE.match(line)
        if m is None:
            return None
        names.append(m.group(1))
    return tuple(names) or None


def _read_record(cls: Any, body: bytes | memoryview) -> Any:
    return cls.read(ReadDataStream(io.BytesIO(body)))


def _chunk_payload(body: memoryview) -> tuple[bytes | memoryview, int, int]:
    """Uncompressed records of a chunk record body, and its start/end times (ns)."""
    try:
        start, end, usize, crc, clen = struct.unpack_from("<QQQII", body, 0)
        compression = bytes(body[32 : 32 + clen]).decode()
        (dlen,) = struct.unpack_from("<Q", body, 32 + clen)
    except (struct.error, UnicodeDecodeError) as e:
        raise _Corrupt(f"bad chunk header: {e}") from None
    pos = 40 + clen
    if pos + dlen > len(body):
        raise _Corrupt("chunk data extends past the chunk record")
    data: bytes | memoryview = body[pos : pos + dlen]
    try:
        if compression == "lz4":
            import lz4.frame

            data = lz4.frame.decompress(data)
        elif compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
        elif compression != "":
            raise _Corrupt(f"unsupported chunk compression {compression!r}")
    except ImportError as e:
        raise _Corrupt(f"chunk compression {compression!r} needs package {e.name!r}") from None
    except _Corrupt:
        raise
    except Exception as e:  # lz4/zstandard raise their own error types
        raise _Corrupt(f"cannot decompress {compression} chunk: {e}") from None
    if len(data) != usize:
        raise _Corrupt(f"chunk decompressed to {len(data)} bytes, expected {usize}")
    if crc != 0 and zlib.crc32(data) != crc:
        raise _Corrupt("chunk CRC mismatch")
    return data, start, end


def _note_time(raw: _Raw, t: int) -> None:
    raw.start_ns = t if raw.start_ns is None else min(raw.start_ns, t)
    raw.end_ns = t if raw.end_ns is None else max(raw.end_ns, t)


def _split_chunk(data: bytes | memoryview, raw: _Raw, sel: _Selection) -> None:
    """Scans the records of a decompressed chunk; collects messages of selected channels.

    Nothing of a chunk that turns out damaged (``_Corrupt``) is kept.
    """
    mv = memoryview(data)
    n = len(mv)
    parts: dict[int, list[memoryview]] = {}
    counts: dict[int, int] = {}
    schemas: list[Schema] = []
    channels: list[Channel] = []
    t_min: int | None = None
    t_max: int | None = None
    pos = 0
    while pos < n:
        if pos + 9 > n:
            raise _Corrupt("chunk ends inside a record header")
        op, length = RECORD_HEAD.unpack_from(mv, pos)
        end = pos + 9 + length
        if end > n:
            raise _Corrupt("record extends past the end of its chunk")
        if op == OP_MESSAGE:
            if length < 22:
                raise _Corrupt("message record too short")
            _, _, cid, t = MESSAGE_HEAD.unpack_from(mv, pos)
            counts[cid] = counts.get(cid, 0) + 1
            if t_min is None or t < t_min:
                t_min = t
            if t_max is None or t > t_max:
                t_max = t
            if cid in sel.ids:
                parts.setdefault(cid, []).append(mv[pos:end])
        elif op == OP_SCHEMA:
            schema = _read_record(Schema, mv[pos + 9 : end])
            schemas.append(schema)
            raw.schemas[schema.id] = schema
        elif op == OP_CHANNEL:
            channel = _read_record(Channel, mv[pos + 9 : end])
            channels.append(channel)
            raw.channels[channel.id] = channel
            sel.add_channel(channel, raw.schemas)
        pos = end
    for cid, k in counts.items():
        raw.counts[cid] = raw.counts.get(cid, 0) + k
    if t_min is not None and t_max is not None:
        _note_time(raw, t_min)
        _note_time(raw, t_max)
    for cid, lst in parts.items():
        raw.blobs.setdefault(cid, []).append(b"".join(lst))


@functools.lru_cache(maxsize=256)
def _log_time_dtype(rsize: int) -> np.dtype[Any]:
    """numpy dtype of a message record of ``rsize`` bytes that exposes its log time."""
    return np.dtype([("head", "V15"), ("log", "<u8"), ("rest", f"V{rsize - 23}")])


@dataclass
class _Summary:
    """The records of a finished file's summary section that the reader uses."""

    statistics: Statistics
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    chunk_indexes: list[ChunkIndex]
    metadata_indexes: list[MetadataIndex]
    attachment_indexes: list[AttachmentIndex]


def _summary_section(f: IO[bytes], size: int) -> bytes | None:
    """The bytes of the summary section that the footer points to (CRC checked); None when
    the file of ``size`` bytes ends without a valid footer or has no summary."""
    tail_len = FOOTER_RECORD_LEN + 8
    if size < 8 + tail_len:
        return None
    f.seek(size - tail_len)
    tail = f.read(tail_len)
    if tail[-8:] != MAGIC or RECORD_HEAD.unpack_from(tail, 0) != (OP_FOOTER, 20):
        return None
    summary_start, _, summary_crc = struct.unpack_from("<QQI", tail, 9)
    footer_start = size - tail_len
    if summary_start == 0 or not 8 <= summary_start <= footer_start:
        return None
    f.seek(summary_start)
    summ = f.read(footer_start - summary_start)
    if summary_crc != 0 and zlib.crc32(tail[:25], zlib.crc32(summ)) != summary_crc:
        return None
    return summ


def _parse_summary(summ: bytes) -> _Summary | None:
    """The records of a summary section; None when one is damaged or the statistics or the
    chunk indexes (of a file with messages) are missing."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    chunk_indexes: list[ChunkIndex] = []
    metadata_indexes: list[MetadataIndex] = []
    attachment_indexes: list[AttachmentIndex] = []
    statistics: Statistics | None = None
    mv = memoryview(summ)
    pos = 0
    try:
        while pos < len(mv):
            op, length = RECORD_HEAD.unpack_from(mv, pos)
            body = mv[pos + 9 : pos + 9 + length]
            if len(body) != length:
                return None
            if op == OP_SCHEMA:
                schema = _read_record(Schema, body)
                schemas[schema.id] = schema
            elif op == OP_CHANNEL:
                channel = _read_record(Channel, body)
                channels[channel.id] = channel
            elif op == OP_CHUNK_INDEX:
                chunk_indexes.append(_read_record(ChunkIndex, body))
            elif op == OP_METADATA_INDEX:
                metadata_indexes.append(_read_record(MetadataIndex, body))
            elif op == OP_ATTACHMENT_INDEX:
                attachment_indexes.append(_read_record(AttachmentIndex, body))
            elif op == OP_STATISTICS:
                statistics = _read_record(Statistics, body)
            pos += 9 + length
    except (McapError, struct.error, UnicodeDecodeError, ValueError):
        return None
    if statistics is None or (statistics.message_count > 0 and not chunk_indexes):
        return None  # no usable index: a linear scan reads it (still complete)
    return _Summary(
        statistics, schemas, channels, chunk_indexes, metadata_indexes, attachment_indexes
    )


def _read_indexed(
    f: IO[bytes], size: int, sel: _Selection, t0: int | None, t1: int | None
) -> _Raw | None:
    """Reads a finished file through its summary and indexes; None if that is not possible."""
    summ = _summary_section(f, size)
    summary = None if summ is None else _parse_summary(summ)
    if summary is None:
        return None
    raw = _Raw(complete=True, indexed=True, schemas=summary.schemas, channels=summary.channels)
    for channel in raw.channels.values():
        sel.add_channel(channel, raw.schemas)
    statistics = summary.statistics
    raw.counts = {cid: n for cid, n in statistics.channel_message_counts.items() if n}
    if statistics.message_count > 0:
        raw.start_ns, raw.end_ns = statistics.message_start_time, statistics.message_end_time
    raw.metadata_names = [m.name for m in summary.metadata_indexes]
    raw.attachment_names = [a.name for a in summary.attachment_indexes]
    if not sel.collect:
        return raw
    _read_metadata_and_attachments(f, raw, summary)
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        if t0 is not None and ci.message_end_time < t0:
            continue
        if t1 is not None and ci.message_start_time > t1:
            continue
        offsets = ci.message_index_offsets
        if offsets and not any(cid in sel.ids for cid in offsets):
            continue
        _read_chunk(f, size, ci, raw, sel)
    return raw


def _read_metadata_and_attachments(f: IO[bytes], raw: _Raw, summary: _Summary) -> None:
    """Reads the metadata and attachment records the summary's indexes point to."""
    for mi in summary.metadata_indexes:
        f.seek(mi.offset)
        rec = f.read(mi.length)
        if len(rec) < 9 or rec[0] != OP_METADATA:
            raise _Corrupt(f"metadata index of {mi.name!r} points to no metadata record")
        meta = _read_record(Metadata, memoryview(rec)[9:])
        raw.metadata[meta.name] = meta.metadata
    for ai in summary.attachment_indexes:
        f.seek(ai.offset)
        rec = f.read(ai.length)
        if len(rec) < 13 or rec[0] != OP_ATTACHMENT:
            raise _Corrupt(f"attachment index of {ai.name!r} points to no attachment record")
        attachment_name, attachment_data = _attachment(memoryview(rec)[9:])
        raw.attachments[attachment_name] = attachment_data


def _read_chunk(f: IO[bytes], size: int, ci: ChunkIndex, raw: _Raw, sel: _Selection) -> None:
    """Reads the chunk of ``ci`` and its message indexes; collects the selected channels'
    messages (through the message indexes, or a scan of a chunk that has none)."""
    if ci.chunk_start_offset + ci.chunk_length + ci.message_index_length > size:
        raise _Corrupt("chunk index points past the end of the file")
    f.seek(ci.chunk_start_offset)
    chunk_rec = memoryview(f.read(ci.chunk_length + ci.message_index_length))
    if len(chunk_rec) < ci.chunk_length or RECORD_HEAD.unpack_from(chunk_rec, 0) != (
        OP_CHUNK,
        ci.chunk_length - 9,
    ):
        raise _Corrupt(f"chunk index points to no chunk at byte {ci.chunk_start_offset}")
    data, _, _ = _chunk_payload(chunk_rec[9 : ci.chunk_length])
    offsets = ci.message_index_offsets
    if not offsets:
        # no message index: scan the chunk; keep its bytes, not its counts (from statistics)
        _split_chunk(data, _Raw(schemas=raw.schemas, channels=raw.channels, blobs=raw.blobs), sel)
        return
    cmv = memoryview(data)
    for cid, index_offset in offsets.items():
        if cid not in sel.ids:
            continue
        index_times, msg_offsets = _message_index(
            chunk_rec, index_offset - ci.chunk_start_offset, cid
        )
        if msg_offsets:
            raw.blobs.setdefault(cid, []).append(
                _indexed_messages(cmv, cid, index_times, msg_offsets)
            )


def _indexed_messages(
    chunk: memoryview, cid: int, index_times: npt.NDArray[np.uint64], msg_offsets: list[int]
) -> bytes:
    """The message records of channel ``cid`` at ``msg_offsets`` of the uncompressed chunk,
    concatenated, checked against their message index (records of one size, log times
    ``index_times``)."""
    first, count = msg_offsets[0], len(msg_offsets)
    (length,) = struct.unpack_from("<Q", chunk, first + 1)
    rsize = 9 + length
    if msg_offsets == list(range(first, first + rsize * count, rsize)):
        # back to back (as LogWriter writes them): the bytes of the join below, in one copy
        blob = bytes(chunk[first : first + rsize * count])
    else:
        blob = b"".join([chunk[o : o + rsize] for o in msg_offsets])
    if rsize < MESSAGE_HEAD_LEN or len(blob) != rsize * count:
        raise _Corrupt(f"message index of channel {cid} points past its chunk")
    # (one log time per index entry: the shapes match)
    if not (np.frombuffer(blob, dtype=_log_time_dtype(rsize))["log"] == index_times).all():
        raise _Corrupt(f"message index of channel {cid} does not match its messages")
    return blob


def _message_index(rec: memoryview, pos: int, cid: int) -> tuple[npt.NDArray[np.uint64], list[int]]:
    """Log times and offsets (into the uncompressed chunk) of a channel's messages."""
    try:
        op, length, index_cid, nbytes = struct.unpack_from("<BQHI", rec, pos)
    except struct.error:
        raise _Corrupt("message index offset out of range") from None
    if op != OP_MESSAGE_INDEX or index_cid != cid or nbytes % 16 or pos + 15 + nbytes > len(rec):
        raise _Corrupt(f"bad message index record for channel {cid}")
    entries = np.frombuffer(rec, dtype="<u8", count=nbytes // 8, offset=pos + 15)
    offsets: list[int] = entries[1::2].tolist()
    return entries[0::2], offsets


def _attachment(body: memoryview) -> tuple[str, bytes]:
    """Name and data of an attachment record body, CRC checked."""
    attachment = _read_record(Attachment, body)
    (crc,) = struct.unpack_from("<I", body, len(body) - 4)
    if crc != 0 and zlib.crc32(body[:-4]) != crc:
        raise _Corrupt(f"attachment {attachment.name!r}: CRC mismatch")
    return str(attachment.name), bytes(attachment.data)


_OP_NAMES = {
    0x01: "header",
    OP_FOOTER: "footer",
    OP_SCHEMA: "schema",
    OP_CHANNEL: "channel",
    OP_MESSAGE: "message",
    OP_CHUNK: "chunk",
    OP_MESSAGE_INDEX: "message index",
    OP_ATTACHMENT: "attachment",
    OP_METADATA: "metadata",
}


def _scan(f: IO[bytes], size: int, sel: _Selection) -> _Raw:
    """Reads the file record by record from the start, stopping at the first damage.

    This is the recovery path for unfinished files (like mcap's ``StreamReader``, but every
    record is length-checked before it is parsed, so a cut-off chunk is dropped whole).
    """
    raw = _Raw()
    f.seek(8)
    offset = 8
    while True:
        head = f.read(9)
        if len(head) < 9:
            raw.problem = (
                "file ends without footer" if not head else f"file ends inside record at {offset}"
            )
            break
        op, length = RECORD_HEAD.unpack(head)
        name = _OP_NAMES.get(op, f"opcode {op:#x}")
        if length > size - offset - 9:
            raw.problem = f"{name} record at byte {offset} cut off ({size - offset} bytes left)"
            break
        body = memoryview(f.read(length))
        if len(body) != length:
            raw.problem = f"{name} record at byte {offset} cut off"
            break
        try:
            if op == OP_CHUNK:
                data, _, _ = _chunk_payload(body)
                _split_chunk(data, raw, sel)
            elif op == OP_MESSAGE:  # a message outside chunks
                if length < 22:
                    raise _Corrupt("message record too short")
                cid, t = struct.unpack_from("<H4xQ", body, 0)
                raw.counts[cid] = raw.counts.get(cid, 0) + 1
                _note_time(raw, t)
                if cid in sel.ids:
                    raw.blobs.setdefault(cid, []).append(head + bytes(body))
            elif op == OP_SCHEMA:
                schema = _read_record(Schema, body)
                raw.schemas[schema.id] = schema
            elif op == OP_CHANNEL:
                channel = _read_record(Channel, body)
                raw.channels[channel.id] = channel
                sel.add_channel(channel, raw.schemas)
            elif op == OP_METADATA:
                meta = _read_record(Metadata, body)
                raw.metadata[meta.name] = meta.metadata
                raw.metadata_names.append(meta.name)
            elif op == OP_ATTACHMENT:
                attachment_name, attachment_data = _attachment(body)
                raw.attachments[attachment_name] = attachment_data
                raw.attachment_names.append(attachment_name)
            elif op == OP_FOOTER:
                raw.complete = f.read(8) == MAGIC
                if not raw.complete:
                    raw.problem = "footer not followed by the MCAP magic"
                break
        except (_Corrupt, McapError, struct.error, UnicodeDecodeError, ValueError) as e:
            raw.problem = f"damaged {name} record at byte {offset}: {e}"
            break
        offset += 9 + length
    return raw


def _open(path: Path) -> tuple[IO[bytes], int]:
    try:
        f = open(path, "rb")  # noqa: SIM115 (closed by the caller)
    except FileNotFoundError:
        raise LogFormatError(f"{path}: no such file") from None
    except OSError as e:
        raise LogFormatError(f"{path}: cannot open: {e.strerror or e}") from None
    try:
        size = os.fstat(f.fileno()).st_size
        head = f.read(8)
    except OSError as e:
        f.close()
        raise LogFormatError(f"{path}: cannot read: {e.strerror or e}") from None
    if head != MAGIC:
        f.close()
        what = "empty file" if size == 0 else "it does not start with the MCAP magic bytes"
        raise LogFormatError(f"{path}: not an MCAP file ({what})")
    return f, size


def _collect(
    path: Path,
    sel: _Selection,
    t0: int | None = None,
    t1: int | None = None,
    *,
    scan: bool = False,
) -> _Raw:
    """Reads the file through its indexes, or with a linear scan if that fails or ``scan``."""
    f, size = _open(path)
    try:
        raw: _Raw | None = None
        try:
            raw = None if scan else _read_indexed(f, size, sel, t0, t1)
        except (_Corrupt, McapError, struct.error, UnicodeDecodeError, ValueError):
            raw = None  # the indexes lie; read what the data section holds
        if raw is None:
            sel.ids.clear()
            raw = _scan(f, size, sel)
        return raw
    except OSError as e:
        raise LogFormatError(f"{path}: cannot read: {e.strerror or e}") from None
    finally:
        f.close()


def _seconds_to_ns(t: float | None, what: str) -> int | None:
    if t is None:
        return None
    if not math.isfinite(t):
        raise ValueError(f"{what} must be finite, got {t}")
    return round(t * 1e9)


def _decode_all(
    path: Path, raw: _Raw, topics: Sequence[str] | None, t0: int | None, t1: int | None
) -> dict[str, Stream]:
    """Decodes the selected topics (all musclerun streams when ``topics`` is None)."""

    by_topic: dict[str, Channel] = {}
    for channel in sorted(raw.channels.values(), key=lambda c: c.id):
        by_topic.setdefault(channel.topic, channel)
    if topics is None:
        selected = [t for t, c in by_topic.items() if _field_names(raw.schemas.get(c.schema_id), c)]
    else:
        missing = [t for t in topics if t not in by_topic]
        if missing:
            state = "" if raw.complete else " (unfinished file)"
            raise LogFormatError(
                f"{path}: topic(s) {missing} not in log{state}; topics present: "
                f"{sorted(by_topic) or 'none'}"
            )
        selected = list(dict.fromkeys(topics))
    streams: dict[str, Stream] = {}
    for topic in selected:
        channel = by_topic[topic]
        schema = raw.schemas.get(channel.schema_id)
        field_names = _field_names(schema, channel)
        if field_names is None:
            raise LogFormatError(
                f"{path}: {topic} is not a musclerun stream (schema "
                f"{schema.name if schema else None!r}, encoding {channel.message_encoding!r}; "
                "expected ros2msg float64[] fields in cdr)"
            )
        streams[topic] = decode_stream(
            path, channel, field_names, raw.blobs.get(channel.id, []), t0, t1
        )
    return streams


def read_log(
    path: Path | str,
    topics: Sequence[str] | None = None,
    *,
    start_s: float | None = None,
    end_s: float | None = None,
) -> Log:
    """Reads a musclerun log.

    Args:
        path: the MCAP file.
        topics: topics to decode (``LogFormatError`` if one is absent or is not a float64
            stream); ``None``: every musclerun stream (other channels are skipped).
        start_s, end_s: keep messages with ``start_s <= t <= end_s`` (simulation seconds,
            both inclusive, compared after rounding to integer nanoseconds).

    Raises:
        LogFormatError: missing/unreadable file, not MCAP, requested topic absent or not a
            musclerun stream, inconsistent messages. The message names the file.

    An unfinished file (writer killed before ``close()``, truncated, damaged) is read up to the
    first damage: every complete chunk that reached the disk (all data before the writer's last
    flush) is recovered, ``Log.complete`` is ``False`` and a :class:`LogRecoveryWarning` says
    how many messages were recovered, up to what time.
    """
    path = Path(path)
    if isinstance(topics, str):
        topics = [topics]
    t0 = _seconds_to_ns(start_s, "start_s")
    t1 = _seconds_to_ns(end_s, "end_s")
    if t0 is not None and t1 is not None and t0 > t1:
        raise ValueError(f"start_s ({start_s}) is after end_s ({end_s})")
    sel = _Selection(None if topics is None else set(topics), collect=True)
    raw = _collect(path, sel, t0, t1)
    try:
        streams = _decode_all(path, raw, topics, t0, t1)
    except InconsistentStream:
        if not raw.indexed:
            raise
        raw = _collect(path, sel, t0, t1, scan=True)  # a damaged index? read the data itself
        streams = _decode_all(path, raw, topics, t0, t1)
    if not raw.complete:
        n = sum(raw.counts.values())
        until = "" if raw.end_ns is None else f" up to t = {raw.end_ns / 1e9:.9g} s"
        warnings.warn(
            f"{path}: unfinished MCAP log ({raw.problem}); recovered {n} complete messages{until}",
            LogRecoveryWarning,
            stacklevel=2,
        )
    return Log(
        path=path,
        streams=streams,
        metadata=raw.metadata,
        attachments=raw.attachments,
        complete=raw.complete,
    )


def log_summary(path: Path | str) -> dict[str, Any]:
    """A cheap overview of a log (for ``musclerun info``), from the summary section.

    Unfinished files are scanned instead (messages are counted, not decoded). Returns::

        {"path": str, "complete": bool, "problem": str (why incomplete, else ""),
         "size_bytes": int, "message_count": int,
         "start_s": float | None, "end_s": float | None,   # simulation time
         "topics": {topic: {"messages": int, "schema": str, "fields": {name: length}}},
         "metadata": [record names], "attachments": [attachment names]}

    ``fields`` is empty for channels that are not musclerun streams.
    """
    path = Path(path)
    raw = _collect(path, _Selection(None, collect=False))
    topics: dict[str, dict[str, Any]] = {}
    for channel in sorted(raw.channels.values(), key=lambda c: c.id):
        schema = raw.schemas.get(channel.schema_id)
        field_names = _field_names(schema, channel) or []
        lengths = lengths_metadata(channel)
        entry = topics.setdefault(
            channel.topic,
            {
                "messages": 0,
                "schema": schema.name if schema else "",
                "fields": {k: lengths.get(k, 0) for k in field_names},
            },
        )
        entry["messages"] += raw.counts.get(channel.id, 0)
    return {
        "path": str(path),
        "complete": raw.complete,
        "problem": raw.problem,
        "size_bytes": path.stat().st_size,
        "message_count": sum(raw.counts.values()),
        "start_s": None if raw.start_ns is None else raw.start_ns / 1e9,
        "end_s": None if raw.end_ns is None else raw.end_ns / 1e9,
        "topics": topics,
        "metadata": raw.metadata_names,
        "attachments": raw.attachment_names,
    }


def check_musclerun_log(summary: dict[str, Any]) -> None:
    """Raise LogFormatError unless a :func:`log_summary` describes a musclerun log.

    A musclerun log carries the ``musclerun.experiment`` metadata record or at least one
    musclerun stream (ros2msg float64[] fields in cdr). An unfinished file that holds
    neither (cut off in its first bytes) and an MCAP file written by another program are
    refused, with the reason and the topics found.
    """
    streams = [t for t, entry in summary["topics"].items() if entry["fields"]]
    if "musclerun.experiment" in summary["metadata"] or streams:
        return
    path = summary["path"]
    if not summary["complete"]:
        raise LogFormatError(
            f"{path}: unfinished MCAP file ({summary['problem']}) from which nothing of a "
            "musclerun log could be recovered; valid: a log written by musclerun simulate or sweep"
        )
    topics = ", ".join(summary["topics"]) or "none"
    raise LogFormatError(
        f"{path}: not a musclerun log (no musclerun.experiment metadata, no musclerun "
        f"stream; topics: {topics}); valid: a log written by musclerun simulate or sweep"
    )
