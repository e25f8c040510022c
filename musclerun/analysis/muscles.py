"""The ``muscles`` part: antagonist pairs of the neuron activities and the pull-only check."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun import gait
from musclerun.analysis.columns import columns
from musclerun.analysis.part import (
    FigureTarget,
    Part,
    PartFigure,
    Run,
    TableSection,
    fmt,
    logged_experiment,
)
from musclerun.errors import LogFormatError
from musclerun.record import Log

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

# Antagonist roles: the suffix after the last "_" of a muscle name (or the whole name).
ANTAGONIST_ROLES: tuple[tuple[str, str], ...] = (
    ("up", "down"),
    ("fwd", "back"),
    ("flexor", "extensor"),
    ("flex", "ext"),  # the muscle pairs of body.auto_muscles (musclerun.auto_muscles)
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


def antagonist_pairs(names: Sequence[str]) -> list[tuple[str, str]]:
    """Antagonistic muscle pairs from the muscle names.

    A name ``<prefix>_<role>`` (or just ``<role>``) is paired with the same prefix and the
    opposite role of ``ANTAGONIST_ROLES`` ((up, down), (fwd, back), (flexor, extensor), (flex,
    ext)), in the order the first role's muscle appears. With no such pair and exactly two
    muscles, the two are the pair.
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


class UnanalysedAntagonistsWarning(UserWarning):
    """The experiment declares ``body.antagonists`` but the log's kind has no ``muscles``
    part (a walking robot with a torso), so the pairs are not reported."""


def declared_antagonists(log: Log) -> list[tuple[str, str]] | None:
    """The pairs of the logged experiment's ``body.antagonists``, in their order; None
    where it declares none (the pairs then come from the names, :func:`antagonist_pairs`)."""
    body = logged_experiment(log).get("body")
    pairs = body.get("antagonists") if isinstance(body, dict) else None
    if pairs is None:
        return None
    if not isinstance(pairs, list) or not all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(n, str) for n in p) for p in pairs
    ):
        raise LogFormatError(f"{log.path}: body.antagonists of the logged experiment: {pairs!r}")
    return [(a, b) for a, b in pairs]


def run_antagonists(log: Log, names: Sequence[str]) -> list[tuple[str, str]]:
    """The antagonist pairs of a log's run: ``body.antagonists`` where the experiment
    declares them, else the pairs of the muscle ``names``; LogFormatError for a declared
    muscle the log's ``/neurons`` lack."""
    declared = declared_antagonists(log)
    if declared is None:
        return antagonist_pairs(names)
    missing = [n for pair in declared for n in pair if n not in names]
    if missing:
        raise LogFormatError(
            f"{log.path}: body.antagonists: {missing} not in the /neurons names {list(names)}"
        )
    return declared


def _muscle_metrics(run: Run) -> dict[str, Any]:
    """Antagonist anti-phase (neuron activities y) and the pull-only force check."""
    neurons, muscles, window = run.streams["/neurons"], run.streams["/muscles"], run.window
    names = list(neurons.names)
    y = neurons.fields["y"]
    tw = run.time_s[window]
    lag: dict[str, float] = {}
    plv: dict[str, float] = {}
    error: dict[str, float] = {}
    pairs = run_antagonists(run.log, names)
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


def _neuron_portrait_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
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


def _activities_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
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
    lags = m.get("antagonist_lag_deg") or {}
    rows = [
        [
            f"  {key}",
            fmt(lag, ".1f"),
            fmt(m["antagonist_plv"].get(key), ".2f"),
            fmt(m["antagonist_anti_phase_error_deg"].get(key), ".1f"),
        ]
        for key, lag in lags.items()
    ]
    header = ["antagonists (neuron activities y)", "lag[deg]", "PLV", "|180-|lag||[deg]"]
    lines = columns(header, rows)
    if not lags:
        lines.append(
            "  (no antagonist pairs found in the muscle names; body.antagonists names them)"
        )
    lines.append(
        f"muscle force: max {fmt(m.get('muscle_force_max_N'), '.3g')} N (pull-only: <= 0), "
        f"strongest pull {fmt(m.get('muscle_force_min_N'), '.3g')} N"
    )
    return lines


MUSCLES = Part(
    name="muscles",
    required=("/neurons", "/muscles"),
    applies=lambda d: True,  # every robot here is muscle-driven
    keys=MUSCLE_KEYS,
    metrics=_muscle_metrics,
    figures=(
        PartFigure("neuron_portrait", _neuron_portrait_figure),
        PartFigure("activities", _activities_figure),
    ),
    table=(TableSection("antagonists", _antagonist_lines),),
)


# --------------------------------------------------------------------------------------------
# robustness: survival, pushes, damage and obstacles (legs with a torso)
# --------------------------------------------------------------------------------------------
