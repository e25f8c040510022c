"""The musclerun log: MCAP files of float64 streams, written and read.

This package is the only place that knows the format. Its modules:

* :mod:`~musclerun.record.layout`: the format (described there), :class:`StreamSpec`, the
  encodings, opcodes and record heads, the compression names, a message record's layout;
* :mod:`~musclerun.record.buffer`: one stream's message records waiting for the next chunk;
* :mod:`~musclerun.record.chunk_worker`: the thread that writes chunks in the background;
* :mod:`~musclerun.record.writer`: :class:`LogWriter`;
* :mod:`~musclerun.record.decode`: :class:`Log`, :class:`Stream` and the decoding of a
  stream's message records;
* :mod:`~musclerun.record.reader`: :func:`read_log` (through the indexes, or a scan that
  recovers unfinished files), :func:`log_summary`, :func:`check_musclerun_log`.
"""

from musclerun.record.decode import Log, Stream
from musclerun.record.layout import Compression, StreamSpec
from musclerun.record.reader import (
    LogRecoveryWarning,
    check_musclerun_log,
    log_summary,
    read_log,
)
from musclerun.record.writer import LogWriter, library_identifier

__all__ = [
    "Compression",
    "Log",
    "LogRecoveryWarning",
    "LogWriter",
    "Stream",
    "StreamSpec",
    "check_musclerun_log",
    "library_identifier",
    "log_summary",
    "read_log",
]
