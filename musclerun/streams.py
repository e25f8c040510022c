"""The log's streams: which topics a robot's log holds, and the quantity behind each field.

This is the one description of the log format (the README's "Log format" lists the same
topics for readers). The body decides which topics exist: a topic is logged when the body
part it describes is there (``/joints`` with hinge or slide joints, ``/legs`` with legs,
``/body`` with a torso, ``/contacts`` with feet, ``/obstacles`` in a world with obstacles
(musclerun.world); ``/neurons`` and ``/muscles`` always).

A *sample* holds one value array per quantity (:data:`QUANTITIES`). The step loop's
:class:`Sampler` fills one row of a block per sample from the body's readouts and writes
the block once per flush interval; a batched stepper passes a mapping from quantity names
to its own arrays to :func:`write_topics`. Quantities MuJoCo computes in ``mj_step2`` from
the state (the forces it applied) are :data:`APPLIED`: they are read after that step, all
others at the state before it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from musclerun.record import StreamSpec

if TYPE_CHECKING:
    from musclerun.body import Body
    from musclerun.neuron import NeuronController
    from musclerun.record import LogWriter

Sample = Mapping[str, npt.ArrayLike]
FloatArray = npt.NDArray[np.float64]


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
    """Logs one sample of every stream per logged control period, in blocks.

    A sample is one row of a preallocated block with a column range per quantity.
    ``capture`` runs after ``mj_step1`` and copies the state before the step into the row:
    the controller's state (x, b, y, s_rel and target: one block,
    :attr:`~musclerun.neuron.NeuronController.state`) in one copy, the muscle lengths, and
    each of the body's gathers (:meth:`~musclerun.body.Body.gathers`: joint and leg angles
    and the torso pose from ``qpos`` in one call, ...); ``write`` runs after ``mj_step2``
    and adds what MuJoCo applied from that state (:data:`APPLIED`: muscle and foot forces).
    At :meth:`flush` (the caller's, at the latest when the rows are :attr:`full`), the
    block goes to the writer: one
    :meth:`~musclerun.record.LogWriter.write_rows` per topic, with the leg angles' signs
    applied per column and the times converted to nanoseconds in one call. The logged
    values are the readouts' to the bit; what a sample costs in the step loop is a handful
    of copies.
    """

    def __init__(self, body: Body, ctrl: NeuronController, writer: LogWriter, batch: int) -> None:
        self.writer, self.batch = writer, max(1, int(batch))
        self.topics = topics(body)
        parts = part_names(body)
        width: dict[str, int] = {}
        for t in self.topics:
            spec = t.spec(parts[t.part])
            width.update(zip(t.quantities, (n for _, n in spec.fields), strict=True))
        columns: dict[str, slice] = {}

        def place(quantities: Sequence[tuple[str, int]]) -> slice:
            start = stop = sum(sl.stop - sl.start for sl in columns.values())
            for q, n in quantities:
                columns[q] = slice(stop, stop + n)
                stop += n
            return slice(start, stop)

        n = len(body.muscle_names)
        # the controller's state block, rows x, b, y, s_rel, target (NeuronController.state)
        ctrl_cols = place([(q, n) for q in ("x", "b", "y", "length_rel", "target")])
        length_cols = place([("length", n)])
        self._ctrl_flat = ctrl.state.reshape(-1)  # a view: the state as it is at each capture
        state: list[tuple[slice, FloatArray, npt.NDArray[np.intp]]] = []
        applied: list[tuple[slice, FloatArray, npt.NDArray[np.intp]]] = []
        self._signs: list[tuple[slice, FloatArray]] = []
        for g in body.gathers():
            names = [q for q, _ in g.parts]
            if not width.keys() & set(names):
                continue
            cols = place(g.parts)
            (applied if APPLIED & set(names) else state).append((cols, g.source, g.index))
            self._signs += [(columns[q], sign) for q, sign in g.signs.items()]
        readouts = {
            "torso_position": body.torso_position,
            "torso_quat": body.torso_quat,
            "obstacle_position": body.obstacle_positions,
            "foot_force": body.foot_forces,
            "obstacle_force": body.obstacle_forces,
        }
        self._state_reads: list[tuple[slice, Callable[[], FloatArray]]] = []
        self._applied_reads: list[tuple[slice, Callable[[], FloatArray]]] = []
        for q in width:
            if q not in columns:
                cols = place([(q, width[q])])
                reads = self._applied_reads if q in APPLIED else self._state_reads
                reads.append((cols, readouts[q]))
        self.columns = columns
        self.rows = np.zeros((self.batch, sum(sl.stop - sl.start for sl in columns.values())))
        self.times = np.zeros(self.batch)  # simulation time of each row [s]
        self.n = 0  # rows filled
        self._state_spans = [ctrl_cols, length_cols] + [c for c, _, _ in state]
        self._applied_spans = [c for c, _, _ in applied]
        self._state_gathers = [(src, idx) for _, src, idx in state]
        self._applied_gathers = [(src, idx) for _, src, idx in applied]
        # where each copy of a sample goes (for the compiled step loop, musclerun.steploop)
        self.ctrl_columns, self.length_columns = ctrl_cols, length_cols
        self.state_gathers = [(c.start, src, idx) for c, src, idx in state]
        self.applied_gathers = [(c.start, src, idx) for c, src, idx in applied]
        self.reads_only_gathers = not (self._state_reads or self._applied_reads)

    def _views(self, spans: Sequence[slice]) -> list[tuple[Any, ...]]:
        """Per row, a float64 memoryview of each span's columns (slice assignment to a
        memoryview is the cheapest copy Python has)."""
        flat = self.rows.reshape(-1).data  # a float64 memoryview of the rows
        w = self.rows.shape[1]
        return [
            tuple(flat[r * w + c.start : r * w + c.stop] for c in spans) for r in range(self.batch)
        ]

    @cached_property
    def _state_rows(self) -> list[tuple[Any, ...]]:
        """:meth:`capture`'s destinations (built on its first call: the compiled step loop
        writes the rows itself)."""
        return self._views(self._state_spans)

    @cached_property
    def _applied_rows(self) -> list[tuple[Any, ...]]:
        """:meth:`write`'s destinations (built on its first call)."""
        return self._views(self._applied_spans)

    @property
    def full(self) -> bool:
        """Every row is filled: :meth:`flush` before the next sample."""
        return self.n == self.batch

    def capture(self, time_s: float, length: FloatArray) -> None:
        """The state before the step: neurons, muscle lengths and targets, joints, torso."""
        r = self.n
        self.times[r] = time_s
        ctrl_view, length_view, *gathered = self._state_rows[r]
        ctrl_view[:] = self._ctrl_flat
        length_view[:] = length
        for view, (source, index) in zip(gathered, self._state_gathers, strict=True):
            view[:] = source[index]
        for cols, read in self._state_reads:
            self.rows[r, cols] = read()

    def write(self) -> None:
        """What MuJoCo applied from the captured state (muscle and foot forces); the row
        is complete. The caller flushes when the rows are :attr:`full`."""
        r = self.n
        for view, (source, index) in zip(self._applied_rows[r], self._applied_gathers, strict=True):
            view[:] = source[index]
        for cols, read in self._applied_reads:
            self.rows[r, cols] = read()
        self.n = r + 1

    def flush(self) -> None:
        """Hands the complete rows to the writer (one block per topic)."""
        n = self.n
        if not n:
            return
        block = self.rows[:n]
        for cols, sign in self._signs:
            block[:, cols] *= sign
        times_ns = np.rint(self.times[:n] * 1e9).astype(np.uint64)  # = round(t * 1e9) per row
        write = self.writer.write_rows  # the columns are the stream specs' fields: no checks
        for t in self.topics:
            write(t.topic, times_ns, [block[:, self.columns[q]] for q in t.quantities])
        self.n = 0
