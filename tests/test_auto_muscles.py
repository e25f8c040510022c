"""Muscles from joints (`body.auto_muscles`): an antagonistic pair of pull-only muscles on
fixed tendons for each matched hinge or slide joint, built in the run's one MjSpec.

The models are written here: a pendulum (one hinge with a range, in gravity, no tendons
and no actuators), a leg of five hinges with a motor on each joint, and bodies with a ball,
a free joint and a slide without a range for the errors.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from musclerun import render
from musclerun.analysis import analyze_log
from musclerun.assemble import run_model
from musclerun.config import BodyConfig, load_experiment
from musclerun.provenance import load_run
from musclerun.record import read_log
from musclerun.simulate import simulate

PENDULUM = """<mujoco model="pendulum">
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.01"/>
    <body name="arm" pos="0 0 1">
      <joint name="elbow" type="hinge" axis="0 1 0" range="-60 60" damping="0.01"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0.5 0 0" size="0.02" mass="0.2"/>
    </body>
  </worldbody>
</mujoco>
"""

LEG_JOINTS = ("leg_hip", "leg_knee", "leg_ankle", "leg_foot", "leg_toe")


def leg_xml() -> str:
    """Five hinges in a chain, each link 0.2 m, a motor on every joint, one spatial tendon
    (``spare``) without an actuator."""
    open_bodies = ""
    for k, joint in enumerate(LEG_JOINTS):
        pos = "0 0 1" if k == 0 else "0.2 0 0"
        open_bodies += (
            f'<body name="link{k}" pos="{pos}"><joint name="{joint}" axis="0 1 0" '
            f'range="-45 45"/><geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" '
            f'mass="0.1"/><site name="s{k}" pos="0.1 0 0.03"/>'
        )
    motors = "".join(f'<motor name="{j}_motor" joint="{j}" gear="1"/>' for j in LEG_JOINTS)
    return (
        '<mujoco model="leg"><worldbody>'
        + open_bodies
        + "</body>" * len(LEG_JOINTS)
        + '</worldbody><tendon><spatial name="spare"><site site="s0"/><site site="s1"/>'
        + f"</spatial></tendon><actuator>{motors}</actuator></mujoco>"
    )


NEURON = {"tau_x_s": 0.05, "tau_b_s": 0.5, "a": 10.0, "w_s": 1.0, "w_y": 0.05, "y_b": 0.5}


def write_experiment(folder: Path, xml: str, body: dict, **extra: object) -> Path:
    (folder / "model.xml").write_text(xml)
    data = {
        "name": "auto",
        "model": "model.xml",
        "duration_s": 5.0,
        "body": body,
        "neuron": NEURON,
        "muscle": {"K_s_N": 100.0, "F_max_N": 50.0},
        "coupling": {"alpha": 0.0},
        **extra,
    }
    path = folder / "auto.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def built(folder: Path, xml: str, body: dict) -> mujoco.MjModel:
    exp = load_experiment(write_experiment(folder, xml, body))
    return run_model(exp, "auto.yaml")[1]


def fixed_tendon(model: mujoco.MjModel, name: str) -> tuple[str, float]:
    """(joint, coefficient) of a one-joint fixed tendon."""
    t = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, name)
    assert t >= 0, name
    adr = model.tendon_adr[t]
    assert model.tendon_num[t] == 1 and model.wrap_type[adr] == mujoco.mjtWrap.mjWRAP_JOINT
    joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.wrap_objid[adr])
    return joint, float(model.wrap_prm[adr])


def test_the_pair_has_the_contract_names_and_coefficients(tmp_path: Path) -> None:
    model = built(tmp_path, PENDULUM, {"auto_muscles": {"joints": ["elb*"], "moment_arm_m": 0.03}})
    assert fixed_tendon(model, "elbow_flex") == ("elbow", pytest.approx(-0.03))
    assert fixed_tendon(model, "elbow_ext") == ("elbow", pytest.approx(0.03))
    actuated = {int(model.actuator_trnid[a, 0]) for a in range(model.nu)}
    assert actuated == {0, 1}  # each tendon has musclerun's pull-only actuator
    np.testing.assert_array_equal(model.actuator_forcerange[:, 1], 0.0)
    # auto: a tenth of the reach of the rod (0.5 m long, 0.02 m radius) from the hinge
    model = built(tmp_path, PENDULUM, {"auto_muscles": {"joints": ["elbow"]}})
    assert fixed_tendon(model, "elbow_ext")[1] == pytest.approx(0.052)


@pytest.mark.parametrize(("muscle", "direction"), [("elbow_flex", 1.0), ("elbow_ext", -1.0)])
def test_pulling_flex_turns_the_joint_positive_and_ext_negative(
    tmp_path: Path, muscle: str, direction: float
) -> None:
    model = built(tmp_path, PENDULUM, {"auto_muscles": {"joints": ["elbow"]}})
    model.opt.gravity[:] = 0
    data = mujoco.MjData(model)
    data.ctrl[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, muscle)] = -1.0  # a pull
    for _ in range(100):
        mujoco.mj_step(model, data)
    assert (data.actuator_force <= 0).all()  # pull-only
    assert direction * data.qpos[0] > 0.01


@pytest.fixture(scope="module")
def pendulum_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("pendulum")
    path = write_experiment(folder, PENDULUM, {"auto_muscles": {"joints": ["elbow"]}})
    simulate(load_run(path), folder / "auto.mcap")
    return folder / "auto.mcap"


def test_the_joint_moves_under_its_neurons_in_anti_phase(pendulum_log: Path) -> None:
    log = read_log(pendulum_log)
    assert list(log.stream("/neurons").names) == ["elbow_flex", "elbow_ext"]
    q = log.stream("/joints").fields["position"][:, 0]
    late = slice(len(q) // 3, None)
    assert np.degrees(np.ptp(q[late])) > 30  # measured: about 107 degrees
    assert log.stream("/muscles").fields["force"].min() < -1.0
    metrics = analyze_log(pendulum_log, figures=False, write=False).metrics
    assert metrics["antagonist_pairs"] == [["elbow_flex", "elbow_ext"]]
    lag = metrics["antagonist_lag_deg"]["elbow_flex/elbow_ext"]
    assert abs(abs(lag) - 180.0) < 20.0  # measured: 179.8


def test_the_log_carries_the_tendons_and_reruns_identically(
    pendulum_log: Path, tmp_path: Path
) -> None:
    again = tmp_path / "again.mcap"
    proc = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", "rerun", str(pendulum_log), "-o", str(again)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    first, rerun = read_log(pendulum_log), read_log(again)
    xml = first.attachments["model.xml"].decode()
    assert '<fixed name="elbow_flex"' in xml and '<fixed name="elbow_ext"' in xml
    assert rerun.attachments["model.xml"] == first.attachments["model.xml"]
    for topic in ("/neurons", "/muscles", "/joints"):
        for name, values in first.stream(topic).fields.items():
            np.testing.assert_array_equal(rerun.stream(topic).fields[name], values)


def test_a_leg_with_motors_gets_a_pair_per_joint_in_joint_order(tmp_path: Path) -> None:
    body = {"auto_muscles": {"joints": ["leg_*"]}}
    run = load_run(write_experiment(tmp_path, leg_xml(), body))
    expected = [f"{j}_{role}" for j in LEG_JOINTS for role in ("flex", "ext")]
    assert run.body.muscle_names == expected  # the motors drive no tendon: not muscles
    model = run.body.model
    arms = [fixed_tendon(model, f"{j}_ext")[1] for j in LEG_JOINTS]
    assert arms == sorted(arms, reverse=True)  # a tenth of the chain below each joint
    assert arms[0] == pytest.approx(0.1 * 1.02) and arms[-1] == pytest.approx(0.1 * 0.22)
    np.testing.assert_array_less(0, run.s_max_m - run.s_min_m)
    # after body.muscles: the named tendons first, then the pairs
    body = {"muscles": ["spare"], "auto_muscles": {"joints": ["leg_hip", "leg_toe"]}}
    run = load_run(write_experiment(tmp_path, leg_xml(), body))
    assert run.body.muscle_names == ["spare", "leg_hip_flex", "leg_hip_ext"] + [
        "leg_toe_flex",
        "leg_toe_ext",
    ]


def test_motors_replaced_by_auto_muscles_move_the_leg(tmp_path: Path) -> None:
    """A body with joint motors and no muscle tendons (Gymnasium's ant): `actuators:
    replace` removes the motors and the joints' auto muscles drive it; the motors are gone
    from the logged model and the leg moves under its neurons."""
    body = {"actuators": "replace", "auto_muscles": {"joints": ["leg_hip", "leg_knee"]}}
    path = write_experiment(tmp_path, leg_xml(), body, duration_s=4.0)
    run = load_run(path)
    model = run.body.model
    assert run.body.muscle_names == ["leg_hip_flex", "leg_hip_ext", "leg_knee_flex", "leg_knee_ext"]
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(model.nu)]
    assert not any(n.endswith("_motor") for n in names) and model.nu == 4
    simulate(run, tmp_path / "leg.mcap")
    q = read_log(tmp_path / "leg.mcap").stream("/joints").fields["position"]
    assert np.degrees(np.ptp(q[len(q) // 3 :, :2], axis=0)).min() > 5.0


def test_an_experiment_without_the_key_is_written_as_before() -> None:
    """Logs and run ids of experiments without ``auto_muscles`` do not change."""
    assert "auto_muscles" not in BodyConfig().model_dump()
    assert "auto_muscles" not in BodyConfig().model_dump_json()
    given = BodyConfig.model_validate({"auto_muscles": {"joints": ["a"]}})
    assert given.model_dump()["auto_muscles"] == {"joints": ["a"], "moment_arm_m": "auto"}


ODD_JOINTS = """<mujoco model="odd"><worldbody>
  <body name="torso" pos="0 0 1"><freejoint name="root"/><geom size="0.1"/>
    <body name="head" pos="0 0 0.2"><joint name="neck" type="ball"/><geom size="0.05"/></body>
    <body name="tail" pos="-0.2 0 0"><joint name="tail_slide" type="slide" axis="1 0 0"/>
      <geom size="0.03"/></body>
    <body name="arm" pos="0.2 0 0"><joint name="shoulder" axis="0 1 0"/><geom size="0.03"/>
    </body>
  </body></worldbody></mujoco>
"""

BAD = {
    "no match": (
        {"joints": ["knee*"]},
        ["body.auto_muscles.joints", "no joint matches 'knee*'", "shoulder"],
    ),
    "ball": ({"joints": ["neck"]}, ["body.auto_muscles.joints", "ball joint 'neck'"]),
    "free": ({"joints": ["*"]}, ["body.auto_muscles.joints", "free joint 'root'"]),
    "slide without range": (
        {"joints": ["tail_slide"]},
        ["body.auto_muscles.joints", "slide joint 'tail_slide' has no range"],
    ),
    "zero arm": (
        {"joints": ["shoulder"], "moment_arm_m": 0},
        ["body.auto_muscles.moment_arm_m", "a number > 0 or 'auto'"],
    ),
    "negative arm": (
        {"joints": ["shoulder"], "moment_arm_m": -0.1},
        ["body.auto_muscles.moment_arm_m", "a number > 0 or 'auto'"],
    ),
    "no joints": ({"joints": []}, ["body.auto_muscles.joints"]),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_line_naming_the_field(tmp_path: Path, case: str) -> None:
    auto, needles = BAD[case]
    path = write_experiment(tmp_path, ODD_JOINTS, {"auto_muscles": auto})
    proc = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", "validate", str(path)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"error: {path}: "), lines[0]
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_a_hinge_without_a_range_is_swept_over_a_full_turn(tmp_path: Path) -> None:
    path = write_experiment(tmp_path, ODD_JOINTS, {"auto_muscles": {"joints": ["shoulder"]}})
    run = load_run(path)
    r = fixed_tendon(run.body.model, "shoulder_ext")[1]
    np.testing.assert_allclose(run.s_max_m - run.s_min_m, 2 * np.pi * r)


def test_render_draws_the_fixed_tendon_muscles_at_their_joint(
    pendulum_log: Path, tmp_path: Path
) -> None:
    """The pendulum and floor are grey: red pixels are the pulling muscles' balls."""
    import imageio.v3 as iio

    try:
        render.ensure_gl_backend()
    except render.GLBackendError as err:
        pytest.skip(f"no offscreen OpenGL: {err}")
    out = render.render_log(pendulum_log, tmp_path / "p.mp4", start_s=2.0, end_s=3.0, fps=10)
    frames = np.asarray(iio.imread(out.path, index=None, plugin="FFMPEG")).astype(int)
    red = (frames[..., 0] > 150) & (frames[..., 1] < 90) & (frames[..., 2] < 90)
    red[:, -80:, :200] = False  # the colour key in the bottom-left corner
    assert red.sum(axis=(1, 2)).max() > 20
