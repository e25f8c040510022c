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


# ------------------------------------------------------------------------------ strict values


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("neuron.w_s", True),
        ("neuron.overrides", {"flexor": {"a": False}}),
        ("muscle.gamma_N_s_per_m", True),
        ("seed", True),
        ("duration_s", False),
        ("initial_state.x", [0.0, True]),
        ("log.rate_hz", True),
    ],
)
def test_a_boolean_is_not_a_number(tmp_path, single_joint_yaml, key, value) -> None:
    msg = _error(_write(tmp_path, single_joint_yaml, {key: value}))
    assert key in msg and "boolean" in msg


def test_yes_in_the_file_is_refused_and_ints_are_floats(tmp_path, single_joint_yaml) -> None:
    text = _write(tmp_path, single_joint_yaml).read_text()
    p = _write(tmp_path, single_joint_yaml, text=text.replace("w_s: 1.0", "w_s: yes"))
    assert "neuron.w_s: expected a number, got a boolean" in _error(p)
    p = _write(tmp_path, single_joint_yaml, text=text.replace("w_s: 1.0", "w_s: 2"))
    exp = load_experiment(p)
    assert exp.neuron.w_s == 2.0 and isinstance(exp.neuron.w_s, float)


@pytest.mark.parametrize("value", [float("inf"), float("nan"), "0.5", "1e13x"])
def test_numbers_are_finite_numbers(tmp_path, single_joint_yaml, value) -> None:
    msg = _error(_write(tmp_path, single_joint_yaml, {"muscle.K_s_N": value}))
    assert "muscle.K_s_N" in msg


def test_flags_are_booleans(tmp_path, single_joint_yaml) -> None:
    msg = _error(_write(tmp_path, single_joint_yaml, {"log.enabled": 1}))
    assert "log.enabled" in msg and "boolean" in msg


def test_an_exponent_without_a_dot_is_a_float(single_joint_yaml) -> None:
    exp = load_experiment(single_joint_yaml, ["muscle.K_s_N=1e3", "muscle.F_max_N=2E+1"])
    assert exp.muscle.K_s_N == 1000.0 and exp.muscle.F_max_N == 20.0


def test_union_errors_name_the_deepest_problem(tmp_path, single_joint_yaml) -> None:
    msg = _error(_write(tmp_path, single_joint_yaml, {"muscle.gamma_N_s_per_m": "fast"}))
    assert "'critical'" in msg and "valid number" in msg and "more" not in msg


# ------------------------------------------------------------------------------ the file


def test_duplicate_keys_are_refused_with_lines(tmp_path, single_joint_yaml) -> None:
    text = "name: a\nneuron:\n  w_s: 1.0\n  a: 10\n  w_s: 0.5\nduration_s: 1\n"
    msg = _error(_write(tmp_path, single_joint_yaml, text=text))
    assert "line 5" in msg and "duplicate key 'w_s'" in msg and "first given at line 3" in msg


def test_merge_keys_are_not_duplicates(tmp_path, single_joint_yaml) -> None:
    text = _write(tmp_path, single_joint_yaml).read_text()
    text = text.replace("neuron:\n", "defaults: &d {w_y: 0.1}\nneuron:\n  <<: *d\n", 1)
    p = _write(tmp_path, single_joint_yaml, text=text)
    assert "defaults" in _error(p)  # parsed; only the unknown top-level key is refused


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"\x89PNG\r\n\x1a\n\x00", "not a text file"),
        ("name: caf\xe9\n".encode("latin-1"), "UTF-8"),
        (b"", "got an empty file"),
        (b"- a\n- b\n", "got a list"),
        (b"42\n", "got a number"),
        (b"just text\n", "got a string"),
    ],
)
def test_files_that_are_not_experiments(tmp_path, content, needle) -> None:
    p = tmp_path / "exp.yaml"
    p.write_bytes(content)
    assert needle in _error(p)


def test_a_folder_is_not_an_experiment(tmp_path) -> None:
    assert "is a folder" in _error(tmp_path)


# ------------------------------------------------------------------------------ --set keys


def test_groups_are_set_by_name(hexapod_yaml) -> None:
    exp = load_experiment(hexapod_yaml, ["coupling.groups.contralateral.beta=0.2"])
    assert {g.name: g.beta for g in exp.coupling.groups} == {
        "ipsilateral": 0.33,
        "contralateral": 0.2,
    }


@pytest.mark.parametrize(
    ("assignment", "needles"),
    [
        ("coupling.groups.0.beta=0.2", ["by its name", "coupling.groups.<name>.beta"]),
        ("coupling.groups.lateral.beta=0.2", ["no entry named 'lateral'", "ipsilateral"]),
        ("coupling.groups.ipsilateral.gain=1", ["unknown key", "beta"]),
        ("coupling.extra.0.weight=0.1", ["coupling.extra has 0 entries"]),
        ("coupling.legs.x=L1", ["coupling.legs is a list", "index"]),
        ("neuron.w_s.deep=1", ["has no sub-keys"]),
    ],
)
def test_bad_set_keys(hexapod_yaml, assignment, needles) -> None:
    msg = _error(hexapod_yaml, [assignment])
    for needle in needles:
        assert needle in msg


def test_group_names_are_unique_and_addressable(tmp_path, hexapod_yaml) -> None:
    data = yaml.safe_load(hexapod_yaml.read_text())
    data["model"] = str((hexapod_yaml.parent / data["model"]).resolve())
    data["coupling"]["groups"][1]["name"] = "ipsilateral"
    p = tmp_path / "exp.yaml"
    p.write_text(yaml.safe_dump(data))
    msg = _error(p)
    assert "coupling" in msg and "'ipsilateral' is used twice" in msg
    data["coupling"]["groups"][1]["name"] = "left.right"
    p.write_text(yaml.safe_dump(data))
    assert "groups.1.name 'left.right'" in _error(p)


def test_field_errors_name_the_group(tmp_path, hexapod_yaml) -> None:
    msg = _error(hexapod_yaml, ["coupling.groups.contralateral.beta=1.5"])
    assert "coupling.groups.contralateral.beta" in msg and "less than or equal to 1" in msg


def test_set_sweep_keys_keep_the_dotted_swept_key(single_joint_yaml) -> None:
    exp = load_experiment(
        single_joint_yaml,
        [
            "sweep.grid.neuron.w_s=[0.1, 0.2]",
            "sweep.zip.neuron.w_y=[0.0]",
            "sweep.random.ranges.neuron.a=[5, 10]",
            "sweep.random.n=2",
        ],
    )
    assert exp.sweep is not None
    assert exp.sweep.grid == {"neuron.w_s": [0.1, 0.2]}
    assert exp.sweep.zip == {"neuron.w_y": [0.0]}
    assert exp.sweep.random is not None and exp.sweep.random.ranges == {"neuron.a": (5.0, 10.0)}
    msg = _error(single_joint_yaml, ["sweep.grid.neuron.w_q=[1]"])
    assert "sweep.grid.neuron.w_q" in msg and "unknown key" in msg
