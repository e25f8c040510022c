"""Benchmark of the log format (musclerun.record): encode, write, read, bytes per message.

Run: ``.venv/bin/python benchmarks/bench_record.py [--steps 6000] [--out DIR]``

Workload: a hexapod-like log of 7 topics at 100 Hz for 60 s (6000 messages per topic),
each topic 3 fields of 24 float64 (smooth signals plus noise, like simulation states),
written with each compression; plus the encode cost of one (24, 24, 24, 24, 24) message.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from musclerun.record import LogWriter, StreamSpec, read_log

TOPICS = ("/neurons", "/muscles", "/tendons", "/joints", "/contacts", "/body", "/control")


def _specs(nfields: int = 3) -> list[StreamSpec]:
    fields = tuple((f"f{i}", 24) for i in range(nfields))
    names = tuple(f"e{i}" for i in range(24))
    return [StreamSpec(t, f"musclerun/msg/Bench{nfields}", fields, names) for t in TOPICS]


def _signals(steps: int, nfields: int, seed: int = 0) -> np.ndarray:
    """(steps, nfields, 24) smooth signals sampled at 100 Hz plus small noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps)[:, None, None] * 0.01
    phase = rng.uniform(0, 2 * np.pi, (1, nfields, 24))
    freq = rng.uniform(0.5, 3.0, (1, nfields, 24))
    return np.sin(2 * np.pi * freq * t + phase) + 1e-3 * rng.standard_normal((steps, nfields, 24))


def bench_encode(n: int = 100_000) -> float:
    """Microseconds to CDR-encode one message of five 24-element float64 fields."""
    spec = StreamSpec("/x", "musclerun/msg/Five", tuple((f"f{i}", 24) for i in range(5)))
    values = [np.random.default_rng(1).standard_normal(24) for _ in range(5)]
    with tempfile.TemporaryDirectory() as tmp, LogWriter(Path(tmp) / "e.mcap", [spec]) as w:
        encode = w._streams["/x"].encode  # the encoder alone, without the mcap writer
        t0 = time.perf_counter()
        for _ in range(n):
            encode(values)
        return (time.perf_counter() - t0) / n * 1e6


def bench_write(path: Path, data: np.ndarray, compression: str, nfields: int) -> float:
    """Microseconds per message of LogWriter.write (all topics), including close().

    ``data``: (topics, steps, fields, 24).
    """
    steps = data.shape[1]
    rows = [[list(data[j, k]) for j in range(len(TOPICS))] for k in range(steps)]
    t0 = time.perf_counter()
    with LogWriter(path, _specs(nfields), compression=compression) as w:  # type: ignore[arg-type]
        write = w.write
        for k in range(steps):
            t_ns = k * 10_000_000
            row = rows[k]
            for j, topic in enumerate(TOPICS):
                write(topic, t_ns, row[j])
    return (time.perf_counter() - t0) / (steps * len(TOPICS)) * 1e6


def bench_read(path: Path, repeat: int = 5) -> float:
    """Best-of seconds for read_log of all topics."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        log = read_log(path)
        best = min(best, time.perf_counter() - t0)
    assert len(log.streams) == len(TOPICS)
    return best


def bench_iter_messages(path: Path) -> float:
    """Seconds for mcap's iter_messages + one np.frombuffer per message (reference)."""
    t0 = time.perf_counter()
    with open(path, "rb") as f:
        for _, _, m in make_reader(f).iter_messages():
            np.frombuffer(m.data, dtype="<f8", offset=4)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--fields", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()

    print(f"encode (24,24,24,24,24): {bench_encode():.2f} us/message")
    data = np.stack([_signals(args.steps, args.fields, seed) for seed in range(len(TOPICS))])
    n_msg = args.steps * len(TOPICS)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        for compression in ("none", "lz4", "zstd"):
            path = out / f"bench_{compression}.mcap"
            us = bench_write(path, data, compression, args.fields)
            size = path.stat().st_size
            read_s = bench_read(path)
            print(
                f"{compression:>5}: write {us:5.2f} us/message, {size / n_msg:6.1f} bytes/message"
                f" ({size / 1e6:.2f} MB), read_log {len(TOPICS)} x {args.steps}: "
                f"{read_s * 1e3:6.1f} ms"
            )
        ref_s = bench_iter_messages(out / "bench_lz4.mcap")
        print(f"mcap iter_messages + np.frombuffer reference (lz4): {ref_s:.2f} s")


if __name__ == "__main__":
    main()
