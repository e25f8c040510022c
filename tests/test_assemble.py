"""The model a run compiles: its file, muscle actuators and world in one MjSpec, written
out once and compiled once; the logged text rebuilds the same model bit for bit."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from musclerun.assemble import run_model
from musclerun.config import load_experiment
from musclerun.errors import ConfigError
from musclerun.expand import resolve
from musclerun.model_file import load_model, with_muscle_actuators
from musclerun.world import build_world

ROOT = Path(__file__).resolve().parents[1]
SLOPE = ROOT / "experiments" / "study_robustness_slope.yaml"
ARM = ROOT / "experiments" / "arm.yaml"  # no actuators in the file: musclerun adds them

# (experiment, --set overrides): a built world, and muscle actuators with a built world
CASES = {
    "slope": (SLOPE, ["environment.terrain.slope_deg=5.0"]),
    "rough_wall": (
        SLOPE,
        [
            "environment.terrain={kind: rough, amplitude_m: 0.005, wavelength_m: 0.05}",
            "environment.obstacles=[{kind: wall, distance_m: 0.5}]",
        ],
    ),
    "arm_friction": (ARM, ["environment.friction=0.7"]),
    "arm": (ARM, []),
}


def _saved(model: mujoco.MjModel) -> bytes:
    """The compiled model as MuJoCo saves it (every array, every option)."""
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf.tobytes()


def _count(monkeypatch: pytest.MonkeyPatch, calls: Counter[str]) -> None:
    """Count MJCF parses, ``to_xml`` and compiles (the real functions still run)."""

    def counted(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            calls[name] += 1
            return fn(*args, **kwargs)

        return call

    for owner, name, static in [
        (mujoco.MjSpec, "from_string", True),
        (mujoco.MjSpec, "from_file", True),
        (mujoco.MjSpec, "to_xml", False),
        (mujoco.MjSpec, "compile", False),
        (mujoco.MjModel, "from_xml_string", True),
        (mujoco.MjModel, "from_xml_path", True),
    ]:
        wrapped = counted(name, getattr(owner, name))
        monkeypatch.setattr(owner, name, staticmethod(wrapped) if static else wrapped)


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_run_writes_and_compiles_its_model_once(
    case: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path, sets = CASES[case]
    exp = load_experiment(path, sets)
    resolve(exp, str(path))  # the model file is now loaded and compiled for the process
    calls: Counter[str] = Counter()
    _count(monkeypatch, calls)
    run = resolve(exp, str(path))
    compiles = calls["from_xml_string"] + calls["from_xml_path"] + calls["compile"]
    assert (calls["from_string"] + calls["from_file"], calls["to_xml"], compiles) == (1, 1, 1)
    assert run.model.xml != load_model(exp.model)[0].xml


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_logged_text_rebuilds_the_run_model(case: str) -> None:
    path, sets = CASES[case]
    exp = load_experiment(path, sets)
    source, model = run_model(exp, str(path))
    assert _saved(source.compile("log")) == _saved(model)
    run, rerun = resolve(exp, str(path)), resolve(exp, str(path), model=source)
    assert rerun.model == run.model == source
    assert _saved(rerun.body.model) == _saved(run.body.model)
    np.testing.assert_array_equal(rerun.s_max_m, run.s_max_m)


@pytest.mark.parametrize("case", sorted(CASES))
def test_one_spec_writes_what_the_two_stages_write(case: str) -> None:
    """Actuators and world edited in one spec and written once give the same text as
    writing the actuators out, reading them back and building the world on that."""
    path, sets = CASES[case]
    exp = load_experiment(path, sets)
    staged = with_muscle_actuators(*load_model(exp.model), exp.body.muscles, exp.model)[0]
    staged = build_world(staged, exp.environment, exp.seed, str(path), exp.body.torso)
    assert run_model(exp, str(path))[0] == staged


def test_a_run_that_changes_nothing_is_the_file_as_written() -> None:
    exp = load_experiment(SLOPE)  # slope 0 deg: the model's own world
    source, model = run_model(exp, str(SLOPE))
    assert source.xml == exp.model.read_text(encoding="utf-8")
    assert _saved(model) == _saved(load_model(exp.model)[1])


def test_a_world_the_model_cannot_carry_is_one_line() -> None:
    exp = load_experiment(ARM, ["environment.payload_kg=0.5"])
    with pytest.raises(ConfigError) as err:
        run_model(exp, "arm.yaml")
    assert str(err.value) == (
        "arm.yaml: environment: payload, obstacles and slopes need a free-moving robot "
        "(a body with a free joint)"
    )
