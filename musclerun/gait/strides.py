"""Strides and rhythm of single legs: stride periods and duty factors from the touchdowns,
the complete swings, and the amplitude and frequency of an oscillating signal (the
protraction rhythm that sets the stride period)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from musclerun.gait.signals import FloatArray, check_shape, check_time


@dataclass(frozen=True)
class LegStrides:
    """Stride statistics of one leg from the touchdowns inside the window.

    Attributes:
        periods_s: stride periods T_k [s], shape (n_strides,).
        duty_factors: stance time / stride period per stride, shape (n_strides,).
        frequency_hz: 1 / median(T) [Hz] (NaN with no complete stride).
        duty_factor_median: median duty factor (NaN with no complete stride).
        duty_factor_mean: mean duty factor (NaN with no complete stride).
    """

    periods_s: FloatArray
    duty_factors: FloatArray
    frequency_hz: float
    duty_factor_median: float
    duty_factor_mean: float


def leg_strides(
    time_s: npt.ArrayLike, stance: npt.ArrayLike, i0: int = 0, i1: int | None = None
) -> LegStrides:
    """Stride periods, frequency and duty factors of one leg from its touchdowns in [i0, i1).

    A stride runs from one touchdown to the next, both inside the window; its duty factor is
    the fraction of its samples in stance.

    Args:
        time_s: sample times [s], shape (n,).
        stance: stance of one leg, shape (n,).
        i0, i1: window as a sample index range (default: everything).
    """
    t = np.asarray(time_s, dtype=float)
    s = np.asarray(stance, dtype=bool)
    stop = s.size if i1 is None else i1
    td = np.flatnonzero(~s[:-1] & s[1:]) + 1
    td = td[(td >= i0) & (td < stop)]
    if td.size < 2:
        empty = np.zeros(0)
        return LegStrides(empty, empty, math.nan, math.nan, math.nan)
    periods = np.diff(t[td])
    cum = np.concatenate(([0], np.cumsum(s)))
    duty = (cum[td[1:]] - cum[td[:-1]]) / np.diff(td)
    return LegStrides(
        periods_s=periods,
        duty_factors=duty.astype(float),
        frequency_hz=float(1.0 / np.median(periods)),
        duty_factor_median=float(np.median(duty)),
        duty_factor_mean=float(np.mean(duty)),
    )


def swings(time_s: npt.ArrayLike, stance: npt.ArrayLike) -> FloatArray:
    """Complete swings of one leg as time intervals [t(lift-off), t(touchdown)) [s].

    Args:
        time_s: sample times [s], shape (n,).
        stance: stance of one leg, shape (n,).

    Returns:
        Shape (k, 2): start and end time of each swing that lifts off and touches down
        inside the record.
    """
    t = np.asarray(time_s, dtype=float)
    s = np.asarray(stance, dtype=bool)
    lo = np.flatnonzero(s[:-1] & ~s[1:]) + 1
    td = np.flatnonzero(~s[:-1] & s[1:]) + 1
    if lo.size == 0 or td.size == 0:
        return np.zeros((0, 2))
    nxt = np.searchsorted(td, lo, side="right")
    ok = nxt < td.size
    return np.stack((t[lo[ok]], t[td[nxt[ok]]]), axis=1)


@dataclass(frozen=True)
class Oscillation:
    """Summary of one oscillating signal (see :func:`oscillation`).

    Attributes:
        amplitude: half the 2nd-to-98th percentile range, in the signal's unit.
        frequency_hz: from the upward crossings of the centred signal [Hz] (NaN if < 1 cycle
            or the amplitude is not above the minimum: nothing oscillates).
        amplitude_ratio: amplitude of the second half of the window / first half (NaN when
            the amplitude is not above the minimum).
        sustained: at least two cycles, amplitude above the minimum and a ratio not below
            the sustain threshold (it does not decay).
    """

    amplitude: float
    frequency_hz: float
    amplitude_ratio: float
    sustained: bool


def _half_range(x: FloatArray) -> float:
    """Half the 2nd-to-98th percentile range of a 1-D array (NaN if it is empty)."""
    if x.size == 0:
        return math.nan
    p2, p98 = np.percentile(x, [2.0, 98.0])
    return 0.5 * float(p98 - p2)


def oscillation(
    signal: npt.ArrayLike,
    time_s: npt.ArrayLike,
    sustain_ratio: float = 0.8,
    min_amplitude: float = 0.0,
) -> Oscillation:
    """Amplitude, frequency and persistence of one oscillating signal.

    Amplitude = half the 2nd-to-98th percentile range (0.998 A for a sinusoid of amplitude
    A). Frequency: the signal is centred on the middle of that range and its upward
    crossings of +amplitude/4 after a visit below -amplitude/4 are timed (linear
    interpolation); f = (crossings - 1) / (last - first crossing time). A signal whose
    amplitude is not above ``min_amplitude`` does not oscillate: its frequency and amplitude
    ratio are NaN (the crossings of a still signal only time its numerical noise).
    Sustained = at least two cycles, amplitude > ``min_amplitude`` and the amplitude of the
    second half of the samples is at least ``sustain_ratio`` times that of the first half.

    Args:
        signal: shape (n,), any unit.
        time_s: sample times [s], shape (n,).
    """
    t = check_time(time_s)
    x = np.asarray(signal, dtype=float)
    if x.shape != t.shape:
        raise ValueError(f"signal must have shape {t.shape}, got shape {x.shape}")
    return _oscillations_of(x[:, None], t, sustain_ratio, min_amplitude)[0]


def _oscillations_of(
    x: FloatArray, t: FloatArray, sustain_ratio: float, min_amplitude: float
) -> list[Oscillation]:
    """:func:`oscillation` of each column of ``x`` (n, signals), ``t`` checked; the
    crossings of the oscillating columns are found together, each as on its own."""
    p2, p98 = zip(*(np.percentile(x[:, j], [2.0, 98.0]) for j in range(x.shape[1])), strict=True)
    amps = [0.5 * float(hi - lo) for lo, hi in zip(p2, p98, strict=True)]  # _half_range
    half = x.shape[0] // 2
    ratios = []
    for j, amp in enumerate(amps):
        a1, a2 = _half_range(x[:half, j]), _half_range(x[half:, j])
        ratios.append(a2 / a1 if a1 > 0 and amp > max(min_amplitude, 0.0) else math.nan)
    freqs = [math.nan] * len(amps)
    n_cycles = [0] * len(amps)
    moving = [j for j, amp in enumerate(amps) if amp > max(min_amplitude, 0.0)]
    if moving:
        xc = x[:, moving] - np.array([0.5 * (p2[j] + p98[j]) for j in moving])
        h = np.array([0.25 * amps[j] for j in moving])
        state = np.where(xc > h, 1, np.where(xc < -h, -1, 0))
        idx = np.where(state != 0, np.arange(x.shape[0])[:, None], -1)
        idx = np.maximum.accumulate(idx, axis=0)
        held = np.where(idx >= 0, np.take_along_axis(state, np.maximum(idx, 0), axis=0), 0)
        ups = (held[:-1] == -1) & (held[1:] == 1)
        for c, j in enumerate(moving):
            up = np.flatnonzero(ups[:, c]) + 1
            if up.size >= 2:
                x0, x1 = xc[up - 1, c], xc[up, c]
                cross = t[up - 1] + (h[c] - x0) / (x1 - x0) * (t[up] - t[up - 1])
                n_cycles[j] = up.size - 1
                freqs[j] = n_cycles[j] / float(cross[-1] - cross[0])
    return [
        Oscillation(
            amp,
            freq,
            ratio,
            bool(
                cycles >= 2
                and amp > min_amplitude
                and math.isfinite(ratio)
                and ratio >= sustain_ratio
            ),
        )
        for amp, freq, ratio, cycles in zip(amps, freqs, ratios, n_cycles, strict=True)
    ]


def protraction_frequency(
    time_s: npt.ArrayLike, protraction_rad: npt.ArrayLike, min_amplitude_rad: float
) -> float:
    """Median over legs of the protraction oscillation frequency [Hz] (:func:`oscillation`).

    Legs whose amplitude is not above ``min_amplitude_rad`` or that complete less than one
    cycle are left out; NaN if no leg oscillates.

    Args:
        time_s: sample times [s], shape (n,).
        protraction_rad: protraction angle per leg [rad], shape (n, legs).
    """
    return median_frequency(protraction_oscillations(time_s, protraction_rad, min_amplitude_rad))


def protraction_oscillations(
    time_s: npt.ArrayLike, protraction_rad: npt.ArrayLike, min_amplitude_rad: float
) -> list[Oscillation]:
    """:func:`oscillation` of each leg's protraction angle, shape (n, legs)."""
    t = check_time(time_s)
    prot = check_shape("protraction_rad", protraction_rad, t.size, None)
    return _oscillations_of(prot, t, 0.8, min_amplitude_rad)


def median_frequency(oscillations: Sequence[Oscillation]) -> float:
    """The median frequency [Hz] of the oscillating signals (NaN if none oscillates)."""
    finite = [
        o.frequency_hz for o in oscillations if math.isfinite(o.frequency_hz) and o.frequency_hz > 0
    ]
    return float(np.median(finite)) if finite else math.nan
