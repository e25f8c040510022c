"""The step loop that joins the body, the neuron controller and the recorder.

One control period: ``mj_step1`` (positions and velocities, tendon lengths of the current
state) -> the neurons read the muscle lengths and set the target lengths -> ``mj_step2``
(MuJoCo evaluates the force law in the actuators and integrates) -> the remaining
``substeps - 1`` physics steps with ``mj_step``. A logged sample holds the state at the
start of the control period and the forces MuJoCo applied from it, so every field of one
sample describes the same instant. Timestamps are simulation time.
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
from musclerun.body import Body
from musclerun.errors import SimulationUnstable
from musclerun.expand import ResolvedRun
from musclerun.interrupt import stop_on_signals
from musclerun.neuron import NeuronController
from musclerun.provenance import EXPERIMENT_RECORD, attachments, experiment_record
from musclerun.record import LogWriter, StreamSpec
from musclerun.scene import open_scene

CHECK_INTERVAL_S = 0.05  # how often the state is checked for NaN and MuJoCo warnings [s]


@dataclass
class RunResult:
    """What a finished (or stopped) run reports."""

    status: str  # "completed", "interrupted" or "unstable"
    steps: int  # physics steps taken
    sim_time_s: float
    wall_time_s: float
    log_path: Path | None
    log_bytes: int
    message: str = ""

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def default_log_path(run: ResolvedRun) -> Path:
    """``log.path`` of the experiment, else ``out/<name>.mcap`` in the working directory."""
    exp = run.experiment
    return exp.log.path if exp.log.path is not None else Path("out") / f"{exp.name}.mcap"


def stream_specs(run: ResolvedRun) -> list[StreamSpec]:
    """The log's topics for this robot (the log format, documented in the README)."""
    body = run.body
    n, nj = len(body.muscle_names), len(body.joint_names)
    names = tuple(body.muscle_names)
    specs = [
        StreamSpec("/neurons", "musclerun/msg/Neurons", (("x", n), ("b", n), ("y", n)), names),
        StreamSpec(
            "/muscles",
            "musclerun/msg/Muscles",
            tuple((f, n) for f in ("length", "length_rel", "target", "velocity", "force")),
            names,
            {"length": "m", "length_rel": "1", "target": "m", "velocity": "m/s", "force": "N"},
        ),
    ]
    if nj:
        specs.append(
            StreamSpec(
                "/joints",
                "musclerun/msg/Joints",
                (("position", nj), ("velocity", nj)),
                tuple(body.joint_names),
                {"position": "rad", "velocity": "rad/s"},
            )
        )
    if body.legs:
        nl = len(body.legs)
        specs.append(
            StreamSpec(
                "/legs",
                "musclerun/msg/Legs",
                (("protraction", nl), ("lift", nl)),
                tuple(body.legs),
                {"protraction": "rad", "lift": "rad"},
            )
        )
    if body.torso_name is not None:
        specs.append(
            StreamSpec(
                "/body",
                "musclerun/msg/Body",
                (("position", 3), ("orientation", 4)),
                (body.torso_name,),
                {"position": "m (x, y, z)", "orientation": "quaternion (w, x, y, z)"},
            )
        )
    if body.foot_names:
        specs.append(
            StreamSpec(
                "/contacts",
                "musclerun/msg/Contacts",
                (("normal_force", len(body.foot_names)),),
                tuple(body.foot_names),
                {"normal_force": "N"},
            )
        )
    return specs


def versions() -> dict[str, str]:
    """Versions of the software that produced a log."""
    return {
        "musclerun": musclerun.__version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def _open_log(run: ResolvedRun, path: Path) -> LogWriter:
    exp = run.experiment
    specs = stream_specs(run)
    # the writer hands a finished chunk to the OS every flush_interval_s of simulated time
    per_flush = exp.log.flush_interval_s * exp.log.rate_hz * len(specs)
    writer = LogWriter(path, specs, flush_interval_messages=max(1, round(per_flush)))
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
    for name, data, media_type in attachments(run):
        writer.add_attachment(name, data, media_type)
    return writer


class _Sampler:
    """Writes one logged sample of every stream (the topics of :func:`stream_specs`).

    ``capture`` runs after ``mj_step1`` and writes the streams of the current state
    (the writer copies the values at once); ``write`` runs after ``mj_step2`` and adds the
    streams that hold the forces MuJoCo applied from that state.
    """

    def __init__(self, body: Body, ctrl: NeuronController, writer: LogWriter) -> None:
        self.body, self.ctrl, self.writer = body, ctrl, writer
        self.has_joints = bool(body.joint_names)
        self.has_legs = bool(body.legs)
        self.has_torso = body.torso_id is not None
        self.has_feet = bool(body.foot_names)
        self.t_ns = 0

    def capture(self, time_s: float, length: np.ndarray, target: np.ndarray) -> None:
        body, ctrl, w = self.body, self.ctrl, self.writer
        t = self.t_ns = int(round(time_s * 1e9))
        self.length, self.target = length, target
        self.velocity = body.muscle_velocities()  # a copy: mj_step2 integrates
        w.write("/neurons", t, (ctrl.x, ctrl.b, ctrl.y))
        if self.has_joints:
            w.write("/joints", t, (body.joint_positions(), body.joint_velocities()))
        if self.has_legs:
            w.write("/legs", t, (body.protraction(), body.lift()))
        if self.has_torso:
            w.write("/body", t, (body.torso_position(), body.torso_quat()))

    def write(self) -> None:
        body, ctrl, w, t = self.body, self.ctrl, self.writer, self.t_ns
        w.write(
            "/muscles",
            t,
            (self.length, ctrl.s_rel, self.target, self.velocity, body.muscle_forces()),
        )
        if self.has_feet:
            w.write("/contacts", t, (body.foot_forces(),))


def simulate(
    run: ResolvedRun,
    log_path: Path | None = None,
    *,
    progress: Callable[[float], None] | None = None,
    log_enabled: bool | None = None,
) -> RunResult:
    """Run one resolved experiment; write its MCAP log unless logging is off.

    ``progress`` is called with the simulated time [s] about a hundred times per run.
    SIGINT/SIGTERM stop the run cleanly (status "interrupted", the log is finished).
    A run that becomes unstable raises SimulationUnstable after the log is finished.
    """
    exp = run.experiment
    body = run.body
    m, d = body.model, body.data
    mujoco.mj_resetData(m, d)
    ctrl = NeuronController(
        run.neuron, run.mixing, run.s_min_m, run.s_max_m, exp.control_dt_s, run.x0, run.b0
    )
    logging_on = exp.log.enabled if log_enabled is None else log_enabled
    path = (log_path or default_log_path(run)) if logging_on else None
    writer = _open_log(run, path) if path is not None else None
    n_control = int(round(exp.duration_s / exp.control_dt_s))
    substeps = exp.substeps
    log_every = exp.log_every
    report_every = max(1, n_control // 100)
    check_every = max(1, int(round(CHECK_INTERVAL_S / exp.control_dt_s)))
    sampler = _Sampler(body, ctrl, writer) if writer is not None else None
    status, message, steps, sim_t = "completed", "", 0, 0.0
    # Foxglove 3D scene (musclerun.scene): /scene once, /tf at log.scene_rate_hz
    scene_rate = exp.log.scene_rate_hz if body.torso_id is not None else 0.0  # free body only
    scene = open_scene(m, writer, scene_rate, exp.control_dt_s)
    t0 = time.perf_counter()
    error: SimulationUnstable | None = None
    try:
        with stop_on_signals() as stop, _capture_mujoco_warnings() as mj_warnings:
            for k in range(n_control):
                mujoco.mj_step1(m, d)
                if scene is not None and k % scene.every == 0:
                    scene.record(d)  # body poses of this instant (kinematics of mj_step1)
                length = body.muscle_lengths()
                target = ctrl.step(length)
                body.set_targets(target)
                log_now = k % log_every == 0
                if sampler is not None and log_now:
                    sampler.capture(d.time, length, target)  # the state before the step
                mujoco.mj_step2(m, d)
                steps += 1
                if sampler is not None and log_now:
                    sampler.write()  # with the forces MuJoCo applied from that state
                for _ in range(substeps - 1):
                    mujoco.mj_step(m, d)
                    steps += 1
                sim_t = (k + 1) * exp.control_dt_s  # MuJoCo resets d.time on a bad state
                if k % check_every == 0 or k == n_control - 1:
                    problem = _instability(body, ctrl)
                    if problem:
                        status = "unstable"
                        detail = f": {mj_warnings[0]}" if mj_warnings else ""
                        message = (
                            f"{run.source}: simulation became unstable at t = {sim_t:.4f} s "
                            f"({problem}{detail}); try a smaller timestep_s or control_period_s, "
                            "or a larger muscle.gamma_N_s_per_m"
                        )
                        error = SimulationUnstable(message)
                        break
                if progress is not None and k % report_every == 0:
                    progress(sim_t)
                if stop.is_set():
                    status = "interrupted"
                    message = f"interrupted at t = {sim_t:.3f} s; the log was finished cleanly"
                    break
    finally:
        wall = time.perf_counter() - t0
        nbytes = 0
        if writer is not None:
            if scene is not None:
                scene.flush()  # the last /tf samples
            writer.add_metadata(
                "musclerun.run",
                {
                    "status": status,
                    "message": message,
                    "sim_time_s": repr(sim_t),
                    "steps": str(steps),
                },
            )
            writer.close()
            nbytes = path.stat().st_size if path is not None else 0
    if progress is not None:
        progress(sim_t)
    result = RunResult(status, steps, sim_t, wall, path, nbytes, message)
    if error is not None:
        raise error
    return result


@contextmanager
def _capture_mujoco_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warning texts instead of letting MuJoCo print them."""
    texts: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda msg: texts.append(" ".join(str(msg).split())))
    try:
        yield texts
    finally:
        mujoco.set_mju_user_warning(previous)


def _instability(body: Body, ctrl: NeuronController) -> str:
    """A description of a numerical problem, or '' when the state is finite and warning-free."""
    if body.warning_count():
        warns = body.warnings()
        return "MuJoCo warning " + ", ".join(f"{k} x{v}" for k, v in warns.items())
    d = body.data
    if not (np.isfinite(d.qacc).all() and np.isfinite(ctrl.x).all() and np.isfinite(ctrl.b).all()):
        return "NaN or Inf in the state"
    return ""
