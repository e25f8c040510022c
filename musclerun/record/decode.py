"""A decoded log (:class:`Log`, :class:`Stream`) and the decoding of a stream's message
records into arrays, with numpy, a whole topic at once (the reader's and
:meth:`~musclerun.record.LogWriter.kept_log`'s)."""

from __future__ import annotations

import functools
import json
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from mcap.records import Channel

from musclerun.errors import LogFormatError
from musclerun.record.layout import (
    CDR_LE,
    CDR_LE_U32,
    MESSAGE_HEAD_LEN,
    OP_MESSAGE,
    FloatArray,
    record_dtype,
)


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


class InconsistentStream(LogFormatError):
    """The messages of a channel do not share one musclerun layout."""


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


def lengths_metadata(channel: Channel) -> dict[str, int]:
    """Field lengths from the channel metadata (empty where absent or unreadable)."""
    try:
        value = json.loads(channel.metadata.get("lengths", "{}"))
        return {str(k): int(v) for k, v in value.items()}
    except (ValueError, TypeError, AttributeError):
        return {}


@functools.lru_cache(maxsize=64)
def _stream_dtype(lengths: tuple[int, ...]) -> np.dtype[Any]:
    """:func:`record_dtype` of a stream's field lengths, made once per layout (the same in
    every log of a model)."""
    return record_dtype(lengths)


def _layout(first: bytes, nfields: int) -> list[int] | None:
    """Field lengths from the CDR counts of a message record; None if not our layout."""
    (length,) = struct.unpack_from("<Q", first, 1)
    payload = first[MESSAGE_HEAD_LEN : 9 + length]
    if payload[:4] != CDR_LE:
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


def decode_stream(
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
        lengths_meta = lengths_metadata(channel)
        return Stream(
            topic=topic,
            names=names,
            time_s=np.empty(0),
            fields={k: np.empty((0, lengths_meta.get(k, 0))) for k in field_names},
            units=units,
        )
    lengths = _layout(blob, len(field_names))
    if lengths is None:
        raise InconsistentStream(
            f"{path}: {topic}: messages do not have the musclerun CDR layout "
            f"(float64[] fields {field_names})"
        )
    dtype = _stream_dtype(tuple(lengths))
    if len(blob) % dtype.itemsize:
        raise InconsistentStream(
            f"{path}: {topic}: messages differ in size (field lengths changed)"
        )
    arr = np.frombuffer(blob, dtype=dtype)
    ok = (
        bool((arr["op"] == OP_MESSAGE).all())
        and bool((arr["len"] == dtype.itemsize - 9).all())
        and bool((arr["chan"] == channel.id).all())
        and bool((arr["cdr"] == CDR_LE_U32).all())
    )
    ok = ok and all(bool((arr[f"n{i}"] == n).all()) for i, n in enumerate(lengths))
    if not ok:
        raise InconsistentStream(
            f"{path}: {topic}: messages differ in layout (field lengths changed)"
        )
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
