"""Writing a musclerun log: :class:`LogWriter`.

The writer keeps each stream's messages as complete MCAP message records in a numpy buffer
(:mod:`musclerun.record.buffer`) and writes chunks, indexes and summary itself (~1 us a
message instead of ~6 us through ``mcap.writer.Writer``); the format is described in
:mod:`musclerun.record.layout`.
"""

from __future__ import annotations

import functools
import json
import math
import operator
import os
import struct
import zlib
from array import array
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np
import numpy.typing as npt
from mcap.data_stream import RecordBuilder
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from musclerun.record.buffer import StreamBuffer
from musclerun.record.chunk_worker import ChunkWorker
from musclerun.record.decode import Log, decode_stream
from musclerun.record.layout import (
    MAGIC,
    MESSAGE_ENCODING,
    OP_ATTACHMENT_INDEX,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_FOOTER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    SCHEMA_ENCODING,
    Compression,
    FloatArray,
    StreamSpec,
)


@functools.cache  # reading the package metadata costs ~1 ms: once per process
def library_identifier() -> str:
    from importlib.metadata import PackageNotFoundError, version  # ~13 ms: only for writing

    from mcap.writer import LIBRARY_IDENTIFIER

    try:
        own = version("musclerun")
    except PackageNotFoundError:
        own = "unknown"
    return f"musclerun/{own}; {LIBRARY_IDENTIFIER}"


def _compression_available(name: str) -> bool:
    try:
        if name == "lz4":
            import lz4.frame  # noqa: F401
        elif name == "zstd":
            import zstandard  # noqa: F401
    except ImportError:
        return False
    return True


def _compressor(name: str) -> tuple[str, Any]:
    """The chunk compression name written to the file and its compress function."""
    if name == "lz4":
        import lz4.frame

        # LZ4 frames of independent 64 KiB blocks in fast mode (acceleration 2): measured on
        # hexapod logs ~25% faster than the library defaults at the same ratio (~0.81)
        return "lz4", functools.partial(
            lz4.frame.compress, compression_level=-1, block_linked=False
        )
    if name == "zstd":
        import zstandard

        return "zstd", zstandard.ZstdCompressor(level=3).compress
    return "", None


def _check_streams(streams: Sequence[StreamSpec]) -> None:
    """ValueError unless the topics are unique and each schema name has one set of fields."""
    topics = [s.topic for s in streams]
    duplicates = sorted({t for t in topics if topics.count(t) > 1})
    if duplicates:
        raise ValueError(f"duplicate stream topics {duplicates}")
    schema_defs: dict[str, str] = {}
    for spec in streams:
        text = schema_defs.setdefault(spec.schema_name, spec.schema_text)
        if text != spec.schema_text:
            raise ValueError(
                f"{spec.topic}: schema {spec.schema_name!r} is used with different fields"
            )


def _checked_compression(compression: Compression | None) -> Compression:
    """The chunk compression to use: ``None`` picks lz4 where installed, else ``"none"``;
    ValueError for an unknown name or one whose package is missing."""
    if compression is None:
        compression = "lz4" if _compression_available("lz4") else "none"
    if compression not in ("lz4", "zstd", "none"):
        raise ValueError(f"compression must be 'lz4', 'zstd' or 'none', got {compression!r}")
    if compression != "none" and not _compression_available(compression):
        raise ValueError(f"compression {compression!r} needs a package that is not installed")
    return compression


def _serialize(*records: Any) -> bytes:
    """MCAP bytes of records (``mcap.records`` classes)."""
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return bytes(builder.end())


_RAW_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
_CHUNK_HEAD = struct.Struct("<BQQQQII")  # opcode, length, start, end, size, crc, name length
_MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel id, entries length
_FOOTER_HEAD = struct.Struct("<BQQQ")  # opcode, length, summary start, summary offset start
_NO_FLUSH = 1 << 62  # "messages until the next periodic flush" when there is none
_MAX_ROWS = 256  # rows buffered per stream before they are turned into bytes


class LogWriter:
    """Writes a musclerun log (MCAP, ROS 2 CDR float64 streams).

    Args:
        path: output file; parent directories are created, an existing file is replaced.
        streams: the streams of this log (their channels are registered up front).
        flush_interval_messages: after this many messages (all topics together) the current
            chunk is closed and handed to the OS, so a killed process loses at most this many
            messages (plus the ``chunk_size`` limit, whichever comes first). ``0``: only at
            ``chunk_size``, :meth:`end_chunk`, :meth:`flush` and :meth:`close` (``simulate``
            ends a chunk every ``log.flush_interval_s``). Each flush ends a chunk, which
            costs ~100 bytes of index per topic.
        chunk_size: uncompressed chunk size in bytes at which a chunk is closed.
        compression: chunk compression. ``None`` (default) picks ``"lz4"`` when the lz4
            package is installed, else ``"none"``. float64 simulation data barely
            compresses: measured on smooth 24-element signals with 1e-3 noise, lz4 saves
            ~5% (0.6 KB messages) for ~0.3 us per message; on hexapod logs (record headers,
            zero forces, protobuf /tf) ~19% for ~0.5 us per message, about a quarter of the
            log's cost in the step loop; zstd (level 3) ~12% for ~2.5 us per message and
            reads ~1.7x slower, so it is opt-in.
        background: compress and write each finished chunk in a thread of its own (two
            chunks in flight at most: one being written, one waiting), so that a caller that
            leaves the GIL while it computes (the compiled step loop) runs meanwhile. The
            file is the same byte for byte; when :meth:`end_chunk` returns, the chunks
            before the last two are in the file, and those follow within milliseconds.
            Errors of the thread are raised by the next call that writes.
        keep: hold the streams' message records, the metadata and the attachments as
            written, so that :meth:`kept_log` gives the finished log as :func:`read_log`
            would read it back, without reading the file (memory: the log's uncompressed
            chunks; with ``background`` they are the chunks' own bytes, not a copy).

    Use as a context manager (``with LogWriter(...) as log:``); the file is finished (summary
    and indexes written) on exit, also when an exception escapes.

    How it is fast: :meth:`write` only copies the values into a preallocated numpy buffer that
    holds complete MCAP message records of that stream (~1 us a message). When a chunk ends,
    the sequence numbers and times of each stream's records are filled in with numpy, the
    buffers are the chunk's bytes as they are, and the chunk record, its message indexes
    (entries computed with numpy) and at :meth:`close` the summary (schemas, channels,
    statistics, chunk, attachment and metadata indexes, summary offsets, footer with the
    summary CRC) are written here, following the MCAP specification (``mcap.records``
    serialises everything but messages, chunks and message indexes). Inside a chunk the
    messages are grouped by channel (channel order; raw channels last), not interleaved by
    time: MCAP allows any order there, the chunk's time range and indexes are exact, and
    indexed readers merge by log time. Chunks carry the CRC32 of their uncompressed records;
    the data section CRC (DataEnd) is 0, "not computed", as mcap's own writer leaves it.
    Memory: per stream a buffer of up to 256 records (more messages of a stream in one chunk
    are kept as bytes), plus the chunk's raw messages.
    """

    def __init__(
        self,
        path: Path | str,
        streams: Sequence[StreamSpec],
        *,
        flush_interval_messages: int = 1000,
        chunk_size: int = 1 << 20,
        compression: Compression | None = None,
        background: bool = False,
        keep: bool = False,
    ) -> None:
        self.path = Path(path)
        _check_streams(streams)
        flush_interval_messages = math.ceil(flush_interval_messages)  # a flush at >= this
        chunk_size = math.floor(chunk_size)  # the chunk ends at > this
        if flush_interval_messages < 0:
            raise ValueError(f"flush_interval_messages must be >= 0, got {flush_interval_messages}")
        if chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
        self.compression: str = _checked_compression(compression)
        self._compression_name, self._compress = _compressor(self.compression)
        self._flush_interval = flush_interval_messages
        self._chunk_size = chunk_size

        # everything the summary needs
        self._schemas: list[Schema] = []
        self._schema_ids: dict[tuple[str, str, bytes], int] = {}
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._counts: dict[int, int] = {}  # messages per channel id, in finished chunks
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._pos = 0  # bytes written to the file

        # the chunk being built: schema/channel records not in the file yet (they go into the
        # next chunk, before its messages), the streams' buffered records; the raw channels
        # (add_raw_channel) and their sequence counters
        self._defs: list[bytes] = []
        self._streams: dict[str, StreamBuffer] = {}
        self._raw_topics: dict[str, int] = {}
        self._raw_seq: dict[int, int] = {}
        # raw messages waiting for the chunk: their records, their bytes, and per channel the
        # message index entries (log time, offset among these records)
        self._raw_records: list[bytes] = []
        self._raw_bytes = 0
        self._raw_index: dict[int, array[int]] = {}
        for spec in streams:
            self._add_stream(spec)
        self._stream_list = list(self._streams.values())
        self._max_record = max((s.record_size for s in self._stream_list), default=1)
        # the streams that accept writes, by topic (emptied by close())
        self._open: dict[str, StreamBuffer] = dict(self._streams)
        # write() counts this down and calls _check_chunk() at 0: the messages until the next
        # periodic flush, or fewer, so that the chunk cannot outgrow chunk_size unnoticed
        self._left = 0
        self._schedule(*self._chunk_fill())

        self._worker = ChunkWorker() if background else None
        # keep: the streams' records by channel id, the metadata and attachments as written
        self._kept: dict[int, list[memoryview]] | None = {} if keep else None
        self._kept_metadata: dict[str, dict[str, str]] = {}
        self._kept_attachments: dict[str, bytes] = {}
        self._finished = False  # close() wrote the summary and footer
        self._size_at_close = 0
        self._file: IO[bytes] | None = None
        self._start_file()

    def _add_stream(self, spec: StreamSpec) -> None:
        """Registers a stream's schema and channel and makes its record buffer (up to
        256 rows, fewer where a flush or a full chunk comes first)."""
        schema_id = self._register_schema(
            spec.schema_name, SCHEMA_ENCODING, spec.schema_text.encode()
        )
        metadata = {
            "names": json.dumps(list(spec.names)),
            "units": json.dumps(spec.units),
            "lengths": json.dumps(dict(spec.fields)),
        }
        channel_id = self._register_channel(spec.topic, MESSAGE_ENCODING, schema_id, metadata)
        limit = min(self._flush_interval or _MAX_ROWS, self._chunk_size // spec.message_size + 1)
        self._streams[spec.topic] = StreamBuffer(channel_id, spec, max(1, min(_MAX_ROWS, limit)))

    def _start_file(self) -> None:
        """Creates the file (and its folders) and writes the magic and the header record."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = f = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        try:
            self._emit(MAGIC, _serialize(Header(profile="", library=library_identifier())))
            f.flush()  # an unfinished file is at least recognisable as MCAP
        except BaseException:
            f.close()
            self._file = None
            raise

    # ---- records ---------------------------------------------------------------------

    def _drain(self) -> None:
        """Waits until the chunk worker has written every chunk (raises its error)."""
        if self._worker is not None:
            self._worker.drain()

    def _emit(self, *parts: bytes | memoryview) -> None:
        """Appends bytes to the file."""
        f = self._file
        assert f is not None
        for part in parts:
            f.write(part)
            self._pos += len(part)

    def _register_schema(self, name: str, encoding: str, data: bytes) -> int:
        key = (name, encoding, bytes(data))
        schema_id = self._schema_ids.get(key)
        if schema_id is None:
            schema_id = self._schema_ids[key] = len(self._schemas) + 1
            schema = Schema(id=schema_id, data=key[2], encoding=encoding, name=name)
            self._schemas.append(schema)
            self._defs.append(_serialize(schema))
        return schema_id

    def _register_channel(
        self, topic: str, encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        channel_id = len(self._channels) + 1
        if channel_id > 0xFFFF:
            raise ValueError(f"{self.path}: too many channels (MCAP channel ids are 16-bit)")
        channel = Channel(
            id=channel_id,
            topic=topic,
            message_encoding=encoding,
            metadata=metadata,
            schema_id=schema_id,
        )
        self._channels.append(channel)
        self._defs.append(_serialize(channel))
        return channel_id

    def _require_open(self) -> IO[bytes]:
        if self._file is None:
            raise ValueError(f"{self.path}: log is closed")
        return self._file

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Adds a metadata record ``name`` with string keys and values (e.g. the config)."""
        f = self._require_open()
        bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise ValueError(f"metadata {name!r}: keys and values must be str, bad keys {bad}")
        record = _serialize(Metadata(name=name, metadata=dict(data)))
        self._drain()
        self._metadata_indexes.append(
            MetadataIndex(offset=self._pos, length=len(record), name=name)
        )
        self._emit(record)
        f.flush()
        if self._kept is not None:
            self._kept_metadata[name] = dict(data)

    def add_attachment(self, name: str, data: bytes, media_type: str) -> None:
        """Adds a file attachment (e.g. the model XML, ``media_type="application/xml"``)."""
        f = self._require_open()
        data = bytes(data)
        record = _serialize(
            Attachment(create_time=0, log_time=0, name=name, media_type=media_type, data=data)
        )
        self._drain()
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=self._pos,
                length=len(record),
                log_time=0,
                create_time=0,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )
        self._emit(record)
        f.flush()
        if self._kept is not None:
            self._kept_attachments[name] = data

    def write(self, topic: str, time_ns: int, values: Sequence[npt.ArrayLike]) -> None:
        """Logs one message of ``topic`` at simulation time ``time_ns`` (integer nanoseconds).

        ``values`` holds one 1-D array per field, in the order of the stream's
        ``StreamSpec.fields``, each with exactly that field's length (else ``ValueError``).
        Values are copied; the arrays may be reused by the caller. ``time_ns`` must be an
        integer >= 0 (a float raises ``TypeError``); times may repeat or go back (the reader
        sorts). Costs ~1 us per message: the copy into the chunk buffer; the chunk is
        serialised with numpy when it ends.
        """
        stream = self._stream(topic)
        try:
            stream.put(time_ns, values)
        except (ValueError, TypeError, OverflowError):  # not a float64 array of that length
            stream.put_checked(time_ns, values)
        self._left -= 1
        if self._left <= 0:
            self._check_chunk()

    def _stream(self, topic: str) -> StreamBuffer:
        """The open stream of ``topic`` (ValueError when there is none; closed: see
        :meth:`_require_open`)."""
        try:
            return self._open[topic]
        except KeyError:
            self._require_open()
            raise ValueError(
                f"{self.path}: unknown topic {topic!r}; streams: {sorted(self._streams)}"
            ) from None

    def write_block(
        self, topic: str, times_ns: npt.ArrayLike, values: Sequence[npt.ArrayLike]
    ) -> None:
        """Logs ``len(times_ns)`` messages of ``topic`` at once, the same as that many
        :meth:`write` calls in order (chunks end where they would), at a fraction of the
        cost per message.

        ``times_ns``: 1-D integers >= 0 (nanoseconds); ``values``: one 2-D array per field,
        in the order of the stream's fields, of shape ``(len(times_ns), field length)``:
        row ``j`` is message ``j``'s field. Values are copied (else ``ValueError``,
        ``TypeError``).
        """
        stream = self._stream(topic)
        times = np.asarray(times_ns)
        if times.ndim != 1 or not (times.size == 0 or np.issubdtype(times.dtype, np.integer)):
            raise TypeError(
                f"{topic}: times_ns must be a 1-D array of integers (nanoseconds), got "
                f"{times.dtype} of shape {times.shape}"
            )
        n = len(times)
        if n and (int(times.min()) < 0 or int(times.max()) >= 1 << 64):
            raise ValueError(f"{topic}: times_ns must be in [0, 2**64)")
        times = times.astype(np.uint64)
        if len(values) != len(stream.lengths):
            raise ValueError(
                f"{topic}: expected {len(stream.lengths)} field arrays {stream.field_names}, "
                f"got {len(values)}"
            )
        arrays = []
        for name, width, v in zip(stream.field_names, stream.lengths, values, strict=True):
            a = np.asarray(v, dtype=np.float64)
            if a.shape != (n, width):
                raise ValueError(
                    f"{topic}: field {name!r} needs shape ({n}, {width}), got {a.shape}"
                )
            arrays.append(a)
        self._put_block(stream, times, arrays)

    def write_rows(
        self, topic: str, times_ns: npt.NDArray[np.uint64], values: Sequence[FloatArray]
    ) -> None:
        """:meth:`write_block` for a caller whose block is already in the stream's form:
        ``times_ns`` uint64 and each field a float64 array of shape ``(len(times_ns),
        field length)`` (musclerun.streams.Sampler, whose columns are laid out from the
        stream specs). Nothing is checked or converted."""
        self._put_block(self._stream(topic), times_ns, values)

    def _put_block(
        self, stream: StreamBuffer, times: npt.NDArray[np.uint64], arrays: Sequence[FloatArray]
    ) -> None:
        """Buffers a checked block, ending chunks where ``len(times)`` write() calls would."""
        n = len(times)
        j = 0
        while j < n:  # up to the next chunk check, as n write() calls would go
            m = min(n - j, max(1, self._left))
            stream.put_block(times[j : j + m], [a[j : j + m] for a in arrays])
            j += m
            self._left -= m
            if self._left <= 0:
                self._check_chunk()

    # ---- raw channels: messages the caller encodes (e.g. protobuf for Foxglove) ----------

    def add_raw_channel(
        self,
        topic: str,
        schema_name: str,
        schema_encoding: str,
        schema_data: bytes,
        message_encoding: str,
        metadata: dict[str, str] | None = None,
    ) -> int:
        """Registers a channel whose messages are encoded by the caller; returns its id.

        E.g. ``("/tf", "foxglove.FrameTransforms", "protobuf", <FileDescriptorSet bytes>,
        "protobuf")``. A schema (name, encoding, data) is registered once however many
        channels use it. Such channels are not musclerun streams: :func:`read_log` skips
        them (unless asked for their topic, which it cannot decode), :func:`log_summary`
        lists them with empty ``fields``; standard MCAP readers decode them.
        """
        self._require_open()
        if not isinstance(topic, str) or not topic or topic != topic.strip():
            raise ValueError(f"channel topic must be a non-empty string, got {topic!r}")
        if topic in self._streams or topic in self._raw_topics:
            raise ValueError(f"{self.path}: topic {topic!r} is already registered")
        schema_id = self._register_schema(schema_name, schema_encoding, schema_data)
        channel_id = self._register_channel(
            topic, message_encoding, schema_id, dict(metadata or {})
        )
        self._raw_topics[topic] = channel_id
        self._raw_seq[channel_id] = 0
        self._check_chunk()  # the new records count towards chunk_size
        return channel_id

    def write_raw(self, channel_id: int, time_ns: int, data: bytes) -> None:
        """Logs one pre-encoded message on a channel of :meth:`add_raw_channel`.

        ``time_ns``: simulation time, integer nanoseconds >= 0 (log and publish time).
        """
        self._require_open()
        seq = self._raw_seq.get(channel_id)
        if seq is None:
            raise ValueError(f"{self.path}: {channel_id} is not a raw channel of this log")
        t = operator.index(time_ns)
        if not 0 <= t < 1 << 64:
            raise ValueError(f"channel {channel_id}: time_ns must be in [0, 2**64), got {t}")
        data = bytes(data)
        seq = self._raw_seq[channel_id] = (seq + 1) & 0xFFFFFFFF
        record = _RAW_MESSAGE_HEAD.pack(OP_MESSAGE, 22 + len(data), channel_id, seq, t, t) + data
        pairs = self._raw_index.get(channel_id)
        if pairs is None:
            pairs = self._raw_index[channel_id] = array("Q")
        pairs.append(t)
        pairs.append(self._raw_bytes)  # offset among the raw records of the chunk
        self._raw_records.append(record)
        self._raw_bytes += len(record)
        if len(record) > self._max_record:  # more than the countdown allows for
            self._check_chunk()
        else:
            self._left -= 1
            if self._left <= 0:
                self._check_chunk()

    def write_raw_many(
        self, channel_id: int, times_ns: Sequence[int], messages: Sequence[bytes]
    ) -> None:
        """Logs pre-encoded messages on a channel of :meth:`add_raw_channel`, in order: the
        same records as :meth:`write_raw` for each, with one chunk check for all of them."""
        self._require_open()
        seq = self._raw_seq.get(channel_id)
        if seq is None:
            raise ValueError(f"{self.path}: {channel_id} is not a raw channel of this log")
        if len(times_ns) != len(messages):
            raise ValueError(
                f"channel {channel_id}: {len(times_ns)} times for {len(messages)} messages"
            )
        times = [operator.index(t) for t in times_ns]
        for t in times:
            if not 0 <= t < 1 << 64:
                raise ValueError(f"channel {channel_id}: time_ns must be in [0, 2**64), got {t}")
        pairs = self._raw_index.get(channel_id)
        if pairs is None:
            pairs = self._raw_index[channel_id] = array("Q")
        pack, records, offset = _RAW_MESSAGE_HEAD.pack, self._raw_records, self._raw_bytes
        for t, data in zip(times, messages, strict=True):
            data = bytes(data)
            seq = (seq + 1) & 0xFFFFFFFF
            record = pack(OP_MESSAGE, 22 + len(data), channel_id, seq, t, t) + data
            pairs.append(t)
            pairs.append(offset)  # offset among the raw records of the chunk
            records.append(record)
            offset += len(record)
        self._raw_seq[channel_id] = seq
        self._raw_bytes = offset
        self._left -= len(messages)
        self._check_chunk()

    # ---- end of raw channels --------------------------------------------------------------

    def _chunk_fill(self) -> tuple[int, int]:
        """Messages and uncompressed bytes of the chunk being built."""
        messages = len(self._raw_records)
        size = self._raw_bytes + sum(len(d) for d in self._defs)
        for stream in self._stream_list:
            n = len(stream)
            messages += n
            size += n * stream.record_size
        return messages, size

    def _schedule(self, messages: int = 0, size: int = 0) -> None:
        """Sets the countdown to the next message that may have to end the chunk."""
        left = self._flush_interval - messages if self._flush_interval else _NO_FLUSH
        # each message adds at most _max_record bytes: this many more cannot exceed chunk_size
        fits = max(0, self._chunk_size - size) // self._max_record + 1
        self._left = max(1, min(left, fits))

    def _check_chunk(self) -> None:
        """Ends the chunk if it reached flush_interval_messages or chunk_size, else schedules."""
        messages, size = self._chunk_fill()
        if (self._flush_interval and messages >= self._flush_interval) or (
            size > self._chunk_size and messages
        ):
            self._end_chunk()
        else:
            self._schedule(messages, size)

    def _end_chunk(self) -> None:
        """Writes the buffered messages as one chunk (+ message indexes), hands it to the OS.

        Does nothing when no message is buffered (schema and channel records then wait).
        """
        self._require_open()
        parts: list[bytes | memoryview] = list(self._defs)
        pos = sum(len(p) for p in parts)  # offset in the uncompressed chunk
        indexes: list[tuple[int, bytes, int]] = []  # channel id, index entries, messages
        spans: list[tuple[int, int, int]] = []  # channel id, start and end of its records
        t_min, t_max = 1 << 64, -1
        for stream in self._stream_list:
            if len(stream.times) or stream.segments:
                blobs, entries, n, t0, t1 = stream.take(pos)
                spans.append((stream.channel_id, pos, pos + n * stream.record_size))
                parts += blobs
                pos += n * stream.record_size
                indexes.append((stream.channel_id, entries, n))
                t_min, t_max = min(t_min, t0), max(t_max, t1)
        if self._raw_records:
            for channel_id, pairs in self._raw_index.items():
                raw = np.frombuffer(pairs, dtype=np.uint64).reshape(-1, 2).astype("<u8")
                raw[:, 1] += np.uint64(pos)
                indexes.append((channel_id, raw.tobytes(), len(raw)))
                t_min, t_max = min(t_min, int(raw[:, 0].min())), max(t_max, int(raw[:, 0].max()))
            parts += self._raw_records
            pos += self._raw_bytes
            self._raw_records, self._raw_index, self._raw_bytes = [], {}, 0
        if not indexes:
            self._schedule(0, pos)
            return
        self._defs = []
        self._start_ns = t_min if self._start_ns is None else min(self._start_ns, t_min)
        self._end_ns = t_max if self._end_ns is None else max(self._end_ns, t_max)
        self._schedule()
        if self._worker is None and self._kept is None:
            self._write_chunk(parts, pos, indexes, t_min, t_max)
            return
        data = b"".join(parts)  # a copy: the stream buffers may be reused now
        del parts
        if self._kept is not None:
            view = memoryview(data)
            for channel_id, start, end in spans:
                self._kept.setdefault(channel_id, []).append(view[start:end])
        if self._worker is None:
            self._write_chunk([data], pos, indexes, t_min, t_max)
            return
        self._worker.submit(
            functools.partial(self._write_chunk, [data], pos, indexes, t_min, t_max)
        )

    def _write_chunk(
        self,
        parts: list[bytes | memoryview],
        pos: int,
        indexes: list[tuple[int, bytes, int]],
        t_min: int,
        t_max: int,
    ) -> None:
        """Compresses the chunk's records, writes the chunk and its message indexes, and
        hands them to the OS (in the chunk worker's thread with ``background``)."""
        f = self._file
        assert f is not None
        if self._compress is None:
            crc = 0
            for part in parts:
                crc = zlib.crc32(part, crc)
            records: list[bytes | memoryview] = parts
            compressed_size = pos
        else:
            data = parts[0] if len(parts) == 1 else b"".join(parts)
            crc = zlib.crc32(data)
            records = [self._compress(data)]
            compressed_size = len(records[0])
        name = self._compression_name.encode()
        chunk_start = self._pos
        chunk_length = 9 + 8 + 8 + 8 + 4 + 4 + len(name) + 8 + compressed_size
        head = _CHUNK_HEAD.pack(OP_CHUNK, chunk_length - 9, t_min, t_max, pos, crc, len(name))
        self._emit(head + name + struct.pack("<Q", compressed_size), *records)
        del parts, records  # the stream buffers may be reused now

        index_start = self._pos
        index_offsets: dict[int, int] = {}
        index_records: list[bytes] = []
        for channel_id, entries, n in indexes:
            index_offsets[channel_id] = index_start + sum(map(len, index_records))
            index_records.append(
                _MESSAGE_INDEX_HEAD.pack(
                    OP_MESSAGE_INDEX, 6 + len(entries), channel_id, len(entries)
                )
                + entries
            )
            self._counts[channel_id] = self._counts.get(channel_id, 0) + n
        self._emit(b"".join(index_records))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=t_min,
                message_end_time=t_max,
                chunk_start_offset=chunk_start,
                chunk_length=chunk_length,
                message_index_offsets=index_offsets,
                message_index_length=self._pos - index_start,
                compression=self._compression_name,
                compressed_size=compressed_size,
                uncompressed_size=pos,
            )
        )
        f.flush()

    def end_chunk(self) -> None:
        """Writes the messages buffered so far as one chunk and hands it to the OS (a killed
        process loses nothing written before; no fsync: see :meth:`flush`). For writers that
        choose their own chunk boundaries (``flush_interval_messages=0``)."""
        self._end_chunk()

    def flush(self) -> None:
        """Closes the current chunk and forces everything written so far to disk (fsync).

        After this returns, a crash of the process (or, as far as ``fsync`` guarantees, of
        the machine) loses nothing written before; the unfinished file is readable by
        :func:`read_log` (``complete=False``). Costs an fsync (~ms on real disks): call it at
        checkpoints, not per step; ``flush_interval_messages`` covers process crashes.
        """
        f = self._require_open()
        self._end_chunk()
        self._drain()
        f.flush()
        os.fsync(f.fileno())

    def _summary_and_footer(self) -> bytes:
        """The summary section (starting at the current position), footer and magic."""
        summary_start = self._pos
        builder = RecordBuilder()
        groups: list[SummaryOffset] = []

        def group(opcode: int, records: Sequence[Any]) -> None:
            if not records:
                return
            start = builder.count
            for record in records:
                record.write(builder)
            groups.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + start,
                    group_length=builder.count - start,
                )
            )

        statistics = Statistics(
            message_count=sum(self._counts.values()),
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=len(self._attachment_indexes),
            metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes),
            message_start_time=self._start_ns or 0,
            message_end_time=self._end_ns or 0,
            channel_message_counts=dict(sorted(self._counts.items())),
        )
        group(OP_SCHEMA, self._schemas)
        group(OP_CHANNEL, self._channels)
        group(OP_STATISTICS, [statistics])
        group(OP_CHUNK_INDEX, self._chunk_indexes)
        group(OP_ATTACHMENT_INDEX, self._attachment_indexes)
        group(OP_METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in groups:
            offset.write(builder)
        summary = bytes(builder.end())
        footer = _FOOTER_HEAD.pack(OP_FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(footer, zlib.crc32(summary))
        return summary + footer + struct.pack("<I", crc) + MAGIC

    def close(self, *, sync: bool = True) -> None:
        """Finishes the file (last chunk, summary, indexes, footer), syncs and closes it.

        ``sync=False`` leaves the fsync to the caller, who may overlap it with other work
        (a sweep's run syncs its log while it analyses it); the file is complete either
        way. Calling it again does nothing.
        """
        f = self._file
        if f is None:
            return
        self._open = {}
        try:
            self._end_chunk()
            self._drain()
            if self._defs:  # channels without messages: their records go outside chunks
                self._emit(*self._defs)
                self._defs = []
            self._emit(_serialize(DataEnd(data_section_crc=0)))  # 0: not computed
            self._emit(self._summary_and_footer())
            f.flush()
            if sync:
                os.fsync(f.fileno())
            self._size_at_close = self._pos
            self._finished = True
        finally:
            if self._worker is not None:
                self._worker.stop()  # every chunk is written (or the worker failed)
            self._file = None
            f.close()

    def kept_log(self) -> Log:
        """The finished log as :func:`read_log` reads it back (every musclerun stream, the
        metadata and the attachments), decoded from the records this writer kept
        (``keep=True``): the same bytes as the file's chunks hold, decoded by the reader's
        own code, so every array is the logged values bit for bit.

        Raises:
            ValueError: the writer was made without ``keep``, or :meth:`close` has not
                finished the file.
        """
        if self._kept is None:
            raise ValueError(f"{self.path}: the writer keeps no records (keep=False)")
        if not self._finished:
            raise ValueError(f"{self.path}: the log is not finished (close() it first)")
        streams = {
            s.topic: decode_stream(
                self.path,
                self._channels[s.channel_id - 1],
                list(s.field_names),
                [b"".join(self._kept.get(s.channel_id, []))],
                None,
                None,
            )
            for s in self._stream_list
        }
        return Log(
            path=self.path,
            streams=streams,
            metadata={k: dict(v) for k, v in self._kept_metadata.items()},
            attachments=dict(self._kept_attachments),
            complete=True,
        )

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._file is None

    @property
    def bytes_written(self) -> int:
        """Bytes handed to the file so far (the chunk being built is not counted)."""
        if self._file is None:
            return self._size_at_close
        self._drain()
        return self._pos

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
