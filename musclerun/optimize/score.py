"""Scoring a candidate from the metrics of its evaluations (one per seed, and per
scenario when the search runs over a sweep's points: "seed" below means each evaluation).

For each seed the objective metric is read from the run's metrics (a key of
``metrics.json``, or ``KEY.MEMBER`` inside a per-leg or per-joint mapping; booleans count
as 0/1) and every constraint is checked. A candidate is:

- ``failed`` when a seed's run did not complete (it failed its checks: a coupling that is
  not a convex combination, a neuron on or above the Hopf line; or it went unstable), or a
  metric it needs is null there; ``reason`` says why (the first failing seed);
- ``infeasible`` when a constraint does not hold on some seed; ``violation`` is the sum
  over seeds and constraints of how far each misses its bound (in the metric's units);
- ``ok`` otherwise.

``score`` (for ok and infeasible candidates) is the objective over the seeds: their mean,
or with ``over_seeds: min`` the worst seed (the lowest value when maximizing, the highest
when minimizing). The search minimizes ``loss`` (CMA-ES uses only the ranks of the losses):
every ok candidate ranks before every infeasible one, infeasible ones by their violation,
failed ones last (the feasibility rules of Deb, 2000):

    ok: -score (maximize) or score (minimize);  infeasible: 1e12 + violation;  failed: 1e15
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from musclerun.config import ObjectiveConfig, parse_constraint
from musclerun.errors import ConfigError
from musclerun.optimize.search import did_you_mean

INFEASIBLE_LOSS = 1e12
FAILED_LOSS = 1e15
_OPS: dict[str, Callable[[float, float], bool]] = {
    ">=": operator.ge,
    "<=": operator.le,
    ">": operator.gt,
    "<": operator.lt,
}


@dataclass(frozen=True)
class Evaluation:
    """One candidate on one seed (of one scenario): the run's status, error and metrics."""

    seed: int
    status: str
    error: str
    metrics: Mapping[str, Any]
    scenario: str = ""  # the sweep point's id, for a search over scenarios (else "")

    @property
    def label(self) -> str:
        """How the evaluation is named: ``seed 2``, or ``<scenario>, seed 2``."""
        return f"{self.scenario}, seed {self.seed}" if self.scenario else f"seed {self.seed}"


@dataclass(frozen=True)
class Score:
    """What a candidate scored: see the module docstring."""

    status: str  # ok | infeasible | failed
    score: float | None
    loss: float
    violation: float = 0.0
    reason: str = ""
    per_evaluation: dict[str, dict[str, float | None]] = field(default_factory=dict)


class MetricMissing(ConfigError):
    """The objective or a constraint names a metric this robot's analysis does not write."""


def metric_value(metrics: Mapping[str, Any], key: str) -> float | None:
    """A metric as a float (None when null). MetricMissing when the key is not there at all,
    or names something that is not a number."""
    node: Any = metrics
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            numeric = _numeric_keys(metrics)
            raise MetricMissing(
                f"the analysis of this robot writes no metric '{key}' (kind "
                f"{metrics.get('kind', '?')}); {did_you_mean(key, numeric)}its numeric "
                f"metrics: {', '.join(numeric)}"
            )
        node = node[part]
    if node is None:
        return None
    if not _is_number(node):
        raise MetricMissing(f"metric '{key}' is {type(node).__name__}, not a number")
    value = float(node)
    return value if math.isfinite(value) else None


def _numeric_keys(metrics: Mapping[str, Any]) -> list[str]:
    """The keys of a metrics dict that hold numbers, KEY.MEMBER inside mappings."""
    keys = []
    for k, v in metrics.items():
        if isinstance(v, Mapping):
            keys += [f"{k}.{m}" for m, x in v.items() if _is_number(x) or x is None]
        elif _is_number(v) or v is None:
            keys.append(k)
    return sorted(keys)


def _is_number(v: Any) -> bool:
    return isinstance(v, bool | int | float)


def used_metrics(objective: ObjectiveConfig) -> tuple[str, ...]:
    """The metric keys a score reads: the objective's, then the constraints'."""
    keys = [objective.metric]
    keys += [k for k in objective.constraints if k not in keys]
    return tuple(keys)


def score_candidate(objective: ObjectiveConfig, evaluations: Sequence[Evaluation]) -> Score:
    """Score one candidate from its evaluations (see the module docstring)."""
    keys = used_metrics(objective)
    limits = {k: parse_constraint(t) for k, t in objective.constraints.items()}
    per_evaluation: dict[str, dict[str, float | None]] = {}
    reason = ""
    values: list[float] = []
    violation = 0.0
    for ev in evaluations:
        if ev.status != "completed":
            reason = reason or f"{ev.label}: {ev.status}: {ev.error}".rstrip(": ")
            per_evaluation[ev.label] = {}
            continue
        row = {k: metric_value(ev.metrics, k) for k in keys}
        per_evaluation[ev.label] = row
        missing = [k for k in keys if row[k] is None]
        if missing:
            reason = reason or f"{ev.label}: {', '.join(missing)} undefined (null)"
            continue
        values.append(float(row[objective.metric]))  # type: ignore[arg-type]
        for k, (op, bound) in limits.items():
            v = float(row[k])  # type: ignore[arg-type]
            if not _OPS[op](v, bound):
                violation += max(abs(v - bound), 1e-12)
    if reason:
        return Score("failed", None, FAILED_LOSS, 0.0, reason, per_evaluation)
    sign = objective.sign
    if objective.over_seeds == "mean":
        score = sum(values) / len(values)
    else:
        score = min(values) if sign > 0 else max(values)
    if violation > 0:
        return Score(
            "infeasible", score, INFEASIBLE_LOSS + violation, violation, "", per_evaluation
        )
    return Score("ok", score, -sign * score, 0.0, "", per_evaluation)
