"""The log's streams: which topics a robot's log holds, and the quantity behind each field.

This is the one description of the log format (the README's "Log format" lists the same
topics for readers). The body decides which topics exist: a topic is logged when the body
part it describes is there (``/joints`` with hinge or slide joints, ``/legs`` with legs,
``/body`` with a torso, ``/contacts`` with feet, ``/obstacles`` in a world with obstacles
(musclerun.world); ``/neurons`` and ``/muscles`` always).

A *sample* holds one value array per quantity (:data:`QUANTITIES`); how each is read, and
its width per element, is its entry of :data:`musclerun.readouts.READOUTS` (the
controller's quantities are the sampler's own). The step loop's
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

from musclerun.readouts import READOUTS, Gather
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
        fields: ``(field name, quantity, unit or None)`` in message order; a field holds
            the quantity's width (:attr:`musclerun.readouts.Readout.width`: 3 for a
            position, 1 for the controller's quantities) values per element of ``part``.
    """

    topic: str
    schema: str
    part: str
    fields: tuple[tuple[str, str, str | None], ...]

    @cached_property
    def quantities(self) -> tuple[str, ...]:
        """The sample quantities of the fields, in message order."""
        return tuple(q for _, q, _ in self.fields)

    def widths(self, n: int) -> tuple[int, ...]:
        """Values per field in a message of ``n`` elements."""
        return tuple(n * width(q) for q in self.quantities)

    def spec(self, names: Sequence[str]) -> StreamSpec:
        widths = self.widths(len(names))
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
    ),
    Topic("/contacts", "musclerun/msg/Contacts", "feet", (("normal_force", "foot_force", "N"),)),
    Topic(
        "/obstacles",
        "musclerun/msg/Obstacles",
        "obstacles",
        (("contact_force", "obstacle_force", "N"), ("position", "obstacle_position", "m")),
    ),
)

QUANTITIES: tuple[str, ...] = tuple(q for t in TOPICS for q in t.quantities)
APPLIED: frozenset[str] = frozenset(q for q, r in READOUTS.items() if r.applied)  # by mj_step2
# the controller's quantities (its state block, NeuronController.state, row by row) and the
# muscle lengths the loop hands the controller: the sampler's own, one value per muscle
CONTROLLER_QUANTITIES: tuple[str, ...] = ("x", "b", "y", "length_rel", "target")


def width(quantity: str) -> int:
    """Values per element of a quantity (:data:`musclerun.readouts.READOUTS`; 1 for the
    controller's)."""
    readout = READOUTS.get(quantity)
    return 1 if readout is None else readout.width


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
    each gather of the logged readouts (:meth:`~musclerun.readouts.Readouts.plan`: joint and
    leg angles and the torso pose from ``qpos`` in one call, ...) and the Python reads;
    ``write`` runs after ``mj_step2`` and adds what MuJoCo applied from that state
    (:data:`APPLIED`: muscle and foot forces). A readout whose values per sample are not its
    field's width is a ValueError here, before the run.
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
            width.update(zip(t.quantities, t.widths(len(parts[t.part])), strict=True))
        columns: dict[str, slice] = {}

        def place(quantities: Sequence[tuple[str, int]]) -> slice:
            start = stop = sum(sl.stop - sl.start for sl in columns.values())
            for q, n in quantities:
                if n != width[q]:
                    raise ValueError(
                        f"readout {q}: {n} values per sample, its field has {width[q]}"
                    )
                columns[q] = slice(stop, stop + n)
                stop += n
            return slice(start, stop)

        n = len(body.muscle_names)
        # the controller's state block, rows x, b, y, s_rel, target (NeuronController.state)
        ctrl_cols = place([(q, n) for q in CONTROLLER_QUANTITIES])
        length_cols = place([("length", n)])
        self._ctrl_flat = ctrl.state.reshape(-1)  # a view: the state as it is at each capture
        gathers, reads = body.readouts.plan([q for q in width if q not in columns])
        state: list[tuple[slice, Gather]] = []
        applied: list[tuple[slice, Gather]] = []
        self._signs: list[tuple[slice, FloatArray]] = []
        for g in gathers:
            cols = place(g.parts)
            (applied if g.applied else state).append((cols, g))
            self._signs += [(columns[q], sign) for q, sign in g.signs.items()]
        self._state_reads: list[tuple[slice, Callable[[], FloatArray]]] = []
        self._applied_reads: list[tuple[slice, Callable[[], FloatArray]]] = []
        for q, read, after_step in reads:
            cols = place([(q, width[q])])
            (self._applied_reads if after_step else self._state_reads).append((cols, read))
        if set(columns) != set(width):
            raise ValueError(f"no readout for {sorted(set(width) - set(columns))}")
        self.columns = columns
        self.rows = np.zeros((self.batch, sum(sl.stop - sl.start for sl in columns.values())))
        self.times = np.zeros(self.batch)  # simulation time of each row [s]
        self.n = 0  # rows filled
        self._state_spans = [ctrl_cols, length_cols] + [c for c, _ in state]
        self._applied_spans = [c for c, _ in applied]
        self._state_gathers = [(g.source, g.index) for _, g in state]
        self._applied_gathers = [(g.source, g.index) for _, g in applied]
        # where each copy of a sample goes (for the compiled step loop, musclerun.steploop)
        self.ctrl_columns, self.length_columns = ctrl_cols, length_cols
        self.state_gathers = [(c.start, g.source, g.index) for c, g in state]
        self.applied_gathers = [(c.start, g.source, g.index) for c, g in applied]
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
