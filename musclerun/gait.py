"""Gait metrics of a legged robot on plain numpy arrays (definitions: ``docs/metrics.md``).

No file I/O, no plotting, no mujoco import: the analysis layer extracts the arrays from a log
and passes them in. Conventions used throughout:

- A per-leg array has its legs on the last axis, shape ``(n, legs)``, in the order of the
  ``legs`` names given to :func:`analyse_gait` (default the hexapod's
  ``LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")``). Relative phases are taken against the
  first leg. The tripod metrics (R_tri, TCS, per-sample gait classes) exist only for the
  hexapod's six legs in ``LEGS`` order: tripod A = {L1, R2, L3}, tripod B = {R1, L2, R3}.
- Gait templates are per leg count (``TEMPLATE_SETS``), with the legs in the set's role
  order: the hexapod's ``LEGS``; a quadruped's ``QUADRUPED_LEGS = ("LF", "RF", "LH", "RH")``
  (left fore, right fore, left hind, right hind). Other leg counts have no templates.
- ``time_s`` is the sample time [s], shape ``(n,)``, strictly increasing and (nearly)
  uniformly sampled.
- Stance is ``True`` while the foot carries load; swing is ``~stance``. A touchdown is the
  first stance sample after swing, a lift-off the first swing sample after stance. A swing is
  the time interval ``[t(lift-off), t(touchdown))``.
- Leg phase theta [rad] is 0 at touchdown and grows by 2 pi per stride (event phase).
- Relative phase between legs: ``phi_ij = wrap(theta_j - theta_i)``, i.e. the phase *lead*
  of leg j over leg i; it is reported in degrees in ``[0, 360)``, like the template offsets
  (cycles x 360). With this convention the wave template ``0, 1/6, ..., 5/6`` is a
  back-to-front metachronal wave (L3 steps before L2 before L1).
- The single-pair helper :func:`relative_phase` instead reports the *lag* of b behind a in
  ``(-180, 180]`` (positive = b lags a), as used for antagonist pairs.
- Undefined quantities are NaN in arrays and ``None`` in the metrics dict, which is plain
  JSON (``json.dumps(metrics, allow_nan=False)`` succeeds).
"""

from __future__ import annotations

import functools
import heapq
import itertools
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]
ComplexArray = npt.NDArray[np.complex128]


def _mean(x: npt.NDArray[Any]) -> Any:
    """``np.mean(x)`` of a non-empty 1-D float64 or complex128 array, bit for bit: the same
    sum (``np.add.reduce``, pairwise) divided by the count as a numpy integer, as numpy's
    ``_mean`` does, without its Python layers (a few microseconds a call, which add up over
    the many short arrays of one analysis)."""
    return np.add.reduce(x) / np.intp(x.size)


# np.median, np.percentile and np.nanpercentile import numpy.ma on their first call (it
# checks for masked arrays), some 10 ms of a ``musclerun analyze`` run. These three give
# exactly numpy's result (the same partition, mean and interpolation) for the inputs the
# analysis passes (finite float64 values); any other input goes to numpy itself.


def np_median(x: npt.ArrayLike) -> Any:
    """``np.median(x)`` (no ``axis``); numpy's own steps for a finite float64 array."""
    a = np.asanyarray(x)
    if type(a) is not np.ndarray or a.dtype != np.float64 or a.ndim == 0 or a.size == 0:
        return np.median(a)
    sz = a.size
    kth = [sz // 2 - 1, sz // 2, -1] if sz % 2 == 0 else [(sz - 1) // 2, -1]
    part = np.partition(a, kth, axis=None)
    index = sz // 2
    middle = part[index : index + 1] if sz % 2 else part[index - 1 : index + 1]
    last = part.take(-1, axis=0)
    if np.isnan(last):  # NaNs sort last; numpy's median is then that NaN
        return last
    return _mean(middle)


def np_percentile(x: npt.ArrayLike, q: Sequence[float]) -> Any:
    """``np.percentile(x, q)`` (no ``axis``, q a sequence, linear method); numpy's own steps
    for a finite float64 array."""
    a = np.asanyarray(x)
    if type(a) is not np.ndarray or a.dtype != np.float64 or a.size == 0:
        return np.percentile(a, q)
    if not np.isfinite(a).all():
        return np.percentile(a, q)
    qs = np.asanyarray(np.true_divide(q, 100))
    if qs.ndim != 1 or not ((qs >= 0) & (qs <= 1)).all():
        return np.percentile(a, q)
    return _percentile_1d(a.ravel(), qs)


def np_nanpercentile(x: npt.ArrayLike, q: Sequence[float], axis: int = 0) -> Any:
    """``np.nanpercentile(x, q, axis=0)`` of a 2-D array (q a sequence); numpy's own steps
    where every column holds a number and no value is infinite."""
    a = np.asanyarray(x)
    qs = np.asanyarray(np.true_divide(q, 100))
    if (
        type(a) is not np.ndarray
        or a.dtype != np.float64
        or a.ndim != 2
        or axis != 0
        or a.shape[0] == 0
        or qs.ndim != 1
        or not bool(np.all((qs >= 0) & (qs <= 1)))
        or np.any(np.isinf(a))
    ):
        return np.nanpercentile(a, q, axis=axis)
    nan = np.isnan(a)
    if np.any(np.all(nan, axis=0)):  # an all-NaN column: numpy warns
        return np.nanpercentile(a, q, axis=axis)
    out = np.empty((qs.size, a.shape[1]), dtype=np.float64)
    for j in range(a.shape[1]):
        out[:, j] = _percentile_1d(a[~nan[:, j], j], qs)
    return out


def _percentile_1d(arr: FloatArray, quantiles: FloatArray) -> FloatArray:
    """numpy's linear-method ``_quantile`` of a finite 1-D float64 array (q in [0, 1]).

    numpy's steps one quantile at a time in Python floats (the same IEEE double operations
    on the same values as numpy's arrays of them, so the same bits): the virtual index
    ``(n - 1) q``, its floor and the next index (both the last one at or past the end), the
    partition at those, and the interpolation from the nearer side.
    """
    n = arr.size
    virtual = [(n - 1) * q for q in quantiles.tolist()]
    prev_i: list[int] = []
    next_i: list[int] = []
    for v in virtual:
        if v >= n - 1:
            prev_i.append(-1)
            next_i.append(-1)
        elif v < 0:
            prev_i.append(0)
            next_i.append(0)
        else:
            prev_i.append(math.floor(v))
            next_i.append(math.floor(v) + 1)
    kth = sorted({k % n for k in (0, -1, *prev_i, *next_i)})
    part = np.partition(arr, kth)
    lo = part.take(prev_i).tolist()
    hi = part.take(next_i).tolist()
    result = []
    for v, p, low, high in zip(virtual, prev_i, lo, hi, strict=True):
        gamma = v - p
        diff = high - low
        result.append(high - diff * (1 - gamma) if gamma >= 0.5 else low + diff * gamma)
    return np.array(result, dtype=np.float64)


LEGS: tuple[str, ...] = ("L1", "L2", "L3", "R1", "R2", "R3")
N_LEGS = len(LEGS)
TRIPOD_A: tuple[str, ...] = ("L1", "R2", "L3")
TRIPOD_B: tuple[str, ...] = ("R1", "L2", "R3")
TETRAPOD_PAIRS: tuple[tuple[str, str], ...] = (
    ("L2", "R1"),
    ("L3", "R2"),
    ("L1", "R3"),
    ("L1", "R2"),
    ("L2", "R3"),
    ("L3", "R1"),
)
GAIT_CLASSES: tuple[str, ...] = ("tripod", "tetrapod", "grounded", "airborne", "other")

# Phase offsets relative to L1 [cycles], legs in LEGS order; positive = the leg leads L1.
TEMPLATES: dict[str, tuple[float, ...]] = {
    "tripod": (0.0, 1 / 2, 0.0, 1 / 2, 0.0, 1 / 2),
    "tetrapod": (0.0, 1 / 3, 2 / 3, 2 / 3, 0.0, 1 / 3),
    "wave": (0.0, 1 / 6, 2 / 6, 3 / 6, 4 / 6, 5 / 6),
}
QUADRUPED_LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
# Hildebrand's symmetrical gaits (1965, 1977) and the bound and pronk: phase offsets relative
# to LF [cycles], legs in QUADRUPED_LEGS order; positive = the leg leads LF, as in TEMPLATES.
# The walk is the lateral-sequence walk: touchdowns LH, LF, RH, RF a quarter cycle apart, i.e.
# in Hildebrand's footfall timing (fraction of the stride after LF's touchdown) LF 0, RF 1/2,
# LH 3/4, RH 1/4; as leads over LF that is LF 0, RF 1/2, LH 1/4, RH 3/4. The other four are
# the same in both conventions.
QUADRUPED_TEMPLATES: dict[str, tuple[float, ...]] = {
    "walk": (0.0, 1 / 2, 1 / 4, 3 / 4),
    "trot": (0.0, 1 / 2, 1 / 2, 0.0),
    "pace": (0.0, 1 / 2, 0.0, 1 / 2),
    "bound": (0.0, 0.0, 1 / 2, 1 / 2),
    "pronk": (0.0, 0.0, 0.0, 0.0),
}

GRAVITY_M_PER_S2 = 9.81
TWO_PI = 2.0 * math.pi
UNCLASSIFIED = "unclassified"  # gait label when no template is near enough

_LEG_INDEX = {leg: i for i, leg in enumerate(LEGS)}


@dataclass(frozen=True)
class TemplateSet:
    """The gait templates of one leg count.

    Attributes:
        roles: the leg roles in template order (the hexapod's or the quadruped's leg names).
        templates: {name: phase offsets relative to the first leg [cycles], in role order}.
        mirror: the left-right mirror image as a permutation of the roles: leg j of the
            mirror image is leg ``mirror[j]`` of the original.
    """

    roles: tuple[str, ...]
    templates: dict[str, tuple[float, ...]]
    mirror: tuple[int, ...]


HEXAPOD_TEMPLATE_SET = TemplateSet(LEGS, TEMPLATES, (3, 4, 5, 0, 1, 2))
QUADRUPED_TEMPLATE_SET = TemplateSet(QUADRUPED_LEGS, QUADRUPED_TEMPLATES, (1, 0, 3, 2))
# Gait templates per leg count; other leg counts have none (their label is "unclassified").
TEMPLATE_SETS: dict[int, TemplateSet] = {6: HEXAPOD_TEMPLATE_SET, 4: QUADRUPED_TEMPLATE_SET}


# --------------------------------------------------------------------------------------------
# settings and results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GaitSettings:
    """Tuning of :func:`analyse_gait` (every default is written here, once).

    Attributes:
        contact_threshold_fraction: default contact threshold as a fraction of the body
            weight per leg: ``threshold_N = fraction * mass_kg * g / legs`` (5 % by default).
        min_phase_s: debouncing [s]: no stance or swing phase shorter than this survives
            (rounded to samples, at least 1 sample; 0.03 s = 3 samples at 100 Hz).
        lift_low_fraction: lift fallback, Schmitt "foot down" level as a fraction of each
            leg's lift range (2nd to 98th percentile): below it the foot is in stance.
        lift_high_fraction: lift fallback, "foot up" level: above it the foot is in swing.
            The foot counts as in stance until it passes this level, so the lift fallback
            overestimates the duty factor (by ~0.06 for a half-sine lift and duty 0.5).
        min_lift_hysteresis_rad: the foot-up level is at least this far above the foot-down
            level [rad], so that a standing robot's sensor noise is not read as steps.
        r_tri_window_s: width of the sliding window of the R_tri time series [s].
        band_rel_halfwidth: analytic phase band-pass: ``f * (1 -+ halfwidth)`` around the
            stride frequency f.
        mirror_templates: also match each template's left-right mirror image (same label).
            Only the tetrapod changes under mirroring; without it a mirrored tetrapod
            (pairs (L2,R1), (L3,R2), (L1,R3)) would be labelled "wave".
        label_separation_fraction: a gait label is given only when the measured phases are
            closer to the nearest template than this fraction of the distance between the
            two nearest templates (:func:`template_separation`, 1.24 rad); farther away the
            label is ``"unclassified"``. 1/2 is the largest radius at which the templates'
            neighbourhoods do not overlap (the distance is a metric), so a labelled pattern
            is always nearer to its own template than to any other.
        swing_advance_fraction: contact stance only: a gap in the contact is a swing when,
            during the gap, the leg moves against its stance direction (forward, for a robot
            walking forward) by at least this fraction of its protraction range (2nd to 98th
            percentile over the record; measured on the bundled tripods and trot: every gap
            scores either at most 0.37 or at least 0.82 of the range in one of the two), ...
        swing_lift_fraction: ... or when the foot rises by at least this fraction of its lift
            range. Any other gap (landing bounces, the chatter of a foot at the end of
            stance) is part of the stance, whatever its duration, so a swing of any length
            is resolved (duty factors up to 1 less a few samples). None for both: symmetric
            debouncing with ``min_phase_s`` only.
        min_phase_locking: a gait label needs every leg phase-locked to the others: the
            median of its phase-locking values with the other legs at least this. 0.8 is a
            circular standard deviation of the relative phase of sqrt(-2 ln 0.8) = 38 deg,
            more than the label radius (29 deg for the hexapod, 22 deg for the quadruped);
            measured: 0.99-1.00 on the bundled tripods and trot, 0.25-0.69 on the hexapod
            without inter-leg coupling (:func:`coordination`).
        max_stride_frequency_deviation: ... and every leg stepping within this relative
            deviation of the legs' median stride frequency (measured: within 0.01 on the
            coordinated gaits; 0.26-3.1 times the median for legs that drag or stumble).
        min_oscillation_amplitude_rad: a protraction angle oscillates only when its
            amplitude (half the 2nd-98th percentile range) exceeds this [rad]; below it its
            frequency is undefined (1 deg).
        min_travel_body_lengths: the cost of transport is defined only when the torso has
            travelled at least this many body lengths forward in the window.
        min_window_strides: stride metrics (R_tri, TCS, phases, duty factors, label) are
            reliable only over a window of at least this many stride periods (a median or a
            circular mean over fewer strides rests on one or two events per leg).
        min_samples_per_stride: and only at a log rate of at least this many samples N per
            stride period. Touchdown times are quantised to one sample (uniform error, std
            dt / sqrt 12); with the event phase interpolated between touchdowns and six
            independent legs this lowers R_tri by about (5/216) (2 pi / N)^2 = 0.91 / N^2,
            so N >= 15 keeps the bias below 0.005 (half the 0.01 to which R_tri is quoted),
            and a swing of 0.2 stride periods still spans 3 samples.
        gravity_m_per_s2: gravitational acceleration [m/s^2].
    """

    contact_threshold_fraction: float = 0.05
    min_phase_s: float = 0.03
    lift_low_fraction: float = 0.15
    lift_high_fraction: float = 0.35
    min_lift_hysteresis_rad: float = 0.02
    r_tri_window_s: float = 2.0
    band_rel_halfwidth: float = 0.5
    mirror_templates: bool = True
    label_separation_fraction: float = 0.5
    swing_advance_fraction: float | None = 0.5
    swing_lift_fraction: float | None = 0.5
    min_phase_locking: float = 0.8
    max_stride_frequency_deviation: float = 0.1
    min_oscillation_amplitude_rad: float = math.radians(1.0)
    min_travel_body_lengths: float = 1.0
    min_window_strides: float = 3.0
    min_samples_per_stride: float = 15.0
    gravity_m_per_s2: float = GRAVITY_M_PER_S2


class GaitReliabilityWarning(UserWarning):
    """Stride metrics computed from too short a window or too low a sampling rate."""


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


@dataclass(frozen=True)
class PhaseRelation:
    """Phase relation of two signals (see :func:`relative_phase`).

    Attributes:
        lag_deg: circular mean of theta_a - theta_b [deg] in (-180, 180]; positive = b lags a.
        plv: phase-locking value |mean exp(i (theta_a - theta_b))| in [0, 1].
    """

    lag_deg: float
    plv: float


@dataclass
class GaitAnalysis:
    """Metrics plus the intermediate arrays a plot needs.

    Attributes:
        time_s: sample times [s], shape (n,).
        window: True inside the analysed window, shape (n,).
        stance: stance (True) per leg, shape (n, legs).
        phase_rad: unwrapped event phase per leg [rad], NaN outside first/last touchdown,
            shape (n, legs).
        analytic_phase_rad: unwrapped Hilbert phase of the protraction per leg [rad], NaN at
            the trimmed ends (or everywhere if the stride frequency is unknown), shape
            (n, legs).
        r_tri_series: R_tri in a sliding window (over the whole run, NaN where no phase is
            defined; all NaN unless the legs are the hexapod's ``LEGS``), shape (n,).
        touchdown_idx: per leg, the touchdown sample indices.
        liftoff_idx: per leg, the lift-off sample indices.
        metrics: the JSON-serialisable metrics dict (see :func:`analyse_gait`).
        legs: the leg names, in the order of the per-leg columns.
    """

    time_s: FloatArray
    window: BoolArray
    stance: BoolArray
    phase_rad: FloatArray
    analytic_phase_rad: FloatArray
    r_tri_series: FloatArray
    touchdown_idx: list[IntArray]
    liftoff_idx: list[IntArray]
    metrics: dict[str, Any] = field(default_factory=dict)
    legs: tuple[str, ...] = LEGS


# --------------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------------


def wrap(angle_rad: npt.ArrayLike) -> FloatArray:
    """Wrap angles [rad] to (-pi, pi]; any shape."""
    a = np.asarray(angle_rad, dtype=float)
    return np.asarray(math.pi - np.mod(math.pi - a, TWO_PI), dtype=float)


def _deg_0_360(angle_rad: float) -> float:
    """An angle [rad] as degrees in [0, 360) (NaN stays NaN)."""
    if not math.isfinite(angle_rad):
        return math.nan
    deg = math.degrees(angle_rad) % 360.0
    return 0.0 if deg >= 360.0 else deg


def _check_time(time_s: npt.ArrayLike) -> FloatArray:
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"time_s must have shape (n,) with n >= 2, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("time_s must be finite and strictly increasing")
    return t


def _check_shape(name: str, arr: npt.ArrayLike, n: int, cols: int | None) -> FloatArray:
    a = np.asarray(arr, dtype=float)
    if a.ndim != 2 or a.shape[0] != n or (cols is not None and a.shape[1] != cols):
        want = f"({n}, {cols if cols is not None else 'm'})"
        raise ValueError(f"{name} must have shape {want}, got shape {a.shape}")
    return a


def _sample_period(t: FloatArray) -> float:
    return float(np_median(np.diff(t)))


def _window_bounds(t: FloatArray, start_s: float | None, end_s: float | None) -> tuple[int, int]:
    """Index range [i0, i1) of the analysed window; default: the last two thirds of the run."""
    start = t[0] + (t[-1] - t[0]) / 3.0 if start_s is None else float(start_s)
    end = t[-1] if end_s is None else float(end_s)
    if not end > start:
        raise ValueError(f"the window needs end_s > start_s, got start_s={start}, end_s={end}")
    i0 = int(np.searchsorted(t, start, side="left"))
    i1 = int(np.searchsorted(t, end, side="right"))
    if i1 - i0 < 2:
        raise ValueError(
            f"the window [{start}, {end}] s holds {i1 - i0} samples of the run "
            f"[{t[0]}, {t[-1]}] s; it needs at least 2"
        )
    return i0, i1


def _circular_mean(phase_diff_rad: FloatArray) -> tuple[float, float]:
    """Circular mean angle [rad] in (-pi, pi] and its resultant length of a 1-D array.

    NaN entries are ignored; (NaN, NaN) if none is finite.
    """
    d = phase_diff_rad[np.isfinite(phase_diff_rad)]
    if d.size == 0:
        return math.nan, math.nan
    z = complex(_mean(np.exp(1j * d)))
    r = abs(z)
    return (float(wrap(math.atan2(z.imag, z.real))) if r > 0 else math.nan), r


def round_floats(value: Any, digits: int) -> Any:
    """A JSON-like value (of :func:`to_jsonable`) with every float rounded to ``digits``
    significant digits (``float(f"{x:.{digits}g}")``); everything else unchanged."""
    if type(value) is float:
        return float(f"{value:.{digits}g}")
    if type(value) is dict:
        return {k: round_floats(v, digits) for k, v in value.items()}
    if type(value) is list:
        return [round_floats(v, digits) for v in value]
    return value


def to_jsonable(value: Any) -> Any:
    """Convert nested dicts/lists/tuples of numpy or Python scalars to plain JSON types.

    NaN and +-inf become ``None``; numpy arrays become (nested) lists.
    """
    # the exact built-in types first (most of a metrics dict), then the general cases
    kind = type(value)
    if kind is float:
        return value if math.isfinite(value) else None
    if kind is str or kind is int or kind is bool or value is None:
        return value
    if kind is dict:
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if kind is list:
        return [to_jsonable(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


# --------------------------------------------------------------------------------------------
# stance
# --------------------------------------------------------------------------------------------


def debounce(state: npt.ArrayLike, min_samples: int) -> BoolArray:
    """Remove runs shorter than ``min_samples`` from a boolean series.

    The shortest run (earliest first on ties) is flipped, i.e. merged with its neighbours,
    and the merged run is reconsidered, until every run is at least ``min_samples`` long
    (or the whole series is one run). Flipping shortest-first makes the result independent
    of scan direction and removes glitches inside glitches correctly. Runs touching the ends
    of the record are treated like any other run.

    Args:
        state: boolean series, shape (n,).
        min_samples: minimum run length [samples]; <= 1 leaves the series unchanged.

    Returns:
        The debounced series, shape (n,).
    """
    s = np.asarray(state, dtype=bool)
    if s.ndim != 1:
        raise ValueError(f"debounce needs a 1-D series, got shape {s.shape}")
    n = s.size
    if min_samples <= 1 or n < 2:
        return s.copy()
    starts_arr = np.concatenate(([0], np.flatnonzero(s[1:] != s[:-1]) + 1))
    k = starts_arr.size
    if k == 1:
        return s.copy()
    values = s[starts_arr]
    start = starts_arr.tolist()
    length = np.diff(np.append(starts_arr, n)).tolist()
    prev = list(range(-1, k - 1))
    nxt = list(range(1, k + 1))
    nxt[-1] = -1
    alive = [True] * k
    n_alive = k
    heap = [(length[i], start[i], i) for i in range(k) if length[i] < min_samples]
    heapq.heapify(heap)
    while heap and n_alive > 1:
        run_len, run_start, i = heapq.heappop(heap)
        if not alive[i] or length[i] != run_len or start[i] != run_start:
            continue  # stale heap entry
        p, q = prev[i], nxt[i]
        alive[i] = False
        n_alive -= 1
        if p >= 0:
            target = p
            length[p] += length[i]
            if q >= 0:
                length[p] += length[q]
                alive[q] = False
                n_alive -= 1
                nxt[p] = nxt[q]
                if nxt[q] >= 0:
                    prev[nxt[q]] = p
            else:
                nxt[p] = -1
        else:
            target = q
            length[q] += length[i]
            start[q] = start[i]
            prev[q] = -1
        if length[target] < min_samples:
            heapq.heappush(heap, (length[target], start[target], target))
    keep = [i for i in range(k) if alive[i]]
    return np.repeat(values[keep], [length[i] for i in keep])


def _runs(state: BoolArray) -> tuple[IntArray, IntArray]:
    """Start and stop indices ``[start, stop)`` of the True runs of a 1-D boolean series."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], state.astype(np.int8), [0]))))
    return edges[::2], edges[1::2]


def _in_ranges(n: int, starts: IntArray, stops: IntArray) -> BoolArray:
    """True on the index ranges ``[start, stop)`` of a series of n samples; the ranges are
    apart (no range starts where another stops), as the runs of :func:`_runs` or the gaps
    between them are."""
    edge = np.zeros(n + 1, dtype=np.int8)
    edge[starts] = 1
    edge[stops] = -1
    return np.cumsum(edge[:n]) > 0


def contact_stance(
    contact: npt.ArrayLike, min_gap_samples: int, min_phase_samples: int
) -> BoolArray:
    """Stance of one foot from its raw contact: gaps inside a stance are bridged.

    A gap (run of no contact between two contacts) shorter than ``min_gap_samples`` is part
    of the stance, so a touchdown is a contact onset after a gap of at least
    ``min_gap_samples`` and the stance lasts until the last contact before the next such
    gap. Then stance runs shorter than ``min_phase_samples`` (isolated touches during a
    swing) are dropped. Gaps at the ends of the record are kept as they are.

    Args:
        contact: raw contact (force above threshold) of one foot, shape (n,).
        min_gap_samples: shortest swing [samples].
        min_phase_samples: shortest stance [samples].

    Returns:
        Stance, shape (n,).
    """
    s = np.asarray(contact, dtype=bool)
    if s.ndim != 1:
        raise ValueError(f"contact_stance needs a 1-D series, got shape {s.shape}")
    return _contact_stances(s[:, None], min_gap_samples, min_phase_samples)[:, 0].copy()


def _contact_stances(contact: BoolArray, min_gap_samples: int, min_phase_samples: int) -> BoolArray:
    """:func:`contact_stance` of each column of ``contact`` (n, legs), all columns at once.

    The columns, each with a no-contact sample added at either end, are laid end to end in
    one series, where no run reaches from one column into the next; the gaps bridged are
    those between two runs of one column. Returns shape (n, legs), C-contiguous.
    """
    n, legs = contact.shape
    padded = np.zeros((legs, n + 2), dtype=bool)
    padded[:, 1:-1] = contact.T
    s = padded.reshape(-1)  # a view: the edits below are the padded columns'
    starts, stops = _runs(s)
    gap_starts, gap_stops = stops[:-1], starts[1:]
    inside = gap_starts // (n + 2) == gap_stops // (n + 2)  # both ends in one column
    short = inside & (gap_stops - gap_starts < min_gap_samples)
    s |= _in_ranges(s.size, gap_starts[short], gap_stops[short])
    starts, stops = _runs(s)
    short = stops - starts < min_phase_samples
    s &= ~_in_ranges(s.size, starts[short], stops[short])
    return np.ascontiguousarray(padded[:, 1:-1].T)


def swing_gaps(
    contact: npt.ArrayLike,
    protraction_rad: npt.ArrayLike,
    lift_rad: npt.ArrayLike,
    advance_fraction: float | None,
    lift_fraction: float | None,
    min_range_rad: float,
) -> list[tuple[IntArray, IntArray, BoolArray]]:
    """The gaps in the contact of each leg and which of them are swings, by the leg's motion.

    A gap ``[a, b)`` (no contact between a contact ending at sample ``a - 1`` and one starting
    at ``b``) is a swing when, from sample ``a - 1`` to sample ``b``, the leg moves against
    its stance direction by at least ``advance_fraction`` of its protraction range, or its
    foot rises by at least ``lift_fraction`` of its lift range. The ranges are the 2nd to
    98th percentile of each leg over the record; a range not above ``min_range_rad`` (a leg
    that does not move) makes no swing. The stance direction is the sign of the leg's net
    protraction change over the samples where it is in contact on both sides (negative for
    a robot walking forward: the foot moves backward under the body). Gaps at the ends of
    the record (no contact before or after) are not listed.

    Args:
        contact: raw contact per leg (force above threshold), shape (n, legs).
        protraction_rad: protraction angle per leg [rad], shape (n, legs).
        lift_rad: lift angle per leg [rad] (positive = foot raised), shape (n, legs).
        advance_fraction, lift_fraction: the two criteria (None: that criterion is unused).
        min_range_rad: smallest protraction or lift range that counts as motion [rad].

    Returns:
        Per leg: (gap starts, gap stops, swing), each shape (gaps,).
    """
    c = np.asarray(contact, dtype=bool)
    prot = np.asarray(protraction_rad, dtype=float)
    lift = np.asarray(lift_rad, dtype=float)
    if c.ndim != 2 or prot.shape != c.shape or lift.shape != c.shape:
        raise ValueError(
            "contact, protraction_rad and lift_rad need one shape (n, legs), got "
            f"{c.shape}, {prot.shape}, {lift.shape}"
        )
    out = []
    for j in range(c.shape[1]):
        starts, stops = _runs(c[:, j])
        a, b = stops[:-1], starts[1:]  # the gaps between two contacts
        swing = np.zeros(a.size, dtype=bool)
        if a.size:
            p, lf = prot[:, j], lift[:, j]
            both = c[:-1, j] & c[1:, j]
            net = float(np.sum(np.diff(p)[both]))
            bounds = np.stack((a - 1, b + 1), axis=1).ravel()  # slices [a - 1, b]
            if advance_fraction is not None and net != 0.0:
                p_range = float(np.subtract(*np.nanpercentile(p, [98.0, 2.0])))
                if p_range > min_range_rad:
                    d = -math.copysign(1.0, net) * p  # grows while the leg swings
                    advance = np.maximum.reduceat(np.append(d, 0.0), bounds)[::2] - d[a - 1]
                    swing |= advance >= advance_fraction * p_range
            if lift_fraction is not None:
                l_range = float(np.subtract(*np.nanpercentile(lf, [98.0, 2.0])))
                if l_range > min_range_rad:
                    rise = np.maximum.reduceat(np.append(lf, 0.0), bounds)[::2] - lf[a - 1]
                    swing |= rise >= lift_fraction * l_range
        out.append((a, b, swing))
    return out


def motion_stance(
    contact: npt.ArrayLike,
    protraction_rad: npt.ArrayLike,
    lift_rad: npt.ArrayLike,
    min_phase_samples: int,
    advance_fraction: float | None = GaitSettings.swing_advance_fraction,
    lift_fraction: float | None = GaitSettings.swing_lift_fraction,
    min_range_rad: float = GaitSettings.min_oscillation_amplitude_rad,
) -> BoolArray:
    """Stance per leg from its raw contact, with the gaps in which the leg does not swing
    (:func:`swing_gaps`) bridged: a touchdown is a contact onset after a swing, and the
    stance lasts until the last contact before the next swing, however short the swing.
    Then stance runs shorter than ``min_phase_samples`` (isolated touches during a swing)
    are dropped. Gaps at the ends of the record are kept as they are.

    Args:
        contact: raw contact per leg (force above threshold), shape (n, legs).
        protraction_rad, lift_rad: the leg angles [rad], shape (n, legs).
        min_phase_samples: shortest stance [samples].
        advance_fraction, lift_fraction, min_range_rad: see :func:`swing_gaps`.

    Returns:
        Stance per leg, shape (n, legs).
    """
    c = np.asarray(contact, dtype=bool)
    gaps = swing_gaps(c, protraction_rad, lift_rad, advance_fraction, lift_fraction, min_range_rad)
    stance = c.copy()
    for j, (a, b, swing) in enumerate(gaps):
        still = ~swing
        stance[:, j] |= _in_ranges(c.shape[0], a[still], b[still])
        starts, stops = _runs(stance[:, j])
        short = stops - starts < min_phase_samples
        stance[:, j] &= ~_in_ranges(c.shape[0], starts[short], stops[short])
    return stance


def stance_from_contacts(
    force_N: npt.ArrayLike,
    threshold_N: float,
    min_phase_samples: int,
    min_gap_samples: int | None = None,
) -> BoolArray:
    """Stance from the foot normal contact force.

    Without ``min_gap_samples``: the raw contact is debounced symmetrically (no stance or
    swing phase shorter than ``min_phase_samples``, :func:`debounce`). With it: gaps shorter
    than ``min_gap_samples`` are bridged and shorter stances dropped (:func:`contact_stance`).

    Args:
        force_N: normal contact force per leg [N], shape (n, legs) (NaN = no contact).
        threshold_N: contact while the force exceeds this [N].
        min_phase_samples: shortest stance (and, without ``min_gap_samples``, swing) [samples].
        min_gap_samples: shortest swing [samples], or None.

    Returns:
        Stance per leg, shape (n, legs).
    """
    f = np.asarray(force_N, dtype=float)
    if f.ndim != 2:
        raise ValueError(f"force_N must have shape (n, legs), got shape {f.shape}")
    raw = np.nan_to_num(f, nan=-np.inf) > threshold_N
    if min_gap_samples is not None and f.shape[1] > 0:
        return _contact_stances(raw, min_gap_samples, min_phase_samples)
    # (without legs, np.stack raises its error here, with or without min_gap_samples)
    cols = [debounce(raw[:, j], min_phase_samples) for j in range(f.shape[1])]
    return np.stack(cols, axis=1)


def lift_thresholds(
    lift_rad: npt.ArrayLike,
    low_fraction: float = GaitSettings.lift_low_fraction,
    high_fraction: float = GaitSettings.lift_high_fraction,
    min_hysteresis_rad: float = GaitSettings.min_lift_hysteresis_rad,
) -> tuple[FloatArray, FloatArray]:
    """Per-leg Schmitt levels [rad] for :func:`stance_from_lift` from the lift range.

    ``low = p2 + low_fraction * (p98 - p2)``, ``high = max(p2 + high_fraction * (p98 - p2),
    low + min_hysteresis_rad)``, with p2, p98 the 2nd and 98th percentiles of each leg.

    Args:
        lift_rad: lift angle per leg [rad] (positive = foot raised), shape (n, legs).

    Returns:
        (low, high), each shape (legs,).
    """
    lift = np.asarray(lift_rad, dtype=float)
    p2, p98 = np_nanpercentile(lift, [2.0, 98.0], axis=0)
    low = p2 + low_fraction * (p98 - p2)
    high = np.maximum(p2 + high_fraction * (p98 - p2), low + min_hysteresis_rad)
    return np.asarray(low, dtype=float), np.asarray(high, dtype=float)


def stance_from_lift(
    lift_rad: npt.ArrayLike, low: float | npt.ArrayLike, high: float | npt.ArrayLike
) -> BoolArray:
    """Stance from the lift angle with hysteresis (Schmitt trigger): foot lowered = stance.

    A sample below ``low`` is stance, above ``high`` swing; in between the previous state is
    kept. Before the first decisive sample the state is stance if the first sample is at or
    below the mid level. Debounce the result with :func:`debounce` if needed.

    Args:
        lift_rad: lift angle per leg [rad] (positive = foot raised), shape (n, legs).
        low: foot-down level [rad], scalar or shape (legs,).
        high: foot-up level [rad], scalar or shape (legs,), >= low.

    Returns:
        Stance per leg, shape (n, legs).
    """
    lift = np.asarray(lift_rad, dtype=float)
    if lift.ndim != 2:
        raise ValueError(f"lift_rad must have shape (n, legs), got shape {lift.shape}")
    lo = np.broadcast_to(np.asarray(low, dtype=float), (lift.shape[1],))
    hi = np.broadcast_to(np.asarray(high, dtype=float), (lift.shape[1],))
    if np.any(hi < lo):
        raise ValueError("stance_from_lift needs high >= low")
    n = lift.shape[0]
    code = np.where(lift < lo, 1, np.where(lift > hi, 0, -1))
    idx = np.where(code >= 0, np.arange(n)[:, None], -1)
    idx = np.maximum.accumulate(idx, axis=0)
    filled = np.take_along_axis(code, np.maximum(idx, 0), axis=0)
    initial = lift[0] <= 0.5 * (lo + hi)
    return np.where(idx >= 0, filled == 1, initial[None, :])


# --------------------------------------------------------------------------------------------
# events and phases
# --------------------------------------------------------------------------------------------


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
    t = _check_time(time_s)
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
    t = _check_time(time_s)
    p = _check_shape("protraction", protraction, t.size, None)
    out = np.full(p.shape, np.nan)
    if not (math.isfinite(stride_freq_hz) and stride_freq_hz > 0):
        return out
    fs = 1.0 / _sample_period(t)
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


# --------------------------------------------------------------------------------------------
# per leg
# --------------------------------------------------------------------------------------------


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
        frequency_hz=float(1.0 / np_median(periods)),
        duty_factor_median=float(np_median(duty)),
        duty_factor_mean=float(_mean(duty)),
    )


# --------------------------------------------------------------------------------------------
# between legs
# --------------------------------------------------------------------------------------------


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
    return _relative_phase_matrix(np.exp(1j * np.asarray(phase_rad, dtype=float)))


def _relative_phase_matrix(phasors: ComplexArray) -> tuple[FloatArray, FloatArray]:
    """:func:`relative_phase_matrix` of the unit phasors ``exp(i theta)``, shape (n, legs)
    (NaN where the phase is undefined)."""
    n, k = phasors.shape[0], phasors.shape[1]
    angle = np.full((k, k), np.nan)  # of the mean resultant, before wrapping
    plv = np.full((k, k), np.nan)
    z = np.ascontiguousarray(phasors.T)  # a leg per row
    for i in range(k):
        # row j: phi_ij per sample, the values _circular_mean gets for the pair (i, j), and
        # their exp(i phi) (NaN where phi is): the mean of the defined ones is its resultant
        phi = np.angle(z * np.conj(z[i]))
        unit = np.exp(1j * phi)
        finite = np.isfinite(phi)
        defined = finite.sum(axis=1)
        for j in range(k):
            if defined[j] == 0:
                continue
            resultant = complex(_mean(unit[j] if defined[j] == n else unit[j][finite[j]]))
            plv[i, j] = abs(resultant)
            if plv[i, j] > 0:
                angle[i, j] = math.atan2(resultant.imag, resultant.real)
    return wrap(angle), plv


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
    return _tripod_order(np.exp(1j * th[defined]), frac)


def _tripod_order(phasors: ComplexArray, defined_fraction: float) -> TripodOrder:
    """:func:`tripod_order` of the unit phasors ``exp(i theta)`` of the samples with all
    six phases defined, shape (n, 6) (n may be 0), and the fraction of such samples."""
    if phasors.shape[0] == 0:
        return TripodOrder(0.0, 0.0, 0.0, math.nan, defined_fraction)
    ia = [_LEG_INDEX[leg] for leg in TRIPOD_A]
    ib = [_LEG_INDEX[leg] for leg in TRIPOD_B]
    za = phasors[:, ia].mean(axis=1)
    zb = phasors[:, ib].mean(axis=1)
    r_tri = float(_mean(np.abs(0.5 * (za - zb))))
    diff = np.angle(za * np.conj(zb))
    ok = (np.abs(za) > 1e-9) & (np.abs(zb) > 1e-9)
    phase, _ = _circular_mean(diff[ok]) if np.any(ok) else (math.nan, math.nan)
    return TripodOrder(
        r_tri=r_tri,
        r_a=float(_mean(np.abs(za))),
        r_b=float(_mean(np.abs(zb))),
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
    t = _check_time(time_s)
    return _r_tri_series(t, np.exp(1j * np.asarray(phase_rad, dtype=float)), window_s)


def _r_tri_series(t: FloatArray, phasors: ComplexArray, window_s: float) -> FloatArray:
    """:func:`r_tri_series` of the unit phasors ``exp(i theta)``, shape (n, 6) (NaN where
    the phase is undefined)."""
    signs = np.array([1.0 if leg in TRIPOD_A else -1.0 for leg in LEGS])
    inst = np.abs(phasors @ signs) / N_LEGS  # NaN where any phase is undefined
    ok = np.isfinite(inst)
    w = max(1, int(round(window_s / _sample_period(t))))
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


def mirror_offsets(
    offsets_cycles: Sequence[float], templates: TemplateSet | None = None
) -> tuple[float, ...]:
    """Left-right mirror image of template offsets [cycles], re-referenced to the first leg,
    in [0, 1); ``templates`` gives the mirror permutation (default the hexapod's)."""
    tset = HEXAPOD_TEMPLATE_SET if templates is None else templates
    o = np.asarray(offsets_cycles, dtype=float)
    swapped = o[list(tset.mirror)]
    return tuple(float(x) for x in np.mod(swapped - swapped[0], 1.0))


def template_distance(rel_phase_rad: npt.ArrayLike, offsets_cycles: Sequence[float]) -> float:
    """RMS circular difference [rad] between measured phases and a template, after the best
    common phase shift.

    ``d = min_c sqrt(mean_j wrap(phi_j - 2 pi o_j - c)^2)`` over all legs: a gait pattern
    is defined up to a common phase, so no leg (the reference leg included) weighs more
    than another. The minimising shift is found exactly: it is the arithmetic mean of the
    residuals unwrapped at one of the gaps between them. 0 = identical.

    Args:
        rel_phase_rad: measured mean phase of each leg relative to the first [rad], shape
            (legs,).
        offsets_cycles: template offsets relative to the first leg [cycles], shape (legs,).

    Returns:
        The distance [rad]; NaN if any measured phase is NaN.
    """
    phi = np.asarray(rel_phase_rad, dtype=float)
    o = np.asarray(offsets_cycles, dtype=float)
    if phi.ndim != 1 or phi.size == 0 or o.shape != phi.shape:
        raise ValueError(
            f"template_distance needs two 1-D arrays of one shape, got {phi.shape}, {o.shape}"
        )
    if not np.isfinite(phi).all():
        return math.nan
    residual = wrap(phi - TWO_PI * o)
    n = phi.size
    ordered = np.sort(residual)
    # row k: the residuals unwrapped at the k-th gap, ordered[k:] then ordered[:k] + 2 pi;
    # each row is summed as np.mean sums a 1-D array (contiguous rows, pairwise), so each
    # shift and distance is the one of the gap on its own
    lifted = np.concatenate([ordered, ordered + TWO_PI])
    unwrapped = lifted[np.arange(n)[:, None] + np.arange(n)]
    shifts = np.add.reduce(unwrapped, axis=1) / n
    distances = np.sqrt(np.add.reduce(wrap(residual - shifts[:, None]) ** 2, axis=1) / n)
    return min(math.inf, *distances.tolist())


def _template_variants(name: str, mirror: bool, tset: TemplateSet) -> list[tuple[float, ...]]:
    offsets = tset.templates[name]
    return [offsets, mirror_offsets(offsets, tset)] if mirror else [offsets]


def template_separation(
    mirror: bool = GaitSettings.mirror_templates, templates: TemplateSet | None = None
) -> float:
    """Distance [rad] between the two nearest different templates (:func:`template_distance`).

    Hexapod (the default ``templates``): with mirror images (each template stands for itself
    and its mirror image) this is the distance between the tripod and the tetrapod, and
    between the tetrapod and the wave: 1.003 rad; without mirroring the same. Quadruped:
    the walk and the trot (and the walk and the pace) are pi/4 = 0.785 rad apart.
    """
    tset = HEXAPOD_TEMPLATE_SET if templates is None else templates
    templates_key = tuple((name, tuple(offsets)) for name, offsets in tset.templates.items())
    return _template_separation(bool(mirror), tuple(tset.roles), templates_key, tuple(tset.mirror))


@functools.lru_cache(maxsize=64)
def _template_separation(
    mirror: bool,
    roles: tuple[str, ...],
    templates: tuple[tuple[str, tuple[float, ...]], ...],
    mirror_roles: tuple[int, ...],
) -> float:
    """:func:`template_separation` of a template set given by value (a constant of the set,
    computed once: each analysis asks for it)."""
    tset = TemplateSet(roles, dict(templates), mirror_roles)
    best = math.inf
    for a, b in itertools.combinations(tset.templates, 2):
        for va in _template_variants(a, mirror, tset):
            for vb in _template_variants(b, mirror, tset):
                best = min(best, template_distance(TWO_PI * np.asarray(va), vb))
    return best


def label_max_distance(
    settings: GaitSettings | None = None, templates: TemplateSet | None = None
) -> float:
    """Largest template distance [rad] that still gives a gait label:
    ``settings.label_separation_fraction * template_separation(settings.mirror_templates)``
    (hexapod 0.50 rad, quadruped 0.39 rad with the defaults)."""
    cfg = GaitSettings() if settings is None else settings
    return cfg.label_separation_fraction * template_separation(cfg.mirror_templates, templates)


def nearest_template(
    rel_phase_rad: npt.ArrayLike,
    mirror: bool = GaitSettings.mirror_templates,
    max_distance_rad: float | None = None,
    templates: TemplateSet | None = None,
) -> tuple[str, float, dict[str, float]]:
    """Gait label from the nearest template to the measured phases vs the first leg.

    Args:
        rel_phase_rad: measured mean phase of each leg relative to the first [rad], shape
            (legs,), legs in the role order of ``templates``.
        mirror: a template's distance is the smaller of the template and its mirror image.
        max_distance_rad: farther than this from the nearest template, the label is
            ``"unclassified"``; None: :func:`label_max_distance` of the default settings
            (half the distance between the two nearest templates, 0.50 rad).
        templates: the template set (default the hexapod's).

    Returns:
        (label, distance_rad, {template: distance_rad}) with the distance to the nearest
        template (also when unclassified); label 'none' and NaN distances if any measured
        phase is undefined. Use :func:`nearest_template_name` for the nearest template's name.
    """
    tset = HEXAPOD_TEMPLATE_SET if templates is None else templates
    distances: dict[str, float] = {}
    for name in tset.templates:
        variants = _template_variants(name, mirror, tset)
        distances[name] = min(template_distance(rel_phase_rad, v) for v in variants)
    if not all(math.isfinite(d) for d in distances.values()):
        return "none", math.nan, {name: math.nan for name in tset.templates}
    nearest = min(distances, key=lambda name: distances[name])
    limit = (
        label_max_distance(GaitSettings(mirror_templates=mirror), tset)
        if max_distance_rad is None
        else max_distance_rad
    )
    label = nearest if distances[nearest] <= limit else UNCLASSIFIED
    return label, distances[nearest], distances


def nearest_template_name(distances: Mapping[str, float]) -> str | None:
    """The template with the smallest distance, or None if any distance is undefined."""
    if not distances or not all(math.isfinite(d) for d in distances.values()):
        return None
    return min(distances, key=lambda name: distances[name])


@dataclass(frozen=True)
class Coordination:
    """Whether legs step together, as a gait label needs (see :func:`coordination`).

    Attributes:
        phase_locking: per leg, the median of its phase-locking values with the other legs
            (NaN where undefined), shape (legs,).
        frequency_ratio: per leg, its stride frequency over the common one (NaN for a leg
            without a complete stride), shape (legs,).
        coordinated: every leg steps, at the common frequency and locked to the others.
        reasons: one phrase per leg that is not (empty when coordinated).
    """

    phase_locking: FloatArray
    frequency_ratio: FloatArray
    coordinated: bool
    reasons: list[str]


def _legs_phrase(names: Sequence[str], singular: str = "does", plural: str = "do") -> str:
    """'leg L1 does' or 'legs L1, R2 do' (the verb after the names)."""
    if len(names) == 1:
        return f"leg {names[0]} {singular}"
    return f"legs {', '.join(names)} {plural}"


def _common_frequency(freq_hz: FloatArray, max_deviation: float) -> float:
    """The legs' common stride frequency [Hz] (see :func:`coordination`); NaN for none."""
    best: tuple[int, float, float] | None = None
    for f in freq_hz.tolist():
        group = freq_hz[np.abs(freq_hz / f - 1.0) <= max_deviation]
        key = (group.size, f, float(np_median(group)))
        if best is None or key[:2] > best[:2]:
            best = key
    return math.nan if best is None else best[2]


def coordination(
    legs: Sequence[str],
    plv_matrix: npt.ArrayLike,
    stride_frequency_hz: npt.ArrayLike,
    min_phase_locking: float | None = None,
    max_frequency_deviation: float | None = None,
) -> Coordination:
    """Which legs step at the common stride frequency and phase-locked to the others.

    A leg is locked when the median of its PLVs with the other legs is at least
    ``min_phase_locking``, and at the common frequency when its stride frequency is within
    ``max_frequency_deviation`` (relative) of it: the median frequency of the largest group
    of legs that step within that deviation of one of them (the faster group on a tie, so
    that legs which drag are the ones named). A single leg is coordinated with itself when
    it steps.

    Args:
        legs: the leg names, in the order of the matrix rows.
        plv_matrix: phase-locking values between the legs, shape (legs, legs) (NaN where a
            phase is undefined).
        stride_frequency_hz: per leg [Hz], shape (legs,) (NaN: no complete stride).
        min_phase_locking, max_frequency_deviation: default :class:`GaitSettings`'.
    """
    if min_phase_locking is None:
        min_phase_locking = GaitSettings.min_phase_locking
    if max_frequency_deviation is None:
        max_frequency_deviation = GaitSettings.max_stride_frequency_deviation
    plv = np.asarray(plv_matrix, dtype=float)
    freq = np.asarray(stride_frequency_hz, dtype=float)
    n = len(legs)
    locking = np.full(n, np.nan)
    for i in range(n):
        others = np.delete(plv[i], i)
        others = others[np.isfinite(others)]
        if others.size:
            locking[i] = float(np_median(others))
    stepping = np.isfinite(freq) & (freq > 0)
    common = _common_frequency(freq[stepping], max_frequency_deviation)
    ratio = freq / common if math.isfinite(common) else np.full(n, np.nan)
    reasons: list[str] = []
    if not stepping.any():
        reasons.append("no leg steps")
    else:
        still = [legs[i] for i in range(n) if not stepping[i]]
        off = [i for i in range(n) if stepping[i] and abs(ratio[i] - 1.0) > max_frequency_deviation]
        loose = [
            i
            for i in range(n)
            if stepping[i] and i not in off and n > 1 and not locking[i] >= min_phase_locking
        ]
        if still:
            reasons.append(f"{_legs_phrase(still)} not step")
        if off:
            hz = ", ".join(f"{freq[i]:.2f}" for i in off)
            reasons.append(
                f"{_legs_phrase([legs[i] for i in off], 'strides', 'stride')} at "
                f"{hz} Hz against {common:.2f} Hz"
            )
        if loose:
            plvs = ", ".join(f"{locking[i]:.2f}" for i in loose)
            reasons.append(
                f"{_legs_phrase([legs[i] for i in loose], 'is', 'are')} not "
                f"phase-locked (PLV {plvs})"
            )
    return Coordination(locking, ratio, not reasons, reasons)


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
    t = _check_time(time_s)
    s = np.asarray(stance, dtype=bool)
    if s.shape != (t.size, N_LEGS):
        raise ValueError(f"stance must have shape ({t.size}, {N_LEGS}), got shape {s.shape}")
    lo_s = t[0] if start_s is None else float(start_s)
    hi_s = t[-1] if end_s is None else float(end_s)
    leg_swings = [swings(t, s[:, j]) for j in range(N_LEGS)]

    def period_of(j: int) -> float:
        """Median stride period of leg j [s] (NaN with fewer than two touchdowns)."""
        td = np.flatnonzero(~s[:-1, j] & s[1:, j]) + 1
        return float(np_median(np.diff(t[td]))) if td.size >= 2 else math.nan

    @functools.cache
    def fallback_period() -> float:
        """The median over the legs of their periods (asked for only when needed)."""
        finite_periods = [p for p in map(period_of, range(N_LEGS)) if math.isfinite(p)]
        return float(np_median(finite_periods)) if finite_periods else math.nan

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


# --------------------------------------------------------------------------------------------
# whole body
# --------------------------------------------------------------------------------------------


def heading_rad(body_quat_wxyz: npt.ArrayLike) -> FloatArray:
    """Heading (yaw of the body's local +x axis in the world x-y plane) [rad], unwrapped.

    Args:
        body_quat_wxyz: torso orientation quaternions (w, x, y, z), shape (n, 4); they need
            not be normalised.

    Returns:
        Shape (n,).
    """
    q = np.asarray(body_quat_wxyz, dtype=float)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f"body_quat_wxyz must have shape (n, 4), got shape {q.shape}")
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    # first column of the rotation matrix = the body's +x axis in world coordinates
    fx = 1.0 - 2.0 * (y * y + z * z)
    fy = 2.0 * (x * y + w * z)
    return np.asarray(np.unwrap(np.arctan2(fy, fx)), dtype=float)


def body_motion(
    time_s: npt.ArrayLike, body_position_m: npt.ArrayLike, body_quat_wxyz: npt.ArrayLike
) -> dict[str, float]:
    """Torso displacement along and across its mean heading, and heading drift.

    The mean heading h is the circular mean of the heading over the samples given.
    Forward distance = net horizontal displacement (last - first sample) projected on h;
    lateral drift = projection on h rotated +90 deg (positive = to the robot's left).
    Heading drift rate = least-squares slope of the unwrapped heading; heading change =
    last - first unwrapped heading.

    Args:
        time_s: sample times [s], shape (n,).
        body_position_m: torso position [m], shape (n, 3), z up.
        body_quat_wxyz: torso orientation (w, x, y, z), shape (n, 4).

    Returns:
        forward_distance_m, forward_speed_m_per_s, lateral_drift_m, heading_drift_deg_per_s,
        heading_change_deg, duration_s.
    """
    t = _check_time(time_s)
    pos = _check_shape("body_position_m", body_position_m, t.size, 3)
    psi = heading_rad(_check_shape("body_quat_wxyz", body_quat_wxyz, t.size, 4))
    mean_psi = math.atan2(float(_mean(np.sin(psi))), float(_mean(np.cos(psi))))
    h = np.array([math.cos(mean_psi), math.sin(mean_psi)])
    h_left = np.array([-h[1], h[0]])
    disp = pos[-1, :2] - pos[0, :2]
    duration = float(t[-1] - t[0])
    forward = float(disp @ h)
    slope = float(np.polyfit(t - t[0], psi, 1)[0])
    return {
        "forward_distance_m": forward,
        "forward_speed_m_per_s": forward / duration,
        "lateral_drift_m": float(disp @ h_left),
        "heading_drift_deg_per_s": math.degrees(slope),
        "heading_change_deg": math.degrees(float(psi[-1] - psi[0])),
        "duration_s": duration,
    }


def muscle_positive_work(
    time_s: npt.ArrayLike, force_N: npt.ArrayLike, velocity_m_per_s: npt.ArrayLike
) -> float:
    """Positive mechanical work of all muscles [J].

    Sign convention: ``force_N`` is the muscle (tendon actuator) force, negative = pulling
    (it is never positive for a pull-only muscle); ``velocity_m_per_s`` is ds/dt of the
    muscle length, negative = shortening. The power the muscle delivers to the body is
    ``P = F * ds/dt`` [W] (MuJoCo's actuator power ``actuator_force * actuator_velocity``):
    positive when pulling while shortening, negative when pulling while being stretched.
    With the tension T = -F >= 0 this is ``T * (-ds/dt)``, the positive power of a muscle
    that shortens under tension (``docs/metrics.md``).
    The positive work is ``sum_m integral max(0, F_m ds_m/dt) dt`` (trapezoid rule), each
    muscle clipped separately (no credit for negative work).

    Args:
        time_s: sample times [s], shape (n,).
        force_N: muscle forces [N], shape (n, muscles).
        velocity_m_per_s: muscle length rates [m/s], shape (n, muscles).
    """
    t = _check_time(time_s)
    f = _check_shape("force_N", force_N, t.size, None)
    v = _check_shape("velocity_m_per_s", velocity_m_per_s, t.size, f.shape[1])
    power = np.maximum(0.0, f * v).sum(axis=1)
    return float(np.trapezoid(power, t))


def cost_of_transport(
    work_J: float,
    mass_kg: float,
    distance_m: float,
    gravity_m_per_s2: float = GRAVITY_M_PER_S2,
    min_distance_m: float = 1e-6,
) -> float:
    """Dimensionless cost of transport ``work / (mass * g * |distance|)``.

    NaN if ``|distance|`` is below ``min_distance_m`` [m] (the robot has not travelled; the
    hexapod analysis uses ``GaitSettings.min_travel_body_lengths`` body lengths) or the work
    or the distance is NaN.
    """
    if not (math.isfinite(work_J) and math.isfinite(distance_m)) or abs(distance_m) < max(
        min_distance_m, 1e-12
    ):
        return math.nan
    return work_J / (mass_kg * gravity_m_per_s2 * abs(distance_m))


# --------------------------------------------------------------------------------------------
# single joint / single leg
# --------------------------------------------------------------------------------------------


_Q_2_98 = np.true_divide([2.0, 98.0], 100)  # the quantiles of the amplitude, as np_percentile


def _p2_p98(x: FloatArray) -> FloatArray:
    """``np_percentile(x, [2.0, 98.0])`` of a non-empty 1-D float64 array (the same steps,
    less the checks of the quantiles)."""
    if np.isfinite(x).all():
        return _percentile_1d(x.ravel(), _Q_2_98)
    return np.percentile(x, [2.0, 98.0])


def _half_range(x: FloatArray) -> float:
    if x.size == 0:
        return math.nan
    p2, p98 = _p2_p98(x)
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
    t = _check_time(time_s)
    x = np.asarray(signal, dtype=float)
    if x.shape != t.shape:
        raise ValueError(f"signal must have shape {t.shape}, got shape {x.shape}")
    return _oscillations_of(x[:, None], t, sustain_ratio, min_amplitude)[0]


def _oscillations_of(
    x: FloatArray, t: FloatArray, sustain_ratio: float, min_amplitude: float
) -> list[Oscillation]:
    """:func:`oscillation` of each column of ``x`` (n, signals), ``t`` checked; the
    crossings of the oscillating columns are found together, each as on its own."""
    p2, p98 = zip(*(_p2_p98(x[:, j]) for j in range(x.shape[1])), strict=True)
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
    t = _check_time(time_s)
    a = np.asarray(sig_a, dtype=float)
    b = np.asarray(sig_b, dtype=float)
    if a.shape != t.shape or b.shape != t.shape:
        raise ValueError(f"sig_a and sig_b must have shape {t.shape}, got {a.shape}, {b.shape}")
    band = None
    if freq_hz is not None:
        band = _pass_band(1.0 / _sample_period(t), freq_hz, GaitSettings.band_rel_halfwidth)
    phase_a, phase_b = _hilbert_phases(np.stack([a, b]), band)
    diff = phase_a - phase_b
    trim = int(trim_fraction * t.size)
    diff = diff[trim : t.size - trim]
    lag, plv = _circular_mean(diff)
    if not math.isfinite(lag):
        return PhaseRelation(math.nan, math.nan)
    return PhaseRelation(math.degrees(lag), plv)


# --------------------------------------------------------------------------------------------
# top level
# --------------------------------------------------------------------------------------------


def _per_leg(legs: Sequence[str], values: Sequence[float] | FloatArray) -> dict[str, float]:
    return {leg: float(v) for leg, v in zip(legs, values, strict=True)}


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
    return _median_frequency(_oscillations(time_s, protraction_rad, min_amplitude_rad))


def _oscillations(
    time_s: npt.ArrayLike, protraction_rad: npt.ArrayLike, min_amplitude_rad: float
) -> list[Oscillation]:
    """:func:`oscillation` of each leg's protraction angle, shape (n, legs)."""
    t = _check_time(time_s)
    prot = _check_shape("protraction_rad", protraction_rad, t.size, None)
    return _oscillations_of(prot, t, 0.8, min_amplitude_rad)


def _median_frequency(oscillations: Sequence[Oscillation]) -> float:
    """The median frequency [Hz] of the oscillating signals (NaN if none oscillates)."""
    finite = [
        o.frequency_hz for o in oscillations if math.isfinite(o.frequency_hz) and o.frequency_hz > 0
    ]
    return float(np_median(finite)) if finite else math.nan


@dataclass(frozen=True)
class _Reliability:
    window_strides: float
    samples_per_stride: float
    reliable: bool | None
    notes: list[str]


def _stride_reliability(
    window_s: float, dt_s: float, stride_period_s: float, cfg: GaitSettings, coord: Coordination
) -> _Reliability:
    """Whether the window, the sampling rate and the legs' coordination support stride
    metrics (see GaitSettings)."""
    if not (math.isfinite(stride_period_s) and stride_period_s > 0):
        return _Reliability(math.nan, math.nan, None, ["no leg oscillates: no stride period"])
    strides = window_s / stride_period_s
    per_stride = stride_period_s / dt_s
    notes = []
    if strides < cfg.min_window_strides:
        notes.append(
            f"the window ({window_s:.2f} s) spans {strides:.1f} stride periods "
            f"(< {cfg.min_window_strides:g}): stride metrics (R_tri, TCS, phases, duty "
            "factors, gait label) are unreliable"
        )
    if per_stride < cfg.min_samples_per_stride:
        notes.append(
            f"the log rate ({1.0 / dt_s:.3g} Hz) gives {per_stride:.1f} samples per stride "
            f"(< {cfg.min_samples_per_stride:g}; at least "
            f"{cfg.min_samples_per_stride / stride_period_s:.3g} Hz for this gait): event "
            "times are quantised to one sample, stride metrics are unreliable"
        )
    if not coord.coordinated:
        notes.append(
            "the legs do not step together (" + "; ".join(coord.reasons) + "): the stride "
            "metrics describe no common gait"
        )
    return _Reliability(strides, per_stride, not notes, notes)


def _label(
    rel_phase_rad: FloatArray,
    coord: Coordination,
    cfg: GaitSettings,
    tset: TemplateSet | None,
    n_legs: int,
) -> tuple[str, float, dict[str, float], float, str | None]:
    """(label, distance to the nearest template [rad], {template: distance}, the label
    radius [rad], why no template label) of measured phases leading the first leg.

    A template label needs the legs coordinated (:func:`coordination`) and the phases within
    the label radius of the template; otherwise ``"unclassified"`` (``"none"`` when a
    leg's phase is undefined), with the reason."""
    if tset is None:
        label = UNCLASSIFIED if np.all(np.isfinite(rel_phase_rad)) else "none"
        reasons = [f"no gait templates for {n_legs} legs", *coord.reasons]
        return label, math.nan, {}, math.nan, "; ".join(reasons)
    max_distance = label_max_distance(cfg, tset)
    label, distance, distances = nearest_template(
        rel_phase_rad, cfg.mirror_templates, max_distance, tset
    )
    reasons = list(coord.reasons)
    if label == "none":
        reasons = reasons or ["a leg's phase is undefined in the window"]
    elif label == UNCLASSIFIED:
        nearest = nearest_template_name(distances)
        reasons.insert(
            0,
            f"{distance:.2f} rad from the nearest template ({nearest}), farther than "
            f"{max_distance:.2f} rad",
        )
    elif reasons:
        label = UNCLASSIFIED
    return label, distance, distances, max_distance, "; ".join(reasons) or None


TRIPOD_METRIC_KEYS: tuple[str, ...] = (
    "r_tri",
    "r_a",
    "r_b",
    "tripod_phase_deg",
    "r_tri_analytic",
    "tcs_mean",
    "tcs_steps",
    "tcs_qualifying_steps",
    "gait_class_fraction",
)  # only for the hexapod's six legs (legs == LEGS)


def analyse_gait(
    time_s: npt.ArrayLike,
    protraction_rad: npt.ArrayLike,
    lift_rad: npt.ArrayLike,
    contact_force_N: npt.ArrayLike | None,
    body_position_m: npt.ArrayLike | None,
    body_quat_wxyz: npt.ArrayLike | None,
    force_N: npt.ArrayLike | None,
    velocity_m_per_s: npt.ArrayLike | None,
    mass_kg: float,
    body_length_m: float,
    start_s: float | None = None,
    end_s: float | None = None,
    contact_threshold_N: float | None = None,
    settings: GaitSettings | None = None,
    legs: Sequence[str] = LEGS,
) -> GaitAnalysis:
    """All gait metrics of one run of a robot with any legs, plus the arrays behind them
    (the metrics dict is ``result.metrics``; every key is defined in ``docs/metrics.md``).

    Per-leg arrays have the shape (n, len(legs)), in the order of ``legs`` (the leg names,
    at least one; default the hexapod's ``LEGS``). Relative phases are taken
    against the first leg. The tripod metrics (``TRIPOD_METRIC_KEYS``) are computed only
    when ``legs`` is the hexapod's ``LEGS``; otherwise those keys are absent. The gait label
    uses the template set of the leg count (``TEMPLATE_SETS``, legs in its role order);
    without one it is ``"unclassified"`` when every phase is defined (``"none"``
    otherwise), with no template distances.

    Args:
        time_s: sample times [s], shape (n,), uniformly sampled (typically 100 Hz).
        protraction_rad: protraction angle per leg [rad], positive = foot forward, (n, len(legs)).
        lift_rad: lift angle per leg [rad], positive = foot raised, (n, len(legs)).
        contact_force_N: foot normal contact force [N], (n, len(legs)); None = stance from the lift
            angle (Schmitt trigger, see :class:`GaitSettings`).
        body_position_m: torso position [m], (n, 3), z up; None = no body metrics.
        body_quat_wxyz: torso orientation (w, x, y, z), (n, 4); forward is local +x.
        force_N: muscle forces [N], negative = pulling, (n, m); None = no work metrics.
        velocity_m_per_s: muscle length rates ds/dt [m/s], (n, m).
        mass_kg: body mass [kg]. body_length_m: body length [m].
        start_s, end_s: analysed window [s]; default: the last two thirds of the run.
        contact_threshold_N: stance threshold [N]; default ``settings.contact_threshold_fraction
            * mass_kg * g / 6`` (5 % of the body weight per leg; :func:`analyse_gait`
            divides by its number of legs).
        settings: tuning (:class:`GaitSettings`).
        legs: the leg names, in the order of the per-leg columns.

    Returns:
        A dict (NaN -> None; legs in ``legs`` order; ``{leg: ...}`` dicts keyed by leg name):

        - ``legs``: the leg order; ``window_s``: [first, last] sample time of the window [s];
          ``stance_source``: 'contacts' or 'lift'; ``contact_threshold_N`` (None for lift);
          ``min_phase_samples``: shortest stance (lift: also swing) [samples];
          ``swing_advance_fraction``, ``swing_lift_fraction``: a contact gap is a swing
          when the leg moves forward (against its stance direction) or its foot rises by at
          least this fraction of its range (:func:`swing_gaps`; None for lift or when
          unused); ``protraction_frequency_hz``: median protraction frequency in the window
          [Hz]; ``stride_period_s``: the stride period these use [s];
          ``window_strides``, ``samples_per_stride``, ``stride_metrics_reliable``,
          ``stride_metrics_notes``: whether window and log rate support stride metrics
          (a :class:`GaitReliabilityWarning` is emitted when not);
          ``phase_defined_fraction``: window fraction with all six event phases defined.
        - ``r_tri``, ``r_a``, ``r_b``: order parameters [0, 1] from the event phase (0 if the
          phase is never defined); ``tripod_phase_deg``: mean arg Z_A - arg Z_B in
          [0, 360), ideal 180; ``r_tri_analytic``: R_tri from the Hilbert phase (check).
        - ``tcs_mean`` [0, 1], ``tcs_steps``, ``tcs_qualifying_steps`` (t2 > 0): see
          :func:`tripod_coordination_strength`.
        - ``gait_label``: 'tripod', 'tetrapod', 'wave', 'unclassified' (farther than
          ``template_label_max_distance_rad`` from every template) or 'none' (a phase
          undefined); ``nearest_template``; ``template_distance_rad``: RMS circular distance
          to it; ``template_distances_rad``: {template: distance} (see
          :func:`template_distance`).
        - ``gait_class_fraction``: {tripod, tetrapod, grounded, airborne, other} fractions.
        - ``stride_frequency_hz``, ``stride_count``, ``duty_factor`` (median per stride),
          ``duty_factor_mean``: {leg: ...}.
        - ``relative_phase_deg``: {leg: circular mean phase lead over L1 in [0, 360)};
          ``plv``: {leg: PLV vs L1}; ``relative_phase_matrix_deg``: 6x6, row i column j =
          lead of j over i; ``plv_matrix``: 6x6.
        - ``forward_distance_m``, ``forward_speed_m_per_s``,
          ``forward_speed_body_lengths_per_s``, ``lateral_drift_m`` (positive = left),
          ``heading_drift_deg_per_s`` (positive = turning left), ``heading_change_deg``: see
          :func:`body_motion`.
        - ``muscle_work_J``: positive muscle work in the window (:func:`muscle_positive_work`);
          ``min_travel_m``: shortest forward distance with a cost of transport [m];
          ``cost_of_transport``: work / (mass g |forward distance|), None below it.
    """
    cfg = GaitSettings() if settings is None else settings
    legs = tuple(str(leg) for leg in legs)
    n_legs = len(legs)
    if n_legs == 0 or len(set(legs)) != n_legs:
        raise ValueError(f"legs must be one or more distinct names, got {list(legs)}")
    hexapod = legs == LEGS
    t = _check_time(time_s)
    n = t.size
    prot = _check_shape("protraction_rad", protraction_rad, n, n_legs)
    lift = _check_shape("lift_rad", lift_rad, n, n_legs)
    if mass_kg <= 0 or body_length_m <= 0:
        raise ValueError(
            f"mass_kg and body_length_m must be > 0, got {mass_kg} kg and {body_length_m} m"
        )
    i0, i1 = _window_bounds(t, start_s, end_s)
    dt = _sample_period(t)
    min_samples = max(1, int(round(cfg.min_phase_s / dt)))

    # stride period: the protraction rhythm in the window, else (legs that move in a window
    # too short to time them) over the whole record
    window_oscillations = _oscillations(t[i0:i1], prot[i0:i1], cfg.min_oscillation_amplitude_rad)
    f_prot = _median_frequency(window_oscillations)
    f_rhythm = f_prot
    moving = any(o.amplitude > cfg.min_oscillation_amplitude_rad for o in window_oscillations)
    if not math.isfinite(f_rhythm) and moving:
        f_rhythm = protraction_frequency(t, prot, cfg.min_oscillation_amplitude_rad)
    stride_period = 1.0 / f_rhythm if math.isfinite(f_rhythm) else math.nan

    # stance
    threshold: float | None = None
    if contact_force_N is not None:
        contacts = _check_shape("contact_force_N", contact_force_N, n, n_legs)
        threshold = (
            float(contact_threshold_N)
            if contact_threshold_N is not None
            else cfg.contact_threshold_fraction * mass_kg * cfg.gravity_m_per_s2 / n_legs
        )
        raw_contact = np.nan_to_num(contacts, nan=-np.inf) > threshold
        if cfg.swing_advance_fraction is None and cfg.swing_lift_fraction is None:
            stance = stance_from_contacts(contacts, threshold, min_samples)
        else:
            stance = motion_stance(
                raw_contact,
                prot,
                lift,
                min_samples,
                cfg.swing_advance_fraction,
                cfg.swing_lift_fraction,
                cfg.min_oscillation_amplitude_rad,
            )
        source = "contacts"
    else:
        low, high = lift_thresholds(
            lift, cfg.lift_low_fraction, cfg.lift_high_fraction, cfg.min_lift_hysteresis_rad
        )
        raw = stance_from_lift(lift, low, high)
        stance = np.stack([debounce(raw[:, j], min_samples) for j in range(n_legs)], axis=1)
        source = "lift"

    # events, strides, phases
    td_idx, lo_idx = events(stance)
    phase = event_phase(t, [t[i] for i in td_idx])
    strides = [leg_strides(t, stance[:, j], i0, i1) for j in range(n_legs)]
    freqs = np.array([s.frequency_hz for s in strides])
    f_stride = float(np_median(freqs[np.isfinite(freqs)])) if np.any(np.isfinite(freqs)) else 0.0
    a_phase = analytic_phase(t, prot, f_stride if f_stride > 0 else math.nan)

    w_phase = phase[i0:i1]
    defined = np.all(np.isfinite(w_phase), axis=1)
    defined_fraction = float(np.count_nonzero(defined) / defined.size) if defined.size else 0.0
    # the unit phasors exp(i theta) of the event phase (NaN where undefined), made once for
    # the phase metrics: over the run for the R_tri series (hexapod), else over the window
    phasors = np.exp(1j * (phase if hexapod else w_phase))
    w_phasors = phasors[i0:i1] if hexapod else phasors
    mean_rel, plv = _relative_phase_matrix(w_phasors)
    coord = coordination(
        legs, plv, freqs, cfg.min_phase_locking, cfg.max_stride_frequency_deviation
    )
    label, distance, distances, max_distance, label_reason = _label(
        mean_rel[0], coord, cfg, TEMPLATE_SETS.get(n_legs), n_legs
    )
    tripod: dict[str, Any] = {}
    if hexapod:
        order = _tripod_order(w_phasors[defined], defined_fraction)
        order_analytic = tripod_order(a_phase[i0:i1])
        tcs = tripod_coordination_strength(t, stance, float(t[i0]), float(t[i1 - 1]))
        tripod = {
            "r_tri": order.r_tri,
            "r_a": order.r_a,
            "r_b": order.r_b,
            "tripod_phase_deg": _deg_0_360(order.tripod_phase_rad),
            "r_tri_analytic": (
                order_analytic.r_tri if order_analytic.defined_fraction > 0 else None
            ),
            "tcs_mean": tcs.mean,
            "tcs_steps": tcs.steps,
            "tcs_qualifying_steps": tcs.qualifying_steps,
            "gait_class_fraction": gait_class_fractions(stance[i0:i1]),
        }
    rel = _stride_reliability(float(t[i1 - 1] - t[i0]), dt, stride_period, cfg, coord)
    for note in rel.notes if rel.reliable is False else []:
        warnings.warn(note, GaitReliabilityWarning, stacklevel=2)

    metrics: dict[str, Any] = {
        "legs": list(legs),
        "window_s": [float(t[i0]), float(t[i1 - 1])],
        "stance_source": source,
        "contact_threshold_N": threshold,
        "min_phase_samples": min_samples,
        "swing_advance_fraction": cfg.swing_advance_fraction if threshold is not None else None,
        "swing_lift_fraction": cfg.swing_lift_fraction if threshold is not None else None,
        "protraction_frequency_hz": f_prot,
        "stride_period_s": stride_period,
        "window_strides": rel.window_strides,
        "samples_per_stride": rel.samples_per_stride,
        "stride_metrics_reliable": rel.reliable,
        "stride_metrics_notes": rel.notes,
        "phase_defined_fraction": defined_fraction,
        **{k: tripod[k] for k in TRIPOD_METRIC_KEYS[:8] if hexapod},
        "gait_label": label,
        "gait_label_reason": label_reason,
        "nearest_template": nearest_template_name(distances),
        "template_distance_rad": distance,
        "template_label_max_distance_rad": max_distance,
        "template_distances_rad": distances,
        **({"gait_class_fraction": tripod["gait_class_fraction"]} if hexapod else {}),
        "stride_frequency_hz": _per_leg(legs, freqs),
        "stride_count": {leg: int(s.periods_s.size) for leg, s in zip(legs, strides, strict=True)},
        "duty_factor": _per_leg(legs, [s.duty_factor_median for s in strides]),
        "duty_factor_mean": _per_leg(legs, [s.duty_factor_mean for s in strides]),
        "relative_phase_deg": _per_leg(legs, [_deg_0_360(x) for x in mean_rel[0]]),
        "plv": _per_leg(legs, plv[0]),
        "phase_locking": _per_leg(legs, coord.phase_locking),
        "relative_phase_matrix_deg": [[_deg_0_360(x) for x in row] for row in mean_rel],
        "plv_matrix": plv,
    }

    # whole body
    motion: dict[str, float] = {}
    if body_position_m is not None and body_quat_wxyz is not None:
        pos = _check_shape("body_position_m", body_position_m, n, 3)
        quat = _check_shape("body_quat_wxyz", body_quat_wxyz, n, 4)
        motion = body_motion(t[i0:i1], pos[i0:i1], quat[i0:i1])
    work = math.nan
    if force_N is not None and velocity_m_per_s is not None:
        f = _check_shape("force_N", force_N, n, None)
        v = _check_shape("velocity_m_per_s", velocity_m_per_s, n, f.shape[1])
        work = muscle_positive_work(t[i0:i1], f[i0:i1], v[i0:i1])
    speed = motion.get("forward_speed_m_per_s", math.nan)
    distance_m = motion.get("forward_distance_m", math.nan)
    metrics.update(
        {
            "forward_distance_m": distance_m,
            "forward_speed_m_per_s": speed,
            "forward_speed_body_lengths_per_s": speed / body_length_m,
            "heading_drift_deg_per_s": motion.get("heading_drift_deg_per_s", math.nan),
            "heading_change_deg": motion.get("heading_change_deg", math.nan),
            "lateral_drift_m": motion.get("lateral_drift_m", math.nan),
            "muscle_work_J": work,
            "min_travel_m": cfg.min_travel_body_lengths * body_length_m,
            "cost_of_transport": cost_of_transport(
                work,
                mass_kg,
                distance_m,
                cfg.gravity_m_per_s2,
                min_distance_m=cfg.min_travel_body_lengths * body_length_m,
            ),
        }
    )
    window = np.zeros(n, dtype=bool)
    window[i0:i1] = True
    return GaitAnalysis(
        time_s=t,
        window=window,
        stance=stance,
        phase_rad=phase,
        analytic_phase_rad=a_phase,
        r_tri_series=(
            _r_tri_series(t, phasors, cfg.r_tri_window_s) if hexapod else np.full(n, np.nan)
        ),
        touchdown_idx=td_idx,
        liftoff_idx=lo_idx,
        metrics=to_jsonable(metrics),
        legs=legs,
    )
