"""The musclerun log format: MCAP files of float64 streams (writing and reading).

This module is the only place that knows the format. A log is an MCAP file in which

* every stream is one channel (one topic) with a ROS 2 message schema (schema encoding
  ``ros2msg``) whose fields are all ``float64[]`` sequences, e.g. ``float64[] x``; the
  schema name looks like ``musclerun/msg/Neurons``;
* messages are CDR encoded (message encoding ``cdr``): the 4-byte little-endian
  encapsulation header ``00 01 00 00``, then per field (offsets relative to the end of the
  header) a uint32 element count aligned to 4, padding to 8, and the little-endian float64
  elements. Every field has at least one element, so a field takes ``8 + 8 * length``
  bytes and a message ``4 + sum(8 + 8 * length)`` bytes. Field lengths are fixed per run;
* ``log_time == publish_time ==`` simulation time in integer nanoseconds, ``sequence`` a
  per-channel message counter;
* channel metadata: ``names`` (JSON list of element names), ``units`` (JSON object
  field -> unit string) and ``lengths`` (JSON object field -> number of elements);
* file metadata records (``add_metadata``) and attachments (``add_attachment``) carry the
  run's configuration, model, etc.

Foxglove Studio plots these channels natively, and any ROS 2 CDR decoder
(``mcap-ros2-support``) decodes them. The writer keeps each stream's messages as complete
MCAP message records in a numpy buffer and writes chunks, indexes and summary itself
(~1 us a message instead of ~6 us through ``mcap.writer.Writer``). The reader below decodes
whole topics at once with numpy from the chunk and message indexes, and recovers unfinished
files (writer killed before :meth:`LogWriter.close`) from the chunks that reached the disk.
"""

from __future__ import annotations

import functools
import io
import json
import math
import operator
import os
import re
import struct
import sys
import warnings
import zlib
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Literal

import numpy as np
import numpy.typing as npt
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.exceptions import McapError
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

from musclerun.errors import LogFormatError

__all__ = [
    "Log",
    "LogRecoveryWarning",
    "LogWriter",
    "Stream",
    "StreamSpec",
    "log_summary",
    "read_log",
]

SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"

_MAGIC = b"\x89MCAP0\r\n"
_CDR_LE = b"\x00\x01\x00\x00"
_CDR_LE_U32 = 0x100  # _CDR_LE read as a little-endian uint32
# MCAP opcodes
_FOOTER = 0x02
_SCHEMA = 0x03
_CHANNEL = 0x04
_MESSAGE = 0x05
_CHUNK = 0x06
_MESSAGE_INDEX = 0x07
_CHUNK_INDEX = 0x08
_ATTACHMENT = 0x09
_ATTACHMENT_INDEX = 0x0A
_STATISTICS = 0x0B
_METADATA = 0x0C
_METADATA_INDEX = 0x0D
_FOOTER_RECORD_LEN = 9 + 20  # opcode + length + summary_start, summary_offset_start, crc
_MESSAGE_HEAD_LEN = 9 + 22  # opcode, length, channel id, sequence, log time, publish time
_MESSAGE_HEAD = struct.Struct("<BQH4xQ")  # opcode, length, channel id, (sequence), log time
_RECORD_HEAD = struct.Struct("<BQ")

_FIELD_RE = re.compile(r"^[a-z](?:[a-z0-9]|_(?!_))*(?<!_)$")
_SCHEMA_NAME_RE = re.compile(r"^[a-z][a-z0-9_]*/msg/[A-Z][A-Za-z0-9]*$")
_SCHEMA_LINE_RE = re.compile(r"^float64\[\]\s+([a-z][a-z0-9_]*)$")

FloatArray = npt.NDArray[np.float64]


class LogRecoveryWarning(UserWarning):
    """An unfinished or damaged log was read: only the messages that reached the disk."""


# --------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StreamSpec:
    """One logged stream: a topic whose messages hold fixed-length float64 vectors.

    Attributes:
        topic: MCAP topic, e.g. ``"/neurons"``; unique within a log.
        schema_name: ROS 2 message type, ``package/msg/Type``, e.g. ``"musclerun/msg/Neurons"``.
        fields: ``(field name, length)`` pairs in message order, e.g.
            ``(("x", 24), ("b", 24), ("y", 24))``. Names are lowercase snake_case; each field
            is a ``float64[]`` of exactly ``length >= 1`` elements in every message.
        names: element names (e.g. the 24 neuron or muscle names), kept in the channel
            metadata; free-form, not checked against the field lengths.
        units: optional unit per field name (e.g. ``{"position": "m"}``).
    """

    topic: str
    schema_name: str
    fields: tuple[tuple[str, int], ...]
    names: tuple[str, ...] = ()
    units: dict[str, str] = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        if not isinstance(self.topic, str) or not self.topic or self.topic != self.topic.strip():
            raise ValueError(f"stream topic must be a non-empty string, got {self.topic!r}")
        if not isinstance(self.schema_name, str) or not _SCHEMA_NAME_RE.match(self.schema_name):
            raise ValueError(
                f"{self.topic}: schema_name must look like 'package/msg/TypeName' "
                f"(package lowercase, type CamelCase), got {self.schema_name!r}"
            )
        fields = tuple((str(name), operator.index(n)) for name, n in self.fields)
        if not fields:
            raise ValueError(f"{self.topic}: a stream needs at least one field")
        seen: set[str] = set()
        for name, n in fields:
            if not _FIELD_RE.match(name):
                raise ValueError(
                    f"{self.topic}: field name {name!r} must be lowercase snake_case "
                    "(a-z, 0-9, single underscores, starting with a letter)"
                )
            if name in seen:
                raise ValueError(f"{self.topic}: duplicate field name {name!r}")
            if n < 1:
                raise ValueError(f"{self.topic}: field {name!r} needs length >= 1, got {n}")
            seen.add(name)
        units = dict(self.units)
        unknown = sorted(set(units) - seen)
        if unknown:
            raise ValueError(f"{self.topic}: units given for unknown fields {unknown}")
        object.__setattr__(self, "fields", fields)
        object.__setattr__(self, "names", tuple(str(s) for s in self.names))
        object.__setattr__(self, "units", {k: str(v) for k, v in units.items()})

    @property
    def schema_text(self) -> str:
        """The ROS 2 ``.msg`` definition, one ``float64[] name`` line per field."""
        return "".join(f"float64[] {name}\n" for name, _ in self.fields)

    @property
    def message_size(self) -> int:
        """Bytes of one CDR-encoded message (header included)."""
        return 4 + sum(8 + 8 * n for _, n in self.fields)


def _make_put(
    capacity: int, rows: list[tuple[memoryview, ...]], times: array[int], spill: Any
) -> Any:
    """The function ``put(time_ns, values)`` that buffers one message of a stream (fast path).

    ``rows[k]`` holds one float64 ``memoryview`` per field of row ``k`` of the stream's
    record buffer. ``put`` copies each field array into the next free row by memoryview
    slice assignment, which only accepts a buffer of exactly that structure: a 1-D native
    float64 array of the field's length (what the caller passes almost always). Anything
    else (another dtype or length, a list, a scalar, a 2-D array, a wrong number of fields)
    raises ``ValueError`` or ``TypeError``, and the caller retries with
    :meth:`_OutStream.put_checked` (numpy conversion, or an error that says what is wrong).
    Then ``time_ns`` is appended to ``times`` (an ``array("Q")``: it refuses floats with
    ``TypeError`` and values outside ``[0, 2**64)`` with ``OverflowError``); a row counts
    once its time is appended. When the buffer is full, ``spill()`` turns it into bytes
    first.

    The function is generated for the stream's number of fields (as ``dataclasses`` and
    ``namedtuple`` generate code): unrolled, a message costs ~30-40% less than with a loop
    over the fields, and this is the per-message cost of the log. The source is built from
    integers only.
    """
    k = len(rows[0])
    names = ", ".join(f"v{i}" for i in range(k))
    row = ", ".join(f"r{i}" for i in range(k))
    copies = "".join(f"        r{i}[:] = v{i}\n" for i in range(k))
    src = (
        "def make(rows, times, spill, capacity):\n"
        "    append = times.append\n"
        "    def put(time_ns, values):\n"
        f"        {names}, = values\n"
        "        n = len(times)\n"
        "        if n == capacity:\n"
        "            spill()\n"
        "            n = 0\n"
        f"        {row}, = rows[n]\n"
        f"{copies}"
        "        append(time_ns)\n"
        "    return put\n"
    )
    namespace: dict[str, Any] = {}
    exec(compile(src, f"<musclerun.record put of {k} fields>", "exec"), namespace)
    return namespace["make"](rows, times, spill, capacity)


class _OutStream:
    """The message records of one stream waiting for the next chunk.

    ``buf`` is a preallocated structured array of complete MCAP message records (opcode,
    length, channel id, sequence, log and publish time, then the CDR message: header, per
    field count + padding + float64 data; the layout of :func:`_record_dtype`). Everything
    but the field values, the sequence numbers and the times is filled in once. ``put``
    (see :func:`_make_put`) copies a message's values into the next row and appends its
    time to ``times``; the sequence numbers and times are filled in with numpy when the
    chunk ends (:meth:`take`), or when the buffer is full (:meth:`spill`: the rows become
    bytes that wait in ``segments``).
    """

    __slots__ = (
        "channel_id",
        "topic",
        "field_names",
        "lengths",
        "record_size",
        "buf",
        "rows",
        "capacity",
        "times",
        "taken",
        "segments",
        "put",
        "_bytes",
        "_seq",
        "_seq_col",
        "_log_col",
        "_pub_col",
        "_index",
        "_offsets",
        "_fields",
    )

    def __init__(self, channel_id: int, spec: StreamSpec, capacity: int) -> None:
        self.channel_id = channel_id
        self.topic = spec.topic
        self.field_names = tuple(name for name, _ in spec.fields)
        self.lengths = tuple(n for _, n in spec.fields)
        dtype = _record_dtype(self.lengths)
        self.record_size = size = dtype.itemsize
        assert size == _MESSAGE_HEAD_LEN + spec.message_size
        buf = np.zeros(capacity, dtype=dtype)
        buf["op"] = _MESSAGE
        buf["len"] = size - 9
        buf["chan"] = channel_id
        buf["cdr"] = _CDR_LE_U32
        for i, n in enumerate(self.lengths):
            buf[f"n{i}"] = n  # the CDR element count; the padding after it stays zero
        self.buf = buf
        self.capacity = capacity
        self.times = array("Q")  # log time of each buffered row
        self.taken = 0  # messages that left the buffer so far (sequence numbers 1, 2, ...)
        self.segments: list[tuple[bytes, npt.NDArray[np.uint64]]] = []  # spilled records
        self._bytes = buf.view(np.uint8).data
        self._seq = np.arange(1, capacity + 1, dtype=np.uint32)
        self._seq_col, self._log_col, self._pub_col = buf["seq"], buf["log"], buf["pub"]
        # message index entries (log time, offset in the chunk) of the buffered rows
        self._index = np.zeros((capacity, 2), dtype="<u8")
        self._offsets = np.arange(capacity, dtype=np.uint64) * np.uint64(size)
        self._fields = [buf[f"f{i}"] for i in range(len(self.lengths))]  # (capacity, n) each
        self.rows: list[tuple[Any, ...]] = []  # per-row field views: built by the first put
        self.put: Any = self._first_put

    def _first_put(self, time_ns: Any, values: Any) -> None:
        """Builds the fast ``put`` (:func:`_make_put`) on the first message, then uses it.

        Streams written only in blocks (:meth:`put_block`) never pay for the row views.
        """
        self.put = self.put_checked
        if sys.byteorder == "little":  # memoryview "d" is native; the records little-endian
            fields = self.buf.dtype.fields
            assert fields is not None
            size = self.record_size
            spans = [(fields[f"f{i}"][1], 8 * n) for i, n in enumerate(self.lengths)]
            self.rows = [
                tuple(self._bytes[r0 + a : r0 + a + b].cast("d") for a, b in spans)
                for r0 in range(0, self.capacity * size, size)
            ]
            self.put = _make_put(self.capacity, self.rows, self.times, self.spill)
        self.put(time_ns, values)

    def put_block(self, times: npt.NDArray[np.uint64], arrays: Sequence[FloatArray]) -> None:
        """Buffers ``len(times)`` messages at once: field ``i`` of message ``j`` is
        ``arrays[i][j]`` (checked by :meth:`LogWriter.write_block`)."""
        n, j = len(times), 0
        while j < n:
            k = len(self.times)
            if k == self.capacity:
                self.spill()
                k = 0
            m = min(n - j, self.capacity - k)
            for column, a in zip(self._fields, arrays, strict=True):
                column[k : k + m] = a[j : j + m]
            self.times.frombytes(times[j : j + m].tobytes())
            j += m

    def __len__(self) -> int:
        """Messages waiting for the chunk."""
        n = len(self.times)
        for _, t in self.segments:
            n += len(t)
        return n

    def _fill(self, n: int, times: npt.NDArray[np.uint64]) -> None:
        """Fills in the sequence numbers and ``times`` of the first ``n`` rows."""
        np.add(self._seq[:n], np.uint32(self.taken & 0xFFFFFFFF), out=self._seq_col[:n])
        self._log_col[:n] = times
        self._pub_col[:n] = times
        self.taken += n

    def spill(self) -> None:
        """Turns the buffered rows into bytes (kept in ``segments``) and empties the buffer."""
        n = len(self.times)
        if n:
            times = np.frombuffer(self.times, dtype=np.uint64).copy()
            self._fill(n, times)
            self.segments.append((self._bytes[: n * self.record_size].tobytes(), times))
            del self.times[:]

    def take(self, pos: int) -> tuple[list[bytes | memoryview], bytes, int, int, int]:
        """The stream's part of a chunk whose records start at offset ``pos``.

        Returns the records (a view of the buffer, valid until the next :attr:`put`, or
        spilled bytes), the message index entries (log time, offset) as bytes, the number of
        messages and their minimum and maximum log time. Empties the stream.
        """
        if not self.segments:
            n = len(self.times)
            times = np.frombuffer(self.times, dtype=np.uint64)
            self._fill(n, times)
            index = self._index[:n]
            index[:, 0] = times
            np.add(self._offsets[:n], np.uint64(pos), out=index[:, 1])
            t_min, t_max = int(times.min()), int(times.max())
            del times  # releases self.times, which can then shrink
            del self.times[:]
            parts: list[bytes | memoryview] = [self._bytes[: n * self.record_size]]
            return parts, index.tobytes(), n, t_min, t_max
        self.spill()
        segments, self.segments = self.segments, []
        all_times = np.concatenate([t for _, t in segments])
        n = len(all_times)
        entries = np.empty((n, 2), dtype="<u8")
        entries[:, 0] = all_times
        entries[:, 1] = np.arange(n, dtype=np.uint64) * np.uint64(self.record_size)
        entries[:, 1] += np.uint64(pos)
        records: list[bytes | memoryview] = [b for b, _ in segments]
        return records, entries.tobytes(), n, int(all_times.min()), int(all_times.max())

    def put_checked(self, time_ns: Any, values: Any) -> None:
        """``put`` for any input: converts the values with numpy, or says what is wrong."""
        try:
            count = len(values)
        except TypeError:
            raise ValueError(
                f"{self.topic}: values must be a sequence of {len(self.lengths)} field arrays "
                f"{self.field_names}, got {type(values).__name__}"
            ) from None
        if count != len(self.lengths):
            raise ValueError(
                f"{self.topic}: expected {len(self.lengths)} field arrays {self.field_names}, "
                f"got {count}"
            )
        arrays = []
        for name, n, v in zip(self.field_names, self.lengths, values, strict=True):
            try:
                shape = np.shape(v)
            except ValueError:
                shape = None  # a ragged nested sequence
            if shape != (n,):
                raise ValueError(
                    f"{self.topic}: field {name!r} needs shape ({n},), got shape {shape}"
                )
            try:
                arrays.append(np.asarray(v, dtype=np.float64))
            except (ValueError, TypeError):
                raise ValueError(
                    f"{self.topic}: field {name!r}: values are not convertible to float64"
                ) from None
        try:
            t = operator.index(time_ns)
        except TypeError:
            raise TypeError(
                f"{self.topic}: time_ns must be an integer (nanoseconds), got "
                f"{type(time_ns).__name__}"
            ) from None
        if not 0 <= t < 1 << 64:
            raise ValueError(f"{self.topic}: time_ns must be in [0, 2**64), got {t}")
        k = len(self.times)
        if k == self.capacity:
            self.spill()
            k = 0
        row = self.buf[k]
        for i, a in enumerate(arrays):
            row[f"f{i}"] = a
        self.times.append(t)


@functools.cache  # reading the package metadata costs ~1 ms: once per process
def _library_identifier() -> str:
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


def _serialize(*records: Any) -> bytes:
    """MCAP bytes of records (``mcap.records`` classes)."""
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return bytes(builder.end())


Compression = Literal["lz4", "zstd", "none"]  # a chunk compression of LogWriter
_RAW_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
_CHUNK_HEAD = struct.Struct("<BQQQQII")  # opcode, length, start, end, size, crc, name length
_MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel id, entries length
_FOOTER_HEAD = struct.Struct("<BQQQ")  # opcode, length, summary start, summary offset start
_NO_FLUSH = 1 << 62  # "messages until the next periodic flush" when there is none
_MAX_ROWS = 256  # rows buffered per stream before they are turned into bytes


class _ChunkWorker:
    """A thread that runs a writer's chunk jobs in order, one waiting at most
    (``LogWriter(background=True)``): a chunk can be queued while the one before is still
    being written. lz4, zlib and the file release the GIL, so the chunk is compressed and
    written while the caller computes."""

    def __init__(self) -> None:
        import queue
        import threading

        self._jobs: queue.Queue[Callable[[], None] | None] = queue.Queue(maxsize=1)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._loop, name="musclerun-log", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            job = self._jobs.get()
            try:
                if job is None:
                    return
                if self._error is None:  # after an error the rest is not written
                    job()
            except BaseException as e:  # raised in the caller's thread by _raise()
                self._error = e
            finally:
                self._jobs.task_done()

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def submit(self, job: Callable[[], None]) -> None:
        """Queues a job (waits while one is already waiting); raises an earlier job's error.

        Not waiting for the job being written matters where chunks end close together (a
        chunk full at ``chunk_size`` just before the flush interval ends the next): waiting
        for each chunk made a run that logs every physics step about 9% slower."""
        self._raise()
        self._jobs.put(job)

    def drain(self) -> None:
        """Waits until every queued job has run; raises a job's error."""
        self._jobs.join()
        self._raise()

    def stop(self) -> None:
        """Runs what is queued, then ends the thread (never raises)."""
        if self._thread.is_alive():
            self._jobs.put(None)
            self._thread.join()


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
        flush_interval_messages = math.ceil(flush_interval_messages)  # a flush at >= this
        chunk_size = math.floor(chunk_size)  # the chunk ends at > this
        if flush_interval_messages < 0:
            raise ValueError(f"flush_interval_messages must be >= 0, got {flush_interval_messages}")
        if chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
        if compression is None:
            compression = "lz4" if _compression_available("lz4") else "none"
        if compression not in ("lz4", "zstd", "none"):
            raise ValueError(f"compression must be 'lz4', 'zstd' or 'none', got {compression!r}")
        if compression != "none" and not _compression_available(compression):
            raise ValueError(f"compression {compression!r} needs a package that is not installed")
        self.compression: str = compression
        self._compression_name, self._compress = _compressor(compression)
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
        self._streams: dict[str, _OutStream] = {}
        self._raw_topics: dict[str, int] = {}
        self._raw_seq: dict[int, int] = {}
        # raw messages waiting for the chunk: their records, their bytes, and per channel the
        # message index entries (log time, offset among these records)
        self._raw_records: list[bytes] = []
        self._raw_bytes = 0
        self._raw_index: dict[int, array[int]] = {}
        for spec in streams:
            schema_id = self._register_schema(
                spec.schema_name, SCHEMA_ENCODING, spec.schema_text.encode()
            )
            metadata = {
                "names": json.dumps(list(spec.names)),
                "units": json.dumps(spec.units),
                "lengths": json.dumps(dict(spec.fields)),
            }
            channel_id = self._register_channel(spec.topic, MESSAGE_ENCODING, schema_id, metadata)
            limit = min(flush_interval_messages or _MAX_ROWS, chunk_size // spec.message_size + 1)
            self._streams[spec.topic] = _OutStream(channel_id, spec, max(1, min(_MAX_ROWS, limit)))
        self._stream_list = list(self._streams.values())
        self._max_record = max((s.record_size for s in self._stream_list), default=1)
        # the streams that accept writes, by topic (emptied by close())
        self._open: dict[str, _OutStream] = dict(self._streams)
        # write() counts this down and calls _check_chunk() at 0: the messages until the next
        # periodic flush, or fewer, so that the chunk cannot outgrow chunk_size unnoticed
        self._left = 0
        self._schedule(*self._chunk_fill())

        self._worker = _ChunkWorker() if background else None
        # keep: the streams' records by channel id, the metadata and attachments as written
        self._kept: dict[int, list[memoryview]] | None = {} if keep else None
        self._kept_metadata: dict[str, dict[str, str]] = {}
        self._kept_attachments: dict[str, bytes] = {}
        self._finished = False  # close() wrote the summary and footer

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[bytes] | None = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        self._size_at_close = 0
        try:
            self._emit(_MAGIC, _serialize(Header(profile="", library=_library_identifier())))
            self._file.flush()  # an unfinished file is at least recognisable as MCAP
        except BaseException:
            self._file.close()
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

    def _stream(self, topic: str) -> _OutStream:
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
        self, stream: _OutStream, times: npt.NDArray[np.uint64], arrays: Sequence[FloatArray]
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
        record = _RAW_MESSAGE_HEAD.pack(_MESSAGE, 22 + len(data), channel_id, seq, t, t) + data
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
            record = pack(_MESSAGE, 22 + len(data), channel_id, seq, t, t) + data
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
        head = _CHUNK_HEAD.pack(_CHUNK, chunk_length - 9, t_min, t_max, pos, crc, len(name))
        self._emit(head + name + struct.pack("<Q", compressed_size), *records)
        del parts, records  # the stream buffers may be reused now

        index_start = self._pos
        index_offsets: dict[int, int] = {}
        index_records: list[bytes] = []
        for channel_id, entries, n in indexes:
            index_offsets[channel_id] = index_start + sum(map(len, index_records))
            index_records.append(
                _MESSAGE_INDEX_HEAD.pack(_MESSAGE_INDEX, 6 + len(entries), channel_id, len(entries))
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
        group(_SCHEMA, self._schemas)
        group(_CHANNEL, self._channels)
        group(_STATISTICS, [statistics])
        group(_CHUNK_INDEX, self._chunk_indexes)
        group(_ATTACHMENT_INDEX, self._attachment_indexes)
        group(_METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in groups:
            offset.write(builder)
        summary = bytes(builder.end())
        footer = _FOOTER_HEAD.pack(_FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(footer, zlib.crc32(summary))
        return summary + footer + struct.pack("<I", crc) + _MAGIC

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
            s.topic: _decode_stream(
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


# --------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------


@dataclass
class Stream:
    """One topic of a log, decoded.

    Attributes:
        topic: the MCAP topic.
        names: element names from the channel metadata.
        time_s: ``(n,)`` simulation time of each message in seconds, ascending.
        fields: field name -> ``(n, length)`` float64 array, in schema order.
        units: field name -> unit string (fields without a unit are absent).
    """

    topic: str
    names: list[str]
    time_s: FloatArray
    fields: dict[str, FloatArray]
    units: dict[str, str]

    def __len__(self) -> int:
        return int(self.time_s.shape[0])


@dataclass
class Log:
    """A log read by :func:`read_log`.

    Attributes:
        path: the file.
        streams: topic -> decoded :class:`Stream`.
        metadata: metadata record name -> its string key/value pairs.
        attachments: attachment name -> bytes (of equal names, the last one).
        complete: ``False`` when the file had no valid footer/summary (writer killed before
            ``close()``, truncated, damaged) and its complete messages were recovered.
    """

    path: Path
    streams: dict[str, Stream]
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    complete: bool

    def stream(self, topic: str) -> Stream:
        """The stream of ``topic``; ``LogFormatError`` naming the file and topics if absent."""
        try:
            return self.streams[topic]
        except KeyError:
            raise LogFormatError(
                f"{self.path}: no topic {topic!r} in this log; topics present: "
                f"{sorted(self.streams) or 'none'}"
            ) from None


class _Corrupt(Exception):
    """Internal: a record of the file cannot be parsed."""


class _Inconsistent(LogFormatError):
    """The messages of a channel do not share one musclerun layout."""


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
        op, length = _RECORD_HEAD.unpack_from(mv, pos)
        end = pos + 9 + length
        if end > n:
            raise _Corrupt("record extends past the end of its chunk")
        if op == _MESSAGE:
            if length < 22:
                raise _Corrupt("message record too short")
            _, _, cid, t = _MESSAGE_HEAD.unpack_from(mv, pos)
            counts[cid] = counts.get(cid, 0) + 1
            if t_min is None or t < t_min:
                t_min = t
            if t_max is None or t > t_max:
                t_max = t
            if cid in sel.ids:
                parts.setdefault(cid, []).append(mv[pos:end])
        elif op == _SCHEMA:
            schema = _read_record(Schema, mv[pos + 9 : end])
            schemas.append(schema)
            raw.schemas[schema.id] = schema
        elif op == _CHANNEL:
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


def _read_indexed(
    f: IO[bytes], size: int, sel: _Selection, t0: int | None, t1: int | None
) -> _Raw | None:
    """Reads a finished file through its summary and indexes; None if that is not possible."""
    tail_len = _FOOTER_RECORD_LEN + 8
    if size < 8 + tail_len:
        return None
    f.seek(size - tail_len)
    tail = f.read(tail_len)
    if tail[-8:] != _MAGIC or _RECORD_HEAD.unpack_from(tail, 0) != (_FOOTER, 20):
        return None
    summary_start, _, summary_crc = struct.unpack_from("<QQI", tail, 9)
    footer_start = size - tail_len
    if summary_start == 0 or not 8 <= summary_start <= footer_start:
        return None
    f.seek(summary_start)
    summ = f.read(footer_start - summary_start)
    if summary_crc != 0 and zlib.crc32(tail[:25], zlib.crc32(summ)) != summary_crc:
        return None

    raw = _Raw(complete=True, indexed=True)
    chunk_indexes: list[ChunkIndex] = []
    metadata_indexes: list[MetadataIndex] = []
    attachment_indexes: list[AttachmentIndex] = []
    statistics: Statistics | None = None
    mv = memoryview(summ)
    pos = 0
    try:
        while pos < len(mv):
            op, length = _RECORD_HEAD.unpack_from(mv, pos)
            body = mv[pos + 9 : pos + 9 + length]
            if len(body) != length:
                return None
            if op == _SCHEMA:
                schema = _read_record(Schema, body)
                raw.schemas[schema.id] = schema
            elif op == _CHANNEL:
                channel = _read_record(Channel, body)
                raw.channels[channel.id] = channel
            elif op == _CHUNK_INDEX:
                chunk_indexes.append(_read_record(ChunkIndex, body))
            elif op == _METADATA_INDEX:
                metadata_indexes.append(_read_record(MetadataIndex, body))
            elif op == _ATTACHMENT_INDEX:
                attachment_indexes.append(_read_record(AttachmentIndex, body))
            elif op == _STATISTICS:
                statistics = _read_record(Statistics, body)
            pos += 9 + length
    except (McapError, struct.error, UnicodeDecodeError, ValueError):
        return None
    if statistics is None or (statistics.message_count > 0 and not chunk_indexes):
        return None  # no usable index: a linear scan reads it (still complete)
    for channel in raw.channels.values():
        sel.add_channel(channel, raw.schemas)
    raw.counts = {cid: n for cid, n in statistics.channel_message_counts.items() if n}
    if statistics.message_count > 0:
        raw.start_ns, raw.end_ns = statistics.message_start_time, statistics.message_end_time
    raw.metadata_names = [m.name for m in metadata_indexes]
    raw.attachment_names = [a.name for a in attachment_indexes]
    if not sel.collect:
        return raw

    for mi in metadata_indexes:
        f.seek(mi.offset)
        rec = f.read(mi.length)
        if len(rec) < 9 or rec[0] != _METADATA:
            raise _Corrupt(f"metadata index of {mi.name!r} points to no metadata record")
        meta = _read_record(Metadata, memoryview(rec)[9:])
        raw.metadata[meta.name] = meta.metadata
    for ai in attachment_indexes:
        f.seek(ai.offset)
        rec = f.read(ai.length)
        if len(rec) < 13 or rec[0] != _ATTACHMENT:
            raise _Corrupt(f"attachment index of {ai.name!r} points to no attachment record")
        attachment_name, attachment_data = _attachment(memoryview(rec)[9:])
        raw.attachments[attachment_name] = attachment_data

    for ci in sorted(chunk_indexes, key=lambda c: c.chunk_start_offset):
        if t0 is not None and ci.message_end_time < t0:
            continue
        if t1 is not None and ci.message_start_time > t1:
            continue
        offsets = ci.message_index_offsets
        if offsets and not any(cid in sel.ids for cid in offsets):
            continue
        if ci.chunk_start_offset + ci.chunk_length + ci.message_index_length > size:
            raise _Corrupt("chunk index points past the end of the file")
        f.seek(ci.chunk_start_offset)
        chunk_rec = memoryview(f.read(ci.chunk_length + ci.message_index_length))
        if len(chunk_rec) < ci.chunk_length or _RECORD_HEAD.unpack_from(chunk_rec, 0) != (
            _CHUNK,
            ci.chunk_length - 9,
        ):
            raise _Corrupt(f"chunk index points to no chunk at byte {ci.chunk_start_offset}")
        data, _, _ = _chunk_payload(chunk_rec[9 : ci.chunk_length])
        if not offsets:
            # no message index: scan the chunk; keep its bytes, not its counts (from statistics)
            _split_chunk(
                data, _Raw(schemas=raw.schemas, channels=raw.channels, blobs=raw.blobs), sel
            )
            continue
        cmv = memoryview(data)
        for cid, index_offset in offsets.items():
            if cid not in sel.ids:
                continue
            index_times, msg_offsets = _message_index(
                chunk_rec, index_offset - ci.chunk_start_offset, cid
            )
            if not msg_offsets:
                continue
            first, count = msg_offsets[0], len(msg_offsets)
            (length,) = struct.unpack_from("<Q", cmv, first + 1)
            rsize = 9 + length
            if msg_offsets == list(range(first, first + rsize * count, rsize)):
                # back to back (as LogWriter writes them): the bytes of the join below, in
                # one copy
                blob = bytes(cmv[first : first + rsize * count])
            else:
                blob = b"".join([cmv[o : o + rsize] for o in msg_offsets])
            if rsize < _MESSAGE_HEAD_LEN or len(blob) != rsize * count:
                raise _Corrupt(f"message index of channel {cid} points past its chunk")
            # (one log time per index entry: the shapes match)
            if not (np.frombuffer(blob, dtype=_log_time_dtype(rsize))["log"] == index_times).all():
                raise _Corrupt(f"message index of channel {cid} does not match its messages")
            raw.blobs.setdefault(cid, []).append(blob)
    return raw


def _message_index(rec: memoryview, pos: int, cid: int) -> tuple[npt.NDArray[np.uint64], list[int]]:
    """Log times and offsets (into the uncompressed chunk) of a channel's messages."""
    try:
        op, length, index_cid, nbytes = struct.unpack_from("<BQHI", rec, pos)
    except struct.error:
        raise _Corrupt("message index offset out of range") from None
    if op != _MESSAGE_INDEX or index_cid != cid or nbytes % 16 or pos + 15 + nbytes > len(rec):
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
    _FOOTER: "footer",
    _SCHEMA: "schema",
    _CHANNEL: "channel",
    _MESSAGE: "message",
    _CHUNK: "chunk",
    _MESSAGE_INDEX: "message index",
    _ATTACHMENT: "attachment",
    _METADATA: "metadata",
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
        op, length = _RECORD_HEAD.unpack(head)
        name = _OP_NAMES.get(op, f"opcode {op:#x}")
        if length > size - offset - 9:
            raw.problem = f"{name} record at byte {offset} cut off ({size - offset} bytes left)"
            break
        body = memoryview(f.read(length))
        if len(body) != length:
            raw.problem = f"{name} record at byte {offset} cut off"
            break
        try:
            if op == _CHUNK:
                data, _, _ = _chunk_payload(body)
                _split_chunk(data, raw, sel)
            elif op == _MESSAGE:  # a message outside chunks
                if length < 22:
                    raise _Corrupt("message record too short")
                cid, t = struct.unpack_from("<H4xQ", body, 0)
                raw.counts[cid] = raw.counts.get(cid, 0) + 1
                _note_time(raw, t)
                if cid in sel.ids:
                    raw.blobs.setdefault(cid, []).append(head + bytes(body))
            elif op == _SCHEMA:
                schema = _read_record(Schema, body)
                raw.schemas[schema.id] = schema
            elif op == _CHANNEL:
                channel = _read_record(Channel, body)
                raw.channels[channel.id] = channel
                sel.add_channel(channel, raw.schemas)
            elif op == _METADATA:
                meta = _read_record(Metadata, body)
                raw.metadata[meta.name] = meta.metadata
                raw.metadata_names.append(meta.name)
            elif op == _ATTACHMENT:
                attachment_name, attachment_data = _attachment(body)
                raw.attachments[attachment_name] = attachment_data
                raw.attachment_names.append(attachment_name)
            elif op == _FOOTER:
                raw.complete = f.read(8) == _MAGIC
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
    if head != _MAGIC:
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


def _json_metadata(path: Path, channel: Channel, key: str, default: Any) -> Any:
    text = channel.metadata.get(key)
    if text is None:
        return default
    try:
        value = json.loads(text)
    except ValueError:
        raise LogFormatError(
            f"{path}: {channel.topic}: channel metadata {key!r} is not valid JSON"
        ) from None
    if not isinstance(value, type(default)):
        raise LogFormatError(
            f"{path}: {channel.topic}: channel metadata {key!r} is not a JSON "
            f"{'list' if isinstance(default, list) else 'object'}"
        )
    return value


def _lengths_metadata(channel: Channel) -> dict[str, int]:
    """Field lengths from the channel metadata (empty where absent or unreadable)."""
    try:
        value = json.loads(channel.metadata.get("lengths", "{}"))
        return {str(k): int(v) for k, v in value.items()}
    except (ValueError, TypeError, AttributeError):
        return {}


def _record_dtype(lengths: Sequence[int]) -> np.dtype[Any]:
    """numpy dtype of a whole message record (MCAP header + CDR) of a musclerun stream."""
    spec: list[tuple[Any, ...]] = [
        ("op", "u1"),
        ("len", "<u8"),
        ("chan", "<u2"),
        ("seq", "<u4"),
        ("log", "<u8"),
        ("pub", "<u8"),
        ("cdr", "<u4"),
    ]
    for i, n in enumerate(lengths):
        spec += [(f"n{i}", "<u4"), (f"p{i}", "<u4"), (f"f{i}", "<f8", (n,))]
    return np.dtype(spec)


@functools.lru_cache(maxsize=64)
def _stream_dtype(lengths: tuple[int, ...]) -> np.dtype[Any]:
    """:func:`_record_dtype` of a stream's field lengths, made once per layout (the same in
    every log of a model)."""
    return _record_dtype(lengths)


def _layout(first: bytes, nfields: int) -> list[int] | None:
    """Field lengths from the CDR counts of a message record; None if not our layout."""
    (length,) = struct.unpack_from("<Q", first, 1)
    payload = first[_MESSAGE_HEAD_LEN : 9 + length]
    if payload[:4] != _CDR_LE:
        return None
    lengths: list[int] = []
    pos = 0  # relative to the end of the CDR header
    body = payload[4:]
    for _ in range(nfields):
        pos = (pos + 3) & ~3
        if pos + 4 > len(body):
            return None
        (n,) = struct.unpack_from("<I", body, pos)
        pos = ((pos + 4 + 7) & ~7) + 8 * n
        if n < 1:
            return None
        lengths.append(n)
    return lengths if pos == len(body) else None


def _decode_stream(
    path: Path,
    channel: Channel,
    field_names: list[str],
    blobs: list[bytes],
    t0: int | None,
    t1: int | None,
) -> Stream:
    topic = channel.topic
    names = [str(s) for s in _json_metadata(path, channel, "names", [])]
    units = {str(k): str(v) for k, v in _json_metadata(path, channel, "units", {}).items()}
    blob = blobs[0] if len(blobs) == 1 else b"".join(blobs)
    if not blob:
        lengths_meta = _lengths_metadata(channel)
        return Stream(
            topic=topic,
            names=names,
            time_s=np.empty(0),
            fields={k: np.empty((0, lengths_meta.get(k, 0))) for k in field_names},
            units=units,
        )
    lengths = _layout(blob, len(field_names))
    if lengths is None:
        raise _Inconsistent(
            f"{path}: {topic}: messages do not have the musclerun CDR layout "
            f"(float64[] fields {field_names})"
        )
    dtype = _stream_dtype(tuple(lengths))
    if len(blob) % dtype.itemsize:
        raise _Inconsistent(f"{path}: {topic}: messages differ in size (field lengths changed)")
    arr = np.frombuffer(blob, dtype=dtype)
    ok = (
        bool((arr["op"] == _MESSAGE).all())
        and bool((arr["len"] == dtype.itemsize - 9).all())
        and bool((arr["chan"] == channel.id).all())
        and bool((arr["cdr"] == _CDR_LE_U32).all())
    )
    ok = ok and all(bool((arr[f"n{i}"] == n).all()) for i, n in enumerate(lengths))
    if not ok:
        raise _Inconsistent(f"{path}: {topic}: messages differ in layout (field lengths changed)")
    times = arr["log"].astype(np.int64)
    index: npt.NDArray[np.intp] | None = None
    if times.size > 1 and bool(np.any(times[1:] < times[:-1])):
        index = np.argsort(times, kind="stable")
    if t0 is not None or t1 is not None:
        keep = np.ones(times.shape, dtype=bool)
        if t0 is not None:
            keep &= times >= t0
        if t1 is not None:
            keep &= times <= t1
        if not keep.all():
            index = np.flatnonzero(keep) if index is None else index[keep[index]]
    if index is not None:
        times = times[index]
        fields = {k: arr[f"f{i}"][index].astype(np.float64) for i, k in enumerate(field_names)}
    else:
        fields = {k: arr[f"f{i}"].astype(np.float64) for i, k in enumerate(field_names)}
    return Stream(topic=topic, names=names, time_s=times / 1e9, fields=fields, units=units)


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
        streams[topic] = _decode_stream(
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
    except _Inconsistent:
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
        lengths = _lengths_metadata(channel)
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
