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
   model stepped in C threads, persistent) with the neuron controller vectorised over
   (16, 24), on 1 and 2 threads. The batched final states are compared with the serial
   ones (max |qpos difference|).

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
from musclerun.neuron import sigmoid_activity
from musclerun.simulate import simulate
from musclerun.sweep import Study, expand_study, run_sweep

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
        result = run_sweep(study, Path(tmp), workers=workers, resume=False)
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


def batched_stepping(
    runs: list[ResolvedRun], nthread: int, log_dir: Path | None = None
) -> np.ndarray:
    """All runs in one mujoco.batch.Batch; the controller of simulate(), vectorised.

    Same order of operations as simulate(): positions/velocities of the state (mj_step1),
    neurons read the tendon lengths and set the targets, then the rest of the step; with
    ``stage=mjSTAGE_VEL`` each batch step ends with the next step's mj_step1 stages.
    With ``log_dir``, each run also writes simulate()'s log (same topics, rate, metadata)
    to ``log_dir/<i>.mcap``, from this one process.
    """
    from mujoco.batch import Batch

    from musclerun.simulate import _open_log  # the log of simulate(), reused
    from musclerun.streams import topics, write_topics

    r0 = runs[0]
    exp = r0.experiment
    if any(r.experiment.substeps != 1 for r in runs):
        raise ValueError("this benchmark steps one physics step per control period")
    model = r0.body.model
    n = len(runs)
    batch = Batch(model, n, nthread=nthread, persistent=True)
    acts = r0.body.actuator_ids
    for name in ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange"):
        values = np.stack([getattr(r.body.model, name) for r in runs])
        if not np.array_equal(values, np.broadcast_to(values[0], values.shape)):
            batch.expand(name)[...] = values  # per-run muscle parameters
    tendon_length = batch.bind("ten_length")
    ctrl = batch.bind("ctrl")
    tendons = r0.body.tendon_ids

    def stack(attr: str) -> np.ndarray:
        return np.stack([getattr(r.neuron, attr) for r in runs])

    a, w_s, w_y, y_b = stack("a"), stack("w_s"), stack("w_y"), stack("y_b")
    dt = exp.control_dt_s
    decay = np.exp(-dt / stack("tau_x_s"))
    db_gain = dt / stack("tau_b_s")
    mixing = np.stack([r.mixing for r in runs])  # (n, m, m)
    s_min = np.stack([r.s_min_m for r in runs])
    span = np.stack([r.s_max_m for r in runs]) - s_min
    x = np.stack([r.x0 for r in runs])
    b = np.stack([r.b0 for r in runs])
    y = sigmoid_activity(x, b, a)
    writers = (
        [] if log_dir is None else [_open_log(r, log_dir / f"{i}.mcap") for i, r in enumerate(runs)]
    )
    body = r0.body
    layout = topics(body)
    qpos, qvel, time_s = batch.bind("qpos"), batch.bind("qvel"), batch.bind("time")
    tendon_velocity = batch.bind("ten_velocity")
    force, sensors = batch.bind("actuator_force"), batch.bind("sensordata")
    fq = body.free_qpos if body.free_qpos is not None else 0
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_VEL)
    for k in range(int(round(exp.duration_s / dt))):
        length = tendon_length[:, tendons]
        s_rel = (length - s_min) / span
        u = w_s * s_rel + w_y * y
        x = u + (x - u) * decay
        b += db_gain * (y - y_b)
        y = sigmoid_activity(x, b, a)
        target = s_min + span * np.matmul(mixing, y[:, :, None])[:, :, 0]
        ctrl[:, acts] = target
        log_now = bool(writers) and k % exp.log_every == 0
        if log_now:
            t_ns = np.round(time_s * 1e9).astype(np.int64)
            velocity = tendon_velocity[:, tendons]
            q, v = qpos.copy(), qvel.copy()
        batch.step(stage=mujoco.mjtStage.mjSTAGE_VEL)
        if log_now:
            muscle_force = force[:, acts]
            feet = sensors[:, body.foot_sensor_adr]
            for i, w in enumerate(writers):
                sample = {
                    "x": x[i],
                    "b": b[i],
                    "y": y[i],
                    "length": length[i],
                    "length_rel": s_rel[i],
                    "target": target[i],
                    "velocity": velocity[i],
                    "force": muscle_force[i],
                    "joint_position": q[i, body.joint_qpos],
                    "joint_velocity": v[i, body.joint_dof],
                    "protraction": q[i, body.swing_qpos],
                    "lift": q[i, body.lift_qpos],
                    "torso_position": q[i, fq : fq + 3],
                    "torso_quat": q[i, fq + 3 : fq + 7],
                    "foot_force": feet[i],
                }
                write_topics(w, layout, int(t_ns[i]), sample)
    for w in writers:
        w.add_metadata("musclerun.run", {"status": "completed", "message": ""})
        w.close()
    return np.array(qpos)


def _analyze(path: Path) -> dict[str, Any]:
    from musclerun.analysis import analyze_log

    return analyze_log(path, path.with_suffix(""), figures=False).metrics


def batched_pipeline(study: Study, nthread: int) -> tuple[float, float]:
    """Wall time [s] of batched stepping with the logs, then the analysis on 2 processes;
    and the largest difference of any logged value from run_sweep's logs (run 0)."""
    from musclerun.record import read_log

    runs = [resolve(r.experiment) for r in study.runs]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        batched_stepping(runs, nthread, Path(tmp))
        logs = [Path(tmp) / f"{i}.mcap" for i in range(len(runs))]
        with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("forkserver")) as pool:
            list(pool.map(_analyze, logs))
        wall = time.perf_counter() - t0
        reference = Path(tmp) / "reference.mcap"
        simulate(resolve(study.runs[0].experiment), reference)
        ours, theirs = read_log(logs[0]), read_log(reference)
        diff = max(
            float(np.abs(ours.stream(t).fields[f] - theirs.stream(t).fields[f]).max())
            for t in theirs.streams
            for f in theirs.stream(t).fields
        )
    return wall, diff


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

    for nthread in (1, 2):
        t, (_, diff) = best_of(args.repeat, lambda: batched_pipeline(study, nthread))  # noqa: B023
        print(
            f"  mujoco.batch {nthread} thread(s) + logs, analysis on 2 processes {rate(t)}  "
            f"max|logged difference| {diff:.1e}"
        )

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
