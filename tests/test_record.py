"""Tests of the MCAP log format (musclerun.record) on real files."""

from __future__ import annotations

import io
import json
import shutil
import signal
import struct
import subprocess
import sys
import textwrap
import warnings
import zlib
from pathlib import Path
from typing import Any, NoReturn

import lz4.frame
import numpy as np
import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Channel as McapChannel
from mcap.records import Chunk, ChunkIndex, Footer, Message, MessageIndex
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

from musclerun.errors import LogFormatError
from musclerun.record import (
    Log,
    LogRecoveryWarning,
    LogWriter,
    StreamSpec,
    check_musclerun_log,
    log_summary,
    read_log,
    reader,
)

NEURON_NAMES = tuple(f"n{i}" for i in range(24))
SPECS = (
    StreamSpec(
        "/neurons",
        "musclerun/msg/Neurons",
        (("x", 24), ("b", 24), ("y", 24)),
        NEURON_NAMES,
        {"x": "1", "y": "1"},
    ),
    StreamSpec(
        "/body",
        "musclerun/msg/BodyPose",
        (("position", 3), ("orientation", 4)),
        ("torso",),
        {"position": "m"},
    ),
    StreamSpec("/energy", "musclerun/msg/Scalar", (("value", 1),), ("energy",)),
)

Written = dict[str, tuple[list[int], list[list[np.ndarray]]]]  # topic -> (times, values)


def _write(
    writer: LogWriter,
    steps: range,
    rng: np.random.Generator,
    written: Written,
    dt_ns: int = 10_000_000,
) -> None:
    """Writes one message per spec and step, remembering what was written."""
    for k in steps:
        for spec in SPECS:
            values = [rng.standard_normal(n) for _, n in spec.fields]
            writer.write(spec.topic, k * dt_ns, values)
            times, rows = written.setdefault(spec.topic, ([], []))
            times.append(k * dt_ns)
            rows.append(values)


def _assert_stream_equals(log: Log, written: Written, count: int | None = None) -> None:
    """Each stream equals the first ``count`` written messages (all when None)."""
    for spec in SPECS:
        times, rows = written[spec.topic]
        n = len(times) if count is None else count
        stream = log.stream(spec.topic)
        np.testing.assert_array_equal(stream.time_s, np.array(times[:n]) / 1e9)
        assert list(stream.fields) == [name for name, _ in spec.fields]
        for i, (name, length) in enumerate(spec.fields):
            got = stream.fields[name]
            assert got.shape == (n, length)
            assert got.dtype == np.float64
            np.testing.assert_array_equal(got, np.array([r[i] for r in rows[:n]]).reshape(n, -1))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def finished_log(tmp_path: Path, rng: np.random.Generator) -> tuple[Path, Written]:
    path = tmp_path / "runs" / "a" / "log.mcap"
    written: Written = {}
    with LogWriter(path, SPECS, flush_interval_messages=60) as w:
        w.add_metadata("config", {"seed": "1", "name": "tripod"})
        _write(w, range(200), rng, written)
    return path, written


@pytest.mark.parametrize("compression", ["none", "lz4", "zstd"])
def test_round_trip_exact(tmp_path: Path, rng: np.random.Generator, compression: str) -> None:
    path = tmp_path / "sub" / "dir" / "log.mcap"  # parent directories are created
    written: Written = {}
    with LogWriter(path, SPECS, compression=compression, chunk_size=20_000) as w:  # type: ignore[arg-type]
        assert w.compression == compression
        _write(w, range(500), rng, written)
    assert w.bytes_written == path.stat().st_size
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a finished file reads without recovery warnings
        log = read_log(path)
    assert log.complete
    assert set(log.streams) == {s.topic for s in SPECS}
    _assert_stream_equals(log, written)
    neurons = log.stream("/neurons")
    assert neurons.names == list(NEURON_NAMES)
    assert neurons.units == {"x": "1", "y": "1"}
    assert log.stream("/body").units == {"position": "m"}
    assert log.stream("/energy").units == {}


def test_bytes_written_grows_and_file_size_per_message(tmp_path: Path) -> None:
    spec = StreamSpec("/s", "musclerun/msg/Five", tuple((f"f{i}", 24) for i in range(5)))
    path = tmp_path / "log.mcap"
    with LogWriter(path, [spec], compression="none", flush_interval_messages=100) as w:
        start = w.bytes_written
        for k in range(1000):
            w.write("/s", k, [np.full(24, float(k))] * 5)
        assert w.bytes_written > start + 900 * spec.message_size
    size = path.stat().st_size
    assert spec.message_size == 4 + 5 * (8 + 24 * 8)
    # message record: 31 bytes of MCAP header + CDR; plus index (16 bytes) per message
    per_message = size / 1000
    assert spec.message_size + 31 < per_message < spec.message_size + 31 + 16 + 20


def test_independent_ros2_decoder(finished_log: tuple[Path, Written]) -> None:
    path, written = finished_log
    seen: dict[str, int] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            spec = next(s for s in SPECS if s.topic == channel.topic)
            assert schema is not None and schema.name == spec.schema_name
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert json.loads(channel.metadata["names"]) == list(spec.names)
            i = seen.get(channel.topic, 0)
            seen[channel.topic] = i + 1
            times, rows = written[channel.topic]
            assert message.log_time == message.publish_time == times[i]
            for j, (name, _) in enumerate(spec.fields):
                np.testing.assert_array_equal(np.asarray(getattr(decoded, name)), rows[i][j])
    assert seen == {topic: len(t) for topic, (t, _) in written.items()}


def test_metadata_and_attachments_round_trip(tmp_path: Path, rng: np.random.Generator) -> None:
    path = tmp_path / "log.mcap"
    blob = bytes(range(256)) * 10
    with LogWriter(path, SPECS) as w:
        w.add_metadata("config", {"seed": "7", "text": "ünïcode ✓"})
        w.add_attachment("model.xml", b"<mujoco/>", "application/xml")
        _write(w, range(10), rng, {})
        w.add_metadata("result", {"distance_m": "0.31"})
        w.add_attachment("raw.bin", blob, "application/octet-stream")
    log = read_log(path)
    assert log.metadata == {
        "config": {"seed": "7", "text": "ünïcode ✓"},
        "result": {"distance_m": "0.31"},
    }
    assert log.attachments == {"model.xml": b"<mujoco/>", "raw.bin": blob}


def test_time_window(tmp_path: Path, rng: np.random.Generator) -> None:
    path = tmp_path / "log.mcap"
    written: Written = {}
    with LogWriter(path, SPECS, flush_interval_messages=30) as w:  # many small chunks
        _write(w, range(300), rng, written)
    log = read_log(path, ["/neurons", "/body"], start_s=0.5, end_s=1.25)
    assert set(log.streams) == {"/neurons", "/body"}
    times, rows = written["/neurons"]
    keep = [i for i, t in enumerate(times) if 500_000_000 <= t <= 1_250_000_000]
    assert len(keep) == 76  # both ends inclusive
    stream = log.stream("/neurons")
    np.testing.assert_array_equal(stream.time_s, np.array([times[i] for i in keep]) / 1e9)
    np.testing.assert_array_equal(stream.fields["b"], np.array([rows[i][1] for i in keep]))
    assert len(read_log(path, start_s=2.0).stream("/body")) == 100
    assert len(read_log(path, end_s=0.0).stream("/body")) == 1
    empty = read_log(path, start_s=10.0).stream("/body")
    assert empty.fields["orientation"].shape == (0, 4) and empty.time_s.shape == (0,)
    with pytest.raises(ValueError, match="after end_s"):
        read_log(path, start_s=2.0, end_s=1.0)


def test_out_of_order_times_are_sorted(tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    spec = SPECS[2]
    with LogWriter(path, [spec]) as w:
        for t in (30, 10, 20):
            w.write(spec.topic, t, [np.array([float(t)])])
    stream = read_log(path).stream(spec.topic)
    np.testing.assert_array_equal(stream.time_s, [10e-9, 20e-9, 30e-9])
    np.testing.assert_array_equal(stream.fields["value"][:, 0], [10.0, 20.0, 30.0])


def test_unfinished_file_recovers_everything_flushed(
    tmp_path: Path, rng: np.random.Generator
) -> None:
    path = tmp_path / "log.mcap"
    crashed = tmp_path / "crashed.mcap"
    before_flush = tmp_path / "before_flush.mcap"
    written: Written = {}
    w = LogWriter(path, SPECS, flush_interval_messages=0, chunk_size=10**9)
    try:
        w.add_metadata("config", {"seed": "3"})
        w.add_attachment("model.xml", b"<mujoco/>", "application/xml")
        _write(w, range(120), rng, written)
        shutil.copyfile(path, before_flush)  # nothing flushed yet: messages still in memory
        w.flush()
        shutil.copyfile(path, crashed)  # the process "dies" here: no close(), no summary
        _write(w, range(120, 150), rng, written)  # not flushed, lost in the crash
    finally:
        w.close()

    with pytest.warns(
        LogRecoveryWarning, match=r"recovered 360 complete messages up to t = 1\.19 s"
    ):
        log = read_log(crashed)
    assert not log.complete
    _assert_stream_equals(log, written, count=120)
    assert log.metadata == {"config": {"seed": "3"}}
    assert log.attachments == {"model.xml": b"<mujoco/>"}

    summary = log_summary(crashed)
    assert summary["complete"] is False
    assert summary["message_count"] == 360
    assert summary["topics"]["/body"]["messages"] == 120
    assert summary["topics"]["/body"]["fields"] == {"position": 3, "orientation": 4}
    assert (summary["start_s"], summary["end_s"]) == (0.0, 1.19)
    assert summary["metadata"] == ["config"] and summary["attachments"] == ["model.xml"]

    with pytest.warns(LogRecoveryWarning, match="recovered 0 complete messages"):
        nothing = read_log(before_flush)
    assert not nothing.complete and nothing.streams == {}
    with pytest.raises(LogFormatError, match="unfinished"):
        read_log(before_flush, ["/neurons"])

    full = read_log(path)  # the writer's own file, finished by close()
    assert full.complete
    _assert_stream_equals(full, written)


def test_killed_writer_process(tmp_path: Path) -> None:
    """A real SIGKILL after flush(): everything flushed is recovered."""
    path = tmp_path / "killed.mcap"
    script = textwrap.dedent(
        f"""
        import os, signal
        import numpy as np
        from musclerun.record import LogWriter, StreamSpec
        spec = StreamSpec("/s", "musclerun/msg/S", (("a", 2), ("b", 5)))
        w = LogWriter({str(path)!r}, [spec], flush_interval_messages=0, chunk_size=10**9)
        for k in range(100):
            w.write("/s", k * 1000, [np.full(2, k), np.arange(5.0) + k])
        w.flush()
        for k in range(100, 150):
            w.write("/s", k * 1000, [np.full(2, k), np.arange(5.0) + k])
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()
    with pytest.warns(
        LogRecoveryWarning, match=r"recovered 100 complete messages up to t = 9\.9e-05 s"
    ):
        log = read_log(path)
    assert not log.complete
    stream = log.stream("/s")
    np.testing.assert_array_equal(stream.time_s, np.arange(100) * 1000 / 1e9)
    np.testing.assert_array_equal(
        stream.fields["a"], np.repeat(np.arange(100.0), 2).reshape(100, 2)
    )
    np.testing.assert_array_equal(stream.fields["b"], np.arange(5.0) + np.arange(100.0)[:, None])


def test_periodic_flush_limits_loss(tmp_path: Path, rng: np.random.Generator) -> None:
    path = tmp_path / "log.mcap"
    crashed = tmp_path / "crashed.mcap"
    written: Written = {}
    with LogWriter(path, SPECS, flush_interval_messages=30, chunk_size=10**9) as w:
        _write(w, range(25), rng, written)  # 75 messages: two automatic flushes (60)
        shutil.copyfile(path, crashed)
    with pytest.warns(LogRecoveryWarning, match="recovered 60 complete messages"):
        log = read_log(crashed)
    _assert_stream_equals(log, written, count=20)


def _chunk_offsets(path: Path) -> list[tuple[int, int]]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return [(c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes]


def test_truncated_finished_file(finished_log: tuple[Path, Written], tmp_path: Path) -> None:
    path, written = finished_log
    chunks = _chunk_offsets(path)
    assert len(chunks) == 10  # 600 messages, flushed every 60
    start, length = chunks[-1]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: start + length // 2])  # summary + half the last chunk
    with pytest.warns(LogRecoveryWarning, match="recovered 540 complete messages up to t = 1.79"):
        log = read_log(cut)
    assert not log.complete
    _assert_stream_equals(log, written, count=180)
    assert log.metadata == {"config": {"seed": "1", "name": "tripod"}}


def test_any_truncation_gives_a_prefix(finished_log: tuple[Path, Written], tmp_path: Path) -> None:
    path, written = finished_log
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    ends = [e for e in (s + n for s, n in _chunk_offsets(path))]
    for size in [*np.linspace(8, len(data) - 1, 97).astype(int), *ends]:
        cut.write_bytes(data[:size])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            log = read_log(cut)
        assert [w.category for w in caught] == [LogRecoveryWarning]
        assert not log.complete
        counts = {len(s) for s in log.streams.values()}
        n = counts.pop() if counts else 0
        assert not counts  # all streams cut at the same step (whole chunks)
        assert n % 20 == 0  # whole chunks of 60 messages = 20 steps
        if log.streams:
            _assert_stream_equals(log, written, count=n)


def test_damaged_bytes_give_the_written_data_or_a_log_format_error(
    finished_log: tuple[Path, Written], tmp_path: Path
) -> None:
    """One flipped byte anywhere: never a raw exception, never wrong numbers.

    Chunks, summary and attachments carry CRCs and message indexes are checked against the
    messages, so what comes back is always a prefix of what was written.
    """
    path, written = finished_log
    data = bytearray(path.read_bytes())
    rng = np.random.default_rng(0)
    bad = tmp_path / "bad.mcap"
    outcomes = {"error": 0, "complete": 0, "recovered": 0}
    for pos in rng.integers(0, len(data), 300):
        damaged = bytearray(data)
        damaged[pos] ^= 0xFF
        bad.write_bytes(damaged)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LogRecoveryWarning)
            try:
                log = read_log(bad)
                log_summary(bad)
            except LogFormatError as e:
                assert str(bad) in str(e)
                outcomes["error"] += 1
                continue
        outcomes["complete" if log.complete else "recovered"] += 1
        if log.streams:
            n = len(log.stream("/neurons"))
            _assert_stream_equals(log, written, count=n)
    assert outcomes["recovered"] > 100 and outcomes["complete"] > 5


def test_not_mcap_and_missing_file(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("this is not a log\n" * 10)
    for func in (read_log, log_summary):
        with pytest.raises(LogFormatError, match="not an MCAP file") as err:
            func(text)
        assert str(text) in str(err.value)
        missing = tmp_path / "nope" / "missing.mcap"
        with pytest.raises(LogFormatError, match="no such file") as err:
            func(missing)
        assert str(missing) in str(err.value)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(LogFormatError, match="empty"):
        read_log(empty)


def test_missing_topic(finished_log: tuple[Path, Written]) -> None:
    path, _ = finished_log
    log = read_log(path)
    with pytest.raises(LogFormatError, match="/muscles") as err:
        log.stream("/muscles")
    assert str(path) in str(err.value) and "/neurons" in str(err.value)
    with pytest.raises(LogFormatError, match=r"\['/muscles'\] not in log") as err:
        read_log(path, ["/neurons", "/muscles"])
    assert "/body" in str(err.value)
    assert set(read_log(path, ["/body"]).streams) == {"/body"}


def test_foreign_channels_are_skipped(tmp_path: Path) -> None:
    path = tmp_path / "mixed.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        ros = writer.register_schema("musclerun/msg/Scalar", "ros2msg", b"float64[] value\n")
        js = writer.register_schema("Thing", "jsonschema", b"{}")
        c1 = writer.register_channel("/value", "cdr", ros)
        c2 = writer.register_channel("/thing", "json", js)
        payload = b"\x00\x01\x00\x00" + (1).to_bytes(4, "little") + bytes(4)
        writer.add_message(c1, 5, payload + np.array([2.5]).tobytes(), 5)
        writer.add_message(c2, 6, b"{}", 6)
        writer.finish()
    log = read_log(path)
    assert set(log.streams) == {"/value"}
    np.testing.assert_array_equal(log.stream("/value").fields["value"], [[2.5]])
    assert log.stream("/value").names == []
    with pytest.raises(LogFormatError, match="/thing is not a musclerun stream"):
        read_log(path, ["/thing"])
    assert set(log_summary(path)["topics"]) == {"/value", "/thing"}


def test_log_summary_finished(finished_log: tuple[Path, Written]) -> None:
    path, _ = finished_log
    summary = log_summary(path)
    assert summary["complete"] is True and summary["problem"] == ""
    assert summary["message_count"] == 600
    assert (summary["start_s"], summary["end_s"]) == (0.0, 1.99)
    assert summary["topics"]["/neurons"] == {
        "messages": 200,
        "schema": "musclerun/msg/Neurons",
        "fields": {"x": 24, "b": 24, "y": 24},
    }
    assert summary["metadata"] == ["config"] and summary["attachments"] == []
    assert summary["size_bytes"] == path.stat().st_size


def test_writer_validation(tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    with LogWriter(path, SPECS) as w:
        with pytest.raises(ValueError, match="'orientation' needs shape \\(4,\\)"):
            w.write("/body", 0, [np.zeros(3), np.zeros(3)])
        with pytest.raises(ValueError, match="expected 2 field arrays"):
            w.write("/body", 0, [np.zeros(3)])
        with pytest.raises(ValueError, match="shape"):
            w.write("/energy", 0, [np.float64(1.0)])
        with pytest.raises(ValueError, match="shape"):
            w.write("/body", 0, [np.zeros((3, 1)), np.zeros(4)])
        with pytest.raises(ValueError, match="unknown topic"):
            w.write("/nope", 0, [np.zeros(1)])
        with pytest.raises(ValueError, match="time_ns"):
            w.write("/energy", -1, [np.zeros(1)])
        w.write("/energy", 1, [[3.0]])  # array-likes are fine
    w.close()  # idempotent
    with pytest.raises(ValueError, match="closed"):
        w.write("/energy", 2, [np.zeros(1)])
    stream = read_log(path).stream("/energy")
    assert len(stream) == 1 and stream.fields["value"][0, 0] == 3.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fields": (("Position", 3),)}, "snake_case"),
        ({"fields": (("a__b", 3),)}, "snake_case"),
        ({"fields": (("a", 0),)}, "length >= 1"),
        ({"fields": (("a", 1), ("a", 2))}, "duplicate"),
        ({"fields": ()}, "at least one field"),
        ({"schema_name": "Neurons"}, "package/msg/TypeName"),
        ({"units": {"q": "m"}}, "unknown fields"),
    ],
)
def test_stream_spec_validation(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {
        "topic": "/t",
        "schema_name": "musclerun/msg/T",
        "fields": (("a", 1),),
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        StreamSpec(**args)  # type: ignore[arg-type]


def test_duplicate_topics_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="duplicate stream topics"):
        LogWriter(tmp_path / "log.mcap", [SPECS[0], SPECS[0]])


def test_context_manager_finishes_on_exception(tmp_path: Path, rng: np.random.Generator) -> None:
    path = tmp_path / "log.mcap"
    written: Written = {}
    with pytest.raises(RuntimeError, match="blew up"), LogWriter(path, SPECS) as w:
        _write(w, range(5), rng, written)
        raise RuntimeError("simulation blew up")
    assert w.closed
    log = read_log(path)
    assert log.complete
    _assert_stream_equals(log, written)


# ---- the writer builds chunks, indexes and the summary itself: standard readers agree ----

TF_SCHEMA = b"opaque test schema"


def _ros2_encoders() -> dict[str, Any]:
    """Independent CDR encoders (mcap-ros2-support) per stream topic."""
    return {s.topic: serialize_dynamic(s.schema_name, s.schema_text)[s.schema_name] for s in SPECS}


Expected = dict[str, list[tuple[int, bytes]]]  # topic -> [(log time, message bytes)] in order


def _mixed_log(
    path: Path,
    rng: np.random.Generator,
    compression: str,
    *,
    flush_interval_messages: int = 97,
    chunk_size: int = 30_000,
    steps: int = 700,
) -> Expected:
    """A log that exercises every path of the writer; returns what standard readers must see.

    Streams and raw channels (one registered up front, one after some chunks), raw messages
    written late in batches with earlier times (like the /tf recorder), chunks ended by the
    flush interval, by chunk_size and by flush(), a stream with more messages in one chunk
    than its buffer holds, values that are not float64 arrays, times that go back.
    """
    encoders = _ros2_encoders()
    expected: Expected = {}
    with LogWriter(
        path,
        SPECS,
        flush_interval_messages=flush_interval_messages,
        chunk_size=chunk_size,
        compression=compression,  # type: ignore[arg-type]
    ) as w:
        scene = w.add_raw_channel("/scene", "test.Scene", "protobuf", TF_SCHEMA, "protobuf")
        w.write_raw(scene, 0, b"\x08\x01" * 40)
        expected["/scene"] = [(0, b"\x08\x01" * 40)]
        tf = None
        batch: list[int] = []
        for k in range(steps):
            t = k * 2_000_000 if k != 300 else 5  # one time far back
            for spec in SPECS:
                values: list[Any] = [rng.standard_normal(n) for _, n in spec.fields]
                if spec.topic == "/body" and k % 7 == 0:
                    values = [values[0].tolist(), values[1].astype(np.float32)]  # converted
                if spec.topic == "/neurons" and k % 11 == 0:
                    values[1] = np.repeat(values[1], 2)[::2]  # strided view
                w.write(spec.topic, t, values)
                as_f8 = {
                    name: np.asarray(v, dtype=np.float64).tolist()
                    for (name, _), v in zip(spec.fields, values, strict=True)
                }
                expected.setdefault(spec.topic, []).append((t, bytes(encoders[spec.topic](as_f8))))
            if k == 150:
                tf = w.add_raw_channel("/tf", "test.Tf", "protobuf", TF_SCHEMA, "protobuf")
            if tf is not None:
                batch.append(t)
                if len(batch) == 25:
                    for tb in batch:
                        data = rng.bytes(int(rng.integers(0, 300)))
                        w.write_raw(tf, tb, data)
                        expected.setdefault("/tf", []).append((tb, data))
                    batch = []
            if k == 400:
                w.flush()
        for spec in SPECS[2:]:  # one stream alone, far more messages than its buffer holds
            for j in range(600):
                v = [np.full(1, float(j))]
                w.write(spec.topic, 10**10 + j, v)
                expected[spec.topic].append(
                    (10**10 + j, bytes(encoders[spec.topic]({"value": v[0].tolist()})))
                )
    return expected


def _by_sequence(messages: list[tuple[str, Any]]) -> dict[str, list[tuple[int, int, int, bytes]]]:
    out: dict[str, list[tuple[int, int, int, bytes]]] = {}
    for topic, m in messages:
        out.setdefault(topic, []).append((m.sequence, m.log_time, m.publish_time, bytes(m.data)))
    return {t: sorted(v) for t, v in out.items()}


def _assert_messages(messages: list[tuple[str, Any]], expected: Expected) -> None:
    got = _by_sequence(messages)
    assert set(got) == set(expected)
    for topic, rows in expected.items():
        assert [(s, t, p, d) for s, t, p, d in got[topic]] == [
            (i + 1, t, t, d) for i, (t, d) in enumerate(rows)
        ], topic


@pytest.mark.parametrize("compression", ["none", "lz4", "zstd"])
def test_standard_readers_read_every_message_exactly(
    tmp_path: Path, rng: np.random.Generator, compression: str
) -> None:
    path = tmp_path / "mixed.mcap"
    expected = _mixed_log(path, rng, compression)

    with open(path, "rb") as f:  # the seeking reader: summary and chunk indexes
        reader = make_reader(f, validate_crcs=True)
        seeking = [(c.topic, m) for _, c, m in reader.iter_messages()]
        summary = reader.get_summary()
    _assert_messages(seeking, expected)
    times = [m.log_time for _, m in seeking]
    assert times == sorted(times)  # merged in log-time order across chunks

    with open(path, "rb") as f:  # the streaming reader, every CRC checked
        records = list(StreamReader(f, validate_crcs=True).records)
    channels = {r.id: r.topic for r in records if isinstance(r, McapChannel)}
    streamed = [(channels[r.channel_id], r) for r in records if isinstance(r, Message)]
    _assert_messages(streamed, expected)
    assert isinstance(records[-1], Footer)

    assert summary is not None
    stats = summary.statistics
    assert stats is not None
    topic_of = {c.id: c.topic for c in summary.channels.values()}
    assert {topic_of[c]: n for c, n in stats.channel_message_counts.items()} == {
        t: len(v) for t, v in expected.items()
    }
    assert stats.message_count == sum(len(v) for v in expected.values())
    all_times = [t for v in expected.values() for t, _ in v]
    assert (stats.message_start_time, stats.message_end_time) == (min(all_times), max(all_times))
    assert stats.chunk_count == len(summary.chunk_indexes) > 10
    assert stats.schema_count == 5 and stats.channel_count == 5
    assert {c.topic for c in summary.channels.values()} == set(expected)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log = read_log(path)
    assert log.complete
    for spec in SPECS:
        rows = sorted(expected[spec.topic], key=lambda r: r[0])
        np.testing.assert_array_equal(log.stream(spec.topic).time_s, [t / 1e9 for t, _ in rows])


@pytest.mark.parametrize("compression", ["none", "lz4"])
def test_chunks_and_message_indexes_are_exact(
    tmp_path: Path, rng: np.random.Generator, compression: str
) -> None:
    """Every chunk index and message index entry describes its chunk exactly."""
    path = tmp_path / "mixed.mcap"
    _mixed_log(path, rng, compression)
    data = path.read_bytes()
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    records_per_chunk: list[int] = []
    for ci in summary.chunk_indexes:
        body = io.BytesIO(data[ci.chunk_start_offset + 9 : ci.chunk_start_offset + ci.chunk_length])
        chunk = Chunk.read(ReadDataStream(body))
        assert data[ci.chunk_start_offset] == 0x06
        assert chunk.compression == ci.compression == ("" if compression == "none" else compression)
        assert ci.compressed_size == len(chunk.data)
        assert ci.uncompressed_size == chunk.uncompressed_size
        payload = lz4.frame.decompress(chunk.data) if compression == "lz4" else chunk.data
        assert (
            len(payload) == chunk.uncompressed_size
            and zlib.crc32(payload) == chunk.uncompressed_crc
        )
        messages = {}  # offset in the chunk -> message
        pos = 0
        while pos < len(payload):
            op, length = struct.unpack_from("<BQ", payload, pos)
            if op == 0x05:
                messages[pos] = Message.read(
                    ReadDataStream(io.BytesIO(payload[pos + 9 : pos + 9 + length])), length
                )
            pos += 9 + length
        assert pos == len(payload)
        records_per_chunk.append(len(messages))
        times = [m.log_time for m in messages.values()]
        assert (ci.message_start_time, ci.message_end_time) == (min(times), max(times))
        # the message indexes follow the chunk, one per channel with messages in it
        assert ci.message_index_offsets and min(ci.message_index_offsets.values()) == (
            ci.chunk_start_offset + ci.chunk_length
        )
        seen = 0
        for cid, offset in ci.message_index_offsets.items():
            op, length = struct.unpack_from("<BQ", data, offset)
            assert op == 0x07
            index = MessageIndex.read(
                ReadDataStream(io.BytesIO(data[offset + 9 : offset + 9 + length]))
            )
            assert index.channel_id == cid
            for t, off in index.records:
                assert messages[off].channel_id == cid and messages[off].log_time == t
            seen += len(index.records)
        assert seen == len(messages)
        end = max(ci.message_index_offsets.values())
        assert ci.message_index_length == end + 9 + struct.unpack_from("<Q", data, end + 1)[0] - (
            ci.chunk_start_offset + ci.chunk_length
        )
    assert sum(records_per_chunk) == summary.statistics.message_count  # type: ignore[union-attr]


def test_chunks_end_at_the_flush_interval_and_chunk_size(tmp_path: Path) -> None:
    spec = SPECS[0]  # 611-byte records
    path = tmp_path / "a.mcap"
    values = [np.zeros(24)] * 3
    with LogWriter(path, [spec], flush_interval_messages=10, chunk_size=10**9) as w:
        tf = w.add_raw_channel("/tf", "test.Tf", "protobuf", TF_SCHEMA, "protobuf")
        for k in range(95):
            w.write(spec.topic, k, values)
            if k % 3 == 0:
                w.write_raw(tf, k, b"x" * 5000)  # raw messages count, large ones too
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    counts = [sum(1 for _ in _chunk_messages(path, ci)) for ci in summary.chunk_indexes]
    assert counts == [10] * 12 + [7]

    path = tmp_path / "b.mcap"
    with LogWriter(path, [spec], flush_interval_messages=0, chunk_size=20_000) as w:
        for k in range(500):
            w.write(spec.topic, k, values)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    sizes = [ci.uncompressed_size for ci in summary.chunk_indexes]
    record = 31 + spec.message_size
    # a chunk ends with the message that takes it past chunk_size (the first one also holds
    # the schema and channel records)
    assert all(20_000 < s <= 20_000 + record for s in sizes[:-1])
    assert sum(len(list(_chunk_messages(path, ci))) for ci in summary.chunk_indexes) == 500


def _chunk_messages(path: Path, ci: ChunkIndex) -> list[Message]:
    with open(path, "rb") as f:
        f.seek(ci.chunk_start_offset + 9)
        chunk = Chunk.read(ReadDataStream(f))
    return [r for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, Message)]


def test_read_log_uses_the_indexes(
    tmp_path: Path, rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Finished files are read through summary and message indexes, never by a scan."""
    paths = []
    for compression in ("none", "lz4", "zstd"):
        paths.append(tmp_path / f"{compression}.mcap")
        _mixed_log(paths[-1], rng, compression, steps=300)
    scanned = {p: read_log(p) for p in paths}  # before the scan is disabled

    def no_scan(*args: object, **kwargs: object) -> NoReturn:
        raise AssertionError("read_log fell back to the sequential scan")

    monkeypatch.setattr(reader, "_scan", no_scan)
    monkeypatch.setattr(reader, "_split_chunk", no_scan)
    for path in paths:
        log = read_log(path)
        assert log.complete
        assert set(log.streams) == {s.topic for s in SPECS}
        for topic, stream in log.streams.items():
            np.testing.assert_array_equal(stream.time_s, scanned[path].streams[topic].time_s)
            for name, values in stream.fields.items():
                np.testing.assert_array_equal(values, scanned[path].streams[topic].fields[name])
        assert len(read_log(path, ["/body"], start_s=0.2, end_s=0.3).stream("/body")) == 51
        assert log_summary(path)["complete"] is True


def test_same_writes_give_identical_files(tmp_path: Path) -> None:
    for compression in ("none", "lz4", "zstd"):
        a, b = tmp_path / f"a_{compression}.mcap", tmp_path / f"b_{compression}.mcap"
        for path in (a, b):
            _mixed_log(path, np.random.default_rng(7), compression, steps=200)
        assert a.read_bytes() == b.read_bytes()


def test_values_are_converted_exactly_or_refused(tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    spec = StreamSpec("/v", "musclerun/msg/V", (("a", 3), ("b", 2)))
    base = np.arange(6.0)
    inputs: list[list[Any]] = [
        [np.array([1.5, 2.5, 3.5]), np.array([4.0, 5.0])],  # float64 arrays (fast path)
        [[1.0, 2.0, 3.0], (4, 5)],  # sequences
        [np.arange(3), np.array([7, 8], dtype=np.int8)],  # integers
        [np.array([0.1, 0.2, 0.3], dtype=np.float32), np.array([1, 2], dtype=">f8")],
        [base[::2], base[4:2:-1]],  # strided and reversed views
        [base.reshape(2, 3)[1], np.array([9.0, 10.0]).data],  # a row, a memoryview
        [np.ma.masked_array([1.0, 2.0, 3.0]), np.array([np.inf, np.nan])],
    ]
    with LogWriter(path, [spec], flush_interval_messages=4) as w:
        for k, values in enumerate(inputs):
            w.write("/v", k, values)
        bad: list[tuple[Any, Any, type[Exception], str]] = [
            (0, [np.zeros(3)], ValueError, "expected 2 field arrays"),
            (0, [np.zeros(3), np.zeros(3)], ValueError, r"'b' needs shape \(2,\)"),
            (0, [np.zeros((3, 1)), np.zeros(2)], ValueError, r"'a' needs shape \(3,\)"),
            (0, [np.zeros(1), np.zeros(2)], ValueError, "needs shape"),  # no broadcasting
            (0, [np.float64(1.0), np.zeros(2)], ValueError, "needs shape"),
            (0, [["a", "b", "c"], np.zeros(2)], ValueError, "not convertible to float64"),
            (0, 5, ValueError, "must be a sequence"),
            (1.0, [np.zeros(3), np.zeros(2)], TypeError, "time_ns must be an integer"),
            (np.float64(1), [np.zeros(3), np.zeros(2)], TypeError, "time_ns"),
            (-1, [np.zeros(3), np.zeros(2)], ValueError, "time_ns"),
            (2**64, [np.zeros(3), np.zeros(2)], ValueError, "time_ns"),
        ]
        for t, values, error, match in bad:
            with pytest.raises(error, match=match):
                w.write("/v", t, values)
        w.write("/v", np.int64(100), [np.full(3, 2.0), np.full(2, 3.0)])  # type: ignore[arg-type]
    stream = read_log(path).stream("/v")
    expected_a = [np.asarray(v[0], dtype=np.float64) for v in inputs] + [np.full(3, 2.0)]
    expected_b = [np.asarray(v[1], dtype=np.float64) for v in inputs] + [np.full(2, 3.0)]
    np.testing.assert_array_equal(stream.fields["a"], np.array(expected_a))
    np.testing.assert_array_equal(stream.fields["b"], np.array(expected_b))
    np.testing.assert_array_equal(stream.time_s, np.array([*range(len(inputs)), 100]) / 1e9)


def test_log_without_messages_is_valid(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    with LogWriter(path, SPECS) as w:
        w.add_metadata("config", {"a": "b"})
        w.add_raw_channel("/tf", "test.Tf", "protobuf", TF_SCHEMA, "protobuf")
        w.flush()  # nothing to flush
    with open(path, "rb") as f:
        records = list(StreamReader(f, validate_crcs=True).records)
    assert {r.topic for r in records if isinstance(r, McapChannel)} == {
        *(s.topic for s in SPECS),
        "/tf",
    }
    assert not any(isinstance(r, (Message, Chunk)) for r in records)
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert list(reader.iter_messages()) == []
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 0 and len(summary.channels) == 4
    log = read_log(path)
    assert log.complete and log.metadata == {"config": {"a": "b"}}
    assert log.stream("/neurons").fields["x"].shape == (0, 24)
    assert log_summary(path)["message_count"] == 0


# --------------------------------------------------------------------------------------
# Is it a musclerun log?
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("fraction", [None, 0.5, 0.9])
def test_finished_and_partly_truncated_logs_are_musclerun_logs(
    finished_log: tuple[Path, Written], tmp_path: Path, fraction: float | None
) -> None:
    path, _ = finished_log
    if fraction is not None:
        cut = tmp_path / "cut.mcap"
        data = path.read_bytes()
        cut.write_bytes(data[: int(len(data) * fraction)])
        path = cut
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LogRecoveryWarning)
        check_musclerun_log(log_summary(path))


def test_a_log_cut_in_its_first_bytes_is_refused(
    finished_log: tuple[Path, Written], tmp_path: Path
) -> None:
    path, _ = finished_log
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:100])
    summary = log_summary(cut)
    assert not summary["complete"] and summary["start_s"] is None
    with pytest.raises(LogFormatError) as err:
        check_musclerun_log(summary)
    msg = str(err.value)
    assert str(cut) in msg and "unfinished MCAP file" in msg and "\n" not in msg


def test_an_mcap_of_another_program_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema("Point", "jsonschema", b"{}")
        channel = writer.register_channel("/points", "json", schema)
        writer.add_message(channel, 0, b"{}", 0)
        writer.finish()
    with pytest.raises(LogFormatError) as err:
        check_musclerun_log(log_summary(path))
    assert "not a musclerun log" in str(err.value) and "/points" in str(err.value)


# ---- block writes: write_block and write_raw_many --------------------------------------


@pytest.mark.parametrize(
    ("flush_interval", "chunk_size"), [(0, 1 << 20), (7, 1 << 20), (0, 3000), (1000, 1 << 20)]
)
def test_a_block_write_is_the_same_file_as_its_messages_one_by_one(
    tmp_path: Path, rng: np.random.Generator, flush_interval: int, chunk_size: int
) -> None:
    """write_block of n messages gives the bytes of n write() calls: the same records, and
    chunks ending where they would (flush interval, chunk size, more than a buffer's rows)."""
    n = 600  # more than the 256 rows a stream buffers before spilling
    times = np.sort(rng.integers(0, 10**10, n)).astype(np.uint64)
    fields = {s.topic: [rng.normal(size=(n, k)) for _, k in s.fields] for s in SPECS}
    one, block = tmp_path / "one.mcap", tmp_path / "block.mcap"
    options = {"flush_interval_messages": flush_interval, "chunk_size": chunk_size}
    with LogWriter(one, SPECS, **options) as w:
        for spec in SPECS:
            for j in range(n):
                w.write(spec.topic, int(times[j]), [f[j] for f in fields[spec.topic]])
    with LogWriter(block, SPECS, **options) as w:
        for spec in SPECS:
            w.write_block(spec.topic, times[:250], [f[:250] for f in fields[spec.topic]])
            w.write_block(spec.topic, times[250:], [f[250:] for f in fields[spec.topic]])
    assert block.read_bytes() == one.read_bytes()
    log = read_log(block)
    for spec in SPECS:
        for (name, _), values in zip(spec.fields, fields[spec.topic], strict=True):
            assert np.array_equal(log.stream(spec.topic).fields[name], values)


def test_write_block_refuses_what_write_refuses(tmp_path: Path) -> None:
    with LogWriter(tmp_path / "a.mcap", SPECS) as w:
        body = [np.zeros((2, 3)), np.zeros((2, 4))]
        with pytest.raises(ValueError, match=r"field 'orientation' needs shape \(2, 4\)"):
            w.write_block("/body", [0, 1], [np.zeros((2, 3)), np.zeros((2, 3))])
        with pytest.raises(ValueError, match="expected 2 field arrays"):
            w.write_block("/body", [0, 1], body[:1])
        with pytest.raises(TypeError, match="integers"):
            w.write_block("/body", [0.0, 1.0], body)
        with pytest.raises(ValueError, match=r"in \[0, 2\*\*64\)"):
            w.write_block("/body", [-1, 1], body)
        with pytest.raises(ValueError, match="unknown topic"):
            w.write_block("/nope", [0, 1], body)
        w.write_block("/body", [5, 6], body)
    assert len(read_log(tmp_path / "a.mcap").stream("/body")) == 2


def test_write_raw_many_is_write_raw_for_each(tmp_path: Path, rng: np.random.Generator) -> None:
    messages = [rng.bytes(int(k)) for k in rng.integers(1, 400, 50)]
    times = [int(t) for t in np.sort(rng.integers(0, 10**9, 50))]
    paths = []
    for many in (False, True):
        path = tmp_path / f"raw{many}.mcap"
        with LogWriter(path, SPECS, flush_interval_messages=0) as w:
            cid = w.add_raw_channel("/raw", "x.Raw", "protobuf", b"\x00", "protobuf")
            if many:
                w.write_raw_many(cid, times[:20], messages[:20])
                w.write_raw_many(cid, times[20:], messages[20:])
            else:
                for t, m in zip(times, messages, strict=True):
                    w.write_raw(cid, t, m)
            with pytest.raises(ValueError, match="time_ns must be in"):
                w.write_raw_many(cid, [-5], [b"x"])
        paths.append(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    with open(paths[1], "rb") as f:
        got = [(m.log_time, m.sequence, m.data) for _, _, m in make_reader(f).iter_messages()]
    assert got == [(t, i + 1, m) for i, (t, m) in enumerate(zip(times, messages, strict=True))]


def test_the_background_writer_holds_two_chunks_at_most(tmp_path: Path) -> None:
    """With the writer thread writing one chunk and another waiting, ending a third waits
    until the first is written: at any time at most the two chunks that ended last are
    missing from the file."""
    import threading

    from musclerun.record.chunk_worker import ChunkWorker

    worker = ChunkWorker()
    release, written = threading.Event(), []
    worker.submit(lambda: (release.wait(5), written.append("first")))
    worker.submit(lambda: written.append("second"))  # waits in the queue, not here
    handed = threading.Event()

    def third() -> None:
        worker.submit(lambda: written.append("third"))
        handed.set()

    submitter = threading.Thread(target=third)
    submitter.start()
    assert not handed.wait(0.2)  # the first chunk is still being written
    release.set()
    assert handed.wait(5) and written[0] == "first"
    submitter.join()
    worker.drain()
    worker.stop()
    assert written == ["first", "second", "third"]
