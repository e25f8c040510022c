"""The Foxglove 3D scene in the log (musclerun.scene): /scene geometry and /tf transforms.

Decoded with the standard protobuf decoder of mcap-protobuf-support, not with our code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from musclerun.body import Body
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.record import LogWriter, StreamSpec, log_summary, read_log
from musclerun.scene import FrameTransformsEncoder, relative_poses, scene_update
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"


def _simulate(yaml: Path, out: Path, *overrides: str) -> Path:
    simulate(resolve(load_experiment(yaml, list(overrides)), yaml), out)
    return out


def _decoded(path: Path, topics: list[str]) -> dict[str, list[tuple[int, Any]]]:
    """topic -> [(log_time_ns, decoded protobuf message)], in log-time order."""
    out: dict[str, list[tuple[int, Any]]] = {t: [] for t in topics}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            out[channel.topic].append((message.log_time, decoded))
    return out


@pytest.fixture(scope="module")
def hexapod_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _simulate(HEXAPOD, tmp_path_factory.mktemp("scene") / "h.mcap", "duration_s=1")


@pytest.fixture(scope="module")
def scene(hexapod_log: Path) -> dict[str, list[tuple[int, Any]]]:
    return _decoded(hexapod_log, ["/scene", "/tf"])


def test_torso_transform_is_the_logged_body_pose(hexapod_log: Path, scene: Any) -> None:
    body = read_log(hexapod_log).stream("/body")
    body_ns = np.round(body.time_s * 1e9).astype(np.int64)
    tf = scene["/tf"]
    assert len(tf) == 50  # 1 s at the default 50 Hz
    for t, msg in tf:
        i = int(np.searchsorted(body_ns, t))
        assert body_ns[i] == t  # /tf samples coincide with /body samples (100 Hz)
        torso = msg.transforms[0]
        assert (torso.parent_frame_id, torso.child_frame_id) == ("world", "torso")
        assert torso.timestamp.seconds * 10**9 + torso.timestamp.nanos == t
        pos = [torso.translation.x, torso.translation.y, torso.translation.z]
        quat = [torso.rotation.x, torso.rotation.y, torso.rotation.z, torso.rotation.w]
        np.testing.assert_allclose(pos, body.fields["position"][i], rtol=0, atol=1e-9)
        w, x, y, z = body.fields["orientation"][i]
        np.testing.assert_allclose(quat, [x, y, z, w], rtol=0, atol=1e-9)
    assert len({t for t, _ in tf}) == len(tf)
    assert tf[-1][0] > tf[0][0]


def test_transform_chain_reproduces_the_kinematics(hexapod_log: Path, scene: Any) -> None:
    """world -> torso -> coxa -> femur from /tf equals MuJoCo's pose of the logged state."""
    log = read_log(hexapod_log)
    body_s, joints = log.stream("/body"), log.stream("/joints")
    robot = Body(ROOT / "models" / "hexapod.xml")
    m, d = robot.model, robot.data
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(m.nbody)]
    assert names[0] == "world"
    for t, msg in scene["/tf"][::7]:
        i = int(np.argmin(np.abs(body_s.time_s * 1e9 - t)))
        d.qpos[:3] = body_s.fields["position"][i]
        d.qpos[3:7] = body_s.fields["orientation"][i]
        d.qpos[robot.joint_qpos] = joints.fields["position"][i]
        mujoco.mj_kinematics(m, d)
        world: dict[str, tuple[np.ndarray, np.ndarray]] = {
            "world": (np.zeros(3), np.array([1.0, 0, 0, 0]))
        }
        assert len(msg.transforms) == m.nbody - 1
        for b, tr in enumerate(msg.transforms, start=1):
            assert tr.child_frame_id == names[b]
            assert tr.parent_frame_id == names[m.body_parentid[b]]
            ppos, pquat = world[tr.parent_frame_id]
            rel_q = np.array([tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z])
            rel_p = np.array([tr.translation.x, tr.translation.y, tr.translation.z])
            pos, quat = np.zeros(3), np.zeros(4)
            mujoco.mju_mulPose(pos, quat, ppos, pquat, rel_p, rel_q)
            world[tr.child_frame_id] = (pos, quat)
            np.testing.assert_allclose(pos, d.xpos[b], rtol=0, atol=1e-9)
            np.testing.assert_allclose(quat, d.xquat[b], rtol=0, atol=1e-9)


def test_scene_update_has_one_entity_per_body(scene: Any) -> None:
    assert len(scene["/scene"]) == 1
    t, update = scene["/scene"][0]
    assert t == 0
    model = Body(ROOT / "models" / "hexapod.xml").model
    names = ["world"] + [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, model.nbody)
    ]
    entities = {e.id: e for e in update.entities}
    assert len(update.entities) == len(entities) == model.nbody
    assert sorted(entities) == sorted(names)
    for e in update.entities:
        assert e.frame_id == e.id and e.frame_locked
        assert len(e.cubes) + len(e.spheres) + len(e.cylinders) + len(e.triangles) >= 1
    (torso,) = entities["torso"].cubes
    assert [torso.size.x, torso.size.y, torso.size.z] == pytest.approx([0.24, 0.12, 0.04])
    assert torso.color.r == pytest.approx(0.8) and torso.color.a == pytest.approx(1.0)
    (floor,) = entities["world"].cubes
    assert [floor.size.x, floor.size.y] == pytest.approx([10.0, 10.0])
    assert floor.size.z < 0.01 and floor.pose.position.z + floor.size.z / 2 == pytest.approx(0)
    coxa = entities["L1_coxa"]  # two capsules: a cylinder and two end spheres each
    assert (len(coxa.cylinders), len(coxa.spheres)) == (2, 4)
    femur = entities["L1_femur"]  # a capsule and the foot sphere
    assert (len(femur.cylinders), len(femur.spheres)) == (1, 3)
    foot = max(femur.spheres, key=lambda s: s.size.x)  # the foot, not the end caps
    assert foot.size.x == pytest.approx(0.02)
    assert [foot.pose.position.y, foot.pose.position.z] == pytest.approx([0.05, -0.07])


def test_reader_skips_the_scene_channels(hexapod_log: Path) -> None:
    log = read_log(hexapod_log)
    assert "/tf" not in log.streams and "/scene" not in log.streams
    assert {"/neurons", "/muscles", "/joints", "/legs", "/body", "/contacts"} <= set(log.streams)
    topics = log_summary(hexapod_log)["topics"]
    assert topics["/tf"] == {"messages": 50, "schema": "foxglove.FrameTransforms", "fields": {}}
    assert topics["/scene"]["schema"] == "foxglove.SceneUpdate"


def test_scene_rate_and_the_last_batch(tmp_path: Path) -> None:
    """20 Hz for 1 s: 20 samples, fewer than one batch, written when the log closes."""
    log = _simulate(HEXAPOD, tmp_path / "h.mcap", "duration_s=1", "log.scene_rate_hz=20")
    tf = _decoded(log, ["/tf"])["/tf"]
    assert [t for t, _ in tf] == [round(k * 0.05 * 1e9) for k in range(20)]


def test_no_scene_when_off_or_without_free_body(tmp_path: Path) -> None:
    off = _simulate(HEXAPOD, tmp_path / "off.mcap", "duration_s=0.2", "log.scene_rate_hz=0")
    assert not {"/tf", "/scene"} & set(log_summary(off)["topics"])
    leg_yaml = ROOT / "experiments" / "single_leg.yaml"
    leg = _simulate(leg_yaml, tmp_path / "leg.mcap", "duration_s=0.2")
    assert not {"/tf", "/scene"} & set(log_summary(leg)["topics"])


def _reference(times: list[int], tr: np.ndarray, q: np.ndarray, parents: list[str]) -> list[Any]:
    """The same messages built from protobuf objects."""
    out = []
    for k, t in enumerate(times):
        sec, ns = divmod(t, 10**9)
        out.append(
            FrameTransforms(
                transforms=[
                    FrameTransform(
                        timestamp=Timestamp(seconds=sec, nanos=ns),
                        parent_frame_id=p,
                        child_frame_id=f"child{i}",
                        translation=Vector3(x=tr[k, i, 0], y=tr[k, i, 1], z=tr[k, i, 2]),
                        rotation=Quaternion(x=q[k, i, 0], y=q[k, i, 1], z=q[k, i, 2], w=q[k, i, 3]),
                    )
                    for i, p in enumerate(parents)
                ]
            )
        )
    return out


def test_encoder_matches_protobuf_objects() -> None:
    rng = np.random.default_rng(0)
    parents = ["world", "a_rather_long_frame_name_" * 6, "x"]  # a frame name over 127 bytes
    enc = FrameTransformsEncoder(parents, [f"child{i}" for i in range(3)])
    times = [0, 1, 127, 128, 999_999_999, 10**9, 10**9 + 20_000_000, 127 * 10**9, 2**40 + 5]
    tr = rng.normal(size=(len(times), 3, 3))
    q = rng.normal(size=(len(times), 3, 4))
    tr[0] = 0.0  # zeros: written explicitly, decoded as the same message
    q[1, :, :3] = -0.0
    got = [FrameTransforms.FromString(b) for b in enc.encode(times, tr, q)]
    assert got == _reference(times, tr, q, parents)
    again = [FrameTransforms.FromString(b) for b in enc.encode(times[::-1], tr[::-1], q[::-1])]
    assert again == _reference(times[::-1], tr[::-1], q[::-1], parents)  # templates reused


def test_the_compiled_encoder_writes_the_numpy_encoders_bytes() -> None:
    from musclerun import scene

    if scene._tfencode is None:
        pytest.skip("the extension musclerun._tfencode is not built (no C compiler?)")
    rng = np.random.default_rng(2)
    parents = ["world", "a_rather_long_frame_name_" * 6, "x", ""]  # a name over 127 bytes
    children = [f"child{i}" for i in range(4)]
    times = [0, 1, 127, 128, 999_999_999, 10**9, 10**9 + 20_000_000, 127 * 10**9, 2**40 + 5]
    times += [int(t) for t in rng.integers(0, 2**63, 20)] + [2**64 - 1]
    tr = rng.normal(size=(len(times), 4, 3)) * 10.0 ** rng.integers(-300, 300, (len(times), 4, 3))
    q = rng.normal(size=(len(times), 4, 4))
    tr[0], q[1, :, :3] = 0.0, -0.0
    q[2, 0] = [np.inf, -np.inf, np.nan, 5e-324]
    c = FrameTransformsEncoder(parents, children).encode(times, tr, q)
    py = FrameTransformsEncoder(parents, children, compiled=False).encode(times, tr, q)
    assert c == py
    assert FrameTransformsEncoder(parents, children).encode([], tr[:0], q[:0]) == []


def test_the_compiled_poses_are_relative_poses_bits() -> None:
    """From world poses, the extension computes the transforms with relative_poses's
    operations: the same values to the bit over many magnitudes (NaN where relative_poses
    gives NaN: which of two NaNs an addition keeps is the compiler's choice), and the same
    messages."""
    from musclerun import scene

    if scene._tfencode is None:
        pytest.skip("the extension musclerun._tfencode is not built (no C compiler?)")
    rng = np.random.default_rng(3)
    parents = np.array([0, 1, 1, 3, 0], dtype=np.intp)  # bodies 1..5; body 0 is the world
    names = [f"b{i}" for i in range(6)]
    k = 40
    xpos = rng.normal(size=(k, 6, 3)) * 10.0 ** rng.integers(-200, 200, (k, 6, 1))
    xquat = rng.normal(size=(k, 6, 4))
    xmat = rng.normal(size=(k, 6, 9)) * 10.0 ** rng.integers(-5, 5, (k, 6, 9))
    times = [int(t) for t in rng.integers(0, 2**62, k)]
    encoders = [
        FrameTransformsEncoder([names[p] for p in parents], names[1:], compiled=compiled)
        for compiled in (True, False)
    ]
    args = (times, xpos, xquat, xmat, parents)
    assert encoders[0].encode_world(*args) == encoders[1].encode_world(*args)
    assert encoders[0].encode_world(*args) == encoders[1].encode(
        times, *relative_poses(xpos, xquat, xmat, parents)
    )
    xpos[0, 2] = [np.inf, -np.inf, np.nan]
    xquat[1, 3, :2] = [np.nan, -0.0]
    with np.errstate(invalid="ignore"):
        expected = np.concatenate(relative_poses(xpos, xquat, xmat, parents), axis=-1)
    values = np.empty((k, 5, 7))
    scene._tfencode.poses(xpos, xquat, xmat, parents, values)
    nan = np.isnan(expected)
    assert nan.any() and np.array_equal(np.isnan(values), nan)
    assert np.array_equal(values[~nan].view(np.uint64), expected[~nan].view(np.uint64))


def test_relative_poses_batched_equals_single() -> None:
    m = Body(ROOT / "models" / "hexapod.xml").model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    parents = np.asarray(m.body_parentid[1:], dtype=np.intp)
    batch = []
    for _ in range(3):
        d.qpos[:] = rng.uniform(-0.5, 0.5, m.nq)
        d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
        mujoco.mj_kinematics(m, d)
        batch.append((d.xpos.copy(), d.xquat.copy(), d.xmat.copy()))
        tr, q = relative_poses(d.xpos, d.xquat, d.xmat, parents)
        for b in range(1, m.nbody):
            neg_p, neg_q, pos, quat = np.zeros(3), np.zeros(4), np.zeros(3), np.zeros(4)
            p = parents[b - 1]
            mujoco.mju_negPose(neg_p, neg_q, d.xpos[p], d.xquat[p])
            mujoco.mju_mulPose(pos, quat, neg_p, neg_q, d.xpos[b], d.xquat[b])
            np.testing.assert_allclose(tr[b - 1], pos, atol=1e-14)
            np.testing.assert_allclose(q[b - 1], quat[[1, 2, 3, 0]], atol=1e-14)
    xpos, xquat, xmat = (np.stack(a) for a in zip(*batch, strict=True))
    tr_b, q_b = relative_poses(xpos, xquat, xmat, parents)
    tr_1, q_1 = relative_poses(xpos[2], xquat[2], xmat[2], parents)
    np.testing.assert_array_equal(tr_b[2], tr_1)
    np.testing.assert_array_equal(q_b[2], q_1)


def test_scene_update_geom_kinds() -> None:
    model = mujoco.MjModel.from_xml_string(
        """
        <mujoco>
          <asset><mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/></asset>
          <worldbody>
            <geom name="floor" type="plane" size="0 0 1"/>
            <body name="b" pos="0 0 1">
              <freejoint/>
              <geom type="mesh" mesh="tet"/>
              <geom type="cylinder" size="0.1 0.2" pos="0 0 0.5"/>
              <geom type="ellipsoid" size="0.1 0.2 0.3"/>
              <geom type="box" size="0.1 0.1 0.1" group="3"/>
              <geom type="sphere" size="0.1" rgba="1 0 0 0"/>
            </body>
          </worldbody>
        </mujoco>
        """
    )
    update = scene_update(model)
    world, body = update.entities
    assert world.id == "world" and body.id == "b"
    assert world.cubes[0].size.x == pytest.approx(20.0)  # an infinite plane
    (tri,) = body.triangles
    assert len(tri.points) == 4 and len(tri.indices) == 12
    (cyl,) = body.cylinders
    assert [cyl.size.x, cyl.size.z, cyl.pose.position.z] == pytest.approx([0.2, 0.4, 0.5])
    (ell,) = body.spheres  # the hidden box (group 3) and transparent sphere are left out
    assert [ell.size.x, ell.size.y, ell.size.z] == pytest.approx([0.2, 0.4, 0.6])
    assert not body.cubes


def test_raw_channels(tmp_path: Path) -> None:
    spec = StreamSpec("/a", "musclerun/msg/A", (("x", 1),))
    with LogWriter(tmp_path / "raw.mcap", [spec]) as w:
        first = w.add_raw_channel("/raw1", "pkg.Msg", "protobuf", b"schema", "protobuf")
        second = w.add_raw_channel(
            "/raw2", "pkg.Msg", "protobuf", b"schema", "protobuf", {"k": "v"}
        )
        with pytest.raises(ValueError, match="already registered"):
            w.add_raw_channel("/a", "pkg.Msg", "protobuf", b"schema", "protobuf")
        with pytest.raises(ValueError, match="already registered"):
            w.add_raw_channel("/raw1", "pkg.Msg", "protobuf", b"schema", "protobuf")
        with pytest.raises(ValueError, match="not a raw channel"):
            w.write_raw(first + second + 10, 0, b"")
        w.write("/a", 0, ([1.0],))
        w.write_raw(first, 5, b"\x01\x02")
        w.write_raw(second, 7, b"")
    with (tmp_path / "raw.mcap").open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        assert len(summary.schemas) == 2  # the ros2msg stream and one shared protobuf schema
        messages = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages()]
    assert ("/raw1", 5, b"\x01\x02") in messages and ("/raw2", 7, b"") in messages
    channels = {c.topic: c for c in summary.channels.values()}
    assert channels["/raw2"].metadata == {"k": "v"}
    assert list(read_log(tmp_path / "raw.mcap").streams) == ["/a"]


def test_scene_logging_does_not_change_the_run(tmp_path: Path) -> None:
    with_scene = read_log(_simulate(HEXAPOD, tmp_path / "a.mcap", "duration_s=0.5"))
    without = read_log(
        _simulate(HEXAPOD, tmp_path / "b.mcap", "duration_s=0.5", "log.scene_rate_hz=0")
    )
    for topic, stream in without.streams.items():
        for name, values in stream.fields.items():
            np.testing.assert_array_equal(with_scene.stream(topic).fields[name], values)
