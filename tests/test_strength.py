"""Muscle strength against gravity (`musclerun.strength`): a rod held horizontal by two
antagonistic muscles on fixed tendons needs m g L/2 at its hinge; weak muscles warn, strong
ones do not, and no bundled experiment warns.

The model is written here: a rod of mass m and length L on a hinge about y, starting
horizontal, with two fixed tendons of coefficients -r and +r (``body.muscles``).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from musclerun.cli import app
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.strength import joint_loads, strength_warning

ROOT = Path(__file__).resolve().parents[1]
MASS_KG, LENGTH_M, ARM_M, G = 0.2, 0.5, 0.01, 9.81
NEEDED_N_M = MASS_KG * G * LENGTH_M / 2  # the rod's weight at its centre, L/2 from the hinge
runner = CliRunner()


def rod_xml(gravity: str = "0 0 -9.81", joint_range: str = "-60 60") -> str:
    return f"""<mujoco model="rod">
  <option gravity="{gravity}"/>
  <worldbody>
    <body name="arm" pos="0 0 1">
      <joint name="elbow" type="hinge" axis="0 1 0" range="{joint_range}"/>
      <geom name="rod" type="capsule" fromto="0 0 0 {LENGTH_M} 0 0" size="0.02"
            mass="{MASS_KG}"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="flex"><joint joint="elbow" coef="-{ARM_M}"/></fixed>
    <fixed name="ext"><joint joint="elbow" coef="{ARM_M}"/></fixed>
  </tendon>
</mujoco>
"""


def write_rod(folder: Path, F_max_N: float, K_s_N: float = 2000.0, **xml: str) -> Path:
    (folder / "rod.xml").write_text(rod_xml(**xml))
    data = {
        "name": "rod",
        "model": "rod.xml",
        "duration_s": 0.1,
        "body": {"muscles": ["flex", "ext"]},
        "neuron": {"tau_x_s": 0.05, "tau_b_s": 0.5, "a": 10.0, "w_s": 1.0, "w_y": 0.05},
        "muscle": {"K_s_N": K_s_N, "F_max_N": F_max_N},
        "coupling": {"alpha": 0.0},
    }
    path = folder / "rod.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _run(path: Path):  # type: ignore[no-untyped-def]
    return resolve(load_experiment(path), path)


def test_a_horizontal_rod_needs_m_g_l_over_2_and_one_muscle_holds_it(tmp_path: Path) -> None:
    (load,) = joint_loads(_run(write_rod(tmp_path, F_max_N=20.0)))
    assert load.joint == "elbow"
    # gravity turns the rod tip down, +y: the joint must give -m g L/2
    assert load.needed_N_m == pytest.approx(-NEEDED_N_M, rel=1e-9)
    # only the muscle whose pull gives a negative torque helps: ext (r = +0.01)
    assert load.muscles == ["ext"]
    assert load.available_N_m == pytest.approx(20.0 * ARM_M, rel=1e-9)


def test_weak_muscles_warn_with_the_numbers(tmp_path: Path) -> None:
    line = strength_warning(_run(write_rod(tmp_path, F_max_N=20.0)))
    assert line is not None
    assert "rod.yaml: the muscles cannot hold the body up: joint 'elbow'" in line
    assert f"needs {NEEDED_N_M:.3g} N m against gravity" in line  # 0.49 N m
    assert "at most 0.2 N m (muscle.F_max_N 20 N x moment arm 0.01 m)" in line
    factor = NEEDED_N_M / (20.0 * ARM_M)  # 2.45
    assert f"raise muscle.F_max_N (and muscle.K_s_N) about {factor:.2g}x" in line


def test_strong_muscles_do_not_warn(tmp_path: Path) -> None:
    # 50 N x 0.01 m = 0.5 N m just holds 0.49 N m (margin 1)
    assert strength_warning(_run(write_rod(tmp_path, F_max_N=50.0))) is None


def test_a_low_K_s_caps_the_pull(tmp_path: Path) -> None:
    # F_max 100 N would hold the rod, but the law pulls at most K_s = 30 N
    line = strength_warning(_run(write_rod(tmp_path, F_max_N=100.0, K_s_N=30.0)))
    assert line is not None
    assert "at most 0.3 N m (pull 30 N, muscle.K_s_N below muscle.F_max_N" in line


def test_no_gravity_load_no_warning(tmp_path: Path) -> None:
    (load,) = joint_loads(_run(write_rod(tmp_path, F_max_N=1.0, gravity="0 0 0")))
    assert load.needed_N_m == 0.0
    assert strength_warning(_run(write_rod(tmp_path, F_max_N=1.0, gravity="0 0 0"))) is None


def test_a_joint_starting_on_the_limit_gravity_presses_is_held_by_it(tmp_path: Path) -> None:
    # gravity turns the rod towards +angle, onto the upper limit 0 where it starts
    held = write_rod(tmp_path, F_max_N=1.0, joint_range="-60 0")
    assert strength_warning(_run(held)) is None
    # the lower limit at 0 does not hold it: gravity turns it away from there
    free = write_rod(tmp_path, F_max_N=1.0, joint_range="0 60")
    assert strength_warning(_run(free)) is not None


def test_validate_and_simulate_print_the_warning_line(tmp_path: Path) -> None:
    path = write_rod(tmp_path, F_max_N=20.0)
    for args in (["validate", str(path)], ["simulate", str(path), "--no-log", "-q"]):
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        warnings = [ln for ln in result.stderr.splitlines() if ln.startswith("warning:")]
        assert len(warnings) == 1 and "cannot hold the body up" in warnings[0]
    strong = runner.invoke(app, ["validate", str(write_rod(tmp_path, F_max_N=50.0))])
    assert strong.exit_code == 0 and "cannot hold" not in strong.stderr


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "experiments").glob("*.yaml")))
def test_no_bundled_experiment_warns(name: str) -> None:
    path = ROOT / "experiments" / name
    run = _run(path)
    assert strength_warning(run) is None
    loaded = [load for load in joint_loads(run) if load.needed_N_m != 0.0]
    assert all(load.available_N_m > 10 * abs(load.needed_N_m) for load in loaded)


def test_the_margin_is_one(tmp_path: Path) -> None:
    run = _run(write_rod(tmp_path, F_max_N=50.0))
    assert strength_warning(run, margin=1.0) is None
    assert strength_warning(run, margin=math.ceil(0.5 / NEEDED_N_M * 100) / 100) is not None
