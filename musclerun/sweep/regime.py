"""Regime maps and line plots of a finished sweep folder (``musclerun plot-sweep``)."""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from musclerun.config import (
    Experiment,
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


def regime_table(
    summary_csv: Path | str, x_key: str, y_key: str, metric: str
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A metric on the (x, y) grid of a sweep: the mean over seeds (and any other keys).

    Only completed runs with a finite value count; a cell without any is NaN. Boolean
    metrics (``true``/``false``) count as 1/0, so their mean is a fraction.

    Args:
        summary_csv: a summary.csv, or the sweep's output folder.
        x_key, y_key: override columns (``neuron.w_s``); metric: a metric column.

    Returns:
        ``(xs, ys, grid)``: sorted distinct x values (nx,), y values (ny,), and the
        (ny, nx) array of means.

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    coords, values = _metric_points(summary_csv, {"x": x_key, "y": y_key}, metric)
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


def _metric_points(
    summary_csv: Path | str, keys: Mapping[str, str], metric: str
) -> tuple[FloatArray, FloatArray]:
    """Each row's values of the columns ``keys`` ({role: column}), shape (rows, len(keys)),
    and its metric, shape (rows,): NaN unless the run completed with a finite value.

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    path = Path(summary_csv)
    if path.is_dir():
        path = path / SUMMARY_FILE
    rows = read_summary(path)
    columns = list(rows[0]) if rows else []
    for what, col in (*keys.items(), ("metric", metric)):
        if col not in columns:
            raise ConfigError(
                f"{path}: no column '{col}' for {what}; columns: {', '.join(columns) or 'none'}"
            )
    coords = np.array(
        [[_number(r[col], path, col) for col in keys.values()] for r in rows], dtype=float
    ).reshape(len(rows), len(keys))
    values = np.array(
        [
            _number(r[metric], path, metric) if r.get("status") == "completed" else math.nan
            for r in rows
        ],
        dtype=float,
    )
    return coords, values


def line_table(
    summary_csv: Path | str, x_key: str, metric: str
) -> tuple[FloatArray, list[FloatArray]]:
    """A metric along one swept key: every completed run's value at each x (the spread
    over seeds and any other keys).

    Returns:
        ``(xs, values)``: sorted distinct x values (nx,), and for each the finite metric
        values of its completed runs (an empty array where none completed).

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    coords, values = _metric_points(summary_csv, {"x": x_key}, metric)
    x = coords[:, 0]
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
}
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
    tripod order (1 = ideal tripod)``."""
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
    return text if name in _METRIC_NAMES and not member else f"{text} ({metric})"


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
        import mujoco

        from musclerun.body import load_model

        model = load_model(Path(base.model))[1]
    except (MusclerunError, OSError, ValueError):
        return None
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, pattern.format(member))
    if j < 0 or not model.jnt_limited[j]:
        return None
    lo, hi = (math.degrees(float(v)) for v in model.jnt_range[j])
    return (hi - lo) / 2.0, f"{pattern.format(member)} range {lo:g}..{hi:g} deg"


def _span_text(values: Sequence[float]) -> str:
    """Integers as ``0-4`` when consecutive, else listed (at most 6)."""
    v = sorted({int(x) for x in values})
    if len(v) > 2 and v == list(range(v[0], v[-1] + 1)):
        return f"{v[0]}-{v[-1]}"
    return ", ".join(str(x) for x in v[:6]) + (", ..." if len(v) > 6 else "")


def sweep_caption(out_dir: Path, base: Experiment | None, axes: Sequence[str]) -> str:
    """What a cell (or point) of a sweep figure averages: seeds, run length, metric window.

    ``axes``: the keys plotted (x, and y for a map).
    """
    rows = read_summary(out_dir / SUMMARY_FILE)
    columns = list(rows[0]) if rows else []
    keys = columns[1 : columns.index("status")] if "status" in columns else []
    parts = []
    if "seed" in keys and "seed" not in axes:
        seeds = sorted({float(r["seed"]) for r in rows if r["seed"]})
        plural = "s" if len(seeds) != 1 else ""
        parts.append(f"mean over {len(seeds)} seed{plural} ({_span_text(seeds)})")
    elif "seed" not in axes and base is not None:
        parts.append(f"one run (seed {base.seed})")
    others = [k for k in keys if k not in axes and k != "seed"]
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


def plot_sweep(
    out_dir: Path | str,
    x_key: str,
    y_key: str | None,
    metric: str,
    *,
    path: Path | str | None = None,
    formats: Sequence[str] = ("png",),
    hopf: bool = True,
) -> list[Path]:
    """Draw the regime map of a finished sweep folder (``musclerun plot-sweep``).

    With ``y_key`` a map: one cell per (x, y), coloured by the metric's mean over seeds, the
    value written in each cell. Without ``y_key`` (a sweep of one key besides the seeds) a
    line: the mean over seeds at each x, the min-max band and every run. Axes are named by
    the paper's symbols (:func:`axis_label`, :func:`metric_label`); the base experiment's
    point (sweep.yaml) is marked where it lies in the plotted range; the caption gives the
    seeds, the run length and the metric window. A joint amplitude is capped by the joint's
    range (:func:`metric_cap`): cells at ``plots.CAP_FRACTION`` of the cap or above are
    hatched, and the colour scale covers the cells below it.

    Args:
        out_dir: the folder run_sweep wrote (summary.csv, sweep.yaml).
        x_key, y_key, metric: columns of summary.csv (see :func:`regime_table`); ``y_key``
            None for a line plot.
        path: figure path without suffix; default ``out_dir/regime_<metric>__<x>__<y>``
            (``__<x>`` alone for a line).
        formats: figure formats (one file each).
        hopf: draw the Hopf line where an axis is ``neuron.w_y`` (see :func:`hopf_line`).

    Returns:
        The written figure files.

    Raises:
        PathError: ``out_dir`` is not a sweep's folder, or ``path`` cannot be written.
        ConfigError: an unknown format, a missing or non-numeric column.
    """
    from musclerun.paths import check_figure_stem, parse_formats

    formats = parse_formats(",".join(formats))
    out = Path(out_dir)
    if not out.is_dir():
        what = "no such folder" if not out.exists() else "not a folder"
        raise PathError(f"{out}: {what}; valid: a folder written by musclerun sweep")
    if path is not None:
        check_figure_stem(path, formats)
    base = expand_base(out / SWEEP_FILE) if (out / SWEEP_FILE).is_file() else None
    suffix = "" if y_key is None else f"__{_safe_name(y_key)}"
    target = (
        Path(path)
        if path is not None
        else out / f"regime_{_safe_name(metric)}__{_safe_name(x_key)}{suffix}"
    )
    cap = metric_cap(base, metric) if base is not None else None
    caption = sweep_caption(out, base, [x_key] if y_key is None else [x_key, y_key])
    # matplotlib lives in musclerun.plots only; imported here, when a figure is asked for
    from musclerun.plots import plot_regime_map, plot_sweep_line

    if y_key is None:
        _check_one_key(out, x_key)
        xs, per_x = line_table(out / SUMMARY_FILE, x_key, metric)
        bx = base_value(base, x_key) if base is not None else None
        hopf_x = None
        if hopf and base is not None and x_key == "neuron.w_y":
            from musclerun.neuron import hopf_line_w_y

            n = base.neuron
            hopf_x = float(hopf_line_w_y(n.a, n.tau_x_s, n.tau_b_s))
        return plot_sweep_line(
            xs,
            per_x,
            axis_label(x_key, base),
            metric_label(metric),
            target,
            marker=_marker(bx, None, xs, None),
            cap=cap,
            caption=caption,
            vline=None if hopf_x is None else (hopf_x, "Hopf line (isolated neuron)"),
            formats=tuple(formats),
        )
    xs, ys, grid = regime_table(out / SUMMARY_FILE, x_key, y_key, metric)
    line = hopf_line(base, x_key, y_key) if hopf and base is not None else None
    extra = None
    if line is not None and x_key == "neuron.w_s":
        isolated = line
        # the muscle follows its target, so s_rel ~ y and w_s acts like extra self-coupling
        extra = ("embodied estimate: w_y + w_s = Hopf line", lambda x: isolated(x) - x)
    marker = None
    if base is not None:
        marker = _marker(base_value(base, x_key), base_value(base, y_key), xs, ys)
    return plot_regime_map(
        xs,
        ys,
        grid,
        axis_label(x_key, base),
        axis_label(y_key, base),
        metric_label(metric),
        target,
        hopf_line=line,
        extra_line=extra,
        formats=tuple(formats),
        cap=cap,
        marker=marker,
        caption=caption,
    )


def _marker(x: float | None, y: float | None, xs: FloatArray, ys: FloatArray | None) -> Any:
    """The base experiment's point as a ``plots.Marker``, if it lies in the plotted range
    (``ys`` None: a line plot); else None."""
    from musclerun.plots import Marker

    def inside(v: float | None, values: FloatArray) -> bool:
        return v is not None and values.size > 0 and values[0] <= v <= values[-1]

    if not inside(x, xs) or (ys is not None and not inside(y, ys)):
        return None
    assert x is not None
    where = f"{x:g}" if ys is None or y is None else f"{x:g}, {y:g}"
    return Marker(x, y, f"base experiment ({where})")


def _check_one_key(out: Path, x_key: str) -> None:
    """A line plot needs a sweep of ``x_key`` alone (besides seeds); else name the others."""
    rows = read_summary(out / SUMMARY_FILE)
    columns = list(rows[0]) if rows else []
    keys = columns[1 : columns.index("status")] if "status" in columns else []
    others = [k for k in keys if k not in (x_key, "seed")]
    if others:
        raise ConfigError(
            f"{out}: the sweep also varies {', '.join(others)}; give --y (one of them) for a "
            "regime map, or plot a sweep of one key"
        )
