"""Benchmark of the log format (musclerun.record): encode, write, read, bytes per message.

Run: ``.venv/bin/python benchmarks/bench_record.py [--steps 6000] [--out DIR]
[--simulate REPS] [--loop REPS [--writer-module FILE]...] [--skip-files]``

Workload: a hexapod-like log of 7 topics at 100 Hz for 60 s (6000 messages per topic),
each topic 3 fields of 24 float64 (smooth signals plus noise, like simulation states),
written with each compression; plus :meth:`LogWriter.write` of one stream of
(24, 24, 24, 24, 24) messages, the same arrays every time (warm caches).
``--simulate REPS`` also times the real step loop: ``musclerun simulate`` of
experiments/hexapod_tripod.yaml with and without the log, interleaved, and prints medians
of the loop's wall time (the ``simulated in ... s wall`` figure) and of the whole process.
``--loop REPS`` runs that loop in this process, interleaved: with the real writer, with
one whose ``write``/``write_raw`` do nothing (everything else the logging costs stays:
the extra state reads, the /tf encoding) and without a log; (real - null) / messages is
what :class:`LogWriter` costs per message in the real loop, chunk writing included.
``--writer-module FILE`` (repeatable) adds the ``LogWriter`` of another copy of
``record/writer.py`` (or of the former single ``record.py``) to ``--loop`` (e.g. the previous
version, to compare). ``--skip-files`` runs only ``--simulate``/``--loop``.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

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


def bench_one_stream(n: int = 100_000) -> float:
    """Microseconds per message of LogWriter.write, one stream of five 24-element fields.

    Chunks of 1000 messages (the default flush interval), no compression, ``close()``
    included; the same five arrays every time (warm caches: a lower bound).
    """
    spec = StreamSpec("/x", "musclerun/msg/Five", tuple((f"f{i}", 24) for i in range(5)))
    values = [np.random.default_rng(1).standard_normal(24) for _ in range(5)]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with LogWriter(Path(tmp) / "e.mcap", [spec], compression="none") as w:
            write = w.write
            for k in range(n):
                write("/x", k, values)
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


_WALL_RE = re.compile(r"simulated in ([0-9.]+) s wall")


def bench_simulate(reps: int, experiment: Path, out: Path) -> None:
    """Interleaved ``musclerun simulate`` runs with and without the log; prints medians."""
    cli = [sys.executable, "-m", "musclerun.cli", "simulate", str(experiment), "-q"]
    variants = {"log": [*cli, "-o", str(out / "sim.mcap")], "no-log": [*cli, "--no-log"]}
    loop: dict[str, list[float]] = {k: [] for k in variants}
    total: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(reps):
        for name, cmd in variants.items():
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
            total[name].append(time.perf_counter() - t0)
            m = _WALL_RE.search(proc.stdout + proc.stderr)
            assert m is not None, proc.stdout + proc.stderr
            loop[name].append(float(m.group(1)))
    med = {k: statistics.median(v) for k, v in loop.items()}
    for name in variants:
        print(
            f"simulate {name:>6}: loop {med[name]:.3f} s (median of {reps}: "
            f"{', '.join(f'{x:.2f}' for x in loop[name])}), process "
            f"{statistics.median(total[name]):.2f} s"
        )
    print(f"logging overhead of the loop: {med['log'] - med['no-log']:.3f} s")


def _load_writer_class(module_file: Path) -> type[LogWriter]:
    """``LogWriter`` of another copy of record/writer.py or record.py (e.g. an older version)."""
    name = f"_bench_record_{module_file.stem}_{abs(hash(module_file))}"
    spec = importlib.util.spec_from_file_location(name, module_file)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses need the module registered
    spec.loader.exec_module(module)
    cls: type[LogWriter] = module.LogWriter
    return cls


def bench_loop(reps: int, experiment: Path, out: Path, others: Sequence[Path] = ()) -> None:
    """The simulate loop in-process, interleaved: real writer(s), null writer, no log.

    ``others``: further writer files whose LogWriter is timed the same way.
    """
    import musclerun.simulate as sim
    from musclerun.config import load_experiment
    from musclerun.expand import resolve

    class NullWriter(LogWriter):
        def write(self, topic: str, time_ns: int, values: object) -> None:
            pass

        def write_raw(self, channel_id: int, time_ns: int, data: bytes) -> None:
            pass

    counts: dict[str, int] = {"write": 0, "write_raw": 0}

    class CountingWriter(LogWriter):
        def write(self, topic: str, time_ns: int, values: Any) -> None:
            counts["write"] += 1
            super().write(topic, time_ns, values)

        def write_raw(self, channel_id: int, time_ns: int, data: bytes) -> None:
            counts["write_raw"] += 1
            super().write_raw(channel_id, time_ns, data)

    run = resolve(load_experiment(experiment), experiment)
    path = out / "loop.mcap"
    original = sim.LogWriter
    variants: dict[str, type[LogWriter] | None] = {"LogWriter": LogWriter}
    for other in others:
        variants[str(other)] = _load_writer_class(other)
    variants |= {"null writer": NullWriter, "no log": None}
    walls: dict[str, list[float]] = {k: [] for k in variants}
    try:
        sim.LogWriter = CountingWriter  # type: ignore[misc]  # one run counts the messages
        sim.simulate(run, path)
        for _ in range(reps):
            for name, cls in variants.items():
                if cls is not None:
                    sim.LogWriter = cls  # type: ignore[misc]
                result = sim.simulate(run, path, log_enabled=cls is not None)
                walls[name].append(result.wall_time_s)
    finally:
        sim.LogWriter = original  # type: ignore[misc]
    n = counts["write"] + counts["write_raw"]
    med = {k: statistics.median(v) for k, v in walls.items()}
    print(f"simulate loop, {counts['write']} write + {counts['write_raw']} write_raw:")
    for name in variants:
        cost = ""
        if variants[name] not in (None, NullWriter):
            cost = f": {(med[name] - med['null writer']) / n * 1e6:.2f} us/message"
        print(f"  {name:>12}: {med[name]:.3f} s (median of {reps}){cost}")
    print(f"  rest of the logging cost: {(med['null writer'] - med['no log']) * 1e3:.0f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--fields", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--simulate", type=int, default=0, metavar="REPS")
    parser.add_argument(
        "--experiment",
        type=Path,
        default=Path(__file__).resolve().parent.parent / "experiments" / "hexapod_tripod.yaml",
    )
    parser.add_argument("--loop", type=int, default=0, metavar="REPS")
    parser.add_argument("--writer-module", type=Path, action="append", default=[], metavar="FILE")
    parser.add_argument("--skip-files", action="store_true", help="only --simulate/--loop")
    args = parser.parse_args()
    if args.skip_files:
        with tempfile.TemporaryDirectory() as tmp:
            if args.loop:
                bench_loop(args.loop, args.experiment, Path(tmp), args.writer_module)
            if args.simulate:
                bench_simulate(args.simulate, args.experiment, Path(tmp))
        return

    print(f"write, one stream (24,24,24,24,24): {bench_one_stream():.2f} us/message")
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
        if args.loop:
            bench_loop(args.loop, args.experiment, out, args.writer_module)
        if args.simulate:
            bench_simulate(args.simulate, args.experiment, out)


if __name__ == "__main__":
    main()
