"""Figures of a search (``musclerun optimize``): its convergence over the generations and
where its candidates went in parameter space."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps

from musclerun.plots.figure import new_figure, panel_grid, save, suptitle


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
    fig = new_figure()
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
    suptitle(fig, f"search convergence: {label}", title)
    return save(fig, Path(path), formats)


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
    fig = new_figure()
    rows, cols = panel_grid(len(keys))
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
    suptitle(fig, f"search: parameters against {label}", title)
    return save(fig, Path(path), formats)
