"""Metrics of several logs side by side (the library behind ``musclerun compare``).

Each log is analysed with :func:`musclerun.analysis.analyze_log` (``figures=False``,
``write=False``: no file is written). The metrics are flattened to dotted names by
:func:`musclerun.flatten.flatten_metrics` (``gait_class_fraction.tripod``,
``duty_factor.L3``, ``pushes.0.recovery_time_s``); lists of numbers and matrices
(``window_s``, ``plv_matrix``, ...) are left to ``metrics.json``. The rows are the union of
the keys of all logs, in the order they first appear; a key one log lacks (another robot
kind) is empty in its column. Definitions of the keys: ``docs/metrics.md``.

Columns. One per log, named by the file name; logs of a sweep (all ``log.mcap``) are named
by the swept values that differ between them (``payload_kg=0.5,seed=1``: the last part of
each key, or the whole key where two would read the same), else by their run ids, else by
their paths. With ``group_by`` (a swept or any experiment key, ``environment.payload_kg``)
one column per value of that key, in the order first met, holding the mean and the sample
standard deviation (``std``, n - 1 in the denominator; none for one run) over the logs of
the group, e.g. over seeds; a true/false metric's mean is the fraction of true; a text
metric is its value when the group agrees, else its values with their counts. With exactly
two columns a ``difference`` column gives second minus first (of the means when grouped)
for numbers.

``keys``: glob patterns (:mod:`fnmatch`, ``r_*``, ``pushes.*.recovery_time_s``) choosing
the rows; a pattern that matches no key is an error that names the closest keys.
"""

from __future__ import annotations

import csv
import difflib
import fnmatch
import io
import json
import math
import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from musclerun.analysis import analyze_log
from musclerun.errors import MusclerunError
from musclerun.flatten import flatten_metrics

__all__ = ["Comparison", "CompareError", "Spread", "compare_logs", "flatten_metrics"]

# Keys that name the run rather than measure it: shown in the column header instead.
HEADER_KEYS: tuple[str, ...] = ("log",)
DIFFERENCE = "difference"


class CompareError(MusclerunError):
    """The logs cannot be compared as asked (no log, a key pattern or group key unknown)."""


@dataclass(frozen=True)
class Spread:
    """A number over a group of runs: its mean, sample standard deviation (None for one
    value) and how many runs had a value."""

    mean: float
    std: float | None
    n: int

    def as_dict(self) -> dict[str, Any]:
        return {"mean": self.mean, "std": self.std, "n": self.n}


@dataclass
class Comparison:
    """Metrics of several logs.

    Attributes:
        logs: the log paths, in the order given.
        names: column names (module docstring): one per log, or one per group.
        metrics: the full metrics dict of each log (the content ``metrics.json`` would have).
        rows: (dotted key, [value per column]) in first-appearance order; None = undefined or
            absent; a :class:`Spread` (numbers) or text per group with ``group_by``.
        warnings: per log, the warnings its analysis emitted (as text).
        group_by: the key the columns group by, or None (one column per log).
        groups: with ``group_by``, the indices into ``logs`` of each column's logs.
    """

    logs: list[Path]
    names: list[str]
    metrics: list[dict[str, Any]]
    rows: list[tuple[str, list[Any]]] = field(default_factory=list)
    warnings: list[list[str]] = field(default_factory=list)
    group_by: str | None = None
    groups: list[list[int]] = field(default_factory=list)

    @property
    def has_difference(self) -> bool:
        """Exactly two columns: a difference column (second minus first)."""
        return len(self.names) == 2

    def difference(self, values: Sequence[Any]) -> float | None:
        """Second minus first of a row (of the means when grouped); None unless both are
        numbers."""
        if len(values) != 2:
            return None
        a, b = (_mean_of(v) for v in values)
        return None if a is None or b is None else b - a

    def to_json(self) -> str:
        """``{"logs": [...], "names": [...], "metrics": {key: [value per column]}}``, plus
        ``difference`` ({key: value}) for two columns, and with ``group_by`` its key, the
        groups (``{name: [log, ...]}``) and ``{"mean", "std", "n"}`` for grouped numbers."""
        doc: dict[str, Any] = {
            "logs": [str(p) for p in self.logs],
            "names": self.names,
            "warnings": self.warnings,
            "metrics": {key: [_jsonable(v) for v in values] for key, values in self.rows},
        }
        if self.group_by is not None:
            doc["group_by"] = self.group_by
            doc["groups"] = {
                name: [str(self.logs[i]) for i in members]
                for name, members in zip(self.names, self.groups, strict=True)
            }
        if self.has_difference:
            doc[DIFFERENCE] = {key: self.difference(values) for key, values in self.rows}
        return json.dumps(doc, indent=2, allow_nan=False)

    def _header(self) -> list[str]:
        header = ["key"]
        for name in self.names:
            header += [name, f"{name} std"] if self.group_by is not None else [name]
        return header + ([DIFFERENCE] if self.has_difference else [])

    def to_csv(self) -> str:
        """One row per key: ``key,<name 1>,<name 2>,...`` (grouped: ``<name>,<name> std``
        per group), then ``difference`` for two columns; empty cells for undefined values."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self._header())
        for key, values in self.rows:
            cells = [key]
            for v in values:
                if self.group_by is not None:
                    spread = v if isinstance(v, Spread) else None
                    cells += [
                        _csv_cell(spread.mean if spread else v),
                        _csv_cell(spread.std if spread else None),
                    ]
                else:
                    cells.append(_csv_cell(v))
            if self.has_difference:
                cells.append(_csv_cell(self.difference(values)))
            writer.writerow(cells)
        return buf.getvalue()

    def to_table(self) -> str:
        """A fixed-width text table, one column per log or group ('mean +- std'), and the
        difference for two; '-' for undefined values."""
        header = ["key", *self.names] + ([DIFFERENCE] if self.has_difference else [])
        body = []
        for key, values in self.rows:
            row = [key, *(_text_cell(v) for v in values)]
            if self.has_difference:
                d = self.difference(values)
                row.append("-" if d is None else f"{d:+.4g}")
            body.append(row)
        widths = [max(len(r[i]) for r in [header, *body]) for i in range(len(header))]
        lines = []
        for r in [header, *body]:
            first = r[0].ljust(widths[0])
            rest = [c.rjust(w) for c, w in zip(r[1:], widths[1:], strict=True)]
            lines.append("  ".join([first, *rest]).rstrip())
        if self.group_by is not None:
            sizes = ", ".join(
                f"{n}: {len(g)} run{'s' if len(g) != 1 else ''}"
                for n, g in zip(self.names, self.groups, strict=True)
            )
            lines.append(f"grouped by {self.group_by} (mean +- std over the runs; {sizes})")
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the runs' experiments: column names and groups
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _RunInfo:
    """What a log's metadata says of its run: id, overrides, the effective experiment."""

    run_id: str
    overrides: dict[str, Any]
    experiment: dict[str, Any]


def _run_info(path: Path) -> _RunInfo:
    from musclerun.provenance import EXPERIMENT_RECORD
    from musclerun.record import read_log

    record = read_log(path, []).metadata.get(EXPERIMENT_RECORD, {})

    def parsed(name: str) -> Any:
        try:
            return json.loads(record.get(name) or "{}")
        except ValueError:
            return {}

    overrides, experiment = parsed("overrides"), parsed("json")
    return _RunInfo(
        str(record.get("run_id") or ""),
        overrides if isinstance(overrides, dict) else {},
        experiment if isinstance(experiment, dict) else {},
    )


def _short_keys(keys: Sequence[str]) -> dict[str, str]:
    """Each key by its last dotted part, unless two keys would read the same."""
    short = {k: k.rsplit(".", 1)[-1] for k in keys}
    if len(set(short.values())) == len(short):
        return short
    return {k: k for k in keys}


def _names(paths: Sequence[Path], infos: Sequence[_RunInfo]) -> list[str]:
    from musclerun.runid import format_value

    def unique(names: list[str]) -> bool:
        return all(names) and len(set(names)) == len(names)

    names = [p.name for p in paths]
    if unique(names):
        return names
    keys = list(dict.fromkeys(k for info in infos for k in info.overrides))
    varying = [k for k in keys if len({json.dumps(i.overrides.get(k)) for i in infos}) > 1]
    short = _short_keys(varying)
    by_values = [
        ",".join(f"{short[k]}={format_value(i.overrides.get(k))}" for k in varying) for i in infos
    ]
    if unique(by_values):
        return by_values
    run_ids = [i.run_id for i in infos]
    if unique(run_ids):
        return run_ids
    return [str(p) for p in paths]


def _dotted_keys(data: Any, prefix: str = "") -> list[str]:
    """The dotted keys of a nested experiment dict (lists of named entries by name)."""
    out: list[str] = []
    if isinstance(data, Mapping):
        for key, value in data.items():
            out.append(f"{prefix}{key}")
            out += _dotted_keys(value, f"{prefix}{key}.")
    elif isinstance(data, list):
        for i, value in enumerate(data):
            name = value.get("name") if isinstance(value, Mapping) else None
            out += _dotted_keys(value, f"{prefix}{name if name else i}.")
    return out


def _group_value(info: _RunInfo, key: str) -> Any:
    from musclerun.config import lookup

    if key in info.overrides:
        return info.overrides[key]
    return lookup(info.experiment, key.split("."))


def _groups(
    paths: Sequence[Path], infos: Sequence[_RunInfo], key: str
) -> tuple[list[str], list[list[int]]]:
    """Column names and member logs of each value of ``key`` (in the order first met)."""
    from musclerun.runid import format_value

    values: dict[str, list[int]] = {}
    for i, (path, info) in enumerate(zip(paths, infos, strict=True)):
        try:
            value = _group_value(info, key)
        except (KeyError, TypeError):
            swept = list(dict.fromkeys(k for inf in infos for k in inf.overrides))
            close = difflib.get_close_matches(
                key, list(dict.fromkeys([*swept, *_dotted_keys(info.experiment)])), n=3
            )
            hint = f"did you mean {' or '.join(close)}? " if close else ""
            raise CompareError(
                f"--group-by {key}: not a key of the experiment of {path}; {hint}valid: the "
                f"swept keys {', '.join(swept) or '(none: these logs are no sweep runs)'} or "
                "any dotted experiment key such as neuron.w_s or environment.payload_kg"
            ) from None
        values.setdefault(format_value(value), []).append(i)
    short = key.rsplit(".", 1)[-1]
    return [f"{short}={v}" for v in values], list(values.values())


# --------------------------------------------------------------------------------------------
# rows
# --------------------------------------------------------------------------------------------


def _select_keys(keys: Sequence[str], patterns: Sequence[str]) -> list[str]:
    """The keys matching any pattern (in ``keys`` order); a pattern matching none raises."""
    wanted = [p.strip() for item in patterns for p in item.split(",") if p.strip()]
    if not wanted:
        return list(keys)
    for pattern in wanted:
        if not any(fnmatch.fnmatchcase(k, pattern) for k in keys):
            plain = pattern.strip("*?")
            close = difflib.get_close_matches(plain, keys, n=3, cutoff=0.6)
            if not close:
                ends = {k.rsplit(".", 1)[-1]: k for k in keys}
                close = [ends[e] for e in difflib.get_close_matches(plain, list(ends), n=3)]
            hint = f"did you mean {' or '.join(close)}? " if close else ""
            raise CompareError(
                f"--keys {pattern!r}: matches no metric of these logs; {hint}valid: a key or "
                "a glob pattern such as r_*, pushes.0.* or *speed* (--csv lists every key)"
            )
    return [k for k in keys if any(fnmatch.fnmatchcase(k, p) for p in wanted)]


def _number(value: Any) -> float | None:
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    if isinstance(value, int | float) and math.isfinite(float(value)):
        return float(value)
    return None


def _aggregate(values: Sequence[Any]) -> Any:
    """Mean and spread of the numbers (true/false as 1/0), or the texts of a group."""
    present = [v for v in values if v is not None]
    if not present:
        return None
    if all(isinstance(v, bool | int | float) for v in present):
        nums = [x for x in (_number(v) for v in present) if x is not None]
        if not nums:
            return None
        mean = math.fsum(nums) / len(nums)
        std = None
        if len(nums) > 1:
            std = math.sqrt(math.fsum((x - mean) ** 2 for x in nums) / (len(nums) - 1))
        return Spread(mean, std, len(nums))
    counts = Counter(str(v) for v in present)
    if len(counts) == 1:
        return next(iter(counts))
    return ", ".join(f"{text} {n}" for text, n in counts.most_common())


def compare_logs(
    paths: Sequence[Path | str],
    *,
    start_s: float | None = None,
    end_s: float | None = None,
    keys: Sequence[str] | None = None,
    group_by: str | None = None,
) -> Comparison:
    """Analyse each log (no files written) and line their metrics up.

    Args:
        paths: MCAP logs written by ``musclerun simulate`` or ``sweep``, at least one.
        start_s, end_s: analysed window [s] for every log; default the last two thirds of
            each run.
        keys: glob patterns of the rows to keep (each may be a comma list); None: all.
        group_by: a swept or experiment key: one column per value, mean and std over its
            logs (module docstring).

    Returns:
        A :class:`Comparison`.

    Raises:
        CompareError: no log given, a key pattern that matches nothing, a ``group_by`` key
            the experiments do not have (naming the closest and the valid keys).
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
    infos = [_run_info(p) for p in logs]
    flat = [flatten_metrics(m) for m in all_metrics]
    seen: dict[str, None] = {}
    for f in flat:
        for key in f:
            if key not in HEADER_KEYS:
                seen.setdefault(key)
    chosen = _select_keys(list(seen), keys or [])
    if group_by is None:
        rows = [(key, [f.get(key) for f in flat]) for key in chosen]
        return Comparison(logs, _names(logs, infos), all_metrics, rows, all_warnings)
    names, groups = _groups(logs, infos, group_by)
    rows = [(key, [_aggregate([flat[i].get(key) for i in g]) for g in groups]) for key in chosen]
    return Comparison(logs, names, all_metrics, rows, all_warnings, group_by, groups)


def _mean_of(value: Any) -> float | None:
    if isinstance(value, Spread):
        return value.mean
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(float(value)) else None


def _jsonable(value: Any) -> Any:
    if isinstance(value, Spread):
        return value.as_dict()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _text_cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, Spread):
        mean = f"{value.mean:.4g}"
        return mean if value.std is None else f"{mean} +- {value.std:.2g}"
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
