"""The log equals the model: every logged field is rebuilt from the paper's equations.

A short hexapod run, logged at every control period, with parameters chosen so that every
term matters (y_b != 1/2, a w_y well above zero, a per-muscle override, an explicit circle
and an extra coupling). From the experiment file alone (not from the code's resolved
arrays) the test builds the neuron parameters and the mixing matrix, and checks, sample by
sample:

- y = 1 / (1 + exp(a (b - x)));
- length_rel = (length - s_min) / span;
- target = s_min + span (W y);
- x_{k+1} = u + (x_k - u) exp(-dt/tau_x) with u = w_s s_rel_{k+1} + w_y y_k (the neuron
  reads the length of its own control step: no delay), b_{k+1} = b_k + dt (y_k - y_b)/tau_b;
- force = clip(-gamma velocity + K_s (target - length)/span, -F_max, 0);
- protraction and lift are the swing and lift joint angles, with their signs.

Field mix-ups, delays and sign errors fail here without any golden file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from musclerun.neuron_parameters import KEYS, PARAMETERS
from musclerun.provenance import load_run
from musclerun.record import Log, read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")
SETS = (
    "duration_s=1.5",
    "neuron.y_b=0.42",
    "neuron.w_y=0.2",
    "neuron.overrides={L1_up: {w_s: 0.9, tau_b_s: 0.6, a: 8.0, w_y: 0.1, y_b: 0.55}}",
    "coupling.circles=[[L1_fwd, R1_fwd]]",
    "coupling.extra=[{target: L2_up, source: R3_down, weight: 0.05}]",
    "muscle.overrides={R2_back: {K_s_N: 120.0, F_max_N: 30.0}}",
    "log.rate_hz=100",
)


@pytest.fixture(scope="module")
def run_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Log]:
    path = ROOT / "experiments" / "hexapod_tripod.yaml"
    run = load_run(path, list(SETS))
    assert run.experiment.control_dt_s == pytest.approx(0.01)  # every control period logged
    out = tmp_path_factory.mktemp("equations") / "log.mcap"
    simulate(run, out)
    config = yaml.safe_load(path.read_text())
    for assignment in SETS:
        key, _, raw = assignment.partition("=")
        node = config
        *parents, last = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = yaml.safe_load(raw)
    return config, read_log(out)


DEFAULTS = {p.key: p.default for p in PARAMETERS}


def _neuron_params(config: dict[str, Any], names: list[str]) -> dict[str, np.ndarray]:
    neuron = config["neuron"]
    out = {}
    for key in KEYS:
        values = np.full(len(names), float(neuron.get(key, DEFAULTS[key])))
        for muscle, override in neuron.get("overrides", {}).items():
            if key in override:
                values[names.index(muscle)] = override[key]
        out[key] = values
    return out


def expected_mixing(config: dict[str, Any], names: list[str]) -> np.ndarray:
    """W from the experiment's coupling section, built by hand (self weight = 1 - others)."""
    c = config["coupling"]
    n = len(names)
    w = np.zeros((n, n))
    circles = [list(circle) for circle in c.get("circles", [])]
    circles += [[f"{leg}_{m}" for m in c["leg_circle"]] for leg in c["legs"]]
    for circle in circles:
        for i, muscle in enumerate(circle):
            w[names.index(muscle), names.index(circle[(i + 1) % len(circle)])] += c["alpha"]
    for g in c.get("groups", []):
        pairs = [tuple(p) for p in g["pairs"]]
        if g.get("both_ways", True):
            pairs += [(b, a) for a, b in pairs]
        for target_leg, source_leg in pairs:
            i = names.index(f"{target_leg}_{g['target']}")
            j = names.index(f"{source_leg}_{g['source']}")
            w[i, j] += g["beta"]
    for e in c.get("extra", []):
        w[names.index(e["target"]), names.index(e["source"])] += e["weight"]
    np.fill_diagonal(w, 1.0 - w.sum(axis=1))
    return w


def test_logged_mixing_matrix_is_the_coupling_section(run_log) -> None:
    config, log = run_log
    resolved = json.loads(log.metadata["musclerun.resolved"]["json"])
    names = resolved["muscles"]
    np.testing.assert_allclose(resolved["mixing"], expected_mixing(config, names), atol=1e-15)


def test_activity_length_rel_and_target_follow_the_equations(run_log) -> None:
    config, log = run_log
    resolved = json.loads(log.metadata["musclerun.resolved"]["json"])
    names = resolved["muscles"]
    neurons, muscles = log.stream("/neurons"), log.stream("/muscles")
    assert neurons.names == names == muscles.names
    p = _neuron_params(config, names)
    x, b, y = (neurons.fields[k] for k in ("x", "b", "y"))
    np.testing.assert_allclose(y, 1.0 / (1.0 + np.exp(p["a"] * (b - x))), rtol=1e-12, atol=1e-14)
    s_min, s_max = np.array(resolved["s_min_m"]), np.array(resolved["s_max_m"])
    span = s_max - s_min
    length = muscles.fields["length"]
    np.testing.assert_allclose(muscles.fields["length_rel"], (length - s_min) / span, atol=1e-12)
    w = expected_mixing(config, names)
    np.testing.assert_allclose(muscles.fields["target"], s_min + span * (y @ w.T), atol=1e-13)


def test_neuron_steps_follow_the_equations_without_delay(run_log) -> None:
    config, log = run_log
    resolved = json.loads(log.metadata["musclerun.resolved"]["json"])
    names = resolved["muscles"]
    p = _neuron_params(config, names)
    neurons, muscles = log.stream("/neurons"), log.stream("/muscles")
    dt = float(config["control_period_s"])
    np.testing.assert_allclose(np.diff(neurons.time_s), dt, atol=1e-9)
    x, b, y = (neurons.fields[k] for k in ("x", "b", "y"))
    s_rel = muscles.fields["length_rel"]
    u = p["w_s"] * s_rel[1:] + p["w_y"] * y[:-1]
    decay = np.exp(-dt / p["tau_x_s"])
    np.testing.assert_allclose(x[1:], u + (x[:-1] - u) * decay, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(
        b[1:], b[:-1] + dt * (y[:-1] - p["y_b"]) / p["tau_b_s"], rtol=1e-11, atol=1e-13
    )
    # the dynamics are not trivially satisfied: x and b move, and w_y matters
    assert np.ptp(x, axis=0).min() > 1e-3 and np.ptp(b, axis=0).min() > 1e-3
    without_wy = p["w_s"] * s_rel[1:] + (x[:-1] - p["w_s"] * s_rel[1:]) * decay
    assert np.abs(x[1:] - without_wy).max() > 1e-3


def test_force_follows_the_muscle_law(run_log) -> None:
    config, log = run_log
    resolved = json.loads(log.metadata["musclerun.resolved"]["json"])
    names = resolved["muscles"]
    muscles = log.stream("/muscles")
    span = np.array(resolved["s_max_m"]) - np.array(resolved["s_min_m"])
    K = np.full(len(names), float(config["muscle"]["K_s_N"]))
    F_max = np.full(len(names), float(config["muscle"]["F_max_N"]))
    for muscle, override in config["muscle"].get("overrides", {}).items():
        K[names.index(muscle)] = override.get("K_s_N", K[names.index(muscle)])
        F_max[names.index(muscle)] = override.get("F_max_N", F_max[names.index(muscle)])
    gamma = np.array(resolved["gamma_N_s_per_m"])
    m_eff = np.array(resolved["effective_mass_kg"])
    np.testing.assert_allclose(gamma, 2.0 * np.sqrt(m_eff * K / span), rtol=1e-12)  # critical
    f = muscles.fields
    law = -gamma * f["velocity"] + K * (f["target"] - f["length"]) / span
    np.testing.assert_allclose(f["force"], np.clip(law, -F_max, 0.0), rtol=1e-9, atol=1e-9)
    assert (f["force"] < -1.0).any() and (f["force"] == 0.0).any()  # pulls, and goes slack


def test_leg_angles_are_the_joint_angles_with_their_signs(run_log) -> None:
    _, log = run_log
    legs, joints = log.stream("/legs"), log.stream("/joints")
    assert legs.names == list(LEGS)
    for i, leg in enumerate(LEGS):
        swing = joints.fields["position"][:, joints.names.index(f"{leg}_swing")]
        lift = joints.fields["position"][:, joints.names.index(f"{leg}_lift")]
        np.testing.assert_array_equal(legs.fields["protraction"][:, i], swing)
        np.testing.assert_array_equal(legs.fields["lift"][:, i], lift)


@pytest.mark.parametrize("leg", LEGS)
def test_positive_protraction_moves_the_foot_forward_and_lift_raises_it(leg: str) -> None:
    """The sign convention of /legs, from the model's kinematics on both sides of the body."""
    import mujoco

    from musclerun.body import Body

    body = Body(ROOT / "models" / "hexapod.xml")
    m, d = body.model, body.data
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot_site")
    swing = body.swing_qpos[body.legs.index(leg)]
    lift = body.lift_qpos[body.legs.index(leg)]

    def foot(qadr: int, angle: float) -> np.ndarray:
        d.qpos[:] = m.qpos0
        d.qpos[qadr] = angle
        mujoco.mj_kinematics(m, d)
        return d.site_xpos[site].copy()

    forward = foot(swing, 0.2) - foot(swing, -0.2)
    up = foot(lift, 0.2) - foot(lift, -0.2)
    assert forward[0] > 0.01  # the torso's x axis is its heading
    assert up[2] > 0.01
