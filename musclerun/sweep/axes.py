"""The axes of a sweep figure: a swept key as written on the command line (``KEY``,
``KEY[i]`` for component i of a vector, ``KEY|norm`` for its magnitude), its plotted value
in each row of a summary.csv, and where the base experiment lies on it."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from musclerun.config import Experiment, lookup
from musclerun.errors import ConfigError
from musclerun.sweep.sweep_table import cell_value

FloatArray = NDArray[np.float64]


# An axis as written on the command line: a column, one component of a vector, its norm.
_AXIS_FORM = re.compile(r"^(?P<key>[^\[\]|=\s]+)(?:\[(?P<index>-?\d+)\]|\|(?P<op>\w+))?$")


AXIS_FORMS = "KEY, KEY[i] (component i of a vector) or KEY|norm (its magnitude)"


@dataclass(frozen=True)
class Axis:
    """A swept key as plotted: its summary.csv column, and for a vector (an impulse
    ``[x, y, z]``) one component (``KEY[0]``) or the magnitude (``KEY|norm``)."""

    text: str
    key: str
    index: int | None = None
    norm: bool = False

    @property
    def whole(self) -> bool:
        return self.index is None and not self.norm


def parse_axis(text: str, option: str = "--x") -> Axis:
    """``KEY``, ``KEY[i]`` or ``KEY|norm`` -> :class:`Axis`.

    Raises:
        ConfigError: another form (``KEY|abs``, ``KEY[a]``), naming the option and the forms.
    """
    match = _AXIS_FORM.match(text.strip())
    if match is None or (match["op"] is not None and match["op"] != "norm"):
        raise ConfigError(f"{option} {text!r}: not an axis; valid: {AXIS_FORMS}")
    index = match["index"]
    return Axis(
        text.strip(), match["key"], None if index is None else int(index), bool(match["op"])
    )


def as_vector(value: Any) -> list[float] | None:
    """A list of numbers as floats, or None for anything else."""
    if not isinstance(value, list) or not value:
        return None
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        return None
    return [float(v) for v in value]


def axis_value(axis: Axis, value: Any, path: Path, option: str, cell: str) -> Any:
    """The value an axis plots of one override value: a float, a category text, a tuple
    (a whole vector, for ``--at``) or None (an empty cell)."""
    if value is None:
        return None
    vector = as_vector(value)
    if vector is None:
        if not axis.whole:
            raise ConfigError(
                f"{path}: {option} {axis.text}: {axis.key} is not a vector (values like "
                f"{cell}); valid: {axis.key}"
            )
        if isinstance(value, bool):
            return 1.0 if value else 0.0
        return value if isinstance(value, float) else cell
    if axis.norm:
        return math.sqrt(sum(v * v for v in vector))
    if axis.index is not None:
        if not 0 <= axis.index < len(vector):
            raise ConfigError(
                f"{path}: {option} {axis.text}: {axis.key} has {len(vector)} components; valid: "
                f"{axis.key}[0] to {axis.key}[{len(vector) - 1}] or {axis.key}|norm"
            )
        return vector[axis.index]
    return tuple(vector)


@dataclass(frozen=True)
class AxisColumn:
    """One axis over the chosen rows: per row its plotted position (NaN: an empty cell),
    and the category names when the values are texts (leg names): position i is ticks[i]."""

    positions: FloatArray
    ticks: list[str] | None


def axis_column(
    rows: Sequence[Mapping[str, str]], axis: Axis, path: Path, option: str
) -> AxisColumn:
    """Read one axis off the rows; a vector needs a component or ``|norm``."""
    values = [axis_value(axis, cell_value(r[axis.key]), path, option, r[axis.key]) for r in rows]
    if any(isinstance(v, tuple) for v in values):
        example = next(r[axis.key] for r in rows if r[axis.key].startswith("["))
        n = len(cell_value(example))
        raise ConfigError(
            f"{path}: {option} {axis.key}: a vector (values like {example}); plot a component "
            f"{axis.key}[0] to {axis.key}[{n - 1}] or its magnitude {axis.key}|norm"
        )
    if any(isinstance(v, str) for v in values):
        ticks = list(dict.fromkeys(str(v) for v in values if v is not None))
        pos = [math.nan if v is None else float(ticks.index(str(v))) for v in values]
        return AxisColumn(np.array(pos, dtype=float), ticks)
    pos = [math.nan if v is None else float(v) for v in values]
    return AxisColumn(np.array(pos, dtype=float), None)


def base_value(base: Experiment, key: str) -> float | None:
    """The base experiment's value of a swept key (a number), or None."""
    if key == "seed":
        return float(base.seed)
    try:
        value = lookup(base.model_dump(mode="json"), key.split("."))
    except (KeyError, TypeError):
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def base_position(base: Experiment, axis: Axis, ticks: Sequence[str] | None) -> float | None:
    """Where the base experiment lies on an axis (its value, component, norm or category
    index), or None."""
    if axis.whole and ticks is None:
        return base_value(base, axis.key)
    try:
        value = lookup(base.model_dump(mode="json"), axis.key.split("."))
    except (KeyError, TypeError, IndexError):
        return None
    if ticks is not None:
        return float(ticks.index(str(value))) if str(value) in ticks else None
    vector = as_vector(value)
    if vector is None:
        return None
    if axis.norm:
        return math.sqrt(sum(v * v for v in vector))
    return vector[axis.index] if axis.index is not None and axis.index < len(vector) else None
