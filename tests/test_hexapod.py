"""The paper's headline result, measured: a tripod gait emerges without neural coupling.

Each seed is a 30 s run of experiments/hexapod_tripod.yaml, analysed over the last 20 s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from musclerun.analysis import analyze_log
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.gait import LEGS
from musclerun.neuron import hopf_margin
from musclerun.record import read_log
from musclerun.simulate import simulate

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
IDEAL_DEG = {"L1": 0.0, "L2": 180.0, "L3": 0.0, "R1": 180.0, "R2": 0.0, "R3": 180.0}


def _run(name: str, tmp_path: Path, sets: list[str]):
    path = EXPERIMENTS / name
    run = resolve(load_experiment(path, sets), path)
    out = tmp_path / "log.mcap"
    result = simulate(run, out)
    metrics = analyze_log(out, tmp_path / "analysis", start_s=10.0, figures=False).metrics
    return run, result, metrics, read_log(out)


def test_tripod_neurons_are_attractoring(hexapod_yaml) -> None:
    run = resolve(load_experiment(hexapod_yaml))
    assert np.all(hopf_margin(run.neuron) > 0)
    assert not np.any(run.mixing[np.triu_indices(24, 1)] < 0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10))
def test_tripod_gait_emerges(tmp_path, seed) -> None:
    run, result, m, log = _run("hexapod_tripod.yaml", tmp_path, [f"seed={seed}"])
    assert result.status == "completed"  # no MuJoCo warning (it would stop the run)
    assert m["r_tri"] >= 0.9
    assert m["gait_label"] == "tripod"
    assert m["stride_metrics_reliable"] is True
    # the legs of a tripod swing together for most of their swing (TCS, Wosnitza et al.)
    assert m["tcs_mean"] > 0.5 and m["tcs_qualifying_steps"] == m["tcs_steps"]
    # stance about half the stride, as a tripod needs for three legs always on the ground
    for leg in LEGS:
        assert m["duty_factor"][leg] == pytest.approx(0.5, abs=0.1), leg
    for leg in LEGS:
        err = (m["relative_phase_deg"][leg] - IDEAL_DEG[leg] + 180.0) % 360.0 - 180.0
        assert abs(err) < 30.0, f"{leg}: {m['relative_phase_deg'][leg]:.0f} deg"
    assert m["forward_speed_body_lengths_per_s"] >= 0.2
    assert abs(m["heading_change_deg"]) < 10.0
    # the torso never tips over: its up axis stays up over the whole run
    w, x, y, _ = log.stream("/body").fields["orientation"].T
    up_z = 1.0 - 2.0 * (x**2 + y**2)
    assert up_z.min() > 0.7
    assert log.stream("/muscles").fields["force"].max() <= 0.0


@pytest.mark.slow
def test_no_feedback_no_locomotion(tmp_path) -> None:
    """w_s = 0: the isolated neurons are below the Hopf line, so the legs do not oscillate."""
    _, _, m, log = _run("hexapod_no_feedback.yaml", tmp_path, ["duration_s=15"])
    legs = log.stream("/legs")
    late = legs.time_s > 5.0
    amplitude = np.ptp(legs.fields["protraction"][late], axis=0)
    assert amplitude.max() < np.radians(1.0)
    assert abs(m["forward_distance_m"]) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2])
def test_without_interleg_coupling_no_tripod(tmp_path, seed) -> None:
    """The legs still step, but the body alone does not lock them into a tripod."""
    _, _, m, log = _run("hexapod_no_interleg.yaml", tmp_path, [f"seed={seed}"])
    legs = log.stream("/legs")
    assert np.ptp(legs.fields["protraction"][legs.time_s > 10.0], axis=0).min() > np.radians(10)
    assert m["r_tri"] < 0.7
