"""Loading an experiment: the file's dict, its ``--set`` overrides applied (sweep keys
checked), validated into an :class:`~musclerun.config.schema.Experiment` whose model path is
resolved against the file's folder."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from musclerun.config.messages import format_validation_error
from musclerun.config.overrides import (
    DOTTED_KEY_SECTIONS,
    apply_set,
    check_sweep_key,
    parse_set,
)
from musclerun.config.schema import Experiment
from musclerun.config.yaml_io import read_yaml
from musclerun.errors import ConfigError


def build_experiment(data: dict[str, Any], source: str, base_dir: Path) -> Experiment:
    """Validate a raw dict into an Experiment; the model path is resolved against base_dir."""
    try:
        exp = Experiment.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(source, err, data)) from None
    if not exp.model.is_absolute():
        exp.model = (base_dir / exp.model).resolve()
    return exp


def apply_sets(data: dict[str, Any], sets: Sequence[str] | None, label: str) -> dict[str, Any]:
    """Apply ``--set dotted.key=value`` overrides to an experiment dict in place.

    ``label`` (the file name) starts every error line. Returns ``data``. Coupling groups are
    addressed by name (``coupling.groups.ipsilateral.beta=0.3``); in the sweep sections
    everything after ``sweep.grid.``, ``sweep.zip.`` or ``sweep.random.ranges.`` is the swept
    key (``sweep.grid.neuron.w_s=[0.1, 0.2]``; the value null removes it).
    """
    for assignment in sets or []:
        parts, value = parse_set(assignment)
        where = f"{label}: --set {'.'.join(parts)}"
        if len(parts) == 3 and tuple(parts[:2]) in DOTTED_KEY_SECTIONS[:2] + (
            DOTTED_KEY_SECTIONS[3],
        ):
            check_sweep_key(parts[2], where)
        elif len(parts) == 4 and tuple(parts[:3]) == DOTTED_KEY_SECTIONS[2]:
            check_sweep_key(parts[3], where)
        apply_set(data, parts, value, where)
    return data


def read_with_sets(path: Path, sets: Sequence[str] | None) -> dict[str, Any]:
    """The experiment file as a dict with ``--set dotted.key=value`` overrides applied."""
    return apply_sets(read_yaml(path), sets, str(path))


def load_experiment(
    path: Path | str,
    sets: list[str] | None = None,
    *,
    seed: int | None = None,
    duration_s: float | None = None,
) -> Experiment:
    """Load and validate an experiment file, applying ``--set`` style overrides.

    Raises ConfigError with one line naming the file, the field and what is valid.
    """
    path = Path(path)
    data = read_with_sets(path, sets)
    if seed is not None:
        data["seed"] = seed
    if duration_s is not None:
        data["duration_s"] = duration_s
    return build_experiment(data, str(path), path.resolve().parent)
