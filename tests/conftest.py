"""Shared fixtures: paths of the repository's models and experiments."""

from __future__ import annotations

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
