"""The log layout is described once (musclerun.streams), and the body's readouts invert.

- the README's log-format table lists exactly the topics and fields of ``streams.TOPICS``;
- a body's log holds the topics of the parts it has, under the body's element names;
- ``Body.set_pose`` is the inverse of the pose readouts, also for a torso that is not the
  free joint's body (render poses a model from its log through it).
"""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from musclerun.body import Body
from musclerun.config import BodyConfig
from musclerun.provenance import body_of, load_run
from musclerun.record import read_log
from musclerun.simulate import simulate
from musclerun.streams import TOPICS, stream_specs

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_log_table_is_the_layout() -> None:
    text = (ROOT / "README.md").read_text()
    rows = {}
    for line in text.splitlines():
        m = re.match(r"\| `(/[a-z]+)` \| (.*?) \|", line)
        if m and m.group(1) not in ("/scene", "/tf", "/events"):  # protobuf channels
            rows[m.group(1)] = re.findall(r"`([a-z_]+)`", m.group(2))
    assert list(rows) == [t.topic for t in TOPICS]
    for t in TOPICS:
        assert rows[t.topic] == [f for f, _, _ in t.fields], t.topic


@pytest.mark.parametrize(
    ("experiment", "topics"),
    [
        ("hexapod_tripod", ["/neurons", "/muscles", "/joints", "/legs", "/body", "/contacts"]),
        ("single_leg", ["/neurons", "/muscles", "/joints", "/legs", "/contacts"]),
        ("arm", ["/neurons", "/muscles", "/joints"]),
    ],
)
def test_a_log_holds_the_topics_of_the_body_s_parts(tmp_path, experiment, topics) -> None:
    run = load_run(ROOT / "experiments" / f"{experiment}.yaml", duration_s=0.2)
    assert [s.topic for s in stream_specs(run.body)] == topics
    log = read_log(simulate(run, tmp_path / "x.mcap").log_path)
    assert list(log.streams) == topics
    body = run.body
    joints = log.stream("/joints")
    assert joints.names == body.joint_names
    assert np.ptp(joints.fields["position"], axis=0).max() > 0  # the joints moved


FRAMED = """
<mujoco>
  <worldbody>
    <body name="root" pos="0 0 0.3">
      <freejoint/>
      <geom type="box" size="0.1 0.05 0.02" mass="1"/>
      <site name="a" pos="0.05 0 0"/>
      <body name="chest" pos="0.08 0.02 0.03" euler="10 -20 35">
        <joint name="tilt" type="hinge" axis="0 1 0"/>
        <geom type="capsule" size="0.01" fromto="0 0 0 0.1 0 0" mass="0.2"/>
        <site name="b" pos="0.1 0 0"/>
      </body>
    </body>
  </worldbody>
  <tendon><spatial name="m"><site site="a"/><site site="b"/></spatial></tendon>
  <actuator><general name="m" tendon="m"/></actuator>
</mujoco>
"""


@pytest.mark.parametrize("torso", [None, "chest"])
def test_set_pose_inverts_the_pose_readouts(tmp_path, torso) -> None:
    path = tmp_path / "framed.xml"
    path.write_text(FRAMED)
    config = BodyConfig(torso=torso) if torso else None
    original = Body(path, config=config)
    m, d = original.model, original.data
    rng = np.random.default_rng(3)
    d.qpos[:3] = rng.normal(size=3)
    quat = rng.normal(size=4)
    d.qpos[3:7] = quat / np.linalg.norm(quat)
    d.qpos[7] = 0.7
    mujoco.mj_kinematics(m, d)
    pose = (original.joint_positions(), original.torso_position(), original.torso_quat())
    assert original.torso_name == (torso or "root")

    copy = Body(path, original.source, config)
    copy.set_pose(*(np.array(p) for p in pose))
    mujoco.mj_kinematics(copy.model, copy.data)
    np.testing.assert_allclose(copy.data.xpos, d.xpos, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(copy.data.xquat * d.xquat, axis=1)), 1.0, atol=1e-12)


def test_the_log_s_body_poses_the_logged_model(tmp_path) -> None:
    run = load_run(ROOT / "experiments" / "hexapod_tripod.yaml", duration_s=0.5)
    log = read_log(simulate(run, tmp_path / "x.mcap").log_path)
    body = body_of(log.path, log.metadata, log.attachments)
    assert body.muscle_names == run.body.muscle_names and body.legs == run.body.legs
    i = -1
    body.set_pose(
        log.stream("/joints").fields["position"][i],
        log.stream("/body").fields["position"][i],
        log.stream("/body").fields["orientation"][i],
    )
    mujoco.mj_kinematics(body.model, body.data)
    np.testing.assert_allclose(body.protraction(), log.stream("/legs").fields["protraction"][i])
    np.testing.assert_allclose(body.lift(), log.stream("/legs").fields["lift"][i])


def test_samples_are_the_same_whatever_the_flush_interval(tmp_path) -> None:
    """The sampler hands its rows to the writer in blocks, one per flush interval; the logged
    values do not depend on where the blocks end, and a chunk ends every interval."""
    from mcap.reader import make_reader

    logs = []
    for interval in (1.0, 0.37):
        run = load_run(
            ROOT / "experiments" / "hexapod_tripod.yaml",
            ["log.rate_hz=50", f"log.flush_interval_s={interval}"],
            duration_s=2.0,
        )
        path = simulate(run, tmp_path / f"f{interval}.mcap").log_path
        logs.append(read_log(path))
    for topic in logs[0].streams:
        a, b = logs[0].stream(topic), logs[1].stream(topic)
        assert len(a) == 100
        assert np.array_equal(a.time_s, b.time_s)
        for name in a.fields:
            assert np.array_equal(a.fields[name], b.fields[name]), (topic, name)
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) == 6  # 0.37 s of 2 s: five full intervals and the rest
    for i, c in enumerate(chunks):
        assert i * 0.37e9 - 1 <= c.message_start_time <= c.message_end_time < (i + 1) * 0.37e9
