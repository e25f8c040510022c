"""Stance per leg (True while the foot carries load) from contact forces, from contacts and
the leg's motion (a gap in the contact is a swing only when the leg swings), or from the lift
angle (a Schmitt trigger); debouncing of short runs."""

from __future__ import annotations

import heapq
import math

import numpy as np
import numpy.typing as npt

from musclerun.gait.settings import GaitSettings
from musclerun.gait.signals import BoolArray, FloatArray, IntArray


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
    p2, p98 = np.nanpercentile(lift, [2.0, 98.0], axis=0)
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
