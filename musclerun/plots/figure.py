"""What every figure shares: its size, the colours, saving, the time span shown and the
marks of a run's events.

All figures are ``FIGSIZE_IN = (8, 4.5)`` inches at ``DPI = 120``, i.e. 960 x 540 pixels,
saved without tight cropping so that every PNG has exactly that size. Figures are built
with the object-oriented :class:`matplotlib.figure.Figure` and rendered by the Agg canvas
(``FigureCanvasAgg``): non-interactive, no pyplot state, nothing to close and no global
backend switch for a program that imports this package.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from musclerun import gait

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

FIGSIZE_IN: tuple[float, float] = (8.0, 4.5)
DPI = 120
DEFAULT_SPAN_S = 6.0  # time-series figures show the last few seconds of the window
EVENT_MARGIN_S = 2.0  # ... or, with events in the window, from this long before the first
EVENT_COLOUR = "#9467bd"
FORMATS: tuple[str, ...] = ("png", "svg", "pdf")

TAB10 = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)  # fmt: skip
LEG_COLOURS: dict[str, str] = dict(zip(gait.LEGS, TAB10, strict=False))


@dataclass(frozen=True)
class EventMark:
    """An event to mark on a figure over time: its start and end [s] (equal for an
    instant) and its label (``push``, ``amputate R2``)."""

    time_s: float
    end_s: float
    label: str


def leg_colour(name: str, i: int) -> str:
    """The colour of leg (or muscle, joint) ``name``, the ``i``-th drawn: its
    ``LEG_COLOURS`` entry, else the ``i``-th of ``TAB10``."""
    return LEG_COLOURS.get(name, TAB10[i % len(TAB10)])


def panel_grid(n: int) -> tuple[int, int]:
    """(rows, columns) of a panel grid for n legs: one row up to three, else two rows (the
    hexapod's 2 x 3: left legs on top, right legs below)."""
    rows = 1 if n <= 3 else 2
    return rows, max(1, math.ceil(n / rows))


def new_figure() -> Figure:
    """An empty ``FIGSIZE_IN`` figure at ``DPI``, laid out constrained, on an Agg canvas."""
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, stem: Path, formats: Sequence[str]) -> list[Path]:
    """Write ``fig`` as ``<stem>.<fmt>`` for each format; returns the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    for fmt in formats:
        f = fmt.lower().lstrip(".")
        if f not in FORMATS:
            raise ValueError(f"unknown figure format {fmt!r}; valid: {list(FORMATS)}")
        path = stem.with_name(f"{stem.name}.{f}")
        fig.savefig(path, dpi=DPI, format=f)
        out.append(path)
    fig.clear()
    return out


def suptitle(fig: Figure, what: str, title: str) -> None:
    """The figure's title: ``<title>: <what>`` (``what`` alone without a run title)."""
    fig.suptitle(f"{title}: {what}" if title else what, fontsize=11)


def time_span(
    time_s: FloatArray,
    window: BoolArray | None,
    span_s: float | None,
    events: Sequence[EventMark] = (),
) -> BoolArray:
    """Samples of the last ``span_s`` seconds of the window (whole window if None). With
    events in the window the span starts ``EVENT_MARGIN_S`` before the first of them and
    lasts ``span_s`` or until ``EVENT_MARGIN_S`` after the end of the last, whichever is
    longer (inside the window)."""
    t = np.asarray(time_s, dtype=float)
    w = np.ones(t.shape, dtype=bool) if window is None else np.asarray(window, dtype=bool)
    if not np.any(w):
        w = np.ones(t.shape, dtype=bool)
    first, end = float(t[w][0]), float(t[w][-1])
    if span_s is None:
        return w
    inside = [e for e in events if e.time_s <= end and e.end_s >= first]
    if not inside:
        return w & (t >= end - span_s)
    start = max(first, min(e.time_s for e in inside) - EVENT_MARGIN_S)
    stop = max(start + span_s, max(e.end_s for e in inside) + EVENT_MARGIN_S)
    return w & (t >= start) & (t <= stop)


def mark_events(ax: Axes, events: Sequence[EventMark], labels: bool = True) -> None:
    """Each event inside the axes' time range as a vertical line (a push: a band over its
    duration), labelled at the top of the axes when ``labels``."""
    lo, hi = ax.get_xlim()
    for e in events:
        if e.end_s < lo or e.time_s > hi:
            continue
        ax.axvline(e.time_s, color=EVENT_COLOUR, lw=1.1, ls="--", zorder=3)
        if e.end_s - e.time_s > 0:
            ax.axvspan(e.time_s, min(e.end_s, hi), color=EVENT_COLOUR, alpha=0.12, lw=0, zorder=0)
        if labels:
            ax.text(
                e.time_s,
                0.98,
                f" {e.label} {e.time_s:.2f} s",
                transform=ax.get_xaxis_transform(),
                rotation=90,
                ha="right",
                va="top",
                fontsize=7,
                color=EVENT_COLOUR,
                zorder=4,
                bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7, "pad": 0.5},
            )


def events_note(events: Sequence[EventMark]) -> str:
    """``; dashed: events`` when there are events, else nothing (for a figure's title)."""
    return "; dashed: events" if events else ""


def legend_below(ax: Axes, handles: Sequence[Any]) -> None:
    """The legend under the axes, in two columns when there is more than one entry."""
    if not handles:
        return
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.13),
        ncol=2 if len(handles) > 1 else 1,
        fontsize=8,
        frameon=False,
    )
