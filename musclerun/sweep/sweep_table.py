"""Reading a finished sweep's summary.csv: its rows, its swept keys and its cells.

The summary has one row per run: ``run_id``, the swept keys (one column each, up to
``status``), then ``status``, ``error`` and the metric columns. Cells are text: an
override is a number, ``true``/``false``, a JSON list (a vector such as an impulse
``[0.3,0,0]``) or a text (a leg name); a metric is a number, ``true``/``false`` or empty.
"""

from __future__ import annotations

import csv
import difflib
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from musclerun.errors import ConfigError, PathError, one_line
from musclerun.sweep.layout import SUMMARY_FILE


def summary_path(path: Path | str) -> Path:
    """A summary.csv as given, or the one in a sweep's output folder."""
    path = Path(path)
    return path / SUMMARY_FILE if path.is_dir() else path


def read_summary(path: Path | str) -> list[dict[str, str]]:
    """The rows of a summary.csv, or of the one in a sweep's folder (column -> cell text)."""
    path = summary_path(path)
    if not path.is_file():
        what = "no such file" if not path.exists() else "not a file"
        raise PathError(
            f"{path}: {what}; valid: the {SUMMARY_FILE} of a folder written by musclerun sweep"
        )
    try:
        with path.open(newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the sweep summary: {err.strerror}") from None
    except (UnicodeDecodeError, csv.Error) as err:
        raise ConfigError(
            f"{path}: not a sweep summary ({one_line(err)}); valid: the {SUMMARY_FILE} "
            "written by musclerun sweep"
        ) from None


def swept_keys(rows: Sequence[Mapping[str, str]]) -> list[str]:
    """The override columns of a summary.csv (between ``run_id`` and ``status``)."""
    columns = list(rows[0]) if rows else []
    return columns[1 : columns.index("status")] if "status" in columns else []


def cell_value(text: str) -> Any:
    """An override cell as a value: None (empty), bool, float, a list (JSON), or the text."""
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return float(text)
    except ValueError:
        pass
    if text.startswith("["):
        try:
            return json.loads(text)
        except ValueError:
            return text
    return text


def cell_number(text: str, path: Path, column: str) -> float:
    """A metric or key cell as a number: ``true``/``false`` as 1/0, empty as NaN.

    Raises:
        ConfigError: a text that is not a number, naming ``path`` and ``column``.
    """
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    try:
        return float(text) if text else math.nan
    except ValueError:
        raise ConfigError(
            f"{path}: column '{column}' is not numeric (value {text!r}); "
            "choose a numeric metric or key"
        ) from None


def missing_column(path: Path, column: str, what: str, columns: Sequence[str]) -> str:
    """The message for a ``column`` (asked for as ``what``: metric, x, y) that ``path``
    lacks: the closest columns, then every one."""
    close = difflib.get_close_matches(column, columns, n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(close)}?" if close else ""
    return f"{path}: no column '{column}' for {what}{hint}; columns: {', '.join(columns) or 'none'}"
