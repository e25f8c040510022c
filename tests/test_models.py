"""Every model compiles, steps without MuJoCo warnings, and names everything."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from musclerun.body import Body
from musclerun.config import BodyConfig

MODELS = sorted((Path(__file__).resolve().parents[1] / "models").glob("*.xml"))
NAMED = [
    (mujoco.mjtObj.mjOBJ_BODY, "nbody"),
    (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    (mujoco.mjtObj.mjOBJ_TENDON, "ntendon"),
    (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"),
]


def test_there_are_models() -> None:
    names = {p.stem for p in MODELS}
    assert {"single_joint", "single_leg", "hexapod"} <= names


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_model_compiles_and_steps_without_warnings(path: Path) -> None:
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    d.ctrl[:] = 0.03  # every muscle pulls
    for _ in range(1000):
        mujoco.mj_step(m, d)
    assert int(d.warning.number.sum()) == 0
    assert np.isfinite(d.qpos).all()


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_everything_is_named(path: Path) -> None:
    m = mujoco.MjModel.from_xml_path(str(path))
    for obj, count in NAMED:
        start = 1 if obj == mujoco.mjtObj.mjOBJ_BODY else 0  # the world body
        for i in range(start, getattr(m, count)):
            assert mujoco.mj_id2name(m, obj, i), f"{path.name}: unnamed {obj.name} {i}"


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_muscles_are_pull_only_tendon_actuators(path: Path) -> None:
    """Every tendon of a bundled model is a muscle (models/arm.xml gets its actuators from
    musclerun, the others carry their own)."""
    body = Body(path, config=BodyConfig(muscles=["*"]))
    m = body.model
    for a, t in zip(body.actuator_ids, body.tendon_ids, strict=True):
        assert m.actuator_forcerange[a, 1] == 0.0 and m.actuator_forcerange[a, 0] < 0
        assert (
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TENDON, t)
            == body.muscle_names[list(body.actuator_ids).index(a)]
        )
    s_min, s_max = body.length_range()
    assert np.all(s_max - s_min > 1e-3)


def test_hexapod_structure() -> None:
    body = Body(Path(__file__).resolve().parents[1] / "models" / "hexapod.xml")
    assert body.legs == ["L1", "L2", "L3", "R1", "R2", "R3"]
    assert len(body.muscle_names) == 24
    assert body.foot_names == body.legs
    assert body.torso_name == "torso"
    assert body.body_length_m == pytest.approx(0.24)


def test_leg_angle_signs_are_mirrored() -> None:
    """Positive swing moves the foot forward (+x) and positive lift raises it, on both sides."""
    body = Body(Path(__file__).resolve().parents[1] / "models" / "hexapod.xml")
    m, d = body.model, body.data
    for leg in body.legs:
        foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot_geom")
        for joint, axis in ((f"{leg}_swing", 0), (f"{leg}_lift", 2)):
            qadr = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)]
            positions = []
            for q in (-0.3, 0.3):
                d.qpos[:] = m.qpos0
                d.qpos[qadr] = q
                mujoco.mj_kinematics(m, d)
                positions.append(d.geom_xpos[foot][axis])
            assert positions[1] > positions[0], f"{joint}: positive must move +{'xz'[axis // 2]}"
