"""A search definition: an experiment file with an ``optimize:`` section, read and checked.

:func:`expand_search` reads the file (``--set`` applied), validates the section and the
base experiment, checks every parameter key (a dotted experiment key, as in sweeps), that
the objective and constraints name metrics of ``metrics.json``, and that the experiment
at the centre of the bounds validates. It fixes what the search will do: the parameter
space, the seeds, the duration per evaluation, the population and the number of
generations.

Candidates live in normalised coordinates ``u`` in [0, 1]^d; :meth:`Search.values` maps
them onto the bounds (``low + u (high - low)``), rounded to 12 significant digits (as
sweep values are: the run id and history.csv then reproduce the value exactly).
"""

from __future__ import annotations

import copy
import difflib
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.config import (
    Experiment,
    OptimizeConfig,
    apply_set,
    build_experiment,
    check_sweep_key,
    lookup,
    read_with_sets,
)
from musclerun.errors import ConfigError

DEFAULT_SIGMA0 = 0.25


@dataclass(frozen=True)
class Search:
    """A validated search.

    Attributes:
        path: the experiment file.
        base: its experiment (the optimize section included).
        base_data: the file's content after ``--set``, without ``optimize`` and ``sweep``:
            every candidate's experiment is this with the candidate's values.
        keys, low, high: the parameters and their bounds.
        x0: the start in normalised coordinates: the base experiment's values (clipped to
            the bounds; the centre where the file has none).
        seeds: the seeds every candidate is scored on.
        duration_s: simulated time per evaluation [s].
        population: candidates per generation.
        generations: generations the budget allows.
        definition: the file's content after ``--set``, model path absolute (search.yaml).
        sets: the ``--set`` assignments that were applied.
        scenarios: the overrides of each scenario (the points of the file's ``sweep:``
            section, e.g. terrains), every candidate is scored on each, on every seed;
            ``({},)`` without a sweep section.
        scenario_ids: their run ids (``""`` without a sweep section).
    """

    path: Path
    base: Experiment
    base_data: dict[str, Any]
    keys: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    x0: np.ndarray
    seeds: tuple[int, ...]
    duration_s: float
    population: int
    generations: int
    definition: dict[str, Any]
    sets: tuple[str, ...] = ()
    scenarios: tuple[dict[str, Any], ...] = ({},)
    scenario_ids: tuple[str, ...] = ("",)

    @property
    def config(self) -> OptimizeConfig:
        assert self.base.optimize is not None
        return self.base.optimize

    @property
    def name(self) -> str:
        return self.base.name

    @property
    def evaluations_per_candidate(self) -> int:
        return len(self.scenarios) * len(self.seeds)

    @property
    def evaluations_per_generation(self) -> int:
        return self.population * self.evaluations_per_candidate

    def values(self, u: npt.ArrayLike) -> dict[str, float]:
        """The parameter values of the normalised point ``u`` (clipped to [0, 1])."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        vals = self.low + u * (self.high - self.low)
        return {k: _tidy(float(v)) for k, v in zip(self.keys, vals, strict=True)}

    def experiment(
        self,
        values: Mapping[str, Any],
        seed: int,
        label: str,
        scenario: Mapping[str, Any] | None = None,
    ) -> Experiment:
        """The experiment of one evaluation: the base with the ``scenario``'s overrides and
        ``values``, ``seed``, the search's duration, and no optimize or sweep section.
        ConfigError names ``label``."""
        data = copy.deepcopy(self.base_data)
        for key, value in (scenario or {}).items():
            apply_set(data, key.split("."), copy.deepcopy(value), f"{label}: {key}")
        for key, value in values.items():
            apply_set(data, key.split("."), value, f"{label}: {key}")
        data["seed"] = int(seed)
        data["duration_s"] = self.duration_s
        return build_experiment(data, label, self.path.resolve().parent)


def _tidy(value: float) -> float:
    """``value`` rounded to 12 significant digits (the precision of run ids)."""
    return float(f"{value:.12g}")


def _metric_names() -> set[str]:
    from musclerun.analysis import METRIC_KEYS

    return {k for keys in METRIC_KEYS.values() for k in keys}


def _check_metric(key: str, where: str, source: str, known: set[str]) -> None:
    """A metric key: a metrics.json key, or KEY.MEMBER of a per-leg/per-joint mapping."""
    head = key.split(".")[0]
    if key in known or head in known:
        return
    raise ConfigError(
        f"{source}: {where}: unknown metric '{key}'; {did_you_mean(key, known)}valid: a "
        f"metrics.json key (docs/metrics.md), e.g. {', '.join(sorted(known)[:12])}, ..."
    )


def did_you_mean(name: str, names: Collection[str]) -> str:
    """``"did you mean r_tri? "`` with the names closest to ``name`` (difflib), or ``""``."""
    close = difflib.get_close_matches(name, sorted(names), n=3, cutoff=0.6)
    return f"did you mean {' or '.join(close)}? " if close else ""


def expand_search(path: Path | str, sets: Sequence[str] | None = None) -> Search:
    """Read and check a search file (see the module docstring).

    Raises:
        ConfigError: naming the file and the field: no optimize section, a bad parameter
            key or bound, an unknown metric, a budget smaller than one generation, or a
            base experiment that does not validate with the parameters set.
    """
    path = Path(path)
    source = str(path)
    data = read_with_sets(path, sets)
    base = build_experiment(data, source, path.resolve().parent)
    opt = base.optimize
    if opt is None:
        raise ConfigError(
            f"{source}: no optimize section; a search needs optimize: {{parameters, objective, "
            "budget}} (see the README's 'Searching for parameters')"
        )
    for key in opt.parameters:
        check_sweep_key(key, f"{source}: optimize.parameters.{key}")
    base_data = {k: v for k, v in data.items() if k not in ("optimize", "sweep")}
    scenarios, scenario_ids = _scenarios(base, base_data, source, tuple(opt.parameters))
    known = _metric_names()
    obj = opt.objective
    direction = "maximize" if obj.maximize is not None else "minimize"
    _check_metric(obj.metric, f"optimize.objective.{direction}", source, known)
    for key in obj.constraints:
        _check_metric(key, f"optimize.objective.constraints.{key}", source, known)

    keys = tuple(opt.parameters)
    low = np.array([opt.parameters[k][0] for k in keys], dtype=float)
    high = np.array([opt.parameters[k][1] for k in keys], dtype=float)
    dump: Any = base.model_dump(mode="json")
    x0 = np.empty(len(keys))
    for i, key in enumerate(keys):
        try:
            value = lookup(dump, key.split("."))
        except KeyError:
            value = None
        if isinstance(value, int | float) and not isinstance(value, bool):
            x0[i] = float(np.clip((float(value) - low[i]) / (high[i] - low[i]), 0.0, 1.0))
        else:
            x0[i] = 0.5
    d = len(keys)
    population = opt.method.population or 4 + int(3 * math.log(d))
    seeds = tuple(opt.seeds) if opt.seeds is not None else (base.seed,)
    per_generation = population * len(seeds) * len(scenarios)
    if opt.budget.generations is not None:
        generations = opt.budget.generations
    else:
        assert opt.budget.evaluations is not None
        generations = opt.budget.evaluations // per_generation
        if generations < 1:
            raise ConfigError(
                f"{source}: optimize.budget.evaluations: {opt.budget.evaluations} is less than "
                f"one generation ({population} candidates x {len(seeds)} seeds x "
                f"{len(scenarios)} scenario(s) = {per_generation} evaluations); valid: >= "
                f"{per_generation}"
            )
    definition = copy.deepcopy(data)
    definition["model"] = str(base.model)
    search = Search(
        path=path,
        base=base,
        base_data=base_data,
        keys=keys,
        low=low,
        high=high,
        x0=x0,
        seeds=seeds,
        duration_s=float(opt.duration_s if opt.duration_s is not None else base.duration_s),
        population=population,
        generations=generations,
        definition=definition,
        sets=tuple(sets or ()),
        scenarios=scenarios,
        scenario_ids=scenario_ids,
    )
    # every key must take a number: the centre of the bounds must build an experiment
    centre = search.values(np.full(d, 0.5))
    for scenario, sid in zip(scenarios, scenario_ids, strict=True):
        where = f"{source}: optimize.parameters (at the centre{', ' + sid if sid else ''})"
        search.experiment(centre, seeds[0], where, scenario)
    return search


def _scenarios(
    base: Experiment, base_data: dict[str, Any], source: str, parameters: tuple[str, ...]
) -> tuple[tuple[dict[str, Any], ...], tuple[str, ...]]:
    """The points of the file's sweep section (grid, zip, random; not seeds: the search's
    own ``seeds`` are used), each a scenario every candidate is scored on."""
    import itertools

    from musclerun.runid import format_run_id
    from musclerun.sweep.study import sweep_axes

    if base.sweep is None:
        return ({},), ("",)
    if base.sweep.seeds is not None:
        raise ConfigError(
            f"{source}: sweep.seeds: a search scores every candidate on optimize.seeds; give "
            "the seeds there, and the scenarios (terrains, pushes, ...) in the sweep section"
        )
    keys, axes = sweep_axes(base.sweep, source, base_data)
    clash = sorted(set(keys) & set(parameters))
    if clash:
        raise ConfigError(
            f"{source}: sweep: {', '.join(clash)} is both searched (optimize.parameters) and a "
            "scenario (sweep); give each key in one place"
        )
    points = [
        {k: v for part in combo for k, v in part.items()} for combo in itertools.product(*axes)
    ]
    return tuple(points), tuple(format_run_id(p) for p in points)
