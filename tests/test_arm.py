"""A body without legs: the two-joint arm of experiments/arm.yaml (a model without
actuators, mapped by its body section). Nothing in the pipeline assumes legs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.signal import hilbert

from musclerun.analysis import analyze_log
from musclerun.neuron import hopf_margin
from musclerun.provenance import load_run
from musclerun.record import read_log
from musclerun.simulate import simulate

ARM = Path(__file__).resolve().parents[1] / "experiments" / "arm.yaml"
REVERSED = "coupling.circles=[[elbow_extensor, shoulder_extensor, elbow_flexor, shoulder_flexor]]"


def _run(tmp_path: Path, sets: list[str]) -> tuple[dict, np.ndarray, np.ndarray]:
    run = load_run(ARM, sets)
    assert np.all(hopf_margin(run.neuron) > 0)  # every isolated neuron attractoring
    log = tmp_path / "arm.mcap"
    simulate(run, log)
    metrics = dict(analyze_log(log, tmp_path / "analysis", figures=False).metrics)
    joints = read_log(log).stream("/joints")
    late = joints.time_s > 8.0
    return metrics, joints.time_s[late], joints.fields["position"][late]


def _elbow_lead_deg(q: np.ndarray) -> float:
    """Mean phase of the elbow relative to the shoulder [deg] (analytic signals)."""
    phase = np.unwrap(np.angle(hilbert(q - q.mean(axis=0), axis=0)), axis=0)
    return float(np.degrees(np.angle(np.mean(np.exp(1j * (phase[:, 1] - phase[:, 0]))))))


def test_the_arm_oscillates_with_antagonists_in_anti_phase(tmp_path: Path) -> None:
    m, _, q = _run(tmp_path, [])
    assert m["kind"] == "joint"
    assert "legs" not in m and "r_tri" not in m
    for joint in ("shoulder", "elbow"):
        assert m["joint_sustained"][joint] is True
        assert m["joint_amplitude_deg"][joint] > 20.0
    assert m["joint_frequency_hz"]["shoulder"] == pytest.approx(m["joint_frequency_hz"]["elbow"])
    for pair in ("shoulder_flexor/shoulder_extensor", "elbow_flexor/elbow_extensor"):
        assert m["antagonist_anti_phase_error_deg"][pair] < 3.0
    assert read_log(tmp_path / "arm.mcap").stream("/muscles").names == [
        "shoulder_flexor", "shoulder_extensor", "elbow_flexor", "elbow_extensor",
    ]  # fmt: skip


def test_the_circle_sets_the_phase_between_the_joints(tmp_path: Path) -> None:
    """The circle's order decides where the elbow is in the shoulder's cycle: reversing it
    moves the elbow by more than a quarter cycle (measured: +124 deg against -54 deg)."""
    _, _, forward = _run(tmp_path / "f", [])
    _, _, backward = _run(tmp_path / "b", [REVERSED])
    lead_f, lead_b = _elbow_lead_deg(forward), _elbow_lead_deg(backward)
    assert abs((lead_f - lead_b + 180.0) % 360.0 - 180.0) > 90.0, (lead_f, lead_b)
