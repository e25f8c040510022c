"""The message records of one stream that wait for the writer's next chunk.

:class:`StreamBuffer` keeps a stream's messages as complete MCAP message records in a
preallocated numpy buffer (the layout of :func:`~musclerun.record.layout.record_dtype`);
:func:`make_put` generates the per-message copy into it, the log's cost per message.
"""

from __future__ import annotations

import operator
import sys
from array import array
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.record.layout import (
    CDR_LE_U32,
    MESSAGE_HEAD_LEN,
    OP_MESSAGE,
    FloatArray,
    StreamSpec,
    record_dtype,
)


def make_put(
    capacity: int, rows: list[tuple[memoryview, ...]], times: array[int], spill: Any
) -> Any:
    """The function ``put(time_ns, values)`` that buffers one message of a stream (fast path).

    ``rows[k]`` holds one float64 ``memoryview`` per field of row ``k`` of the stream's
    record buffer. ``put`` copies each field array into the next free row by memoryview
    slice assignment, which only accepts a buffer of exactly that structure: a 1-D native
    float64 array of the field's length (what the caller passes almost always). Anything
    else (another dtype or length, a list, a scalar, a 2-D array, a wrong number of fields)
    raises ``ValueError`` or ``TypeError``, and the caller retries with
    :meth:`StreamBuffer.put_checked` (numpy conversion, or an error that says what is wrong).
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


class StreamBuffer:
    """The message records of one stream waiting for the next chunk.

    ``buf`` is a preallocated structured array of complete MCAP message records (opcode,
    length, channel id, sequence, log and publish time, then the CDR message: header, per
    field count + padding + float64 data; the layout of :func:`record_dtype`). Everything
    but the field values, the sequence numbers and the times is filled in once. ``put``
    (see :func:`make_put`) copies a message's values into the next row and appends its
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
        dtype = record_dtype(self.lengths)
        self.record_size = size = dtype.itemsize
        assert size == MESSAGE_HEAD_LEN + spec.message_size
        buf = np.zeros(capacity, dtype=dtype)
        buf["op"] = OP_MESSAGE
        buf["len"] = size - 9
        buf["chan"] = channel_id
        buf["cdr"] = CDR_LE_U32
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
        """Builds the fast ``put`` (:func:`make_put`) on the first message, then uses it.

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
            self.put = make_put(self.capacity, self.rows, self.times, self.spill)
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
