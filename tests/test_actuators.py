"""The model's own actuators: ``body.actuators: keep`` (the default) runs only actuators that
musclerun can drive as its pull-only force law, and joint actuators that stay inert at
ctrl 0; ``replace`` removes every actuator the model brings and gives each muscle tendon
musclerun's pull-only actuator.

The models are written here in the styles of other model collections: MuJoCo ``<muscle>``
actuators on spatial tendons (MyoSuite), tendon actuators with filter activation dynamics
and a keyframe (dm_control), joint motors beside tendons without actuators (Gymnasium's
ant), a position servo on a joint.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from musclerun.assemble import replaced_actuators, run_model
from musclerun.config import BodyConfig, load_experiment
from musclerun.errors import ConfigError
from musclerun.model_file import load_model
from musclerun.provenance import experiment_record, load_run
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]

ARM = """
  <worldbody>
    <body name="base">
      <geom name="base_geom" type="box" size="0.03 0.05 0.01" pos="-0.03 0 0"/>
      <site name="flexor_origin" pos="-0.03 0.04 0"/>
      <site name="extensor_origin" pos="-0.03 -0.04 0"/>
      <body name="forearm">
        <joint name="elbow" type="hinge" axis="0 0 1" range="-45 45" limited="true"
               damping="0.002" armature="5e-4"/>
        <geom name="forearm_geom" type="capsule" fromto="0 0 0 0.1 0 0" size="0.008"
              mass="0.05"/>
        <site name="flexor_insertion" pos="0.03 0.01 0"/>
        <site name="extensor_insertion" pos="0.03 -0.01 0"/>
        <site name="wrist" pos="0.1 0 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="flexor_tendon">
      <site site="flexor_origin"/><site site="flexor_insertion"/>
    </spatial>
    <spatial name="extensor_tendon">
      <site site="extensor_origin"/><site site="extensor_insertion"/>
    </spatial>
  </tendon>
"""

MYO = f"""<mujoco model="myo_elbow">
  <compiler angle="degree"/>
  {ARM}
  <actuator>
    <muscle name="flexor" tendon="flexor_tendon"/>
    <muscle name="extensor" tendon="extensor_tendon"/>
  </actuator>
  <sensor>
    <actuatorfrc name="flexor_force" actuator="flexor"/>
  </sensor>
</mujoco>"""

DM_FILTER = """<mujoco model="dm_hinge">
  <compiler angle="degree"/>
  <worldbody>
    <body name="link">
      <joint name="hinge" type="hinge" axis="0 0 1" range="-30 60" limited="true"
             damping="0.002" armature="5e-4"/>
      <geom name="link_geom" type="capsule" fromto="0 0 0 0.1 0 0" size="0.008" mass="0.05"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="pos_tendon"><joint joint="hinge" coef="0.02"/></fixed>
    <fixed name="neg_tendon"><joint joint="hinge" coef="-0.02"/></fixed>
  </tendon>
  <actuator>
    <general name="pos" tendon="pos_tendon" dyntype="filter" dynprm="0.05" gainprm="1"
             ctrllimited="true" ctrlrange="-1 1"/>
    <general name="neg" tendon="neg_tendon" dyntype="filter" dynprm="0.05" gainprm="1"
             ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
  <sensor>
    <actuatorfrc name="pos_force" actuator="pos"/>
  </sensor>
  <keyframe>
    <key name="home" qpos="0.1" ctrl="0.5 0" act="0.2 0"/>
  </keyframe>
</mujoco>"""

HINGES = ("hip", "knee")
ANT = """<mujoco model="ant_leg">
  <compiler angle="degree"/>
  <worldbody>
    <body name="thigh">
      <joint name="hip" type="hinge" axis="0 0 1" range="-40 40" limited="true"
             damping="0.002" armature="5e-4"/>
      <geom name="thigh_geom" type="capsule" fromto="0 0 0 0.1 0 0" size="0.008" mass="0.05"/>
      <body name="shin" pos="0.1 0 0">
        <joint name="knee" type="hinge" axis="0 0 1" range="-40 40" limited="true"
               damping="0.002" armature="5e-4"/>
        <geom name="shin_geom" type="capsule" fromto="0 0 0 0.08 0 0" size="0.007"
              mass="0.03"/>
        <site name="toe" pos="0.08 0 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="hip_flex"><joint joint="hip" coef="0.02"/></fixed>
    <fixed name="hip_ext"><joint joint="hip" coef="-0.02"/></fixed>
    <fixed name="knee_flex"><joint joint="knee" coef="0.02"/></fixed>
    <fixed name="knee_ext"><joint joint="knee" coef="-0.02"/></fixed>
  </tendon>
  <actuator>
    <motor name="hip_motor" joint="hip" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="knee_motor" joint="knee" gear="150" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="toe_push" site="toe" gear="0 0 0 0 0 1"/>
  </actuator>
  <sensor>
    <actuatorfrc name="hip_motor_force" actuator="hip_motor"/>
    <jointpos name="knee_angle" joint="knee"/>
  </sensor>
</mujoco>"""

SERVO = f"""<mujoco model="servo_elbow">
  <compiler angle="degree"/>
  {ARM}
  <actuator>
    <position name="elbow_servo" joint="elbow" kp="5"/>
  </actuator>
</mujoco>"""

STRONG = {"K_s_N": 100.0, "F_max_N": 50.0}  # the bundled arm's muscles


def _experiment(folder: Path, xml: str, body: dict, duration_s: float = 2.0) -> Path:
    """An experiment file for the model ``xml``, written into ``folder``."""
    (folder / "robot.xml").write_text(xml)
    data = {
        "name": "outside",
        "model": "robot.xml",
        "duration_s": duration_s,
        "body": body,
        "muscle": STRONG,
    }
    path = folder / "outside.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args],
        capture_output=True, text=True, timeout=120, cwd=cwd,
    )  # fmt: skip


def _one_line_error(proc: subprocess.CompletedProcess[str]) -> str:
    """The error line of a CLI call that exits 2 with one line and no traceback."""
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def _moves(log: Path) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's range over the run [deg] and each muscle's largest pull [N] of ``log``."""
    data = read_log(log)
    q = data.stream("/joints").fields["position"]
    force = data.stream("/muscles").fields["force"]
    return np.degrees(q.max(axis=0) - q.min(axis=0)), -force.min(axis=0)


# ------------------------------------------------------------------ MuJoCo muscles (MyoSuite)


def test_kept_mujoco_muscles_are_one_error_line(tmp_path: Path) -> None:
    """A MuJoCo muscle runs from its activation state, which musclerun never sets: kept, the
    run would complete with nothing moving, so validate and simulate refuse it."""
    exp = _experiment(tmp_path, MYO, {"actuators": "keep"})
    for command in ("validate", "simulate"):
        line = _one_line_error(_cli(command, str(exp), cwd=tmp_path))
        assert line.endswith(
            f"{exp}: body.actuators: actuator 'flexor' (a MuJoCo muscle with activation "
            "dynamics) cannot be driven as musclerun's pull-only force law (and 1 more); "
            "set body.actuators: replace"
        ), line
    assert not list(tmp_path.rglob("*.mcap"))
    without_key = _experiment(tmp_path, MYO, {})  # keep is the default
    assert "body.actuators: actuator 'flexor'" in _one_line_error(
        _cli("validate", str(without_key), cwd=tmp_path)
    )


def test_replaced_mujoco_muscles_move_the_joint_and_rerun_exactly(tmp_path: Path) -> None:
    exp = _experiment(tmp_path, MYO, {"actuators": "replace"})
    proc = _cli("validate", str(exp), "--no-matrix", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (
        "body.actuators: replace: 2 actuators of the model removed, 2 muscles given "
        "musclerun's pull-only actuator"
    ) in proc.stdout
    log = tmp_path / "myo.mcap"
    proc = _cli("simulate", str(exp), "-o", str(log), "-q", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    span_deg, pull_N = _moves(log)
    assert span_deg[0] > 10.0, span_deg
    assert np.all(pull_N > 1.0), pull_N
    original = read_log(log)
    assert original.stream("/muscles").names == ["flexor", "extensor"]  # the model's names
    model = mujoco.MjModel.from_xml_string(original.attachments["model.xml"].decode())
    assert model.nu == 2 and model.na == 0
    assert set(model.actuator_dyntype) == {int(mujoco.mjtDyn.mjDYN_NONE)}
    assert model.nsensor == 1  # flexor_force reads the new actuator of the same name
    again = tmp_path / "again.mcap"
    proc = _cli("rerun", str(log), "-o", str(again), "-q", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rerun = read_log(again)
    assert rerun.attachments["model.xml"] == original.attachments["model.xml"]
    for topic in ("/neurons", "/muscles", "/joints"):
        for name, values in original.stream(topic).fields.items():
            np.testing.assert_array_equal(rerun.stream(topic).fields[name], values)


# ------------------------------------------------- tendon actuators with filter dynamics


def test_filter_tendon_actuators_keep_is_an_error_replace_runs(tmp_path: Path) -> None:
    exp = _experiment(tmp_path, DM_FILTER, {"actuators": "keep"})
    line = _one_line_error(_cli("validate", str(exp), cwd=tmp_path))
    assert (
        "body.actuators: actuator 'pos' (an actuator on tendon 'pos_tendon' with activation "
        "dynamics, dyntype filter) cannot be driven as musclerun's pull-only force law"
    ) in line, line
    with pytest.raises(ConfigError, match="set body.actuators: replace$"):
        load_run(exp)
    log = tmp_path / "dm.mcap"
    simulate(load_run(exp, ["body.actuators=replace"]), log)
    span_deg, pull_N = _moves(log)
    assert span_deg[0] > 10.0 and np.all(pull_N > 1.0), (span_deg, pull_N)
    model = mujoco.MjModel.from_xml_string(read_log(log).attachments["model.xml"].decode())
    assert model.nu == 2 and model.na == 0 and model.nkey == 1
    np.testing.assert_array_equal(model.key_ctrl, np.zeros((1, 2)))  # the keyframe's ctrl cleared


# ------------------------------------------------------ joint motors (Gymnasium's ant style)


def test_replace_removes_joint_and_site_motors(tmp_path: Path) -> None:
    muscles = ["hip_flex", "hip_ext", "knee_flex", "knee_ext"]
    exp = _experiment(tmp_path, ANT, {"muscles": muscles, "actuators": "replace"})
    proc = _cli("validate", str(exp), "--no-matrix", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (
        "body.actuators: replace: 3 actuators of the model removed (and 1 sensor reading "
        "them), 4 muscles given musclerun's pull-only actuator"
    ) in proc.stdout
    run = load_run(exp)
    m = run.body.model
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(m.nu)] == muscles
    assert set(m.actuator_trntype) == {int(mujoco.mjtTrn.mjTRN_TENDON)}
    assert m.nsensor == 1 and "hip_motor" not in run.model.xml and "toe_push" not in run.model.xml
    log = tmp_path / "ant.mcap"
    simulate(run, log)
    span_deg, pull_N = _moves(log)
    assert np.all(span_deg > 5.0) and np.all(pull_N > 1.0), (span_deg, pull_N)


def test_kept_motors_stay_inert_beside_the_muscles(tmp_path: Path) -> None:
    """A motor (gain only, no bias) with ctrl 0 pushes nothing: keep runs it as it is."""
    exp = _experiment(tmp_path, ANT, {"muscles": ["*"]}, duration_s=0.5)
    run = load_run(exp)
    assert run.body.model.nu == 3 + 4  # the three motors stay, the four muscles are added
    log = tmp_path / "ant.mcap"
    simulate(run, log)
    names = ["hip_flex", "hip_ext", "knee_flex", "knee_ext"]
    assert read_log(log).stream("/muscles").names == names


def test_replace_needs_muscles(tmp_path: Path) -> None:
    """Without body.muscles, replace takes the tendons that had an actuator: a model whose
    actuators drive only joints has none, which is one error line."""
    exp = _experiment(tmp_path, ANT, {"actuators": "replace"})
    line = _one_line_error(_cli("validate", str(exp), cwd=tmp_path))
    assert "body.actuators: replace: no actuator of the model drives a tendon" in line
    assert "body.muscles" in line


# ---------------------------------------------------------------------- a position servo


def test_a_kept_position_servo_is_an_error(tmp_path: Path) -> None:
    """A position servo with ctrl 0 holds its joint at 0 against the muscles."""
    exp = _experiment(tmp_path, SERVO, {"muscles": ["*_tendon"]})
    line = _one_line_error(_cli("validate", str(exp), cwd=tmp_path))
    assert (
        f"{exp}: body.actuators: actuator 'elbow_servo' (a position servo on joint 'elbow') "
        "exerts a force with ctrl 0 and acts beside the muscles; set body.actuators: replace"
    ) in line, line
    run = load_run(exp, ["body.actuators=replace"])
    assert run.body.model.nu == 2 and run.body.muscle_names == ["flexor_tendon", "extensor_tendon"]


def test_a_velocity_servo_and_a_bias_are_errors_a_filtered_motor_is_not(tmp_path: Path) -> None:
    cases = {
        '<velocity name="a" joint="elbow" kv="1"/>': "a velocity servo on joint 'elbow'",
        '<general name="a" joint="elbow" biastype="affine" biasprm="0.1 0 0"/>': (
            "an actuator with a affine bias force on joint 'elbow'"
        ),
        '<motor name="a" joint="elbow" ctrllimited="true" ctrlrange="0.5 1"/>': (
            "ctrl range [0.5, 1] excludes 0"
        ),
        '<general name="a" joint="elbow" dyntype="filter" dynprm="0.1"/>': None,
        '<motor name="a" joint="elbow" gear="40"/>': None,
    }
    for actuator, problem in cases.items():
        xml = SERVO.replace('<position name="elbow_servo" joint="elbow" kp="5"/>', actuator)
        exp = _experiment(tmp_path, xml, {"muscles": ["*_tendon"]})
        if problem is None:
            load_run(exp)
        else:
            with pytest.raises(ConfigError, match="actuator 'a'") as err:
                load_run(exp)
            assert problem in str(err.value), str(err.value)


def test_kept_tendon_actuators_that_are_not_the_law(tmp_path: Path) -> None:
    """Rewriting gain and bias makes any stateless tendon actuator the force law (a muscle
    gain without activation dynamics included); a gear other than 1 does not."""
    flexor = '<general name="flexor" tendon="flexor_tendon" {}/>'
    xml = MYO.replace('<muscle name="flexor" tendon="flexor_tendon"/>', flexor)
    xml = xml.replace('<muscle name="extensor"', '<general name="extensor"')
    prm = "0.75 1.05 -1 200 0.5 1.6 1.5 1.3 1.2"  # MuJoCo's muscle defaults
    stateless = f'gaintype="muscle" gainprm="{prm}" biastype="muscle" biasprm="{prm}"'
    exp = _experiment(tmp_path, xml.format(stateless), {})
    run = load_run(exp)
    m, d, muscles = run.body.model, run.body.data, run.body.actuator_ids
    mujoco.mj_forward(m, d)
    s = d.ten_length[run.body.tendon_ids].copy()
    d.ctrl[muscles] = s - np.array([0.002, -0.001])  # targets: one pulls, one is slack
    mujoco.mj_forward(m, d)
    k = run.muscle.K_s_N / (run.s_max_m - run.s_min_m)
    law = np.clip(k * (d.ctrl[muscles] - s), -run.muscle.F_max_N, 0.0)
    assert law[0] < -1.0 and law[1] == 0.0
    np.testing.assert_allclose(d.actuator_force[muscles], law, rtol=1e-12)
    exp = _experiment(tmp_path, xml.format('gear="2"'), {})
    gear = r"actuator 'flexor' \(gear 2 on tendon 'flexor_tendon'\)"
    with pytest.raises(ConfigError, match=gear):
        load_run(exp)


# ------------------------------------------------------------------ the bundled models


@pytest.mark.parametrize("name", ["hexapod_tripod", "quadruped_trot", "arm"])
def test_bundled_models_keep_their_actuators_and_logs(name: str) -> None:
    """keep is the default; it is left out of the logged experiment, and the built model is
    what it was (the file as written, or the arm's added muscles)."""
    assert BodyConfig().actuators == "keep"
    exp = load_experiment(ROOT / "experiments" / f"{name}.yaml")
    assert "actuators" not in exp.model_dump_json() and "actuators" not in exp.body.model_dump()
    source, _ = run_model(exp, name)
    file_source, model = load_model(exp.model)
    if model.nu:
        assert source == file_source  # the file's own actuators: nothing rebuilt
    assert replaced_actuators(exp) is None
    run = load_run(ROOT / "experiments" / f"{name}.yaml", ["body.actuators=replace"])
    assert '"actuators":"replace"' in experiment_record(run)["json"]
    muscles = load_run(ROOT / "experiments" / f"{name}.yaml").body.muscle_names
    assert run.body.muscle_names == muscles  # replace: the same muscles, the same names
