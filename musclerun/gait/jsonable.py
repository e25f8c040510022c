"""Metrics as plain JSON: numpy values to Python types, NaN to ``None``, and rounding to
significant digits."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np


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
