"""The step loop that joins the body, the neuron controller and the recorder.

One control period: ``mj_step1`` (positions and velocities, tendon lengths of the current
state) -> the neurons read the muscle lengths and set the target lengths -> ``mj_step2``
(MuJoCo evaluates the force law in the actuators and integrates) -> the remaining
``substeps - 1`` physics steps with ``mj_step``. A logged sample holds the state at the
start of the control period and the forces MuJoCo applied from it, so every field of one
sample describes the same instant. Timestamps are simulation time.

The control periods run in segments (musclerun.steploop: compiled where it applies, else
Python, with the same results); between two segments this module applies the events, ends
the log's chunk, hands full sample rows to the writer, reports progress, and looks at a
stop request.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

import musclerun
from musclerun.errors import SimulationFailed, SimulationUnstable, one_line
from musclerun.events import EVENTS_RECORD, Schedule
from musclerun.expand import ResolvedRun
from musclerun.interrupt import stop_on_signals
from musclerun.neuron import NeuronController
from musclerun.provenance import EXPERIMENT_RECORD, attachments, experiment_record
from musclerun.record import Compression, Log, LogWriter
from musclerun.scene import SceneRecorder, open_scene
from musclerun.steploop import Loop, MujocoStop, instability, periods
from musclerun.streams import Sampler, stream_specs

ENVIRONMENT_RECORD = "musclerun.environment"  # the environment as run, and what was built
CHECK_INTERVAL_S = 0.05  # how often the state is checked for NaN and MuJoCo warnings [s]
SEGMENT_PERIODS = 250  # control periods between two looks at a stop request, at most


@dataclass
class RunResult:
    """What a finished (or stopped) run reports."""

    status: str  # "completed", "interrupted", "unstable" or "failed" (a MuJoCo error)
    steps: int  # physics steps taken
    sim_time_s: float
    wall_time_s: float
    log_path: Path | None
    log_bytes: int
    message: str = ""
    log: Log | None = None  # the finished log as read back (simulate's keep_log), else None

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def default_log_path(run: ResolvedRun) -> Path:
    """``log.path`` of the experiment, else ``out/<name>.mcap`` in the working directory."""
    exp = run.experiment
    return exp.log.path if exp.log.path is not None else Path("out") / f"{exp.name}.mcap"


def versions() -> dict[str, str]:
    """Versions of the software that produced a log."""
    return {
        "musclerun": musclerun.__version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def _open_log(
    run: ResolvedRun, path: Path, compression: Compression | None, keep: bool = False
) -> LogWriter:
    # simulate() ends a chunk (hands it to the OS) every log.flush_interval_s of simulated
    # time; the writer itself only at chunk_size
    # chunks are compressed and written in the writer's thread while the step loop runs
    writer = LogWriter(
        path,
        stream_specs(run.body),
        flush_interval_messages=0,
        compression=compression,
        background=True,
        keep=keep,
    )
    writer.add_metadata(EXPERIMENT_RECORD, experiment_record(run))
    writer.add_metadata("musclerun.resolved", {"json": json.dumps(run.summary())})
    writer.add_metadata("musclerun.versions", versions())
    body = run.body
    writer.add_metadata(
        "musclerun.body",
        {
            "mass_kg": repr(body.mass_kg),
            "body_length_m": repr(body.body_length_m),
            "legs": json.dumps(body.legs),
            "feet": json.dumps(body.foot_names),
            "torso": body.torso_name or "",
        },
    )
    env = run.experiment.environment
    world = run.world.as_dict() if run.world is not None else {}
    writer.add_metadata(
        ENVIRONMENT_RECORD,
        {"json": json.dumps({"environment": env.model_dump(mode="json"), "world": world})},
    )
    for name, data, media_type in attachments(run):
        writer.add_attachment(name, data, media_type)
    return writer


def controller(run: ResolvedRun) -> NeuronController:
    """The neuron controller of a run at its initial state (x0, b0), as :func:`simulate`
    starts it."""
    return NeuronController(
        run.neuron,
        run.mixing,
        run.s_min_m,
        run.s_max_m,
        run.experiment.control_dt_s,
        run.x0,
        run.b0,
    )


def simulate(
    run: ResolvedRun,
    log_path: Path | None = None,
    *,
    progress: Callable[[float], None] | None = None,
    log_enabled: bool | None = None,
    sync_log: bool = True,
    log_compression: Compression | None = None,
    keep_log: bool = False,
) -> RunResult:
    """Run one resolved experiment; write its MCAP log unless logging is off.

    ``sync_log=False``: the finished log is not fsynced (the caller syncs it, overlapped
    with other work, or removes it). ``log_compression``: the log's chunk compression
    (default lz4, see :class:`~musclerun.record.LogWriter`). ``keep_log``: the result's
    ``log`` is the finished log as :func:`~musclerun.record.read_log` would read it back,
    from the records in memory (:meth:`~musclerun.record.LogWriter.kept_log`).

    ``progress`` is called with the simulated time [s] about a hundred times per run.
    SIGINT/SIGTERM stop the run cleanly (status "interrupted", the log is finished).
    A run that becomes unstable raises SimulationUnstable after the log is finished; one
    that MuJoCo stops with an error (status "failed") raises SimulationFailed after it.
    """
    exp = run.experiment
    body = run.body
    m, d = body.model, body.data
    mujoco.mj_resetData(m, d)
    ctrl = controller(run)
    logging_on = exp.log.enabled if log_enabled is None else log_enabled
    path = (log_path or default_log_path(run)) if logging_on else None
    writer = _open_log(run, path, log_compression, keep_log) if path is not None else None
    dt = exp.control_dt_s
    n_control = int(round(exp.duration_s / dt))
    substeps = exp.substeps
    report_every = max(1, n_control // 100)
    report = report_every if progress is not None else 0
    check_every = max(1, int(round(CHECK_INTERVAL_S / exp.control_dt_s)))
    # every flush_every control periods the samples go to the writer, which ends a chunk
    flush_every = max(1, int(round(exp.log.flush_interval_s / exp.control_dt_s)))
    batch = min(4096, -(-flush_every // exp.log_every))  # samples per flush interval, at most
    sampler = Sampler(body, ctrl, writer, batch) if writer is not None else None
    schedule = Schedule.of(exp.environment, body, exp.control_dt_s, run.source)
    if writer is not None:
        schedule.open_log(writer)
    events = schedule if schedule.events else None
    status, message, steps, sim_t = "completed", "", 0, 0.0
    # Foxglove 3D scene (musclerun.scene): /scene once, /tf at log.scene_rate_hz
    scene_rate = exp.log.scene_rate_hz if body.torso_id is not None else 0.0  # free body only
    scene = open_scene(m, writer, scene_rate, exp.control_dt_s, flush_every)
    loop = Loop(body, ctrl, sampler, scene, substeps, exp.log_every, check_every, n_control)
    run_periods = periods(loop)
    t0 = time.perf_counter()
    error: SimulationUnstable | SimulationFailed | None = None
    try:
        with stop_on_signals() as stop, _capture_mujoco_warnings() as mj_warnings:
            k = 0
            while k < n_control:
                if events is not None:
                    events.apply(k, k * dt)  # pushes and damage due now
                end = _segment_end(k, loop, events, flush_every if writer else 0, report)
                try:
                    k, bad = run_periods.run(k, end)
                except MujocoStop as stopped:  # periods before stopped.period are complete
                    steps, sim_t = stopped.period * substeps, stopped.period * dt
                    status = "failed"
                    message = (
                        f"{run.source}: MuJoCo stopped the run at t = {sim_t:.4f} s: "
                        f"{one_line(stopped.text)}"
                    )
                    error = SimulationFailed(message)
                    break
                steps, sim_t = k * substeps, k * dt  # MuJoCo resets d.time on a bad state
                if scene is not None and scene.full:
                    scene.flush()
                if sampler is not None and sampler.full:
                    sampler.flush()
                if writer is not None and k % flush_every == 0:
                    _end_chunk(writer, sampler, scene)
                if bad:
                    problem = instability(body, ctrl)
                    status = "unstable"
                    detail = f": {mj_warnings[0]}" if mj_warnings else ""
                    message = (
                        f"{run.source}: simulation became unstable at t = {sim_t:.4f} s "
                        f"({problem}{detail}); try a smaller timestep_s or control_period_s, "
                        "or a larger muscle.gamma_N_s_per_m"
                    )
                    error = SimulationUnstable(message)
                    break
                if progress is not None and (k - 1) % report_every == 0:
                    progress(sim_t)
                if stop.is_set():
                    status = "interrupted"
                    message = f"interrupted at t = {sim_t:.3f} s; the log was finished cleanly"
                    break
    finally:
        wall = time.perf_counter() - t0
        nbytes = 0
        if writer is not None:
            if sampler is not None:
                sampler.flush()  # the last samples
            if scene is not None:
                scene.flush()  # the last /tf samples
            if events is not None:
                writer.add_metadata(EVENTS_RECORD, events.record())
            writer.add_metadata(
                "musclerun.run",
                {
                    "status": status,
                    "message": message,
                    "sim_time_s": repr(sim_t),
                    "steps": str(steps),
                },
            )
            writer.close(sync=sync_log)
            nbytes = path.stat().st_size if path is not None else 0
        schedule.restore()  # the model as resolved, for another simulate() of this run
    if progress is not None:
        progress(sim_t)
    if error is not None:
        raise error
    kept = writer.kept_log() if writer is not None and keep_log else None
    return RunResult(status, steps, sim_t, wall, path, nbytes, message, kept)


def _segment_end(
    k: int, loop: Loop, events: Schedule | None, flush_every: int, report_every: int
) -> int:
    """The end (exclusive) of the segment of control periods that starts at ``k``: the
    next period that needs the step loop's Python part (an event starts or ends, a chunk
    ends, progress is reported, the sampler's or the scene's rows are full), at most
    SEGMENT_PERIODS on, so that a stop request is seen soon."""
    end = min(loop.n_control, k + SEGMENT_PERIODS)
    if flush_every:
        end = min(end, (k // flush_every + 1) * flush_every)
    if events is not None:
        due = events.next_change(k)
        if due is not None:
            end = min(end, due)
    if report_every:
        end = min(end, -(-k // report_every) * report_every + 1)
    rows: list[tuple[int, int]] = []  # (periods between samples, samples that still fit)
    if loop.sampler is not None:
        rows.append((loop.log_every, loop.sampler.batch - loop.sampler.n))
    if loop.scene is not None:
        rows.append((loop.scene.every, loop.scene.batch - loop.scene.count))
    for every, left in rows:  # end after the period of the last sample that fits
        end = min(end, (-(-k // every) + left - 1) * every + 1)
    return end


def _end_chunk(writer: LogWriter, sampler: Sampler | None, scene: SceneRecorder | None) -> None:
    """The samples so far go to the writer, which writes them as one chunk (to the OS)."""
    if sampler is not None:
        sampler.flush()
    if scene is not None:
        scene.flush()
    writer.end_chunk()


@contextmanager
def _capture_mujoco_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warning texts instead of letting MuJoCo print them."""
    texts: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda msg: texts.append(one_line(msg)))
    try:
        yield texts
    finally:
        mujoco.set_mju_user_warning(previous)
