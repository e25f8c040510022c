"""Frame times: which logged sample each video frame shows (the signal held between
samples)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from musclerun.render.errors import RenderError

FloatArray = npt.NDArray[np.float64]


def frame_indices(
    time_s: FloatArray, fps: float, start_s: float | None = None, end_s: float | None = None
) -> tuple[FloatArray, npt.NDArray[np.intp]]:
    """Video frame times and, for each, the index of the sample it shows.

    Frames are at ``t0 + k / fps`` for ``t0 + k / fps <= t1`` with ``t0 = max(start_s, first
    sample)`` and ``t1 = min(end_s, last sample)``; each shows the last sample at or before
    its time (the signal is held between samples). ``time_s``: ascending sample times [s],
    shape (n,). Returns ``(frame_times (m,), sample_indices (m,))``.

    Raises:
        RenderError: no samples, a bad fps, or a time range without samples.
    """
    if not (fps > 0 and math.isfinite(fps)):
        raise RenderError(f"fps must be a positive number, got {fps}")
    if len(time_s) == 0:
        raise RenderError("the log has no samples to render")
    first, last = float(time_s[0]), float(time_s[-1])
    t0 = first if start_s is None else max(first, float(start_s))
    t1 = last if end_s is None else min(last, float(end_s))
    if start_s is not None and end_s is not None and start_s > end_s:
        raise RenderError(f"--from ({start_s:g} s) is after --to ({end_s:g} s)")
    if t0 > t1:
        raise RenderError(
            f"no samples between {t0:g} s and {t1:g} s; the log spans {first:g} s to {last:g} s"
        )
    n = int(math.floor((t1 - t0) * fps + 1e-6)) + 1
    times = t0 + np.arange(n) / fps
    idx = np.searchsorted(time_s, times + 1e-9, side="right") - 1
    return times, np.clip(idx, 0, len(time_s) - 1)


def held(stream_t: FloatArray, values: FloatArray, t: FloatArray) -> FloatArray:
    """``values`` (on ``stream_t``) at the times ``t``: the last sample at or before each."""
    idx = np.clip(np.searchsorted(stream_t, t + 1e-9, side="right") - 1, 0, len(stream_t) - 1)
    return values[idx]
