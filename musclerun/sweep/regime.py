"""Regime maps and line plots of a finished sweep folder (``musclerun plot-sweep``).

:func:`plot_sweep` reads the folder (:mod:`.sweep_table`), the axes and the ``--at`` slice
(:mod:`.axes`, :mod:`.slices`), the metric on the grid or along the line (:mod:`.tables`),
the Hopf and embodied lines and the amplitude cap (:mod:`.lines`) and the figure text
(:mod:`.labels`), and hands them to ``musclerun.plots`` (matplotlib lives there). The
names of those modules are re-exported here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from musclerun.config import Experiment
from musclerun.errors import ConfigError, PathError
from musclerun.runid import UNSAFE_ID_CHARS
from musclerun.sweep.axes import (
    AXIS_FORMS,
    Axis,
    FloatArray,
    base_position,
    base_value,
    parse_axis,
)
from musclerun.sweep.labels import axis_label, axis_text_label, metric_label, sweep_caption
from musclerun.sweep.layout import SUMMARY_FILE, SWEEP_FILE
from musclerun.sweep.lines import hopf_line, hopf_w_y, map_lines, metric_cap
from musclerun.sweep.slices import SweepSlice, read_slice, select_rows
from musclerun.sweep.study import expand_base
from musclerun.sweep.sweep_table import read_summary, swept_keys
from musclerun.sweep.tables import grid_means, line_table, line_values, regime_table

__all__ = [
    "AXIS_FORMS",
    "Axis",
    "FloatArray",
    "SweepSlice",
    "axis_label",
    "axis_text_label",
    "base_position",
    "base_value",
    "hopf_line",
    "line_table",
    "metric_cap",
    "metric_label",
    "plot_sweep",
    "read_slice",
    "read_summary",
    "regime_table",
    "select_rows",
    "swept_keys",
    "sweep_caption",
]


def _safe_name(text: str) -> str:
    return UNSAFE_ID_CHARS.sub("_", text)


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
        _, per_x = line_values(sl.coords[:, 0], values)
        panels.append(
            LinePanel(
                per_x,
                metric_label(m),
                fraction=boolean,
                cap=metric_cap(base, m) if base is not None else None,
            )
        )
    bx = base_position(base, x_axis, sl.ticks[0]) if base is not None else None
    hopf_x = hopf_w_y(base, x_axis) if hopf and base is not None else None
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
    xs, ys, grid = grid_means(sl.coords, values)
    plain = x_axis.whole and y_axis.whole and sl.ticks == [None, None]
    line, extra = map_lines(base, x_key, y_key) if hopf and plain else (None, None)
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
