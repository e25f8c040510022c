"""A metric over the plotted axes of a sweep: the mean on the (x, y) grid of a regime map
(:func:`regime_table`) and every run's value at each x of a line (:func:`line_table`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from musclerun.sweep.axes import FloatArray
from musclerun.sweep.slices import read_slice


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


def grid_means(coords: FloatArray, values: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The mean of ``values`` (rows,) in each (x, y) cell of ``coords`` (rows, 2): sorted
    distinct xs (nx,), ys (ny,) and the (ny, nx) means, NaN where no finite value fell."""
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
    return grid_means(coords, values)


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
    return line_values(coords[:, 0], values)


def line_values(x: FloatArray, values: FloatArray) -> tuple[FloatArray, list[FloatArray]]:
    """The finite ``values`` (rows,) at each sorted distinct finite ``x`` (rows,)."""
    xs = np.unique(x[np.isfinite(x)]).astype(float)
    per_x = [values[(x == xv) & np.isfinite(values)] for xv in xs]
    return xs, per_x
