"""The sections that make one experiment file many runs: ``sweep`` (a grid, zipped lists,
random points and seeds, expanded eagerly) and ``optimize`` (a parameter search: its
objective and constraints, method and budget)."""

from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import Field, model_validator

from musclerun.config.fields import Integer, Number, Strict


class LinearRange(Strict):
    """``num`` evenly spaced values from ``start`` to ``stop`` (both included)."""

    start: Number
    stop: Number
    num: Integer = Field(..., ge=1, le=100_000)

    def values(self) -> list[float]:
        if self.num == 1:
            return [self.start]
        step = (self.stop - self.start) / (self.num - 1)
        return [self.start + i * step for i in range(self.num)]


SweepValues = list[Any] | LinearRange


class RandomSweep(Strict):
    """``n`` points drawn uniformly from per-key [low, high] ranges with their own seed."""

    n: Integer = Field(..., ge=1, le=100_000, description="number of random points")
    seed: Integer = Field(0, ge=0, description="seed of the draw (independent of the run seeds)")
    ranges: dict[str, tuple[Number, Number]] = Field(..., description="dotted key -> [low, high]")


class SweepConfig(Strict):
    """How one experiment file expands into many runs (eagerly, before any run starts).

    The runs are the Cartesian product of: the ``grid`` (product over its keys), the ``zip``
    rows (parallel lists of equal length), the ``random`` points, and the ``seeds``.
    """

    grid: dict[str, SweepValues] = Field(
        default_factory=dict, description="dotted key -> list of values or {start, stop, num}"
    )
    zip: dict[str, SweepValues] = Field(
        default_factory=dict, description="dotted keys whose value lists advance together"
    )
    random: RandomSweep | None = Field(None, description="random points from ranges")
    seeds: Integer | list[Integer] | None = Field(
        None, description="a count (seeds 0..n-1) or a list of seeds; default: the base seed"
    )


# A constraint on a metric: ``">= 0.9"`` (operators >=, <=, >, <).
CONSTRAINT = re.compile(
    r"^\s*(>=|<=|>|<)\s*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)\s*$"
)


def parse_constraint(text: str) -> tuple[str, float]:
    """``">= 0.9"`` -> ``(">=", 0.9)``; ValueError for anything else."""
    m = CONSTRAINT.match(text) if isinstance(text, str) else None
    if m is None:
        raise ValueError(f"constraint {text!r}: expected an operator (>=, <=, >, <) and a number")
    return m.group(1), float(m.group(2))


class ObjectiveConfig(Strict):
    """What a search optimizes: one metric of metrics.json, constraints on others."""

    maximize: str | None = Field(None, min_length=1, description="metric key to maximize")
    minimize: str | None = Field(None, min_length=1, description="metric key to minimize")
    constraints: dict[str, str] = Field(
        default_factory=dict,
        description='metric key -> ">= x", "<= x", "> x" or "< x"; must hold on every seed',
    )
    over_seeds: Literal["mean", "min"] = Field(
        "mean", description="mean over the seeds, or min: the worst seed (a robust objective)"
    )

    @model_validator(mode="after")
    def _one_direction(self) -> ObjectiveConfig:
        if (self.maximize is None) == (self.minimize is None):
            raise ValueError("give exactly one of maximize: METRIC or minimize: METRIC")
        for key, text in self.constraints.items():
            try:
                parse_constraint(text)
            except ValueError as err:
                raise ValueError(f"constraints.{key}: {err}") from None
        return self

    @property
    def metric(self) -> str:
        """The optimized metric key."""
        return str(self.maximize if self.maximize is not None else self.minimize)

    @property
    def sign(self) -> float:
        """+1 when larger is better, -1 when smaller is."""
        return 1.0 if self.maximize is not None else -1.0


class MethodConfig(Strict):
    """The search method: CMA-ES (pycma's ask/tell) in coordinates normalised to [0, 1]."""

    name: Literal["cmaes"] = Field("cmaes", description="cmaes (the only method so far)")
    population: Integer | None = Field(
        None, ge=2, le=10_000, description="candidates per generation; default 4 + 3 ln(d)"
    )
    sigma0: Number = Field(
        0.25, gt=0, le=1, description="initial step size, in units of each parameter's range"
    )
    seed: Integer = Field(0, ge=0, description="seed of the method's random draws")


class BudgetConfig(Strict):
    """When a search stops: after so many simulations, or generations (give one)."""

    evaluations: Integer | None = Field(
        None, ge=1, description="simulations: one candidate on one seed is one evaluation"
    )
    generations: Integer | None = Field(None, ge=1, description="generations")

    @model_validator(mode="after")
    def _one_limit(self) -> BudgetConfig:
        if (self.evaluations is None) == (self.generations is None):
            raise ValueError("give exactly one of evaluations: N or generations: N")
        return self


class OptimizeConfig(Strict):
    """A search for parameters (``musclerun optimize``); see musclerun.optimize."""

    parameters: dict[str, tuple[Number, Number]] = Field(
        ..., min_length=1, description="dotted key -> [low, high] (inclusive), as in sweeps"
    )
    objective: ObjectiveConfig
    seeds: list[Integer] | None = Field(
        None, min_length=1, description="every candidate is scored on these; default: [seed]"
    )
    duration_s: Number | None = Field(
        None, gt=0, description="simulated time per evaluation [s]; default: the experiment's"
    )
    method: MethodConfig = Field(default_factory=lambda: MethodConfig())
    budget: BudgetConfig

    @model_validator(mode="after")
    def _bounds_and_seeds(self) -> OptimizeConfig:
        for key, (low, high) in self.parameters.items():
            if not low < high:
                raise ValueError(
                    f"parameters.{key}: bounds [{low}, {high}]: low must be below high"
                )
        if self.seeds is not None:
            if any(seed < 0 for seed in self.seeds):
                raise ValueError(f"seeds {self.seeds}: seeds are integers >= 0")
            if len(set(self.seeds)) != len(self.seeds):
                raise ValueError(f"seeds {self.seeds}: each seed once")
        return self
