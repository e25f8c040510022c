"""The hexapod's tripod metrics (legs in ``LEGS`` order): the tripod order parameters R_tri,
R_A, R_B and the phase between the tripods, R_tri over time, the per-sample gait classes and
the tripod coordination strength (TCS)."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from musclerun.gait.legs import LEGS, N_LEGS, TETRAPOD_PAIRS, TRIPOD_A, TRIPOD_B
from musclerun.gait.signals import (
    TWO_PI,
    ComplexArray,
    FloatArray,
    IntArray,
    check_time,
    circular_mean,
    sample_period,
)
from musclerun.gait.strides import swings

GAIT_CLASSES: tuple[str, ...] = ("tripod", "tetrapod", "grounded", "airborne", "other")
_LEG_INDEX = {leg: i for i, leg in enumerate(LEGS)}


@dataclass(frozen=True)
class TripodOrder:
    """Tripod order parameters (dimensionless) and the phase between the tripods [rad].

    ``r_tri``, ``r_a``, ``r_b`` are 0 where no sample has all phases defined;
    ``tripod_phase_rad`` (circular mean of arg Z_A - arg Z_B, in [0, 2 pi); ideal pi) is NaN
    then. ``defined_fraction`` is the fraction of samples with all six phases defined.
    """

    r_tri: float
    r_a: float
    r_b: float
    tripod_phase_rad: float
    defined_fraction: float


def tripod_order(phase_rad: npt.ArrayLike) -> TripodOrder:
    """Tripod order parameters over the samples where all six phases are defined.

    ``R_tri = mean_t |(1/6) sum_j s_j exp(i theta_j)|`` (s = +1 for tripod A, -1 for B),
    ``R_A = mean_t |mean_{j in A} exp(i theta_j)|``, R_B likewise, and the phase between the
    tripods = circular mean of ``arg Z_A - arg Z_B`` in [0, 2 pi) (ideal pi).

    Args:
        phase_rad: phase per leg [rad], shape (n, 6), NaN where undefined.
    """
    th = np.asarray(phase_rad, dtype=float)
    if th.ndim != 2 or th.shape[1] != N_LEGS:
        raise ValueError(f"phase_rad must have shape (n, {N_LEGS}), got shape {th.shape}")
    defined = np.all(np.isfinite(th), axis=1)
    frac = float(np.count_nonzero(defined) / th.shape[0]) if th.shape[0] else 0.0
    return tripod_order_of_phasors(np.exp(1j * th[defined]), frac)


def tripod_order_of_phasors(phasors: ComplexArray, defined_fraction: float) -> TripodOrder:
    """:func:`tripod_order` of the unit phasors ``exp(i theta)`` of the samples with all
    six phases defined, shape (n, 6) (n may be 0), and the fraction of such samples."""
    if phasors.shape[0] == 0:
        return TripodOrder(0.0, 0.0, 0.0, math.nan, defined_fraction)
    ia = [_LEG_INDEX[leg] for leg in TRIPOD_A]
    ib = [_LEG_INDEX[leg] for leg in TRIPOD_B]
    za = phasors[:, ia].mean(axis=1)
    zb = phasors[:, ib].mean(axis=1)
    r_tri = float(np.mean(np.abs(0.5 * (za - zb))))
    diff = np.angle(za * np.conj(zb))
    ok = (np.abs(za) > 1e-9) & (np.abs(zb) > 1e-9)
    phase, _ = circular_mean(diff[ok]) if np.any(ok) else (math.nan, math.nan)
    return TripodOrder(
        r_tri=r_tri,
        r_a=float(np.mean(np.abs(za))),
        r_b=float(np.mean(np.abs(zb))),
        tripod_phase_rad=float(np.mod(phase, TWO_PI)) if math.isfinite(phase) else math.nan,
        defined_fraction=defined_fraction,
    )


def r_tri_series(time_s: npt.ArrayLike, phase_rad: npt.ArrayLike, window_s: float) -> FloatArray:
    """R_tri in a centred sliding window, for the settling plot.

    The instantaneous ``|(1/6) sum_j s_j exp(i theta_j)|`` (NaN unless all six phases are
    defined) is averaged over the defined samples within +-window_s/2.

    Args:
        time_s: sample times [s], shape (n,).
        phase_rad: phase per leg [rad], shape (n, 6).
        window_s: window width [s].

    Returns:
        Shape (n,); NaN where the window holds no defined sample.
    """
    t = check_time(time_s)
    return r_tri_series_of_phasors(t, np.exp(1j * np.asarray(phase_rad, dtype=float)), window_s)


def r_tri_series_of_phasors(t: FloatArray, phasors: ComplexArray, window_s: float) -> FloatArray:
    """:func:`r_tri_series` of the unit phasors ``exp(i theta)``, shape (n, 6) (NaN where
    the phase is undefined)."""
    signs = np.array([1.0 if leg in TRIPOD_A else -1.0 for leg in LEGS])
    inst = np.abs(phasors @ signs) / N_LEGS  # NaN where any phase is undefined
    ok = np.isfinite(inst)
    w = max(1, int(round(window_s / sample_period(t))))
    kernel = np.ones(w)
    total = np.convolve(np.where(ok, inst, 0.0), kernel, mode="same")
    count = np.convolve(ok.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0.5, total / np.maximum(count, 1.0), np.nan)


def gait_class_fractions(stance: npt.ArrayLike) -> dict[str, float]:
    """Fraction of samples in each per-sample gait class of the stance pattern.

    tripod: the swinging legs are exactly tripod A or exactly tripod B; tetrapod: exactly
    two legs swing and they are one of ``TETRAPOD_PAIRS``; grounded: all six in stance;
    airborne: none in stance; other: anything else.

    Args:
        stance: stance per leg, shape (n, 6), legs in ``LEGS`` order.

    Returns:
        {class: fraction} for the classes in ``GAIT_CLASSES`` (fractions sum to 1; all 0 for
        an empty input).
    """
    s = np.asarray(stance, dtype=bool)
    if s.ndim != 2 or s.shape[1] != N_LEGS:
        raise ValueError(f"stance must have shape (n, {N_LEGS}), got shape {s.shape}")
    if s.shape[0] == 0:
        return {c: 0.0 for c in GAIT_CLASSES}
    bits = 1 << np.arange(N_LEGS)
    code = (~s).astype(np.int64) @ bits  # bit j set = leg j in swing

    def mask(legs: Sequence[str]) -> int:
        return sum(1 << _LEG_INDEX[leg] for leg in legs)

    table = np.full(1 << N_LEGS, GAIT_CLASSES.index("other"))
    for pair in TETRAPOD_PAIRS:
        table[mask(pair)] = GAIT_CLASSES.index("tetrapod")
    table[mask(TRIPOD_A)] = GAIT_CLASSES.index("tripod")
    table[mask(TRIPOD_B)] = GAIT_CLASSES.index("tripod")
    table[0] = GAIT_CLASSES.index("grounded")
    table[mask(LEGS)] = GAIT_CLASSES.index("airborne")
    counts = np.bincount(table[code], minlength=len(GAIT_CLASSES))
    return {c: float(counts[i] / s.shape[0]) for i, c in enumerate(GAIT_CLASSES)}


@dataclass(frozen=True)
class TcsResult:
    """Tripod coordination strength (Wosnitza et al. 2013).

    Attributes:
        values: TCS of each considered tripod step, shape (n_steps,), in [0, 1].
        steps: number of tripod steps considered (both tripods).
        qualifying_steps: number of steps with t2 > 0 (all three legs in swing together).
        mean: mean TCS over the considered steps (NaN if none).
    """

    values: FloatArray
    steps: int
    qualifying_steps: int
    mean: float


def _match_swings(refs: FloatArray, cand: FloatArray, max_mid_distance_s: float) -> IntArray:
    """Per reference swing (a row of ``refs``), the index of the candidate swing grouped
    with it, or -1.

    The candidate overlapping the reference most wins (the first of equals); with no
    overlap, the one whose midpoint is nearest, if within ``max_mid_distance_s``.
    """
    if cand.shape[0] == 0:
        return np.full(refs.shape[0], -1, dtype=np.intp)
    rows = np.arange(refs.shape[0])
    overlap = np.minimum(refs[:, 1:], cand[:, 1]) - np.maximum(refs[:, :1], cand[:, 0])
    most = np.argmax(overlap, axis=1)
    mid_dist = np.abs(0.5 * (cand[:, 0] + cand[:, 1]) - 0.5 * (refs[:, :1] + refs[:, 1:]))
    nearest = np.argmin(mid_dist, axis=1)
    near = np.where(mid_dist[rows, nearest] <= max_mid_distance_s, nearest, -1)
    return np.where(overlap[rows, most] > 0, most, near)


def tripod_coordination_strength(
    time_s: npt.ArrayLike,
    stance: npt.ArrayLike,
    start_s: float | None = None,
    end_s: float | None = None,
) -> TcsResult:
    """Tripod coordination strength (Wosnitza et al. 2013) over both tripods.

    Tripod steps are grouped explicitly: for tripod A the reference leg is L1, for B it is
    R1 (the first leg listed in ``TRIPOD_A`` / ``TRIPOD_B``). Each complete swing of the
    reference leg lying inside [start_s, end_s] is one candidate step; for each of the two
    other legs of that tripod the swing that overlaps it most is taken, or, if none
    overlaps, the swing whose midpoint is nearest, provided it is within half the reference
    leg's median stride period (median over all legs if the reference leg has none). A step
    is *considered* only if both other legs have such a swing. Over the three swings:
    ``t1 = max(ends) - min(starts)``, ``t2 = max(0, min(ends) - max(starts))``,
    ``TCS = t2 / t1``; a step *qualifies* if t2 > 0.

    Args:
        time_s: sample times [s], shape (n,).
        stance: stance per leg, shape (n, 6).
        start_s, end_s: window [s] (default: the whole record).
    """
    t = check_time(time_s)
    s = np.asarray(stance, dtype=bool)
    if s.shape != (t.size, N_LEGS):
        raise ValueError(f"stance must have shape ({t.size}, {N_LEGS}), got shape {s.shape}")
    lo_s = t[0] if start_s is None else float(start_s)
    hi_s = t[-1] if end_s is None else float(end_s)
    leg_swings = [swings(t, s[:, j]) for j in range(N_LEGS)]

    def period_of(j: int) -> float:
        """Median stride period of leg j [s] (NaN with fewer than two touchdowns)."""
        td = np.flatnonzero(~s[:-1, j] & s[1:, j]) + 1
        return float(np.median(np.diff(t[td]))) if td.size >= 2 else math.nan

    @functools.cache
    def fallback_period() -> float:
        """The median over the legs of their periods (asked for only when needed)."""
        finite_periods = [p for p in map(period_of, range(N_LEGS)) if math.isfinite(p)]
        return float(np.median(finite_periods)) if finite_periods else math.nan

    values: list[float] = []
    for tripod in (TRIPOD_A, TRIPOD_B):
        ref_j, *other_j = (_LEG_INDEX[leg] for leg in tripod)
        period = period_of(ref_j)
        if not math.isfinite(period):
            period = fallback_period()
        if not math.isfinite(period):
            continue
        refs = leg_swings[ref_j]
        refs = refs[~((refs[:, 0] < lo_s) | (refs[:, 1] > hi_s))]
        matches = [_match_swings(refs, leg_swings[j], 0.5 * period) for j in other_j]
        grouped = np.all([m >= 0 for m in matches], axis=0)
        others = [leg_swings[j][m[grouped]] for j, m in zip(other_j, matches, strict=True)]
        # a step: the swing [start, end] of each leg of the tripod
        for step in zip(refs[grouped].tolist(), *(o.tolist() for o in others), strict=True):
            starts = [start for start, _ in step]
            ends = [end for _, end in step]
            t1 = max(ends) - min(starts)
            t2 = max(0.0, min(ends) - max(starts))
            values.append(t2 / t1 if t1 > 0 else 0.0)
    arr = np.asarray(values, dtype=float)
    return TcsResult(
        values=arr,
        steps=int(arr.size),
        qualifying_steps=int(np.count_nonzero(arr > 0)),
        mean=float(arr.mean()) if arr.size else math.nan,
    )
