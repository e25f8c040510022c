"""The scene around the robot: its extent (:class:`Framing`), the framed camera, the floor
in view, and the shadow map and depth range sized to the robot (see
:mod:`musclerun.render`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.render.errors import RenderError
from musclerun.render.frames import FloatArray
from musclerun.render.muscles import widen_tendons
from musclerun.render.pose import Poser

SHADOW_COVER = 4.0  # the shadow map of a directional light spans 4 robot radii each way
DEPTH_MARGIN = 1.5  # far clipping plane: 1.5 x the farthest floor in view or light height
CAMERA_AZIMUTH_DEG = 115.0  # framed camera without a model camera: from the front right
CAMERA_ELEVATION_DEG = -35.0  # ... looking down at least this much (no horizon in view)
FIXED_ELEVATION_DEG = -50.0  # ... and this much at a robot fixed to the world (over its stand)
FRAME_FILL = 1.4  # the robot's bounding sphere spans this fraction of the frame height
EXTENT_SAMPLES = 25  # frames posed to measure the robot's extent for the camera


@dataclass(frozen=True)
class Framing:
    """Where the robot is and how big: what the default camera and the shadows are sized by.

    Attributes:
        torso: the body the camera tracks (the free joint's), or None (a fixed robot).
        centre_m: the centre of the robot's geoms over the sampled frames [m], shape (3,):
            relative to the torso's subtree centre of mass when ``torso`` is set, else in
            world coordinates.
        radius_m: the radius of the sphere around that centre that holds them [m].
        lookat_m: the looked-at points of the sampled frames [m], shape (k, 3).
        floors: the ground surfaces, each a plane (point [m] (3,), upward unit normal (3,)):
            the world's planes that face up (tilted ones too) and the lowest level of each
            heightfield (which the floor of ``musclerun.world`` continues).
        moving_side: horizontal direction, fixed parts -> moving ones (a fixed robot).
    """

    torso: int | None
    centre_m: FloatArray
    radius_m: float
    lookat_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    floors: tuple[tuple[FloatArray, FloatArray], ...] = ()
    moving_side: FloatArray | None = None


def _floors(model: Any, data: Any) -> tuple[tuple[FloatArray, FloatArray], ...]:
    """The ground planes of the world (see :class:`Framing`); ``data``: kinematics done."""
    import mujoco

    kinds = {int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_HFIELD)}
    out = []
    for g in range(model.ngeom):
        if int(model.geom_type[g]) not in kinds or int(model.geom_bodyid[g]) != 0:
            continue
        normal = np.asarray(data.geom_xmat[g]).reshape(3, 3)[:, 2].copy()
        if normal[2] > 0.1:  # facing up: a floor, not a wall
            out.append((np.array(data.geom_xpos[g]), normal))
    return tuple(out)


def framing(poser: Poser, samples: npt.NDArray[np.intp]) -> Framing:
    """Measure the robot's extent: every geom of the robot (not the floor, the terrain, scene
    decorations or obstacles), bounding spheres included, posed at the sample indices
    ``samples``."""
    from musclerun import readouts

    model, data = poser.model, poser.data
    torso = poser.body.root_id
    robot = readouts.robot_geoms(model, torso)
    if robot.size == 0:  # nothing moves: frame every geom
        robot = np.arange(model.ngeom)
    rbound = np.asarray(model.geom_rbound)[robot]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    lookat = []
    for i in samples:
        poser.pose(int(i))
        pos = np.asarray(data.geom_xpos)[robot]
        if torso is not None:
            lookat.append(np.array(data.subtree_com[torso]))
            pos = pos - np.asarray(data.subtree_com[torso])
        lo = np.minimum(lo, (pos - rbound[:, None]).min(axis=0))
        hi = np.maximum(hi, (pos + rbound[:, None]).max(axis=0))
    floors = _floors(model, data)
    if not np.all(np.isfinite(lo) & np.isfinite(hi)):
        return Framing(torso, np.zeros(3), max(float(model.stat.extent), 1e-3), floors=floors)
    if torso is not None:  # the camera looks at the centre of mass: a sphere around it
        centre = np.zeros(3)
        radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
        points = np.array(lookat)
    else:
        centre = 0.5 * (lo + hi)
        radius = float(0.5 * np.linalg.norm(hi - lo))
        points = centre[None, :]
    weld = np.asarray(model.body_weldid)[np.asarray(model.geom_bodyid)[robot]]
    side = None
    if torso is None and np.any(weld == 0) and np.any(weld != 0):
        pos = np.asarray(data.geom_xpos)[robot]
        d = pos[weld != 0, :2].mean(axis=0) - pos[weld == 0, :2].mean(axis=0)
        side = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else None
    return Framing(torso, centre, max(radius, 1e-3), points, floors, side)


def camera(model: Any, data: Any, name: str | None, log_path: Path, framing: Framing) -> Any:
    """The camera to draw from: a model camera's id (``name``), else a framed ``MjvCamera``.

    The framed camera looks at the robot from the direction of the model's own view (its
    first camera that tracks the torso, else its first camera, else ``CAMERA_AZIMUTH_DEG``),
    at least ``-CAMERA_ELEVATION_DEG`` downwards (``-FIXED_ELEVATION_DEG`` at a robot
    without a free joint, so that a stand does not hide the limb; plus the incline of a
    tilted floor under the robot, so that looking downhill shows no horizon either; see
    :func:`_floor_tilt_deg`), at the distance at which
    the robot's bounding sphere spans about ``FRAME_FILL`` of the frame height. It tracks
    the torso of a free-moving robot (``mjCAMERA_TRACKING``: looks at the torso's subtree
    centre of mass) and stays put for a robot fixed to the world, turned round when it
    would look at the moving limbs across the parts fixed to the world. ``data``: posed
    (``cam_xmat`` is read).
    """
    import mujoco

    from musclerun import readouts

    if name is not None:
        names = readouts.names(model, "camera")
        if name not in names:
            valid = ", ".join(n for n in names if n) or "none"
            raise RenderError(f"{log_path}: the model has no camera {name!r}; cameras: {valid}")
        return names.index(name)
    azimuth, elevation = CAMERA_AZIMUTH_DEG, CAMERA_ELEVATION_DEG
    model_cam = readouts.tracking_camera(model, framing.torso)
    if model_cam is not None:
        forward = -np.asarray(data.cam_xmat[model_cam]).reshape(3, 3)[:, 2]  # looks along -z
        if math.hypot(forward[0], forward[1]) > 1e-6:
            azimuth = math.degrees(math.atan2(forward[1], forward[0]))
        elevation = math.degrees(math.asin(np.clip(forward[2], -1, 1)))
    steepest = CAMERA_ELEVATION_DEG if framing.torso is not None else FIXED_ELEVATION_DEG
    elevation = min(elevation, steepest - _floor_tilt_deg(framing))
    if framing.torso is None and framing.moving_side is not None:
        a = math.radians(azimuth)
        if math.cos(a) * framing.moving_side[0] + math.sin(a) * framing.moving_side[1] > 0:
            azimuth += 180.0  # the camera would see the limbs behind the stand
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, cam)
    half_fovy = math.radians(float(model.vis.global_.fovy)) / 2.0
    cam.distance = framing.radius_m / math.tan(half_fovy) / FRAME_FILL
    cam.azimuth = azimuth
    cam.elevation = elevation
    if framing.torso is not None:
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = framing.torso
    else:
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = framing.centre_m
    return cam


def _floor_tilt_deg(framing: Framing) -> float:
    """Incline of the floor plane under the first looked-at point [deg] (0: level, or none)."""
    if not len(framing.lookat_m):
        return 0.0
    point = framing.lookat_m[0]
    best, tilt = None, 0.0
    for p, n in framing.floors:
        z = float(p[2] - (n[0] * (point[0] - p[0]) + n[1] * (point[1] - p[1])) / n[2])
        if z <= point[2] and (best is None or z > best):
            best, tilt = z, math.degrees(math.acos(min(1.0, float(n[2]))))
    return tilt


def _first_floor_hit(
    floors: Sequence[tuple[FloatArray, FloatArray]], eye: FloatArray, ray: FloatArray
) -> float | None:
    """Distance along ``ray`` (unit) from ``eye`` to the first floor plane it meets from
    above [m], or None where it meets none (the horizon)."""
    best = None
    for point, normal in floors:
        height = float(np.dot(eye - point, normal))
        toward = float(np.dot(ray, normal))
        if height > 0 and toward < -1e-3:
            t = height / -toward
            best = t if best is None else min(best, t)
    return best


def visible_floor_m(framing: Framing, cam: Any, fovy_deg: float, aspect: float) -> float | None:
    """How far the framed camera ``cam`` sees the floor: the largest distance from the
    camera to the floor seen in a corner of the frame, over the sampled looked-at points
    [m]; None when the horizon (or no floor) is in view. The floor in a corner is the first
    of the floor planes the corner's ray meets (a tilted one as it is; a heightfield at its
    lowest level, the farthest its surface can be)."""
    if not framing.floors or not len(framing.lookat_m):
        return None
    az, el = math.radians(cam.azimuth), math.radians(cam.elevation)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    up = np.array([-math.sin(el) * math.cos(az), -math.sin(el) * math.sin(az), math.cos(el)])
    right = np.cross(forward, up)
    t = math.tan(math.radians(fovy_deg) / 2.0)
    rays = [forward + su * t * up + sr * t * aspect * right for su in (-1, 1) for sr in (-1, 1)]
    longest = 0.0
    for lookat in framing.lookat_m:
        eye = lookat - float(cam.distance) * forward
        for ray in rays:
            norm = float(np.linalg.norm(ray))
            hit = _first_floor_hit(framing.floors, eye, ray / norm)
            if hit is None:
                return None
            longest = max(longest, hit)
    return longest


def _floor_below(framing: Framing, point: FloatArray) -> float | None:
    """Height of the highest floor plane below ``point`` at its x, y [m], or None."""
    zs = []
    for p, n in framing.floors:
        z = float(p[2] - (n[0] * (point[0] - p[0]) + n[1] * (point[1] - p[1])) / n[2])
        if z <= point[2]:
            zs.append(z)
    return max(zs) if zs else None


def size_to_robot(
    model: Any, framing: Framing, tendons: npt.NDArray[np.intp], cam: Any, aspect: float
) -> None:
    """Muscle widths, the shadow map and the depth range sized to the robot (the model in
    memory only; call before the renderer is made: MuJoCo copies them into its GL context).

    With the framed camera (``cam`` an ``MjvCamera``), the shadow map of the directional
    lights (which follow the torso) spans ``SHADOW_COVER`` robot radii each way, and where
    it sees no horizon the far clipping plane is ``DEPTH_MARGIN`` times the farther of the
    floor in view (:func:`visible_floor_m`) and the lights' height above the floor under
    the looked-at point: MuJoCo's shadow pass uses the camera's depth range, and the model's
    (``zfar * extent``, 50 m for the hexapod) was too coarse for the floor's depth test,
    leaving dark specks of false shadow on the far floor.
    """
    import mujoco

    widen_tendons(model, tendons, framing.radius_m)
    extent = float(model.stat.extent)
    if isinstance(cam, int) or extent <= 0:
        return
    model.vis.map.shadowclip = SHADOW_COVER * framing.radius_m / extent
    floor = visible_floor_m(framing, cam, float(model.vis.global_.fovy), aspect)
    if floor is None:
        return
    directional = int(mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    below = [_floor_below(framing, p) for p in framing.lookat_m]
    ground = min((z for z in below if z is not None), default=None)
    heights = [
        float(model.light_pos[i][2]) - ground
        for i in range(model.nlight)
        if int(model.light_type[i]) == directional and ground is not None
    ]
    far = DEPTH_MARGIN * max([floor, *heights])
    model.vis.map.zfar = min(float(model.vis.map.zfar), far / extent)
