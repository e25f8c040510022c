"""Figures of one analysed run: the hexapod's (and any legged robot's) legs, gait and
motion over time, and a single joint's or leg's neurons, muscles and foot loop.

Every function takes plain arrays (or a :class:`musclerun.gait.GaitAnalysis`) and an output
path *stem* (``out/fig_footfall``), writes ``<stem>.png`` (plus ``.svg`` / ``.pdf`` when
listed in ``formats``) and returns the written paths. Conventions: time in seconds, leg
angles in radians (as the paper's Fig. 2), joint angles in degrees, forces in newtons
(negative = pulling).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.patches import Patch
from matplotlib.projections.polar import PolarAxes

from musclerun import gait
from musclerun.plots.figure import (
    DEFAULT_SPAN_S,
    TAB10,
    BoolArray,
    EventMark,
    FloatArray,
    events_note,
    leg_colour,
    legend_below,
    mark_events,
    new_figure,
    panel_grid,
    save,
    suptitle,
    time_span,
)

WINDOW_COLOUR = "0.92"
HEADLINE_COLOUR = "#cfe3f3"
ARROWS = 8  # direction arrowheads along the last cycle of a loop
ARROW_STEP = 2  # samples an arrowhead spans
TRIPOD_COLOURS = {"A": "#1f77b4", "B": "#d62728"}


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
            with events in the window, from shortly before the first (see :func:`time_span`).
        events: the run's events, marked where they fall in the span shown.
    """
    t = np.asarray(time_s, dtype=float)
    p = np.asarray(protraction_rad, dtype=float)
    show = time_span(t, None if window is None else np.asarray(window, dtype=bool), span_s, events)
    fig = new_figure()
    sides: tuple[tuple[str, str], ...] = (("left legs", "L"), ("right legs", "R"))
    if not all(leg.startswith(("L", "R")) for leg in legs):
        sides = (("legs", ""),)
    axes = fig.subplots(len(sides), 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    for ax, (label, side) in zip(axes, sides, strict=True):
        for j, leg in enumerate(legs):
            if not leg.startswith(side):
                continue
            c = leg_colour(leg, j)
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
        mark_events(ax, events, labels=i == 0)
    axes[-1].set_xlabel("time [s]")
    suptitle(fig, f"leg protraction angles (dot: last time step{events_note(events)})", title)
    return save(fig, stem, formats)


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
            with events in the window, from shortly before the first (see :func:`time_span`).
        events: the run's events, marked where they fall in the span shown.
    """
    t = analysis.time_s
    show = time_span(t, analysis.window, span_s, events)
    idx = np.flatnonzero(show)
    dt = float(np.median(np.diff(t)))
    fig = new_figure()
    ax = fig.subplots()
    legs = tuple(analysis.legs)
    hexapod = legs == gait.LEGS
    for row, leg in enumerate(legs):
        bars = _stance_bars(t, idx, analysis.stance[idx, row], dt)
        ax.broken_barh(bars, (row - 0.35, 0.7), facecolors=_footfall_colour(leg, row, hexapod))
    ax.set_yticks(range(len(legs)), list(legs))
    ax.set_ylim(len(legs) - 0.5, -0.5)
    ax.set_xlim(float(t[idx[0]]), float(t[idx[-1]] + dt))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("leg")
    if hexapod:
        legend_below(ax, _tripod_handles())
    ax.grid(axis="x", alpha=0.3)
    mark_events(ax, events)
    shown = _label_footfall_span(ax, t, idx, analysis.window, dt, span_s, events)
    what = f"footfall diagram, {shown} (bars: stance{events_note(events)})"
    suptitle(fig, what, title)
    return save(fig, stem, formats)


def _stance_bars(
    t: FloatArray, idx: npt.NDArray[np.intp], stance: BoolArray, dt: float
) -> list[tuple[float, float]]:
    """(start [s], duration [s]) of each stance of one leg among the samples ``idx`` of
    ``t``; ``stance``: the leg's stance at those samples, shape (len(idx),); ``dt``: the
    sample interval [s] (a stance lasts to the end of its last sample)."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], stance.astype(np.int8), [0]))))
    return [
        (float(t[idx[a]]), float(t[idx[b - 1]] - t[idx[a]] + dt))
        for a, b in zip(edges[::2], edges[1::2], strict=True)
    ]


def _footfall_colour(leg: str, row: int, hexapod: bool) -> str:
    """A leg's bar colour: its tripod's on the hexapod, else the leg's own."""
    if hexapod:
        return TRIPOD_COLOURS["A" if leg in gait.TRIPOD_A else "B"]
    return leg_colour(leg, row)


def _tripod_handles() -> list[Any]:
    """Legend entries of the two tripods' stance bars."""
    return [
        Patch(color=TRIPOD_COLOURS[k], label=f"stance, tripod {k} ({', '.join(tri)})")
        for k, tri in (("A", gait.TRIPOD_A), ("B", gait.TRIPOD_B))
    ]


def _label_footfall_span(
    ax: Axes,
    t: FloatArray,
    idx: npt.NDArray[np.intp],
    window: BoolArray,
    dt: float,
    span_s: float | None,
    events: Sequence[EventMark],
) -> str:
    """Say on the time axis which part of the analysed window ``window`` (mask, shape (n,))
    the samples ``idx`` show, when not all of it; returns the span shown (``6.0-10.0 s``)."""
    w = np.flatnonzero(window)
    shown = f"{float(t[idx[0]]):.1f}-{float(t[idx[-1]] + dt):.1f} s"
    whole = f"{float(t[w[0]]):.1f}-{float(t[w[-1]] + dt):.1f} s" if w.size else shown
    if shown != whole:
        part = "around the events" if events and idx[-1] != w[-1] else f"the last {span_s:g} s"
        if events and idx[-1] == w[-1] and idx[0] != w[0]:
            part = "from before the events"
        ax.set_xlabel(f"time [s] ({part} of the analysed window {whole})")
    return shown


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
    fig = new_figure()
    rows, cols = panel_grid(len(legs))
    axes = fig.subplots(rows, cols, subplot_kw={"projection": "polar"}, squeeze=False)
    edges = np.linspace(0.0, 2 * math.pi, bins + 1)
    for j, leg in enumerate(legs):
        ax: PolarAxes = axes.flat[j]
        phi = np.mod(th[:, j] - th[:, ref], 2 * math.pi)
        ideal = 2 * math.pi * gait.TEMPLATES["tripod"][j] if hexapod else None
        _phase_panel(ax, phi[np.isfinite(phi)], leg, leg_colour(leg, j), edges, ideal)
    for ax in axes.flat[len(legs) :]:
        ax.set_visible(False)
    what = f"phase lead over {legs[0]} [deg] (arrow: mean, length PLV"
    suptitle(fig, what + ("; dashed: tripod)" if hexapod else ")"), title)
    return save(fig, stem, formats)


def _phase_panel(
    ax: PolarAxes,
    phi: FloatArray,
    leg: str,
    colour: str,
    edges: FloatArray,
    ideal: float | None,
) -> None:
    """One leg's polar histogram of its phase lead ``phi`` [rad in [0, 2 pi)], shape (n,),
    over the bins ``edges`` [rad], shape (bins + 1,), normalised to the fullest bin = 1;
    the arrow is the circular mean with length = PLV; ``ideal``: the tripod offset [rad]
    drawn dashed, or None."""
    if ideal is not None:
        ax.plot([ideal, ideal], [0.0, 1.1], ls="--", color="0.4", lw=0.9)
    if phi.size:
        counts, _ = np.histogram(phi, bins=edges)
        ax.bar(
            edges[:-1],
            counts / max(1, counts.max()),
            width=2 * math.pi / (edges.size - 1),
            align="edge",
            color=colour,
            alpha=0.55,
            edgecolor=colour,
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
    fig = new_figure()
    rows, cols = panel_grid(len(legs))
    axes = fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False)
    for j, leg in enumerate(legs):
        ax: Axes = axes.flat[j]
        c = leg_colour(leg, j)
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
    suptitle(fig, "leg limit cycles in the window (lift vs protraction; arrows: direction)", title)
    return save(fig, stem, formats)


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
    fig = new_figure()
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
    mark_events(ax, events)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("R_tri [1]")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    suptitle(fig, f"tripod order parameter R_tri (1 = ideal tripod{events_note(events)})", title)
    return save(fig, stem, formats)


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
    fig = new_figure()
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
        mark_events(ax, events, labels=k < 2)
    axes[3 // 2, 3 % 2].set_ylim(0.0, 1.05)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=8)
    handles = [Patch(color=WINDOW_COLOUR, label="analysed window")]
    if headline_s is not None and (window_s is None or list(headline_s) != list(window_s)):
        handles.append(Patch(color=HEADLINE_COLOUR, label="headline window (event-free)"))
    fig.legend(handles=handles, loc="outside lower left", ncol=2, fontsize=7, frameon=False)
    if order_note:
        fig.text(0.99, 0.01, order_note, ha="right", va="bottom", fontsize=7, color="0.3")
    suptitle(fig, f"the run over time{events_note(events)}", title)
    return save(fig, stem, formats)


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
    fig = new_figure()
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False).ravel())
    for i in range(k):
        ax: Axes = axes[i]
        ax.plot(xa[:, i], ba[:, i], color="0.75", lw=0.6, label="whole run")
        ax.plot(xa[w, i], ba[w, i], color=leg_colour(names[i], i), lw=1.0, label="window")
        ax.plot(xa[0, i], ba[0, i], "k^", ms=5, label="start")
        ax.set_title(names[i], fontsize=9)
        ax.set_xlabel("x [1]")
        ax.grid(alpha=0.3)
        if i % cols == 0:
            ax.set_ylabel("b [1]")
    for ax in axes[k:]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7, loc="best")
    suptitle(fig, "neuron phase portraits (membrane potential x against threshold b)", title)
    return save(fig, stem, formats)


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
    fig = new_figure()
    ax = fig.subplots()
    ax.axvspan(float(t[w[0]]), float(t[w[-1]]), color="0.92", label="analysed window")
    for i, (name, a) in enumerate(angles_rad.items()):
        ax.plot(
            t, np.degrees(np.asarray(a, dtype=float)), color=leg_colour(name, i), lw=1.0, label=name
        )
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("joint angle [deg]")
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    suptitle(fig, "joint angle over the run", title)
    return save(fig, stem, formats)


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
    fig = new_figure()
    axes = np.atleast_1d(fig.subplots(1, k, squeeze=False).ravel())
    for j in range(k):
        ax: Axes = axes[j]
        leg = legs[j]
        c = leg_colour(leg, j)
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
    suptitle(fig, "foot loop in the window (arrows: direction of travel)", title)
    return save(fig, stem, formats)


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
    show = time_span(t, None if window is None else np.asarray(window, dtype=bool), span_s)
    panels = 3 if angles_rad else 2
    fig = new_figure()
    axes = np.atleast_1d(fig.subplots(panels, 1, sharex=True))
    i = 0
    if angles_rad:
        ax = axes[0]
        for k, (name, a) in enumerate(angles_rad.items()):
            ax.plot(
                t[show],
                np.degrees(np.asarray(a, dtype=float)[show]),
                color=TAB10[(k + 6) % 10],
                lw=1.2,
                label=name,
            )
        ax.set_ylabel("angle [deg]")
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, frameon=False)
        i = 1
    for j, name in enumerate(names):
        c = leg_colour(name, j)
        axes[i].plot(t[show], ya[show, j], color=c, lw=1.2, label=name)
        axes[i + 1].plot(t[show], fa[show, j], color=c, lw=1.2, label=name)
    axes[i].set_ylabel("activity y [1]")
    axes[i].set_ylim(-0.05, 1.05)
    axes[i + 1].set_ylabel("force [N]")
    axes[i].legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, frameon=False)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    suptitle(fig, "neuron activities and muscle forces (force < 0: pulling)", title)
    return save(fig, stem, formats)
