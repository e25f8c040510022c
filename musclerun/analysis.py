"""Analysis of one musclerun log: metrics (``metrics.json``), a summary table and figures.

This is the library behind ``musclerun analyze``. The log is read through
:func:`musclerun.record.read_log` only; the metrics come from :mod:`musclerun.gait`; the
figures from :mod:`musclerun.plots` (imported only when figures are asked for, so the
metrics path does not pay for matplotlib).

Robot kind (from the topics of the log):

- ``hexapod``: ``/legs`` holds the six legs L1..R3; needs ``/legs``, ``/body``,
  ``/contacts`` and ``/muscles``.
- ``walker``: ``/legs`` with other leg names and ``/body`` (a free-standing robot with any
  legs, e.g. a quadruped LF, RF, LH, RH); needs the topics of the hexapod. Its metrics are
  the hexapod's for its legs (named as in ``/legs``), without the tripod metrics
  (``gait.TRIPOD_METRIC_KEYS``).
- ``leg``: ``/legs`` without ``/body`` (a leg on a stand); needs ``/legs``, ``/neurons``,
  ``/muscles``.
- ``joint``: everything else; needs ``/joints``, ``/neurons``, ``/muscles``.

A missing required topic is a :class:`~musclerun.errors.LogFormatError` naming the file and
the topics; an unfinished log is analysed up to its last complete message (``read_log``
emits a :class:`~musclerun.record.LogRecoveryWarning`, and ``complete`` is ``false``).

Window: metrics use the samples with ``start_s <= t <= end_s``; default the last two thirds
of the run (the first third is the initial transient), as :mod:`musclerun.gait` does.

``metrics.json``: every key, per kind, with its definition, formula, unit and thresholds is
in ``docs/metrics.md`` (``METRIC_KEYS`` lists the keys written per kind; a test keeps the
two in step). Undefined values are ``null``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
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
    "MIN_SWING_STRIDE_FRACTION",
    "KINDS",
    "METRIC_KEYS",
    "REQUIRED_TOPICS",
    "analyze_log",
    "antagonist_pairs",
    "default_out_dir",
    "detect_kind",
    "format_table",
    "leg_order",
    "loop_direction",
]

FloatArray = npt.NDArray[np.float64]

KINDS: tuple[str, ...] = ("hexapod", "walker", "leg", "joint")
REQUIRED_TOPICS: dict[str, tuple[str, ...]] = {
    "hexapod": ("/legs", "/body", "/contacts", "/muscles"),
    "walker": ("/legs", "/body", "/contacts", "/muscles"),
    "leg": ("/legs", "/neurons", "/muscles"),
    "joint": ("/joints", "/neurons", "/muscles"),
}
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
GAIT_KEYS: tuple[str, ...] = (  # the keys of gait.analyse_gait, window_s aside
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
    "r_tri",
    "r_a",
    "r_b",
    "tripod_phase_deg",
    "r_tri_analytic",
    "tcs_mean",
    "tcs_steps",
    "tcs_qualifying_steps",
    "gait_label",
    "nearest_template",
    "template_distance_rad",
    "template_label_max_distance_rad",
    "template_distances_rad",
    "gait_class_fraction",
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
MUSCLE_KEYS: tuple[str, ...] = (
    "muscles",
    "antagonist_pairs",
    "antagonist_lag_deg",
    "antagonist_plv",
    "antagonist_anti_phase_error_deg",
    "muscle_force_max_N",
    "muscle_force_min_N",
)
# The keys of metrics.json per kind (docs/metrics.md defines each).
METRIC_KEYS: dict[str, tuple[str, ...]] = {
    "hexapod": COMMON_KEYS + GAIT_KEYS + ("mass_kg", "body_length_m"),
    "walker": COMMON_KEYS
    + tuple(k for k in GAIT_KEYS if k not in gait.TRIPOD_METRIC_KEYS)
    + ("mass_kg", "body_length_m"),
    "leg": COMMON_KEYS
    + (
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
    + MUSCLE_KEYS,
    "joint": COMMON_KEYS
    + (
        "joints",
        "joint_amplitude_deg",
        "joint_frequency_hz",
        "joint_amplitude_ratio",
        "joint_sustained",
    )
    + MUSCLE_KEYS,
}


class AnalysisError(MusclerunError):
    """The log cannot be analysed as asked (window outside the run, too few samples)."""


@dataclass
class AnalysisResult:
    """What :func:`analyze_log` produced.

    Attributes:
        kind: ``"hexapod"``, ``"walker"``, ``"leg"`` or ``"joint"``.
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


def detect_kind(log: Log) -> str:
    """The robot kind of a log from its topics (see the module docstring)."""
    legs = log.streams.get("/legs")
    if legs is not None:
        if sorted(legs.names) == sorted(gait.LEGS):
            return "hexapod"
        if "/body" in log.streams:
            return "walker"
        return "leg"
    return "joint"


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
# metrics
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


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _oscillation_metrics(signal_rad: FloatArray, t: FloatArray) -> tuple[float, float, float, bool]:
    """(amplitude [deg], frequency [Hz], amplitude ratio, sustained) of an angle signal."""
    osc = gait.oscillation(signal_rad, t, min_amplitude=math.radians(MIN_SUSTAINED_AMPLITUDE_DEG))
    return math.degrees(osc.amplitude), osc.frequency_hz, osc.amplitude_ratio, osc.sustained


def _muscle_metrics(
    neurons: Stream, muscles: Stream, t: FloatArray, window: npt.NDArray[np.bool_]
) -> dict[str, Any]:
    """Antagonist anti-phase (neuron activities y) and the pull-only force check."""
    names = list(neurons.names)
    y = neurons.fields["y"]
    tw = t[window]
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


def _joint_metrics(
    streams: Mapping[str, Stream], t: FloatArray, window: npt.NDArray[np.bool_]
) -> dict[str, Any]:
    joints = streams["/joints"]
    q = joints.fields["position"]
    tw = t[window]
    amp, freq, ratio, sustained = {}, {}, {}, {}
    for j, name in enumerate(joints.names):
        amp[name], freq[name], ratio[name], sustained[name] = _oscillation_metrics(q[window, j], tw)
    out: dict[str, Any] = {
        "joints": list(joints.names),
        "joint_amplitude_deg": amp,
        "joint_frequency_hz": freq,
        "joint_amplitude_ratio": ratio,
        "joint_sustained": sustained,
    }
    out.update(_muscle_metrics(streams["/neurons"], streams["/muscles"], t, window))
    return out


def loop_direction(lift_swing_lag_deg: float) -> str | None:
    """``LOOP_FORWARD`` when the swing lags the lift by (0, 180) deg, else ``LOOP_BACKWARD``."""
    if not math.isfinite(lift_swing_lag_deg):
        return None
    return LOOP_FORWARD if 0.0 < lift_swing_lag_deg < 180.0 else LOOP_BACKWARD


def _leg_metrics(
    streams: Mapping[str, Stream], t: FloatArray, window: npt.NDArray[np.bool_]
) -> dict[str, Any]:
    legs = streams["/legs"]
    tw = t[window]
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
    out.update(_muscle_metrics(streams["/neurons"], streams["/muscles"], t, window))
    return out


@dataclass
class _Hexapod:
    """The arrays of a hexapod or walker log in :func:`leg_order` (what the figures need)."""

    legs: tuple[str, ...]
    time_s: FloatArray
    protraction_rad: FloatArray
    lift_rad: FloatArray
    contact_force_N: FloatArray
    mass_kg: float
    body_length_m: float
    analysis: gait.GaitAnalysis


def _hexapod(
    log: Log, streams: Mapping[str, Stream], t: FloatArray, start: float, end: float
) -> tuple[dict[str, Any], _Hexapod]:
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
    settings = gait.GaitSettings(
        min_swing_stride_fraction=MIN_SWING_STRIDE_FRACTION,
        min_oscillation_amplitude_rad=math.radians(MIN_SUSTAINED_AMPLITUDE_DEG),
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
            start_s=start,
            end_s=end,
            settings=settings,
            legs=order,
        )
    except ValueError as e:
        raise AnalysisError(f"{log.path}: {e}") from None
    metrics = dict(ga.metrics)
    metrics.update({"mass_kg": mass, "body_length_m": length})
    return metrics, _Hexapod(order, t, prot, lift, force, mass, length, ga)


# --------------------------------------------------------------------------------------------
# top level
# --------------------------------------------------------------------------------------------


def _topics_for(kind: str, log: Log) -> tuple[str, ...]:
    topics = REQUIRED_TOPICS[kind]
    if kind == "leg":
        topics = (*topics, "/joints") if "/joints" in log.streams else topics
    if kind in ("hexapod", "walker") and "/neurons" in log.streams:
        topics = (*topics, "/neurons")
    return topics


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
    A hexapod window or log rate too short for stride metrics emits a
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
    t, streams = _aligned(log, _topics_for(kind, log))
    start, end, window = _window(path, t, start_s, end_s)
    tw = t[window]

    metrics: dict[str, Any] = {
        "kind": kind,
        "log": str(path),
        "complete": bool(log.complete),
        "experiment": _experiment_name(log),
        "run_status": log.metadata.get("musclerun.run", {}).get("status"),
        "duration_s": float(t[-1] - t[0]),
        "sample_rate_hz": float(1.0 / np.median(np.diff(t))),
        "window_s": [float(tw[0]), float(tw[-1])],
    }
    hexapod: _Hexapod | None = None
    if kind in ("hexapod", "walker"):
        specific, hexapod = _hexapod(log, streams, t, start, end)
    elif kind == "leg":
        specific = _leg_metrics(streams, t, window)
    else:
        specific = _joint_metrics(streams, t, window)
    specific.pop("window_s", None)
    metrics.update(specific)
    metrics = gait.to_jsonable(metrics)
    if not write:
        return AnalysisResult(kind, metrics)

    out = default_out_dir(path) if out_dir is None else Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n")

    written: list[Path] = []
    if figures and fmts:
        written = _figures(kind, metrics, streams, t, window, hexapod, out, fmts)
    return AnalysisResult(kind, metrics, written, metrics_path, out)


def _figures(
    kind: str,
    metrics: Mapping[str, Any],
    streams: Mapping[str, Stream],
    t: FloatArray,
    window: npt.NDArray[np.bool_],
    hexapod: _Hexapod | None,
    out: Path,
    formats: tuple[str, ...],
) -> list[Path]:
    from musclerun import plots  # matplotlib is loaded only here

    title = metrics.get("experiment") or Path(str(metrics["log"])).stem
    written: list[Path] = []
    if kind in ("hexapod", "walker"):
        assert hexapod is not None
        ga = hexapod.analysis
        written += plots.leg_angles(
            t,
            hexapod.protraction_rad,
            hexapod.legs,
            out / "fig_leg_angles",
            window=window,
            title=title,
            formats=formats,
        )
        written += plots.footfall(ga, out / "fig_footfall", title=title, formats=formats)
        written += plots.relative_phase(
            ga, out / "fig_relative_phase", title=title, formats=formats
        )
        written += plots.limit_cycles(
            hexapod.protraction_rad,
            hexapod.lift_rad,
            hexapod.legs,
            window,
            out / "fig_limit_cycles",
            title=title,
            formats=formats,
        )
        if kind == "walker":
            return written
        written += plots.r_tri(
            ga,
            out / "fig_r_tri",
            r_tri_mean=metrics.get("r_tri"),
            title=title,
            formats=formats,
        )
        return written
    neurons, muscles = streams["/neurons"], streams["/muscles"]
    written += plots.neuron_portrait(
        neurons.fields["x"],
        neurons.fields["b"],
        neurons.names,
        window,
        out / "fig_neuron_portrait",
        title=title,
        formats=formats,
    )
    angles: dict[str, FloatArray] = {}
    if kind == "joint":
        joints = streams["/joints"]
        angles = {n: joints.fields["position"][:, j] for j, n in enumerate(joints.names)}
        written += plots.joint_angles(
            t, angles, window, out / "fig_joint_angle", title=title, formats=formats
        )
    else:
        legs = streams["/legs"]
        for j, leg in enumerate(legs.names):
            angles[f"{leg} lift"] = legs.fields["lift"][:, j]
            angles[f"{leg} swing"] = legs.fields["protraction"][:, j]
        written += plots.foot_loop(
            legs.fields["protraction"],
            legs.fields["lift"],
            legs.names,
            window,
            out / "fig_foot_loop",
            loop=metrics.get("loop_direction"),
            title=title,
            formats=formats,
        )
    written += plots.activities(
        t,
        neurons.fields["y"],
        muscles.fields["force"],
        neurons.names,
        out / "fig_activities",
        window=window,
        angles_rad=angles,
        title=title,
        formats=formats,
    )
    return written


# --------------------------------------------------------------------------------------------
# table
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


def _header(m: Mapping[str, Any], kind: str) -> list[str]:
    w = m.get("window_s") or [None, None]
    state = "complete" if m.get("complete") else "UNFINISHED (recovered)"
    return [
        f"{kind} analysis of {m.get('experiment') or '-'}: {m.get('log')} ({state})",
        f"window {_f(w[0], '.2f')} .. {_f(w[1], '.2f')} s of {_f(m.get('duration_s'), '.2f')} s"
        f" at {_f(m.get('sample_rate_hz'), '.0f')} Hz",
    ]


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


def _hexapod_table(m: Mapping[str, Any]) -> list[str]:
    unreliable = m.get("stride_metrics_reliable") is False
    notes = m.get("stride_metrics_notes") or []
    lines = [f"WARNING: {note}" for note in notes] if unreliable else []
    lines.append(_gait_line(m))
    if "r_tri" in m:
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
    legs = m.get("legs") or gait.LEGS
    lines.append(f"leg   stride[Hz]  duty   phase vs {legs[0]}[deg]   PLV")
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


def _joint_table(m: Mapping[str, Any]) -> list[str]:
    lines = ["joint            amplitude[deg]  freq[Hz]  sustained"]
    for j in m.get("joints") or []:
        lines.append(
            f"  {j:14s} {_f(m['joint_amplitude_deg'].get(j), '14.2f')}  "
            f"{_f(m['joint_frequency_hz'].get(j), '8.3f')}  {_f(m['joint_sustained'].get(j))}"
        )
    return lines + _antagonist_lines(m)


def _leg_table(m: Mapping[str, Any]) -> list[str]:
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
    return lines + _antagonist_lines(m)


def format_table(metrics: Mapping[str, Any], kind: str | None = None) -> str:
    """A readable multi-line table of the headline numbers of ``metrics``.

    Args:
        metrics: a metrics dict from :func:`analyze_log` (or ``metrics.json``).
        kind: ``"hexapod"``, ``"walker"``, ``"leg"`` or ``"joint"``; default
            ``metrics["kind"]``.
    """
    k = str(metrics.get("kind")) if kind is None else kind
    if k not in KINDS:
        raise ValueError(f"kind must be one of {list(KINDS)}, got {k!r}")
    tables = {
        "hexapod": _hexapod_table,
        "walker": _hexapod_table,
        "leg": _leg_table,
        "joint": _joint_table,
    }
    body = tables[k](metrics)
    return "\n".join(_header(metrics, k) + body)
