"""Causal time series of a run, for the figures over time: the value at t uses only the
samples at or before t, so an event at t_e changes nothing drawn before t_e.

A centred window (the metrics' one-stride speed, ``gait.r_tri_series``) mixes samples
after t into the value at t, and the event phase (interpolated between a leg's touchdowns)
uses the next touchdown: both draw an event up to half a window or a stride early. The
figures therefore use

- :func:`causal_phase`: each leg's phase extrapolated from its last touchdown at the rate
  of its last complete stride, ``2 pi (k + min(1, (t - t_k) / (t_k - t_(k-1))))``;
  undefined before the second touchdown and once ``MAX_STRIDES_WITHOUT_TOUCHDOWN`` last
  stride periods pass without a touchdown (the leg stopped stepping);
- :func:`trailing_mean`, :func:`trailing_speed`: means and displacements over the window
  that ends at t.

The metrics (``r_tri``, the push recovery) keep their own definitions; these only draw.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]

# a leg's causal phase is undefined this many of its last stride periods after its last
# touchdown (it has missed a step: it no longer steps, or not yet again)
MAX_STRIDES_WITHOUT_TOUCHDOWN = 2.0


def causal_phase(time_s: npt.ArrayLike, touchdown_idx: Sequence[npt.ArrayLike]) -> FloatArray:
    """Causal phase per leg [rad] from the touchdown samples (see the module docstring).

    Args:
        time_s: sample times [s], shape (n,).
        touchdown_idx: per leg, the sample indices of its touchdowns (increasing).

    Returns:
        Shape (n, legs); NaN where undefined. It jumps to ``2 pi k`` at touchdown k and
        never uses a touchdown after t.
    """
    t = np.asarray(time_s, dtype=float)
    out = np.full((t.size, len(touchdown_idx)), np.nan)
    for j, idx in enumerate(touchdown_idx):
        td = np.asarray(idx, dtype=np.intp)
        if td.size < 2:
            continue
        times = t[td]
        k = np.searchsorted(td, np.arange(t.size), side="right") - 1  # last touchdown <= i
        ok = k >= 1
        kk = k[ok]
        period = times[kk] - times[kk - 1]
        frac = (t[ok] - times[kk]) / period
        phase = 2.0 * math.pi * (kk + np.minimum(frac, 1.0))
        phase[frac > MAX_STRIDES_WITHOUT_TOUCHDOWN] = np.nan
        out[ok, j] = phase
    return out


def trailing_mean(x: npt.ArrayLike, samples: int) -> FloatArray:
    """Mean of the finite values of ``x`` over the ``samples`` samples that end at each
    sample (itself included); NaN where fewer than half of them are finite (at the start
    of the run, or where the signal is undefined); shape (n,)."""
    v = np.asarray(x, dtype=float)
    w = max(1, int(samples))
    ok = np.isfinite(v)
    total = np.concatenate(([0.0], np.cumsum(np.where(ok, v, 0.0))))
    count = np.concatenate(([0], np.cumsum(ok.astype(np.int64))))
    i = np.arange(v.size)
    lo = np.maximum(0, i + 1 - w)
    s, c = total[i + 1] - total[lo], count[i + 1] - count[lo]
    full = i + 1 >= w
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(full & (c >= w / 2), s / np.maximum(c, 1), np.nan)


def trailing_speed(time_s: npt.ArrayLike, position_m: npt.ArrayLike, samples: int) -> FloatArray:
    """Horizontal speed [m/s] over the ``samples`` sample intervals that end at each sample,
    ``|xy(i) - xy(i - samples)| / (t(i) - t(i - samples))``; NaN for the first ``samples``
    samples; shape (n,)."""
    t = np.asarray(time_s, dtype=float)
    xy = np.asarray(position_m, dtype=float)[:, :2]
    w = max(1, int(samples))
    out = np.full(t.size, np.nan)
    if t.size > w:
        d = np.linalg.norm(xy[w:] - xy[:-w], axis=1)
        out[w:] = d / (t[w:] - t[:-w])
    return out


def active_order(
    phase_rad: npt.ArrayLike, offsets_rad: npt.ArrayLike, active: npt.ArrayLike
) -> FloatArray:
    """Instantaneous order of a phase pattern over the legs active at each sample,
    ``|mean_(j active) exp(i (theta_j - o_j))|`` [1]; NaN where an active leg's phase is
    undefined or no leg is active. With every leg active it is
    :func:`musclerun.analysis.robustness.phase_order`. Shapes (n, legs), (legs,),
    (n, legs) -> (n,)."""
    p = np.asarray(phase_rad, dtype=float)
    a = np.asarray(active, dtype=bool)
    z = np.exp(1j * (p - np.asarray(offsets_rad, dtype=float)))
    n_active = np.count_nonzero(a, axis=1)
    total = np.sum(np.where(a, z, 0.0), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        order = np.abs(total) / n_active
    return np.asarray(np.where(n_active > 0, order, np.nan), dtype=float)
