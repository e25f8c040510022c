"""Leg phases: touchdown and lift-off events, the event phase between touchdowns, the
analytic (Hilbert) phase of the protraction, the relative phases between legs and the phase
relation of two signals."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from musclerun.gait.settings import GaitSettings
from musclerun.gait.signals import (
    TWO_PI,
    ComplexArray,
    FloatArray,
    IntArray,
    check_shape,
    check_time,
    circular_mean,
    sample_period,
    wrap,
)


def events(stance: npt.ArrayLike) -> tuple[list[IntArray], list[IntArray]]:
    """Touchdown (swing -> stance) and lift-off (stance -> swing) sample indices per leg.

    Args:
        stance: stance per leg, shape (n, legs).

    Returns:
        (touchdowns, liftoffs): per leg, the index of the first stance (resp. swing) sample
        after each transition, increasing.
    """
    s = np.asarray(stance, dtype=bool)
    if s.ndim != 2:
        raise ValueError(f"stance must have shape (n, legs), got shape {s.shape}")
    td = [np.flatnonzero(~s[:-1, j] & s[1:, j]) + 1 for j in range(s.shape[1])]
    lo = [np.flatnonzero(s[:-1, j] & ~s[1:, j]) + 1 for j in range(s.shape[1])]
    return td, lo


def event_phase(time_s: npt.ArrayLike, touchdown_times: Sequence[npt.ArrayLike]) -> FloatArray:
    """Event phase per leg: theta = 2 pi (k + (t - t_k) / (t_(k+1) - t_k)) between touchdowns.

    Args:
        time_s: sample times [s], shape (n,).
        touchdown_times: per leg, increasing touchdown times [s].

    Returns:
        Unwrapped phase [rad], shape (n, legs); 0 at each leg's first touchdown, NaN before
        the first and after the last touchdown (and everywhere with fewer than 2).
    """
    t = check_time(time_s)
    out = np.full((t.size, len(touchdown_times)), np.nan)
    for j, td_like in enumerate(touchdown_times):
        td = np.asarray(td_like, dtype=float)
        if td.size < 2:
            continue
        inside = (t >= td[0]) & (t <= td[-1])
        out[inside, j] = np.interp(t[inside], td, TWO_PI * np.arange(td.size))
    return out


Band = tuple[float, float, float]  # (low [Hz], high [Hz], sampling rate [Hz])


def _pass_band(fs_hz: float, freq_hz: float, rel_halfwidth: float) -> Band | None:
    """The pass band around freq_hz (low, high, fs) [Hz], or None if the band is invalid."""
    nyq = 0.5 * fs_hz
    low = freq_hz * (1.0 - rel_halfwidth)
    high = min(freq_hz * (1.0 + rel_halfwidth), 0.9 * nyq)
    if not (0.0 < low < high):
        return None
    return (low, high, fs_hz)


def _band_gain(freq_hz: FloatArray, band: Band) -> FloatArray:
    """Zero-phase band-pass gain: 1 inside [low, high], cosine-tapered to 0 over a quarter
    of the band width on either side (a smooth edge keeps the filter from ringing)."""
    low, high, _ = band
    taper = 0.25 * (high - low)
    f = np.abs(freq_hz)
    gain = np.zeros_like(f)
    gain[(f >= low) & (f <= high)] = 1.0
    for edge, outside in (
        (low, (f < low) & (f > low - taper)),
        (high, (f > high) & (f < high + taper)),
    ):
        gain[outside] = np.cos(0.5 * np.pi * np.abs(f[outside] - edge) / taper) ** 2
    return gain


def _analytic_weight(n: int, band: Band | None) -> FloatArray:
    """The spectral weight that makes the analytic signal of n samples (see
    :func:`_hilbert_phases`)."""
    fs = band[2] if band is not None else 1.0
    freq = np.asarray(np.fft.fftfreq(n, d=1.0 / fs), dtype=np.float64)
    weight = np.zeros(n)
    weight[freq > 0] = 2.0
    weight[0] = 1.0
    if n % 2 == 0:
        weight[n // 2] = 1.0
    if band is not None:
        weight *= _band_gain(freq, band)
    return weight


def _hilbert_phases(x: FloatArray, band: Band | None) -> FloatArray:
    """Unwrapped phase [rad] of the analytic signal of each centred signal, a row of the
    C-contiguous ``x`` (signals, n), n >= 1.

    The analytic signal is computed with the FFT (positive frequencies doubled, negative
    ones removed, as scipy.signal.hilbert does); with a band, the spectrum is also
    weighted by a zero-phase band-pass gain. All NaN for a flat signal. The rows go through
    numpy together, each as it would alone (the same sums, transforms and unwrapping).
    """
    n = x.shape[1]
    xc = x - (np.add.reduce(x, axis=1) / np.intp(n))[:, None]  # each row's np.mean
    scale = np.max(np.abs(xc), axis=1)
    flat = ~np.isfinite(scale) | (scale <= 1e-12 * np.maximum(1.0, np.max(np.abs(x), axis=1)))
    out = np.full(x.shape, np.nan)
    if not flat.all():
        spectrum = np.fft.fft(xc[~flat], axis=1) * _analytic_weight(n, band)
        out[~flat] = np.unwrap(np.angle(np.fft.ifft(spectrum, axis=1)), axis=1)
    return out


def analytic_phase(
    time_s: npt.ArrayLike,
    protraction: npt.ArrayLike,
    stride_freq_hz: float,
    rel_halfwidth: float = GaitSettings.band_rel_halfwidth,
    trim_cycles: float = 1.0,
) -> FloatArray:
    """Analytic-signal (Hilbert) phase of the protraction angle per leg.

    Each leg's signal is centred, band-passed (order-2 Butterworth, zero phase, from
    ``f (1 - rel_halfwidth)`` to ``f (1 + rel_halfwidth)``), Hilbert transformed and
    unwrapped; ``trim_cycles`` stride periods at each end are set to NaN. Phase 0 is at
    maximal protraction (foot forward, near touchdown). The phase is biased on asymmetric
    waveforms: prefer :func:`event_phase`.

    Args:
        time_s: sample times [s], shape (n,).
        protraction: protraction angle per leg [rad], shape (n, legs).
        stride_freq_hz: stride frequency f [Hz]; NaN or <= 0 gives an all-NaN result.

    Returns:
        Unwrapped phase [rad], shape (n, legs).
    """
    t = check_time(time_s)
    p = check_shape("protraction", protraction, t.size, None)
    out = np.full(p.shape, np.nan)
    if not (math.isfinite(stride_freq_hz) and stride_freq_hz > 0):
        return out
    fs = 1.0 / sample_period(t)
    band = _pass_band(fs, stride_freq_hz, rel_halfwidth)
    if band is None:
        return out
    out[:] = _hilbert_phases(np.ascontiguousarray(p.T), band).T
    trim = int(round(trim_cycles * fs / stride_freq_hz))
    if 2 * trim >= t.size:
        return np.full(p.shape, np.nan)
    if trim > 0:
        out[:trim] = np.nan
        out[-trim:] = np.nan
    return out


def relative_phase_matrix(phase_rad: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Circular-mean relative phases and phase-locking values between all legs.

    ``phi_ij(t) = wrap(theta_j(t) - theta_i(t))`` (lead of j over i) over the samples where
    both phases are defined.

    Args:
        phase_rad: phase per leg [rad], shape (n, legs), NaN where undefined.

    Returns:
        (mean_rad, plv): each shape (legs, legs); mean in (-pi, pi], PLV in [0, 1]; NaN for
        pairs without a common defined sample.
    """
    return relative_phase_matrix_of_phasors(np.exp(1j * np.asarray(phase_rad, dtype=float)))


def relative_phase_matrix_of_phasors(phasors: ComplexArray) -> tuple[FloatArray, FloatArray]:
    """:func:`relative_phase_matrix` of the unit phasors ``exp(i theta)``, shape (n, legs)
    (NaN where the phase is undefined)."""
    n, k = phasors.shape[0], phasors.shape[1]
    angle = np.full((k, k), np.nan)  # of the mean resultant, before wrapping
    plv = np.full((k, k), np.nan)
    z = np.ascontiguousarray(phasors.T)  # a leg per row
    for i in range(k):
        # row j: phi_ij per sample, the values circular_mean gets for the pair (i, j), and
        # their exp(i phi) (NaN where phi is): the mean of the defined ones is its resultant
        phi = np.angle(z * np.conj(z[i]))
        unit = np.exp(1j * phi)
        finite = np.isfinite(phi)
        defined = finite.sum(axis=1)
        for j in range(k):
            if defined[j] == 0:
                continue
            resultant = complex(np.mean(unit[j] if defined[j] == n else unit[j][finite[j]]))
            plv[i, j] = abs(resultant)
            if plv[i, j] > 0:
                angle[i, j] = math.atan2(resultant.imag, resultant.real)
    return wrap(angle), plv


@dataclass(frozen=True)
class PhaseRelation:
    """Phase relation of two signals (see :func:`relative_phase`).

    Attributes:
        lag_deg: circular mean of theta_a - theta_b [deg] in (-180, 180]; positive = b lags a.
        plv: phase-locking value |mean exp(i (theta_a - theta_b))| in [0, 1].
    """

    lag_deg: float
    plv: float


def relative_phase(
    sig_a: npt.ArrayLike,
    sig_b: npt.ArrayLike,
    time_s: npt.ArrayLike,
    freq_hz: float | None = None,
    trim_fraction: float = 0.1,
) -> PhaseRelation:
    """Mean phase lag of b behind a and their phase-locking value, from Hilbert phases.

    Both signals are centred (and band-passed around ``freq_hz`` if given), Hilbert
    transformed, and ``trim_fraction`` of the samples at each end is dropped. The lag is
    the circular mean of ``theta_a - theta_b``: positive means b lags a (b = sin(w t - pi/2)
    lags a = sin(w t) by +90 deg); anti-phase gives +-180 (reported in (-180, 180]).

    Args:
        sig_a, sig_b: shape (n,), any unit.
        time_s: sample times [s], shape (n,).
        freq_hz: optional centre frequency of an order-2 band-pass (relative half-width 0.5).

    Returns:
        PhaseRelation(lag_deg, plv); NaN for a flat signal.
    """
    t = check_time(time_s)
    a = np.asarray(sig_a, dtype=float)
    b = np.asarray(sig_b, dtype=float)
    if a.shape != t.shape or b.shape != t.shape:
        raise ValueError(f"sig_a and sig_b must have shape {t.shape}, got {a.shape}, {b.shape}")
    band = None
    if freq_hz is not None:
        band = _pass_band(1.0 / sample_period(t), freq_hz, GaitSettings.band_rel_halfwidth)
    phase_a, phase_b = _hilbert_phases(np.stack([a, b]), band)
    diff = phase_a - phase_b
    trim = int(trim_fraction * t.size)
    diff = diff[trim : t.size - trim]
    lag, plv = circular_mean(diff)
    if not math.isfinite(lag):
        return PhaseRelation(math.nan, math.nan)
    return PhaseRelation(math.degrees(lag), plv)
