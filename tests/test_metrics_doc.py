"""docs/metrics.md documents every key of metrics.json, and no key the code no longer writes."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pytest
from quadruped_model import simulate_quadruped

from musclerun.analysis import METRIC_KEYS, analyze_log
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "metrics.md"
EXPERIMENTS = ROOT / "experiments"
# the shortest runs whose default window (last two thirds) holds a few strides
RUNS = {
    "joint": ("single_joint", ["duration_s=4"]),
    "leg": ("single_leg", ["duration_s=4"]),
    "hexapod": ("hexapod_tripod", ["duration_s=6"]),
}
WALKER_DURATION_S = 6.0  # the four-legged test model (tests/quadruped_model.py)


def documented_keys() -> set[str]:
    """Keys in the first column of the tables of docs/metrics.md (``| `key` | ...``)."""
    return set(re.findall(r"^\| `([A-Za-z_][A-Za-z0-9_.]*)` \|", DOC.read_text(), re.M))


def _element_names(metrics: Mapping[str, Any]) -> set[str]:
    """Names that key per-element dicts (legs, joints, antagonist pairs): model-dependent."""
    pairs = {f"{a}/{b}" for a, b in metrics.get("antagonist_pairs") or []}
    return set(metrics.get("legs") or []) | set(metrics.get("joints") or []) | pairs


def written_keys(metrics: Mapping[str, Any]) -> set[str]:
    """Top-level keys, plus ``key.name`` for nested dicts keyed by fixed names."""
    keys = set(metrics)
    elements = _element_names(metrics)
    for key, value in metrics.items():
        if isinstance(value, Mapping) and not set(value) <= elements:
            keys |= {f"{key}.{name}" for name in value}
    return keys


@pytest.fixture(scope="module")
def metrics_by_kind(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    out = {}
    for kind, (name, sets) in RUNS.items():
        yaml = EXPERIMENTS / f"{name}.yaml"
        log = tmp_path_factory.mktemp(name) / f"{name}.mcap"
        simulate(resolve(load_experiment(yaml, sets), yaml), log)
        result = analyze_log(log, figures=False, write=False)
        assert result.kind == kind
        out[kind] = result.metrics
    log = simulate_quadruped(tmp_path_factory.mktemp("walker"), WALKER_DURATION_S)
    result = analyze_log(log, figures=False, write=False)
    assert result.kind == "walker"
    out["walker"] = result.metrics
    return out


def test_every_written_key_is_documented(metrics_by_kind) -> None:
    documented = documented_keys()
    for kind, metrics in metrics_by_kind.items():
        missing = written_keys(metrics) - documented
        assert not missing, f"{kind}: keys of metrics.json missing in docs/metrics.md: {missing}"


def test_no_documented_key_is_stale(metrics_by_kind) -> None:
    written = set().union(*(written_keys(m) for m in metrics_by_kind.values()))
    stale = documented_keys() - written
    assert not stale, f"docs/metrics.md documents keys no analysis writes: {stale}"


def test_the_runs_write_the_listed_keys(metrics_by_kind) -> None:
    for kind, metrics in metrics_by_kind.items():
        assert set(metrics) == set(METRIC_KEYS[kind]), kind


def test_nested_fixed_names_are_found() -> None:
    """The nested-key rule itself: fixed names count, element names do not."""
    m = {"legs": ["L1"], "duty_factor": {"L1": 0.5}, "gait_class_fraction": {"tripod": 1.0}}
    assert written_keys(m) == {
        "legs",
        "duty_factor",
        "gait_class_fraction",
        "gait_class_fraction.tripod",
    }


def test_hexapod_only_keys_are_listed_and_absent_for_a_walker(metrics_by_kind) -> None:
    """The doc's list of hexapod-only keys is the code's, and a walker writes none of them."""
    from musclerun import gait

    match = re.search(r"Hexapod only:\n(.*?)\(`gait\.TRIPOD_METRIC_KEYS`\)", DOC.read_text(), re.S)
    assert match, "docs/metrics.md lacks the list of hexapod-only keys"
    listed = re.findall(r"`([a-z_]+)`", match.group(1))
    assert listed == list(gait.TRIPOD_METRIC_KEYS)
    assert set(listed) <= set(metrics_by_kind["hexapod"])
    assert not set(listed) & set(metrics_by_kind["walker"])
    assert set(metrics_by_kind["hexapod"]) - set(metrics_by_kind["walker"]) == set(listed)
