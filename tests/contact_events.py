"""Reference gait events for the tests, straight from a foot's contact force (and, for the
swing rule of the analysis, the leg's angles), written as plain loops."""

from __future__ import annotations

import numpy as np


def touchdowns_from_contacts(
    time_s: np.ndarray, force_N: np.ndarray, threshold_N: float, min_swing_s: float
) -> np.ndarray:
    """Touchdown times: the force rises above the threshold after at least min_swing_s
    below it (so the bounces of a landing foot, and brief unloading in stance, are not
    steps)."""
    on = force_N > threshold_N
    rise = np.flatnonzero(~on[:-1] & on[1:]) + 1
    fall = np.flatnonzero(on[:-1] & ~on[1:]) + 1
    out = []
    for r in rise:
        before = fall[fall < r]
        if before.size and time_s[r] - time_s[before[-1]] >= min_swing_s - 1e-9:
            out.append(time_s[r])
    return np.asarray(out)


def touchdowns_after_swings(
    time_s: np.ndarray,
    force_N: np.ndarray,
    threshold_N: float,
    protraction_rad: np.ndarray,
    lift_rad: np.ndarray,
    fraction: float = 0.5,
) -> np.ndarray:
    """Touchdown times: the force rises above the threshold after a gap in which the leg
    moved forward (protraction up) by at least ``fraction`` of its 2-98 % range, or its foot
    rose by that fraction of the lift range, measured from the last loaded sample. The
    leg here walks forward (its stance direction is backward)."""
    on = force_N > threshold_N
    p_range = np.percentile(protraction_rad, 98) - np.percentile(protraction_rad, 2)
    l_range = np.percentile(lift_rad, 98) - np.percentile(lift_rad, 2)
    out = []
    last_on = None
    for k in range(on.size):
        if on[k]:
            if last_on is not None and last_on < k - 1:
                gap = slice(last_on, k + 1)
                advance = np.max(protraction_rad[gap]) - protraction_rad[last_on]
                rise = np.max(lift_rad[gap]) - lift_rad[last_on]
                if advance >= fraction * p_range or rise >= fraction * l_range:
                    out.append(time_s[k])
            last_on = k
    return np.asarray(out)
