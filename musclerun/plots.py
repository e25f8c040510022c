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
    "Marker",
    "plot_regime_map",
    "plot_sweep_line",
    "DEFAULT_SPAN_S",
    "DPI",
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
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

FIGSIZE_IN: tuple[float, float] = (8.0, 4.5)
DPI = 120
DEFAULT_SPAN_S = 6.0  # time-series figures show the last few seconds of the window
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


def _span(time_s: FloatArray, window: BoolArray | None, span_s: float | None) -> BoolArray:
    """Samples of the last ``span_s`` seconds of the window (whole window if None)."""
    t = np.asarray(time_s, dtype=float)
    w = np.ones(t.shape, dtype=bool) if window is None else np.asarray(window, dtype=bool)
    if not np.any(w):
        w = np.ones(t.shape, dtype=bool)
    end = float(t[w][-1])
    if span_s is None:
        return w
    return w & (t >= end - span_s)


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
        span_s: show the last ``span_s`` seconds of the window (None: the whole window).
    """
    t = np.asarray(time_s, dtype=float)
    p = np.asarray(protraction_rad, dtype=float)
    show = _span(t, None if window is None else np.asarray(window, dtype=bool), span_s)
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
    axes[-1].set_xlabel("time [s]")
    _suptitle(fig, "leg protraction angles (dot: last time step)", title)
    return _save(fig, stem, formats)


def footfall(
    analysis: gait.GaitAnalysis,
    stem: Path,
    *,
    span_s: float | None = DEFAULT_SPAN_S,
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
        span_s: show the last ``span_s`` seconds of the window (None: the whole window).
    """
    t = analysis.time_s
    show = _span(t, analysis.window, span_s)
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
    w = np.flatnonzero(analysis.window)
    shown = f"{float(t[idx[0]]):.1f}-{float(t[idx[-1]] + dt):.1f} s"
    whole = f"{float(t[w[0]]):.1f}-{float(t[w[-1]] + dt):.1f} s" if w.size else shown
    if shown != whole:
        ax.set_xlabel(f"time [s] (the last {span_s:g} s of the analysed window {whole})")
    what = f"footfall diagram, {shown} (bars: stance)"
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
    title: str = "",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Tripod order parameter R_tri in a sliding window over the whole run.

    The analysed window is shaded; ``r_tri_mean`` (the window's R_tri) is drawn as a line.
    """
    t = analysis.time_s
    fig = _figure()
    ax = fig.subplots()
    w = np.flatnonzero(analysis.window)
    ax.axvspan(float(t[w[0]]), float(t[w[-1]]), color="0.9", label="analysed window")
    ax.plot(
        t,
        analysis.r_tri_series,
        color="black",
        lw=1.2,
        label=f"R_tri, sliding {window_s:g} s window",
    )
    if r_tri_mean is not None and math.isfinite(r_tri_mean):
        ax.hlines(
            r_tri_mean,
            float(t[w[0]]),
            float(t[w[-1]]),
            colors="#d62728",
            ls="--",
            label=f"window mean {r_tri_mean:.3f}",
        )
    ax.set_ylim(0.0, 1.05)
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("R_tri [1]")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    _suptitle(fig, "tripod order parameter R_tri (1 = ideal tripod)", title)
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
    ax.set_xticks(x[::kx], [f"{v:g}" for v in vx[::kx]])
    ax.set_yticks(y[::ky], [f"{v:g}" for v in vy[::ky]])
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
    """A metric along one swept key: the mean over seeds, the min-max band, every run.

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
    runs = [np.asarray(v, dtype=float).ravel() for v in values]
    if x.ndim != 1 or x.size == 0 or len(runs) != x.size:
        raise ValueError(
            f"xs must be a non-empty 1-D array with one value list each, got {x.shape}"
        )
    n = np.array([r.size for r in runs])
    mean = np.array([r.mean() if r.size else np.nan for r in runs])
    lo = np.array([r.min() if r.size else np.nan for r in runs])
    hi = np.array([r.max() if r.size else np.nan for r in runs])
    fig = _figure()
    ax = fig.add_subplot()
    most = int(n.max()) if n.size else 0
    if most > 1:
        ax.fill_between(x, lo, hi, color="#1f77b4", alpha=0.2, lw=0, label="min-max over runs")
        px = np.concatenate([np.full(r.size, xv) for r, xv in zip(runs, x, strict=True)])
        ax.plot(px, np.concatenate(runs), "o", ms=3, color="0.35", alpha=0.7, label="each run")
    ax.plot(x, mean, "-o", color="#1f77b4", lw=1.8, ms=5, label="mean" if most > 1 else "value")
    if cap is not None:
        ax.axhline(cap[0], color="0.5", lw=1.0, ls="-.", label=f"cap {cap[0]:.3g} ({cap[1]})")
    if vline is not None:
        ax.axvline(vline[0], color="#d62728", lw=1.6, ls="--", label=vline[1])
    if marker is not None:
        ax.axvline(marker.x, color="black", lw=1.2, ls=":", label=marker.label)
    if x.size <= 12:
        ax.set_xticks(x, [f"{v:g}" for v in x])
    ax.set_xlabel(x_label)
    ax.set_ylabel(metric.split(" (", 1)[0])
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    missing = int(np.sum(n == 0))
    note = f" ({missing} point(s) without a completed run)" if missing else ""
    ax.set_title(f"{metric} over {x_label}{note}", fontsize=10)
    if caption:
        fig.supxlabel(f"each point: {caption}", fontsize=8, color="0.3")
    return _save(fig, Path(path), formats)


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


def robustness_ladder(
    groups: Mapping[
        str,
        tuple[
            Sequence[float],
            Sequence[float | None],
            Sequence[float | None],
            Sequence[float | None],
            Sequence[float],
        ],
    ],
    x_label: str,
    title: str,
    path: Path | str,
    *,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Speed and survival against difficulty: per group (e.g. fore-aft and lateral pushes)
    the median forward speed of the surviving runs with its 10-90 % band (left axis) and
    the fraction of runs that survived (right axis, dashed).

    Args:
        groups: name -> (levels, median speeds, 10th and 90th percentiles [BL/s] (None
            where no run survived), survival fractions 0..1).
        x_label: the level's axis label; title: the figure title.
    """
    fig = _figure()
    gs = fig.add_gridspec(2, 1, height_ratios=(3, 1.2))
    ax = fig.add_subplot(gs[0])
    surv = fig.add_subplot(gs[1], sharex=ax)
    colours = ("#1f77b4", "#d62728", "#2ca02c")
    for (name, (x, speed, lo, hi, alive)), colour in zip(groups.items(), colours, strict=False):
        xs = np.asarray(x, dtype=float)
        med = np.array([np.nan if v is None else v for v in speed], dtype=float)
        low = np.array([np.nan if v is None else v for v in lo], dtype=float)
        high = np.array([np.nan if v is None else v for v in hi], dtype=float)
        label = f" ({name})" if name else ""
        ax.fill_between(xs, low, high, color=colour, alpha=0.18, lw=0)
        ax.plot(xs, med, "-o", color=colour, ms=4, label=f"median speed{label}")
        surv.plot(
            xs,
            100 * np.asarray(alive, dtype=float),
            "--s",
            color=colour,
            ms=4,
            label=f"survived{label}",
        )
    ax.set_ylabel("forward speed [BL/s]")
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.tick_params(labelbottom=False)
    surv.set_ylabel("survived [%]", fontsize=8)
    surv.set_ylim(-5, 105)
    surv.set_xlabel(x_label)
    surv.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    fig.supxlabel(
        "speed over the surviving runs (band: 10th-90th percentile)", fontsize=8, color="0.3"
    )
    return _save(fig, Path(path), formats)
