"""Every schema feature has a behaviour: y_b, overrides, circles, extra, both_ways, initial
states, log options, and exact values where they can be derived by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.neuron import hopf_margin
from musclerun.neuron_parameters import KEYS
from musclerun.provenance import load_run
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
SINGLE_JOINT = ROOT / "experiments" / "single_joint.yaml"
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"


@pytest.mark.parametrize("y_b", [0.3, 0.65])
def test_long_run_mean_activity_is_y_b(tmp_path: Path, y_b: float) -> None:
    """tau_b db/dt = y - y_b: b keeps moving until y averages y_b (over whole cycles)."""
    out = tmp_path / "log.mcap"
    simulate(load_run(SINGLE_JOINT, [f"neuron.y_b={y_b}", "duration_s=40"]), out)
    neurons = read_log(out).stream("/neurons")
    late = neurons.time_s > 20.0
    mean = neurons.fields["y"][late].mean(axis=0)
    np.testing.assert_allclose(mean, y_b, atol=0.01)


def test_overrides_change_the_targeted_muscle_only() -> None:
    base = resolve(load_experiment(HEXAPOD), HEXAPOD)
    sets = [
        "neuron.overrides={L2_down: {w_s: 0.5, tau_b_s: 0.4, y_b: 0.6}}",
        "muscle.overrides={R3_fwd: {K_s_N: 90.0, F_max_N: 20.0, gamma_N_s_per_m: 3.5}}",
    ]
    run = resolve(load_experiment(HEXAPOD, sets), HEXAPOD)
    i, j = run.muscle_names.index("L2_down"), run.muscle_names.index("R3_fwd")
    others_i = np.arange(24) != i
    others_j = np.arange(24) != j
    assert (run.neuron.w_s[i], run.neuron.tau_b_s[i], run.neuron.y_b[i]) == (0.5, 0.4, 0.6)
    for key in KEYS:
        np.testing.assert_array_equal(
            getattr(run.neuron, key)[others_i], getattr(base.neuron, key)[others_i]
        )
    np.testing.assert_array_equal(run.neuron.a, base.neuron.a)
    assert (run.muscle.K_s_N[j], run.muscle.F_max_N[j]) == (90.0, 20.0)
    assert run.muscle.gamma_N_s_per_m[j] == 3.5
    np.testing.assert_array_equal(run.muscle.K_s_N[others_j], base.muscle.K_s_N[others_j])
    np.testing.assert_array_equal(
        run.muscle.gamma_N_s_per_m[others_j], base.muscle.gamma_N_s_per_m[others_j]
    )
    # the override reaches MuJoCo's actuator of that muscle only
    body = run.body
    gain = body.model.actuator_gainprm[body.actuator_ids, 0]
    span = run.s_max_m - run.s_min_m
    np.testing.assert_allclose(gain, run.muscle.K_s_N / span)
    assert body.model.actuator_forcerange[body.actuator_ids[j]][0] == -20.0


def _row(run, name: str) -> dict[str, float]:
    names = run.muscle_names
    row = run.mixing[names.index(name)]
    return {names[k]: float(row[k]) for k in np.flatnonzero(row)}


def test_hexapod_mixing_matrix_entry_by_entry() -> None:
    """alpha 0.2 along [up, back, down, fwd]; ipsilateral beta 0.33 fwd <- back (both ways);
    contralateral beta 0.25 up <- down (both ways); self weight 1 minus the rest."""
    run = resolve(load_experiment(HEXAPOD), HEXAPOD)
    approx = pytest.approx
    assert _row(run, "L1_up") == approx({"L1_up": 0.55, "L1_back": 0.2, "R1_down": 0.25})
    assert _row(run, "L1_back") == approx({"L1_back": 0.8, "L1_down": 0.2})
    assert _row(run, "L1_down") == approx({"L1_down": 0.8, "L1_fwd": 0.2})
    assert _row(run, "L1_fwd") == approx({"L1_fwd": 0.47, "L1_up": 0.2, "L2_back": 0.33})
    assert _row(run, "L2_fwd") == approx(
        {"L2_fwd": 0.14, "L2_up": 0.2, "L1_back": 0.33, "L3_back": 0.33}
    )
    assert _row(run, "R3_fwd") == approx({"R3_fwd": 0.47, "R3_up": 0.2, "R2_back": 0.33})
    assert _row(run, "R2_up") == approx({"R2_up": 0.55, "R2_back": 0.2, "L2_down": 0.25})
    np.testing.assert_allclose(run.mixing.sum(axis=1), 1.0, atol=1e-15)
    assert np.count_nonzero(run.mixing) == 24 + 24 + 8 + 6


def test_both_ways_false_couples_one_direction() -> None:
    sets = ["coupling.groups.contralateral.both_ways=false"]
    run = resolve(load_experiment(HEXAPOD, sets), HEXAPOD)
    assert _row(run, "L1_up") == pytest.approx({"L1_up": 0.55, "L1_back": 0.2, "R1_down": 0.25})
    assert _row(run, "R1_up") == pytest.approx({"R1_up": 0.8, "R1_back": 0.2})


def test_hopf_margin_by_hand() -> None:
    """4/a + tau_x/tau_b - w_y with a = 10, tau_x = 0.05, tau_b = 0.85, w_y = 0.03."""
    run = resolve(load_experiment(HEXAPOD), HEXAPOD)
    np.testing.assert_allclose(hopf_margin(run.neuron), 0.4 + 0.05 / 0.85 - 0.03, rtol=1e-15)
    single = resolve(load_experiment(SINGLE_JOINT, ["neuron.w_y=0.55"]), SINGLE_JOINT)
    # a = 10, tau_x = 0.05, tau_b = 0.5: the Hopf line is w_y = 0.5, so 0.55 is above it
    np.testing.assert_allclose(hopf_margin(single.neuron), -0.05, atol=1e-15)


def test_initial_state_ranges_and_values() -> None:
    ranged = resolve(load_experiment(HEXAPOD, ["initial_state.x=[0.2, 0.3]"]), HEXAPOD)
    assert ((ranged.x0 >= 0.2) & (ranged.x0 <= 0.3)).all() and np.ptp(ranged.x0) > 0.05
    other = resolve(load_experiment(HEXAPOD, ["initial_state.x=[0.2, 0.3]", "seed=1"]), HEXAPOD)
    assert (other.x0 != ranged.x0).all()
    fixed = resolve(load_experiment(HEXAPOD, ["initial_state.b=0.4"]), HEXAPOD)
    np.testing.assert_array_equal(fixed.b0, np.full(24, 0.4))


def test_initial_state_is_the_first_logged_state(tmp_path: Path) -> None:
    run = load_run(SINGLE_JOINT, ["initial_state.x=0.7", "initial_state.b=0.1", "duration_s=0.1"])
    out = tmp_path / "log.mcap"
    simulate(run, out)
    neurons = read_log(out).stream("/neurons")
    # the first sample is after the first control step of dt = 2 ms from (x0, b0)
    y0 = 1.0 / (1.0 + np.exp(10.0 * (0.1 - 0.7)))
    np.testing.assert_allclose(neurons.fields["b"][0], 0.1 + 0.002 * (y0 - 0.5) / 0.5)


def _topic_counts(path: Path) -> dict[str, int]:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    by_id = {c.id: c.topic for c in summary.channels.values()}
    return {by_id[k]: v for k, v in summary.statistics.channel_message_counts.items()}


def test_log_options(tmp_path: Path) -> None:
    """rate_hz sets the sample interval, scene_rate_hz the /tf rate, flush_interval_s the
    chunks, path the file, enabled: false writes nothing."""
    out = tmp_path / "custom" / "rate.mcap"
    sets = [
        "duration_s=2",
        "log.rate_hz=20",
        "log.scene_rate_hz=10",
        "log.flush_interval_s=0.25",
        f"log.path={out}",
    ]
    result = simulate(load_run(HEXAPOD, sets))
    assert result.log_path == out and out.is_file()
    log = read_log(out)
    np.testing.assert_allclose(np.diff(log.stream("/legs").time_s), 0.05, atol=1e-9)
    counts = _topic_counts(out)
    assert counts["/legs"] == 40 and counts["/tf"] == 20 and counts["/scene"] == 1
    with out.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) == pytest.approx(8, abs=1)
    off = simulate(load_run(HEXAPOD, ["duration_s=0.2", "log.enabled=false"]))
    assert off.log_path is None and off.log_bytes == 0


def test_hopf_line_by_hand() -> None:
    from musclerun.neuron import hopf_line_w_y

    assert hopf_line_w_y(10.0, 0.05, 0.5) == pytest.approx(0.5, abs=1e-15)
    assert hopf_line_w_y(4.0, 0.1, 0.2) == pytest.approx(1.5, abs=1e-15)


@pytest.mark.parametrize(("w_y", "attractoring"), [(0.45, 24), (0.47, 0)])
def test_validate_reports_the_regime_by_the_hopf_line(w_y: float, attractoring: int) -> None:
    """The tripod's Hopf line is 4/10 + 0.05/0.85 = 0.4588: w_y 0.45 below, 0.47 above."""
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", "validate", str(HEXAPOD), "--set",
         f"neuron.w_y={w_y}", "--no-matrix"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert f"{attractoring} of 24 neurons attractoring" in proc.stdout
    assert "Hopf w_y" in proc.stdout and "0.459" in proc.stdout
