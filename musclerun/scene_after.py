"""The 3D scene added to a finished log: ``/scene`` and ``/tf`` from its model and poses.

A run writes the Foxglove scene while it steps (:mod:`musclerun.scene`); the runs of sweeps
and searches leave it out unless their experiment asks for it (``log.scene_rate_hz`` is 0
there). :func:`add_scene` (``musclerun scene LOG``) writes it afterwards, byte for byte what
the run would have written at that rate:

* the body is rebuilt from the log's ``model.xml`` (:func:`musclerun.provenance.body_of`:
  the text the run compiled), and ``/scene`` is its geometry (:func:`~musclerun.scene.
  scene_update` of the same model, as the run wrote it before its first step);
* at every :func:`~musclerun.scene.scene_every`-th control period, the instants at which
  the run samples ``/tf``, qpos is set from the logged pose (:meth:`~musclerun.body.Body.
  set_pose`: the free joint from ``/body``, the hinge and slide joints from ``/joints``,
  which hold the state's qpos to the bit; a ``body.torso`` that is not the free joint's
  body is placed through its frame, to rounding) and ``mj_kinematics`` gives ``xpos``, ``xquat``
  and ``xmat``, what ``mj_step1`` computed from that state in the run; the
  :class:`~musclerun.scene.SceneRecorder` of a run encodes them. The rate must make these
  instants logged ones: it must divide the log rate. (A run that MuJoCo stopped with an
  error may have written one ``/tf`` message more, at the instant it failed, whose sample
  the log lacks);
* every channel, message (sequence, log and publish time, data), metadata record and
  attachment of the log is copied in its order, chunk by chunk with the log's chunk
  compression; each chunk is followed by the ``/tf`` messages up to its last time, and
  ``/scene`` and ``/tf`` are the channels after the log's own, as in a run. The MCAP
  header names the musclerun that wrote the copy.

Without an output path the log itself gets the scene: the copy is written beside it under
a temporary name and renamed over it when complete, so an error or Ctrl-C leaves the log as
it was. Refused, with one line naming the log: a log that has a scene, an unfinished log,
a robot without a free body (a run writes no scene for it), a moving body whose pose the
log does not hold (a free box obstacle: ``/obstacles`` has its centre, not its
orientation), and a rate whose ``/tf`` instants are not logged ones.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np
import numpy.typing as npt
from mcap.reader import make_reader
from mcap.records import Attachment, Chunk, DataEnd, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary

from musclerun import readouts
from musclerun.body import Body
from musclerun.config import LogConfig, build_experiment
from musclerun.errors import ConfigError, LogFormatError
from musclerun.provenance import body_of, read_recipe
from musclerun.record import (
    Compression,
    Log,
    LogWriter,
    check_musclerun_log,
    log_summary,
    read_log,
)
from musclerun.scene import SCENE_TOPIC, TF_TOPIC, SceneRecorder, scene_every

__all__ = ["SceneAdded", "add_scene", "default_scene_rate_hz"]

POSE_TOPICS = ("/body", "/joints")  # the logged pose: free joint, hinge and slide joints
TF_BATCH = 256  # /tf samples encoded at once

FloatArray = npt.NDArray[np.float64]
_Samples = tuple[FloatArray, list[FloatArray | None]]  # times [s], set_pose's arguments


@dataclass(frozen=True)
class SceneAdded:
    """What :func:`add_scene` wrote: the log with its scene, the ``/tf`` rate [Hz] and
    message count, and the file's size [bytes]."""

    path: Path
    rate_hz: float
    tf_messages: int
    log_bytes: int


def default_scene_rate_hz() -> float:
    """The ``/tf`` rate a run uses unless told otherwise (``log.scene_rate_hz``) [Hz]."""
    return float(LogConfig.model_fields["scene_rate_hz"].default)


def _check_log(path: Path) -> Summary:
    """The log's summary (channels, schemas, chunk indexes); refuses unfinished logs, logs
    of other programs and logs that have a scene."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = log_summary(path)
    check_musclerun_log(summary)
    if not summary["complete"]:
        raise LogFormatError(
            f"{path}: unfinished log ({summary['problem']}); valid: a complete log "
            "(a run that finished, stopped or failed closes its log)"
        )
    present = [t for t in (SCENE_TOPIC, TF_TOPIC) if t in summary["topics"]]
    if present:
        raise LogFormatError(
            f"{path}: the log has a 3D scene already ({', '.join(present)}); valid: a log "
            "without /scene and /tf (runs with log.scene_rate_hz: 0, sweeps, searches)"
        )
    with path.open("rb") as f:
        info = make_reader(f).get_summary()
    ids = sorted(info.channels) if info is not None else []
    if info is None or ids != list(range(1, len(ids) + 1)):
        raise LogFormatError(
            f"{path}: channel ids {ids} are not 1..{len(ids)}; valid: a log written by "
            "musclerun simulate or sweep"
        )
    return info


def _check_body(path: Path, body: Body) -> None:
    if body.torso_id is None:
        raise LogFormatError(
            f"{path}: the robot has no free body, so its runs write no 3D scene; valid: a "
            "log of a robot with a free joint (hexapod, quadruped)"
        )
    unlogged = readouts.other_joints(body)  # poses not in the log
    if unlogged:
        raise LogFormatError(
            f"{path}: the pose of {', '.join(unlogged)} is not in the log (/obstacles holds a "
            "box's centre, not its orientation), so /tf cannot be rebuilt; valid: a log "
            "whose moving bodies are the robot's, posed by /body and /joints"
        )


def _check_rate(path: Path, rate_hz: float, dt_s: float, log_every: int) -> int:
    """Control periods between two ``/tf`` samples at ``rate_hz`` [Hz], which must divide
    the log rate (poses exist only at the logged instants); else ConfigError."""
    log_hz = 1.0 / (log_every * dt_s)
    examples = ", ".join(f"{log_hz / n:.6g}" for n in range(1, 6))
    valid = f"valid: the log rate {log_hz:.6g} Hz divided by a whole number ({examples}, ...)"
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ConfigError(f"{path}: --rate {rate_hz:g}: must be > 0 Hz; {valid}")
    ratio = log_hz / rate_hz
    if ratio < 1 - 1e-9 or not math.isclose(ratio, round(ratio), rel_tol=1e-4):
        raise ConfigError(
            f"{path}: --rate {rate_hz:g}: does not divide the log rate, and poses exist "
            f"only at the logged samples; {valid}"
        )
    return scene_every(rate_hz, dt_s)  # round(ratio) log periods


def _poses(path: Path, body: Body, log: Log) -> _Samples:
    """The logged times [s] (n,) and the arguments of :meth:`Body.set_pose` (joint
    positions (n, n_joints) or None, torso positions (n, 3), orientations (n, 4))."""
    streams = log.streams
    pose = streams.get("/body")
    if pose is None or pose.names != [body.torso_name]:
        got = "no /body" if pose is None else f"/body names {pose.names}"
        raise LogFormatError(
            f"{path}: {got}, but model.xml's torso is {body.torso_name!r}; valid: a log "
            "with the torso's pose on /body"
        )
    if not body.joint_names:
        return pose.time_s, [None, pose.fields["position"], pose.fields["orientation"]]
    joints = streams.get("/joints")
    if joints is None:
        raise LogFormatError(
            f"{path}: no /joints, so the joints {', '.join(body.joint_names)} have no pose; "
            "valid: a log with /joints"
        )
    if list(joints.names) != list(body.joint_names) or not np.array_equal(
        joints.time_s, pose.time_s
    ):
        raise LogFormatError(
            f"{path}: /joints ({', '.join(joints.names)}) does not match model.xml's "
            f"joints ({', '.join(body.joint_names)}) or /body's times; valid: a log as "
            "musclerun simulate writes it"
        )
    return pose.time_s, [
        joints.fields["position"],
        pose.fields["position"],
        pose.fields["orientation"],
    ]


class _TfSamples:
    """The ``/tf`` samples: the body posed at each logged instant and handed to the run's
    scene recorder, in time order."""

    def __init__(
        self, body: Body, scene: SceneRecorder, times_s: FloatArray, poses: Sequence[Any]
    ) -> None:
        self.body, self.scene = body, scene
        self.times_s, self.poses = times_s, poses
        self.times_ns = np.rint(times_s * 1e9).astype(np.int64)  # the log times [ns]
        self.next = 0  # the next sample to record
        self.written = 0  # /tf messages written

    def until(self, t_ns: int) -> None:
        """Records and writes the samples at log times <= ``t_ns`` [ns]."""
        m, d, scene = self.body.model, self.body.data, self.scene
        while self.next < len(self.times_ns) and self.times_ns[self.next] <= t_ns:
            i = self.next
            self.body.set_pose(*(None if p is None else p[i] for p in self.poses))
            mujoco.mj_kinematics(m, d)  # xpos, xquat, xmat as mj_step1 computed them
            d.time = float(self.times_s[i])
            scene.record(d)
            if scene.full:
                self.written += scene.count
                scene.flush()
            self.next += 1
        self.written += scene.count
        scene.flush()


def _copy_messages(
    source: Path, writer: LogWriter, messages: Sequence[Message], expected: dict[int, int]
) -> None:
    """Writes ``messages`` (their order kept) on the writer's channels of the same ids;
    their sequence numbers and times must be what the writer gives (a musclerun log's)."""
    i = 0
    while i < len(messages):
        cid = messages[i].channel_id
        j = i
        while j < len(messages) and messages[j].channel_id == cid:
            j += 1
        run = messages[i:j]
        seq = expected[cid]
        for k, msg in enumerate(run):
            if msg.sequence != (seq + k) & 0xFFFFFFFF or msg.publish_time != msg.log_time:
                raise LogFormatError(
                    f"{source}: a message of channel {cid} has sequence {msg.sequence} and "
                    f"publish time {msg.publish_time} (log time {msg.log_time}); valid: a log "
                    "written by musclerun simulate or sweep"
                )
        writer.write_raw_many(cid, [m.log_time for m in run], [m.data for m in run])
        expected[cid] = (seq + len(run)) & 0xFFFFFFFF
        i = j


def _open_copy(target: Path, info: Summary) -> LogWriter:
    """A writer of ``target`` with the channels of ``info`` (same ids, schemas, metadata)
    and its chunk compression; its chunks end only where the caller ends them."""
    kinds = {c.compression or "none" for c in info.chunk_indexes}  # "": uncompressed
    writer = LogWriter(
        target,
        [],
        flush_interval_messages=0,
        chunk_size=1 << 40,
        compression=cast(Compression, kinds.pop() if len(kinds) == 1 else "lz4"),
    )
    for cid in sorted(info.channels):
        c = info.channels[cid]
        s = info.schemas[c.schema_id]
        writer.add_raw_channel(
            c.topic, s.name, s.encoding, s.data, c.message_encoding, dict(c.metadata)
        )
    return writer


def _write(
    source: Path, target: Path, info: Summary, body: Body, every: int, samples: _Samples
) -> int:
    """Writes ``target``: every record of ``source`` in its order, chunk by chunk, with
    the scene; returns the number of ``/tf`` messages."""
    with _open_copy(target, info) as writer:
        scene = SceneRecorder(body.model, writer, every, TF_BATCH)  # writes /scene
        tf = _TfSamples(body, scene, *samples)
        expected = dict.fromkeys(info.channels, 1)  # the next sequence number per channel
        with source.open("rb") as f:
            for record in StreamReader(f, emit_chunks=True).records:
                if isinstance(record, DataEnd):
                    break
                if isinstance(record, Metadata):
                    writer.add_metadata(record.name, dict(record.metadata))
                elif isinstance(record, Attachment):
                    writer.add_attachment(record.name, record.data, record.media_type)
                elif isinstance(record, Chunk):  # its messages, then /tf up to its end
                    inner = [r for r in breakup_chunk(record) if isinstance(r, Message)]
                    _copy_messages(source, writer, inner, expected)
                    tf.until(record.message_end_time)
                    writer.end_chunk()
                elif isinstance(record, Message):  # outside a chunk (MCAP allows it)
                    _copy_messages(source, writer, [record], expected)
        tf.until(np.iinfo(np.int64).max)
    return tf.written


def add_scene(
    log_path: Path | str, output: Path | str | None = None, rate_hz: float | None = None
) -> SceneAdded:
    """Add the 3D scene (``/scene``, ``/tf`` at ``rate_hz``) to a finished log.

    Args:
        log_path: a complete musclerun log without a scene.
        output: the new log (default: the log itself, replaced once the copy is complete).
        rate_hz: the ``/tf`` rate [Hz]; default a run's (:func:`default_scene_rate_hz`).
            Its period must be a whole number of the log's sample periods.

    Raises:
        LogFormatError, ConfigError: one line naming the log (see the module docstring).
    """
    path = Path(log_path)
    out = path if output is None else Path(output)
    rate = default_scene_rate_hz() if rate_hz is None else float(rate_hz)
    info = _check_log(path)
    recipe = read_recipe(path)
    exp = build_experiment(dict(recipe.experiment), str(path), Path.cwd())
    every = _check_rate(path, rate, exp.control_dt_s, exp.log_every)
    topics = {c.topic for c in info.channels.values()}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = read_log(path, topics=[t for t in POSE_TOPICS if t in topics])
    body = body_of(path, log.metadata, log.attachments)
    _check_body(path, body)
    times_s, poses = _poses(path, body, log)
    chosen = np.arange(0, len(times_s), every // exp.log_every)  # the run's /tf instants
    samples = (times_s[chosen], [None if p is None else p[chosen] for p in poses])
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        written = _write(path, tmp, info, body, every, samples)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return SceneAdded(out, rate, written, out.stat().st_size)
