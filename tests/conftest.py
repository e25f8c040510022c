"""Shared fixtures: paths of the repository's models and experiments."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
MODELS = ROOT / "models"


@pytest.fixture
def single_joint_yaml() -> Path:
    return EXPERIMENTS / "single_joint.yaml"


@pytest.fixture
def single_leg_yaml() -> Path:
    return EXPERIMENTS / "single_leg.yaml"


@pytest.fixture
def hexapod_yaml() -> Path:
    return EXPERIMENTS / "hexapod_tripod.yaml"


# With MUSCLERUN_NO_SKIP=1 (set by .ci/run) a test that would skip fails instead: CI cannot go
# green because the rendering backend or Dask is missing.
NO_SKIP = os.environ.get("MUSCLERUN_NO_SKIP") == "1"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):  # type: ignore[no-untyped-def]
    outcome = yield
    report = outcome.get_result()
    if NO_SKIP and report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[-1] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped with MUSCLERUN_NO_SKIP=1, which forbids skips: {reason}"
