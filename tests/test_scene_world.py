"""The built world (musclerun.world) in the Foxglove scene and in the video.

/scene and /tf are decoded with the standard protobuf decoder of mcap-protobuf-support;
the replay reads the logs back with musclerun's reader and poses the logged model.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import musclerun.render as render
from musclerun import readouts
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.record import read_log
from musclerun.scene import hfield_stride
from musclerun.simulate import simulate
from musclerun.world import FLOOR_GAP_M

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"
AMPLITUDE_M = 0.01
SLOPE_DEG = 20.0
WORLD = (
    f"environment.terrain={{kind: rough, amplitude_m: {AMPLITUDE_M}}}",
    "environment.obstacles=[{kind: box, distance_m: 0.3}, {kind: wall, distance_m: 0.8}]",
    "environment.payload_kg=0.5",
)
PUSHED_BOX = (
    "environment.obstacles=[{kind: box, distance_m: 0.25, size_m: [0.06, 0.4, 0.08], "
    "mass_kg: 0.05}]"
)


def _simulate(out: Path, *overrides: str) -> Path:
    simulate(resolve(load_experiment(HEXAPOD, list(overrides)), HEXAPOD), out)
    return out


def _decoded(path: Path, topics: list[str]) -> dict[str, list[tuple[int, Any, int]]]:
    """topic -> [(log_time_ns, decoded protobuf message, encoded size [bytes])]."""
    out: dict[str, list[tuple[int, Any, int]]] = {t: [] for t in topics}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            out[channel.topic].append((message.log_time, decoded, len(message.data)))
    return out


def _model(log_path: Path) -> mujoco.MjModel:
    xml = read_log(log_path).attachments["model.xml"].decode()
    return mujoco.MjModel.from_xml_string(xml)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("world")
    return {
        "world": _simulate(tmp / "world.mcap", "duration_s=0.3", *WORLD),
        "slope": _simulate(
            tmp / "slope.mcap",
            "duration_s=0.3",
            f"environment.terrain={{kind: slope, slope_deg: {SLOPE_DEG}}}",
        ),
        "steps": _simulate(
            tmp / "steps.mcap",
            "duration_s=0.2",
            "environment.terrain={kind: steps, step_height_m: 0.01}",
        ),
        "damage": _simulate(
            tmp / "damage.mcap", "duration_s=0.6", "environment.damage=[{leg: R2, time_s: 0.3}]"
        ),
        "push": _simulate(tmp / "push.mcap", "duration_s=7", PUSHED_BOX),
    }


@pytest.fixture(scope="module")
def world_scene(logs: dict[str, Path]) -> dict[str, list[tuple[int, Any, int]]]:
    return _decoded(logs["world"], ["/scene", "/tf"])


# --------------------------------------------------------------------------------------
# /scene and /tf
# --------------------------------------------------------------------------------------


def test_terrain_is_a_triangle_list_on_the_heightfield(
    logs: dict[str, Path], world_scene: Any
) -> None:
    ((t, update, size),) = world_scene["/scene"]
    assert t == 0 and size < 5_000_000
    world = next(e for e in update.entities if e.id == "world")
    (terrain,) = world.triangles
    origin = np.array([terrain.pose.position.x, terrain.pose.position.y, terrain.pose.position.z])
    points = np.array([[p.x, p.y, p.z] for p in terrain.points]) + origin  # not rotated
    indices = np.array(terrain.indices)
    assert len(indices) % 3 == 0 and indices.min() == 0 and indices.max() == len(points) - 1
    model = _model(logs["world"])
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "musclerun_terrain")
    hf = int(model.geom_dataid[g])
    base = float(model.hfield_size[hf][3])
    top = points[points[:, 2] > origin[2] - base / 2]  # the surface, not the side walls' foot
    ground = origin[2] + AMPLITUDE_M  # the floor level under the start (heights around it)
    heights = top[:, 2] - ground
    assert heights.min() >= -AMPLITUDE_M - 1e-9 and heights.max() <= AMPLITUDE_M + 1e-9
    assert heights.min() < -0.8 * AMPLITUDE_M and heights.max() > 0.8 * AMPLITUDE_M
    nrow, ncol = int(model.hfield_nrow[hf]), int(model.hfield_ncol[hf])
    k = hfield_stride(nrow, ncol)
    kept = [len(np.unique(np.r_[np.arange(0, n, k), n - 1])) for n in (nrow, ncol)]
    assert k == 2 and len(top) == kept[0] * kept[1]  # 301 x 501 samples: every other one
    # the vertices lie on MuJoCo's own surface: a ray from above meets it at their height
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    hit = np.zeros(1, dtype=np.int32)
    for p in top[np.random.default_rng(0).choice(len(top), 40, replace=False)]:
        start = p + np.array([0.0, 0.0, 0.2])
        dist = mujoco.mj_ray(model, data, start, np.array([0.0, 0.0, -1.0]), None, 1, -1, hit)
        if hit[0] == g:
            assert start[2] - dist == pytest.approx(p[2], abs=1e-9)


def test_the_floor_lies_below_the_terrain(world_scene: Any) -> None:
    ((_, update, _),) = world_scene["/scene"]
    world = next(e for e in update.entities if e.id == "world")
    (terrain,) = world.triangles
    (floor,) = [c for c in world.cubes if c.size.x == pytest.approx(10.0)]
    top = floor.pose.position.z + floor.size.z / 2
    assert top == pytest.approx(terrain.pose.position.z - FLOOR_GAP_M, abs=1e-9)


def test_obstacles_and_payload_are_in_the_scene(logs: dict[str, Path], world_scene: Any) -> None:
    ((_, update, _),) = world_scene["/scene"]
    entities = {e.id: e for e in update.entities}
    model = _model(logs["world"])
    (wall,) = [
        c for c in entities["world"].cubes if c.size.y == pytest.approx(3.0)
    ]  # the wall: a static box of the world, across the path
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "musclerun_obstacle_1")
    assert [wall.size.x, wall.size.y, wall.size.z] == pytest.approx(2 * model.geom_size[g])
    assert [wall.pose.position.x, wall.pose.position.z] == pytest.approx(model.geom_pos[g][[0, 2]])
    (box,) = entities["musclerun_obstacle_0"].cubes  # a free body: its own frame
    assert box.size.z == pytest.approx(0.03)
    (load,) = entities["musclerun_payload"].spheres
    assert load.size.x == pytest.approx(0.03)
    # the box's frame in /tf is its logged position
    obstacles = read_log(logs["world"]).stream("/obstacles")
    k = obstacles.names.index("musclerun_obstacle_0")
    for t, msg, _ in world_scene["/tf"][::5]:
        (tr,) = [x for x in msg.transforms if x.child_frame_id == "musclerun_obstacle_0"]
        assert tr.parent_frame_id == "world"
        i = int(np.argmin(np.abs(obstacles.time_s * 1e9 - t)))
        logged = obstacles.fields["position"][i, 3 * k : 3 * k + 3]
        got = [tr.translation.x, tr.translation.y, tr.translation.z]
        np.testing.assert_allclose(got, logged, atol=1e-9)


def test_tilted_floor_keeps_its_orientation(logs: dict[str, Path]) -> None:
    ((_, update, _),) = _decoded(logs["slope"], ["/scene"])["/scene"]
    (floor,) = next(e for e in update.entities if e.id == "world").cubes
    q = floor.pose.orientation
    up = np.zeros(3)
    mujoco.mju_rotVecQuat(up, np.array([0.0, 0.0, 1.0]), np.array([q.w, q.x, q.y, q.z]))
    assert math.degrees(math.acos(up[2])) == pytest.approx(SLOPE_DEG, abs=1e-4)  # XML digits
    assert up[0] < 0  # the normal leans back: uphill along +x
    model = _model(logs["slope"])
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    centre = np.array([floor.pose.position.x, floor.pose.position.y, floor.pose.position.z])
    top = centre + up * floor.size.z / 2  # the cube's top face holds the plane's origin
    np.testing.assert_allclose(top, model.geom_pos[g], atol=1e-9)


# --------------------------------------------------------------------------------------
# The video's poser (no OpenGL needed: what MuJoCo's scene would draw)
# --------------------------------------------------------------------------------------


def _poser(log_path: Path) -> tuple[Any, Any]:
    log = read_log(log_path)
    replay = render.replay(log)
    return render.Poser(render.load_body(log), replay, log.path), replay


def _drawn(poser: Any) -> tuple[set[int], set[int]]:
    """Ids of the geoms and tendons MuJoCo's abstract scene holds for the current pose."""
    model, data = poser.model, poser.data
    scene = mujoco.MjvScene(model, maxgeom=2000)
    mujoco.mjv_updateScene(
        model, data, mujoco.MjvOption(), None, mujoco.MjvCamera(), mujoco.mjtCatBit.mjCAT_ALL, scene
    )
    geoms, tendons = set(), set()
    for v in scene.geoms[: scene.ngeom]:
        if v.objtype == int(mujoco.mjtObj.mjOBJ_GEOM):
            geoms.add(int(v.objid))
        elif v.objtype == int(mujoco.mjtObj.mjOBJ_TENDON):
            tendons.add(int(v.objid))
    return geoms, tendons


def test_amputated_leg_is_hidden_from_the_event_on(logs: dict[str, Path]) -> None:
    log = read_log(logs["damage"])
    (event,) = json.loads(log.metadata["musclerun.events"]["json"])
    assert event["lower_leg"] == ["R2_femur"]
    poser, replay = _poser(logs["damage"])
    model = poser.model
    femur = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "R2_femur")
    leg_geoms = set(np.flatnonzero(np.asarray(model.geom_bodyid) == femur).tolist())
    (geoms, tendons) = poser.lost[0]
    assert set(geoms.tolist()) == leg_geoms and len(tendons) >= 2
    at = event["applied_at_s"]
    before = int(np.searchsorted(replay.time_s, at) - 1)
    after = int(np.searchsorted(replay.time_s, at))
    assert replay.time_s[before] < at <= replay.time_s[after] + 1e-9
    for i, hidden in ((before, False), (after, True), (len(replay.time_s) - 1, True), (0, False)):
        poser.pose(i)
        drawn_geoms, drawn_tendons = _drawn(poser)
        assert (not leg_geoms & drawn_geoms) == hidden
        assert (not set(tendons.tolist()) & drawn_tendons) == hidden
        assert np.all(model.geom_rgba[list(leg_geoms), 3] == 0.0) == hidden
        others = np.setdiff1d(np.arange(model.ngeom), list(leg_geoms))
        np.testing.assert_array_equal(model.geom_rgba[others, 3], poser.geom_alpha[others])


def test_moving_box_is_placed_from_its_logged_position(logs: dict[str, Path]) -> None:
    poser, replay = _poser(logs["push"])
    model, data = poser.model, poser.data
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "musclerun_obstacle_0")
    k = replay.obstacle_names.index("musclerun_obstacle_0")
    first, last = replay.obstacle_pos[0, 3 * k : 3 * k + 3], replay.obstacle_pos[-1, 3 * k :][:3]
    assert last[0] - first[0] > 0.1  # the robot pushed it
    for i in (0, len(replay.time_s) // 2, len(replay.time_s) - 1):
        poser.pose(i)
        np.testing.assert_allclose(
            data.geom_xpos[g], replay.obstacle_pos[i, 3 * k : 3 * k + 3], atol=1e-12
        )
    b = int(model.geom_bodyid[g])  # the orientation is not logged: the initial one
    adr = int(model.jnt_qposadr[model.body_jntadr[b]])
    np.testing.assert_array_equal(data.qpos[adr + 3 : adr + 7], model.qpos0[adr + 3 : adr + 7])
    # the camera frames the robot, not the box it leaves behind or pushes
    assert g not in readouts.robot_geoms(model, poser.body.root_id)


def test_visible_floor_on_a_slope(logs: dict[str, Path]) -> None:
    """The tilted floor is seen in every corner of the frame, farther uphill than a level
    floor would be: the far clipping plane reaches it."""
    poser, replay = _poser(logs["slope"])
    framing = render.framing(poser, np.arange(0, len(replay.time_s), 10))
    ((point, normal),) = framing.floors
    assert math.degrees(math.acos(normal[2])) == pytest.approx(SLOPE_DEG, abs=1e-4)
    cam = render.camera(poser.model, poser.data, None, Path("x"), framing)
    far = render.visible_floor_m(framing, cam, float(poser.model.vis.global_.fovy), 4 / 3)
    flat = render.Framing(
        framing.torso, framing.centre_m, framing.radius_m, framing.lookat_m,
        ((point, np.array([0.0, 0.0, 1.0])),),
    )  # fmt: skip
    flat_far = render.visible_floor_m(flat, cam, float(poser.model.vis.global_.fovy), 4 / 3)
    assert far is not None and flat_far is not None
    assert far > 1.2 * flat_far  # uphill ahead of the camera: farther than a level floor


# --------------------------------------------------------------------------------------
# The video
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def gl_backend() -> str:
    try:
        return render.ensure_gl_backend()
    except render.GLBackendError as err:
        pytest.skip(f"no offscreen OpenGL: {err}")


def test_render_on_a_slope_has_no_clipped_floor(
    logs: dict[str, Path], gl_backend: str, tmp_path: Path
) -> None:
    import imageio.v3 as iio

    res = render_slope = render.render_log(
        logs["slope"], tmp_path / "slope.mp4", fps=10, size=(160, 120), end_s=0.2
    )
    frames = np.asarray(iio.imread(render_slope.path, index=None, plugin="FFMPEG"))
    assert len(frames) == res.frames == 3
    h = frames.shape[1]
    top = frames[:, : h // 4].astype(int).sum(axis=-1)
    # no black background: neither a far floor cut off by the clipping plane nor the
    # horizon seen downhill (a camera 35 degrees down saw it over a 20 degree slope)
    assert np.mean(top < 60) < 0.001
