"""The log's streams: which topics a robot's log holds, and the quantity behind each field.

This is the one description of the log format (the README's "Log format" lists the same
topics for readers). The body decides which topics exist: a topic is logged when the body
part it describes is there (``/joints`` with hinge or slide joints, ``/legs`` with legs,
``/body`` with a torso, ``/contacts`` with feet, ``/obstacles`` in a world with obstacles
(musclerun.world); ``/neurons`` and ``/muscles`` always).

A *sample* is a mapping from quantity names (:data:`QUANTITIES`) to arrays: the step loop
fills it from the body's named readouts (:class:`Sampler`), a batched stepper from its own
arrays; :func:`write_topics` turns it into messages. Quantities MuJoCo computes in
``mj_step2`` from the state (the forces it applied) are :data:`APPLIED`: their topics are
written after that step, all others at the state before it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from musclerun.record import StreamSpec

if TYPE_CHECKING:
    from musclerun.body import Body
    from musclerun.neuron import NeuronController
    from musclerun.record import LogWriter

Sample = Mapping[str, npt.ArrayLike]


@dataclass(frozen=True)
class Topic:
    """One logged topic: its message fields and the sample quantity behind each.

    Attributes:
        topic, schema: MCAP topic and ROS 2 message type.
        part: the body part whose element names the message carries: ``"muscles"``,
            ``"joints"``, ``"legs"``, ``"torso"``, ``"feet"`` or ``"obstacles"``.
        fields: ``(field name, quantity, unit or None)`` in message order.
        width: elements per field; None: one per element of ``part`` (three, x y z, for
            the ``obstacle_position`` quantity).
    """

    topic: str
    schema: str
    part: str
    fields: tuple[tuple[str, str, str | None], ...]
    width: tuple[int, ...] | None = None

    @cached_property
    def quantities(self) -> tuple[str, ...]:
        """The sample quantities of the fields, in message order."""
        return tuple(q for _, q, _ in self.fields)

    def spec(self, names: Sequence[str]) -> StreamSpec:
        widths = self.width or tuple(
            len(names) * (3 if q == "obstacle_position" else 1) for _, q, _ in self.fields
        )
        return StreamSpec(
            self.topic,
            self.schema,
            tuple((f, n) for (f, _, _), n in zip(self.fields, widths, strict=True)),
            tuple(names),
            {f: unit for f, _, unit in self.fields if unit is not None},
        )


TOPICS: tuple[Topic, ...] = (
    Topic(
        "/neurons",
        "musclerun/msg/Neurons",
        "muscles",
        (("x", "x", None), ("b", "b", None), ("y", "y", None)),
    ),
    Topic(
        "/muscles",
        "musclerun/msg/Muscles",
        "muscles",
        (
            ("length", "length", "m"),
            ("length_rel", "length_rel", "1"),
            ("target", "target", "m"),
            ("velocity", "velocity", "m/s"),
            ("force", "force", "N"),
        ),
    ),
    Topic(
        "/joints",
        "musclerun/msg/Joints",
        "joints",
        (("position", "joint_position", "rad"), ("velocity", "joint_velocity", "rad/s")),
    ),
    Topic(
        "/legs",
        "musclerun/msg/Legs",
        "legs",
        (("protraction", "protraction", "rad"), ("lift", "lift", "rad")),
    ),
    Topic(
        "/body",
        "musclerun/msg/Body",
        "torso",
        (
            ("position", "torso_position", "m (x, y, z)"),
            ("orientation", "torso_quat", "quaternion (w, x, y, z)"),
        ),
        width=(3, 4),
    ),
    Topic("/contacts", "musclerun/msg/Contacts", "feet", (("normal_force", "foot_force", "N"),)),
    Topic(
        "/obstacles",
        "musclerun/msg/Obstacles",
        "obstacles",
        (("contact_force", "obstacle_force", "N"), ("position", "obstacle_position", "m")),
        width=None,
    ),
)

QUANTITIES: tuple[str, ...] = tuple(q for t in TOPICS for q in t.quantities)
APPLIED: frozenset[str] = frozenset({"force", "foot_force", "obstacle_force"})  # by mj_step2


def part_names(body: Body) -> dict[str, list[str]]:
    """The element names of each body part (empty when the body lacks the part)."""
    return {
        "muscles": list(body.muscle_names),
        "joints": list(body.joint_names),
        "legs": list(body.legs),
        "torso": [] if body.torso_name is None else [body.torso_name],
        "feet": list(body.foot_names),
        "obstacles": list(body.obstacle_names),
    }


def topics(body: Body) -> list[Topic]:
    """The topics of this body's log, in log order."""
    parts = part_names(body)
    return [t for t in TOPICS if parts[t.part]]


def stream_specs(body: Body) -> list[StreamSpec]:
    """The log's streams for this body (for :class:`~musclerun.record.LogWriter`)."""
    parts = part_names(body)
    return [t.spec(parts[t.part]) for t in topics(body)]


def write_topics(writer: LogWriter, chosen: Sequence[Topic], time_ns: int, sample: Sample) -> None:
    """Write one message of each topic of ``chosen`` from the quantities of ``sample``."""
    write = writer.write
    for t in chosen:
        write(t.topic, time_ns, [sample[q] for q in t.quantities])


class Sampler:
    """Writes one logged sample of every stream from the body's readouts.

    ``capture`` runs after ``mj_step1`` and writes the topics of the current state (the
    writer copies the values at once); ``write`` runs after ``mj_step2`` and writes the
    topics that hold what MuJoCo applied from that state (:data:`APPLIED`).
    """

    def __init__(self, body: Body, ctrl: NeuronController, writer: LogWriter) -> None:
        self.body, self.ctrl, self.writer = body, ctrl, writer
        chosen = topics(body)
        self.state = [t for t in chosen if not APPLIED.intersection(t.quantities)]
        self.applied = [t for t in chosen if APPLIED.intersection(t.quantities)]
        has = {q for t in chosen for q in t.quantities}
        readouts = {
            "joint_position": body.joint_positions,
            "joint_velocity": body.joint_velocities,
            "protraction": body.protraction,
            "lift": body.lift,
            "torso_position": body.torso_position,
            "torso_quat": body.torso_quat,
            "obstacle_position": body.obstacle_positions,
        }
        self.readouts = {q: f for q, f in readouts.items() if q in has}
        # the pose quantities come from one gather of qpos (Body.pose_readouts)
        pose = set(body.pose_readouts())
        self.pose = bool(pose & has)
        for q in pose:
            self.readouts.pop(q, None)
        self.has_feet = "foot_force" in has
        self.has_obstacles = "obstacle_force" in has
        self.sample: dict[str, npt.ArrayLike] = {}
        self.t_ns = 0

    def capture(self, time_s: float, length: np.ndarray, target: np.ndarray) -> None:
        """The state before the step: neurons, muscle lengths and targets, joints, torso."""
        ctrl, s = self.ctrl, self.sample
        self.t_ns = int(round(time_s * 1e9))
        s["x"], s["b"], s["y"] = ctrl.x, ctrl.b, ctrl.y
        s["length"], s["length_rel"], s["target"] = length, ctrl.s_rel, target
        s["velocity"] = self.body.muscle_velocities()  # a copy: mj_step2 integrates
        if self.pose:
            s.update(self.body.pose_readouts())
        for q, read in self.readouts.items():
            s[q] = read()
        write_topics(self.writer, self.state, self.t_ns, s)

    def write(self) -> None:
        """What MuJoCo applied from the captured state: muscle and foot forces."""
        s = self.sample
        s["force"] = self.body.muscle_forces()
        if self.has_feet:
            s["foot_force"] = self.body.foot_forces()
        if self.has_obstacles:
            s["obstacle_force"] = self.body.obstacle_forces()
        write_topics(self.writer, self.applied, self.t_ns, s)
