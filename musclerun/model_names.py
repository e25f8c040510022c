"""The model's names to MuJoCo indices: the look-ups every other module asks by name.

:func:`find` and :func:`name_of` turn a name into an index and back (``joint``, ``body``,
``geom``, ``sensor``, ...), and the named helpers below give the parts of a model by name
(its free joints, a leg's touch sensor, a heightfield's heights, the geoms of a body, the
obstacles of a built world). With :mod:`musclerun.readouts`, which reads ``MjData`` and
holds the registry of the logged quantities, this is the one place of MuJoCo index
arithmetic; the body map (:mod:`musclerun.bodymap`) is built from these look-ups, and
:mod:`musclerun.readouts` re-exports them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

_KINDS = {
    "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "camera": mujoco.mjtObj.mjOBJ_CAMERA,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
    "hfield": mujoco.mjtObj.mjOBJ_HFIELD,
    "joint": mujoco.mjtObj.mjOBJ_JOINT,
    "numeric": mujoco.mjtObj.mjOBJ_NUMERIC,
    "sensor": mujoco.mjtObj.mjOBJ_SENSOR,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "tendon": mujoco.mjtObj.mjOBJ_TENDON,
}
_COUNTS = {
    "actuator": "nu",
    "body": "nbody",
    "camera": "ncam",
    "geom": "ngeom",
    "hfield": "nhfield",
    "joint": "njnt",
    "numeric": "nnumeric",
    "sensor": "nsensor",
    "site": "nsite",
    "tendon": "ntendon",
}


# ------------------------------------------------------------------ look-ups by name


def find(model: mujoco.MjModel, kind: str, name: str) -> int:
    """The id of the ``kind`` (``"joint"``, ``"body"``, ``"geom"``, ...) named ``name``,
    -1 when the model has none."""
    return int(mujoco.mj_name2id(model, _KINDS[kind], name))


def name_of(model: mujoco.MjModel, kind: str, i: int) -> str:
    """The name of the ``kind`` with id ``i`` ('' when unnamed)."""
    return mujoco.mj_id2name(model, _KINDS[kind], int(i)) or ""


def names(model: mujoco.MjModel, kind: str) -> list[str]:
    """The names of every ``kind`` of the model, in id order ('' for unnamed ones)."""
    return [name_of(model, kind, i) for i in range(int(getattr(model, _COUNTS[kind])))]


def body_name(model: mujoco.MjModel, body: int) -> str:
    """Body name, ``world`` for body 0, ``body<i>`` for unnamed bodies."""
    if body == 0:
        return "world"
    return name_of(model, "body", body) or f"body{body}"


def tendon_actuators(model: mujoco.MjModel) -> dict[int, int]:
    """Tendon id -> the first actuator that drives that tendon."""
    out: dict[int, int] = {}
    for a in range(model.nu):
        if model.actuator_trntype[a] == int(mujoco.mjtTrn.mjTRN_TENDON):
            out.setdefault(int(model.actuator_trnid[a, 0]), a)
    return out


def hinge_and_slide_joints(model: mujoco.MjModel) -> IntArray:
    """Ids of the hinge and slide joints, in id order."""
    kinds = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    return np.array([j for j in range(model.njnt) if model.jnt_type[j] in kinds], dtype=int)


def free_joints(model: mujoco.MjModel) -> list[int]:
    """Ids of the free joints, in id order."""
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    return [j for j in range(model.njnt) if model.jnt_type[j] == free]


def free_start(model: mujoco.MjModel) -> tuple[float, float] | None:
    """x and z [m] of the first free body at ``qpos0``; None without a free joint."""
    free = free_joints(model)
    if not free:
        return None
    adr = int(model.jnt_qposadr[free[0]])
    return float(model.qpos0[adr]), float(model.qpos0[adr + 2])


def touch_sensor(model: mujoco.MjModel, name: str) -> int | None:
    """The ``sensordata`` address of the touch sensor ``name``; None when there is none."""
    sid = find(model, "sensor", name)
    if sid < 0 or model.sensor_type[sid] != int(mujoco.mjtSensor.mjSENS_TOUCH):
        return None
    return int(model.sensor_adr[sid])


def sensor_address(model: mujoco.MjModel, name: str) -> int | None:
    """The ``sensordata`` address of the sensor ``name`` (any type); None when absent."""
    sid = find(model, "sensor", name)
    return None if sid < 0 else int(model.sensor_adr[sid])


def custom_number(model: mujoco.MjModel, name: str) -> float:
    """A ``<custom><numeric name=... data=.../>`` value of the model, NaN when absent."""
    i = find(model, "numeric", name)
    if i < 0:
        return float("nan")
    return float(model.numeric_data[model.numeric_adr[i]])


def joint_range_deg(model: mujoco.MjModel, name: str) -> tuple[float, float] | None:
    """The range of the limited joint ``name`` [deg]; None for no such joint or no limit."""
    j = find(model, "joint", name)
    if j < 0 or not model.jnt_limited[j]:
        return None
    lo, hi = (math.degrees(float(v)) for v in model.jnt_range[j])
    return lo, hi


def hfield_shape(model: mujoco.MjModel, name: str) -> dict[str, object] | None:
    """Rows, columns and size [m] of the heightfield ``name``; None when absent."""
    hf = find(model, "hfield", name)
    if hf < 0:
        return None
    return {
        "nrow": int(model.hfield_nrow[hf]),
        "ncol": int(model.hfield_ncol[hf]),
        "size_m": [float(v) for v in model.hfield_size[hf]],
    }


def hfield_heights(model: mujoco.MjModel, hfield: int) -> FloatArray:
    """The heights of heightfield ``hfield`` (0..1), shape (nrow, ncol)."""
    nrow, ncol = int(model.hfield_nrow[hfield]), int(model.hfield_ncol[hfield])
    adr = int(model.hfield_adr[hfield])
    return np.asarray(model.hfield_data[adr : adr + nrow * ncol], dtype=float).reshape(nrow, ncol)


def mesh_triangles(model: mujoco.MjModel, mesh: int) -> tuple[FloatArray, NDArray[np.int32]]:
    """The vertices (n, 3) [m] and faces (f, 3) of mesh ``mesh``."""
    vadr, vnum = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    fadr, fnum = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
    return model.mesh_vert[vadr : vadr + vnum], model.mesh_face[fadr : fadr + fnum]


def body_geoms(model: mujoco.MjModel, body: int) -> range:
    """The geom ids of body ``body``."""
    first = int(model.body_geomadr[body])
    return range(first, first + int(model.body_geomnum[body]))


def robot_geoms(model: mujoco.MjModel, root: int | None) -> IntArray:
    """The geoms that belong to the robot: of the free body's tree (not a free obstacle's)
    when ``root`` is set, else every geom not of the world body."""
    bodies = np.asarray(model.geom_bodyid)
    mine = bodies != 0
    if root is not None:
        mine &= np.asarray(model.body_rootid)[bodies] == int(model.body_rootid[root])
    return np.flatnonzero(mine)


def descends(model: mujoco.MjModel, b: int, top: int) -> bool:
    """Body ``b`` is ``top`` or below it (every body is below the world, 0)."""
    while b > 0:
        if b == top:
            return True
        b = int(model.body_parentid[b])
    return top == 0


def obstacle_geoms(model: mujoco.MjModel, prefix: str) -> tuple[list[str], list[int]]:
    """Names and ids of the geoms whose name starts with ``prefix``, in id order."""
    found = [(n, g) for g, n in enumerate(names(model, "geom")) if n.startswith(prefix)]
    return [n for n, _ in found], [g for _, g in found]


def obstacle_layout(model: mujoco.MjModel, name: str, fixed: bool) -> tuple[list[float], float]:
    """Full size [m] and centre x at ``qpos0`` [m] of the obstacle ``name`` (a geom, and for
    a free one a body of the same name); ``([], nan)`` when the model lacks it."""
    g = find(model, "geom", name)
    size = [2 * float(v) for v in model.geom_size[g]] if g >= 0 else []
    if fixed:
        return size, float(model.geom_pos[g][0]) if g >= 0 else float("nan")
    b = find(model, "body", name)
    j = int(model.body_jntadr[b]) if b >= 0 else -1
    return size, float(model.qpos0[model.jnt_qposadr[j]]) if j >= 0 else float("nan")


def free_obstacles(
    model: mujoco.MjModel, geoms: Sequence[str]
) -> list[tuple[int, int, FloatArray]]:
    """The obstacles of ``geoms`` (geom names) that move: (index in ``geoms``, qpos address
    of their body's free joint, geom centre - body origin at ``qpos0`` [m] (3,))."""
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    out = []
    for k, name in enumerate(geoms):
        g = find(model, "geom", name)
        b = int(model.geom_bodyid[g]) if g >= 0 else 0
        j = int(model.body_jntadr[b]) if b > 0 else -1
        if j < 0 or int(model.jnt_type[j]) != free:
            continue  # a wall: part of the world
        adr = int(model.jnt_qposadr[j])
        offset = np.empty(3)
        mujoco.mju_rotVecQuat(offset, np.asarray(model.geom_pos[g]), model.qpos0[adr + 3 : adr + 7])
        out.append((k, adr, offset))
    return out


def place_free_body(data: mujoco.MjData, qpos_adr: int, position: ArrayLike) -> None:
    """Set the position [m] (3,) of the free joint whose qpos starts at ``qpos_adr``."""
    data.qpos[qpos_adr : qpos_adr + 3] = position


def lost_parts(model: mujoco.MjModel, bodies: Sequence[str]) -> tuple[IntArray, IntArray] | str:
    """Geoms of the named bodies and the tendons with a site on one of them; the first
    name the model lacks instead, when one is missing."""
    ids = []
    for name in bodies:
        b = find(model, "body", name)
        if b < 0:
            return name
        ids.append(b)
    geoms = np.flatnonzero(np.isin(np.asarray(model.geom_bodyid), ids))
    site = int(mujoco.mjtWrap.mjWRAP_SITE)
    tendons = [
        t
        for t in range(model.ntendon)
        if any(
            int(model.wrap_type[w]) == site and int(model.site_bodyid[model.wrap_objid[w]]) in ids
            for w in range(
                int(model.tendon_adr[t]), int(model.tendon_adr[t]) + int(model.tendon_num[t])
            )
        )
    ]
    return geoms.astype(np.intp), np.array(tendons, dtype=np.intp)


def world_suns(model: mujoco.MjModel) -> IntArray:
    """Ids of the directional lights of the world body."""
    directional = int(mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    return np.array(
        [
            i
            for i in range(model.nlight)
            if int(model.light_type[i]) == directional and int(model.light_bodyid[i]) == 0
        ],
        dtype=int,
    )


def follow_root(data: mujoco.MjData, lights: IntArray, root: int) -> None:
    """Move the ``lights`` over the body ``root`` in x and y (kinematics done)."""
    data.light_xpos[lights, :2] = data.xpos[root, :2]


def tracking_camera(model: mujoco.MjModel, torso: int | None) -> int | None:
    """The first camera that tracks ``torso``, else the first camera; None without cameras."""
    modes = mujoco.mjtCamLight
    tracking = {int(modes.mjCAMLIGHT_TRACKCOM), int(modes.mjCAMLIGHT_TRACK)}
    for i in range(model.ncam):
        if torso is not None and int(model.cam_mode[i]) in tracking:
            if int(model.cam_bodyid[i]) == torso:
                return i
    return 0 if model.ncam else None
