"""The quadruped (models/quadruped.xml, experiments/quadruped_*.yaml): an emergent trot from
force-mediated couplings between attractoring neurons, and the controls that lose it.

Stance and torso attitude are read from the log's /contacts and /body streams directly, so
the trot is checked without the gait analysis as well as with it.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from musclerun.analysis import analyze_log
from musclerun.neuron import hopf_margin
from musclerun.provenance import load_run
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
LEGS = ["LF", "RF", "LH", "RH"]
WINDOW_START_S = 10.0  # the default analysis window of a 30 s run: the last two thirds
PHASE_TOLERANCE_DEG = 10.0  # measured on seed 0: within 1.3 deg of the trot's 0 and 180
STANCE_N = 0.1  # a foot is in stance above this contact force [N] (the analysis: 0.106)


def _results() -> Any:
    """studies/results.py (it builds the sole variants of the model)."""
    studies = str(ROOT / "studies")
    if studies not in sys.path:
        sys.path.insert(0, studies)
    return importlib.import_module("results")


def _run(tmp_path: Path, experiment: str, sets: list[str] | None = None) -> tuple[dict, Any]:
    run = load_run(EXPERIMENTS / experiment, sets or [])
    assert np.all(hopf_margin(run.neuron) > 0), "a neuron is above the Hopf line"
    log = tmp_path / "log.mcap"
    simulate(run, log)
    metrics = dict(analyze_log(log, tmp_path / "analysis", figures=False).metrics)
    return metrics, read_log(log)


def _wrap_deg(x: float) -> float:
    return (x + 180.0) % 360.0 - 180.0


def _stance(log: Any) -> np.ndarray:
    """(n, 4) stance of each foot over the window, from the contact forces."""
    contacts = log.stream("/contacts")
    assert contacts.names == LEGS
    return contacts.fields["normal_force"][contacts.time_s > WINDOW_START_S] > STANCE_N


def _pitch_roll_deg(log: Any) -> tuple[np.ndarray, np.ndarray]:
    body = log.stream("/body")
    w, x, y, z = body.fields["orientation"][body.time_s > WINDOW_START_S].T
    pitch = np.degrees(np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0)))
    roll = np.degrees(np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)))
    return pitch, roll


def test_the_quadruped_trots(tmp_path: Path) -> None:
    """Seed 0 of quadruped_trot.yaml: every neuron attractoring, the diagonal pairs
    {LF, RH} and {RF, LH} each in phase and in anti-phase to each other, duty factors near
    1/2, walking forward and straight with a level torso."""
    m, log = _run(tmp_path, "quadruped_trot.yaml")
    assert m["kind"] == "walker" and m["legs"] == LEGS
    assert m["stride_metrics_reliable"] is True
    assert m["gait_label"] == "trot"
    assert m["template_distance_rad"] < 0.1
    phase = m["relative_phase_deg"]  # lead over LF
    assert abs(_wrap_deg(phase["RH"])) < PHASE_TOLERANCE_DEG  # diagonal: in phase
    assert abs(_wrap_deg(phase["RF"] - 180.0)) < PHASE_TOLERANCE_DEG  # left-right: anti-phase
    assert abs(_wrap_deg(phase["LH"] - 180.0)) < PHASE_TOLERANCE_DEG  # fore-hind: anti-phase
    rf, lh = LEGS.index("RF"), LEGS.index("LH")
    assert abs(_wrap_deg(m["relative_phase_matrix_deg"][rf][lh])) < PHASE_TOLERANCE_DEG
    for leg in LEGS:
        assert m["plv"][leg] > 0.95, leg
        assert 0.45 <= m["duty_factor"][leg] <= 0.55, leg
    frequencies = [m["stride_frequency_hz"][leg] for leg in LEGS]
    assert max(frequencies) - min(frequencies) < 0.02 and 0.8 < frequencies[0] < 1.2
    assert m["forward_speed_body_lengths_per_s"] > 0.3
    assert abs(m["heading_change_deg"]) < 20.0
    # the same trot in the raw contacts: diagonal feet share their stance, lateral ones not
    stance = _stance(log)

    def same(a: str, b: str) -> float:
        """The fraction of the window in which feet a and b are both in stance or swing."""
        return float(np.mean(stance[:, LEGS.index(a)] == stance[:, LEGS.index(b)]))

    assert same("LF", "RH") > 0.85 and same("RF", "LH") > 0.85  # measured 0.92
    assert same("LF", "RF") < 0.25 and same("LH", "RH") < 0.25  # measured 0.11, 0.07
    pitch, roll = _pitch_roll_deg(log)  # the soles hold the torso level (measured +-1.3 deg)
    assert np.abs(pitch).max() < 3.0 and np.abs(roll).max() < 3.0


def test_without_feedback_nothing_moves(tmp_path: Path) -> None:
    """w_s = 0 (quadruped_no_feedback.yaml): no neuron oscillates, no leg steps."""
    m, log = _run(tmp_path, "quadruped_no_feedback.yaml")
    assert m["gait_label"] == "none"
    assert all(m["stride_frequency_hz"][leg] is None for leg in LEGS)
    assert abs(m["forward_distance_m"]) < 0.001
    legs = log.stream("/legs")
    protraction = legs.fields["protraction"][legs.time_s > WINDOW_START_S]
    assert np.ptp(protraction, axis=0).max() < np.radians(1.0)


def test_without_interleg_couplings_there_is_no_trot(tmp_path: Path) -> None:
    """Betas 0 (quadruped_no_interleg.yaml), seed 0: the legs step, but they do not lock
    into a trot and the robot turns instead of walking (measured: 0.04 BL/s, 318 deg)."""
    m, _ = _run(tmp_path, "quadruped_no_interleg.yaml")
    assert m["gait_label"] != "trot"
    assert sum(m["stride_frequency_hz"][leg] is not None for leg in LEGS) >= 3
    assert m["forward_speed_body_lengths_per_s"] < 0.1
    assert abs(m["heading_change_deg"]) > 90.0


def test_on_point_feet_the_hind_legs_do_not_trot(tmp_path: Path) -> None:
    """The design finding: on the hexapod's feet (a 10 mm sphere) nothing holds the torso's
    pitch; the fore legs trot, the hind legs drag or chatter, no trot is labelled."""
    model = tmp_path / "point_feet.xml"
    model.write_text(_results().quadruped_sole_variant(0.0))
    assert 'type="sphere" pos="0 0.05 -0.07"' in model.read_text()
    m, log = _run(tmp_path, "quadruped_trot.yaml", [f"model={model}"])
    assert m["gait_label"] != "trot"
    assert m["plv"]["RF"] > 0.95  # the fore legs still alternate
    assert abs(_wrap_deg(m["relative_phase_deg"]["RF"] - 180.0)) < PHASE_TOLERANCE_DEG
    assert min(m["duty_factor"]["LH"], m["duty_factor"]["RH"]) > 0.7  # measured 0.79, 0.90
    pitch, _ = _pitch_roll_deg(log)
    assert np.abs(pitch).max() > 5.0  # the torso rocks (measured 9.5 deg)


@pytest.mark.parametrize("half_length_mm", [0, 15, 20])
def test_the_sole_variants_are_the_model_but_for_the_feet(half_length_mm: int) -> None:
    model = (ROOT / "models" / "quadruped.xml").read_text().splitlines()
    variant = _results().quadruped_sole_variant(half_length_mm / 1000).splitlines()
    assert len(variant) == len(model)
    changed = [(a, b) for a, b in zip(model, variant, strict=True) if a != b]
    assert len(changed) == 8  # four foot geoms, four touch sites
    for before, after in changed:
        assert "_foot_geom" in before or "_foot_site" in before
        if half_length_mm:
            h = f"{half_length_mm / 1000:.4g}"
            assert f'fromto="-{h} ' in after and f" {h} " in after, after
        else:
            assert 'type="sphere"' in after, after
