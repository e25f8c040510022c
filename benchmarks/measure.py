"""One measurement of the musclerun on ``sys.path``, printed as one line of JSON.

Run by benchmarks/bench.py in a fresh process, once per repetition and per code tree
(``PYTHONPATH=<tree> python benchmarks/measure.py KIND [options]``), so that "before" and
"after" run the same code here against different ``musclerun`` packages. Only APIs that
both trees have are used; whatever a tree lacks is reported as ``null`` (printed "n/a").

Kinds:

- ``run``: steps/s of raw ``mj_step`` (constant controls), of ``simulate`` (logging off,
  default log rate, control and log at every physics step; the last two also on the Python
  step loop where the tree has two, musclerun.steploop) and of the replay of each logged
  run's muscle targets through ``mj_step`` (physics only, the same motion), interleaved,
  the best of ``PASSES`` passes each (the machine's other load only ever slows a case).
- ``profile``: ``simulate`` at the default log rate under cProfile; each function's own
  time is attributed to a piece of the step loop (benchmarks/profile_loop.py).
- ``compression``: bytes per simulated second of ``simulate`` logs with lz4, zstd and no
  chunk compression, and the writer's cost per logged sample (the run's samples rewritten
  offline by ``LogWriter`` with each compression).
- ``precision``: what float32 would do to each logged field and to the analysis metrics.
- ``sweep``: wall time of ``run_sweep`` of 16 hexapod runs (log and analysis included) on
  a process pool or Dask local, twice in one process: the first starts the workers (the
  pool, or the Dask cluster); the second finds them running (Dask: a cluster
  started before and warmed up by one sweep, given by its address). With one worker, also
  the physics alone of the same 16 runs: each run's logged targets replayed through
  ``mj_step`` in this process (best of two), summed.
- ``command``: the whole ``musclerun sweep`` command, as a user runs it (a fresh process:
  start-up, expansion and check of every run, the pool, the runs, summary.csv), of a study
  of ``--runs`` hexapod runs of ``--duration`` s (experiments/study_hexapod_coupling.yaml,
  its grid of coupling weights resized) on ``--workers`` workers; then the physics alone
  of the same runs: their logged targets replayed through ``mj_step`` in two processes
  started at once (``replay-runs``, each half of the runs), on the same machine.
- ``replay-runs``: the replay of every other run of a sweep's folder (``--part`` 0 or 1),
  started at a given wall-clock time.
- ``log``: write the 60 s hexapod log that ``musclerun analyze`` is timed on.
- ``tanh``: how often numpy's tanh and the C library's differ (why the compiled step loop
  calls numpy's).
- ``replay``: the replay alone, started at a given wall-clock time: bench.py starts several
  at once to measure what that many cores of physics reach together.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


def _blas_threads_as_the_command() -> None:
    """Before numpy is imported: one BLAS thread where the measured tree's `musclerun
    sweep` sets it in its own process (musclerun/threads.py), whose 1-worker runs the
    ``sweep`` and ``budget`` measurements run here."""
    import importlib.util

    spec = importlib.util.find_spec("musclerun")
    origin = spec.origin if spec is not None else None
    if (
        sys.argv[1:2] in (["sweep"], ["budget"])
        and origin
        and (Path(origin).parent / "threads.py").is_file()
    ):
        from musclerun.threads import limit_blas_threads

        limit_blas_threads()


_blas_threads_as_the_command()

import mujoco  # noqa: E402 - after the BLAS thread count is set
import numpy as np  # noqa: E402

import musclerun  # noqa: E402
from musclerun.config import load_experiment  # noqa: E402
from musclerun.expand import resolve  # noqa: E402
from musclerun.record import read_log  # noqa: E402

HERE = Path(__file__).resolve().parent
PASSES = 3  # run: passes over the cases in one process, each case's best is reported


def tree() -> Path:
    """The root of the musclerun tree imported (its experiments and models are used)."""
    return Path(musclerun.__file__).resolve().parents[1]


def experiment_path() -> Path:
    return tree() / "experiments" / "hexapod_tripod.yaml"


def resolved(sets: list[str]) -> Any:
    path = experiment_path()
    return resolve(load_experiment(path, sets), path)


def simulate_case(sets: list[str], log: Path | None) -> dict[str, float]:
    """steps/s and log bytes of one ``simulate``."""
    from musclerun.simulate import simulate

    run = resolved(sets)
    result = simulate(run, log, log_enabled=log is not None)
    return {
        "steps_per_s": result.steps / result.wall_time_s,
        "wall_s": result.wall_time_s,
        "steps": result.steps,
        "log_bytes": result.log_bytes,
        "control_periods": round(run.experiment.duration_s / run.experiment.control_dt_s),
    }


def raw_steps_per_s(duration_s: float) -> float:
    """mj_step alone on the hexapod with constant controls (robot standing)."""
    run = resolved([])
    m, d = run.body.model, run.body.data
    mujoco.mj_resetData(m, d)
    run.body.set_targets((run.s_min_m + run.s_max_m) / 2)
    n = int(round(duration_s / m.opt.timestep))
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return n / (time.perf_counter() - t0)


def replay_steps_per_s(sets: list[str], log: Path) -> float:
    """mj_step replaying the logged muscle targets of a run open loop (physics only).

    Needs a log at the control rate (one target row per control period)."""
    steps, seconds = replay(resolved(sets), log)
    return steps / seconds


def replay(run: Any, log: Path) -> tuple[int, float]:
    """Steps and wall time [s] of replaying the logged muscle targets of ``run`` (a
    resolved run) open loop through mj_step. Needs a log at the control rate."""
    body = run.body
    m, d = body.model, body.data
    targets = np.ascontiguousarray(read_log(log, ["/muscles"]).stream("/muscles").fields["target"])
    acts = getattr(body, "actuator_ids", None)
    substeps = run.experiment.substeps
    mujoco.mj_resetData(m, d)
    ctrl = d.ctrl
    t0 = time.perf_counter()
    if acts is None:
        for row in targets:
            ctrl[:] = row
            for _ in range(substeps):
                mujoco.mj_step(m, d)
    else:
        for row in targets:
            ctrl[acts] = row
            for _ in range(substeps):
                mujoco.mj_step(m, d)
    return len(targets) * substeps, time.perf_counter() - t0


def has_step_loops() -> bool:
    """Whether this tree has the compiled and the Python step loop (musclerun.steploop).

    Looked up as a file of the tree: an import would find the installed tree's module."""
    return (tree() / "musclerun" / "steploop.py").exists()


@contextmanager
def python_step_loop() -> Iterator[None]:
    old = os.environ.get("MUSCLERUN_STEP_LOOP")
    os.environ["MUSCLERUN_STEP_LOOP"] = "python"
    try:
        yield
    finally:
        if old is None:
            del os.environ["MUSCLERUN_STEP_LOOP"]
        else:
            os.environ["MUSCLERUN_STEP_LOOP"] = old


def step_loop_kind() -> str:
    """Which step loop ``simulate`` runs by default here, and why when it is Python's."""
    from musclerun import steploop

    why = steploop.compiled_status()
    return "compiled" if not why else f"python ({why})"


def run_cases(duration_s: float) -> dict[str, Any]:
    exp = load_experiment(experiment_path())
    dur = f"duration_s={duration_s}"
    control_hz = 1.0 / exp.control_dt_s
    physics_hz = 1.0 / exp.timestep_s
    default = [dur]
    physics = [dur, f"control_period_s={exp.timestep_s}", f"log.rate_hz={physics_hz}"]
    out: dict[str, Any] = {
        "timestep_s": exp.timestep_s,
        "control_period_s": exp.control_dt_s,
        "log_rate_hz": exp.log.rate_hz,
        "physics_hz": physics_hz,
        "control_hz": control_hz,
        "duration_s": duration_s,
    }

    def best(a: Any, b: Any) -> Any:  # the faster of two passes (noise only slows down)
        if isinstance(a, dict):
            return a if a["steps_per_s"] >= b["steps_per_s"] else b
        return max(a, b)

    with tempfile.TemporaryDirectory() as tmp:
        # the replay needs one target per control period: log at the control rate
        targets = [*default, f"log.rate_hz={control_hz}"]
        simulate_case(targets, Path(tmp) / "targets.mcap")
        for _ in range(PASSES):  # interleaved passes; each case keeps its best
            now = {
                "raw": raw_steps_per_s(duration_s),
                "off": simulate_case(default, None),
                "default": simulate_case(default, Path(tmp) / "default.mcap"),
                "replay": replay_steps_per_s(default, Path(tmp) / "targets.mcap"),
                "physics": simulate_case(physics, Path(tmp) / "physics.mcap"),
                "replay_physics": replay_steps_per_s(physics, Path(tmp) / "physics.mcap"),
            }
            if has_step_loops():  # the same runs on the Python step loop (the fallback)
                with python_step_loop():
                    now["default_python"] = simulate_case(default, Path(tmp) / "default.mcap")
                    now["physics_python"] = simulate_case(physics, Path(tmp) / "physics.mcap")
                now["step_loop"] = step_loop_kind()
            for key, value in now.items():
                out[key] = best(out[key], value) if key in out else value
    return out


def profile(duration_s: float) -> dict[str, Any]:
    import cProfile

    from musclerun.simulate import simulate

    sys.path.insert(0, str(HERE))
    from profile_loop import attribute

    with tempfile.TemporaryDirectory() as tmp:
        run = resolved([f"duration_s={duration_s}"])
        plain = simulate(run, Path(tmp) / "plain.mcap")  # warm, and the unprofiled wall
        prof = cProfile.Profile()
        prof.enable()
        t0 = time.perf_counter()
        simulate(run, Path(tmp) / "profiled.mcap")
        profiled_wall = time.perf_counter() - t0
        prof.disable()
    periods = round(run.experiment.duration_s / run.experiment.control_dt_s)
    seconds = attribute(prof)
    return {
        "control_periods": periods,
        "us_per_period": {k: v / periods * 1e6 for k, v in seconds.items()},
        "profiled_us_per_period": profiled_wall / periods * 1e6,
        "plain_us_per_period": plain.wall_time_s / periods * 1e6,
    }


def _mcap_messages(path: Path) -> int | None:
    """Messages the standard reader (mcap's ``make_reader``) returns; None if it fails."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            return sum(1 for _ in make_reader(f).iter_messages())
    except Exception:  # noqa: BLE001 - "cannot read" is the answer
        return None


def _logwriter_with(compression: str) -> Any:
    from musclerun.record import LogWriter

    class Writer(LogWriter):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            kwargs["compression"] = compression
            super().__init__(*args, **kwargs)

    return Writer


def compression(duration_s: float, reps: int) -> dict[str, Any]:
    """Log bytes per simulated second with each chunk compression; writer cost per sample."""
    import musclerun.simulate as sim
    from musclerun.record import LogWriter

    names = ("lz4", "zstd", "none")
    out: dict[str, Any] = {}
    original = sim.LogWriter
    with tempfile.TemporaryDirectory() as tmp:
        try:
            for name in names:
                sim.LogWriter = _logwriter_with(name)  # type: ignore[misc]
                case = simulate_case([f"duration_s={duration_s}"], Path(tmp) / f"{name}.mcap")
                out[name] = {
                    "bytes_per_sim_s": case["log_bytes"] / duration_s,
                    "mcap_reader_messages": _mcap_messages(Path(tmp) / f"{name}.mcap"),
                    "read_log_messages": sum(
                        len(s) for s in read_log(Path(tmp) / f"{name}.mcap").streams.values()
                    ),
                }
        finally:
            sim.LogWriter = original  # type: ignore[misc]
        # the writer alone: the run's samples (all float64 streams, /tf left out) rewritten
        run = resolved([f"duration_s={duration_s}"])
        specs = _stream_specs(run)
        log = read_log(Path(tmp) / "lz4.mcap", [s.topic for s in specs])
        columns = [
            [np.ascontiguousarray(log.stream(s.topic).fields[f]) for f, _ in s.fields]
            for s in specs
        ]
        times = [np.round(log.stream(s.topic).time_s * 1e9).astype(np.int64) for s in specs]
        samples = min(len(t) for t in times)
        rows = [[[c[k] for c in cols] for cols in columns] for k in range(samples)]
        topics = [s.topic for s in specs]
        for name in names:
            best = float("inf")
            for _ in range(reps):
                t0 = time.perf_counter()
                with LogWriter(Path(tmp) / "rewrite.mcap", specs, compression=name) as w:  # type: ignore[arg-type]
                    write = w.write
                    for k in range(samples):
                        row = rows[k]
                        for j, topic in enumerate(topics):
                            write(topic, int(times[j][k]), row[j])
                best = min(best, time.perf_counter() - t0)
            out[name]["writer_us_per_sample"] = best / samples * 1e6
            out[name]["stream_bytes"] = (Path(tmp) / "rewrite.mcap").stat().st_size
        out["samples"] = samples
        out["topics_per_sample"] = len(topics)
    return out


def _stream_specs(run: Any) -> Any:
    """The run's float64 stream specs: ``simulate.stream_specs(run)`` at 7e477d0, later
    ``streams.stream_specs(body)`` (also imported into simulate)."""
    import inspect

    import musclerun.simulate as sim

    first = next(iter(inspect.signature(sim.stream_specs).parameters))
    return sim.stream_specs(run if first == "run" else run.body)


def foreign_modules() -> list[str]:
    """musclerun modules imported from outside the tree on sys.path.

    The editable install's finder serves modules that the tree lacks (e.g. a module added
    after 7e477d0) from the working tree: such a result would mix two trees."""
    root = tree()
    out = []
    for name, module in list(sys.modules.items()):
        file = getattr(module, "__file__", None)
        if (name == "musclerun" or name.startswith("musclerun.")) and file:
            if root not in Path(file).resolve().parents:
                out.append(f"{name} ({file})")
    return out


def _round_log(log: Any) -> Any:
    for stream in log.streams.values():
        stream.fields = {
            k: v.astype(np.float32).astype(np.float64) for k, v in stream.fields.items()
        }
    return log


def _flat_metrics(value: Any, prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    if isinstance(value, dict):
        for k, v in value.items():
            out.update(_flat_metrics(v, f"{prefix}{k}."))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            out.update(_flat_metrics(v, f"{prefix}{i}."))
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        out[prefix.rstrip(".")] = float(value)
    return out


def precision(log_path: Path) -> dict[str, Any]:
    """float32 against float64: relative error per logged field, and the analysis metrics."""
    import lz4.frame
    import zstandard

    import musclerun.analysis as analysis

    log = read_log(log_path)
    duration = max(float(s.time_s[-1]) for s in log.streams.values() if len(s))
    fields: dict[str, Any] = {}
    payload = {
        "float64": {"lz4": 0, "zstd": 0, "raw": 0},
        "float32": {"lz4": 0, "zstd": 0, "raw": 0},
    }
    zc = zstandard.ZstdCompressor(level=3)
    for topic, stream in log.streams.items():
        rows = int(len(stream))
        block = max(1, round(rows / duration))  # ~1 s of messages per compressed block
        for name, x in stream.fields.items():
            x = np.asarray(x, dtype=np.float64)
            x32 = x.astype(np.float32).astype(np.float64)
            err = np.abs(x32 - x)
            scale = float(np.abs(x).max()) if x.size else 0.0
            nz = np.abs(x) > 0
            fields[f"{topic}.{name}"] = {
                "max_abs": scale,
                "max_abs_error": float(err.max()) if x.size else 0.0,
                "max_error_rel_to_range": float(err.max() / scale) if scale > 0 else 0.0,
                "max_rel_error": float((err[nz] / np.abs(x[nz])).max()) if nz.any() else 0.0,
                "unit": stream.units.get(name, ""),
            }
        whole = np.concatenate([np.asarray(v, np.float64) for v in stream.fields.values()], axis=1)
        for dtype, key in ((np.float64, "float64"), (np.float32, "float32")):
            data = whole.astype(dtype)
            for k in range(0, rows, block):
                chunk = data[k : k + block].tobytes()
                payload[key]["raw"] += len(chunk)
                payload[key]["lz4"] += len(lz4.frame.compress(chunk, compression_level=-1))
                payload[key]["zstd"] += len(zc.compress(chunk))
    with tempfile.TemporaryDirectory() as tmp:
        exact = analysis.analyze_log(log_path, Path(tmp) / "a", figures=False).metrics
        where = sys.modules[analysis.analyze_log.__module__]  # the module that reads the log
        original = where.read_log
        where.read_log = lambda *a, **k: _round_log(original(*a, **k))
        try:
            rounded = analysis.analyze_log(log_path, Path(tmp) / "b", figures=False).metrics
        finally:
            where.read_log = original
    a, b = _flat_metrics(exact), _flat_metrics(rounded)
    changes = {}
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if x is None or y is None:
            changes[key] = {"float64": x, "float32": y}
        elif not (x == y or (np.isnan(x) and np.isnan(y))):
            changes[key] = {"float64": x, "float32": y, "rel": abs(y - x) / max(abs(x), 1e-300)}
    return {
        "duration_s": duration,
        "file_bytes": log_path.stat().st_size,
        "fields": fields,
        "payload_bytes": payload,
        "metrics": len(a),
        "metrics_changed": changes,
    }


def sweep(workers: int, dask: str | None, duration_s: float, runs: int) -> dict[str, Any]:
    import dataclasses

    from musclerun.sweep import ExecutorChoice, expand_study, run_sweep

    study_file = tree() / "experiments" / "study_hexapod_coupling.yaml"
    study = expand_study(study_file, [f"duration_s={duration_s:g}"])
    study = dataclasses.replace(study, runs=study.runs[:runs])

    physics: list[float] = []

    def wall(address: str | None, replay_runs: bool = False) -> float:
        with tempfile.TemporaryDirectory() as tmp:
            result = run_sweep(
                study,
                Path(tmp),
                executor=ExecutorChoice(workers=workers, dask=address),
                resume=False,
            )
            if not result.ok:
                raise SystemExit(f"sweep failed: {result.counts}")
            if replay_runs:  # each run's physics alone: its logged targets through mj_step
                for spec in study.runs:
                    log = Path(tmp) / spec.run_id / "log.mcap"
                    run = resolve(spec.experiment, spec.run_id)
                    physics.append(min(replay(run, log)[1] for _ in range(2)))
            return result.wall_time_s

    if dask != "local":  # the first in a fresh process; the second in one that ran a sweep
        # (one worker: then the physics alone of the same runs, on this core)
        walls = [wall(dask), wall(dask, replay_runs=workers == 1)]
    else:  # the first starts its own cluster, as `musclerun sweep --dask local` does; the
        # second runs on a cluster started here and warmed up by one sweep (as a study's
        # sweeps and a search's generations share a cluster given by its address)
        from dask.distributed import LocalCluster

        for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(name, "1")  # as the sweep's own cluster
        walls = [wall("local")]
        with LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster:
            wall(cluster.scheduler_address)
            walls.append(wall(cluster.scheduler_address))
    return {
        "runs": len(study.runs),
        "duration_s": duration_s,
        "first_s": walls[0],
        "second_s": walls[1],
        "physics_s": sum(physics) if physics else None,  # the replay of the same runs
    }


def study_file(folder: Path, runs: int, duration_s: float) -> Path:
    """A study of ``runs`` hexapod runs of ``duration_s`` [s] in ``folder``: the tree's
    experiments/study_hexapod_coupling.yaml with the duration set and its grid (ipsilateral
    x contralateral beta) resized to ``runs`` points (an n x m grid of values in its range)."""
    import yaml

    source = tree() / "experiments" / "study_hexapod_coupling.yaml"
    data = yaml.safe_load(source.read_text())
    data["model"] = str((source.parent / data["model"]).resolve())
    data["duration_s"] = float(duration_s)
    n = max(d for d in range(1, int(runs**0.5) + 1) if runs % d == 0)
    grid = data["sweep"]["grid"]
    for key, count in zip(list(grid), (n, runs // n), strict=True):
        low, high = min(grid[key]), max(grid[key])
        grid[key] = [round(low + (high - low) * k / max(1, count - 1), 6) for k in range(count)]
    path = folder / f"study_{runs}x{duration_s:g}s.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def command(runs: int, duration_s: float, workers: int) -> dict[str, Any]:
    """Wall time of the whole ``musclerun sweep`` command (a fresh process of this tree's
    console script) of :func:`study_file`'s study, and the physics alone of its runs in two
    processes at once (each replays every other run's logged targets, ``replay-runs``)."""
    import subprocess

    code = "import sys; sys.argv[0] = 'musclerun'; from musclerun.cli import app; sys.exit(app())"
    with tempfile.TemporaryDirectory() as tmp:
        study = study_file(Path(tmp), runs, duration_s)
        out = Path(tmp) / "sweep"
        args = ["sweep", str(study), "-o", str(out), "--workers", str(workers), "-q"]
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=tmp
        )
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"musclerun sweep failed: {proc.stderr.strip()[-300:]}")
        sweep_s = float(proc.stdout.split(" in ")[1].split(" s ")[0])  # run_sweep's own wall
        start_at = f"{time.time() + 1.0:.3f}"  # after both have resolved their runs
        replays = [
            subprocess.Popen(
                [sys.executable, __file__, "replay-runs", "--study", str(study), "--log", str(out)]
                + ["--part", str(k), "--start-at", start_at],
                stdout=subprocess.PIPE,
                text=True,
                cwd=tmp,
            )
            for k in (0, 1)
        ]
        parts = []
        for replay in replays:
            stdout, _ = replay.communicate()
            if replay.returncode != 0:
                raise SystemExit("replay-runs failed")
            line = next(x for x in stdout.splitlines() if x.startswith("BENCH-JSON "))
            parts.append(json.loads(line.removeprefix("BENCH-JSON "))["result"])
    physics = sum(p["replay_s"] for p in parts) / 2  # two processes at once, evenly split
    return {
        "runs": runs,
        "duration_s": duration_s,
        "workers": workers,
        "command_s": wall,
        "sweep_s": sweep_s,
        "physics_2_processes_s": physics,
        "replay_parts": parts,
    }


def replay_runs(study_path: Path, folder: Path, part: int, start_at: float) -> dict[str, Any]:
    """Replay time [s] of runs ``part``, ``part + 2``, ... of the study ``study_path`` run
    into ``folder`` (each run's logged targets through ``mj_step``), started at wall-clock
    ``start_at``."""
    from musclerun.sweep import expand_study

    mine = expand_study(study_path, []).runs[part::2]
    runs = [resolve(spec.experiment, spec.run_id) for spec in mine]
    time.sleep(max(0.0, start_at - time.time()))
    steps, seconds = 0, 0.0
    for spec, run in zip(mine, runs, strict=True):
        n, dt = replay(run, folder / spec.run_id / "log.mcap")
        steps, seconds = steps + n, seconds + dt
    return {"runs": len(mine), "steps": steps, "replay_s": seconds}


def budget(duration_s: float, runs: int) -> dict[str, Any]:
    """Where a sweep run's CPU goes: process CPU (all threads) [s] of each of the sweep's
    runs (the ``sweep`` case's 16), best of 3 per call and run, in this process.

    ``total``: the sweep's worker function (run_task: set-up, simulate, analysis, files);
    ``simulate``: the default log, ``no_scene``: the same without /tf, ``off``: logging
    off; ``physics``: the run's logged targets replayed through mj_step; ``analysis``:
    the analysis of its log (metrics.json included)."""
    import functools
    import resource
    import shutil

    from musclerun.config import Experiment
    from musclerun.simulate import simulate
    from musclerun.sweep import analyze_run, expand_study, run_task, sweep_task

    def cpu(fn: Any) -> float:
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        fn()
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)

    study_file = tree() / "experiments" / "study_hexapod_coupling.yaml"
    study = expand_study(study_file, [f"duration_s={duration_s:g}"])
    pieces: dict[str, list[float]] = {
        k: [] for k in ("total", "simulate", "no_scene", "off", "physics", "analysis")
    }
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for spec in study.runs[:runs]:
            task = sweep_task(study, spec, out / "sweep", True)
            exp = Experiment.model_validate(task["experiment"])
            no_scene = exp.model_copy(
                update={"log": exp.log.model_copy(update={"scene_rate_hz": 0})}
            )
            run, run_ns = resolve(exp, task["source"]), resolve(no_scene, task["source"])
            log = out / "log.mcap"
            calls: dict[str, Any] = {
                "total": functools.partial(run_task, task),
                "simulate": functools.partial(simulate, run, log, sync_log=False),
                "no_scene": functools.partial(simulate, run_ns, out / "ns.mcap", sync_log=False),
                "off": functools.partial(simulate, run, None, log_enabled=False),
                "physics": functools.partial(replay, run, log),
                "analysis": functools.partial(analyze_run, log, out / "analysis"),
            }
            written = {"total": Path(task["run_dir"]), "simulate": log, "no_scene": out / "ns.mcap"}
            seen: dict[str, list[float]] = {k: [] for k in calls}
            for _ in range(3):  # interleaved: a burst of the machine's load hits every piece
                for k, f in calls.items():
                    if k in written:  # a new file, as in a sweep (not a truncated one)
                        shutil.rmtree(written[k], ignore_errors=True)
                        written[k].unlink(missing_ok=True)
                    seen[k].append(cpu(f))
            best = {k: min(v) for k, v in seen.items()}
            for k, v in best.items():
                pieces[k].append(v)
    return {"runs": len(pieces["total"]), "duration_s": duration_s, "cpu_s": pieces}


def replay_at(duration_s: float, start_at: float) -> dict[str, Any]:
    """Replay steps/s of the default run, the replay starting at wall-clock ``start_at``
    (time.time()), so that processes started together replay at the same time."""
    with tempfile.TemporaryDirectory() as tmp:
        dur = f"duration_s={duration_s}"
        control_hz = 1.0 / load_experiment(experiment_path()).control_dt_s
        sets = [dur, f"log.rate_hz={control_hz}"]
        simulate_case(sets, Path(tmp) / "targets.mcap")
        time.sleep(max(0.0, start_at - time.time()))
        passes = [replay_steps_per_s([dur], Path(tmp) / "targets.mcap") for _ in range(5)]
        return {"replay": float(np.median(passes)), "passes": passes}


def tanh_agreement(n: int = 200_000) -> dict[str, Any]:
    """How often numpy's tanh and the C library's (``math.tanh``, the step loops') differ,
    on uniform values in [-6, 6]: the size of the change from numpy's to the C library's."""
    import math

    x = np.random.default_rng(0).uniform(-6.0, 6.0, n)
    ours = np.tanh(x)
    libm = np.array([math.tanh(v) for v in x])
    differ = ours != libm
    return {
        "values": n,
        "differ": int(differ.sum()),
        "max_abs_difference": float(np.abs(ours - libm).max()),
    }


def write_log(path: Path, duration_s: float) -> dict[str, Any]:
    return simulate_case([f"duration_s={duration_s}"], path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "kind",
        choices=[
            "run",
            "profile",
            "compression",
            "precision",
            "sweep",
            "budget",
            "command",
            "replay-runs",
            "log",
            "where",
            "replay",
            "tanh",
        ],
    )
    parser.add_argument("--start-at", type=float, default=0.0, help="replay: wall-clock start")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--dask", default=None)
    parser.add_argument("--runs", type=int, default=16)
    parser.add_argument("--log", type=Path, default=None, help="a log (or replay-runs: a sweep)")
    parser.add_argument("--study", type=Path, default=None, help="replay-runs: the study file")
    parser.add_argument("--part", type=int, default=0, help="replay-runs: runs part, part + 2, ...")
    args = parser.parse_args()
    result: Any
    if args.kind == "where":
        result = {"musclerun": musclerun.__file__}
    elif args.kind == "run":
        result = run_cases(args.duration)
    elif args.kind == "profile":
        result = profile(args.duration)
    elif args.kind == "compression":
        result = compression(args.duration, args.reps)
    elif args.kind == "precision":
        result = precision(args.log)
    elif args.kind == "sweep":
        result = sweep(args.workers, args.dask, args.duration, args.runs)
    elif args.kind == "budget":
        result = budget(args.duration, args.runs)
    elif args.kind == "command":
        result = command(args.runs, args.duration, args.workers)
    elif args.kind == "replay-runs":
        result = replay_runs(args.study, args.log, args.part, args.start_at)
    elif args.kind == "replay":
        result = replay_at(args.duration, args.start_at)
    elif args.kind == "tanh":
        result = tanh_agreement()
    else:
        result = write_log(args.log, args.duration)
    foreign = foreign_modules()
    if foreign:
        raise SystemExit(f"modules from outside {tree()}: {', '.join(foreign)}")
    result = {"musclerun": musclerun.__file__, "result": result}
    print("BENCH-JSON " + json.dumps(result))


if __name__ == "__main__":
    main()
