"""Tests of the MCAP log format (musclerun.record) on real files."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory

from musclerun.errors import LogFormatError
from musclerun.record import (
    Log,
    LogRecoveryWarning,
    LogWriter,
    StreamSpec,
    log_summary,
    read_log,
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
