"""musclerun benchmark: pipeline speed against raw MuJoCo stepping, log cost, analysis time.

Run with ``make bench`` (or ``python benchmarks/bench.py [--reps N] [--json PATH]``).
Everything is measured in one process on the same model and timestep; the machine is
noisy, so each figure is the median of several repetitions with its spread (min..max),
and the ratios (pipeline / raw) are what count.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from musclerun.config import Experiment, load_experiment
from musclerun.expand import resolve
from musclerun.record import read_log
from musclerun.simulate import simulate, versions

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"


def _stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def _repeat(fn: Callable[[], float], reps: int) -> dict[str, float]:
    return _stats([fn() for _ in range(reps)])


def raw_steps_per_s(duration_s: float) -> float:
    """mj_step alone on the hexapod with constant controls (the physical limit)."""
    run = resolve(load_experiment(HEXAPOD))
    m, d = run.body.model, run.body.data
    mujoco.mj_resetData(m, d)
    run.body.set_targets((run.s_min_m + run.s_max_m) / 2)
    n = int(round(duration_s / m.opt.timestep))
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return n / (time.perf_counter() - t0)


def replay_steps_per_s(targets: np.ndarray, substeps: int) -> float:
    """mj_step replaying the recorded muscle targets of a run open loop: the same walking
    motion as the pipeline (contacts and all), with nothing but setting ctrl in the loop."""
    run = resolve(load_experiment(HEXAPOD))
    m, d = run.body.model, run.body.data
    mujoco.mj_resetData(m, d)
    ctrl = d.ctrl
    t0 = time.perf_counter()
    for row in targets:
        ctrl[:] = row
        for _ in range(substeps):
            mujoco.mj_step(m, d)
    return len(targets) * substeps / (time.perf_counter() - t0)


def pipeline(duration_s: float, sets: list[str], out: Path | None) -> tuple[float, int]:
    """simulate() steps/s and log bytes for the hexapod experiment with overrides."""
    run = resolve(load_experiment(HEXAPOD, [*sets, f"duration_s={duration_s}"]), HEXAPOD)
    result = simulate(run, out, log_enabled=out is not None)
    return result.steps / result.wall_time_s, result.log_bytes


def _cases(exp: Experiment, tmp: Path) -> dict[str, tuple[list[str], Path | None]]:
    control_hz = 1.0 / exp.control_dt_s
    physics_hz = 1.0 / exp.timestep_s
    return {
        "logging off": ([], None),
        f"log {exp.log.rate_hz:g} Hz (default)": ([], tmp / "default.mcap"),
        f"log every control step ({control_hz:g} Hz)": (
            [f"log.rate_hz={control_hz}"],
            tmp / "every.mcap",
        ),
        f"control + log every physics step ({physics_hz:g} Hz)": (
            [f"control_period_s={exp.timestep_s}", f"log.rate_hz={physics_hz}"],
            tmp / "physics.mcap",
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per rep")
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    parser.add_argument("--no-sweep", action="store_true", help="skip the sweep throughput")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="musclerun-bench-"))
    exp = load_experiment(HEXAPOD)
    cases = _cases(exp, tmp)
    pipeline(args.duration, [f"log.rate_hz={1.0 / exp.control_dt_s}"], tmp / "targets.mcap")
    targets = read_log(tmp / "targets.mcap", ["/muscles"]).stream("/muscles").fields["target"]
    results: dict[str, object] = {
        "date": time.strftime("%Y-%m-%d"),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "versions": versions(),
        "timestep_s": exp.timestep_s,
        "control_period_s": exp.control_dt_s,
        "simulated_s_per_rep": args.duration,
        "reps": args.reps,
    }
    raw_all: list[float] = []
    replay_all: list[float] = []
    pipe_all: dict[str, list[float]] = {name: [] for name in cases}
    sizes: dict[str, int] = {}
    for _ in range(args.reps):  # interleaved, so drifts in machine load hit every case alike
        raw_all.append(raw_steps_per_s(args.duration))
        replay_all.append(replay_steps_per_s(targets, exp.substeps))
        for name, (sets, out) in cases.items():
            sps, nbytes = pipeline(args.duration, sets, out)
            pipe_all[name].append(sps)
            sizes[name] = nbytes

    def ratio(a: list[float], b: list[float]) -> float:
        return statistics.median([x / y for x, y in zip(a, b, strict=True)])

    rows = [
        ("raw mj_step, constant controls (standing)", raw_all, 1.0, None, 0),
        ("raw mj_step, replaying a run's targets", replay_all, ratio(replay_all, raw_all), 1.0, 0),
    ]
    for name in cases:
        p = pipe_all[name]
        rows.append((f"simulate, {name}", p, ratio(p, raw_all), ratio(p, replay_all), sizes[name]))
    print(f"\nmusclerun benchmark {results['date']} on {results['machine']}")
    print(
        f"hexapod, dt {exp.timestep_s} s, control {exp.control_dt_s} s, "
        f"{args.duration:g} s simulated x {args.reps} reps (median, min..max)\n"
    )
    print(
        f"{'case':56s} {'steps/s':>8s} {'spread':>13s} {'/raw':>5s} {'/replay':>7s} "
        f"{'RTF':>5s} {'log B/sim s':>11s}"
    )
    table = []
    for name, values, vs_raw, vs_replay, nbytes in rows:
        st = _stats(values)
        rtf = st["median"] * exp.timestep_s
        per_s = f"{nbytes / args.duration:11.0f}" if nbytes else f"{'-':>11s}"
        rep = f"{vs_replay:7.2f}" if vs_replay is not None else f"{'-':>7s}"
        print(
            f"{name:56s} {st['median']:8.0f} {st['min']:6.0f}..{st['max']:<6.0f} "
            f"{vs_raw:5.2f} {rep} {rtf:5.1f} {per_s}"
        )
        table.append(
            {
                "case": name,
                "steps_per_s": st,
                "ratio_to_raw": vs_raw,
                "ratio_to_replay": vs_replay,
                "real_time_factor": rtf,
                "log_bytes_per_sim_s": nbytes / args.duration if nbytes else None,
            }
        )
    results["table"] = table
    # MCAP write cost per logged step: logged minus unlogged run at the same control period
    off = statistics.median(pipe_all["logging off"])
    for name, (sets, out) in cases.items():
        case_exp = load_experiment(HEXAPOD, sets)
        if out is None or case_exp.control_dt_s != exp.control_dt_s:
            continue
        on = statistics.median(pipe_all[name])
        logged_per_step = 1.0 / (case_exp.log_every * case_exp.substeps)
        cost_us = (1.0 / on - 1.0 / off) / logged_per_step * 1e6
        print(f"log cost per logged step, {name}: {cost_us:.1f} us")
        results[f"log_cost_us_per_logged_step[{name}]"] = cost_us
    results.update(_analysis_bench(tmp, args.reps))
    if not args.no_sweep:
        results.update(_sweep_bench())
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
        print(f"\nwrote {args.json}")


def _analysis_bench(tmp: Path, reps: int) -> dict[str, object]:
    """Wall time of analysing a 60 s hexapod log (metrics only, and with figures)."""
    from musclerun.analysis import analyze_log

    log = tmp / "analyze60.mcap"
    pipeline(60.0, [], log)
    out: dict[str, object] = {}
    for figures in (False, True):
        times = []
        for _ in range(max(1, reps if not figures else 2)):
            t0 = time.perf_counter()
            analyze_log(log, tmp / "analysis", figures=figures)
            times.append(time.perf_counter() - t0)
        st = _stats(times)
        label = "with figures" if figures else "metrics only"
        print(
            f"analyze 60 s hexapod log, {label}: {st['median']:.3f} s "
            f"({st['min']:.3f}..{st['max']:.3f})"
        )
        out[f"analyze_60s_{label.replace(' ', '_')}_s"] = st
    return out


def _sweep_bench() -> dict[str, object]:
    """Runs per minute of a 16-run hexapod sweep with 1 and 2 workers."""
    import runpy

    module = runpy.run_path(str(ROOT / "benchmarks" / "bench_sweep.py"))
    return {"sweep": module["sweep_throughput"]()}


if __name__ == "__main__":
    main()
