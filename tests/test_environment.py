"""The environment section: the world musclerun.world builds, and the events of a run.

Geometry is checked by casting rays onto the built ground (``mj_ray``), physics by what
the robot feels (contact friction, the momentum a push gives, the forces of a lost leg's
muscles), provenance by rerunning a built-world log from the log alone.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader

from musclerun.config import EnvironmentConfig
from musclerun.model_file import ModelSource, load_model
from musclerun.provenance import load_run
from musclerun.record import read_log
from musclerun.simulate import simulate
from musclerun.world import PATCH_X_M, build_world, friction_is_the_models, world_info

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"


def built(env: dict, seed: int = 0) -> mujoco.MjModel:
    source, _ = load_model(ROOT / "models" / "hexapod.xml")
    return build_world(source, EnvironmentConfig.model_validate(env), seed, "test").compile("t")


def ground_z(model: mujoco.MjModel, x: float, y: float) -> float:
    """Height of the world's static geoms under (x, y), by a ray from above."""
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    geomid = np.array([-1], dtype=np.int32)
    # bodyexclude 1: skip the robot (the torso's subtree is body 1 and below)
    dist = mujoco.mj_ray(
        model, d, np.array([x, y, 1.0]), np.array([0, 0, -1.0]), None, 1, 1, geomid
    )
    assert dist >= 0, (x, y)
    return 1.0 - dist


def test_the_default_environment_leaves_the_model_as_written(tmp_path) -> None:
    run = load_run(HEXAPOD, duration_s=0.1)
    assert run.model.xml == (ROOT / "models" / "hexapod.xml").read_text()
    assert run.world is not None and not run.world.built
    assert run.world.start_height_m == pytest.approx(0.09)


def test_rough_ground_lies_within_its_amplitude_and_follows_its_seed() -> None:
    amp = 0.008
    env = {"terrain": {"kind": "rough", "amplitude_m": amp, "wavelength_m": 0.05}}
    model = built(env, seed=3)
    xs = np.linspace(PATCH_X_M[0] + 0.05, PATCH_X_M[1] - 0.05, 23)
    heights = np.array([ground_z(model, x, y) for x in xs for y in (-0.7, 0.0, 0.4)])
    assert np.all(np.abs(heights) <= amp + 1e-6)
    assert heights.max() - heights.min() > amp / 2  # not flat
    hf = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "musclerun_terrain")
    grid = model.hfield_data * model.hfield_size[0][2] + model.geom_pos[hf][2]
    assert np.abs(grid).max() == pytest.approx(amp, rel=1e-5)  # the largest bump: amp
    again = built(env, seed=3)
    other = built(env, seed=4)
    assert np.array_equal(again.hfield_data, model.hfield_data)
    assert not np.array_equal(other.hfield_data, model.hfield_data)
    # the seed of the terrain section wins over the experiment seed
    fixed = built({"terrain": {**env["terrain"], "seed": 3}}, seed=9)
    assert np.array_equal(fixed.hfield_data, model.hfield_data)


def test_rough_with_zero_amplitude_is_the_flat_world() -> None:
    source, _ = load_model(ROOT / "models" / "hexapod.xml")
    env = EnvironmentConfig.model_validate({"terrain": {"kind": "rough", "amplitude_m": 0.0}})
    assert build_world(source, env, 0, "t") is source


def test_stripes_are_raised_every_other_step_across_the_path() -> None:
    h, length = 0.015, 0.06
    model = built(
        {
            "terrain": {
                "kind": "steps",
                "step_height_m": h,
                "step_length_m": length,
                "pattern": "stripes",
            }
        }
    )
    for i in range(-5, 20):
        z = ground_z(model, (i + 0.5) * length, 0.31)
        assert z == pytest.approx(h if i % 2 else 0.0, abs=1e-6), i


def test_checkerboard_alternates_along_both_axes() -> None:
    h, length = 0.02, 0.1
    model = built({"terrain": {"kind": "steps", "step_height_m": h, "step_length_m": length}})
    for i in range(4):
        for j in range(4):
            z = ground_z(model, (i + 0.5) * length, (j + 0.5) * length)
            assert z == pytest.approx(h if (i + j) % 2 else 0.0, abs=1e-6)


@pytest.mark.parametrize("deg", [-12.0, 8.0])
def test_a_slope_rises_along_x_and_the_robot_starts_on_it(deg) -> None:
    model = built({"terrain": {"kind": "slope", "slope_deg": deg}})
    for x in (-0.8, 0.5, 1.5):
        # model.xml writes the plane's orientation to 6-7 digits
        assert ground_z(model, x, 0.2) == pytest.approx(math.tan(math.radians(deg)) * x, abs=1e-5)
    info = world_info(
        model, EnvironmentConfig.model_validate({"terrain": {"kind": "slope", "slope_deg": deg}}), 0
    )
    flat = world_info(built({}), EnvironmentConfig(), 0)
    assert info.slope_deg == deg
    # the start pose is tilted with the floor: the same clearance along the normal
    assert info.start_height_m * math.cos(math.radians(deg)) == pytest.approx(
        flat.start_height_m, abs=1e-6
    )


def test_ground_friction_is_the_contact_friction(tmp_path) -> None:
    run = load_run(HEXAPOD, ["environment.friction=0.3"], duration_s=0.5)
    simulate(run, None, log_enabled=False)
    d, m = run.body.data, run.body.model
    floor = [g for g in range(m.ngeom) if m.geom_type[g] == int(mujoco.mjtGeom.mjGEOM_PLANE)]
    assert d.ncon > 0
    for c in range(d.ncon):
        con = d.contact[c]
        if con.geom1 in floor or con.geom2 in floor:
            assert con.friction[0] == pytest.approx(0.3)  # the feet's own friction is 1.0


def _streams(path: Path) -> dict[str, dict[str, np.ndarray]]:
    log = read_log(path)
    return {t: {"time_s": s.time_s, **s.fields} for t, s in log.streams.items()}


@pytest.mark.parametrize(
    "sets",
    [
        [f"environment={json.dumps(EnvironmentConfig().model_dump(mode='json'))}"],
        ["environment.terrain={kind: slope, slope_deg: 0}"],
        ["environment.terrain={kind: rough, amplitude_m: 0}"],
        ["environment.friction=1.0"],  # the hexapod floor's own: its feet have the same
    ],
    ids=["every-default", "slope-0", "rough-0", "the-floors-friction"],
)
def test_an_environment_of_the_models_own_world_gives_the_same_run(tmp_path, sets) -> None:
    # a built world is written out by MjSpec.to_xml, which rounds floats: compiled again,
    # joint ranges move by 2e-7 rad and the robot by millimetres; none of that here
    plain = simulate(load_run(HEXAPOD, duration_s=2.0), tmp_path / "plain.mcap").log_path
    run = load_run(HEXAPOD, sets, duration_s=2.0)
    assert run.model.xml == (ROOT / "models" / "hexapod.xml").read_text()
    assert run.world is not None and not run.world.built
    same = simulate(run, tmp_path / "same.mcap").log_path
    a, b = _streams(plain), _streams(same)
    assert a.keys() == b.keys()
    for topic in a:
        assert a[topic].keys() == b[topic].keys()
        for name in a[topic]:
            np.testing.assert_array_equal(b[topic][name], a[topic][name], err_msg=topic)


def test_a_friction_the_floor_has_still_builds_where_a_foot_has_another(tmp_path) -> None:
    # feet with a higher friction than the floor's 1.0: MuJoCo would take the larger one,
    # so friction: 1.0 must give the floor priority, a world of its own
    text = (ROOT / "models" / "hexapod.xml").read_text()
    floor = '<geom name="floor" type="plane"'
    assert text.count(floor) == 1 and text.count('<geom friction="1 0.005 0.0001"') == 1
    text = text.replace('<geom friction="1 0.005 0.0001"', '<geom friction="1.5 0.005 0.0001"')
    text = text.replace(floor, floor + ' friction="1 0.005 0.0001"')
    source = ModelSource(text, {})
    env = EnvironmentConfig.model_validate({"friction": 1.0})
    assert not friction_is_the_models(source.compile("t"), 1.0)
    model = build_world(source, env, 0, "t").compile("t")
    plane = [
        g for g in range(model.ngeom) if model.geom_type[g] == int(mujoco.mjtGeom.mjGEOM_PLANE)
    ]
    assert model.geom_priority[plane[0]] == 1
    assert world_info(model, env, 0).built
    # and on the model as written, the same friction leaves the world alone
    plain, _ = load_model(ROOT / "models" / "hexapod.xml")
    assert friction_is_the_models(plain.compile("t"), 1.0)
    assert build_world(plain, env, 0, "t") is plain
    assert not friction_is_the_models(plain.compile("t"), 0.3)


def test_a_payload_adds_its_mass_to_the_torso() -> None:
    plain = built({})
    loaded = built({"payload_kg": 0.7, "payload_offset_m": [0.02, 0, 0.03]})
    assert loaded.body_mass.sum() - plain.body_mass.sum() == pytest.approx(0.7)
    b = mujoco.mj_name2id(loaded, mujoco.mjtObj.mjOBJ_BODY, "musclerun_payload")
    assert mujoco.mj_id2name(loaded, mujoco.mjtObj.mjOBJ_BODY, loaded.body_parentid[b]) == "torso"


def test_a_push_gives_the_body_its_impulse(tmp_path) -> None:
    # upwards, stronger than the weight: the body lifts off, so no friction takes part, and
    # its vertical momentum gain is the impulse less gravity's over the push
    impulse, duration = 1.5, 0.1
    sets = [
        f"environment.pushes=[{{time_s: 2.0, impulse_N_s: [0, 0, {impulse}], "
        f"duration_s: {duration}}}]"
    ]
    pushed = read_log(
        simulate(load_run(HEXAPOD, sets, duration_s=2.3), tmp_path / "p.mcap").log_path
    )
    plain = read_log(simulate(load_run(HEXAPOD, duration_s=2.3), tmp_path / "n.mcap").log_path)
    t = pushed.stream("/body").time_s
    z_p = pushed.stream("/body").fields["position"][:, 2]
    z_n = plain.stream("/body").fields["position"][:, 2]
    assert np.allclose(z_p[t < 2.0], z_n[t < 2.0])  # nothing happens before the push
    total = float(pushed.metadata["musclerun.body"]["mass_kg"])
    expected = (impulse - total * 9.81 * duration) / total
    vz = np.gradient(z_p, t)
    end = int(np.searchsorted(t, 2.0 + duration))
    assert vz[end] == pytest.approx(expected, rel=0.15), (vz[end], expected)
    assert z_p[t > 2.0].max() > z_n[t > 2.0].max() + 0.01  # it flew
    events = json.loads(pushed.metadata["musclerun.events"]["json"])
    assert events[0]["kind"] == "push" and events[0]["applied"]
    assert events[0]["duration_s"] == pytest.approx(duration)
    with (tmp_path / "p.mcap").open("rb") as f:
        logs = [m for s, c, m in make_reader(f).iter_messages(topics=["/events"])]
    assert len(logs) == 1 and logs[0].log_time == 2_000_000_000


@pytest.mark.parametrize("kind", ["amputate", "paralyse"])
def test_a_lost_leg_stops_pulling_and_an_amputated_one_touching(tmp_path, kind) -> None:
    sets = [f"environment.damage=[{{leg: L2, time_s: 1.5, kind: {kind}}}]"]
    log = read_log(simulate(load_run(HEXAPOD, sets, duration_s=3.0), tmp_path / "d.mcap").log_path)
    muscles = log.stream("/muscles")
    t = muscles.time_s
    lost = [i for i, n in enumerate(muscles.names) if n.startswith("L2_")]
    kept = [i for i, n in enumerate(muscles.names) if not n.startswith("L2_")]
    force = muscles.fields["force"]
    assert np.abs(force[t < 1.5][:, lost]).max() > 0.1
    assert np.all(force[t >= 1.5][:, lost] == 0.0)
    assert np.abs(force[t >= 1.5][:, kept]).max() > 0.1
    feet = log.stream("/contacts")
    foot = feet.names.index("L2")
    later = feet.time_s > 1.6
    if kind == "amputate":
        assert np.all(feet.fields["normal_force"][later, foot] == 0.0)
    events = json.loads(log.metadata["musclerun.events"]["json"])
    assert events[0]["muscles"] == [muscles.names[i] for i in lost]


def test_the_robot_runs_into_a_wall(tmp_path) -> None:
    sets = ["environment.obstacles=[{kind: wall, distance_m: 0.15}]"]
    log = read_log(simulate(load_run(HEXAPOD, sets, duration_s=6.0), tmp_path / "w.mcap").log_path)
    obstacles = log.stream("/obstacles")
    assert obstacles.names == ["musclerun_obstacle_0"]
    touched = obstacles.time_s[obstacles.fields["contact_force"][:, 0] > 0]
    assert touched.size and touched[0] < 5.0
    x = log.stream("/body").fields["position"][:, 0]
    assert x.max() < 0.15 + 0.05 + 0.13  # never through: the wall is 5 cm thick


def test_a_built_world_reruns_identically_and_twice_in_a_row(tmp_path) -> None:
    sets = [
        "environment.terrain={kind: rough, amplitude_m: 0.006}",
        "environment.pushes=[{time_s: 0.5, impulse_N_s: [0.1, 0, 0]}]",
        "environment.damage=[{leg: R3, time_s: 1.0}]",
        "environment.obstacles=[{kind: box, distance_m: 0.2}]",
    ]
    run = load_run(HEXAPOD, sets, duration_s=1.5)
    first = simulate(run, tmp_path / "a.mcap").log_path
    second = simulate(run, tmp_path / "b.mcap").log_path  # the events were undone
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "musclerun.cli",
            "rerun",
            str(first),
            "-o",
            str(tmp_path / "c.mcap"),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr

    def messages(path: Path) -> dict[str, list[bytes]]:
        out: dict[str, list[bytes]] = {}
        with path.open("rb") as f:
            for _s, channel, message in make_reader(f).iter_messages():
                out.setdefault(channel.topic, []).append(message.data)
        return out

    a = messages(first)
    assert "/obstacles" in a and "/events" in a
    assert messages(second) == a
    assert messages(tmp_path / "c.mcap") == a


@pytest.mark.parametrize(
    ("sets", "words"),
    [
        (["environment.terrain.kind=lava"], ["environment.terrain.kind", "rough"]),
        (
            ["environment.pushes=[{time_s: 99, impulse_N_s: [0, 1, 0]}]"],
            ["pushes.0.time_s", "duration_s"],
        ),
        (["environment.damage=[{leg: L9, time_s: 0.5}]"], ["environment.damage.0.leg", "L9", "R3"]),
        (["environment.terrain={kind: rough, amplitude_m: -0.01}"], ["amplitude_m"]),
        (["environment.obstacles=[{kind: box, distance_m: 1, size_m: [0, 1, 1]}]"], ["size_m"]),
        (["environment.friction=0"], ["environment.friction"]),
    ],
)
def test_a_bad_environment_is_one_line(tmp_path, sets, words) -> None:
    args = [
        sys.executable,
        "-m",
        "musclerun.cli",
        "simulate",
        str(HEXAPOD),
        "-o",
        str(tmp_path / "x.mcap"),
        "--duration",
        "1",
    ]
    for s in sets:
        args += ["--set", s]
    done = subprocess.run(args, capture_output=True, text=True)
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    for w in words:
        assert w in lines[0], lines[0]
    assert not (tmp_path / "x.mcap").exists()


def test_an_environment_the_model_cannot_have_is_one_line(tmp_path) -> None:
    # the single joint stands on a stand: it has a floor, but no free body to load or push
    exp = ROOT / "experiments" / "single_joint.yaml"
    for s in (
        "environment.payload_kg=0.5",
        "environment.pushes=[{time_s: 1, impulse_N_s: [1, 0, 0]}]",
    ):
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "musclerun.cli",
                "simulate",
                str(exp),
                "-o",
                str(tmp_path / "x.mcap"),
                "--set",
                s,
            ],
            capture_output=True,
            text=True,
        )
        assert done.returncode != 0 and "Traceback" not in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and "environment" in done.stderr


def test_a_payload_sits_at_its_offset_and_moves_the_centre_of_mass() -> None:
    offset = np.array([0.04, -0.01, 0.03])
    plain = built({})
    loaded = built({"payload_kg": 0.5, "payload_offset_m": offset.tolist()})
    b = mujoco.mj_name2id(loaded, mujoco.mjtObj.mjOBJ_BODY, "musclerun_payload")
    np.testing.assert_allclose(loaded.body_pos[b], offset, atol=1e-9)  # in the torso's frame
    # the robot's centre of mass moves towards the payload by m_p / M_total of its offset
    # (the torso starts unrotated, so the offset is also the world offset)
    states = []
    for model in (plain, loaded):
        d = mujoco.MjData(model)
        mujoco.mj_forward(model, d)
        states.append(d)
    com_plain, com_loaded = (np.array(d.subtree_com[1]) for d in states)
    torso = mujoco.mj_name2id(loaded, mujoco.mjtObj.mjOBJ_BODY, "torso")
    at = states[1].xpos[torso] + offset  # where the payload is
    total = float(loaded.body_subtreemass[1])
    np.testing.assert_allclose(com_loaded, com_plain + 0.5 / total * (at - com_plain), atol=1e-9)


@pytest.mark.parametrize("kind", ["wall", "box"])
def test_an_obstacle_on_a_slope_stands_on_the_slope(kind) -> None:
    deg, distance = 10.0, 0.5
    env = {
        "terrain": {"kind": "slope", "slope_deg": deg},
        "obstacles": [{"kind": kind, "distance_m": distance}],
    }
    model = built(env)
    info = world_info(model, EnvironmentConfig.model_validate(env), 0)
    (o,) = info.obstacles
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "musclerun_obstacle_0")
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    centre_x = float(d.geom_xpos[g][0])
    bottom = float(d.geom_xpos[g][2]) - float(model.geom_size[g][2])
    # the hexapod starts at x = 0 on the floor's pivot: the floor's level there is tan(deg) x
    assert o["near_face_x_m"] == pytest.approx(distance, abs=1e-9)
    assert bottom == pytest.approx(math.tan(math.radians(deg)) * centre_x, abs=1e-6)


def test_a_push_delivers_exactly_its_impulse_over_its_control_periods() -> None:
    from musclerun.events import Schedule

    impulse = np.array([0.3, -0.2, 1.2])
    for duration in (0.05, 0.1, 0.001):  # 5, 10 and (at least) one control period
        sets = [
            f"environment.pushes=[{{time_s: 0.5, impulse_N_s: {impulse.tolist()}, "
            f"duration_s: {duration}}}]"
        ]
        run = load_run(HEXAPOD, sets, duration_s=1.0)
        exp, body = run.experiment, run.body
        dt = exp.control_dt_s
        sched = Schedule.of(exp.environment, body, dt, "test")
        total = np.zeros(3)
        acting = 0
        for k in range(int(round(1.0 / dt))):
            sched.apply(k, k * dt)
            force = np.array(body.data.xfrc_applied[body.torso_id, :3])
            total += force * dt  # held over the control period
            acting += bool(np.any(force != 0.0))
        periods = max(1, round(duration / dt))
        assert acting == periods, duration
        np.testing.assert_allclose(total, impulse, rtol=1e-12)
        sched.restore()


def test_an_amputated_lower_leg_loses_its_mass_and_the_rest_is_kept() -> None:
    from musclerun.events import AMPUTATED_MASS_KG, Schedule, leg_parts

    run = load_run(HEXAPOD, ["environment.damage=[{leg: L2, time_s: 0.2}]"], duration_s=1.0)
    exp, body = run.experiment, run.body
    m = body.model
    before = np.array(m.body_mass)
    lower = leg_parts(body, "L2")["bodies"]
    assert lower and before[lower].sum() > 0.01  # the lower leg weighs something
    sched = Schedule.of(exp.environment, body, exp.control_dt_s, "test")
    sched.apply(20, 0.2)
    after = np.array(m.body_mass)
    np.testing.assert_allclose(after[lower], AMPUTATED_MASS_KG)
    kept = [b for b in range(m.nbody) if b not in lower]
    np.testing.assert_array_equal(after[kept], before[kept])
    assert before.sum() - after.sum() == pytest.approx(before[lower].sum(), abs=1e-5)
    sched.restore()
    np.testing.assert_array_equal(m.body_mass, before)
