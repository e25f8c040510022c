"""The world around the robot: terrain, ground friction, payload and obstacles, built with
``mujoco.MjSpec`` from an experiment's ``environment:`` section.

:func:`edit_world` builds the environment into the ``mujoco.MjSpec`` of the model a run
would simulate (:func:`musclerun.assemble.run_model`: the same spec gets the muscle
actuators first), and :func:`compile_world` writes it out once with ``spec.to_xml()``: that
text is what the run compiles and what its log carries as ``model.xml``, so a rerun
simulates exactly the same world (:func:`build_world` does both for a
:class:`~musclerun.model_file.ModelSource`). An environment that leaves the model's world as it is
(:func:`keeps_the_models_world`) leaves the model unchanged, so that it gives the same run
as no environment section, bit for bit (``to_xml`` rounds floats to 6 digits: a round trip
alone moves joint ranges by up to 2e-7 rad, and a walking robot by millimetres after some
seconds): every key at its default, a slope of 0 deg, rough ground of no amplitude, steps
of no height, and a friction every floor already has where nothing that touches the floor
has other contact parameters (:func:`friction_is_the_models`).

- The *floor* is the model's plane geoms of the world body (the highest one carries the
  robot). A slope, a heightfield or a friction needs one; an error says so otherwise.
- ``terrain.kind: rough``: a heightfield patch ``PATCH_X_M`` x ``PATCH_Y_M`` around the
  start, grid spacing ``min(wavelength_m / 4, MAX_SPACING_M)``; heights are Gaussian
  white noise low-pass filtered (a Gaussian kernel of standard deviation
  ``wavelength_m / 4``, by FFT) and scaled so that the largest |height| is exactly
  ``amplitude_m``: heights lie within +-amplitude_m of the floor level; the floor plane
  moves down to ``FLOOR_GAP_M`` below the patch's lowest level (so that the two surfaces
  never coincide: coplanar faces flicker in every viewer). ``amplitude_m: 0`` is flat.
- ``steps``: the same patch, raised blocks of ``step_height_m`` in a checkerboard of
  ``step_length_m`` squares (or stripes across the path, ``pattern: stripes``); the grid
  spacing is ``step_length_m / STEP_CELLS``, so a block edge is a ramp one cell wide.
- ``slope``: the floor plane is tilted about the y axis through the start (uphill along +x
  for positive ``slope_deg``), and the robot's start pose is tilted with it.
- ``friction``: the sliding friction of the floor and the terrain, with ``priority = 1``
  so that it is the contact's friction whatever the feet's (MuJoCo otherwise takes the
  larger of the two).
- ``payload_kg``: a body welded to the torso at ``payload_offset_m`` (a small sphere that
  touches nothing).
- ``obstacles``: a wall (a fixed box across the path) or a box (a free body) whose near
  face is ``distance_m`` ahead of the torso's start, resting on the floor level.

Names the built model gives its parts: ``musclerun_terrain`` (hfield and geom),
``musclerun_payload``, ``musclerun_obstacle_<i>`` (geom; a box's body too).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import mujoco
import numpy as np

from musclerun import readouts
from musclerun.config import EnvironmentConfig, ObstacleConfig, TerrainConfig
from musclerun.errors import ConfigError
from musclerun.model_file import ModelSource

PATCH_X_M = (-1.0, 4.0)  # terrain patch along x, relative to the start [m]
PATCH_Y_M = (-1.5, 1.5)
MAX_SPACING_M = 0.01
STEP_CELLS = 8
BASE_M = 0.05  # thickness of the heightfield below its lowest point [m]
FLOOR_GAP_M = 0.001  # the floor beyond a terrain patch lies this far below its lowest level
WALL_SIZE_M = (0.05, 3.0, 0.2)
BOX_SIZE_M = (0.05, 0.3, 0.03)
PAYLOAD_RADIUS_M = 0.015
TERRAIN = "musclerun_terrain"
PAYLOAD = "musclerun_payload"


def obstacle_name(i: int) -> str:
    return f"musclerun_obstacle_{i}"


@dataclass
class WorldInfo:
    """What was built, for the log's ``musclerun.environment`` record and the analysis.

    Attributes:
        built: False when the environment is the model's own world.
        terrain: kind, the resolved seed, the patch, spacing and grid size.
        ground_z_m: the floor level under the start (heights are relative to it).
        slope_deg: the floor's incline along x (0 unless a slope).
        start_height_m: the torso's start height above the floor level [m].
        obstacles: name, kind, near-face x [m], size [m] and mass [kg] of each.
    """

    built: bool = False
    terrain: dict[str, Any] = field(default_factory=dict)
    ground_z_m: float = 0.0
    slope_deg: float = 0.0
    start_height_m: float | None = None
    obstacles: list[dict[str, Any]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def rough_heights(
    nrow: int, ncol: int, spacing_m: float, t: TerrainConfig, seed: int
) -> np.ndarray:
    """Smoothed noise on an (nrow, ncol) grid, scaled to max |h| = amplitude_m [m]."""
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((nrow, ncol))
    sigma = t.wavelength_m / 4.0 / spacing_m  # in cells
    ky = np.fft.fftfreq(nrow)[:, None]
    kx = np.fft.rfftfreq(ncol)[None, :]
    kernel = np.exp(-2.0 * (math.pi * sigma) ** 2 * (kx**2 + ky**2))
    smooth = np.fft.irfft2(np.fft.rfft2(noise) * kernel, s=(nrow, ncol))
    smooth -= smooth.mean()
    top = float(np.abs(smooth).max())
    return smooth * (t.amplitude_m / top) if top > 0 else smooth * 0.0


def step_heights(
    nrow: int, ncol: int, spacing_m: float, t: TerrainConfig, x0: float, y0: float
) -> np.ndarray:
    """Raised blocks: step_height_m where the block index is odd (checkerboard or stripes)."""
    x = x0 + (np.arange(ncol) + 0.5) * spacing_m
    y = y0 + (np.arange(nrow) + 0.5) * spacing_m
    ix = np.floor(x / t.step_length_m).astype(int)[None, :]
    iy = np.floor(y / t.step_length_m).astype(int)[:, None]
    raised = (ix % 2 == 1) if t.pattern == "stripes" else ((ix + iy) % 2 == 1)
    return np.broadcast_to(np.where(raised, t.step_height_m, 0.0), (nrow, ncol)).copy()


def _floor_geoms(spec: mujoco.MjSpec) -> list[Any]:
    return [g for g in spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE]


def _free_root(spec: mujoco.MjSpec) -> Any:
    """The body with the free joint (the robot's root), or None."""
    for body in spec.worldbody.bodies:
        if any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in body.joints):
            return body
    return None


def _torso(spec: mujoco.MjSpec, name: str | None) -> Any:
    if name is None:
        return _free_root(spec)
    body = spec.body(name)
    return body


def _quat_y(angle_rad: float) -> np.ndarray:
    return np.array([math.cos(angle_rad / 2), 0.0, math.sin(angle_rad / 2), 0.0])


def build_world(
    source: ModelSource,
    env: EnvironmentConfig,
    seed: int,
    label: str,
    torso: str | None = None,
) -> ModelSource:
    """The model with the environment built in (see the module docstring); ``source``
    itself when the environment leaves its world as it is (:func:`keeps_the_models_world`).

    A run builds its world in the one spec that also adds its muscle actuators
    (:func:`musclerun.assemble.run_model`); this is the same for a model on its own.

    Args:
        source: the model as the run would simulate it.
        env: the experiment's ``environment`` section.
        seed: the experiment seed (the default terrain seed).
        label: how errors name the experiment (``<file>``).
        torso: the ``body.torso`` name (default: the free joint's body).

    Raises:
        ConfigError: the environment needs a floor or a torso the model lacks, or the built
            world does not compile.
    """
    if not needs_building(env) or keeps_the_models_world(source.compile(label), env):
        return source
    spec = mujoco.MjSpec.from_string(source.xml, assets=source.assets or None)
    edit_world(spec, env, seed, label, torso)
    return compile_world(spec, source.assets, label)[0]


def keeps_the_models_world(model: mujoco.MjModel, env: EnvironmentConfig) -> bool:
    """Whether the environment leaves the compiled ``model``'s world as it is: nothing to
    build, or a ground friction every floor already has (:func:`friction_is_the_models`)."""
    if not needs_building(env):
        return True
    return _friction_only(env) and friction_is_the_models(model, env.friction)


def edit_world(
    spec: mujoco.MjSpec,
    env: EnvironmentConfig,
    seed: int,
    label: str,
    torso: str | None = None,
) -> None:
    """Build the environment into ``spec`` (edited in place; see the module docstring).

    Args as :func:`build_world`. Raises ConfigError when the environment needs a floor or
    a torso the model lacks.
    """
    terrain = env.terrain
    kind = effective_terrain(terrain)
    floors = _floor_geoms(spec)
    root = _free_root(spec)
    body = _torso(spec, torso)
    needs_floor = kind != "flat" or env.friction is not None or env.obstacles
    if needs_floor and not floors:
        raise ConfigError(
            f"{label}: environment: the model has no floor (a plane geom of the world body) "
            "for terrain, friction or obstacles"
        )
    if (env.payload_kg > 0 or env.obstacles or kind == "slope") and (root is None or body is None):
        raise ConfigError(
            f"{label}: environment: payload, obstacles and slopes need a free-moving robot "
            "(a body with a free joint)"
        )
    floor = max(floors, key=lambda g: float(g.pos[2])) if floors else None
    ground = float(floor.pos[2]) if floor is not None else 0.0
    start = np.array(root.pos, dtype=float) if root is not None else np.zeros(3)

    if kind == "slope":
        angle = math.radians(terrain.slope_deg)
        q = _quat_y(-angle)  # the plane's normal tilts towards -x: uphill along +x
        pivot = np.array([start[0], start[1], ground])
        for g in floors:  # the tilted floor passes through the point under the start
            g.quat = q
            g.pos = pivot.tolist()
        rel = start - pivot
        rot = np.empty(3)
        mujoco.mju_rotVecQuat(rot, rel, q)
        root.pos = pivot + rot
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, q, np.array(root.quat, dtype=float))
        root.quat = quat
    elif kind in ("rough", "steps"):
        spacing = (
            min(terrain.wavelength_m / 4.0, MAX_SPACING_M)
            if kind == "rough"
            else terrain.step_length_m / STEP_CELLS
        )
        x0, x1 = start[0] + PATCH_X_M[0], start[0] + PATCH_X_M[1]
        y0, y1 = start[1] + PATCH_Y_M[0], start[1] + PATCH_Y_M[1]
        ncol = int(round((x1 - x0) / spacing)) + 1
        nrow = int(round((y1 - y0) / spacing)) + 1
        terrain_seed = terrain.seed if terrain.seed is not None else seed
        if kind == "rough":
            h = rough_heights(nrow, ncol, spacing, terrain, terrain_seed)
            low, high = -terrain.amplitude_m, terrain.amplitude_m
        else:
            h = step_heights(nrow, ncol, spacing, terrain, x0 - start[0], y0 - start[1])
            low, high = 0.0, terrain.step_height_m
        span = high - low
        hf = spec.add_hfield()
        hf.name = TERRAIN
        hf.size = [(x1 - x0) / 2, (y1 - y0) / 2, span, BASE_M]
        hf.nrow, hf.ncol = nrow, ncol
        hf.userdata = ((h - low) / span).ravel().tolist()
        geom = spec.worldbody.add_geom()
        geom.name = TERRAIN
        geom.type = mujoco.mjtGeom.mjGEOM_HFIELD
        geom.hfieldname = TERRAIN
        geom.pos = [(x0 + x1) / 2, (y0 + y1) / 2, ground + low]
        if floor is not None:
            geom.material = floor.material
            geom.rgba = floor.rgba
        for g in floors:  # the floor continues just below the patch's lowest level
            g.pos = [g.pos[0], g.pos[1], ground + low - FLOOR_GAP_M]
        floors = [*floors, geom]
    if env.friction is not None:
        for g in floors:
            g.friction = [env.friction, g.friction[1], g.friction[2]]
            g.priority = 1
    if env.payload_kg > 0:
        load = body.add_body()
        load.name = PAYLOAD
        load.pos = list(env.payload_offset_m)
        g = load.add_geom()
        g.name = PAYLOAD
        g.type = mujoco.mjtGeom.mjGEOM_SPHERE
        g.size = [PAYLOAD_RADIUS_M, 0, 0]
        g.mass = env.payload_kg
        g.contype = g.conaffinity = 0
        g.rgba = [0.85, 0.65, 0.1, 1.0]
    slope = terrain.slope_deg if kind == "slope" else 0.0
    for i, obstacle in enumerate(env.obstacles):
        _add_obstacle(spec, i, obstacle, start, ground, slope)


def compile_world(
    spec: mujoco.MjSpec, assets: dict[str, bytes], label: str
) -> tuple[ModelSource, mujoco.MjModel]:
    """The built world written out once by ``spec.to_xml()`` (the text the run compiles and
    logs, with the model's ``assets``) and that text compiled. ConfigError naming ``label``
    when MuJoCo cannot write it or stops; ModelError when MuJoCo rejects the text."""
    try:
        built = ModelSource(str(spec.to_xml()), dict(assets))
        return built, built.compile(label)
    except (ValueError, mujoco.FatalError) as err:
        raise ConfigError(
            f"{label}: environment: the built world does not compile: {err}"
        ) from None


def _add_obstacle(
    spec: mujoco.MjSpec,
    i: int,
    o: ObstacleConfig,
    start: np.ndarray,
    ground: float,
    slope_deg: float,
) -> None:
    size = np.array(
        o.size_m if o.size_m is not None else (WALL_SIZE_M if o.kind == "wall" else BOX_SIZE_M)
    )
    near = float(start[0] + o.distance_m)
    cx = near + size[0] / 2
    floor_z = ground + math.tan(math.radians(slope_deg)) * (cx - start[0])
    pos = [cx, float(start[1]), floor_z + size[2] / 2]
    name = obstacle_name(i)
    if o.kind == "wall":
        g = spec.worldbody.add_geom()
        parent = None
    else:
        parent = spec.worldbody.add_body()
        parent.name = name
        parent.pos = pos
        parent.add_freejoint()
        g = parent.add_geom()
        g.mass = o.mass_kg
    g.name = name
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.size = (size / 2).tolist()
    if parent is None:
        g.pos = pos
        g.rgba = [0.55, 0.55, 0.6, 1.0]
    else:
        g.rgba = [0.75, 0.45, 0.2, 1.0]


def effective_terrain(terrain: TerrainConfig) -> str:
    """The terrain kind as built: rough or steps without height, or a slope of 0 deg, is
    flat ground."""
    if terrain.kind == "rough" and terrain.amplitude_m == 0:
        return "flat"
    if terrain.kind == "steps" and terrain.step_height_m == 0:
        return "flat"
    if terrain.kind == "slope" and terrain.slope_deg == 0:
        return "flat"
    return terrain.kind


def _friction_only(env: EnvironmentConfig) -> bool:
    """Whether a friction is all the environment builds."""
    return (
        env.friction is not None
        and effective_terrain(env.terrain) == "flat"
        and env.payload_kg == 0
        and not env.obstacles
    )


def friction_is_the_models(model: mujoco.MjModel, friction: float | None) -> bool:
    """Whether a ground ``friction`` leaves the compiled ``model``'s contacts as they are.

    True when every floor (a plane geom of the world body) already has this sliding
    friction, and every geom that can touch a floor has the floor's contact parameters
    (friction, condim, solref, solimp, solmix): then MuJoCo's mixing gives the floor's
    parameters with or without the floor's priority, and the model is left as written.
    """
    plane = int(mujoco.mjtGeom.mjGEOM_PLANE)
    floors = [
        g for g in range(model.ngeom) if model.geom_bodyid[g] == 0 and model.geom_type[g] == plane
    ]
    if friction is None or not floors:
        return False
    params = (
        model.geom_friction,
        model.geom_condim,
        model.geom_solref,
        model.geom_solimp,
        model.geom_solmix,
    )
    for f in floors:
        if float(model.geom_friction[f, 0]) != float(friction):
            return False
        for g in range(model.ngeom):
            touches = (model.geom_contype[g] & model.geom_conaffinity[f]) or (
                model.geom_contype[f] & model.geom_conaffinity[g]
            )
            if g in floors or not touches:
                continue
            if not all(np.array_equal(p[g], p[f]) for p in params):
                return False
    return True


def needs_building(env: EnvironmentConfig) -> bool:
    """Whether the environment changes the model (pushes and damage happen at run time)."""
    return (
        effective_terrain(env.terrain) != "flat"
        or env.friction is not None
        or env.payload_kg > 0
        or bool(env.obstacles)
    )


def world_info(model: mujoco.MjModel, env: EnvironmentConfig, seed: int) -> WorldInfo:
    """What the (built) model's world is, for the log and the analysis: read from the
    compiled model and the environment, so a rerun of the logged model gives the same."""
    kind = effective_terrain(env.terrain)
    t = env.terrain
    info = WorldInfo(built=not keeps_the_models_world(model, env))
    plane = int(mujoco.mjtGeom.mjGEOM_PLANE)
    floors = [
        g for g in range(model.ngeom) if model.geom_bodyid[g] == 0 and model.geom_type[g] == plane
    ]
    floor_z = max((float(model.geom_pos[g][2]) for g in floors), default=0.0)
    pivot_x = float(model.geom_pos[floors[0]][0]) if floors else 0.0
    low = -t.amplitude_m if kind == "rough" else 0.0
    gap = FLOOR_GAP_M if kind in ("rough", "steps") else 0.0
    info.ground_z_m = floor_z + gap - low
    info.slope_deg = float(t.slope_deg) if kind == "slope" else 0.0
    info.terrain = {"kind": kind, "pivot_x_m": pivot_x}
    if kind == "rough":
        info.terrain["seed"] = int(t.seed if t.seed is not None else seed)
    shape = readouts.hfield_shape(model, TERRAIN)
    if shape is not None:
        info.terrain.update(shape)
    start = readouts.free_start(model)
    if start is not None:
        x, z = start
        slope = math.tan(math.radians(info.slope_deg))
        info.start_height_m = z - (info.ground_z_m + slope * (x - pivot_x))
    for i, o in enumerate(env.obstacles):
        size, cx = readouts.obstacle_layout(model, obstacle_name(i), fixed=o.kind == "wall")
        info.obstacles.append(
            {
                "name": obstacle_name(i),
                "kind": o.kind,
                "near_face_x_m": cx - size[0] / 2 if size else math.nan,
                "size_m": size,
                "mass_kg": o.mass_kg if o.kind == "box" else None,
            }
        )
    return info
