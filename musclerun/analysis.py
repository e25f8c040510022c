"""Analysis of one musclerun log: metrics (``metrics.json``), a summary table and figures.

This is the library behind ``musclerun analyze``. The log is read through
:func:`musclerun.record.read_log` only; the metrics come from :mod:`musclerun.gait`; the
figures from :mod:`musclerun.plots` (imported only when figures are asked for, so the
metrics path does not pay for matplotlib).

Parts. The analysis is made of parts (:class:`Part`), one concept each, and ``PARTS`` lists
them. A part names the topics it needs and those it reads when logged, says from the log's
description (:class:`LogDescription`: its topics and leg names) whether it applies, and
writes its metrics, its figures and its sections of the table:

- ``gait``: legs with a torso (``/legs`` and ``/body``): stance from ``/contacts``, strides,
  duty factors, phases, gait label, speed, drift, cost of transport (the mass and length
  from the ``musclerun.body`` metadata); leg-angle, footfall, phase and limit-cycle figures.
  Needs ``/legs``, ``/body``, ``/contacts``, ``/muscles``.
- ``tripod``: the six legs L1..R3: R_tri, TCS, gait classes (``gait.TRIPOD_METRIC_KEYS``,
  computed by the same :func:`musclerun.gait.analyse_gait` as the gait part's, which it
  builds on); the R_tri figure. Needs ``/legs``.
- ``robustness``: wherever the gait part analyses a log: survival over the whole run (a flip
  or a collapse of the torso), each push (peak deviation, recovery time), each damage (the
  gait before and after) and each obstacle (first contact, what followed), from the
  ``musclerun.environment`` and ``musclerun.events`` metadata and ``/obstacles``; table
  lines. Needs ``/body`` (and the gait part's topics); reads ``/obstacles`` when logged.
- ``limb``: legs without a torso (a leg on a stand): lift and swing amplitudes,
  frequencies, their lag and the direction of the foot loop; the foot-loop figure.
  Needs ``/legs``.
- ``joints``: a body without legs: joint amplitudes, frequencies, whether they are
  sustained; the joint-angle figure. Needs ``/joints``.
- ``muscles``: antagonist pairs (lag, PLV, anti-phase error of the neuron activities), the
  pull-only force check; the neuron portrait and the activities figure (with the angles
  of the other parts). Needs ``/neurons`` and ``/muscles``.

Kinds. ``KIND_PARTS`` is the one table from a log to its analysis: a robot kind is a
combination of parts, and a log is of the first kind (most specific first) whose parts all
apply to it, a part that applies bringing those it builds on (the six legs L1..R3 are a
hexapod even when ``/body`` is missing, which is then reported missing):

- ``hexapod``: gait + tripod + robustness; ``walker``: gait + robustness (a free-standing
  robot with any other legs, e.g. a quadruped LF, RF, LH, RH, named as in ``/legs``; its
  push recovery measures the order of its own pre-push phase pattern where the hexapod's
  measures R_tri); ``leg``: limb + muscles;
  ``joint``: joints + muscles.

The kind is written to ``metrics.json``; ``KINDS``, ``REQUIRED_TOPICS`` and ``METRIC_KEYS``
are read off the table, and :func:`detect_kind` applies it to a log.

A missing required topic is a :class:`~musclerun.errors.LogFormatError` naming the file and
the topics; an unfinished log is analysed up to its last complete message (``read_log``
emits a :class:`~musclerun.record.LogRecoveryWarning`, and ``complete`` is ``false``).

Window: metrics use the samples with ``start_s <= t <= end_s``; default the last two thirds
of the run (the first third is the initial transient), as :mod:`musclerun.gait` does.

``metrics.json``: every key, per kind, with its definition, formula, unit and thresholds is
in ``docs/metrics.md`` (``METRIC_KEYS`` lists the keys written per kind, the parts' keys
after the common ones; a test keeps the two in step). The keys come in the order the parts
write them (the gait part in :func:`musclerun.gait.analyse_gait`'s order, the tripod keys
among them). Undefined values are ``null``.
"""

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
from musclerun.record import Log, Stream, read_log

__all__ = [
    "AnalysisError",
    "AnalysisResult",
    "COLLAPSE_HEIGHT_FRACTION",
    "KIND_PARTS",
    "KINDS",
    "LogDescription",
    "METRIC_KEYS",
    "MIN_SWING_STRIDE_FRACTION",
    "OBSTACLE_KEYS",
    "PARTS",
    "PUSH_KEYS",
    "Part",
    "REQUIRED_TOPICS",
    "ROBUSTNESS_KEYS",
    "SEGMENT_KEYS",
    "analyze_log",
    "antagonist_pairs",
    "default_out_dir",
    "detect_kind",
    "format_table",
    "ground_level",
    "leg_order",
    "loop_direction",
    "phase_order",
    "sliding_mean",
    "sliding_speed",
    "torso_up_z",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")

# Shortest swing of the hexapod, as a fraction of the stride period. The feet of the hexapod
# model bounce at touchdown and chatter at the end of stance (gaps of 10-60 ms while still
# loaded); on experiments/hexapod_tripod.yaml every gap in the contact lasts either at most
# 0.10 or at least 0.40 stride periods. 0.2 (the geometric centre of that empty range)
# bridges the first as part of the stance and keeps the second as swings.
MIN_SWING_STRIDE_FRACTION = 0.2
# A joint or leg angle oscillates (it has a frequency) and the oscillation counts as
# sustained only above this amplitude [deg] (a still joint moves by ~1e-15 deg).
MIN_SUSTAINED_AMPLITUDE_DEG = 1.0
# Antagonist roles: the suffix after the last "_" of a muscle name (or the whole name).
ANTAGONIST_ROLES: tuple[tuple[str, str], ...] = (
    ("up", "down"),
    ("fwd", "back"),
    ("flexor", "extensor"),
)
LOOP_FORWARD = "up-forward-down-back"
LOOP_BACKWARD = "up-back-down-forward"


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
# the keys of gait.analyse_gait, window_s and the tripod's (gait.TRIPOD_METRIC_KEYS) aside
GAIT_KEYS: tuple[str, ...] = (
    "legs",
    "stance_source",
    "contact_threshold_N",
    "min_phase_samples",
    "min_swing_s",
    "protraction_frequency_hz",
    "stride_period_s",
    "window_strides",
    "samples_per_stride",
    "stride_metrics_reliable",
    "stride_metrics_notes",
    "phase_defined_fraction",
    "gait_label",
    "nearest_template",
    "template_distance_rad",
    "template_label_max_distance_rad",
    "template_distances_rad",
    "stride_frequency_hz",
    "stride_count",
    "duty_factor",
    "duty_factor_mean",
    "relative_phase_deg",
    "plv",
    "relative_phase_matrix_deg",
    "plv_matrix",
    "forward_distance_m",
    "forward_speed_m_per_s",
    "forward_speed_body_lengths_per_s",
    "heading_drift_deg_per_s",
    "heading_change_deg",
    "lateral_drift_m",
    "muscle_work_J",
    "min_travel_m",
    "cost_of_transport",
)
BODY_KEYS: tuple[str, ...] = ("mass_kg", "body_length_m")
LIMB_KEYS: tuple[str, ...] = (
    "legs",
    "lift_amplitude_deg",
    "lift_frequency_hz",
    "lift_sustained",
    "swing_amplitude_deg",
    "swing_frequency_hz",
    "swing_sustained",
    "lift_swing_lag_deg",
    "lift_swing_plv",
    "loop_direction",
)
JOINT_KEYS: tuple[str, ...] = (
    "joints",
    "joint_amplitude_deg",
    "joint_frequency_hz",
    "joint_amplitude_ratio",
    "joint_sustained",
)
MUSCLE_KEYS: tuple[str, ...] = (
    "muscles",
    "antagonist_pairs",
    "antagonist_lag_deg",
    "antagonist_plv",
    "antagonist_anti_phase_error_deg",
    "muscle_force_max_N",
    "muscle_force_min_N",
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


def _require(log: Log, kind: str) -> None:
    if not log.streams:
        state = "unfinished log: nothing" if not log.complete else "no musclerun stream"
        raise LogFormatError(f"{log.path}: no topics to analyse ({state} reached the file)")
    missing = [t for t in REQUIRED_TOPICS[kind] if t not in log.streams]
    if missing:
        state = "" if log.complete else " (unfinished log)"
        raise LogFormatError(
            f"{log.path}: missing topic(s) {missing} needed to analyse a {kind} log{state}; "
            f"topics present: {sorted(log.streams) or 'none'}"
        )
    for topic in REQUIRED_TOPICS[kind]:
        if len(log.streams[topic]) < 2:
            raise LogFormatError(
                f"{log.path}: topic {topic} holds {len(log.streams[topic])} complete "
                "message(s); the analysis needs at least 2"
            )


def _sorted_unique(x: FloatArray) -> FloatArray:
    """``np.unique`` of a 1-D float array (sorted, each value once, NaNs as one NaN), without
    the import of ``numpy.ma`` that ``np.unique`` makes (10 ms of ``musclerun analyze``)."""
    s = np.sort(np.asarray(x).ravel())
    if s.size < 2:
        return s
    keep = np.empty(s.size, dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    if np.isnan(s[-1]):  # NaNs sort last: keep the first of them only
        keep[int(np.argmax(np.isnan(s))) + 1 :] = False
    return s[keep]


def _aligned(log: Log, topics: Sequence[str]) -> tuple[FloatArray, dict[str, Stream]]:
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
    common = _sorted_unique(common)  # sorted, strictly increasing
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


def _window(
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


def _experiment_name(log: Log) -> str | None:
    text = log.metadata.get("musclerun.experiment", {}).get("json")
    if text is None:
        return None
    try:
        name = json.loads(text).get("name")
    except (ValueError, AttributeError):
        return None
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


@dataclass
class _Run:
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
        """The gait analysis, shared by the gait and tripod parts (made on first use)."""
        return _walk(self)


@dataclass(frozen=True)
class _Target:
    """Where and how one figure is drawn: ``path`` without suffix, one file per format."""

    path: Path
    title: str
    formats: tuple[str, ...]


@dataclass(frozen=True)
class _Figure:
    """One figure of a part, drawn to ``fig_<name>.<format>``."""

    name: str
    draw: Callable[[_Run, Mapping[str, Any], _Target], list[Path]]


@dataclass(frozen=True)
class _Section:
    """One section of the summary table: its lines from the metrics."""

    name: str
    lines: Callable[[Mapping[str, Any]], list[str]]


def _no_angles(run: _Run) -> dict[str, FloatArray]:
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
    metrics: Callable[[_Run], dict[str, Any]]
    optional: tuple[str, ...] = ()
    builds_on: tuple[str, ...] = ()
    figures: tuple[_Figure, ...] = ()
    table: tuple[_Section, ...] = ()
    angles: Callable[[_Run], dict[str, FloatArray]] = _no_angles


# --------------------------------------------------------------------------------------------
# shared by the parts
# --------------------------------------------------------------------------------------------


def _f(value: Any, spec: str = ".3f") -> str:
    """A number formatted with ``spec``; '-' for None/NaN; booleans as yes/no."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | float):
        return "-" if not math.isfinite(value) else format(value, spec)
    return str(value)


def _oscillation_metrics(signal_rad: FloatArray, t: FloatArray) -> tuple[float, float, float, bool]:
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


def _gait_settings() -> gait.GaitSettings:
    """The settings of every gait analysis of a log (the window's, and the robustness
    part's before and after damage)."""
    return gait.GaitSettings(
        min_swing_stride_fraction=MIN_SWING_STRIDE_FRACTION,
        min_oscillation_amplitude_rad=math.radians(MIN_SUSTAINED_AMPLITUDE_DEG),
    )


def _walk(run: _Run) -> _Walk:
    """:func:`musclerun.gait.analyse_gait` of the run, legs in :func:`leg_order`."""
    log, streams, t = run.log, run.streams, run.time_s
    legs, contacts = streams["/legs"], streams["/contacts"]
    body, muscles = streams["/body"], streams["/muscles"]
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
    try:
        ga = gait.analyse_gait(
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
            start_s=run.start_s,
            end_s=run.end_s,
            settings=_gait_settings(),
            legs=order,
        )
    except ValueError as e:
        raise AnalysisError(f"{log.path}: {e}") from None
    return _Walk(order, t, prot, lift, force, mass, length, ga)


def _gait_metrics(run: _Run) -> dict[str, Any]:
    """The metrics of :func:`musclerun.gait.analyse_gait` in its order (with the tripod
    part's for the six legs L1..R3), window_s aside, then the body's mass and length."""
    walk = run.walk
    metrics = {k: v for k, v in walk.analysis.metrics.items() if k != "window_s"}
    metrics.update({"mass_kg": walk.mass_kg, "body_length_m": walk.body_length_m})
    return metrics


def _leg_angles_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    walk = run.walk
    return plots.leg_angles(
        walk.time_s,
        walk.protraction_rad,
        walk.legs,
        to.path,
        window=run.window,
        title=to.title,
        formats=to.formats,
    )


def _footfall_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    return plots.footfall(run.walk.analysis, to.path, title=to.title, formats=to.formats)


def _relative_phase_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    return plots.relative_phase(run.walk.analysis, to.path, title=to.title, formats=to.formats)


def _limit_cycles_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    walk = run.walk
    return plots.limit_cycles(
        walk.protraction_rad,
        walk.lift_rad,
        walk.legs,
        run.window,
        to.path,
        title=to.title,
        formats=to.formats,
    )


def _gait_line(m: Mapping[str, Any]) -> str:
    label = m.get("gait_label")
    distance = _f(m.get("template_distance_rad"), ".2f")
    if label == gait.UNCLASSIFIED and m.get("nearest_template") is None:
        detail = f"no gait templates for {len(m.get('legs') or [])} legs"
    elif label == gait.UNCLASSIFIED:
        detail = (
            f"nearest {m.get('nearest_template')} at {distance} rad > "
            f"{_f(m.get('template_label_max_distance_rad'), '.2f')} rad"
        )
    else:
        detail = f"template distance {distance} rad"
    unreliable = " [UNRELIABLE]" if m.get("stride_metrics_reliable") is False else ""
    return (
        f"gait: {label}{unreliable} ({detail}), forward distance "
        f"{_f(m.get('forward_distance_m'), '.3f')} m"
    )


def _gait_headline(m: Mapping[str, Any]) -> list[str]:
    """The reliability warnings and the gait line."""
    unreliable = m.get("stride_metrics_reliable") is False
    notes = m.get("stride_metrics_notes") or []
    lines = [f"WARNING: {note}" for note in notes] if unreliable else []
    return [*lines, _gait_line(m)]


def _stride_lines(m: Mapping[str, Any]) -> list[str]:
    """Per leg stride frequency, duty factor and phase; speed, drift, work, stance."""
    legs = m.get("legs") or gait.LEGS
    lines = [f"leg   stride[Hz]  duty   phase vs {legs[0]}[deg]   PLV"]
    for leg in legs:
        lines.append(
            f"{leg:4s}  {_f(m['stride_frequency_hz'].get(leg), '10.3f')}  "
            f"{_f(m['duty_factor'].get(leg), '4.2f')}   "
            f"{_f(m['relative_phase_deg'].get(leg), '16.1f')}   "
            f"{_f(m['plv'].get(leg), '4.2f')}"
        )
    lines += [
        f"speed {_f(m.get('forward_speed_m_per_s'), '.4f')} m/s = "
        f"{_f(m.get('forward_speed_body_lengths_per_s'), '.3f')} BL/s",
        f"heading drift {_f(m.get('heading_drift_deg_per_s'), '+.2f')} deg/s, "
        f"lateral drift {_f(m.get('lateral_drift_m'), '+.4f')} m",
        f"muscle work {_f(m.get('muscle_work_J'), '.2f')} J, "
        f"cost of transport {_f(m.get('cost_of_transport'), '.2f')}"
        + (
            f" (travel below {_f(m.get('min_travel_m'), '.3f')} m)"
            if m.get("cost_of_transport") is None
            else ""
        ),
        f"stance from {m.get('stance_source')}, threshold "
        f"{_f(m.get('contact_threshold_N'), '.3f')} N, contact gaps under "
        f"{_f(m.get('min_swing_s'), '.3f')} s inside a stance; stride period "
        f"{_f(m.get('stride_period_s'), '.3f')} s, window {_f(m.get('window_strides'), '.1f')} "
        f"strides, {_f(m.get('samples_per_stride'), '.0f')} samples per stride",
    ]
    return lines


GAIT = Part(
    name="gait",
    required=("/legs", "/body", "/contacts", "/muscles"),
    optional=("/neurons",),
    applies=lambda d: "/legs" in d.topics and "/body" in d.topics,
    keys=GAIT_KEYS + BODY_KEYS,
    metrics=_gait_metrics,
    figures=(
        _Figure("leg_angles", _leg_angles_figure),
        _Figure("footfall", _footfall_figure),
        _Figure("relative_phase", _relative_phase_figure),
        _Figure("limit_cycles", _limit_cycles_figure),
    ),
    table=(_Section("gait", _gait_headline), _Section("strides", _stride_lines)),
)


# --------------------------------------------------------------------------------------------
# tripod: the six legs L1..R3
# --------------------------------------------------------------------------------------------


def _tripod_metrics(run: _Run) -> dict[str, Any]:
    """The tripod metrics of the shared gait analysis (``gait.TRIPOD_METRIC_KEYS``)."""
    metrics = run.walk.analysis.metrics
    return {k: metrics[k] for k in gait.TRIPOD_METRIC_KEYS}


def _r_tri_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    return plots.r_tri(
        run.walk.analysis,
        to.path,
        r_tri_mean=m.get("r_tri"),
        title=to.title,
        formats=to.formats,
    )


def _tripod_lines(m: Mapping[str, Any]) -> list[str]:
    """R_tri, TCS and the gait classes, where the metrics hold them."""
    lines = []
    if "r_tri" in m:
        unreliable = m.get("stride_metrics_reliable") is False
        lines += [
            f"R_tri {_f(m.get('r_tri'))}   R_A {_f(m.get('r_a'))}   R_B {_f(m.get('r_b'))}"
            f"   tripod phase {_f(m.get('tripod_phase_deg'), '.1f')} deg (ideal 180)"
            + (" [UNRELIABLE]" if unreliable else ""),
            f"TCS mean {_f(m.get('tcs_mean'))} over {_f(m.get('tcs_steps'), 'd')} steps, "
            f"{_f(m.get('tcs_qualifying_steps'), 'd')} qualifying (t2 > 0)",
        ]
    if "gait_class_fraction" in m:
        classes = m.get("gait_class_fraction") or {}
        lines.append(
            "gait classes: " + "  ".join(f"{k} {_f(v, '.2f')}" for k, v in classes.items())
        )
    return lines


TRIPOD = Part(
    name="tripod",
    required=("/legs",),
    applies=lambda d: sorted(d.legs) == sorted(gait.LEGS),
    keys=gait.TRIPOD_METRIC_KEYS,
    metrics=_tripod_metrics,
    builds_on=("gait",),
    figures=(_Figure("r_tri", _r_tri_figure),),
    table=(_Section("tripod", _tripod_lines),),
)


# --------------------------------------------------------------------------------------------
# limb: legs without a torso
# --------------------------------------------------------------------------------------------


def loop_direction(lift_swing_lag_deg: float) -> str | None:
    """``LOOP_FORWARD`` when the swing lags the lift by (0, 180) deg, else ``LOOP_BACKWARD``."""
    if not math.isfinite(lift_swing_lag_deg):
        return None
    return LOOP_FORWARD if 0.0 < lift_swing_lag_deg < 180.0 else LOOP_BACKWARD


def _limb_metrics(run: _Run) -> dict[str, Any]:
    """Lift and swing oscillations per leg, their lag and PLV, the foot-loop direction."""
    legs, window = run.streams["/legs"], run.window
    tw = run.time_s[window]
    out: dict[str, Any] = {"legs": list(legs.names)}
    keys = ("amplitude_deg", "frequency_hz", "sustained")
    per: dict[str, dict[str, Any]] = {f"{sig}_{k}": {} for sig in ("lift", "swing") for k in keys}
    lag: dict[str, float] = {}
    plv: dict[str, float] = {}
    loop: dict[str, str | None] = {}
    for j, leg in enumerate(legs.names):
        lift = legs.fields["lift"][window, j]
        swing = legs.fields["protraction"][window, j]
        for sig, x in (("lift", lift), ("swing", swing)):
            a, f, _, s = _oscillation_metrics(x, tw)
            per[f"{sig}_amplitude_deg"][leg] = a
            per[f"{sig}_frequency_hz"][leg] = f
            per[f"{sig}_sustained"][leg] = s
        f_lift = per["lift_frequency_hz"][leg]
        rel = gait.relative_phase(lift, swing, tw, f_lift if math.isfinite(f_lift) else None)
        lag[leg], plv[leg] = rel.lag_deg, rel.plv
        loop[leg] = loop_direction(rel.lag_deg)
    out.update(per)
    out.update({"lift_swing_lag_deg": lag, "lift_swing_plv": plv, "loop_direction": loop})
    return out


def _limb_angles(run: _Run) -> dict[str, FloatArray]:
    """Lift and swing angle [rad] of each leg, labelled ``<leg> lift``, ``<leg> swing``."""
    legs = run.streams["/legs"]
    angles: dict[str, FloatArray] = {}
    for j, leg in enumerate(legs.names):
        angles[f"{leg} lift"] = legs.fields["lift"][:, j]
        angles[f"{leg} swing"] = legs.fields["protraction"][:, j]
    return angles


def _foot_loop_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    legs = run.streams["/legs"]
    return plots.foot_loop(
        legs.fields["protraction"],
        legs.fields["lift"],
        legs.names,
        run.window,
        to.path,
        loop=m.get("loop_direction"),
        title=to.title,
        formats=to.formats,
    )


def _limb_lines(m: Mapping[str, Any]) -> list[str]:
    lines = ["leg    lift[deg]  swing[deg]  f_lift[Hz]  f_swing[Hz]  lag[deg]   PLV  loop"]
    for leg in m.get("legs") or []:
        lines.append(
            f"  {leg:4s} {_f(m['lift_amplitude_deg'].get(leg), '9.2f')}  "
            f"{_f(m['swing_amplitude_deg'].get(leg), '10.2f')}  "
            f"{_f(m['lift_frequency_hz'].get(leg), '10.3f')}  "
            f"{_f(m['swing_frequency_hz'].get(leg), '11.3f')}  "
            f"{_f(m['lift_swing_lag_deg'].get(leg), '8.1f')}  "
            f"{_f(m['lift_swing_plv'].get(leg), '4.2f')}  {m['loop_direction'].get(leg)}"
        )
    lines.append("  (lag: swing behind lift, positive = swing lags)")
    return lines


LIMB = Part(
    name="limb",
    required=("/legs",),
    optional=("/joints",),
    applies=lambda d: "/legs" in d.topics and "/body" not in d.topics,
    keys=LIMB_KEYS,
    metrics=_limb_metrics,
    figures=(_Figure("foot_loop", _foot_loop_figure),),
    table=(_Section("limb", _limb_lines),),
    angles=_limb_angles,
)


# --------------------------------------------------------------------------------------------
# joints: a body without legs
# --------------------------------------------------------------------------------------------


def _joint_metrics(run: _Run) -> dict[str, Any]:
    """Amplitude, frequency, amplitude ratio and sustained oscillation per joint."""
    joints, window = run.streams["/joints"], run.window
    q = joints.fields["position"]
    tw = run.time_s[window]
    amp, freq, ratio, sustained = {}, {}, {}, {}
    for j, name in enumerate(joints.names):
        amp[name], freq[name], ratio[name], sustained[name] = _oscillation_metrics(q[window, j], tw)
    return {
        "joints": list(joints.names),
        "joint_amplitude_deg": amp,
        "joint_frequency_hz": freq,
        "joint_amplitude_ratio": ratio,
        "joint_sustained": sustained,
    }


def _joint_angles(run: _Run) -> dict[str, FloatArray]:
    """Joint angle [rad] by joint name."""
    joints = run.streams["/joints"]
    return {n: joints.fields["position"][:, j] for j, n in enumerate(joints.names)}


def _joint_angle_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    return plots.joint_angles(
        run.time_s, _joint_angles(run), run.window, to.path, title=to.title, formats=to.formats
    )


def _joint_lines(m: Mapping[str, Any]) -> list[str]:
    lines = ["joint            amplitude[deg]  freq[Hz]  sustained"]
    for j in m.get("joints") or []:
        lines.append(
            f"  {j:14s} {_f(m['joint_amplitude_deg'].get(j), '14.2f')}  "
            f"{_f(m['joint_frequency_hz'].get(j), '8.3f')}  {_f(m['joint_sustained'].get(j))}"
        )
    return lines


JOINTS = Part(
    name="joints",
    required=("/joints",),
    applies=lambda d: "/legs" not in d.topics,
    keys=JOINT_KEYS,
    metrics=_joint_metrics,
    figures=(_Figure("joint_angle", _joint_angle_figure),),
    table=(_Section("joints", _joint_lines),),
    angles=_joint_angles,
)


# --------------------------------------------------------------------------------------------
# muscles: antagonist pairs and their neurons
# --------------------------------------------------------------------------------------------


def antagonist_pairs(names: Sequence[str]) -> list[tuple[str, str]]:
    """Antagonistic muscle pairs from the muscle names.

    A name ``<prefix>_<role>`` (or just ``<role>``) is paired with the same prefix and the
    opposite role of ``ANTAGONIST_ROLES`` ((up, down), (fwd, back), (flexor, extensor)), in
    the order the first role's muscle appears. With no such pair and exactly two muscles,
    the two are the pair.
    """

    def split(name: str) -> tuple[str, str]:
        prefix, sep, role = name.rpartition("_")
        return (prefix, role) if sep else ("", name)

    parts = {n: split(n) for n in names}
    by_key = {v: k for k, v in parts.items()}
    pairs: list[tuple[str, str]] = []
    for name in names:
        prefix, role = parts[name]
        for a, b in ANTAGONIST_ROLES:
            if role == a and (prefix, b) in by_key:
                pairs.append((name, by_key[(prefix, b)]))
    if not pairs and len(names) == 2:
        pairs.append((names[0], names[1]))
    return pairs


def _muscle_metrics(run: _Run) -> dict[str, Any]:
    """Antagonist anti-phase (neuron activities y) and the pull-only force check."""
    neurons, muscles, window = run.streams["/neurons"], run.streams["/muscles"], run.window
    names = list(neurons.names)
    y = neurons.fields["y"]
    tw = run.time_s[window]
    lag: dict[str, float] = {}
    plv: dict[str, float] = {}
    error: dict[str, float] = {}
    pairs = antagonist_pairs(names)
    for a, b in pairs:
        ya, yb = y[window, names.index(a)], y[window, names.index(b)]
        freq = gait.oscillation(ya, tw).frequency_hz
        rel = gait.relative_phase(ya, yb, tw, freq if math.isfinite(freq) else None)
        key = f"{a}/{b}"
        lag[key], plv[key] = rel.lag_deg, rel.plv
        error[key] = 180.0 - abs(rel.lag_deg)
    force = muscles.fields["force"]
    return {
        "muscles": names,
        "antagonist_pairs": [list(p) for p in pairs],
        "antagonist_lag_deg": lag,
        "antagonist_plv": plv,
        "antagonist_anti_phase_error_deg": error,
        "muscle_force_max_N": float(np.max(force)),
        "muscle_force_min_N": float(np.min(force[window])),
    }


def _neuron_portrait_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    neurons = run.streams["/neurons"]
    return plots.neuron_portrait(
        neurons.fields["x"],
        neurons.fields["b"],
        neurons.names,
        run.window,
        to.path,
        title=to.title,
        formats=to.formats,
    )


def _activities_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    """Neuron activities and muscle forces, with the angles of the run's other parts."""
    from musclerun import plots

    neurons, muscles = run.streams["/neurons"], run.streams["/muscles"]
    angles: dict[str, FloatArray] = {}
    for part in run.parts:
        angles.update(part.angles(run))
    return plots.activities(
        run.time_s,
        neurons.fields["y"],
        muscles.fields["force"],
        neurons.names,
        to.path,
        window=run.window,
        angles_rad=angles,
        title=to.title,
        formats=to.formats,
    )


def _antagonist_lines(m: Mapping[str, Any]) -> list[str]:
    lines = ["antagonists (neuron activities y)   lag[deg]   PLV   |180-|lag||[deg]"]
    lags = m.get("antagonist_lag_deg") or {}
    for key, lag in lags.items():
        lines.append(
            f"  {key:32s} {_f(lag, '8.1f')}  {_f(m['antagonist_plv'].get(key), '5.2f')}"
            f"  {_f(m['antagonist_anti_phase_error_deg'].get(key), '8.1f')}"
        )
    if not lags:
        lines.append("  (no antagonist pairs found in the muscle names)")
    lines.append(
        f"muscle force: max {_f(m.get('muscle_force_max_N'), '.3g')} N (pull-only: <= 0), "
        f"strongest pull {_f(m.get('muscle_force_min_N'), '.3g')} N"
    )
    return lines


MUSCLES = Part(
    name="muscles",
    required=("/neurons", "/muscles"),
    applies=lambda d: True,  # every robot here is muscle-driven
    keys=MUSCLE_KEYS,
    metrics=_muscle_metrics,
    figures=(
        _Figure("neuron_portrait", _neuron_portrait_figure),
        _Figure("activities", _activities_figure),
    ),
    table=(_Section("antagonists", _antagonist_lines),),
)


# --------------------------------------------------------------------------------------------
# robustness: survival, pushes, damage and obstacles (legs with a torso)
# --------------------------------------------------------------------------------------------

ENVIRONMENT_RECORD = "musclerun.environment"  # as musclerun.simulate writes it
EVENTS_RECORD = "musclerun.events"  # as musclerun.events writes it
# Collapse: the torso below this fraction of its nominal height (the start height above
# the ground); a flip: the torso's up axis pointing below the horizon (up_z <= 0).
COLLAPSE_HEIGHT_FRACTION = 0.5
# The reference of an event: at most REFERENCE_STRIDES stride periods before it, inside the
# analysed window and after the previous event; no reference (null metrics) under
# MIN_REFERENCE_STRIDES.
REFERENCE_STRIDES = 4.0
MIN_REFERENCE_STRIDES = 3.0
# Recovery band around the pre-push means: speed within +-SPEED_BAND_FRACTION of the mean
# (at least +-MIN_SPEED_BAND_BODY_LENGTHS_PER_S body lengths/s), coordination within
# +-COORDINATION_BAND, both for RECOVERY_HOLD_STRIDES stride periods without a break.
SPEED_BAND_FRACTION = 0.25
MIN_SPEED_BAND_BODY_LENGTHS_PER_S = 0.05
COORDINATION_BAND = 0.1
RECOVERY_HOLD_STRIDES = 2.0
RESPONSE_STRIDES = 5.0  # the peaks of a push response: over this many strides from the push
DAMAGE_SETTLE_STRIDES = 2.0  # the after-damage window starts this many strides after it
MIN_SEGMENT_STRIDES = 2.0  # before/after windows (damage, obstacles) of at least this length
# Obstacle contact: the robot's normal force on it above this fraction of its body weight.
OBSTACLE_CONTACT_FRACTION = 0.05
APPROACH_STRIDES = 2.0  # the approach to an obstacle: this many strides before the contact
OBSTACLE_SETTLE_STRIDES = 1.0  # what followed: from this many strides after the contact
STOP_SPEED_FRACTION = 0.2  # stopped / reversed: below / beyond this fraction of the approach
COORDINATION_R_TRI = "r_tri"  # six legs L1..R3: the tripod order
COORDINATION_PATTERN = "phase_pattern"  # other legs: the order of the pre-event phase pattern


def _json_record(log: Log, record: str, default: Any) -> Any:
    """The parsed ``json`` entry of a metadata record (``default`` when the log lacks it)."""
    text = log.metadata.get(record, {}).get("json")
    if text is None:
        return default
    try:
        return json.loads(text)
    except ValueError:
        raise LogFormatError(f"{log.path}: metadata {record}.json is not JSON") from None


def torso_up_z(body_quat_wxyz: npt.ArrayLike) -> FloatArray:
    """World z component of the torso's local +z axis, ``1 - 2 (x^2 + y^2)`` of the unit
    quaternion (w, x, y, z): 1 upright, 0 on its side, -1 upside down; shape (n,)."""
    q = np.asarray(body_quat_wxyz, dtype=float)
    _, x, y, _ = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.asarray(1.0 - 2.0 * (x * x + y * y), dtype=float)


def ground_level(x_m: npt.ArrayLike, world: Mapping[str, Any]) -> FloatArray:
    """The floor level under ``x_m`` [m]: ``ground_z_m + tan(slope_deg) (x - pivot_x_m)``
    from the log's world record (0 without one); the bumps of rough or stepped terrain are
    not included."""
    x = np.asarray(x_m, dtype=float)
    ground = float(world.get("ground_z_m") or 0.0)
    slope = math.tan(math.radians(float(world.get("slope_deg") or 0.0)))
    pivot = float((world.get("terrain") or {}).get("pivot_x_m") or 0.0)
    return np.asarray(ground + slope * (x - pivot), dtype=float)


def sliding_speed(time_s: FloatArray, position_m: FloatArray, half: int) -> FloatArray:
    """Horizontal torso speed [m/s] over a centred window of ``2 half`` samples:
    ``|xy(i + half) - xy(i - half)| / (t(i + half) - t(i - half))``; NaN where the window
    leaves the run; shape (n,)."""
    n = time_s.size
    out = np.full(n, np.nan)
    if half < 1 or n <= 2 * half:
        return out
    d = position_m[2 * half :, :2] - position_m[: -2 * half, :2]
    out[half:-half] = np.linalg.norm(d, axis=1) / (time_s[2 * half :] - time_s[: -2 * half])
    return out


def sliding_mean(x: FloatArray, half: int) -> FloatArray:
    """Mean of the finite values of ``x`` in a centred window of ``2 half + 1`` samples;
    NaN where fewer than half of the window's samples are finite; shape (n,)."""
    ok = np.isfinite(x)
    kernel = np.ones(2 * half + 1)
    total = np.convolve(np.where(ok, x, 0.0), kernel, mode="same")
    count = np.convolve(ok.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count >= kernel.size / 2, total / np.maximum(count, 1.0), np.nan)


def phase_order(phase_rad: FloatArray, offsets_rad: npt.ArrayLike) -> FloatArray:
    """Instantaneous order of a phase pattern, ``|mean_j exp(i (theta_j - o_j))|`` [1]:
    1 when every leg keeps its offset ``o_j`` (up to a common phase); NaN where a phase is
    undefined. With the tripod offsets (0 for L1, R2, L3; pi for R1, L2, R3) it is R_tri's
    instantaneous value. Shapes (n, legs), (legs,) -> (n,)."""
    o = np.asarray(offsets_rad, dtype=float)
    return np.asarray(np.abs(np.mean(np.exp(1j * (phase_rad - o)), axis=1)), dtype=float)


def _pattern_offsets(phase_rad: FloatArray) -> FloatArray:
    """Circular mean of each leg's phase lead over the first leg, over the given samples."""
    diff = phase_rad - phase_rad[:, :1]
    out = np.full(phase_rad.shape[1], np.nan)
    for j in range(phase_rad.shape[1]):
        d = diff[:, j][np.isfinite(diff[:, j])]
        if d.size:
            out[j] = float(np.angle(np.mean(np.exp(1j * d))))
    return out


@dataclass
class _Torso:
    """The torso over the whole run (not only the window) and the run's timing.

    Attributes:
        time_s: sample times [s], shape (n,).
        position_m: torso position [m], shape (n, 3).
        heading_rad: unwrapped heading [rad], shape (n,).
        up_z: world z of the torso's up axis, shape (n,).
        height_m: torso height above the floor level under it [m], shape (n,).
        nominal_height_m: the start height above the floor [m].
        failure: index of the first failed sample, or None.
        failure_kind: "flip", "collapse" or None.
        stride_period_s: the gait's stride period [s] (NaN when nothing oscillates).
        half: half a stride period in samples (0 when the stride period is unknown).
        body_length_m: body length [m].
    """

    time_s: FloatArray
    position_m: FloatArray
    heading_rad: FloatArray
    up_z: FloatArray
    height_m: FloatArray
    nominal_height_m: float
    failure: int | None
    failure_kind: str | None
    stride_period_s: float
    half: int
    body_length_m: float

    @cached_property
    def speed(self) -> FloatArray:
        """Horizontal speed over one stride, centred [m/s] (NaN without a stride period)."""
        if self.half < 1:
            return np.full(self.time_s.size, np.nan)
        return sliding_speed(self.time_s, self.position_m, self.half)

    @property
    def end(self) -> int:
        """One past the last sample before the failure (n when the robot survived)."""
        return self.time_s.size if self.failure is None else self.failure

    def index(self, time_s: float) -> int:
        """The first sample at or after ``time_s`` (n when none)."""
        return int(np.searchsorted(self.time_s, time_s - 1e-9))

    def strides(self, k: float) -> float:
        """``k`` stride periods [s] (NaN when the stride period is unknown)."""
        return k * self.stride_period_s


def _torso(run: _Run, world: Mapping[str, Any]) -> _Torso:
    body = run.streams["/body"]
    t, pos, quat = run.time_s, body.fields["position"], body.fields["orientation"]
    up = torso_up_z(quat)
    height = pos[:, 2] - ground_level(pos[:, 0], world)
    start = world.get("start_height_m")
    nominal = float(start) if start is not None else float(height[0])
    bad = (up <= 0.0) | (height < COLLAPSE_HEIGHT_FRACTION * nominal)
    failure = int(np.argmax(bad)) if bad.any() else None
    kind = None if failure is None else ("flip" if up[failure] <= 0.0 else "collapse")
    period = run.walk.analysis.metrics.get("stride_period_s")
    period = float(period) if period is not None else math.nan
    dt = float(gait.np_median(np.diff(t)))
    half = int(round(period / 2.0 / dt)) if math.isfinite(period) else 0
    return _Torso(
        t,
        pos,
        gait.heading_rad(quat),
        up,
        height,
        nominal,
        failure,
        kind,
        period,
        half,
        run.walk.body_length_m,
    )


def _survival(tor: _Torso) -> dict[str, Any]:
    """Survival over the whole run (flip or collapse), and how far and fast before failure."""
    t, pos = tor.time_s, tor.position_m
    last = tor.end - 1
    distance = math.nan
    speed = math.nan
    if last >= 1:
        distance = float(np.linalg.norm(pos[last, :2] - pos[0, :2]))
        speed = distance / float(t[last] - t[0])
    return {
        "survived": tor.failure is None,
        "failure_kind": tor.failure_kind,
        "failure_time_s": None if tor.failure is None else float(t[tor.failure]),
        "distance_before_failure_m": distance,
        "speed_before_failure_m_per_s": speed,
        "nominal_height_m": tor.nominal_height_m,
        "min_height_m": float(np.min(tor.height_m)),
        "min_up_z": float(np.min(tor.up_z)),
    }


def _event_bounds(events: Sequence[Mapping[str, Any]]) -> list[tuple[float, float]]:
    """(start, end) [s] of each applied event: a push lasts its duration, damage an instant."""
    bounds = []
    for e in events:
        if e.get("applied") and e.get("applied_at_s") is not None:
            start = float(e["applied_at_s"])
            bounds.append((start, start + float(e.get("duration_s") or 0.0)))
    return bounds


def _previous_end(bounds: Sequence[tuple[float, float]], time_s: float) -> float:
    """The end of the last event that started before ``time_s`` (-inf when none)."""
    return max((e for s, e in bounds if s < time_s - 1e-9), default=-math.inf)


def _next_start(bounds: Sequence[tuple[float, float]], time_s: float) -> float:
    """The start of the first event after ``time_s`` (+inf when none)."""
    return min((s for s, _ in bounds if s > time_s + 1e-9), default=math.inf)


def _mean_heading(tor: _Torso, i0: int, i1: int) -> float:
    """Mean unwrapped heading [rad] over samples i0..i1-1."""
    return float(np.mean(tor.heading_rad[i0:i1]))


def _finite_mean(x: FloatArray) -> float:
    """Mean of the finite values (NaN when none)."""
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if x.size else math.nan


def _coordination_name(tripod_offsets_rad: FloatArray | None) -> str:
    return COORDINATION_R_TRI if tripod_offsets_rad is not None else COORDINATION_PATTERN


PUSH_KEYS: tuple[str, ...] = (
    "time_s",
    "applied",
    "applied_at_s",
    "impulse_N_s",
    "duration_s",
    "reference_s",
    "coordination",
    "speed_before_m_per_s",
    "coordination_before",
    "speed_band_m_per_s",
    "coordination_band",
    "peak_lateral_deviation_m",
    "peak_heading_change_deg",
    "peak_tilt_deg",
    "peak_speed_change_fraction",
    "min_coordination",
    "recovered",
    "recovery_time_s",
)


def _push_response(
    tor: _Torso,
    phase_rad: FloatArray,
    tripod_offsets_rad: FloatArray | None,
    time_s: float,
    duration_s: float,
    reference_start_s: float,
    until_s: float = math.inf,
) -> dict[str, Any]:
    """The response of the torso and the gait to a push at ``time_s`` (see docs/metrics.md).

    Args:
        tor: the torso over the whole run.
        phase_rad: event phase per leg [rad], shape (n, legs).
        tripod_offsets_rad: the tripod offsets for the six legs L1..R3 (coordination = R_tri),
            None for other legs (coordination = the order of the pre-push phase pattern).
        time_s: the push's start [s]; duration_s: how long it acts [s].
        reference_start_s: the earliest start of the reference window [s].
        until_s: the next event [s]: the response and the recovery stop there.

    Returns:
        The push keys from ``reference_s`` on (``PUSH_KEYS``); null where undefined.
    """
    out: dict[str, Any] = {k: None for k in PUSH_KEYS[5:]}
    out["coordination"] = _coordination_name(tripod_offsets_rad)
    t, half = tor.time_s, tor.half
    if half < 1:
        return out
    ref0 = max(reference_start_s, time_s - tor.strides(REFERENCE_STRIDES), float(t[0]))
    if time_s - ref0 < tor.strides(MIN_REFERENCE_STRIDES) - 1e-9:
        return out
    i_ref0, i_push = tor.index(ref0), tor.index(time_s)
    out["reference_s"] = [ref0, time_s]
    offsets = (
        tripod_offsets_rad
        if tripod_offsets_rad is not None
        else _pattern_offsets(phase_rad[i_ref0 : max(i_ref0 + 1, i_push - 2 * half)])
    )
    coord = sliding_mean(phase_order(phase_rad, offsets), half)
    speed = tor.speed
    # the centres of the one-stride windows inside the reference; for the coordination they
    # end a stride earlier: a phase is interpolated up to the next touchdown, after the push
    v_ref = _finite_mean(speed[i_ref0 + half : i_push - half + 1])
    c_ref = _finite_mean(coord[i_ref0 + half : i_push - 3 * half + 1])
    band = max(SPEED_BAND_FRACTION * v_ref, MIN_SPEED_BAND_BODY_LENGTHS_PER_S * tor.body_length_m)
    out.update(
        {
            "speed_before_m_per_s": v_ref,
            "coordination_before": c_ref,
            "speed_band_m_per_s": band,
            "coordination_band": COORDINATION_BAND,
        }
    )

    # peaks: from the push over RESPONSE_STRIDES strides (or until the next event)
    i_resp = min(tor.index(min(time_s + tor.strides(RESPONSE_STRIDES), until_s)), t.size)
    resp = slice(i_push, max(i_push + 1, i_resp))
    xy = tor.position_m[:, :2]
    velocity = (xy[i_push] - xy[i_ref0]) / (t[i_push] - t[i_ref0])
    heading = _mean_heading(tor, i_ref0, i_push)
    normal = np.array([-math.sin(heading), math.cos(heading)])
    expected = xy[i_push] + np.outer(t[resp] - t[i_push], velocity)
    lateral = (xy[resp] - expected) @ normal
    turn = tor.heading_rad[resp] - heading
    out["peak_lateral_deviation_m"] = float(lateral[np.argmax(np.abs(lateral))])
    out["peak_heading_change_deg"] = math.degrees(float(turn[np.argmax(np.abs(turn))]))
    out["peak_tilt_deg"] = math.degrees(
        float(np.max(np.arccos(np.clip(tor.up_z[resp], -1.0, 1.0))))
    )
    dev = np.abs(speed[resp] - v_ref)
    if v_ref > 0 and np.isfinite(dev).any():
        out["peak_speed_change_fraction"] = float(np.nanmax(dev)) / v_ref
    if np.isfinite(coord[resp]).any():
        out["min_coordination"] = float(np.nanmin(coord[resp]))

    # recovery: from the end of the push, both in the band for RECOVERY_HOLD_STRIDES
    if not (math.isfinite(v_ref) and math.isfinite(c_ref)):
        return out
    ok = (np.abs(speed - v_ref) <= band) & (np.abs(coord - c_ref) <= COORDINATION_BAND)
    ok[min(tor.end, tor.index(until_s)) :] = False
    hold = int(round(tor.strides(RECOVERY_HOLD_STRIDES) / float(gait.np_median(np.diff(t)))))
    start = tor.index(time_s + duration_s)
    ok = ok[start:]
    out["recovered"] = False
    if ok.size > hold:
        runs = np.convolve(ok.astype(int), np.ones(hold + 1, dtype=int), mode="valid")
        full = np.nonzero(runs == hold + 1)[0]
        if full.size:
            out["recovered"] = True
            out["recovery_time_s"] = float(t[start + full[0]]) - time_s
    return out


def _push(
    tor: _Torso,
    phase_rad: FloatArray,
    tripod_offsets_rad: FloatArray | None,
    event: Mapping[str, Any],
    bounds: Sequence[tuple[float, float]],
    window_start_s: float,
) -> dict[str, Any]:
    """One push of the ``musclerun.events`` record and its response."""
    out: dict[str, Any] = {
        "time_s": event.get("time_s"),
        "applied": bool(event.get("applied")),
        "applied_at_s": event.get("applied_at_s"),
        "impulse_N_s": event.get("impulse_N_s"),
        "duration_s": event.get("duration_s"),
    }
    if out["applied"] and out["applied_at_s"] is not None:
        at = float(out["applied_at_s"])
        out.update(
            _push_response(
                tor,
                phase_rad,
                tripod_offsets_rad,
                at,
                float(out["duration_s"] or 0.0),
                max(window_start_s, _previous_end(bounds, at)),
                _next_start(bounds, at),
            )
        )
    else:
        out.update({k: None for k in PUSH_KEYS[5:]})
        out["coordination"] = _coordination_name(tripod_offsets_rad)
    return out


SEGMENT_KEYS: tuple[str, ...] = (
    "window_s",
    "forward_speed_m_per_s",
    "heading_drift_deg_per_s",
    "lateral_drift_m",
    "stepping_legs",
    "stride_frequency_hz",
    "duty_factor",
    "plv_mean",
    "r_tri",
    "gait_label",
    "stride_metrics_reliable",
)


def _segment(run: _Run, start_s: float, end_s: float) -> dict[str, Any] | None:
    """Gait and motion over [start_s, end_s] (:func:`musclerun.gait.analyse_gait` there);
    None when the span is shorter than ``MIN_SEGMENT_STRIDES`` strides."""
    walk = run.walk
    period = walk.analysis.metrics.get("stride_period_s")
    if period is None or not end_s - start_s >= MIN_SEGMENT_STRIDES * float(period) - 1e-9:
        return None
    body, muscles = run.streams["/body"], run.streams["/muscles"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gait.GaitReliabilityWarning)
        try:
            ga = gait.analyse_gait(
                walk.time_s,
                walk.protraction_rad,
                walk.lift_rad,
                walk.contact_force_N,
                body.fields["position"],
                body.fields["orientation"],
                muscles.fields["force"],
                muscles.fields["velocity"],
                walk.mass_kg,
                walk.body_length_m,
                start_s=start_s,
                end_s=end_s,
                settings=_gait_settings(),
                legs=walk.legs,
            )
        except ValueError:
            return None
    m = ga.metrics
    stepping = [leg for leg in walk.legs if (m["stride_count"].get(leg) or 0) >= 1]
    freqs = [m["stride_frequency_hz"][leg] for leg in stepping]
    duties = [m["duty_factor"][leg] for leg in stepping if m["duty_factor"][leg] is not None]
    plv = np.array(m["plv_matrix"], dtype=float)
    pairs = plv[np.triu_indices(plv.shape[0], k=1)]
    pairs = pairs[np.isfinite(pairs)]
    return {
        "window_s": m["window_s"],
        "forward_speed_m_per_s": m["forward_speed_m_per_s"],
        "heading_drift_deg_per_s": m["heading_drift_deg_per_s"],
        "lateral_drift_m": m["lateral_drift_m"],
        "stepping_legs": stepping,
        "stride_frequency_hz": float(gait.np_median(freqs)) if freqs else None,
        "duty_factor": float(np.mean(duties)) if duties else None,
        "plv_mean": float(np.mean(pairs)) if pairs.size else None,
        "r_tri": m.get("r_tri"),
        "gait_label": m["gait_label"],
        "stride_metrics_reliable": m["stride_metrics_reliable"],
    }


def _difference(after: Mapping[str, Any] | None, before: Mapping[str, Any] | None, key: str) -> Any:
    a = after.get(key) if after else None
    b = before.get(key) if before else None
    return a - b if a is not None and b is not None else None


def _damage(
    run: _Run,
    tor: _Torso,
    event: Mapping[str, Any],
    bounds: Sequence[tuple[float, float]],
) -> dict[str, Any]:
    """One damage event of the ``musclerun.events`` record, the gait before and after."""
    out: dict[str, Any] = {
        "time_s": event.get("time_s"),
        "kind": event.get("kind"),
        "leg": event.get("leg"),
        "applied": bool(event.get("applied")),
        "applied_at_s": event.get("applied_at_s"),
        "muscles": event.get("muscles"),
        "before": None,
        "after": None,
    }
    if out["applied"] and out["applied_at_s"] is not None:
        at = float(out["applied_at_s"])
        t = tor.time_s
        alive = float(t[tor.end - 1])  # the last sample before the failure
        before0 = max(run.start_s, _previous_end(bounds, at))
        after0 = at + tor.strides(DAMAGE_SETTLE_STRIDES)
        after1 = min(run.end_s, _next_start(bounds, at), alive)
        out["before"] = _segment(run, before0, min(at, run.end_s, alive))
        out["after"] = _segment(run, after0, after1) if math.isfinite(after0) else None
    out["speed_change_m_per_s"] = _difference(out["after"], out["before"], "forward_speed_m_per_s")
    out["heading_drift_change_deg_per_s"] = _difference(
        out["after"], out["before"], "heading_drift_deg_per_s"
    )
    return out


OBSTACLE_KEYS: tuple[str, ...] = (
    "name",
    "kind",
    "near_face_x_m",
    "size_m",
    "mass_kg",
    "contact_threshold_N",
    "first_contact_s",
    "torso_x_at_contact_m",
    "max_contact_force_N",
    "approach_speed_m_per_s",
    "speed_after_m_per_s",
    "heading_change_deg",
    "stopped",
    "reversed",
    "displacement_m",
)


def _obstacle(
    tor: _Torso,
    name: str,
    info: Mapping[str, Any],
    force_N: FloatArray,
    position_m: FloatArray,
    threshold_N: float,
) -> dict[str, Any]:
    """The first contact with one obstacle and what followed (see docs/metrics.md)."""
    t, xy = tor.time_s, tor.position_m[:, :2]
    out: dict[str, Any] = {k: None for k in OBSTACLE_KEYS}
    out.update(
        {
            "name": name,
            "kind": info.get("kind"),
            "near_face_x_m": info.get("near_face_x_m"),
            "size_m": info.get("size_m"),
            "mass_kg": info.get("mass_kg"),
            "contact_threshold_N": threshold_N,
            "max_contact_force_N": float(np.max(force_N)),
            "displacement_m": (position_m[-1] - position_m[0]).tolist(),
        }
    )
    touching = np.nonzero(force_N > threshold_N)[0]
    if touching.size == 0:
        return out
    ic = int(touching[0])
    out["first_contact_s"] = float(t[ic])
    out["torso_x_at_contact_m"] = float(tor.position_m[ic, 0])
    if tor.half < 1:
        return out
    approach0 = float(t[ic]) - tor.strides(APPROACH_STRIDES)
    if approach0 < t[0] - 1e-9:
        return out
    ia = tor.index(approach0)
    heading = _mean_heading(tor, ia, ic + 1)
    u = np.array([math.cos(heading), math.sin(heading)])
    approach = float((xy[ic] - xy[ia]) @ u) / float(t[ic] - t[ia])
    out["approach_speed_m_per_s"] = approach
    i0 = tor.index(float(t[ic]) + tor.strides(OBSTACLE_SETTLE_STRIDES))
    i1 = tor.end - 1
    if i1 <= i0 or t[i1] - t[i0] < tor.strides(MIN_SEGMENT_STRIDES) - 1e-9:
        return out
    span = float(t[i1] - t[i0])
    after = float((xy[i1] - xy[i0]) @ u) / span
    out["speed_after_m_per_s"] = after
    last = tor.index(float(t[i1]) - tor.strides(1.0))
    out["heading_change_deg"] = math.degrees(_mean_heading(tor, last, i1 + 1) - heading)
    if approach > 0:
        net = float(np.linalg.norm(xy[i1] - xy[i0])) / span
        out["stopped"] = net < STOP_SPEED_FRACTION * approach
        out["reversed"] = after < -STOP_SPEED_FRACTION * approach
    return out


def _obstacles(run: _Run, tor: _Torso, world: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Each obstacle of ``/obstacles``, with its world record where the log has one."""
    stream = run.streams.get("/obstacles")
    if stream is None:
        return []
    infos = {str(o.get("name")): o for o in world.get("obstacles") or []}
    threshold = OBSTACLE_CONTACT_FRACTION * run.walk.mass_kg * gait.GRAVITY_M_PER_S2
    force, position = stream.fields["contact_force"], stream.fields["position"]
    return [
        _obstacle(
            tor,
            name,
            infos.get(name, {}),
            force[:, k],
            position[:, 3 * k : 3 * k + 3],
            threshold,
        )
        for k, name in enumerate(stream.names)
    ]


def _robustness_metrics(run: _Run) -> dict[str, Any]:
    """Survival over the whole run; each push, damage and obstacle of the log."""
    record = _json_record(run.log, ENVIRONMENT_RECORD, {})
    world = (record.get("world") or {}) if isinstance(record, Mapping) else {}
    events = _json_record(run.log, EVENTS_RECORD, [])
    if not isinstance(events, list):
        raise LogFormatError(f"{run.log.path}: metadata {EVENTS_RECORD}.json is not a list")
    tor = _torso(run, world)
    walk = run.walk
    phase = walk.analysis.phase_rad
    tripod = (
        np.array([0.0 if leg in gait.TRIPOD_A else math.pi for leg in walk.legs])
        if walk.legs == gait.LEGS
        else None
    )
    bounds = _event_bounds(events)
    return {
        **_survival(tor),
        "pushes": [
            _push(tor, phase, tripod, e, bounds, run.start_s)
            for e in events
            if e.get("kind") == "push"
        ],
        "damage": [
            _damage(run, tor, e, bounds)
            for e in events
            if e.get("kind") in ("amputate", "paralyse")
        ],
        "obstacles": _obstacles(run, tor, world),
    }


def _survival_line(m: Mapping[str, Any]) -> str:
    nominal = m.get("nominal_height_m")
    low = m.get("min_height_m")
    ratio = low / nominal if low is not None and nominal else None
    state = (
        "survived"
        if m.get("survived")
        else f"FAILED ({m.get('failure_kind')}) at {_f(m.get('failure_time_s'), '.2f')} s"
    )
    return (
        f"robustness: {state}; {_f(m.get('distance_before_failure_m'), '.3f')} m at "
        f"{_f(m.get('speed_before_failure_m_per_s'), '.4f')} m/s from the start; lowest torso "
        f"{_f(low, '.3f')} m = {_f(ratio, '.2f')} of {_f(nominal, '.3f')} m, min up-z "
        f"{_f(m.get('min_up_z'), '.2f')}"
    )


def _push_line(p: Mapping[str, Any]) -> str:
    impulse = p.get("impulse_N_s") or []
    head = (
        f"  push at {_f(p.get('time_s'), '.2f')} s, [{', '.join(_f(v, 'g') for v in impulse)}] N s"
    )
    if not p.get("applied"):
        return head + ": not applied (the run ended first)"
    if p.get("reference_s") is None:
        return head + ": no reference before it (too close to the window start or an event)"
    recovery = (
        f"recovered after {_f(p.get('recovery_time_s'), '.2f')} s"
        if p.get("recovered")
        else "not recovered"
    )
    return (
        f"{head}: lateral {_f(p.get('peak_lateral_deviation_m'), '+.3f')} m, heading "
        f"{_f(p.get('peak_heading_change_deg'), '+.1f')} deg, tilt "
        f"{_f(p.get('peak_tilt_deg'), '.1f')} deg, coordination "
        f"{_f(p.get('coordination_before'), '.2f')} -> min "
        f"{_f(p.get('min_coordination'), '.2f')}; {recovery}"
    )


def _damage_line(d: Mapping[str, Any]) -> str:
    head = f"  {d.get('kind')} {d.get('leg')} at {_f(d.get('time_s'), '.2f')} s"
    if not d.get("applied"):
        return head + ": not applied (the run ended first)"
    b, a = d.get("before") or {}, d.get("after") or {}
    return (
        f"{head}: speed {_f(b.get('forward_speed_m_per_s'), '.4f')} -> "
        f"{_f(a.get('forward_speed_m_per_s'), '.4f')} m/s, heading drift "
        f"{_f(b.get('heading_drift_deg_per_s'), '+.2f')} -> "
        f"{_f(a.get('heading_drift_deg_per_s'), '+.2f')} deg/s, gait {b.get('gait_label', '-')} "
        f"-> {a.get('gait_label', '-')}"
    )


def _obstacle_line(o: Mapping[str, Any]) -> str:
    head = f"  {o.get('kind')} {o.get('name')} at x {_f(o.get('near_face_x_m'), '.2f')} m"
    if o.get("first_contact_s") is None:
        return head + ": never touched"
    outcome = (
        "reversed"
        if o.get("reversed")
        else "stopped"
        if o.get("stopped")
        else "went on"
        if o.get("stopped") is False
        else "-"
    )
    moved = o.get("displacement_m") or []
    box = f", moved [{', '.join(_f(v, '+.3f') for v in moved)}] m" if o.get("kind") == "box" else ""
    return (
        f"{head}: first contact {_f(o.get('first_contact_s'), '.2f')} s, then {outcome} "
        f"({_f(o.get('approach_speed_m_per_s'), '.3f')} -> "
        f"{_f(o.get('speed_after_m_per_s'), '.3f')} m/s), heading "
        f"{_f(o.get('heading_change_deg'), '+.1f')} deg{box}"
    )


def _robustness_lines(m: Mapping[str, Any]) -> list[str]:
    """Survival, then one line per push, damage and obstacle."""
    lines = [_survival_line(m)]
    lines += [_push_line(p) for p in m.get("pushes") or []]
    lines += [_damage_line(d) for d in m.get("damage") or []]
    lines += [_obstacle_line(o) for o in m.get("obstacles") or []]
    return lines


ROBUSTNESS_KEYS: tuple[str, ...] = (
    "survived",
    "failure_kind",
    "failure_time_s",
    "distance_before_failure_m",
    "speed_before_failure_m_per_s",
    "nominal_height_m",
    "min_height_m",
    "min_up_z",
    "pushes",
    "damage",
    "obstacles",
)

ROBUSTNESS = Part(
    name="robustness",
    required=("/body",),
    optional=("/obstacles",),
    # wherever the gait part analyses the log (itself, or for the tripod part)
    applies=lambda d: GAIT.applies(d) or TRIPOD.applies(d),
    keys=ROBUSTNESS_KEYS,
    metrics=_robustness_metrics,
    builds_on=("gait",),
    table=(_Section("robustness", _robustness_lines),),
)


# --------------------------------------------------------------------------------------------
# the table of kinds
# --------------------------------------------------------------------------------------------

PARTS: tuple[Part, ...] = (GAIT, TRIPOD, ROBUSTNESS, LIMB, JOINTS, MUSCLES)
# Each robot kind as its parts, most specific first: a log is of the first kind whose parts
# all apply (see the module docstring).
KIND_PARTS: dict[str, tuple[Part, ...]] = {
    "hexapod": (GAIT, TRIPOD, ROBUSTNESS),
    "walker": (GAIT, ROBUSTNESS),
    "leg": (LIMB, MUSCLES),
    "joint": (JOINTS, MUSCLES),
}
# The order of the figures and of the table's sections across the parts of a kind.
FIGURE_ORDER: tuple[str, ...] = (
    "leg_angles",
    "footfall",
    "relative_phase",
    "limit_cycles",
    "r_tri",
    "neuron_portrait",
    "joint_angle",
    "foot_loop",
    "activities",
)
TABLE_ORDER: tuple[str, ...] = (
    "gait",
    "tripod",
    "strides",
    "robustness",
    "limb",
    "joints",
    "antagonists",
)


def _union(groups: Sequence[tuple[str, ...]]) -> tuple[str, ...]:
    """The names of ``groups`` in order of first appearance."""
    return tuple(dict.fromkeys(name for group in groups for name in group))


KINDS: tuple[str, ...] = tuple(KIND_PARTS)
REQUIRED_TOPICS: dict[str, tuple[str, ...]] = {
    kind: _union([p.required for p in parts]) for kind, parts in KIND_PARTS.items()
}
# The keys of metrics.json per kind (docs/metrics.md defines each).
METRIC_KEYS: dict[str, tuple[str, ...]] = {
    kind: COMMON_KEYS + _union([p.keys for p in parts]) for kind, parts in KIND_PARTS.items()
}


def _kind_of(description: LogDescription) -> str:
    """The first kind of ``KIND_PARTS`` whose parts all apply (with what they build on).

    Every description has one: without ``/legs`` joints and muscles apply; with them, gait
    (with ``/body``) or limb and muscles (without).
    """
    applying = {p.name for p in PARTS if p.applies(description)}
    applying |= {base for p in PARTS if p.name in applying for base in p.builds_on}
    return next(k for k, parts in KIND_PARTS.items() if all(p.name in applying for p in parts))


def detect_kind(log: Log) -> str:
    """The robot kind of a log from its topics and leg names (see the module docstring)."""
    return _kind_of(LogDescription.of(log))


def _topics(kind: str, log: Log) -> tuple[str, ...]:
    """The topics analysed: the kind's required ones, then its optional ones in the log."""
    required = REQUIRED_TOPICS[kind]
    optional = _union([p.optional for p in KIND_PARTS[kind]])
    return required + tuple(t for t in optional if t in log.streams and t not in required)


# --------------------------------------------------------------------------------------------
# top level
# --------------------------------------------------------------------------------------------


def analyze_log(
    path: Path | str,
    out_dir: Path | str | None = None,
    *,
    start_s: float | None = None,
    end_s: float | None = None,
    formats: Sequence[str] = ("png",),
    figures: bool = True,
    write: bool = True,
) -> AnalysisResult:
    """Analyse one log: metrics, ``metrics.json`` and (optionally) the figures.

    Args:
        path: the MCAP log written by ``musclerun simulate``.
        out_dir: output folder (created); None: ``<log folder>/<log stem>_analysis``.
        start_s, end_s: analysed window [s] (inclusive); default the last two thirds.
        formats: figure formats, each of ``"png"``, ``"svg"``, ``"pdf"``.
        figures: write the figures (False: only ``metrics.json``; matplotlib is not loaded).
        write: write ``metrics.json`` (and the figures); False writes no file at all and
            creates no folder (``metrics_path`` and ``out_dir`` are None).

    Returns:
        An :class:`AnalysisResult`.

    Raises:
        LogFormatError: not a musclerun log, or a required topic or metadata is missing.
        AnalysisError: the window is outside the run or holds too few samples.

    An unfinished log is analysed up to its last complete message; ``read_log``'s
    :class:`~musclerun.record.LogRecoveryWarning` is passed on and ``complete`` is false.
    A gait window or log rate too short for stride metrics emits a
    :class:`~musclerun.gait.GaitReliabilityWarning` (and ``stride_metrics_reliable`` is false).
    """
    path = Path(path)
    fmts = tuple(str(f).lower().lstrip(".") for f in formats)
    bad = [f for f in fmts if f not in FIGURE_FORMATS]
    if bad:
        raise AnalysisError(f"unknown figure format(s) {bad}; valid: {list(FIGURE_FORMATS)}")
    log = read_log(path)
    kind = detect_kind(log)
    _require(log, kind)
    t, streams = _aligned(log, _topics(kind, log))
    start, end, window = _window(path, t, start_s, end_s)
    run = _Run(log, KIND_PARTS[kind], streams, t, window, start, end)
    tw = t[window]

    metrics: dict[str, Any] = {
        "kind": kind,
        "log": str(path),
        "complete": bool(log.complete),
        "experiment": _experiment_name(log),
        "run_status": log.metadata.get("musclerun.run", {}).get("status"),
        "duration_s": float(t[-1] - t[0]),
        "sample_rate_hz": float(1.0 / gait.np_median(np.diff(t))),
        "window_s": [float(tw[0]), float(tw[-1])],
    }
    for part in run.parts:
        metrics.update(part.metrics(run))
    metrics = gait.to_jsonable(metrics)
    if not write:
        return AnalysisResult(kind, metrics)

    out = default_out_dir(path) if out_dir is None else Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n")

    written: list[Path] = []
    if figures and fmts:
        written = _figures(run, metrics, out, fmts)
    return AnalysisResult(kind, metrics, written, metrics_path, out)


def _figures(
    run: _Run, metrics: Mapping[str, Any], out: Path, formats: tuple[str, ...]
) -> list[Path]:
    """The figures of the run's parts, in ``FIGURE_ORDER``, as ``out/fig_<name>.<format>``."""
    title = metrics.get("experiment") or Path(str(metrics["log"])).stem
    figures = sorted(
        (fig for part in run.parts for fig in part.figures),
        key=lambda fig: FIGURE_ORDER.index(fig.name),
    )
    written: list[Path] = []
    for fig in figures:
        written += fig.draw(run, metrics, _Target(out / f"fig_{fig.name}", title, formats))
    return written


# --------------------------------------------------------------------------------------------
# table
# --------------------------------------------------------------------------------------------


def _header(m: Mapping[str, Any], kind: str) -> list[str]:
    w = m.get("window_s") or [None, None]
    state = "complete" if m.get("complete") else "UNFINISHED (recovered)"
    return [
        f"{kind} analysis of {m.get('experiment') or '-'}: {m.get('log')} ({state})",
        f"window {_f(w[0], '.2f')} .. {_f(w[1], '.2f')} s of {_f(m.get('duration_s'), '.2f')} s"
        f" at {_f(m.get('sample_rate_hz'), '.0f')} Hz",
    ]


def format_table(metrics: Mapping[str, Any], kind: str | None = None) -> str:
    """A readable multi-line table of the headline numbers of ``metrics``: a header, then
    the sections of the kind's parts in ``TABLE_ORDER``.

    Args:
        metrics: a metrics dict from :func:`analyze_log` (or ``metrics.json``).
        kind: ``"hexapod"``, ``"walker"``, ``"leg"`` or ``"joint"``; default
            ``metrics["kind"]``.
    """
    k = str(metrics.get("kind")) if kind is None else kind
    if k not in KINDS:
        raise ValueError(f"kind must be one of {list(KINDS)}, got {k!r}")
    sections = sorted(
        (s for part in KIND_PARTS[k] for s in part.table),
        key=lambda s: TABLE_ORDER.index(s.name),
    )
    return "\n".join(_header(metrics, k) + [line for s in sections for line in s.lines(metrics)])
