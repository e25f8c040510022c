"""The neuron and force law as science: the Hopf line, the pull-only cut, MuJoCo agreement."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.neuron import NeuronParams, hopf_line_w_y, muscle_force, simulate_isolated


def _oscillates(a: float, tau_x: float, tau_b: float, w_y: np.ndarray) -> np.ndarray:
    """Which isolated neurons (w_s = 0, y_b = 1/2) keep oscillating, one per w_y value."""
    n = len(w_y)
    one = np.ones(n)
    p = NeuronParams(
        tau_x_s=tau_x * one, tau_b_s=tau_b * one, a=a * one, w_s=0 * one, w_y=w_y, y_b=0.5 * one
    )
    # start next to the fixed point x* = b* = w_y / 2
    _, _, y = simulate_isolated(p, 80 * tau_b, tau_x / 40, w_y / 2 + 0.05, w_y / 2)
    q = len(y) // 8
    late, earlier = np.ptp(y[-q:], axis=0), np.ptp(y[-2 * q : -q], axis=0)
    # sustained: a visible amplitude that does not decay between the last two eighths
    return (late > 1e-3) & (late >= 0.98 * earlier)


@pytest.mark.parametrize(("a", "tau_x", "tau_b"), [(10, 0.05, 0.5), (5, 0.1, 0.5), (20, 0.02, 0.4)])
def test_hopf_line_onset_within_two_percent(a: float, tau_x: float, tau_b: float) -> None:
    w_hopf = hopf_line_w_y(a, tau_x, tau_b)
    w_y = w_hopf * np.linspace(0.9, 1.1, 81)
    osc = _oscillates(a, tau_x, tau_b, w_y)
    assert not osc[0] and osc[-1], "scan must bracket the transition"
    onset = w_y[np.argmax(osc)]
    assert np.all(osc[w_y >= onset]), "oscillation persists above the onset"
    assert abs(onset / w_hopf - 1) < 0.02


def test_force_law_is_pull_only_and_matches_paper() -> None:
    span = np.array([0.02, 0.02, 0.02])
    s = np.array([0.03, 0.03, 0.03])
    ds = np.array([0.0, 0.1, -0.1])
    target = np.array([0.02, 0.04, 0.03])
    f = muscle_force(s, ds, target, np.full(3, 100.0), np.full(3, 2.0), span)
    # target shorter than s: pulls with K (s_t - s)/span = -50 N
    assert f[0] == pytest.approx(-50.0)
    # target longer and lengthening: the law would push -> cut to zero
    assert f[1] == 0.0
    # at target, shortening: -gamma ds/dt = +0.2 would push -> zero
    assert f[2] == 0.0


def test_mujoco_actuator_equals_reference_force_law(single_leg_yaml) -> None:
    """The native tendon actuator evaluates exactly the paper's law (with the pull-only cut)."""
    run = resolve(load_experiment(single_leg_yaml))
    body = run.body
    m, d = body.model, body.data
    rng = np.random.default_rng(1)
    span = run.s_max_m - run.s_min_m
    checked_pull = checked_cut = 0
    for _ in range(200):
        d.qpos[:] = rng.uniform(-0.4, 0.4, m.nq)
        d.qvel[:] = rng.uniform(-3, 3, m.nv)
        target = run.s_min_m + span * rng.uniform(0, 1, len(span))
        body.set_targets(target)
        mujoco.mj_forward(m, d)
        ref = muscle_force(
            body.muscle_lengths(),
            body.muscle_velocities(),
            target,
            run.muscle.K_s_N,
            run.muscle.gamma_N_s_per_m,
            span,
            run.muscle.F_max_N,
        )
        np.testing.assert_allclose(body.muscle_forces(), ref, rtol=1e-9, atol=1e-9)
        checked_pull += int(np.sum(ref < 0))
        checked_cut += int(np.sum(ref == 0))
    assert checked_pull > 50 and checked_cut > 50
