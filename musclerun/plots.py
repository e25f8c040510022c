"""Figures of an analysed run (matplotlib lives here and only here).

Every function takes plain arrays (or a :class:`musclerun.gait.GaitAnalysis`) and an output
path *stem* (``out/fig_footfall``), writes ``<stem>.png`` (plus ``.svg`` / ``.pdf`` when
listed in ``formats``) and returns the written paths.

All figures are ``FIGSIZE_IN = (8, 4.5)`` inches at ``DPI = 120``, i.e. 960 x 540 pixels,
saved without tight cropping so that every PNG has exactly that size. Figures are built
with the object-oriented :class:`matplotlib.figure.Figure` and rendered by the Agg canvas
(``FigureCanvasAgg``): non-interactive, no pyplot state, nothing to close and no global
backend switch for a program that imports this module.

Conventions: time in seconds, leg angles in radians (as the paper's Fig. 2), joint angles
in degrees, forces in newtons (negative = pulling). Legs are coloured consistently in every
figure (``LEG_COLOURS``).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle
from matplotlib.projections.polar import PolarAxes

from musclerun import gait

__all__ = [
    "CAP_FRACTION",
    "LinePanel",
    "Marker",
    "plot_regime_map",
    "plot_sweep_line",
    "plot_sweep_lines",
    "DEFAULT_SPAN_S",
    "DPI",
    "EventMark",
    "FIGSIZE_IN",
    "LEG_COLOURS",
    "activities",
    "foot_loop",
    "footfall",
    "joint_angles",
    "leg_angles",
    "limit_cycles",
    "neuron_portrait",
    "r_tri",
    "relative_phase",
    "time_series",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

FIGSIZE_IN: tuple[float, float] = (8.0, 4.5)
DPI = 120
DEFAULT_SPAN_S = 6.0  # time-series figures show the last few seconds of the window
EVENT_MARGIN_S = 2.0  # ... or, with events in the window, from this long before the first
EVENT_COLOUR = "#9467bd"
WINDOW_COLOUR = "0.92"
HEADLINE_COLOUR = "#cfe3f3"
ARROWS = 8  # direction arrowheads along the last cycle of a loop
ARROW_STEP = 2  # samples an arrowhead spans
CAP_FRACTION = 0.99  # regime-map cells at this fraction of the metric's cap or above: "at the cap"
CAP_COLOUR = "#eeeeee"
MAX_TICKS = 12  # at most this many tick labels on a regime map's axis
CAP_HATCH_COLOUR = "0.7"
FORMATS: tuple[str, ...] = ("png", "svg", "pdf")

_TAB10 = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)  # fmt: skip
LEG_COLOURS: dict[str, str] = dict(zip(gait.LEGS, _TAB10, strict=False))
TRIPOD_COLOURS = {"A": "#1f77b4", "B": "#d62728"}


@dataclass(frozen=True)
class EventMark:
    """An event to mark on a figure over time: its start and end [s] (equal for an
    instant) and its label (``push``, ``amputate R2``)."""

    time_s: float
    end_s: float
    label: str


def _colour(name: str, i: int) -> str:
    return LEG_COLOURS.get(name, _TAB10[i % len(_TAB10)])


def _grid(n: int) -> tuple[int, int]:
    """(rows, columns) of a panel grid for n legs: one row up to three, else two rows (the
    hexapod's 2 x 3: left legs on top, right legs below)."""
    rows = 1 if n <= 3 else 2
    return rows, max(1, math.ceil(n / rows))


def _figure() -> Figure:
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, stem: Path, formats: Sequence[str]) -> list[Path]:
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


def _suptitle(fig: Figure, what: str, title: str) -> None:
    fig.suptitle(f"{title}: {what}" if title else what, fontsize=11)


def _span(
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


def _mark_events(ax: Axes, events: Sequence[EventMark], labels: bool = True) -> None:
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


def _events_note(events: Sequence[EventMark]) -> str:
    """``; dashed: events`` when there are events, else nothing (for a figure's title)."""
    return "; dashed: events" if events else ""


# --------------------------------------------------------------------------------------------
# hexapod
# --------------------------------------------------------------------------------------------


def leg_angles(
    time_s: npt.ArrayLike,
    protraction_rad: npt.ArrayLike,
    legs: Sequence[str],
    stem: Path,
    *,
    window: npt.ArrayLike | None = None,
    span_s: float | None = DEFAULT_SPAN_S,
    events: Sequence[EventMark] = (),
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Protraction angle of each leg over time, left and right legs in two panels.

    The paper's Fig. 2 style: angle [rad] against time [s], one colour per leg, a dot at
    each leg's angle at the last time step shown.

    Args:
        time_s: sample times [s], shape (n,).
        protraction_rad: protraction angle [rad] (positive = foot forward), shape (n, legs).
        legs: leg names, shape (legs,); names starting with "L" go to the left panel, "R"
            to the right one (one panel for all legs when a name starts with neither).
        stem: output path without suffix.
        window: analysed window mask, shape (n,) (default: everything).
        span_s: show the last ``span_s`` seconds of the window (None: the whole window);
            with events in the window, from shortly before the first (see :func:`_span`).
        events: the run's events, marked where they fall in the span shown.
    """
    t = np.asarray(time_s, dtype=float)
    p = np.asarray(protraction_rad, dtype=float)
    show = _span(t, None if window is None else np.asarray(window, dtype=bool), span_s, events)
    fig = _figure()
    sides: tuple[tuple[str, str], ...] = (("left legs", "L"), ("right legs", "R"))
    if not all(leg.startswith(("L", "R")) for leg in legs):
        sides = (("legs", ""),)
    axes = fig.subplots(len(sides), 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    for ax, (label, side) in zip(axes, sides, strict=True):
        for j, leg in enumerate(legs):
            if not leg.startswith(side):
                continue
            c = _colour(leg, j)
            ax.plot(t[show], p[show, j], color=c, lw=1.4, label=leg)
            last = np.flatnonzero(show)[-1]
            ax.plot(t[last], p[last, j], "o", color=c, ms=7, mec="black", mew=0.6)
        ax.set_ylabel("protraction [rad]")
        ax.set_title(label, fontsize=9, loc="left")
        ax.axhline(0.0, color="0.8", lw=0.6, zorder=0)
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, frameon=False)
        ax.grid(alpha=0.3)
    for i, ax in enumerate(axes):
        ax.set_xlim(float(t[show][0]), float(t[show][-1]))
        _mark_events(ax, events, labels=i == 0)
    axes[-1].set_xlabel("time [s]")
    _suptitle(fig, f"leg protraction angles (dot: last time step{_events_note(events)})", title)
    return _save(fig, stem, formats)


def footfall(
    analysis: gait.GaitAnalysis,
    stem: Path,
    *,
    span_s: float | None = DEFAULT_SPAN_S,
    events: Sequence[EventMark] = (),
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Footfall (gait) diagram: one row per leg (``analysis.legs``), a bar wherever it is in
    stance.

    Hexapod (legs L1..R3): bars coloured by tripod (A = {L1, R2, L3}, B = {R1, L2, R3});
    other legs: one colour per leg. The title gives the time span shown and the analysed
    window it is taken from.

    Args:
        analysis: the gait analysis (``stance`` (n, legs), ``legs``, ``time_s``, ``window``).
        span_s: show the last ``span_s`` seconds of the window (None: the whole window);
            with events in the window, from shortly before the first (see :func:`_span`).
        events: the run's events, marked where they fall in the span shown.
    """
    t = analysis.time_s
    show = _span(t, analysis.window, span_s, events)
    idx = np.flatnonzero(show)
    dt = float(np.median(np.diff(t)))
    fig = _figure()
    ax = fig.subplots()
    legs = tuple(analysis.legs)
    hexapod = legs == gait.LEGS
    for row, leg in enumerate(legs):
        s = analysis.stance[idx, row]
        edges = np.flatnonzero(np.diff(np.concatenate(([0], s.astype(np.int8), [0]))))
        bars = [
            (float(t[idx[a]]), float(t[idx[b - 1]] - t[idx[a]] + dt))
            for a, b in zip(edges[::2], edges[1::2], strict=True)
        ]
        if hexapod:
            colour = TRIPOD_COLOURS["A" if leg in gait.TRIPOD_A else "B"]
        else:
            colour = _colour(leg, row)
        ax.broken_barh(bars, (row - 0.35, 0.7), facecolors=colour)
    ax.set_yticks(range(len(legs)), list(legs))
    ax.set_ylim(len(legs) - 0.5, -0.5)
    ax.set_xlim(float(t[idx[0]]), float(t[idx[-1]] + dt))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("leg")
    if hexapod:
        handles = [
            Patch(color=TRIPOD_COLOURS[k], label=f"stance, tripod {k} ({', '.join(tri)})")
            for k, tri in (("A", gait.TRIPOD_A), ("B", gait.TRIPOD_B))
        ]
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.13),
            ncol=2,
            fontsize=8,
            frameon=False,
        )
    ax.grid(axis="x", alpha=0.3)
    _mark_events(ax, events)
    w = np.flatnonzero(analysis.window)
    shown = f"{float(t[idx[0]]):.1f}-{float(t[idx[-1]] + dt):.1f} s"
    whole = f"{float(t[w[0]]):.1f}-{float(t[w[-1]] + dt):.1f} s" if w.size else shown
    if shown != whole:
        part = "around the events" if events and idx[-1] != w[-1] else f"the last {span_s:g} s"
        if events and idx[-1] == w[-1] and idx[0] != w[0]:
            part = "from before the events"
        ax.set_xlabel(f"time [s] ({part} of the analysed window {whole})")
    what = f"footfall diagram, {shown} (bars: stance{_events_note(events)})"
    _suptitle(fig, what, title)
    return _save(fig, stem, formats)


def relative_phase(
    analysis: gait.GaitAnalysis,
    stem: Path,
    *,
    bins: int = 36,
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Polar histograms of each leg's phase relative to the first leg over the window.

    One panel per leg of ``analysis.legs``; phi_j(t) = wrap(theta_j - theta_ref) (lead of
    leg j over the first leg, L1 for the hexapod; event phase); the arrow is the circular
    mean with length = PLV (radial axis normalised to the fullest bin = 1); for the hexapod
    a dashed line marks the ideal tripod offset.
    """
    th = analysis.phase_rad[analysis.window]
    legs = tuple(analysis.legs)
    hexapod = legs == gait.LEGS
    ref = 0
    fig = _figure()
    rows, cols = _grid(len(legs))
    axes = fig.subplots(rows, cols, subplot_kw={"projection": "polar"}, squeeze=False)
    edges = np.linspace(0.0, 2 * math.pi, bins + 1)
    width = 2 * math.pi / bins
    for j, leg in enumerate(legs):
        ax: PolarAxes = axes.flat[j]
        phi = np.mod(th[:, j] - th[:, ref], 2 * math.pi)
        phi = phi[np.isfinite(phi)]
        c = _colour(leg, j)
        if hexapod:
            ideal = 2 * math.pi * gait.TEMPLATES["tripod"][j]
            ax.plot([ideal, ideal], [0.0, 1.1], ls="--", color="0.4", lw=0.9)
        if phi.size:
            counts, _ = np.histogram(phi, bins=edges)
            ax.bar(
                edges[:-1],
                counts / max(1, counts.max()),
                width=width,
                align="edge",
                color=c,
                alpha=0.55,
                edgecolor=c,
            )
            z = np.mean(np.exp(1j * phi))
            mean, plv = float(np.angle(z)), float(abs(z))
            ax.annotate(
                "",
                xy=(mean, plv),
                xytext=(0.0, 0.0),
                arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.5},
            )
            label = f"{leg}: {math.degrees(mean) % 360:.0f}° (PLV {plv:.2f})"
        else:
            label = f"{leg}: no phase"
        ax.set_title(label, fontsize=8, pad=12)
        ax.set_ylim(0.0, 1.1)
        ax.set_yticks([0.5, 1.0], ["", ""])
        ax.set_xticks(np.radians([0, 90, 180, 270]), ["0°", "90°", "180°", "270°"], fontsize=7)
    for ax in axes.flat[len(legs) :]:
        ax.set_visible(False)
    what = f"phase lead over {legs[0]} [deg] (arrow: mean, length PLV"
    _suptitle(fig, what + ("; dashed: tripod)" if hexapod else ")"), title)
    return _save(fig, stem, formats)


def limit_cycles(
    protraction_rad: npt.ArrayLike,
    lift_rad: npt.ArrayLike,
    legs: Sequence[str],
    window: npt.ArrayLike,
    stem: Path,
    *,
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Per-leg limit-cycle portrait: lift [rad] against protraction [rad] in the window.

    One panel per leg in ``legs`` order: one row for up to three legs, else two rows (the
    hexapod's 2 x 3: top row the left legs, bottom row the right legs, in ``legs`` order
    L1 L2 L3 R1 R2 R3); arrowheads along the last cycle show the direction of travel, the
    dot marks the last sample.

    Args:
        protraction_rad, lift_rad: shape (n, legs). window: mask, shape (n,).
    """
    p = np.asarray(protraction_rad, dtype=float)
    q = np.asarray(lift_rad, dtype=float)
    w = np.asarray(window, dtype=bool)
    fig = _figure()
    rows, cols = _grid(len(legs))
    axes = fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False)
    for j, leg in enumerate(legs):
        ax: Axes = axes.flat[j]
        c = _colour(leg, j)
        ax.plot(p[w, j], q[w, j], color=c, lw=0.7, alpha=0.8)
        _direction_arrows(ax, p[w, j], q[w, j])
        ax.plot(p[w, j][-1], q[w, j][-1], "o", color=c, mec="black", mew=0.6)
        ax.set_title(leg, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("protraction [rad]")
    for ax in axes[:, 0]:
        ax.set_ylabel("lift [rad]")
    for ax in axes.flat[len(legs) :]:
        ax.set_visible(False)
    _suptitle(fig, "leg limit cycles in the window (lift vs protraction; arrows: direction)", title)
    return _save(fig, stem, formats)


def r_tri(
    analysis: gait.GaitAnalysis,
    stem: Path,
    *,
    r_tri_mean: float | None = None,
    window_s: float = gait.GaitSettings.r_tri_window_s,
    series: npt.ArrayLike | None = None,
    series_label: str | None = None,
    headline_s: Sequence[float] | None = None,
    events: Sequence[EventMark] = (),
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Tripod order parameter R_tri over the whole run.

    The analysed window is shaded, the headline window (``headline_s``, [start, end], where
    the headline metrics come from) shaded darker; ``r_tri_mean`` (the headline's R_tri) is
    drawn as a line over it; events are dashed lines. ``series``: the curve to draw, shape
    (n,) (default ``analysis.r_tri_series``, the centred sliding mean over ``window_s``),
    with its legend ``series_label``.
    """
    t = analysis.time_s
    fig = _figure()
    ax = fig.subplots()
    w = np.flatnonzero(analysis.window)
    w0, w1 = float(t[w[0]]), float(t[w[-1]])
    h0, h1 = (w0, w1) if headline_s is None else (float(headline_s[0]), float(headline_s[1]))
    ax.axvspan(w0, w1, color=WINDOW_COLOUR, label="analysed window")
    if (h0, h1) != (w0, w1):
        ax.axvspan(h0, h1, color=HEADLINE_COLOUR, label="headline window")
    y = analysis.r_tri_series if series is None else np.asarray(series, dtype=float)
    label = f"R_tri, sliding {window_s:g} s window" if series_label is None else series_label
    ax.plot(t, y, color="black", lw=1.2, label=label)
    if r_tri_mean is not None and math.isfinite(r_tri_mean):
        ax.hlines(
            r_tri_mean, h0, h1, colors="#d62728", ls="--", label=f"headline R_tri {r_tri_mean:.3f}"
        )
    ax.set_ylim(0.0, 1.05)
    ax.set_xlim(float(t[0]), float(t[-1]))
    _mark_events(ax, events)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("R_tri [1]")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    _suptitle(fig, f"tripod order parameter R_tri (1 = ideal tripod{_events_note(events)})", title)
    return _save(fig, stem, formats)


def time_series(
    time_s: npt.ArrayLike,
    speed_m_per_s: npt.ArrayLike,
    heading_deg: npt.ArrayLike,
    tilt_deg: npt.ArrayLike,
    order: npt.ArrayLike,
    stem: Path,
    *,
    order_label: str = "gait order [1]",
    order_note: str = "",
    window_s: Sequence[float] | None = None,
    headline_s: Sequence[float] | None = None,
    events: Sequence[EventMark] = (),
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Speed, heading, tilt and the gait order parameter over the whole run, 2 x 2 panels
    sharing the time axis; every event a dashed line (labelled in the top panels), the
    analysed window (``window_s``) shaded and the headline window (``headline_s``) shaded
    darker.

    Args:
        time_s: sample times [s], shape (n,); the other series have the same shape.
        speed_m_per_s: horizontal torso speed [m/s]. heading_deg: unwrapped heading [deg].
        tilt_deg: angle of the torso's up axis from the vertical [deg].
        order: the gait order parameter [1] (R_tri for the hexapod).
        order_label: its axis label; order_note: a line under the figure (how the series
            are averaged).
    """
    t = np.asarray(time_s, dtype=float)
    panels = (
        (np.asarray(speed_m_per_s, dtype=float), "speed [m/s]"),
        (np.asarray(heading_deg, dtype=float), "heading [deg]"),
        (np.asarray(tilt_deg, dtype=float), "tilt [deg]"),
        (np.asarray(order, dtype=float), order_label),
    )
    fig = _figure()
    axes = fig.subplots(2, 2, sharex=True, squeeze=False)
    for k, (ax, (y, label)) in enumerate(zip(axes.flat, panels, strict=True)):
        if window_s is not None:
            ax.axvspan(float(window_s[0]), float(window_s[1]), color=WINDOW_COLOUR, lw=0)
        if headline_s is not None and (window_s is None or list(headline_s) != list(window_s)):
            ax.axvspan(float(headline_s[0]), float(headline_s[1]), color=HEADLINE_COLOUR, lw=0)
        ax.plot(t, y, color="black", lw=1.0)
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.set_xlim(float(t[0]), float(t[-1]))
        _mark_events(ax, events, labels=k < 2)
    axes[3 // 2, 3 % 2].set_ylim(0.0, 1.05)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=8)
    handles = [Patch(color=WINDOW_COLOUR, label="analysed window")]
    if headline_s is not None and (window_s is None or list(headline_s) != list(window_s)):
        handles.append(Patch(color=HEADLINE_COLOUR, label="headline window (event-free)"))
    fig.legend(handles=handles, loc="outside lower left", ncol=2, fontsize=7, frameon=False)
    if order_note:
        fig.text(0.99, 0.01, order_note, ha="right", va="bottom", fontsize=7, color="0.3")
    _suptitle(fig, f"the run over time{_events_note(events)}", title)
    return _save(fig, stem, formats)


# --------------------------------------------------------------------------------------------
# single joint / single leg
# --------------------------------------------------------------------------------------------


def neuron_portrait(
    x: npt.ArrayLike,
    b: npt.ArrayLike,
    names: Sequence[str],
    window: npt.ArrayLike,
    stem: Path,
    *,
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Phase portrait of each neuron: membrane potential x against threshold b.

    The whole run in grey (the transient from the initial state), the window in colour; one
    panel per neuron (at most 8).

    Args:
        x, b: shape (n, neurons) (dimensionless). names: neuron names. window: mask (n,).
    """
    xa = np.asarray(x, dtype=float)
    ba = np.asarray(b, dtype=float)
    w = np.asarray(window, dtype=bool)
    k = min(len(names), 8)
    cols = k if k <= 4 else 4
    rows = 1 if k <= 4 else 2
    fig = _figure()
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False).ravel())
    for i in range(k):
        ax: Axes = axes[i]
        ax.plot(xa[:, i], ba[:, i], color="0.75", lw=0.6, label="whole run")
        ax.plot(xa[w, i], ba[w, i], color=_colour(names[i], i), lw=1.0, label="window")
        ax.plot(xa[0, i], ba[0, i], "k^", ms=5, label="start")
        ax.set_title(names[i], fontsize=9)
        ax.set_xlabel("x [1]")
        ax.grid(alpha=0.3)
        if i % cols == 0:
            ax.set_ylabel("b [1]")
    for ax in axes[k:]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7, loc="best")
    _suptitle(fig, "neuron phase portraits (membrane potential x against threshold b)", title)
    return _save(fig, stem, formats)


def joint_angles(
    time_s: npt.ArrayLike,
    angles_rad: Mapping[str, npt.ArrayLike],
    window: npt.ArrayLike,
    stem: Path,
    *,
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Joint angles [deg] over the whole run, the analysed window shaded.

    Args:
        time_s: shape (n,). angles_rad: {joint name: angle [rad], shape (n,)}.
    """
    t = np.asarray(time_s, dtype=float)
    w = np.flatnonzero(np.asarray(window, dtype=bool))
    fig = _figure()
    ax = fig.subplots()
    ax.axvspan(float(t[w[0]]), float(t[w[-1]]), color="0.92", label="analysed window")
    for i, (name, a) in enumerate(angles_rad.items()):
        ax.plot(
            t, np.degrees(np.asarray(a, dtype=float)), color=_colour(name, i), lw=1.0, label=name
        )
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("joint angle [deg]")
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    _suptitle(fig, "joint angle over the run", title)
    return _save(fig, stem, formats)


def _direction_arrows(ax: Axes, x: FloatArray, y: FloatArray, count: int = ARROWS) -> int:
    """Arrowheads at ``count`` points of the last cycle of the curve (x(t), y(t)), pointing
    the way it is travelled; the cycle is found on ``y`` (else on ``x`` when ``y`` does not
    cycle). Each arrow spans a few samples so that its direction is not noise. Returns the
    number drawn."""
    marks = _last_cycle_marks(y, count) or _last_cycle_marks(x, count)
    for i in marks:
        k = min(i + ARROW_STEP, len(x) - 1)
        ax.annotate(
            "",
            xy=(x[k], y[k]),
            xytext=(x[i], y[i]),
            arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.0, "mutation_scale": 14},
        )
    return len(marks)


def _last_cycle_marks(signal: FloatArray, count: int) -> list[int]:
    """``count`` sample indices spread over the last cycle of ``signal`` (between its last
    two upward crossings of the median), each followed by one more sample; [] if < 1 cycle."""
    xc = signal - np.median(signal)
    ups = np.flatnonzero((xc[:-1] < 0) & (xc[1:] >= 0))
    if ups.size < 2 or ups[-1] - ups[-2] < 2 * count:
        return []
    return [int(i) for i in np.linspace(ups[-2], ups[-1] - 1, count, endpoint=False)]


def foot_loop(
    protraction_rad: npt.ArrayLike,
    lift_rad: npt.ArrayLike,
    legs: Sequence[str],
    window: npt.ArrayLike,
    stem: Path,
    *,
    loop: Mapping[str, Any] | None = None,
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Foot loop of each leg: lift [rad] against swing (protraction) [rad] in the window.

    Arrowheads at eight points of the last cycle show the direction of travel; ``loop``
    ({leg: direction string}) is printed in the panel title.

    Args:
        protraction_rad, lift_rad: shape (n, legs). window: mask, shape (n,).
    """
    p = np.asarray(protraction_rad, dtype=float)
    q = np.asarray(lift_rad, dtype=float)
    w = np.asarray(window, dtype=bool)
    k = min(len(legs), 6)
    fig = _figure()
    axes = np.atleast_1d(fig.subplots(1, k, squeeze=False).ravel())
    for j in range(k):
        ax: Axes = axes[j]
        leg = legs[j]
        c = _colour(leg, j)
        pw, qw = p[w, j], q[w, j]
        ax.plot(pw, qw, color=c, lw=0.8, alpha=0.7)
        _direction_arrows(ax, pw, qw)
        ax.plot(pw[-1], qw[-1], "o", color=c, mec="black", mew=0.6, label="last sample")
        direction = (loop or {}).get(leg)
        ax.set_title(f"{leg}: {direction}" if direction else leg, fontsize=9)
        ax.set_xlabel("swing (protraction, + forward) [rad]")
        ax.set_ylabel("lift (+ up) [rad]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    _suptitle(fig, "foot loop in the window (arrows: direction of travel)", title)
    return _save(fig, stem, formats)


def activities(
    time_s: npt.ArrayLike,
    y: npt.ArrayLike,
    force_N: npt.ArrayLike,
    names: Sequence[str],
    stem: Path,
    *,
    window: npt.ArrayLike | None = None,
    angles_rad: Mapping[str, npt.ArrayLike] | None = None,
    span_s: float | None = DEFAULT_SPAN_S,
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Neuron activities y and muscle forces over time (and angles, if given).

    Panels top to bottom: the angles [deg] (if ``angles_rad``), the activities y [0, 1] of
    each neuron, the muscle forces [N] (negative = pulling); the last ``span_s`` seconds of
    the window.

    Args:
        time_s: shape (n,). y, force_N: shape (n, muscles). names: muscle names.
        angles_rad: {name: angle [rad], shape (n,)}.
    """
    t = np.asarray(time_s, dtype=float)
    ya = np.asarray(y, dtype=float)
    fa = np.asarray(force_N, dtype=float)
    show = _span(t, None if window is None else np.asarray(window, dtype=bool), span_s)
    panels = 3 if angles_rad else 2
    fig = _figure()
    axes = np.atleast_1d(fig.subplots(panels, 1, sharex=True))
    i = 0
    if angles_rad:
        ax = axes[0]
        for k, (name, a) in enumerate(angles_rad.items()):
            ax.plot(
                t[show],
                np.degrees(np.asarray(a, dtype=float)[show]),
                color=_TAB10[(k + 6) % 10],
                lw=1.2,
                label=name,
            )
        ax.set_ylabel("angle [deg]")
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, frameon=False)
        i = 1
    for j, name in enumerate(names):
        c = _colour(name, j)
        axes[i].plot(t[show], ya[show, j], color=c, lw=1.2, label=name)
        axes[i + 1].plot(t[show], fa[show, j], color=c, lw=1.2, label=name)
    axes[i].set_ylabel("activity y [1]")
    axes[i].set_ylim(-0.05, 1.05)
    axes[i + 1].set_ylabel("force [N]")
    axes[i].legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, frameon=False)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    _suptitle(fig, "neuron activities and muscle forces (force < 0: pulling)", title)
    return _save(fig, stem, formats)


# ----------------------------------------------------------------- sweeps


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
    x = np.asarray(xs, dtype=float)
    y = np.asarray(ys, dtype=float)
    z = np.asarray(grid, dtype=float)
    if x.ndim != 1 or y.ndim != 1 or x.size == 0 or y.size == 0:
        raise ValueError(f"xs and ys must be non-empty 1-D arrays, got {x.shape} and {y.shape}")
    if z.shape != (y.size, x.size):
        raise ValueError(f"grid must have shape (ny, nx) = {(y.size, x.size)}, got {z.shape}")
    # cells of equal size, one per swept value (also for uneven grids such as 0, 0.1, 0.33):
    # the axes run over the value's index; lines and the marker are mapped onto it
    vx, vy = x, y
    fx, fy = _index_map(vx), _index_map(vy)
    x, y = np.arange(vx.size, dtype=float), np.arange(vy.size, dtype=float)
    xe, ye = _cell_edges(x), _cell_edges(y)
    fig = _figure()
    ax = fig.add_subplot()
    ax.set_facecolor("0.8")  # cells without a value
    at_cap = (
        np.isfinite(z) & (z >= CAP_FRACTION * cap[0])
        if cap is not None
        else np.zeros(z.shape, bool)
    )
    coloured = np.where(at_cap, np.nan, z)
    finite = coloured[np.isfinite(coloured)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if limits is not None:
        vmin, vmax = limits
    if vmax <= vmin:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    cmap = colormaps["viridis"]
    mesh = ax.pcolormesh(
        xe, ye, np.ma.masked_invalid(coloured), cmap=cmap, shading="flat", vmin=vmin, vmax=vmax
    )
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label(metric.split(" (", 1)[0], fontsize=9)
    handles: list[Any] = []
    if cap is not None and np.any(at_cap):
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
        handles.append(
            Patch(
                facecolor=CAP_COLOUR,
                edgecolor=CAP_HATCH_COLOUR,
                hatch="///",
                label=f"at the cap (>= {CAP_FRACTION:.0%} of {cap[0]:.3g}, {cap[1]})",
            )
        )
    if annotate:
        norm = mesh.norm
        size = 7 if max(x.size, y.size) > 8 else 8
        largest = float(np.nanmax(np.abs(z))) if np.any(np.isfinite(z)) else 0.0
        for i in range(y.size):
            for j in range(x.size):
                v = z[i, j]
                if at_cap[i, j] or not math.isfinite(v):
                    colour = "black"
                else:
                    colour = "white" if _luminance(cmap(norm(v))) < 0.5 else "black"
                cx, cy = x[j], y[i]  # the cell's centre, where its tick is
                ax.text(
                    cx,
                    cy,
                    _cell_text(v, largest),
                    ha="center",
                    va="center",
                    fontsize=size,
                    color=colour,
                )
    vxe = _cell_edges(vx)
    xx = np.linspace(vxe[0], vxe[-1], 400)
    if hopf_line is not None:
        yy = np.broadcast_to(np.asarray(hopf_line(xx), dtype=float), xx.shape)
        handles += ax.plot(
            fx(xx), fy(yy), color="#d62728", lw=2.0, ls="--", label="Hopf line (isolated neuron)"
        )
    if extra_line is not None:
        label, fn = extra_line
        yy = np.broadcast_to(np.asarray(fn(xx), dtype=float), xx.shape)
        handles += ax.plot(fx(xx), fy(yy), color="#d62728", lw=1.6, ls=":", label=label)
    if marker is not None and marker.y is not None:
        at = Marker(float(fx(marker.x)), float(fy(marker.y)), marker.label)
        handles.append(_mark_point(ax, at, x, y, xe, ye))
    if handles:
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.13),
            ncol=2 if len(handles) > 1 else 1,
            fontsize=8,
            frameon=False,
        )
    kx, ky = math.ceil(vx.size / MAX_TICKS), math.ceil(vy.size / MAX_TICKS)
    x_names = list(x_ticks) if x_ticks is not None else [f"{v:g}" for v in vx]
    y_names = list(y_ticks) if y_ticks is not None else [f"{v:g}" for v in vy]
    ax.set_xticks(x[::kx], x_names[::kx])
    ax.set_yticks(y[::ky], y_names[::ky])
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    ax.set_xlabel(_wrap_label(x_label, 70))
    ax.set_ylabel(_wrap_label(y_label, 40))
    n_missing = int(np.sum(~np.isfinite(z)))
    note = f" ({n_missing} cell(s) without a completed run)" if n_missing else ""
    ax.set_title(f"{metric}{note}", fontsize=10)
    lines = [f"each cell: {caption}"] if caption else []
    if cap is not None and np.any(at_cap):
        lines.append("hatched cells are at the cap; the colour scale spans the cells below it")
    if lines:
        fig.supxlabel("\n".join(lines), fontsize=8, color="0.3")
    return _save(fig, Path(path), formats)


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
    fig = _figure()  # one size for every figure: the panels share it (fractions smaller)
    ratios = [1.4 if p.fraction else 3.0 for p in panels]
    axes = fig.subplots(
        len(panels), 1, sharex=True, squeeze=False, gridspec_kw={"height_ratios": ratios}
    )[:, 0]
    missing = 0
    for k, (ax, panel) in enumerate(zip(axes, panels, strict=True)):
        missing = max(missing, _draw_line_panel(ax, x, panel))
        if vline is not None:  # the lines across every panel, in the first one's legend
            ax.axvline(
                vline[0], color="#d62728", lw=1.6, ls="--", label=vline[1] if k == 0 else None
            )
        if marker is not None:
            label = marker.label if k == 0 else None
            ax.axvline(marker.x, color="black", lw=1.2, ls=":", label=label)
        ax.legend(loc="best", fontsize=8)
    bottom = axes[-1]
    if ticks is not None:
        bottom.set_xticks(x, list(ticks))
        bottom.set_xlim(x[0] - 0.5, x[-1] + 0.5)
    elif x.size <= 12:
        bottom.set_xticks(x, [f"{v:g}" for v in x])
    bottom.set_xlabel(_wrap_label(x_label, 90))
    note = f" ({missing} point(s) without a completed run)" if missing else ""
    if len(panels) == 1:
        title = f"{panels[0].label} over {x_label}{note}"
    else:
        names = ", ".join(p.label.split(" (", 1)[0] for p in panels)
        title = f"{names} over {x_label.split(' (', 1)[0]}{note}"
    axes[0].set_title("\n".join(textwrap.wrap(title, 90)), fontsize=10)
    if caption:
        text = "\n".join(textwrap.wrap(f"each point: {caption}", 125))
        fig.supxlabel(text, fontsize=8, color="0.3")
    return _save(fig, Path(path), formats)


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


def search_convergence(
    scores: Sequence[Sequence[float | None]],
    sign: float,
    label: str,
    path: Path | str,
    *,
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """A search's convergence: per generation the best feasible score so far, the best of
    the generation and its median (feasible candidates only), and how many candidates
    were feasible.

    Args:
        scores: per generation, each candidate's score (None: infeasible or failed).
        sign: +1 when larger scores are better (maximize), -1 when smaller are.
        label: the objective, for the y axis.
        path: output path stem.
    """
    gens = np.arange(len(scores))
    best_gen = np.full(len(scores), np.nan)
    median = np.full(len(scores), np.nan)
    feasible = np.zeros(len(scores), dtype=int)
    for g, row in enumerate(scores):
        ok = np.array([v for v in row if v is not None], dtype=float)
        feasible[g] = ok.size
        if ok.size:
            best_gen[g] = ok.max() if sign > 0 else ok.min()
            median[g] = float(np.median(ok))
    so_far = np.full(len(scores), np.nan)
    best = math.nan
    for k in range(len(scores)):
        v = float(best_gen[k])
        if math.isfinite(v) and (not math.isfinite(best) or (v - best) * sign > 0):
            best = v
        so_far[k] = best
    fig = _figure()
    ax = fig.add_subplot()
    ax.plot(gens, so_far, "-", color="#d62728", lw=2.0, label="best so far")
    ax.plot(gens, best_gen, "o", color="#d62728", ms=4, alpha=0.6, label="best of the generation")
    ax.plot(gens, median, "-s", color="#1f77b4", lw=1.2, ms=3, label="median of the generation")
    ax.set_xlabel("generation")
    ax.set_ylabel(label.split(" (", 1)[0])
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    twin = ax.twinx()
    total = np.array([len(r) for r in scores])
    twin.bar(gens, feasible, color="0.85", width=0.8, zorder=0)
    twin.set_ylim(0, max(1, int(total.max()) if total.size else 1) * 4)
    twin.set_ylabel("feasible candidates (bars)", color="0.5", fontsize=8)
    twin.tick_params(axis="y", colors="0.5", labelsize=7)
    ax.set_zorder(twin.get_zorder() + 1)
    ax.patch.set_visible(False)
    _suptitle(fig, f"search convergence: {label}", title)
    return _save(fig, Path(path), formats)


def search_parameters(
    points: Sequence[tuple[Mapping[str, float], float | None, str, int]],
    keys: Sequence[str],
    bounds: Mapping[str, tuple[float, float]],
    best: tuple[Mapping[str, float], float | None] | None,
    label: str,
    path: Path | str,
    *,
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Where a search went: each parameter (x, over its bounds) against the score (y), one
    panel per parameter; feasible candidates coloured by generation, infeasible and failed
    ones as grey crosses under the axis, the best candidate as a star.

    Args:
        points: (values, score or None, status, generation) of every candidate.
        keys: the parameters, in panel order; ``bounds`` their ranges.
        best: the best candidate's values and score, or None.
    """
    fig = _figure()
    rows, cols = _grid(len(keys))
    axes = fig.subplots(rows, cols, squeeze=False)
    ok = [(v, s, g) for v, s, st, g in points if st == "ok" and s is not None]
    bad = [v for v, s, st, g in points if not (st == "ok" and s is not None)]
    scores = np.array([s for _, s, _ in ok], dtype=float)
    lo = float(scores.min()) if scores.size else 0.0
    hi = float(scores.max()) if scores.size else 1.0
    floor = lo - 0.08 * max(hi - lo, 1e-9)
    last = max([g for *_, g in points], default=0)
    cmap = colormaps["viridis"]
    for k, key in enumerate(keys):
        ax = axes[k // cols][k % cols]
        if ok:
            x = np.array([v[key] for v, _, _ in ok])
            c = np.array([g for _, _, g in ok]) / max(last, 1)
            ax.scatter(x, scores, c=cmap(c), s=12, lw=0)
        if bad:
            ax.plot([v[key] for v in bad], np.full(len(bad), floor), "x", color="0.6", ms=4)
        if best is not None and best[1] is not None:
            ax.plot([best[0][key]], [best[1]], "*", color="#d62728", ms=12, mec="black", mew=0.5)
        ax.set_xlim(*bounds[key])
        ax.set_xlabel(key, fontsize=8)
        ax.grid(alpha=0.3)
        if k % cols == 0:
            ax.set_ylabel(label.split(" (", 1)[0], fontsize=8)
        ax.tick_params(labelsize=7)
    for k in range(len(keys), rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    fig.supxlabel(
        f"colour: generation 0 (purple) to {last} (yellow); crosses: infeasible or failed; "
        "star: best",
        fontsize=8,
        color="0.3",
    )
    _suptitle(fig, f"search: parameters against {label}", title)
    return _save(fig, Path(path), formats)
