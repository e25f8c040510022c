"""The runs a sweep figure draws: the rows chosen by ``--at KEY=VALUE`` and read along the
plotted axes (:class:`SweepSlice`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from musclerun.config import load_yaml_text
from musclerun.errors import ConfigError
from musclerun.sweep.axes import FloatArray, as_vector, axis_column, axis_value, parse_axis
from musclerun.sweep.sweep_table import (
    cell_number,
    cell_value,
    missing_column,
    read_summary,
    summary_path,
    swept_keys,
)


def axis_value_text(value: Any) -> str:
    """An axis value as the ``--at`` messages write it: ``0.3``, ``[0.3,0,0]``, ``L1``."""
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return "[" + ",".join(f"{v:g}" for v in value) + "]"
    return str(value)


def select_rows(
    rows: Sequence[Mapping[str, str]], at: Sequence[str], path: Path
) -> tuple[list[Mapping[str, str]], dict[str, str]]:
    """The rows whose swept values are the ``--at KEY=VALUE`` ones (every one given).

    KEY is a swept key (or ``KEY[i]``, ``KEY|norm`` of a vector, ``KEY`` of a vector with
    the whole vector as VALUE: ``[0.3, 0, 0]``); VALUE one of its values (numbers compared
    to 1e-9 relative).

    Returns:
        The chosen rows and ``{key: value text}`` of the fixed keys (for the caption).

    Raises:
        ConfigError: no ``=``, a key that is not swept, a value not on the axis (naming
        the valid keys or values).
    """
    chosen = list(rows)
    fixed: dict[str, str] = {}
    swept = swept_keys(rows)
    for assignment in at:
        key_text, sep, value_text = assignment.partition("=")
        if not sep or not key_text.strip() or not value_text.strip():
            raise ConfigError(f"--at {assignment!r}: valid: KEY=VALUE, e.g. --at seed=0")
        axis = parse_axis(key_text, "--at")
        if axis.key not in swept:
            raise ConfigError(
                f"{path}: --at {axis.key}: not a swept key; swept keys: "
                f"{', '.join(swept) or 'none'}"
            )
        option = f"--at {axis.text}"
        values = [
            axis_value(axis, cell_value(r[axis.key]), path, option, r[axis.key]) for r in chosen
        ]
        distinct = list(dict.fromkeys(v for v in values if v is not None))
        try:
            wanted: Any = load_yaml_text(value_text)
        except yaml.YAMLError:
            wanted = value_text
        keep = [_same(v, wanted, value_text) for v in values]
        if not any(keep):
            valid = ", ".join(axis_value_text(v) for v in _sorted(distinct)) or "none left"
            raise ConfigError(
                f"{path}: --at {axis.text}={value_text}: not a value of the axis; valid: {valid}"
            )
        chosen = [r for r, k in zip(chosen, keep, strict=True) if k]
        fixed[axis.text] = value_text.strip()
    return chosen, fixed


def _sorted(values: Sequence[Any]) -> list[Any]:
    """Numbers sorted; categories (texts) and vectors in the order of the study."""
    if all(isinstance(v, float) for v in values):
        return sorted(values)
    return list(values)


def _same(value: Any, wanted: Any, text: str) -> bool:
    """An axis value equals the ``--at`` value (numbers to 1e-9 relative)."""
    if value is None:
        return False
    if isinstance(value, tuple):
        vector = as_vector(wanted)
        return (
            vector is not None
            and len(vector) == len(value)
            and bool(np.allclose(vector, value, rtol=1e-9, atol=1e-12))
        )
    if isinstance(value, float):
        if isinstance(wanted, bool) or not isinstance(wanted, int | float):
            return False
        return math.isclose(value, float(wanted), rel_tol=1e-9, abs_tol=1e-12)
    return str(value) == text.strip()


@dataclass(frozen=True)
class SweepSlice:
    """The runs of a sweep chosen by ``--at`` and read along the plotted axes.

    Attributes:
        path: the summary.csv.
        rows: the chosen rows (column -> cell text).
        coords: per row the position on each axis, shape (rows, axes); NaN for an empty cell.
        ticks: per axis the category names (a text axis: position i is ticks[i]) or None.
        fixed: the ``--at`` keys and values.
    """

    path: Path
    rows: list[Mapping[str, str]]
    coords: FloatArray
    ticks: list[list[str] | None]
    fixed: dict[str, str]

    def metric(self, metric: str) -> tuple[FloatArray, bool]:
        """Each row's metric (NaN unless the run completed with a finite value) and whether
        the metric is a boolean (``true``/``false``, read as 1/0: its mean is a fraction).

        Raises:
            ConfigError: the column is missing (the message lists the columns, and the
                closest ones) or not numeric.
        """
        columns = list(self.rows[0]) if self.rows else []
        if metric not in columns:
            raise ConfigError(missing_column(self.path, metric, "metric", columns))
        cells = [r[metric] for r in self.rows if r.get("status") == "completed" and r[metric]]
        boolean = bool(cells) and all(c in ("true", "false") for c in cells)
        values = np.array(
            [
                cell_number(r[metric], self.path, metric)
                if r.get("status") == "completed"
                else math.nan
                for r in self.rows
            ],
            dtype=float,
        )
        return values, boolean


def read_slice(
    summary_csv: Path | str, axes: Mapping[str, str], at: Sequence[str] = ()
) -> SweepSlice:
    """The rows of a summary.csv chosen by ``at`` (see :func:`select_rows`), read along
    ``axes`` ({option: axis text}, e.g. ``{"--x": "environment.pushes.0.impulse_N_s|norm"}``).

    Raises:
        ConfigError: a missing column (listing the columns), a component or ``|norm`` of a
            key that is not a vector, a vector without them, a bad ``--at``.
    """
    path = summary_path(summary_csv)
    rows = read_summary(path)
    columns = list(rows[0]) if rows else []
    parsed = {option: parse_axis(text, option) for option, text in axes.items()}
    for option, axis in parsed.items():
        if axis.key not in columns:
            raise ConfigError(missing_column(path, axis.key, option.lstrip("-"), columns))
    chosen, fixed = select_rows(rows, at, path)
    cols = [axis_column(chosen, axis, path, option) for option, axis in parsed.items()]
    coords = np.array([c.positions for c in cols], dtype=float).T.reshape(len(chosen), len(cols))
    return SweepSlice(path, chosen, coords, [c.ticks for c in cols], fixed)
