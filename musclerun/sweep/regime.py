"""Regime maps and line plots of a finished sweep folder (``musclerun plot-sweep``)."""

from __future__ import annotations

import csv
import difflib
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from musclerun.config import (
    Experiment,
    load_yaml_text,
    lookup,
)
from musclerun.errors import ConfigError, MusclerunError, PathError, one_line
from musclerun.runid import (
    UNSAFE_ID_CHARS,
)
from musclerun.sweep.layout import SUMMARY_FILE, SWEEP_FILE
from musclerun.sweep.study import expand_base

FloatArray = NDArray[np.float64]
_HOPF_KEYS = {"neuron.a": "a", "neuron.tau_x_s": "tau_x_s", "neuron.tau_b_s": "tau_b_s"}


# --------------------------------------------------------------------------------------------
# regime maps
# --------------------------------------------------------------------------------------------


def read_summary(path: Path | str) -> list[dict[str, str]]:
    """The rows of a summary.csv (column -> cell text)."""
    path = Path(path)
    if path.is_dir():
        path = path / SUMMARY_FILE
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


def _number(text: str, path: Path, column: str) -> float:
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    try:
        return float(text) if text else math.nan
    except ValueError:
        raise ConfigError(
            f"{path}: column '{column}' is not numeric (value {text!r}); "
            "choose a numeric metric or key"
        ) from None


# An axis as written on the command line: a column, one component of a vector, its norm.
_AXIS_FORM = re.compile(r"^(?P<key>[^\[\]|=\s]+)(?:\[(?P<index>-?\d+)\]|\|(?P<op>\w+))?$")
AXIS_FORMS = "KEY, KEY[i] (component i of a vector) or KEY|norm (its magnitude)"


@dataclass(frozen=True)
class Axis:
    """A swept key as plotted: its summary.csv column, and for a vector (an impulse
    ``[x, y, z]``) one component (``KEY[0]``) or the magnitude (``KEY|norm``)."""

    text: str
    key: str
    index: int | None = None
    norm: bool = False

    @property
    def whole(self) -> bool:
        return self.index is None and not self.norm


def parse_axis(text: str, option: str = "--x") -> Axis:
    """``KEY``, ``KEY[i]`` or ``KEY|norm`` -> :class:`Axis`.

    Raises:
        ConfigError: another form (``KEY|abs``, ``KEY[a]``), naming the option and the forms.
    """
    match = _AXIS_FORM.match(text.strip())
    if match is None or (match["op"] is not None and match["op"] != "norm"):
        raise ConfigError(f"{option} {text!r}: not an axis; valid: {AXIS_FORMS}")
    index = match["index"]
    return Axis(
        text.strip(), match["key"], None if index is None else int(index), bool(match["op"])
    )


def swept_keys(rows: Sequence[Mapping[str, str]]) -> list[str]:
    """The override columns of a summary.csv (between ``run_id`` and ``status``)."""
    columns = list(rows[0]) if rows else []
    return columns[1 : columns.index("status")] if "status" in columns else []


def _cell(text: str) -> Any:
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


def _vector(value: Any) -> list[float] | None:
    """A list of numbers as floats, or None for anything else."""
    if not isinstance(value, list) or not value:
        return None
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        return None
    return [float(v) for v in value]


def _reduce(axis: Axis, value: Any, path: Path, option: str, cell: str) -> Any:
    """The value an axis plots of one override value: a float, a category text, a tuple
    (a whole vector, for ``--at``) or None (an empty cell)."""
    if value is None:
        return None
    vector = _vector(value)
    if vector is None:
        if not axis.whole:
            raise ConfigError(
                f"{path}: {option} {axis.text}: {axis.key} is not a vector (values like "
                f"{cell}); valid: {axis.key}"
            )
        if isinstance(value, bool):
            return 1.0 if value else 0.0
        return value if isinstance(value, float) else cell
    if axis.norm:
        return math.sqrt(sum(v * v for v in vector))
    if axis.index is not None:
        if not 0 <= axis.index < len(vector):
            raise ConfigError(
                f"{path}: {option} {axis.text}: {axis.key} has {len(vector)} components; valid: "
                f"{axis.key}[0] to {axis.key}[{len(vector) - 1}] or {axis.key}|norm"
            )
        return vector[axis.index]
    return tuple(vector)


@dataclass(frozen=True)
class _Column:
    """One axis over the chosen rows: per row its plotted position (NaN: an empty cell),
    and the category names when the values are texts (leg names): position i is ticks[i]."""

    positions: FloatArray
    ticks: list[str] | None


def _axis_column(rows: Sequence[Mapping[str, str]], axis: Axis, path: Path, option: str) -> _Column:
    """Read one axis off the rows; a vector needs a component or ``|norm``."""
    values = [_reduce(axis, _cell(r[axis.key]), path, option, r[axis.key]) for r in rows]
    if any(isinstance(v, tuple) for v in values):
        example = next(r[axis.key] for r in rows if r[axis.key].startswith("["))
        n = len(_cell(example))
        raise ConfigError(
            f"{path}: {option} {axis.key}: a vector (values like {example}); plot a component "
            f"{axis.key}[0] to {axis.key}[{n - 1}] or its magnitude {axis.key}|norm"
        )
    if any(isinstance(v, str) for v in values):
        ticks = list(dict.fromkeys(str(v) for v in values if v is not None))
        pos = [math.nan if v is None else float(ticks.index(str(v))) for v in values]
        return _Column(np.array(pos, dtype=float), ticks)
    pos = [math.nan if v is None else float(v) for v in values]
    return _Column(np.array(pos, dtype=float), None)


def _value_text(value: Any) -> str:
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
        values = [_reduce(axis, _cell(r[axis.key]), path, option, r[axis.key]) for r in chosen]
        distinct = list(dict.fromkeys(v for v in values if v is not None))
        try:
            wanted: Any = load_yaml_text(value_text)
        except yaml.YAMLError:
            wanted = value_text
        keep = [_same(v, wanted, value_text) for v in values]
        if not any(keep):
            valid = ", ".join(_value_text(v) for v in _sorted(distinct)) or "none left"
            raise ConfigError(
                f"{path}: --at {axis.text}={value_text}: not a value of the axis; valid: {valid}"
            )
        chosen = [r for r, k in zip(chosen, keep, strict=True) if k]
        fixed[axis.text] = value_text.strip()
    return chosen, fixed


def _sorted(values: Sequence[Any]) -> list[Any]:
    if all(isinstance(v, float) for v in values):
        return sorted(values)
    return list(values)


def _same(value: Any, wanted: Any, text: str) -> bool:
    """An axis value equals the ``--at`` value (numbers to 1e-9 relative)."""
    if value is None:
        return False
    if isinstance(value, tuple):
        vector = _vector(wanted)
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
            raise ConfigError(_missing(self.path, metric, "metric", columns))
        cells = [r[metric] for r in self.rows if r.get("status") == "completed" and r[metric]]
        boolean = bool(cells) and all(c in ("true", "false") for c in cells)
        values = np.array(
            [
                _number(r[metric], self.path, metric)
                if r.get("status") == "completed"
                else math.nan
                for r in self.rows
            ],
            dtype=float,
        )
        return values, boolean


def _missing(path: Path, column: str, what: str, columns: Sequence[str]) -> str:
    close = difflib.get_close_matches(column, columns, n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(close)}?" if close else ""
    return f"{path}: no column '{column}' for {what}{hint}; columns: {', '.join(columns) or 'none'}"


def read_slice(
    summary_csv: Path | str, axes: Mapping[str, str], at: Sequence[str] = ()
) -> SweepSlice:
    """The rows of a summary.csv chosen by ``at`` (see :func:`select_rows`), read along
    ``axes`` ({option: axis text}, e.g. ``{"--x": "environment.pushes.0.impulse_N_s|norm"}``).

    Raises:
        ConfigError: a missing column (listing the columns), a component or ``|norm`` of a
            key that is not a vector, a vector without them, a bad ``--at``.
    """
    path = Path(summary_csv)
    if path.is_dir():
        path = path / SUMMARY_FILE
    rows = read_summary(path)
    columns = list(rows[0]) if rows else []
    parsed = {option: parse_axis(text, option) for option, text in axes.items()}
    for option, axis in parsed.items():
        if axis.key not in columns:
            raise ConfigError(_missing(path, axis.key, option.lstrip("-"), columns))
    chosen, fixed = select_rows(rows, at, path)
    cols = [_axis_column(chosen, axis, path, option) for option, axis in parsed.items()]
    coords = np.array([c.positions for c in cols], dtype=float).T.reshape(len(chosen), len(cols))
    return SweepSlice(path, chosen, coords, [c.ticks for c in cols], fixed)


def _metric_points(
    summary_csv: Path | str, keys: Mapping[str, str], metric: str, at: Sequence[str] = ()
) -> tuple[FloatArray, FloatArray]:
    """Each chosen row's values of the axes ``keys`` ({role: axis}), shape (rows, len(keys)),
    and its metric, shape (rows,): NaN unless the run completed with a finite value.

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    s = read_slice(summary_csv, {f"--{k}": v for k, v in keys.items()}, at)
    return s.coords, s.metric(metric)[0]


def _grid(coords: FloatArray, values: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    x, y = coords[:, 0], coords[:, 1]
    xs, ys = np.unique(x[np.isfinite(x)]), np.unique(y[np.isfinite(y)])
    sums = np.zeros((ys.size, xs.size))
    counts = np.zeros((ys.size, xs.size))
    for xv, yv, value in zip(x, y, values, strict=True):
        if np.isfinite(xv) and np.isfinite(yv) and math.isfinite(value):
            i, j = int(np.searchsorted(ys, yv)), int(np.searchsorted(xs, xv))
            sums[i, j] += value
            counts[i, j] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        grid = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return xs.astype(float), ys.astype(float), grid


def regime_table(
    summary_csv: Path | str, x_key: str, y_key: str, metric: str, at: Sequence[str] = ()
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A metric on the (x, y) grid of a sweep: the mean over seeds (and any other keys).

    Only completed runs with a finite value count; a cell without any is NaN. Boolean
    metrics (``true``/``false``) count as 1/0, so their mean is a fraction (``survived``:
    the fraction of the seeds that survived).

    Args:
        summary_csv: a summary.csv, or the sweep's output folder.
        x_key, y_key: axes (``neuron.w_s``; ``KEY[i]``, ``KEY|norm`` of a vector; a key of
            texts such as leg names is read as categories 0, 1, ... in study order).
        metric: a metric column.
        at: ``KEY=VALUE`` of the runs to use (:func:`select_rows`).

    Returns:
        ``(xs, ys, grid)``: sorted distinct x values (nx,), y values (ny,), and the
        (ny, nx) array of means.

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    coords, values = _metric_points(summary_csv, {"x": x_key, "y": y_key}, metric, at)
    return _grid(coords, values)


def line_table(
    summary_csv: Path | str, x_key: str, metric: str, at: Sequence[str] = ()
) -> tuple[FloatArray, list[FloatArray]]:
    """A metric along one swept key: every completed run's value at each x (the spread
    over seeds and any other keys).

    Returns:
        ``(xs, values)``: sorted distinct x values (nx,), and for each the finite metric
        values of its completed runs (an empty array where none completed).

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    coords, values = _metric_points(summary_csv, {"x": x_key}, metric, at)
    return _line(coords[:, 0], values)


def _line(x: FloatArray, values: FloatArray) -> tuple[FloatArray, list[FloatArray]]:
    xs = np.unique(x[np.isfinite(x)]).astype(float)
    per_x = [values[(x == xv) & np.isfinite(values)] for xv in xs]
    return xs, per_x


def hopf_line(base: Experiment, x_key: str, y_key: str) -> Callable[[Any], Any] | None:
    """The Hopf line w_y = 4/a + tau_x/tau_b as y(x) for a map with y = ``neuron.w_y``.

    Constant unless x is ``neuron.a``, ``neuron.tau_x_s`` or ``neuron.tau_b_s``; uses the base
    experiment's default neuron parameters (exact for y_b = 0.5). None for other y keys.
    """
    if y_key != "neuron.w_y":
        return None
    from musclerun.neuron import hopf_line_w_y

    params = {k: getattr(base.neuron, k) for k in ("a", "tau_x_s", "tau_b_s")}
    varying = _HOPF_KEYS.get(x_key)

    def line(x: Any) -> Any:
        p = dict(params)
        if varying is not None:
            p[varying] = np.asarray(x, dtype=float)
        else:
            p["a"] = np.full(np.shape(x), params["a"], dtype=float)
        return hopf_line_w_y(p["a"], p["tau_x_s"], p["tau_b_s"])

    return line


# Figure text of a sweep: names a reader understands without the schema at hand.
_METRIC_NAMES = {
    "r_tri": "R_tri, tripod order (1 = ideal tripod)",
    "r_a": "R_A, order of tripod A",
    "r_b": "R_B, order of tripod B",
    "tcs_mean": "TCS, tripod coordination strength",
    "survived": "survived (no flip or collapse over the whole run)",
}
# the event lists of metrics.json, as summary.csv numbers their entries: pushes.0.<field>
_EVENT_NAMES = {"pushes": "push", "damage": "damage", "obstacles": "obstacle"}
_EVENT_COLUMN = re.compile(r"^(?P<group>[a-z_]+)\.(?P<index>\d+)\.(?P<rest>.+)$")
_UNIT_SUFFIXES = (
    ("_body_lengths_per_s", "body lengths/s"),
    ("_deg_per_s", "deg/s"),
    ("_m_per_s", "m/s"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_hz", "Hz"),
    ("_kg", "kg"),
    ("_m", "m"),
    ("_s", "s"),
    ("_N", "N"),
    ("_J", "J"),
)
# the joint whose range caps an amplitude metric: metric name -> joint name of its member
_CAPPED_BY_JOINT = {
    "joint_amplitude_deg": "{}",
    "lift_amplitude_deg": "{}_lift",
    "swing_amplitude_deg": "{}_swing",
}


def metric_label(metric: str) -> str:
    """A metric column as a reader names it: ``joint_amplitude_deg.hinge`` ->
    ``joint amplitude [deg] of hinge (joint_amplitude_deg.hinge)``, ``r_tri`` -> ``R_tri,
    tripod order (1 = ideal tripod)``, ``pushes.0.recovery_time_s`` -> ``recovery time [s]
    of push 0 (pushes.0.recovery_time_s)``."""
    event = _EVENT_COLUMN.match(metric)
    if event is not None and event["group"] in _EVENT_NAMES:
        *within, field = event["rest"].split(".")
        text = metric_label(field).split(" (", 1)[0]
        where = " ".join([*(within or ["of"]), _EVENT_NAMES[event["group"]], event["index"]])
        return f"{text} {where} ({metric})"
    name, _, member = metric.partition(".")
    if name in _METRIC_NAMES:
        text = _METRIC_NAMES[name]
    else:
        for suffix, unit in _UNIT_SUFFIXES:
            if name.endswith(suffix):
                text = f"{name[: -len(suffix)].replace('_', ' ')} [{unit}]"
                break
        else:
            text = name.replace("_", " ")
    if member:
        text += f" of {member}"
    if (name in _METRIC_NAMES and not member) or text == metric:
        return text
    return f"{text} ({metric})"


def _field_description(parts: Sequence[str]) -> str | None:
    """The schema description of the experiment field a dotted key names, or None."""
    import types
    import typing

    from pydantic import BaseModel

    def models_in(annotation: Any) -> list[type[BaseModel]]:
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            return [annotation]
        found: list[type[BaseModel]] = []
        if typing.get_origin(annotation) is not None or isinstance(annotation, types.UnionType):
            for arg in typing.get_args(annotation):
                found += models_in(arg)
        return found

    current: list[type[BaseModel]] = [Experiment]
    description = None
    for part in parts:
        field_info = next((m.model_fields[part] for m in current if part in m.model_fields), None)
        if field_info is None:  # a list index or entry name, or a dict key
            if not current:
                return None
            continue
        description = field_info.description
        current = models_in(field_info.annotation)
    return description


def axis_label(key: str, base: Experiment | None = None) -> str:
    """A swept key as an axis label: the paper's symbol and what it is, from the schema.

    ``neuron.w_s`` -> ``w_s (sensory weight of s_rel)``; ``neuron.tau_b_s`` -> ``tau_b [s]
    (threshold time constant)``; a coupling group's field names the group (by name, also
    when the key gives its index): ``coupling.groups.0.beta`` -> ``beta ipsilateral
    (coupling.groups.0.beta)``. Keys without a description are returned as they are.
    """
    parts = key.split(".")
    if len(parts) == 4 and parts[:2] == ["coupling", "groups"]:
        group = parts[2]
        if group.isdigit() and base is not None and int(group) < len(base.coupling.groups):
            group = base.coupling.groups[int(group)].name
        description = _field_description(parts)
        symbol = description.split(":", 1)[0].strip() if description else parts[3]
        return f"{symbol} {group} ({key})"
    description = _field_description(parts)
    if not description or ":" not in description:
        return key if not description else f"{key} ({description})"
    symbol, text = (v.strip() for v in description.split(":", 1))
    unit = ""
    match = re.search(r"\s*\[([^\]]*)\]\s*$", text)
    if match:
        text = text[: match.start()].strip()
        unit = "" if match.group(1) == "1" else f" [{match.group(1)}]"
    return f"{symbol}{unit} ({text})"


def base_value(base: Experiment, key: str) -> float | None:
    """The base experiment's value of a swept key (a number), or None."""
    if key == "seed":
        return float(base.seed)
    try:
        value = lookup(base.model_dump(mode="json"), key.split("."))
    except (KeyError, TypeError):
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def metric_cap(base: Experiment, metric: str) -> tuple[float, str] | None:
    """The largest value a joint amplitude metric can take and what sets it: half the range
    of its limited joint [deg] (the joint stops there), e.g. ``(45.0, "hinge range -45..45
    deg")``; None for other metrics or unlimited joints."""
    name, _, member = metric.partition(".")
    pattern = _CAPPED_BY_JOINT.get(name)
    if pattern is None or not member:
        return None
    try:
        from musclerun.model_file import load_model
        from musclerun.readouts import joint_range_deg

        model = load_model(Path(base.model))[1]
    except (MusclerunError, OSError, ValueError):
        return None
    limits = joint_range_deg(model, pattern.format(member))
    if limits is None:
        return None
    lo, hi = limits
    return (hi - lo) / 2.0, f"{pattern.format(member)} range {lo:g}..{hi:g} deg"


def _span_text(values: Sequence[float]) -> str:
    """Integers as ``0-4`` when consecutive, else listed (at most 6)."""
    v = sorted({int(x) for x in values})
    if len(v) > 2 and v == list(range(v[0], v[-1] + 1)):
        return f"{v[0]}-{v[-1]}"
    return ", ".join(str(x) for x in v[:6]) + (", ..." if len(v) > 6 else "")


def sweep_caption(
    out_dir: Path,
    base: Experiment | None,
    axes: Sequence[str],
    fixed: Mapping[str, str] | None = None,
    rows: Sequence[Mapping[str, str]] | None = None,
) -> str:
    """What a cell (or point) of a sweep figure averages: seeds, run length, metric window.

    ``axes``: the keys plotted (x, and y for a map); ``fixed``: the ``--at`` keys and values
    (the slice drawn); ``rows``: the runs drawn (default every run of the summary).
    """
    all_rows = read_summary(out_dir / SUMMARY_FILE)
    keys = swept_keys(all_rows)
    rows = all_rows if rows is None else rows
    fixed = dict(fixed or {})
    fixed_keys = {parse_axis(k, "--at").key for k in fixed}
    parts = []
    if fixed:
        parts.append("at " + ", ".join(f"{k} = {v}" for k, v in fixed.items()))
    if "seed" in keys and "seed" not in axes and "seed" not in fixed_keys:
        seeds = sorted({float(r["seed"]) for r in rows if r["seed"]})
        plural = "s" if len(seeds) != 1 else ""
        parts.append(f"mean over {len(seeds)} seed{plural} ({_span_text(seeds)})")
    elif "seed" not in axes and "seed" not in fixed_keys and base is not None:
        parts.append(f"one run (seed {base.seed})")
    others = [
        k
        for k in keys
        if k not in axes and k != "seed" and k not in fixed_keys and len({r[k] for r in rows}) > 1
    ]
    if others:
        parts.append(f"also averaged over {', '.join(others)}")
    if base is not None and "duration_s" not in keys:
        parts.append(f"runs of {base.duration_s:g} s")
    done = next((r for r in rows if r.get("status") == "completed"), None)
    if done is not None:
        try:
            metrics = json.loads((out_dir / done["run_id"] / "metrics.json").read_text())
            w0, w1 = metrics["window_s"]
            parts.append(f"metric over {float(w0):g}-{float(w1):g} s of each run")
        except (OSError, ValueError, KeyError, TypeError):
            pass
    return "; ".join(parts)


def _safe_name(text: str) -> str:
    return UNSAFE_ID_CHARS.sub("_", text)


def axis_text_label(axis: Axis, base: Experiment | None = None) -> str:
    """:func:`axis_label` of an axis with its component or norm: ``environment.pushes.0.
    impulse_N_s[0] (impulse [N s] in world x (forward), ...)``."""
    label = axis_label(axis.key, base)
    if axis.whole:
        return label
    shown = f"{axis.key}[{axis.index}]" if axis.index is not None else f"|{axis.key}|"
    if label.startswith(axis.key):
        return shown + label[len(axis.key) :]
    what = f"component {axis.index}" if axis.index is not None else "magnitude"
    return f"{label}, {what} ({shown})"


def base_position(base: Experiment, axis: Axis, ticks: Sequence[str] | None) -> float | None:
    """Where the base experiment lies on an axis (its value, component, norm or category
    index), or None."""
    if axis.whole and ticks is None:
        return base_value(base, axis.key)
    try:
        value = lookup(base.model_dump(mode="json"), axis.key.split("."))
    except (KeyError, TypeError, IndexError):
        return None
    if ticks is not None:
        return float(ticks.index(str(value))) if str(value) in ticks else None
    vector = _vector(value)
    if vector is None:
        return None
    if axis.norm:
        return math.sqrt(sum(v * v for v in vector))
    return vector[axis.index] if axis.index is not None and axis.index < len(vector) else None


def _stem(metrics: Sequence[str], x: str, y: str | None, fixed: Mapping[str, str]) -> str:
    name = f"regime_{'+'.join(_safe_name(m) for m in metrics)}__{_safe_name(x)}"
    if y is not None:
        name += f"__{_safe_name(y)}"
    for key, value in fixed.items():
        name += f"__at_{_safe_name(key)}={_safe_name(value)}"
    return name


def plot_sweep(
    out_dir: Path | str,
    x_key: str,
    y_key: str | None,
    metric: str | Sequence[str],
    *,
    path: Path | str | None = None,
    formats: Sequence[str] = ("png",),
    hopf: bool = True,
    at: Sequence[str] = (),
) -> list[Path]:
    """Draw the regime map of a finished sweep folder (``musclerun plot-sweep``).

    With ``y_key`` a map: one cell per (x, y), coloured by the metric's mean over seeds, the
    value written in each cell. Without ``y_key`` (one key varied besides the seeds, once
    ``at`` fixed the others) a line: the mean over seeds at each x, the min-max band and
    every run; several metrics are stacked panels over the same x. A true/false metric
    (``survived``) is drawn as the fraction of the runs at each point (its mean). Axes are
    named by the paper's symbols (:func:`axis_label`, :func:`metric_label`); the base
    experiment's point (sweep.yaml) is marked where it lies in the plotted range; the
    caption gives the slice (``at``), the seeds, the run length and the metric window. A
    joint amplitude is capped by the joint's range (:func:`metric_cap`): cells at
    ``plots.CAP_FRACTION`` of the cap or above are hatched, and the colour scale covers the
    cells below it.

    Args:
        out_dir: the folder run_sweep wrote (summary.csv, sweep.yaml).
        x_key, y_key: axes: a swept key, ``KEY[i]`` (component i of a vector such as an
            impulse) or ``KEY|norm`` (its magnitude); a key of texts (leg names) is drawn
            as categories in study order. ``y_key`` None for a line plot.
        metric: a summary.csv column, or several (line plots only).
        path: figure path without suffix; default ``out_dir/regime_<metric>__<x>__<y>``
            (``__<x>`` alone for a line; ``+`` between several metrics; ``__at_<key>=<value>``
            for each ``at``).
        formats: figure formats (one file each).
        hopf: draw the Hopf line where an axis is ``neuron.w_y`` (see :func:`hopf_line`).
        at: ``KEY=VALUE``: draw only the runs with these swept values (:func:`select_rows`),
            e.g. a 1-D slice of a 2-D sweep.

    Returns:
        The written figure files.

    Raises:
        PathError: ``out_dir`` is not a sweep's folder, or ``path`` cannot be written.
        ConfigError: an unknown format, a missing or non-numeric column, a component or
            ``|norm`` of an axis that is not a vector, an ``at`` key that is not swept or a
            value not on it, a line over a sweep that varies another key.
    """
    from musclerun.paths import check_figure_stem, parse_formats

    formats = parse_formats(",".join(formats))
    metrics = _metric_list(metric, y_key)
    out = _sweep_folder(out_dir)
    if path is not None:
        check_figure_stem(path, formats)
    base = expand_base(out / SWEEP_FILE) if (out / SWEEP_FILE).is_file() else None
    axes = {"--x": x_key} if y_key is None else {"--x": x_key, "--y": y_key}
    sl = read_slice(out / SUMMARY_FILE, axes, at)
    x_axis = parse_axis(x_key, "--x")
    target = Path(path) if path is not None else out / _stem(metrics, x_key, y_key, sl.fixed)
    plotted = [x_axis.key] if y_key is None else [x_axis.key, parse_axis(y_key, "--y").key]
    caption = sweep_caption(out, base, plotted, sl.fixed, sl.rows)
    if y_key is None:
        _check_one_key(out, sl, x_axis)
        return _plot_line(sl, x_axis, metrics, base, target, caption, hopf, tuple(formats))
    return _plot_map(sl, (x_key, y_key), metrics[0], base, target, caption, hopf, tuple(formats))


def _metric_list(metric: str | Sequence[str], y_key: str | None) -> list[str]:
    """The metrics to draw as a list; a map (``y_key``) takes one.

    Raises:
        ConfigError: no metric, or several with ``y_key``.
    """
    metrics = [metric] if isinstance(metric, str) else list(metric)
    if not metrics:
        raise ConfigError("--metric: give at least one summary.csv column, e.g. r_tri")
    if y_key is not None and len(metrics) > 1:
        raise ConfigError(
            f"--metric given {len(metrics)} times with --y: a regime map shows one metric; "
            "valid: one --metric with --y, or several without --y (stacked line plots)"
        )
    return metrics


def _sweep_folder(out_dir: Path | str) -> Path:
    """``out_dir`` as a path, once it is a folder (else PathError)."""
    out = Path(out_dir)
    if not out.is_dir():
        what = "no such folder" if not out.exists() else "not a folder"
        raise PathError(f"{out}: {what}; valid: a folder written by musclerun sweep")
    return out


def _plot_line(
    sl: SweepSlice,
    x_axis: Axis,
    metrics: Sequence[str],
    base: Experiment | None,
    target: Path,
    caption: str,
    hopf: bool,
    formats: tuple[str, ...],
) -> list[Path]:
    """The line figure of :func:`plot_sweep` (no ``y_key``): one panel per metric over the
    plotted values of ``x_axis``; returns the written files."""
    # matplotlib lives in musclerun.plots only; imported here, when a figure is asked for
    from musclerun.plots import LinePanel, plot_sweep_lines

    panels = []
    xs: FloatArray = np.unique(sl.coords[:, 0][np.isfinite(sl.coords[:, 0])])
    for m in metrics:
        values, boolean = sl.metric(m)
        _, per_x = _line(sl.coords[:, 0], values)
        panels.append(
            LinePanel(
                per_x,
                metric_label(m),
                fraction=boolean,
                cap=metric_cap(base, m) if base is not None else None,
            )
        )
    bx = base_position(base, x_axis, sl.ticks[0]) if base is not None else None
    hopf_x = _hopf_w_y(base, x_axis) if hopf and base is not None else None
    return plot_sweep_lines(
        xs,
        panels,
        axis_text_label(x_axis, base),
        target,
        ticks=_tick_names(sl.ticks[0], xs),
        marker=_marker(bx, None, xs, None, sl.ticks[0]),
        caption=caption,
        vline=None if hopf_x is None else (hopf_x, "Hopf line (isolated neuron)"),
        formats=formats,
    )


def _hopf_w_y(base: Experiment, x_axis: Axis) -> float | None:
    """The isolated neuron's Hopf line w_y = 4/a + tau_x/tau_b of the base experiment when
    a line runs over ``neuron.w_y`` itself, else None."""
    if not (x_axis.whole and x_axis.key == "neuron.w_y"):
        return None
    from musclerun.neuron import hopf_line_w_y

    n = {k: getattr(base.neuron, k) for k in ("a", "tau_x_s", "tau_b_s")}
    return float(hopf_line_w_y(n["a"], n["tau_x_s"], n["tau_b_s"]))


def _plot_map(
    sl: SweepSlice,
    keys: tuple[str, str],
    metric: str,
    base: Experiment | None,
    target: Path,
    caption: str,
    hopf: bool,
    formats: tuple[str, ...],
) -> list[Path]:
    """The regime map of :func:`plot_sweep` over ``keys`` (the --x and --y texts), coloured
    by ``metric`` (its fraction of runs true for a true/false metric); returns the written
    files."""
    from musclerun.plots import plot_regime_map

    x_key, y_key = keys
    x_axis, y_axis = parse_axis(x_key, "--x"), parse_axis(y_key, "--y")
    values, boolean = sl.metric(metric)
    xs, ys, grid = _grid(sl.coords, values)
    plain = x_axis.whole and y_axis.whole and sl.ticks == [None, None]
    line, extra = _boundaries(base, x_key, y_key) if hopf and plain else (None, None)
    marker = None
    if base is not None:
        marker = _marker(
            base_position(base, x_axis, sl.ticks[0]),
            base_position(base, y_axis, sl.ticks[1]),
            xs,
            ys,
        )
    label = metric_label(metric)
    return plot_regime_map(
        xs,
        ys,
        grid,
        axis_text_label(x_axis, base),
        axis_text_label(y_axis, base),
        f"{label}: fraction of runs true" if boolean else label,
        target,
        hopf_line=line,
        extra_line=extra,
        formats=formats,
        cap=metric_cap(base, metric) if base is not None else None,
        marker=marker,
        caption=caption,
        x_ticks=_tick_names(sl.ticks[0], xs),
        y_ticks=_tick_names(sl.ticks[1], ys),
        limits=(0.0, 1.0) if boolean else None,
    )


def _boundaries(
    base: Experiment | None, x_key: str, y_key: str
) -> tuple[Callable[[Any], Any] | None, tuple[str, Callable[[Any], Any]] | None]:
    """The lines a map over (``x_key``, ``y_key``) shows: the isolated neuron's Hopf line
    (:func:`hopf_line`) and, over ``neuron.w_s``, the embodied estimate w_y + w_s = Hopf
    line, as (y(x) or None, (legend, y(x)) or None)."""
    line = hopf_line(base, x_key, y_key) if base is not None else None
    if line is None or x_key != "neuron.w_s":
        return line, None
    isolated = line
    # the muscle follows its target, so s_rel ~ y and w_s acts like extra self-coupling
    return line, ("embodied estimate: w_y + w_s = Hopf line", lambda x: isolated(x) - x)


def _tick_names(ticks: Sequence[str] | None, positions: FloatArray) -> list[str] | None:
    """The category names at the plotted positions (None for a numeric axis)."""
    if ticks is None:
        return None
    return [ticks[int(p)] for p in positions]


def _marker(
    x: float | None,
    y: float | None,
    xs: FloatArray,
    ys: FloatArray | None,
    names: Sequence[str] | None = None,
) -> Any:
    """The base experiment's point as a ``plots.Marker``, if it lies in the plotted range
    (``ys`` None: a line plot); else None. ``names``: the x categories (a text axis)."""
    from musclerun.plots import Marker

    def inside(v: float | None, values: FloatArray) -> bool:
        return v is not None and values.size > 0 and values[0] <= v <= values[-1]

    if not inside(x, xs) or (ys is not None and not inside(y, ys)):
        return None
    assert x is not None
    shown = names[int(x)] if names is not None else f"{x:g}"
    where = shown if ys is None or y is None else f"{shown}, {y:g}"
    return Marker(x, y, f"base experiment ({where})")


def _check_one_key(out: Path, sl: SweepSlice, x: Axis) -> None:
    """A line needs the runs drawn to vary ``x`` alone (besides seeds); else name the
    others and how to fix them."""
    fixed = {parse_axis(k, "--at").key for k in sl.fixed}
    others = {}
    for key in swept_keys(sl.rows):
        if key in (x.key, "seed") or key in fixed:
            continue
        values = list(dict.fromkeys(r[key] for r in sl.rows))
        if len(values) > 1:
            others[key] = values
    if others:
        key, values = next(iter(others.items()))
        shown = ", ".join(values[:6]) + (", ..." if len(values) > 6 else "")
        raise ConfigError(
            f"{out}: the sweep also varies {', '.join(others)}; fix it with --at "
            f"{key}=VALUE (one of {shown}) for a line, or give --y {key} for a regime map"
        )
