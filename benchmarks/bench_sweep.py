"""Benchmark of sweeps (musclerun.sweep): runs per minute, process pool vs mujoco.batch.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--duration 10] [--repeat 3]``

Workload: a 16-run hexapod sweep, experiments/study_hexapod_coupling.yaml (4 x 4 coupling
weights beta) with ``duration_s`` set to 10 s, dt 2 ms (5000 steps per run).

1. The whole pipeline, ``run_sweep`` (simulate with the 100 Hz MCAP log, analyse, write
   run.json and summary.csv) with 1 worker (in-process, serial) and 2 workers (process
   pool); the first 2-worker sweep includes starting the fork server (imports), as a fresh
   ``musclerun sweep`` does; the second runs on a warm server.
2. The stepping alone (no log, no analysis), all 16 runs: a serial loop of ``simulate``;
   a process pool of 2 running ``simulate``; and ``mujoco.batch.Batch`` (16 copies of the
   model stepped in C threads, persistent) with each run's own controller (simulate()'s,
   ``musclerun.simulate.controller``), on 1 and 2 threads. The batched final states are
   compared with the serial ones (max |qpos difference|).

Prints runs per minute for each (best of ``--repeat``). Timings depend on the load of the
machine: compare numbers from one invocation only.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from musclerun.config import Experiment
from musclerun.expand import ResolvedRun, resolve
from musclerun.simulate import controller, simulate
from musclerun.sweep import ExecutorChoice, Study, expand_study, run_sweep

STUDY = Path(__file__).resolve().parents[1] / "experiments" / "study_hexapod_coupling.yaml"


def best_of(repeat: int, fn: Callable[[], Any]) -> tuple[float, Any]:
    """Smallest wall time [s] of ``repeat`` calls, and the last call's result."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def pipeline(study: Study, workers: int) -> float:
    """Wall time [s] of run_sweep into a fresh folder."""
    with tempfile.TemporaryDirectory() as tmp:
        result = run_sweep(study, Path(tmp), executor=ExecutorChoice(workers=workers), resume=False)
        assert result.ok, result.counts
        return result.wall_time_s


def _simulate_final_qpos(experiment_json: dict[str, Any]) -> np.ndarray:
    """Worker: simulate one run without a log; its final qpos."""
    run = resolve(Experiment.model_validate(experiment_json))
    simulate(run, None, log_enabled=False)
    return np.array(run.body.data.qpos)


def serial_stepping(study: Study) -> np.ndarray:
    return np.stack(
        [_simulate_final_qpos(r.experiment.model_dump(mode="json")) for r in study.runs]
    )


def pool_stepping(study: Study, workers: int) -> np.ndarray:
    ctx = multiprocessing.get_context("forkserver")
    jobs = [r.experiment.model_dump(mode="json") for r in study.runs]
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        return np.stack(list(pool.map(_simulate_final_qpos, jobs)))


def batched_stepping(runs: list[ResolvedRun], nthread: int) -> np.ndarray:
    """All runs' physics in one mujoco.batch.Batch, each run with its own controller (the
    one simulate() starts, musclerun.simulate.controller); the final qpos, shape (runs, nq).

    The order of a control period is simulate()'s: the neurons read the tendon lengths of
    the state's position and velocity stages (with ``stage=mjSTAGE_VEL`` each batch step
    ends with the next period's mj_step1 stages) and set the targets, then the period's
    ``substeps`` physics steps. No log: a log's samples are read from each run's own
    MjData (musclerun.streams.Sampler).
    """
    from mujoco.batch import Batch

    r0 = runs[0]
    exp = r0.experiment
    if any(r.experiment.substeps != exp.substeps for r in runs):
        raise ValueError("the runs of one batch take the same physics steps per period")
    model = r0.body.model
    batch = Batch(model, len(runs), nthread=nthread, persistent=True)
    for name in ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange"):
        values = np.stack([getattr(r.body.model, name) for r in runs])
        if not np.array_equal(values, np.broadcast_to(values[0], values.shape)):
            batch.expand(name)[...] = values  # per-run muscle parameters
    tendon_length, ctrl = batch.bind("ten_length"), batch.bind("ctrl")
    tendons, acts = r0.body.tendon_ids, r0.body.actuator_ids
    controllers = [controller(r) for r in runs]
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_VEL)
    for _ in range(int(round(exp.duration_s / exp.control_dt_s))):
        lengths = tendon_length[:, tendons]
        for i, c in enumerate(controllers):
            ctrl[i, acts] = c.step(lengths[i])
        batch.step(nstep=exp.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
    return np.array(batch.bind("qpos"))


def sixteen_runs(duration_s: float) -> Study:
    """The first 16 runs of the hexapod coupling study, each ``duration_s`` long."""
    study = expand_study(STUDY, [f"duration_s={duration_s:g}"])
    return dataclasses.replace(study, runs=study.runs[:16])


def sweep_throughput(duration_s: float = 10.0, repeat: int = 2) -> dict[str, float]:
    """Runs per minute of a 16-run hexapod sweep (run_sweep) with 1 and 2 workers."""
    study = sixteen_runs(duration_s)
    pipeline(study, 2)  # start the fork server once, as any later sweep finds it
    out: dict[str, float] = {"runs": float(len(study)), "duration_s_per_run": duration_s}
    for workers in (1, 2):
        t, _ = best_of(repeat, lambda: pipeline(study, workers))  # noqa: B023
        out[f"runs_per_min_{workers}_worker{'s' if workers > 1 else ''}"] = 60 * len(study) / t
        print(
            f"sweep of {len(study)} hexapod runs x {duration_s:g} s, {workers} worker(s): "
            f"{t:.2f} s, {60 * len(study) / t:.0f} runs/min"
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many")
    args = parser.parse_args()
    study = sixteen_runs(args.duration)
    n = len(study)
    print(f"{n}-run hexapod sweep ({STUDY.name}), {args.duration:g} s per run, dt 2 ms")
    print(f"{os.cpu_count()} CPUs; load average before: {os.getloadavg()[0]:.2f}")

    def rate(seconds: float) -> str:
        return f"{seconds:6.2f} s  {60.0 * n / seconds:6.1f} runs/min"

    print("pipeline (run_sweep: simulate + 100 Hz log + analysis):")
    cold = pipeline(study, 2)
    print(f"  2 workers, fork server cold  {rate(cold)}")
    t, _ = best_of(args.repeat, lambda: pipeline(study, 1))
    print(f"  1 worker (serial)            {rate(t)}")
    t, _ = best_of(args.repeat, lambda: pipeline(study, 2))
    print(f"  2 workers (process pool)     {rate(t)}")

    print("stepping only (no log, no analysis):")
    t, reference = best_of(args.repeat, lambda: serial_stepping(study))
    print(f"  serial loop of simulate()    {rate(t)}")
    t, pooled = best_of(args.repeat, lambda: pool_stepping(study, 2))
    print(
        f"  process pool, 2 workers      {rate(t)}  max|dq| {np.abs(pooled - reference).max():.1e}"
    )
    for nthread in (1, 2):
        runs = [resolve(r.experiment) for r in study.runs]  # resolving is not timed
        t, batched = best_of(args.repeat, lambda: batched_stepping(runs, nthread))  # noqa: B023
        diff = np.abs(batched - reference).max()
        print(f"  mujoco.batch, {nthread} thread(s)     {rate(t)}  max|dq| {diff:.1e}")

    print(f"load average after: {os.getloadavg()[0]:.2f} (other processes share the CPUs)")


if __name__ == "__main__":
    main()
