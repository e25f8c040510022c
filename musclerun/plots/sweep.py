"""Figures of a sweep: the regime map of two swept keys (one cell per point, coloured by
a metric) and the lines of metrics along one key (mean, band and every run per point).

Both write ``<stem>.<fmt>`` for each of ``formats`` and return the written paths; the data
come from ``musclerun.sweep`` (``musclerun plot-sweep``).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from musclerun.plots.figure import BoolArray, FloatArray, legend_below, new_figure, save

CAP_FRACTION = 0.99  # regime-map cells at this fraction of the metric's cap or above: "at the cap"
CAP_COLOUR = "#eeeeee"
MAX_TICKS = 12  # at most this many tick labels on a regime map's axis
CAP_HATCH_COLOUR = "0.7"


def _cell_edges(centres: FloatArray) -> FloatArray:
    """Edges of cells centred on sorted values (midpoints; the ends mirrored), shape (n + 1,)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        half = 0.5 * abs(c[0]) if c[0] != 0 else 0.5
        return np.array([c[0] - half, c[0] + half])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate(([c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]))


@dataclass(frozen=True)
class Marker:
    """A point to mark on a sweep figure: (x, y) (y None on a line plot) and its legend."""

    x: float
    y: float | None
    label: str


def _cell_text(value: float, largest: float) -> str:
    """A cell's value: 3 significant digits, but no more decimals than the map's largest
    magnitude ``largest`` needs for 3 (so 44.8 beside 0.1, not 0.00819); "-" without one."""
    if not math.isfinite(value):
        return "-"
    decimals = max(0, 2 - math.floor(math.log10(largest))) if largest > 0 else 2
    if value != 0:
        decimals = min(decimals, max(0, 2 - math.floor(math.log10(abs(value)))))
    text = f"{value:.{decimals}f}"
    return "0" if float(text) == 0 else text


def _luminance(rgba: Any) -> float:
    """Relative luminance of an RGB(A) colour with components in [0, 1]."""
    r, g, b = (float(c) for c in np.asarray(rgba, dtype=float).ravel()[:3])
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def _index_map(values: FloatArray) -> Callable[[Any], Any]:
    """Swept value -> position on an axis of equal cells (value i at i): piecewise linear
    between the values, extended linearly beyond the first and the last."""
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return lambda u: np.asarray(u, dtype=float) - v[0]
    first, last = 1.0 / (v[1] - v[0]), 1.0 / (v[-1] - v[-2])
    idx = np.arange(v.size, dtype=float)

    def position(u: Any) -> Any:
        a = np.asarray(u, dtype=float)
        inner = np.interp(a, v, idx)
        below = (a - v[0]) * first
        above = (v.size - 1) + (a - v[-1]) * last
        return np.where(a < v[0], below, np.where(a > v[-1], above, inner))

    return position


def _wrap_label(label: str, width: int) -> str:
    """A long axis label broken before its parenthesis: ``beta contralateral`` over
    ``(coupling.groups.contralateral.beta)``."""
    if len(label) <= width or " (" not in label:
        return label
    head, tail = label.split(" (", 1)
    return f"{head}\n({tail}"


def _mark_point(
    ax: Axes, marker: Marker, x: FloatArray, y: FloatArray, xe: FloatArray, ye: FloatArray
) -> Any:
    """Mark ``marker`` on a map: the cell's outline when it is a grid point (its value stays
    readable), else a star at its coordinates; returns the legend handle."""
    assert marker.y is not None
    i = np.flatnonzero(np.isclose(y, marker.y, rtol=1e-9, atol=1e-12))
    j = np.flatnonzero(np.isclose(x, marker.x, rtol=1e-9, atol=1e-12))
    if i.size and j.size:
        i0, j0 = int(i[0]), int(j[0])
        for colour, lw in (("black", 4.0), ("white", 1.8)):
            ax.add_patch(
                Rectangle(
                    (xe[j0], ye[i0]),
                    xe[j0 + 1] - xe[j0],
                    ye[i0 + 1] - ye[i0],
                    fill=False,
                    edgecolor=colour,
                    linewidth=lw,
                    zorder=4,
                )
            )
        return Patch(facecolor="none", edgecolor="black", linewidth=2.0, label=marker.label)
    (star,) = ax.plot(
        marker.x, marker.y, marker="*", ms=16, color="white", mec="black", mew=1.2, ls="none",
        label=marker.label, zorder=5,
    )  # fmt: skip
    return star


@dataclass(frozen=True)
class _MapCells:
    """The cells of a regime map: one of equal size per swept value, also for uneven grids
    such as 0, 0.1, 0.33; the axes run over the value's index (value i at position i) and
    lines and the marker are mapped onto it with ``fx`` / ``fy``.

    Attributes:
        vx, vy: the swept values, shape (nx,) and (ny,).
        x, y: the cell centres on the axes (0, 1, ...), shape (nx,) and (ny,).
        xe, ye: the cell edges on the axes, shape (nx + 1,) and (ny + 1,).
        fx, fy: swept value -> position on the axis (:func:`_index_map`).
    """

    vx: FloatArray
    vy: FloatArray
    x: FloatArray
    y: FloatArray
    xe: FloatArray
    ye: FloatArray
    fx: Callable[[Any], Any]
    fy: Callable[[Any], Any]


def _map_cells(
    xs: npt.ArrayLike, ys: npt.ArrayLike, grid: npt.ArrayLike
) -> tuple[_MapCells, FloatArray]:
    """The cells of a map of ``grid`` over (``xs``, ``ys``) and the grid as floats, shape
    (ny, nx); raises ValueError for empty axes or a grid of another shape."""
    vx = np.asarray(xs, dtype=float)
    vy = np.asarray(ys, dtype=float)
    z = np.asarray(grid, dtype=float)
    if vx.ndim != 1 or vy.ndim != 1 or vx.size == 0 or vy.size == 0:
        raise ValueError(f"xs and ys must be non-empty 1-D arrays, got {vx.shape} and {vy.shape}")
    if z.shape != (vy.size, vx.size):
        raise ValueError(f"grid must have shape (ny, nx) = {(vy.size, vx.size)}, got {z.shape}")
    x, y = np.arange(vx.size, dtype=float), np.arange(vy.size, dtype=float)
    cells = _MapCells(vx, vy, x, y, _cell_edges(x), _cell_edges(y), _index_map(vx), _index_map(vy))
    return cells, z


def _cap_mask(z: FloatArray, cap: tuple[float, str] | None) -> BoolArray:
    """Cells at ``CAP_FRACTION`` of the cap or above, shape (ny, nx) (none without a cap)."""
    if cap is None:
        return np.zeros(z.shape, bool)
    return np.isfinite(z) & (z >= CAP_FRACTION * cap[0])


def _colour_range(coloured: FloatArray, limits: tuple[float, float] | None) -> tuple[float, float]:
    """The colour scale's (min, max): ``limits``, else the range of the finite cells of
    ``coloured`` ((0, 1) without one), widened to 1 around a single value."""
    finite = coloured[np.isfinite(coloured)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if limits is not None:
        vmin, vmax = limits
    if vmax <= vmin:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    return vmin, vmax


def _hatch_capped(
    ax: Axes, cells: _MapCells, at_cap: BoolArray, cap: tuple[float, str]
) -> list[Any]:
    """Hatch the cells at the cap light grey; returns their legend handle ([] if none)."""
    if not np.any(at_cap):
        return []
    xe, ye = cells.xe, cells.ye
    for i, j in zip(*np.nonzero(at_cap), strict=True):
        ax.add_patch(
            Rectangle(
                (xe[j], ye[i]),
                xe[j + 1] - xe[j],
                ye[i + 1] - ye[i],
                facecolor=CAP_COLOUR,
                edgecolor=CAP_HATCH_COLOUR,
                hatch="///",
                linewidth=0.0,
            )
        )
    label = f"at the cap (>= {CAP_FRACTION:.0%} of {cap[0]:.3g}, {cap[1]})"
    return [Patch(facecolor=CAP_COLOUR, edgecolor=CAP_HATCH_COLOUR, hatch="///", label=label)]


def _write_cell_values(
    ax: Axes, cells: _MapCells, z: FloatArray, at_cap: BoolArray, colour_of: Callable[[Any], Any]
) -> None:
    """Each cell's value at its centre (:func:`_cell_text`): white on dark cells, black on
    light, capped and empty ones; ``colour_of`` maps a value to its cell's RGBA colour."""
    size = 7 if max(cells.x.size, cells.y.size) > 8 else 8
    largest = float(np.nanmax(np.abs(z))) if np.any(np.isfinite(z)) else 0.0
    for i in range(cells.y.size):
        for j in range(cells.x.size):
            v = z[i, j]
            if at_cap[i, j] or not math.isfinite(v):
                colour = "black"
            else:
                colour = "white" if _luminance(colour_of(v)) < 0.5 else "black"
            cx, cy = cells.x[j], cells.y[i]  # the cell's centre, where its tick is
            ax.text(
                cx,
                cy,
                _cell_text(v, largest),
                ha="center",
                va="center",
                fontsize=size,
                color=colour,
            )


def _boundary_lines(
    ax: Axes,
    cells: _MapCells,
    hopf_line: Callable[[FloatArray], Any] | None,
    extra_line: tuple[str, Callable[[FloatArray], Any]] | None,
) -> list[Any]:
    """The Hopf line y(x) dashed and the extra (label, y(x)) dotted, over the whole x range
    (400 points, mapped onto the cells); returns their legend handles."""
    handles: list[Any] = []
    vxe = _cell_edges(cells.vx)
    xx = np.linspace(vxe[0], vxe[-1], 400)
    fx, fy = cells.fx, cells.fy
    if hopf_line is not None:
        yy = np.broadcast_to(np.asarray(hopf_line(xx), dtype=float), xx.shape)
        handles += ax.plot(
            fx(xx), fy(yy), color="#d62728", lw=2.0, ls="--", label="Hopf line (isolated neuron)"
        )
    if extra_line is not None:
        label, fn = extra_line
        yy = np.broadcast_to(np.asarray(fn(xx), dtype=float), xx.shape)
        handles += ax.plot(fx(xx), fy(yy), color="#d62728", lw=1.6, ls=":", label=label)
    return handles


def _label_map_axes(
    ax: Axes,
    cells: _MapCells,
    x_label: str,
    y_label: str,
    x_ticks: Sequence[str] | None,
    y_ticks: Sequence[str] | None,
) -> None:
    """Ticks at the cell centres named by the swept values (or ``x_ticks`` / ``y_ticks``),
    at most ``MAX_TICKS`` per axis; the limits at the outer cell edges; the axis labels."""
    vx, vy = cells.vx, cells.vy
    kx, ky = math.ceil(vx.size / MAX_TICKS), math.ceil(vy.size / MAX_TICKS)
    x_names = list(x_ticks) if x_ticks is not None else [f"{v:g}" for v in vx]
    y_names = list(y_ticks) if y_ticks is not None else [f"{v:g}" for v in vy]
    ax.set_xticks(cells.x[::kx], x_names[::kx])
    ax.set_yticks(cells.y[::ky], y_names[::ky])
    ax.set_xlim(cells.xe[0], cells.xe[-1])
    ax.set_ylim(cells.ye[0], cells.ye[-1])
    ax.set_xlabel(_wrap_label(x_label, 70))
    ax.set_ylabel(_wrap_label(y_label, 40))


def _map_title_and_caption(
    fig: Figure, ax: Axes, z: FloatArray, metric: str, caption: str, hatched: bool
) -> None:
    """The title (the metric and how many cells have no completed run) and the caption
    under the figure (``caption``; a line on the hatched cells when ``hatched``)."""
    n_missing = int(np.sum(~np.isfinite(z)))
    note = f" ({n_missing} cell(s) without a completed run)" if n_missing else ""
    ax.set_title(f"{metric}{note}", fontsize=10)
    lines = [f"each cell: {caption}"] if caption else []
    if hatched:
        lines.append("hatched cells are at the cap; the colour scale spans the cells below it")
    if lines:
        fig.supxlabel("\n".join(lines), fontsize=8, color="0.3")


def plot_regime_map(
    xs: npt.ArrayLike,
    ys: npt.ArrayLike,
    grid: npt.ArrayLike,
    x_label: str,
    y_label: str,
    metric: str,
    path: Path | str,
    hopf_line: Callable[[FloatArray], Any] | None = None,
    extra_line: tuple[str, Callable[[FloatArray], Any]] | None = None,
    formats: Sequence[str] = ("png",),
    *,
    cap: tuple[float, str] | None = None,
    marker: Marker | None = None,
    caption: str = "",
    annotate: bool = True,
    x_ticks: Sequence[str] | None = None,
    y_ticks: Sequence[str] | None = None,
    limits: tuple[float, float] | None = None,
) -> list[Path]:
    """Regime map of a two-parameter sweep: one cell per (x, y) point, coloured by a metric.

    Each cell carries its value (3 significant digits; white on dark cells, black on light).
    With ``cap`` (the largest value the metric can take, e.g. a joint amplitude at the
    joint's range), cells at ``CAP_FRACTION * cap`` or above are hatched light grey ("at
    the cap") and the colour scale spans the other cells, so the structure below the cap is
    not washed out in one colour; the legend says so.

    The colour bar is labelled with ``metric`` up to its first " (" (the title has all).

    Args:
        xs: swept x values, sorted, shape (nx,); ys: swept y values, sorted, shape (ny,).
        grid: the metric per cell, shape (ny, nx) (e.g. the mean over seeds from
            ``musclerun.sweep.regime_table``); NaN cells (no completed run) are grey.
        x_label, y_label: axis labels (e.g. ``w_s (sensory weight of s_rel)``).
        metric: the title and colour-bar label (e.g. ``joint amplitude [deg] of hinge``).
        path: output path stem; writes ``<stem>.<fmt>`` for each format.
        hopf_line: optional y(x) drawn on top as a dashed line, e.g. the Hopf line
            ``w_y = 4/a + tau_x/tau_b`` of the isolated neuron; takes an array of x values.
        extra_line: optional (legend label, y(x)) drawn dotted, e.g. an estimate of the
            boundary with the body in the loop.
        formats: any of ``"png"``, ``"svg"``, ``"pdf"``.
        cap: (the metric's ceiling, what sets it, e.g. ``"joint range +-45 deg"``), or None.
        marker: a point to mark, e.g. the base experiment's values: its cell outlined when
            it is a grid point, else a white star.
        caption: text under the figure (seeds, run length, metric window).
        annotate: write each cell's value in it.
        x_ticks, y_ticks: names of the swept values (a categorical axis, e.g. leg names;
            ``xs``/``ys`` are then their positions 0, 1, ...), or None.
        limits: the colour scale's (min, max), e.g. (0, 1) for a fraction; default the
            range of the cells below the cap.

    Returns:
        The written files.
    """
    cells, z = _map_cells(xs, ys, grid)
    fig = new_figure()
    ax = fig.add_subplot()
    ax.set_facecolor("0.8")  # cells without a value
    at_cap = _cap_mask(z, cap)
    coloured = np.where(at_cap, np.nan, z)
    vmin, vmax = _colour_range(coloured, limits)
    cmap = colormaps["viridis"]
    mesh = ax.pcolormesh(
        cells.xe,
        cells.ye,
        np.ma.masked_invalid(coloured),
        cmap=cmap,
        shading="flat",
        vmin=vmin,
        vmax=vmax,
    )
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label(metric.split(" (", 1)[0], fontsize=9)
    handles: list[Any] = _hatch_capped(ax, cells, at_cap, cap) if cap is not None else []
    if annotate:
        norm = mesh.norm
        _write_cell_values(ax, cells, z, at_cap, lambda v: cmap(norm(v)))
    handles += _boundary_lines(ax, cells, hopf_line, extra_line)
    if marker is not None and marker.y is not None:
        at = Marker(float(cells.fx(marker.x)), float(cells.fy(marker.y)), marker.label)
        handles.append(_mark_point(ax, at, cells.x, cells.y, cells.xe, cells.ye))
    legend_below(ax, handles)
    _label_map_axes(ax, cells, x_label, y_label, x_ticks, y_ticks)
    _map_title_and_caption(fig, ax, z, metric, caption, hatched=bool(np.any(at_cap)))
    return save(fig, Path(path), formats)


@dataclass(frozen=True)
class LinePanel:
    """One metric of a sweep line figure.

    Attributes:
        values: for each x the metric of its completed runs (any number, maybe none).
        label: the metric as a reader names it (the y axis shows it up to its first " (").
        fraction: the values are 1/0 (true/false): drawn as the fraction of the runs at
            each x [%], with k/n written at each point, instead of mean and spread.
        cap: (the metric's ceiling, what sets it), drawn as a grey line, or None.
    """

    values: Sequence[npt.ArrayLike]
    label: str
    fraction: bool = False
    cap: tuple[float, str] | None = None


def _short_label(text: str, width: int = 24) -> str:
    """A y-axis label broken into lines of at most ``width`` characters."""
    return "\n".join(textwrap.wrap(text, width)) or text


def _draw_line_panel(ax: Axes, x: FloatArray, panel: LinePanel) -> int:
    """One panel of :func:`plot_sweep_lines`; returns how many x have no completed run."""
    runs = [np.asarray(v, dtype=float).ravel() for v in panel.values]
    if len(runs) != x.size:
        raise ValueError(f"{panel.label}: {len(runs)} value lists for {x.size} x values")
    n = np.array([r.size for r in runs])
    mean = np.array([r.mean() if r.size else np.nan for r in runs])
    if panel.fraction:
        ax.plot(x, 100 * mean, "-s", color="#d62728", lw=1.8, ms=5, label="fraction of runs")
        for xv, r, m in zip(x, runs, mean, strict=True):
            if r.size:
                ax.annotate(
                    f"{int(round(r.sum()))}/{r.size}",
                    (xv, 100 * m),
                    textcoords="offset points",
                    xytext=(0, 6 if m < 0.85 else -13),
                    ha="center",
                    fontsize=7,
                    color="0.3",
                )
        ax.set_ylim(-5, 105)
        ax.set_ylabel(_short_label(f"{panel.label.split(' (', 1)[0]} [% of runs]"), fontsize=8)
    else:
        lo = np.array([r.min() if r.size else np.nan for r in runs])
        hi = np.array([r.max() if r.size else np.nan for r in runs])
        most = int(n.max()) if n.size else 0
        if most > 1:
            ax.fill_between(x, lo, hi, color="#1f77b4", alpha=0.2, lw=0, label="min-max over runs")
            px = np.concatenate([np.full(r.size, xv) for r, xv in zip(runs, x, strict=True)])
            ax.plot(px, np.concatenate(runs), "o", ms=3, color="0.35", alpha=0.7, label="each run")
        label = "mean" if most > 1 else "value"
        ax.plot(x, mean, "-o", color="#1f77b4", lw=1.8, ms=5, label=label)
        ax.set_ylabel(_short_label(panel.label.split(" (", 1)[0]), fontsize=8)
    if panel.cap is not None:
        cap = panel.cap
        ax.axhline(cap[0], color="0.5", lw=1.0, ls="-.", label=f"cap {cap[0]:.3g} ({cap[1]})")
    ax.grid(alpha=0.3)
    return int(np.sum(n == 0))


def plot_sweep_lines(
    xs: npt.ArrayLike,
    panels: Sequence[LinePanel],
    x_label: str,
    path: Path | str,
    *,
    ticks: Sequence[str] | None = None,
    marker: Marker | None = None,
    caption: str = "",
    vline: tuple[float, str] | None = None,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Metrics along one swept key, one panel each over a shared x: the mean over seeds,
    the min-max band and every run; a true/false metric as the fraction of its runs.

    Args:
        xs: swept values (or category positions 0, 1, ...), sorted, shape (nx,).
        panels: the metrics, top to bottom (:class:`LinePanel`).
        x_label: the x axis label.
        path: output path stem; writes ``<stem>.<fmt>`` for each format.
        ticks: names of the x values (a categorical axis, e.g. leg names), or None.
        marker: the base experiment's x (a vertical dotted line), or None.
        caption: text under the figure (seeds, run length, metric window).
        vline: (x, label) drawn dashed, e.g. the Hopf line of the isolated neuron.
        formats: any of ``"png"``, ``"svg"``, ``"pdf"``.

    Returns:
        The written files.
    """
    x = np.asarray(xs, dtype=float)
    if x.ndim != 1 or x.size == 0 or not panels:
        raise ValueError(f"xs must be a non-empty 1-D array and panels non-empty, got {x.shape}")
    fig = new_figure()  # one size for every figure: the panels share it (fractions smaller)
    ratios = [1.4 if p.fraction else 3.0 for p in panels]
    axes = fig.subplots(
        len(panels), 1, sharex=True, squeeze=False, gridspec_kw={"height_ratios": ratios}
    )[:, 0]
    missing = 0
    for k, (ax, panel) in enumerate(zip(axes, panels, strict=True)):
        missing = max(missing, _draw_line_panel(ax, x, panel))
        _mark_x_lines(ax, vline, marker, legend=k == 0)
        ax.legend(loc="best", fontsize=8)
    _label_line_x_axis(axes[-1], x, x_label, ticks)
    title = _sweep_lines_title(panels, x_label, missing)
    axes[0].set_title("\n".join(textwrap.wrap(title, 90)), fontsize=10)
    if caption:
        text = "\n".join(textwrap.wrap(f"each point: {caption}", 125))
        fig.supxlabel(text, fontsize=8, color="0.3")
    return save(fig, Path(path), formats)


def _mark_x_lines(
    ax: Axes, vline: tuple[float, str] | None, marker: Marker | None, legend: bool
) -> None:
    """The lines across a panel at fixed x: ``vline`` (x, label) dashed and the marker's x
    dotted; labelled (for the legend) when ``legend``, i.e. in the first panel only."""
    if vline is not None:
        ax.axvline(vline[0], color="#d62728", lw=1.6, ls="--", label=vline[1] if legend else None)
    if marker is not None:
        label = marker.label if legend else None
        ax.axvline(marker.x, color="black", lw=1.2, ls=":", label=label)


def _label_line_x_axis(ax: Axes, x: FloatArray, x_label: str, ticks: Sequence[str] | None) -> None:
    """The shared x axis of a line figure, on its bottom panel: category names at 0, 1, ...
    (``ticks``), else every value as a tick when there are at most 12; the label."""
    if ticks is not None:
        ax.set_xticks(x, list(ticks))
        ax.set_xlim(x[0] - 0.5, x[-1] + 0.5)
    elif x.size <= 12:
        ax.set_xticks(x, [f"{v:g}" for v in x])
    ax.set_xlabel(_wrap_label(x_label, 90))


def _sweep_lines_title(panels: Sequence[LinePanel], x_label: str, missing: int) -> str:
    """``<metric> over <x>``, or the metrics' short names over the key's short name, with
    how many points have no completed run (``missing``)."""
    note = f" ({missing} point(s) without a completed run)" if missing else ""
    if len(panels) == 1:
        return f"{panels[0].label} over {x_label}{note}"
    names = ", ".join(p.label.split(" (", 1)[0] for p in panels)
    return f"{names} over {x_label.split(' (', 1)[0]}{note}"


def plot_sweep_line(
    xs: npt.ArrayLike,
    values: Sequence[npt.ArrayLike],
    x_label: str,
    metric: str,
    path: Path | str,
    *,
    marker: Marker | None = None,
    cap: tuple[float, str] | None = None,
    caption: str = "",
    vline: tuple[float, str] | None = None,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """A metric along one swept key: the mean over seeds, the min-max band, every run
    (:func:`plot_sweep_lines` with one panel).

    Args:
        xs: swept values, sorted, shape (nx,).
        values: for each x the metric of its completed runs (any number, maybe none).
        x_label, metric: axis labels (the y axis shows ``metric`` up to its first " (",
            the title all of it).
        path: output path stem; writes ``<stem>.<fmt>`` for each format.
        marker: the base experiment's x (a vertical dotted line), or None.
        cap: (the metric's ceiling, what sets it), drawn as a grey line (e.g. a joint
            amplitude at the joint's range), or None.
        caption: text under the figure (seeds, run length, metric window).
        vline: (x, label) drawn dashed, e.g. the Hopf line of the isolated neuron.
        formats: any of ``"png"``, ``"svg"``, ``"pdf"``.

    Returns:
        The written files.
    """
    x = np.asarray(xs, dtype=float)
    if x.ndim != 1 or x.size == 0 or len(values) != x.size:
        raise ValueError(
            f"xs must be a non-empty 1-D array with one value list each, got {x.shape}"
        )
    return plot_sweep_lines(
        x,
        [LinePanel(values, metric, cap=cap)],
        x_label,
        path,
        marker=marker,
        caption=caption,
        vline=vline,
        formats=formats,
    )
