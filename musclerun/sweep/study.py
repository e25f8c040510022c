"""Expansion: one experiment file with a ``sweep:`` section -> its validated runs."""

from __future__ import annotations

import copy
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from musclerun.config import (
    Experiment,
    LinearRange,
    SweepConfig,
    SweepValues,
    apply_set,
    build_experiment,
    check_sweep_key,
    lookup,
    read_with_sets,
    read_yaml,
)
from musclerun.errors import (
    ConfigError,
    ModelError,
)
from musclerun.runid import (
    SIGNIFICANT_DIGITS,
    format_run_id,
)

# Fields of an experiment that cannot make expand.resolve fail (used to resolve each distinct
# model-dependent configuration once, not once per seed).
_RESOLVE_IRRELEVANT = ("name", "description", "duration_s", "seed", "initial_state", "log")
# Fields that resolve reads only through expand.neuron_params and expand.mixing_matrix: a run
# that differs from the one resolved before it only in these (and the irrelevant fields) is
# checked by those two functions on that run's body, not by compiling its model again.
_CONTROLLER = ("neuron", "coupling")


# --------------------------------------------------------------------------------------------
# expansion
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """One point of a study: its id, the overrides that define it, its validated experiment."""

    run_id: str
    overrides: dict[str, Any]
    experiment: Experiment


@dataclass(frozen=True)
class Study:
    """An experiment file expanded into its runs (all validated and resolved once).

    Attributes:
        path: the experiment file.
        base: the experiment without the sweep's overrides (``base.sweep`` is the sweep).
        keys: the override keys in run-id order (grid, zip, random, then ``seed``).
        runs: the points, in expansion order.
        definition: the file's content after ``--set``, model path absolute (-> sweep.yaml).
        sets: the ``--set`` assignments that were applied.
    """

    path: Path
    base: Experiment
    keys: tuple[str, ...]
    runs: tuple[RunSpec, ...]
    definition: dict[str, Any]
    sets: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.base.name

    def __len__(self) -> int:
        return len(self.runs)


def _tidy(value: float) -> float:
    """``value`` rounded to 12 significant digits (0.30000000000000004 -> 0.3)."""
    return float(f"{value:.{SIGNIFICANT_DIGITS}g}")


def _values(spec: SweepValues) -> list[Any]:
    if isinstance(spec, LinearRange):
        return [_tidy(v) for v in spec.values()]
    return list(spec)


def _check_sweep_key(
    source: str, section: str, key: str, base_data: dict[str, Any], value: Any
) -> None:
    """The key is in the schema, and its named entries (coupling groups) are in the file."""
    label = f"{source}: sweep.{section}.{key}"
    check_sweep_key(key, label)
    apply_set(copy.deepcopy(base_data), key.split("."), copy.deepcopy(value), label)


def sweep_axes(
    sweep: SweepConfig, source: str, base_data: dict[str, Any]
) -> tuple[list[str], list[list[dict[str, Any]]]]:
    """The override keys and the factors of the product (each a list of partial points)."""
    keys: list[str] = []
    axes: list[list[dict[str, Any]]] = []
    for key, spec in sweep.grid.items():
        values = _values(spec)
        if not values:
            raise ConfigError(f"{source}: sweep.grid.{key}: needs at least one value")
        _check_sweep_key(source, "grid", key, base_data, values[0])
        keys.append(key)
        axes.append([{key: v} for v in values])
    if sweep.zip:
        columns = {}
        for key, spec in sweep.zip.items():
            columns[key] = _values(spec)
            if columns[key]:
                _check_sweep_key(source, "zip", key, base_data, columns[key][0])
        lengths = {len(v) for v in columns.values()}
        if len(lengths) != 1:
            got = ", ".join(f"{k}: {len(v)}" for k, v in columns.items())
            raise ConfigError(f"{source}: sweep.zip: the lists must have equal lengths; got {got}")
        n = lengths.pop()
        if n == 0:
            raise ConfigError(f"{source}: sweep.zip: the lists need at least one value")
        keys += list(columns)
        axes.append([{k: v[i] for k, v in columns.items()} for i in range(n)])
    if sweep.random is not None:
        r = sweep.random
        for key, (low, high) in r.ranges.items():
            _check_sweep_key(source, "random.ranges", key, base_data, low)
            if low > high:
                raise ConfigError(
                    f"{source}: sweep.random.ranges.{key}: needs low <= high, got [{low}, {high}]"
                )
        names = list(r.ranges)
        lows = np.array([r.ranges[k][0] for k in names], dtype=float)
        highs = np.array([r.ranges[k][1] for k in names], dtype=float)
        draws = np.random.default_rng(r.seed).uniform(lows, highs, size=(r.n, len(names)))
        keys += names
        axes.append([{k: _tidy(float(row[j])) for j, k in enumerate(names)} for row in draws])
    if sweep.seeds is not None:
        seeds = list(range(sweep.seeds)) if isinstance(sweep.seeds, int) else list(sweep.seeds)
        if not seeds:
            raise ConfigError(f"{source}: sweep.seeds: needs a count >= 1 or a non-empty list")
        if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
            raise ConfigError(f"{source}: sweep.seeds: seeds must be distinct and >= 0")
        keys.append("seed")
        axes.append([{"seed": s} for s in seeds])
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise ConfigError(
            f"{source}: sweep: key(s) {', '.join(repeated)} appear in more than one place "
            "(grid, zip, random, seeds); give each key once"
        )
    return keys, axes


def scene_off_unless_asked(exp: Experiment) -> Experiment:
    """The experiment of a study's run: without the 3D scene (``log.scene_rate_hz`` 0)
    unless the file, a ``--set`` or a swept key sets ``log.scene_rate_hz``. The scene is
    for looking at single runs; ``musclerun scene LOG`` adds it to any log afterwards,
    identical to what the run would have written."""
    if "scene_rate_hz" in exp.log.model_fields_set:
        return exp
    return exp.model_copy(update={"log": exp.log.model_copy(update={"scene_rate_hz": 0.0})})


def _point_experiment(
    base_data: dict[str, Any], overrides: Mapping[str, Any], source: str, base_dir: Path
) -> Experiment:
    data = copy.deepcopy(base_data)
    for key, value in overrides.items():
        apply_set(data, key.split("."), copy.deepcopy(value), f"{source}: {key}")
    return scene_off_unless_asked(build_experiment(data, source, base_dir))


def _canonical(exp: Experiment, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The overrides as the validated experiment holds them (YAML's '1.0e13' -> 1e13)."""
    dump: Any = exp.model_dump(mode="json")
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        try:
            out[key] = lookup(dump, key.split("."))
        except KeyError:
            out[key] = value
    return out


def _resolve_key(exp: Experiment) -> str:
    return exp.model_dump_json(exclude=set(_RESOLVE_IRRELEVANT))


def _model_key(exp: Experiment) -> str:
    """:func:`_resolve_key` without the controller's fields (:data:`_CONTROLLER`)."""
    return exp.model_dump_json(exclude=set(_RESOLVE_IRRELEVANT + _CONTROLLER))


class _Checker:
    """Checks that each run of a study resolves (:func:`musclerun.expand.resolve`), with the
    errors resolve raises, doing each piece of work once: a run equal to one checked before
    (but for :data:`_RESOLVE_IRRELEVANT`) is not checked again, and a run that differs from
    the last resolved one only in the controller's fields is checked by the two functions
    that read them (neuron parameters, coupling matrix) on that run's body: its model,
    world, muscles and events are the last one's."""

    def __init__(self) -> None:
        self._checked: set[str] = set()
        self._last: tuple[str, Any] | None = None  # (model key, resolved run)

    def check(self, exp: Experiment, source: str) -> None:
        """ConfigError (as resolve raises it) when ``exp`` does not resolve."""
        from musclerun.expand import mixing_matrix, neuron_params, resolve  # mujoco on use

        key = _resolve_key(exp)
        if key in self._checked:
            return
        model_key = _model_key(exp)
        if self._last is not None and self._last[0] == model_key:
            body = self._last[1].body
            neuron_params(exp, body.muscle_names, source)
            mixing_matrix(exp, body.muscle_names, source, body.leg_muscle)
        else:
            try:
                run = resolve(exp, source)
            except ModelError as err:
                raise ConfigError(f"{source}: model: {err}") from None
            self._last = (model_key, run)
        self._checked.add(key)


def run_label(path: Path, run_id: str) -> str:
    """How errors name one run of a study file: ``<file> [run <id>]``."""
    return f"{path} [run {run_id}]"


def expand_study(path: Path | str, sets: Sequence[str] | None = None) -> Study:
    """Read an experiment file and expand its sweep into validated, resolved runs.

    Args:
        path: the experiment YAML; without a ``sweep:`` section it is a study of one run.
        sets: ``dotted.key=value`` overrides applied to the file before expansion (they may
            change the base experiment and the sweep itself).

    Raises:
        ConfigError: naming the file (and for a bad point the run id and the field): an
            invalid file or ``--set``, an unknown sweep key, zip lists of unequal length,
            duplicate run ids, or a point whose experiment does not validate or resolve.
    """
    path = Path(path)
    source = str(path)
    data = read_with_sets(path, sets)
    base_dir = path.resolve().parent
    base = build_experiment(data, source, base_dir)
    if base.optimize is not None:
        raise ConfigError(
            f"{source}: optimize: this file defines a search; run it with "
            f"'musclerun optimize {path}', or remove the optimize section"
        )
    sweep = base.sweep if base.sweep is not None else SweepConfig()
    base_data = {k: v for k, v in data.items() if k != "sweep"}
    keys, axes = sweep_axes(sweep, source, base_data)

    runs: list[RunSpec] = []
    seen: dict[str, dict[str, Any]] = {}
    checker = _Checker()
    for combo in itertools.product(*axes):
        merged = {k: v for part in combo for k, v in part.items()}
        raw = {k: merged[k] for k in keys}
        exp = _point_experiment(base_data, raw, run_label(path, format_run_id(raw)), base_dir)
        overrides = _canonical(exp, raw)
        rid = format_run_id(overrides)
        if rid in seen:
            raise ConfigError(
                f"{source}: sweep: two points get the same run id '{rid}' "
                f"({seen[rid]} and {overrides}); make the values distinct"
            )
        seen[rid] = overrides
        checker.check(exp, run_label(path, rid))
        runs.append(RunSpec(rid, overrides, exp))

    definition = copy.deepcopy(data)
    definition["model"] = str(base.model)
    return Study(path, base, tuple(keys), tuple(runs), definition, tuple(sets or ()))


def expand_base(path: Path | str) -> Experiment:
    """The base experiment of a study file (validated, sweep not expanded)."""
    path = Path(path)
    return build_experiment(read_yaml(path), str(path), path.resolve().parent)
