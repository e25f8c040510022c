"""What a log gives to play back: its pose, muscle, obstacle and event streams on the time
base of the pose stream (:class:`Replay`), and the body it simulated."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from musclerun.errors import LogFormatError
from musclerun.record import Log
from musclerun.render.errors import RenderError
from musclerun.render.frames import FloatArray, held


@dataclass
class Replay:
    """The logged state needed to pose the model, on the sample times of ``time_s``."""

    time_s: FloatArray  # (n,)
    body_pos: FloatArray | None  # (n, 3)
    body_quat: FloatArray | None  # (n, 4), w x y z
    joint_names: list[str]
    joint_pos: FloatArray | None  # (n, n_joints)
    muscle_names: list[str]
    activity: FloatArray | None  # (n, n_muscles), 0..1
    force: FloatArray | None = None  # (n, n_muscles), |F| [N], when the log has /muscles
    key: tuple[str, str] | None = None  # colour key labels at activity 0 and 1
    obstacle_names: list[str] = field(default_factory=list)  # /obstacles (geom names)
    obstacle_pos: FloatArray | None = None  # (n, 3 n_obstacles), geom centres [m]
    amputations: list[tuple[float, list[str]]] = field(default_factory=list)  # (t [s], bodies)


def replay(log: Log) -> Replay:
    """The pose and muscle streams of a log, all on the time base of the pose stream."""
    streams = log.streams
    pose_topic = next((t for t in ("/joints", "/body") if t in streams), None)
    if pose_topic is None:
        raise LogFormatError(
            f"{log.path}: nothing to render: the log has neither /joints nor /body; "
            f"topics present: {sorted(streams) or 'none'}"
        )
    t = streams[pose_topic].time_s
    body = streams.get("/body")
    joints = streams.get("/joints")
    activity, force, muscle_names, key = None, None, [], None
    if "/muscles" in streams:
        muscles = streams["/muscles"]
        muscle_names = muscles.names
        force = held(muscles.time_s, np.abs(np.nan_to_num(muscles.fields["force"])), t)
    elif "/neurons" in streams:
        neurons = streams["/neurons"]
        muscle_names = neurons.names
        activity = held(neurons.time_s, np.clip(neurons.fields["y"], 0.0, 1.0), t)
        key = ("y 0", "1")
    obstacles = streams.get("/obstacles")
    return Replay(
        time_s=t,
        body_pos=None if body is None else held(body.time_s, body.fields["position"], t),
        body_quat=None if body is None else held(body.time_s, body.fields["orientation"], t),
        joint_names=[] if joints is None else joints.names,
        joint_pos=None if joints is None else held(joints.time_s, joints.fields["position"], t),
        muscle_names=muscle_names,
        activity=activity,
        force=force,
        key=key,
        obstacle_names=[] if obstacles is None else obstacles.names,
        obstacle_pos=None
        if obstacles is None
        else held(obstacles.time_s, obstacles.fields["position"], t),
        amputations=_amputations(log),
    )


def _amputations(log: Log) -> list[tuple[float, list[str]]]:
    """The legs lost during the run (``musclerun.events``, kind ``amputate``): the time it
    happened (``applied_at_s``) [s] and the bodies of the lower leg, for each; events that
    never happened (a run shorter than their time) are left out."""
    record = log.metadata.get("musclerun.events")
    if record is None:
        return []
    try:
        events = json.loads(record.get("json", "[]"))
    except ValueError as err:
        raise LogFormatError(f"{log.path}: musclerun.events is not JSON: {err}") from None
    return [
        (float(e["applied_at_s"]), [str(b) for b in e.get("lower_leg", [])])
        for e in events
        if isinstance(e, dict) and e.get("kind") == "amputate" and "applied_at_s" in e
    ]


def load_body(log: Log) -> Any:
    """The body the run simulated (:func:`musclerun.provenance.body_of`): the log's
    ``model.xml`` with its ``assets/`` files, mapped by the logged ``body:`` section."""
    from musclerun.errors import ModelError
    from musclerun.provenance import body_of

    try:
        return body_of(log.path, log.metadata, log.attachments)
    except ModelError as err:
        raise RenderError(str(err)) from None
