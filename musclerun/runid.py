"""Run ids: the overrides of a run as one stable, filesystem-safe name.

Sweeps name each run's folder by its id, ``simulate`` and ``rerun`` record it in the log,
and ``summary.csv`` writes override values the same way.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping
from typing import Any

SIGNIFICANT_DIGITS = 12  # floats in ids and summary columns
MAX_RUN_ID_CHARS = 200
UNSAFE_ID_CHARS = re.compile(r"[^A-Za-z0-9._=,+\-]")


def format_value(value: Any) -> str:
    """A value as written in run ids and summary.csv override columns (compact, stable)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.{SIGNIFICANT_DIGITS}g}"
    if isinstance(value, int | str):
        return str(value)
    return json.dumps(value, separators=(",", ":"), sort_keys=True)


def format_run_id(overrides: Mapping[str, Any]) -> str:
    """The run id of a point: ``key=value`` pairs in the given key order, filesystem-safe.

    ``{"coupling.alpha": 0.2, "seed": 3}`` -> ``coupling.alpha=0.2,seed=3``; no overrides ->
    ``base``. Ids longer than 200 characters are cut and end in a hash of the full text.
    """
    if not overrides:
        return "base"
    text = ",".join(f"{k}={format_value(v)}" for k, v in overrides.items())
    safe = UNSAFE_ID_CHARS.sub("_", text)
    if len(safe) > MAX_RUN_ID_CHARS:
        digest = hashlib.sha1(text.encode()).hexdigest()[:10]
        safe = f"{safe[: MAX_RUN_ID_CHARS - 11]}-{digest}"
    return safe
