"""Kinds, the analysis of a log (:func:`analyze_log`) and its table (:func:`format_table`)."""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun import gait
from musclerun.analysis.joints import JOINTS
from musclerun.analysis.limb import LIMB
from musclerun.analysis.muscles import MUSCLES, UnanalysedAntagonistsWarning, declared_antagonists
from musclerun.analysis.part import (
    COMMON_KEYS,
    FIGURE_FORMATS,
    AnalysisError,
    AnalysisResult,
    FigureTarget,
    LogDescription,
    Part,
    Run,
    aligned_streams,
    analysis_window,
    default_out_dir,
    experiment_name,
    fmt,
)
from musclerun.analysis.robustness import ROBUSTNESS
from musclerun.analysis.walking import GAIT, TRIPOD
from musclerun.errors import LogFormatError
from musclerun.record import Log, read_log

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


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
    "time_series",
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
# Significant digits of every number of the metrics (metrics.json, summary.csv, compare).
# The analysis's numpy functions (sin, cos, exp, complex products) take other code paths on
# other x86 processors (AVX-512 or not) and differ there by an ulp or a few (measured: 1 to
# 2 of 154 numbers of a hexapod's metrics, 1.8e-16 relative); rounded to 10 digits, such a
# difference shows only when a value lies within it of a rounding boundary.
METRIC_DIGITS = 10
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
    fmts = _formats(formats)
    return analyze(
        read_log(Path(path)),
        out_dir,
        start_s=start_s,
        end_s=end_s,
        formats=fmts,
        figures=figures,
        write=write,
    )


def _formats(formats: Sequence[str]) -> tuple[str, ...]:
    """The figure formats, normalised (``".PNG"`` -> ``"png"``); AnalysisError if unknown."""
    fmts = tuple(str(f).lower().lstrip(".") for f in formats)
    bad = [f for f in fmts if f not in FIGURE_FORMATS]
    if bad:
        raise AnalysisError(f"unknown figure format(s) {bad}; valid: {list(FIGURE_FORMATS)}")
    return fmts


def analyze(
    log: Log,
    out_dir: Path | str | None = None,
    *,
    start_s: float | None = None,
    end_s: float | None = None,
    formats: Sequence[str] = ("png",),
    figures: bool = True,
    write: bool = True,
) -> AnalysisResult:
    """:func:`analyze_log` of a log in memory: one read by :func:`~musclerun.record.read_log`,
    or a finished run's (:meth:`~musclerun.record.LogWriter.kept_log`, the same streams bit
    for bit, so the same metrics). ``log.path`` names the log in the metrics and errors and
    places the default ``out_dir``; the other arguments are :func:`analyze_log`'s."""
    path = log.path
    fmts = _formats(formats)
    kind = detect_kind(log)
    _require(log, kind)
    _warn_unanalysed_antagonists(log, kind)
    t, streams = aligned_streams(log, _topics(kind, log))
    start, end, window = analysis_window(path, t, start_s, end_s)
    run = Run(log, KIND_PARTS[kind], streams, t, window, start, end)
    tw = t[window]

    metrics: dict[str, Any] = {
        "kind": kind,
        "log": str(path),
        "complete": bool(log.complete),
        "experiment": experiment_name(log),
        "run_status": log.metadata.get("musclerun.run", {}).get("status"),
        "duration_s": float(t[-1] - t[0]),
        "sample_rate_hz": float(1.0 / np.median(np.diff(t))),
        "window_s": [float(tw[0]), float(tw[-1])],
    }
    for part in run.parts:
        metrics.update(part.metrics(run))
    metrics = gait.round_floats(gait.to_jsonable(metrics), METRIC_DIGITS)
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


def _warn_unanalysed_antagonists(log: Log, kind: str) -> None:
    """Warn where the experiment declares ``body.antagonists`` and the kind does not
    analyse muscle pairs."""
    if MUSCLES not in KIND_PARTS[kind] and declared_antagonists(log) is not None:
        warnings.warn(
            f"{log.path}: body.antagonists: a {kind} log has no antagonist analysis (only a "
            "body without a torso has one); the pairs are not reported",
            UnanalysedAntagonistsWarning,
            stacklevel=3,
        )


def _figures(
    run: Run, metrics: Mapping[str, Any], out: Path, formats: tuple[str, ...]
) -> list[Path]:
    """The figures of the run's parts, in ``FIGURE_ORDER``, as ``out/fig_<name>.<format>``."""
    title = metrics.get("experiment") or Path(str(metrics["log"])).stem
    figures = sorted(
        (fig for part in run.parts for fig in part.figures),
        key=lambda fig: FIGURE_ORDER.index(fig.name),
    )
    written: list[Path] = []
    for fig in figures:
        written += fig.draw(run, metrics, FigureTarget(out / f"fig_{fig.name}", title, formats))
    return written


# --------------------------------------------------------------------------------------------
# table
# --------------------------------------------------------------------------------------------


def _header(m: Mapping[str, Any], kind: str) -> list[str]:
    w = m.get("window_s") or [None, None]
    state = "complete" if m.get("complete") else "UNFINISHED (recovered)"
    return [
        f"{kind} analysis of {m.get('experiment') or '-'}: {m.get('log')} ({state})",
        f"window {fmt(w[0], '.2f')} .. {fmt(w[1], '.2f')} s of {fmt(m.get('duration_s'), '.2f')} s"
        f" at {fmt(m.get('sample_rate_hz'), '.0f')} Hz",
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
