"""Bad experiment input gives one clear line naming the file and the field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from musclerun.config import load_experiment
from musclerun.errors import ConfigError
from musclerun.expand import resolve

EXPERIMENTS = sorted((Path(__file__).resolve().parents[1] / "experiments").glob("*.yaml"))


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.stem)
def test_every_experiment_validates_and_resolves(path: Path) -> None:
    run = resolve(load_experiment(path), path)
    n = len(run.muscle_names)
    assert run.mixing.shape == (n, n)
    np.testing.assert_allclose(run.mixing.sum(axis=1), 1.0)
    assert (run.mixing >= 0).all()
    assert np.all(run.muscle.gamma_N_s_per_m >= 0)


def _write(tmp_path: Path, base: Path, change: dict | None = None, text: str | None = None) -> Path:
    data = yaml.safe_load(base.read_text())
    data["model"] = str((base.parent / data["model"]).resolve())
    for key, value in (change or {}).items():
        node = data
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        if value is None:
            node.pop(parts[-1])
        else:
            node[parts[-1]] = value
    out = tmp_path / "exp.yaml"
    out.write_text(text if text is not None else yaml.safe_dump(data))
    return out


def _error(path: Path, sets: list[str] | None = None) -> str:
    with pytest.raises(ConfigError) as info:
        resolve(load_experiment(path, sets), path)
    msg = str(info.value)
    assert "\n" not in msg
    assert str(path) in msg
    return msg


def test_yaml_syntax_error_has_line_and_column(tmp_path, single_joint_yaml) -> None:
    p = _write(tmp_path, single_joint_yaml, text="name: x\nneuron: {a: 1\n")
    msg = _error(p)
    assert "line" in msg and "column" in msg


def test_unknown_key_lists_valid_keys(tmp_path, single_joint_yaml) -> None:
    p = _write(tmp_path, single_joint_yaml, {"neuron.tau_xx_s": 0.1})
    msg = _error(p)
    assert "neuron.tau_xx_s" in msg and "tau_x_s" in msg and "unknown key" in msg


def test_wrong_type(tmp_path, single_joint_yaml) -> None:
    msg = _error(_write(tmp_path, single_joint_yaml, {"duration_s": "long"}))
    assert "duration_s" in msg and "long" in msg


def test_negative_time_constant(tmp_path, single_joint_yaml) -> None:
    msg = _error(_write(tmp_path, single_joint_yaml, {"neuron.tau_x_s": -0.05}))
    assert "neuron.tau_x_s" in msg and "greater than 0" in msg


def test_control_period_not_a_multiple(tmp_path, single_joint_yaml) -> None:
    msg = _error(_write(tmp_path, single_joint_yaml, {"control_period_s": 0.003}))
    assert "control_period_s" in msg and "multiple" in msg


def test_weights_not_convex(tmp_path, hexapod_yaml) -> None:
    msg = _error(_write(tmp_path, hexapod_yaml, {"coupling.alpha": 0.9}))
    assert "coupling" in msg and "self weight" in msg


def test_missing_experiment_file(tmp_path) -> None:
    _error(tmp_path / "nope.yaml")


def test_missing_model_file(tmp_path, single_joint_yaml) -> None:
    msg = _error(_write(tmp_path, single_joint_yaml, {"model": str(tmp_path / "none.xml")}))
    assert "none.xml" in msg and "not found" in msg


def test_unknown_muscle_in_override(tmp_path, single_joint_yaml) -> None:
    p = _write(tmp_path, single_joint_yaml, {"neuron.overrides": {"biceps": {"w_s": 2.0}}})
    msg = _error(p)
    assert "neuron.overrides" in msg and "biceps" in msg and "flexor" in msg


def test_model_without_named_muscles(tmp_path, single_leg_yaml) -> None:
    """The single-leg circle names muscles the single-joint model does not have."""
    p = _write(
        tmp_path,
        single_leg_yaml,
        {"model": str(single_leg_yaml.parent.parent / "models" / "single_joint.xml")},
    )
    msg = _error(p)
    assert "leg_up" in msg and "flexor" in msg


def test_set_path_must_exist(single_joint_yaml) -> None:
    msg = _error(single_joint_yaml, ["neuron.wy=0.1"])
    assert "neuron.wy" in msg and "w_y" in msg


def test_set_overrides_value(single_joint_yaml) -> None:
    exp = load_experiment(single_joint_yaml, ["neuron.w_y=0.2", "muscle.gamma_N_s_per_m=3"])
    assert exp.neuron.w_y == 0.2 and exp.muscle.gamma_N_s_per_m == 3.0


def test_model_path_is_relative_to_experiment_file(single_joint_yaml) -> None:
    exp = load_experiment(single_joint_yaml)
    assert exp.model == (single_joint_yaml.parent / "../models/single_joint.xml").resolve()


def test_critical_damping_from_effective_mass(single_joint_yaml) -> None:
    run = resolve(load_experiment(single_joint_yaml))
    k = run.muscle.K_s_N / (run.s_max_m - run.s_min_m)
    np.testing.assert_allclose(
        run.muscle.gamma_N_s_per_m, 2 * np.sqrt(k * run.effective_mass_kg), rtol=1e-12
    )
    # effective mass of the hinge seen by a muscle: I / r^2 with the moment arm at qpos0
    body = run.body
    m = body.model
    inertia = m.dof_armature[0] + 0.05 * (0.1**2 / 3 + 0.008**2 / 4)  # approx capsule rod
    origin, insertion = np.array([-0.03, 0.04]), np.array([0.03, 0.01])
    cross = origin[0] * insertion[1] - origin[1] * insertion[0]
    r = abs(cross) / np.linalg.norm(insertion - origin)  # moment arm
    assert run.effective_mass_kg[0] == pytest.approx(inertia / r**2, rel=0.05)


def test_seeded_initial_state_is_reproducible(single_joint_yaml) -> None:
    a = resolve(load_experiment(single_joint_yaml, seed=4))
    b = resolve(load_experiment(single_joint_yaml, seed=4))
    c = resolve(load_experiment(single_joint_yaml, seed=5))
    np.testing.assert_array_equal(a.x0, b.x0)
    assert not np.array_equal(a.x0, c.x0)
