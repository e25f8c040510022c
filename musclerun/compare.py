"""Metrics of several logs side by side (the library behind ``musclerun compare``).

Each log is analysed with :func:`musclerun.analysis.analyze_log` (``figures=False``,
``write=False``: no file is written). The metrics are flattened to dotted names
(``gait_class_fraction.tripod``, ``duty_factor.L3``); lists and matrices (``window_s``,
``plv_matrix``, ...) are left to ``metrics.json``. The rows are the union of the keys of
all logs, in the order they first appear; a key one log lacks (another robot kind) is
empty in its column. Definitions of the keys: ``docs/metrics.md``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from musclerun.analysis import analyze_log
from musclerun.errors import MusclerunError

__all__ = ["Comparison", "compare_logs", "flatten_metrics"]

# Keys that name the run rather than measure it: shown in the column header instead.
HEADER_KEYS: tuple[str, ...] = ("log",)


class CompareError(MusclerunError):
    """The logs cannot be compared as asked (no log given)."""


@dataclass
class Comparison:
    """Metrics of several logs.

    Attributes:
        logs: the log paths, in the order given.
        names: column names: the log file names, or the paths where two names coincide.
        metrics: the full metrics dict of each log (the content ``metrics.json`` would have).
        rows: (dotted key, [value per log]) in first-appearance order; None = undefined or
            absent.
        warnings: per log, the warnings its analysis emitted (as text).
    """

    logs: list[Path]
    names: list[str]
    metrics: list[dict[str, Any]]
    rows: list[tuple[str, list[Any]]] = field(default_factory=list)
    warnings: list[list[str]] = field(default_factory=list)

    def to_json(self) -> str:
        """``{"logs": [...], "names": [...], "metrics": {key: [value per log]}}``."""
        doc = {
            "logs": [str(p) for p in self.logs],
            "names": self.names,
            "warnings": self.warnings,
            "metrics": {key: values for key, values in self.rows},
        }
        return json.dumps(doc, indent=2, allow_nan=False)

    def to_csv(self) -> str:
        """One row per key: ``key,<name 1>,<name 2>,...``; empty cells for undefined values."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["key", *self.names])
        for key, values in self.rows:
            writer.writerow([key, *(_csv_cell(v) for v in values)])
        return buf.getvalue()

    def to_table(self) -> str:
        """A fixed-width text table, one column per log; '-' for undefined values."""
        header = ["key", *self.names]
        body = [[key, *(_text_cell(v) for v in values)] for key, values in self.rows]
        widths = [max(len(r[i]) for r in [header, *body]) for i in range(len(header))]
        lines = []
        for r in [header, *body]:
            first = r[0].ljust(widths[0])
            rest = [c.rjust(w) for c, w in zip(r[1:], widths[1:], strict=True)]
            lines.append("  ".join([first, *rest]).rstrip())
        return "\n".join(lines)


def flatten_metrics(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Scalar metrics by dotted name (``duty_factor.L3``); lists and matrices are left out."""
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_metrics(value, f"{name}."))
        elif not isinstance(value, list | tuple):
            out[name] = value
    return out


def _names(paths: Sequence[Path]) -> list[str]:
    names = [p.name for p in paths]
    if len(set(names)) == len(names):
        return names
    return [str(p) for p in paths]


def compare_logs(
    paths: Sequence[Path | str],
    *,
    start_s: float | None = None,
    end_s: float | None = None,
) -> Comparison:
    """Analyse each log (no files written) and line their metrics up.

    Args:
        paths: MCAP logs written by ``musclerun simulate``, at least one.
        start_s, end_s: analysed window [s] for every log; default the last two thirds of
            each run.

    Returns:
        A :class:`Comparison`.

    Raises:
        CompareError: no log given.
        LogFormatError: a file is missing or not a musclerun log (from ``analyze_log``).
        AnalysisError: a window is outside a run.
    """
    logs = [Path(p) for p in paths]
    if not logs:
        raise CompareError("compare needs at least one log")
    all_metrics: list[dict[str, Any]] = []
    all_warnings: list[list[str]] = []
    for path in logs:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = analyze_log(path, start_s=start_s, end_s=end_s, figures=False, write=False)
        all_metrics.append(result.metrics)
        all_warnings.append([str(w.message) for w in caught])
    flat = [flatten_metrics(m) for m in all_metrics]
    keys: dict[str, None] = {}
    for f in flat:
        for key in f:
            if key not in HEADER_KEYS:
                keys.setdefault(key)
    rows = [(key, [f.get(key) for f in flat]) for key in keys]
    return Comparison(logs, _names(logs), all_metrics, rows, all_warnings)


def _text_cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "-"
        return f"{value:.4g}"
    return str(value)


def _csv_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)
