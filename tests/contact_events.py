"""Reference gait events for the tests, straight from a foot's contact force."""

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
