"""Sample times, per-leg arrays and angles: the input checks and the circular statistics
that every stage of the gait metrics uses."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]
ComplexArray = npt.NDArray[np.complex128]

TWO_PI = 2.0 * math.pi


def wrap(angle_rad: npt.ArrayLike) -> FloatArray:
    """Wrap angles [rad] to (-pi, pi]; any shape."""
    a = np.asarray(angle_rad, dtype=float)
    return np.asarray(math.pi - np.mod(math.pi - a, TWO_PI), dtype=float)


def deg_0_360(angle_rad: float) -> float:
    """An angle [rad] as degrees in [0, 360) (NaN stays NaN)."""
    if not math.isfinite(angle_rad):
        return math.nan
    deg = math.degrees(angle_rad) % 360.0
    return 0.0 if deg >= 360.0 else deg


def check_time(time_s: npt.ArrayLike) -> FloatArray:
    """Sample times [s] as a float array of shape (n,), n >= 2, finite and strictly
    increasing (else ValueError)."""
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"time_s must have shape (n,) with n >= 2, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("time_s must be finite and strictly increasing")
    return t


def check_shape(name: str, arr: npt.ArrayLike, n: int, cols: int | None) -> FloatArray:
    """``arr`` as a float array of shape (n, cols) (any number of columns for None), else a
    ValueError naming ``name``."""
    a = np.asarray(arr, dtype=float)
    if a.ndim != 2 or a.shape[0] != n or (cols is not None and a.shape[1] != cols):
        want = f"({n}, {cols if cols is not None else 'm'})"
        raise ValueError(f"{name} must have shape {want}, got shape {a.shape}")
    return a


def sample_period(t: FloatArray) -> float:
    """The median sample interval [s] of sample times ``t``, shape (n,)."""
    return float(np.median(np.diff(t)))


def circular_mean(phase_diff_rad: FloatArray) -> tuple[float, float]:
    """Circular mean angle [rad] in (-pi, pi] and its resultant length of a 1-D array.

    NaN entries are ignored; (NaN, NaN) if none is finite.
    """
    d = phase_diff_rad[np.isfinite(phase_diff_rad)]
    if d.size == 0:
        return math.nan, math.nan
    z = complex(np.mean(np.exp(1j * d)))
    r = abs(z)
    return (float(wrap(math.atan2(z.imag, z.real))) if r > 0 else math.nan), r
