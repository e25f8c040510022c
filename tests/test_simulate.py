"""Runs of the single joint and the single leg: the paper's mechanism, measured from logs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import hilbert

from musclerun.config import load_experiment
from musclerun.errors import SimulationUnstable
from musclerun.expand import resolve
from musclerun.record import read_log
from musclerun.simulate import simulate


def _run(path: Path, tmp_path: Path, sets: list[str] | None = None, name: str = "log.mcap"):
    exp = load_experiment(path, sets)
    result = simulate(resolve(exp, path), tmp_path / name)
    return result, read_log(tmp_path / name)


def _phase_lag_deg(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Mean phase of b minus phase of a [deg] and the phase-locking value."""
    pa = np.angle(hilbert(a - a.mean()))
    pb = np.angle(hilbert(b - b.mean()))
    z = np.mean(np.exp(1j * (pb - pa)))
    return float(np.degrees(np.angle(z))), float(abs(z))


def _second_half(log, topic: str, field: str) -> np.ndarray:
    s = log.stream(topic)
    return s.fields[field][len(s.time_s) // 2 :]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_single_joint_limit_cycle_and_anti_phase(tmp_path, single_joint_yaml, seed) -> None:
    """Below the Hopf line, with w_s > 0: sustained oscillation, antagonists in anti-phase."""
    run = resolve(load_experiment(single_joint_yaml))
    assert np.all(run.neuron.w_y < 4 / run.neuron.a + run.neuron.tau_x_s / run.neuron.tau_b_s)
    result, log = _run(single_joint_yaml, tmp_path, [f"seed={seed}", "duration_s=12"])
    assert result.status == "completed"
    q = _second_half(log, "/joints", "position")[:, 0]
    joint_range = np.radians(90.0)
    quarter = len(q) // 2
    amp_early, amp_late = np.ptp(q[:quarter]) / 2, np.ptp(q[quarter:]) / 2
    assert amp_late > 0.25 * joint_range  # a sizeable fraction of the range
    assert amp_late == pytest.approx(amp_early, rel=0.1)  # sustained, not decaying
    y = _second_half(log, "/neurons", "y")
    lag, plv = _phase_lag_deg(y[:, 0], y[:, 1])
    # the pair is mirror-symmetric, so its limit cycle is exactly anti-phase: within the
    # few degrees the phase estimate and the last of the transient allow
    assert abs(abs(lag) - 180.0) < 3.0 and plv > 0.99
    assert log.stream("/muscles").fields["force"].max() <= 0.0  # pull-only, whole run


def test_single_joint_stays_still_without_feedback(tmp_path, single_joint_yaml) -> None:
    """w_s = 0: the isolated neurons sit below the Hopf line, so nothing oscillates."""
    _, log = _run(single_joint_yaml, tmp_path, ["neuron.w_s=0", "duration_s=12"])
    q = _second_half(log, "/joints", "position")[:, 0]
    assert np.ptp(q) < np.radians(0.5)
    y = _second_half(log, "/neurons", "y")
    assert np.ptp(y, axis=0).max() < 0.01


def test_single_leg_foot_loop_and_reversal(tmp_path, single_leg_yaml) -> None:
    """alpha locks lift and swing about 90 deg apart; reversing the circle reverses the loop."""
    lags = []
    for i, circle in enumerate(("[up, back, down, fwd]", "[up, fwd, down, back]")):
        _, log = _run(
            single_leg_yaml, tmp_path, [f"coupling.leg_circle={circle}"], name=f"{i}.mcap"
        )
        legs = log.stream("/legs")
        half = len(legs.time_s) // 2
        lift, swing = legs.fields["lift"][half:, 0], legs.fields["protraction"][half:, 0]
        assert np.ptp(lift) / 2 > np.radians(10) and np.ptp(swing) / 2 > np.radians(10)
        lag, plv = _phase_lag_deg(lift, swing)
        assert plv > 0.8
        lags.append(lag)
    # walking order: the foot goes up, then forward (swing lags lift by about a quarter cycle)
    assert -90 - 30 < lags[0] < -90 + 30
    assert 90 - 30 < lags[1] < 90 + 30


def test_same_seed_same_log(tmp_path, single_leg_yaml) -> None:
    sets = ["duration_s=3", "seed=7"]
    _, a = _run(single_leg_yaml, tmp_path, sets, name="a.mcap")
    _, b = _run(single_leg_yaml, tmp_path, sets, name="b.mcap")
    _, c = _run(single_leg_yaml, tmp_path, ["duration_s=3", "seed=8"], name="c.mcap")
    for topic in ("/neurons", "/muscles", "/joints", "/legs"):
        for field, values in a.stream(topic).fields.items():
            np.testing.assert_array_equal(values, b.stream(topic).fields[field])
    assert not np.array_equal(a.stream("/neurons").fields["x"], c.stream("/neurons").fields["x"])


def test_log_decodes_with_standard_ros2_decoder(tmp_path, single_joint_yaml) -> None:
    """mcap-ros2-support's decoder reads the same values musclerun's reader returns."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _, log = _run(single_joint_yaml, tmp_path, ["duration_s=1"])
    with open(tmp_path / "log.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = {}
        for _, channel, message, ros in reader.iter_decoded_messages(topics=["/muscles"]):
            decoded[message.log_time] = (list(ros.force), list(ros.length), channel.metadata)
    muscles = log.stream("/muscles")
    assert len(decoded) == len(muscles.time_s) == 100
    for k, t in enumerate(muscles.time_s):
        force, length, meta = decoded[round(t * 1e9)]
        np.testing.assert_array_equal(force, muscles.fields["force"][k])
        np.testing.assert_array_equal(length, muscles.fields["length"][k])
    assert '"flexor"' in meta["names"]


def test_log_carries_experiment_versions_and_files(tmp_path, single_joint_yaml) -> None:
    import json

    _, log = _run(single_joint_yaml, tmp_path, ["duration_s=0.5"])
    exp = json.loads(log.metadata["musclerun.experiment"]["json"])
    assert exp["name"] == "single_joint"
    resolved = json.loads(log.metadata["musclerun.resolved"]["json"])
    assert resolved["gamma_N_s_per_m"][0] > 0  # 'critical' resolved to a number
    assert set(log.metadata["musclerun.versions"]) >= {"musclerun", "mujoco", "numpy"}
    assert log.metadata["musclerun.run"]["status"] == "completed"
    assert b"<mujoco" in log.attachments["model.xml"]
    assert b"single_joint" in log.attachments["experiment.yaml"]


def test_unstable_run_raises_and_keeps_log(tmp_path, single_joint_yaml) -> None:
    # an absurdly stiff, undamped muscle drives the accelerations past MuJoCo's limit
    exp = load_experiment(
        single_joint_yaml,
        ["muscle.K_s_N=1e13", "muscle.F_max_N=1e15", "muscle.gamma_N_s_per_m=0", "duration_s=3"],
    )
    with pytest.raises(SimulationUnstable) as info:
        simulate(resolve(exp, single_joint_yaml), tmp_path / "bad.mcap")
    assert "unstable" in str(info.value) and str(single_joint_yaml) in str(info.value)
    log = read_log(tmp_path / "bad.mcap")
    assert log.complete and log.metadata["musclerun.run"]["status"] == "unstable"
    assert len(log.stream("/joints").time_s) >= 1


def _long_run_writing(out: Path, experiment: Path, min_bytes: int) -> subprocess.Popen[str]:
    """A `musclerun simulate` subprocess that has written at least min_bytes of its log."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "musclerun.cli", "simulate", str(experiment), "-o", str(out)]
        + ["--duration", "2000", "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while not out.exists() or out.stat().st_size < min_bytes:
        assert time.time() < deadline and proc.poll() is None
        time.sleep(0.2)
    return proc


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_finishes_the_log(tmp_path, single_joint_yaml, sig) -> None:
    out = tmp_path / "sig.mcap"
    proc = _long_run_writing(out, single_joint_yaml, 50_000)
    os.kill(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert "interrupted" in stdout and "Traceback" not in stderr
    log = read_log(out)
    assert log.complete and log.metadata["musclerun.run"]["status"] == "interrupted"
    assert len(log.stream("/neurons").time_s) > 100


def test_killed_run_leaves_a_recoverable_log(tmp_path, single_joint_yaml) -> None:
    """SIGKILL gives no chance to finish the file; the periodic flushes are still readable."""
    from musclerun.record import LogRecoveryWarning

    out = tmp_path / "killed.mcap"
    proc = _long_run_writing(out, single_joint_yaml, 100_000)
    proc.kill()
    proc.communicate(timeout=60)
    with pytest.warns(LogRecoveryWarning):
        log = read_log(out)
    assert not log.complete
    t = log.stream("/neurons").time_s
    assert len(t) > 100 and np.all(np.diff(t) > 0)


@pytest.mark.parametrize("control_period", ["0.002", "0.01"])
def test_logged_force_follows_the_law_from_the_logged_state(tmp_path, hexapod_yaml, control_period):
    """Each sample's force is the paper's law evaluated on that sample's length, velocity and
    target, also when a control period spans several physics steps."""
    from musclerun.neuron import muscle_force

    exp = load_experiment(hexapod_yaml, ["duration_s=2", f"control_period_s={control_period}"])
    run = resolve(exp, hexapod_yaml)
    simulate(run, tmp_path / "h.mcap")
    mus = read_log(tmp_path / "h.mcap").stream("/muscles").fields
    expected = muscle_force(
        mus["length"],
        mus["velocity"],
        mus["target"],
        run.muscle.K_s_N,
        run.muscle.gamma_N_s_per_m,
        run.s_max_m - run.s_min_m,
        run.muscle.F_max_N,
    )
    np.testing.assert_allclose(mus["force"], expected, rtol=1e-9, atol=1e-9)
    assert (mus["force"] < 0).mean() > 0.2  # muscles do pull
