"""The analysis's framework: a part (:class:`Part`), the run it reads (:class:`Run`: the
log's aligned streams and window, and the gait analysis that the gait, tripod and
robustness parts share), and the helpers and keys common to the parts."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun import gait
from musclerun.errors import LogFormatError, MusclerunError
from musclerun.record import Log, Stream

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")

# A joint or leg angle oscillates (it has a frequency) and the oscillation counts as
# sustained only above this amplitude [deg] (a still joint moves by ~1e-15 deg).
MIN_SUSTAINED_AMPLITUDE_DEG = 1.0
COMMON_KEYS: tuple[str, ...] = (
    "kind",
    "log",
    "complete",
    "experiment",
    "run_status",
    "duration_s",
    "sample_rate_hz",
    "window_s",
)


class AnalysisError(MusclerunError):
    """The log cannot be analysed as asked (window outside the run, too few samples)."""


@dataclass
class AnalysisResult:
    """What :func:`analyze_log` produced.

    Attributes:
        kind: ``"hexapod"``, ``"walker"``, ``"leg"`` or ``"joint"`` (the combination of
            parts, ``KIND_PARTS``).
        metrics: the JSON-serialisable metrics (the content of ``metrics.json``).
        figures: paths of the written figure files (empty with ``figures=False``).
        metrics_path: the written ``metrics.json``.
        out_dir: the output folder.
    """

    kind: str
    metrics: dict[str, Any]
    figures: list[Path] = field(default_factory=list)
    metrics_path: Path | None = None
    out_dir: Path | None = None


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------


def default_out_dir(log_path: Path) -> Path:
    """``<log folder>/<log stem>_analysis``."""
    return log_path.parent / f"{log_path.stem}_analysis"


def leg_order(names: Sequence[str]) -> tuple[str, ...]:
    """The analysed order of the legs of a log: the role order of its leg count's gait
    templates (``gait.LEGS``, ``gait.QUADRUPED_LEGS``) when the names are exactly those,
    else the order of the log's ``/legs`` names."""
    for tset in gait.TEMPLATE_SETS.values():
        if sorted(names) == sorted(tset.roles):
            return tset.roles
    return tuple(names)


def aligned_streams(log: Log, topics: Sequence[str]) -> tuple[FloatArray, dict[str, Stream]]:
    """The streams of ``topics`` restricted to their common sample times.

    The simulator logs every topic at every sample; an unfinished log can end with a sample
    that reached the disk for some topics only, so the streams are cut to the shared times.
    """
    streams = [log.streams[t] for t in topics]
    times = streams[0].time_s
    if all(s.time_s.shape == times.shape and np.array_equal(s.time_s, times) for s in streams):
        common = times
    else:
        common = streams[0].time_s
        for s in streams[1:]:
            common = np.intersect1d(common, s.time_s)
    common = np.unique(common)  # sorted, strictly increasing
    if common.size < 2:
        raise LogFormatError(
            f"{log.path}: topics {list(topics)} share {common.size} sample time(s); "
            "the analysis needs at least 2"
        )
    out: dict[str, Stream] = {}
    for topic, s in zip(topics, streams, strict=True):
        if s.time_s.shape == common.shape and np.array_equal(s.time_s, common):
            out[topic] = s
            continue
        idx = np.searchsorted(s.time_s, common)
        out[topic] = Stream(
            topic=s.topic,
            names=s.names,
            time_s=common,
            fields={k: v[idx] for k, v in s.fields.items()},
            units=s.units,
        )
    return common, out


def analysis_window(
    path: Path, t: FloatArray, start_s: float | None, end_s: float | None
) -> tuple[float, float, npt.NDArray[np.bool_]]:
    """(start, end, mask) of the analysed window; default the last two thirds of the run."""
    start = float(t[0] + (t[-1] - t[0]) / 3.0) if start_s is None else float(start_s)
    end = float(t[-1]) if end_s is None else float(end_s)
    if not (math.isfinite(start) and math.isfinite(end)):
        raise AnalysisError(f"{path}: the window needs finite times, got {start}, {end}")
    if not end > start:
        raise AnalysisError(
            f"{path}: the window needs --to > --from, got from {start:g} s to {end:g} s"
        )
    mask = (t >= start) & (t <= end)
    if np.count_nonzero(mask) < 2:
        raise AnalysisError(
            f"{path}: the window [{start:g}, {end:g}] s holds {np.count_nonzero(mask)} "
            f"sample(s) of the run [{t[0]:g}, {t[-1]:g}] s; it needs at least 2"
        )
    return start, end, mask


def _metadata_float(log: Log, record: str, key: str) -> float:
    try:
        value = float(log.metadata[record][key])
    except KeyError:
        raise LogFormatError(f"{log.path}: metadata record {record!r} lacks {key!r}") from None
    except ValueError:
        raise LogFormatError(
            f"{log.path}: metadata {record}.{key} is not a number: {log.metadata[record][key]!r}"
        ) from None
    return value


def logged_experiment(log: Log) -> dict[str, Any]:
    """The effective experiment of the log's ``musclerun.experiment`` record (JSON form);
    empty for a log without one or with a damaged one."""
    text = log.metadata.get("musclerun.experiment", {}).get("json")
    if text is None:
        return {}
    try:
        experiment = json.loads(text)
    except ValueError:
        return {}
    return experiment if isinstance(experiment, dict) else {}


def experiment_name(log: Log) -> str | None:
    name = logged_experiment(log).get("name")
    return str(name) if name is not None else None


def _columns(path: Path, stream: Stream, field_name: str, order: Sequence[str]) -> FloatArray:
    """Columns of a field in the element order ``order`` (names from the channel metadata)."""
    data = stream.fields[field_name]
    if list(stream.names) == list(order):
        return data
    index = {n: i for i, n in enumerate(stream.names)}
    missing = [n for n in order if n not in index]
    if missing:
        raise LogFormatError(
            f"{path}: {stream.topic}: elements {missing} not in the channel names {stream.names}"
        )
    return data[:, [index[n] for n in order]]


# --------------------------------------------------------------------------------------------
# parts
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LogDescription:
    """What decides which parts analyse a log.

    Attributes:
        topics: the topics of the log.
        legs: the ``/legs`` names, in the log's order (empty without ``/legs``).
    """

    topics: frozenset[str]
    legs: tuple[str, ...]

    @classmethod
    def of(cls, log: Log) -> LogDescription:
        """The description of a read log."""
        legs = log.streams.get("/legs")
        return cls(frozenset(log.streams), tuple(legs.names) if legs is not None else ())


@dataclass(eq=False)  # one run, one object: it keys the headline cache
class Run:
    """One log under analysis: its streams cut to their common sample times and the window.

    Attributes:
        log: the log as read.
        parts: the parts that analyse it.
        streams: the aligned streams by topic (required and present optional topics).
        time_s: their common sample times [s], shape (n,).
        window: the samples inside the analysed window, shape (n,).
        start_s, end_s: the window [s].
    """

    log: Log
    parts: tuple[Part, ...]
    streams: dict[str, Stream]
    time_s: FloatArray
    window: BoolArray
    start_s: float
    end_s: float

    @cached_property
    def walk(self) -> _Walk:
        """The gait analysis of the whole window, shared by the gait, tripod and robustness
        parts (made on first use)."""
        return _walk(self)


@dataclass(frozen=True)
class FigureTarget:
    """Where and how one figure is drawn: ``path`` without suffix, one file per format."""

    path: Path
    title: str
    formats: tuple[str, ...]


@dataclass(frozen=True)
class PartFigure:
    """One figure of a part, drawn to ``fig_<name>.<format>``."""

    name: str
    draw: Callable[[Run, Mapping[str, Any], FigureTarget], list[Path]]


@dataclass(frozen=True)
class TableSection:
    """One section of the summary table: its lines from the metrics."""

    name: str
    lines: Callable[[Mapping[str, Any]], list[str]]


def _no_angles(run: Run) -> dict[str, FloatArray]:
    """No angle traces (the default of :attr:`Part.angles`)."""
    return {}


@dataclass(frozen=True)
class Part:
    """One concept of the analysis: the streams it reads, when it applies, what it adds.

    Attributes:
        name: the part's name.
        required: topics a log of a kind with this part must hold (at least 2 messages each).
        applies: whether the part fits a log, from its :class:`LogDescription`.
        keys: the keys it writes to ``metrics.json`` (``docs/metrics.md`` defines each).
        metrics: its metrics of one run, keyed as ``keys``.
        optional: topics aligned with the required ones when the log holds them.
        builds_on: names of the parts whose analysis it reads (they apply with it).
        figures: its figures (drawn in ``FIGURE_ORDER``).
        table: its sections of the summary table (shown in ``TABLE_ORDER``).
        angles: the angle traces [rad] it adds to the activities figure, by label.
    """

    name: str
    required: tuple[str, ...]
    applies: Callable[[LogDescription], bool]
    keys: tuple[str, ...]
    metrics: Callable[[Run], dict[str, Any]]
    optional: tuple[str, ...] = ()
    builds_on: tuple[str, ...] = ()
    figures: tuple[PartFigure, ...] = ()
    table: tuple[TableSection, ...] = ()
    angles: Callable[[Run], dict[str, FloatArray]] = _no_angles


# --------------------------------------------------------------------------------------------
# shared by the parts
# --------------------------------------------------------------------------------------------


def fmt(value: Any, spec: str = ".3f") -> str:
    """A number formatted with ``spec``; '-' for None/NaN; booleans as yes/no."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | float):
        return "-" if not math.isfinite(value) else format(value, spec)
    return str(value)


def oscillation_metrics(signal_rad: FloatArray, t: FloatArray) -> tuple[float, float, float, bool]:
    """(amplitude [deg], frequency [Hz], amplitude ratio, sustained) of an angle signal."""
    osc = gait.oscillation(signal_rad, t, min_amplitude=math.radians(MIN_SUSTAINED_AMPLITUDE_DEG))
    return math.degrees(osc.amplitude), osc.frequency_hz, osc.amplitude_ratio, osc.sustained


# --------------------------------------------------------------------------------------------
# gait: legs with a torso
# --------------------------------------------------------------------------------------------


@dataclass
class _Walk:
    """The arrays of a legged robot with a torso in :func:`leg_order` and its gait analysis
    (what the gait and tripod parts need)."""

    legs: tuple[str, ...]
    time_s: FloatArray
    protraction_rad: FloatArray
    lift_rad: FloatArray
    contact_force_N: FloatArray
    mass_kg: float
    body_length_m: float
    analysis: gait.GaitAnalysis
    # the analysis's warnings, held back: the headline (musclerun.analysis.headline) gives
    # them when its metrics are this analysis's, else its own
    caught: list[warnings.WarningMessage] = field(default_factory=list)


def gait_settings() -> gait.GaitSettings:
    """The settings of every gait analysis of a log (the window's, and the robustness
    part's before and after damage)."""
    return gait.GaitSettings(
        min_oscillation_amplitude_rad=math.radians(MIN_SUSTAINED_AMPLITUDE_DEG)
    )


def _walk(run: Run) -> _Walk:
    """:func:`musclerun.gait.analyse_gait` of the run, legs in :func:`leg_order`."""
    log, streams, t = run.log, run.streams, run.time_s
    legs, contacts = streams["/legs"], streams["/contacts"]
    order = leg_order(legs.names)
    prot = _columns(log.path, legs, "protraction", order)
    lift = _columns(log.path, legs, "lift", order)
    force = _columns(log.path, contacts, "normal_force", order)
    mass = _metadata_float(log, "musclerun.body", "mass_kg")
    length = _metadata_float(log, "musclerun.body", "body_length_m")
    if not (mass > 0 and length > 0):
        raise LogFormatError(
            f"{log.path}: musclerun.body metadata needs mass_kg > 0 and body_length_m > 0, "
            f"got {mass} kg and {length} m"
        )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ga = _analyse_window(run, t, prot, lift, force, mass, length, order)
    return _Walk(order, t, prot, lift, force, mass, length, ga, list(caught))


def _analyse_window(
    run: Run,
    t: FloatArray,
    prot: FloatArray,
    lift: FloatArray,
    force: FloatArray,
    mass: float,
    length: float,
    order: tuple[str, ...],
    start_s: float | None = None,
    end_s: float | None = None,
    contact_threshold_N: float | None = None,
) -> gait.GaitAnalysis:
    """:func:`musclerun.gait.analyse_gait` of legs ``order`` (the columns of ``prot``,
    ``lift`` and ``force``) over [start_s, end_s] (default the run's window); a ValueError
    as an AnalysisError naming the log."""
    body, muscles = run.streams["/body"], run.streams["/muscles"]
    try:
        return gait.analyse_gait(
            t,
            prot,
            lift,
            force,
            body.fields["position"],
            body.fields["orientation"],
            muscles.fields["force"],
            muscles.fields["velocity"],
            mass,
            length,
            start_s=run.start_s if start_s is None else start_s,
            end_s=run.end_s if end_s is None else end_s,
            contact_threshold_N=contact_threshold_N,
            settings=gait_settings(),
            legs=order,
        )
    except ValueError as e:
        raise AnalysisError(f"{run.log.path}: {e}") from None


def analyse_walk(
    run: Run, start_s: float, end_s: float, legs: Sequence[str] | None = None
) -> gait.GaitAnalysis:
    """The gait analysis of the run's legs ``legs`` (default all of them) over
    [start_s, end_s], with the contact threshold of the window's analysis (the same stance)."""
    walk = run.walk
    order = walk.legs if legs is None else tuple(legs)
    cols = [walk.legs.index(leg) for leg in order]
    return _analyse_window(
        run,
        walk.time_s,
        walk.protraction_rad[:, cols],
        walk.lift_rad[:, cols],
        walk.contact_force_N[:, cols],
        walk.mass_kg,
        walk.body_length_m,
        order,
        start_s,
        end_s,
        walk.analysis.metrics.get("contact_threshold_N"),
    )
