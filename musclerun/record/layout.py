"""The musclerun log format: what the writer and the reader share.

A log is an MCAP file in which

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
(``mcap-ros2-support``) decodes them. This module holds the stream declaration
(:class:`StreamSpec`), the encodings, the MCAP opcodes and record heads both sides parse,
the compression names and the numpy layout of a whole message record
(:func:`record_dtype`).
"""

from __future__ import annotations

import operator
import re
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"

MAGIC = b"\x89MCAP0\r\n"
CDR_LE = b"\x00\x01\x00\x00"
CDR_LE_U32 = 0x100  # CDR_LE read as a little-endian uint32
# MCAP opcodes
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_ATTACHMENT = 0x09
OP_ATTACHMENT_INDEX = 0x0A
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
FOOTER_RECORD_LEN = 9 + 20  # opcode + length + summary_start, summary_offset_start, crc
MESSAGE_HEAD_LEN = 9 + 22  # opcode, length, channel id, sequence, log time, publish time
MESSAGE_HEAD = struct.Struct("<BQH4xQ")  # opcode, length, channel id, (sequence), log time
RECORD_HEAD = struct.Struct("<BQ")

_FIELD_RE = re.compile(r"^[a-z](?:[a-z0-9]|_(?!_))*(?<!_)$")
_SCHEMA_NAME_RE = re.compile(r"^[a-z][a-z0-9_]*/msg/[A-Z][A-Za-z0-9]*$")

FloatArray = npt.NDArray[np.float64]
Compression = Literal["lz4", "zstd", "none"]  # a chunk compression of LogWriter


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


def record_dtype(lengths: Sequence[int]) -> np.dtype[Any]:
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
