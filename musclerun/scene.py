"""The Foxglove 3D scene of a log: robot geometry on ``/scene``, body poses on ``/tf``.

For robots with a free body, :func:`open_scene` adds two protobuf channels to the log
(schemas: ``foxglove.SceneUpdate`` and ``foxglove.FrameTransforms`` from
``foxglove-schemas-protobuf``, registered as FileDescriptorSets, schema and message
encoding ``protobuf``; the musclerun reader skips them):

* ``/scene``: one ``SceneUpdate`` at log time 0 with one entity per body that has visible
  geoms (``id`` = ``frame_id`` = the body name, ``frame_locked``, no lifetime); the geoms
  become primitives in the body frame: box -> cube, sphere/ellipsoid -> sphere, cylinder ->
  cylinder, capsule -> cylinder + two spheres, plane -> thin cube (20 m where infinite;
  a tilted plane keeps its orientation), mesh -> triangle list, heightfield -> triangle list
  of its surface and side walls (at most ``HFIELD_MAX_POINTS`` samples, ~2.5 MB: a larger
  grid keeps every k-th row and column, see :func:`hfield_triangles`). The world body's
  geoms (floor, terrain, walls) form the entity ``world``; a body of the built world
  (``musclerun.world``: a payload welded to the torso, a free box obstacle) is an entity
  like the robot's, and moves with its ``/tf`` frame. Geoms in groups >= 3 or fully
  transparent are left out, as MuJoCo's viewer does by default;
* ``/tf``: ``FrameTransforms`` at ``log.scene_rate_hz``, one transform per body but the
  world: parent frame = the parent body's name (``world`` for the torso), the pose of the
  body relative to its parent from ``data.xpos``/``data.xquat`` (so ``world -> torso`` is
  the logged ``/body`` pose), quaternions in Foxglove's order (x, y, z, w); the transform
  timestamps equal the log time.

Cost (the scene must not slow a run down noticeably): :meth:`SceneRecorder.record` only
copies ``xpos``/``xquat``/``xmat`` into a batch buffer (~2-5 us); every 25 samples the
relative poses of the whole batch are computed with a handful of numpy calls and encoded by
patching the numbers into a precomputed protobuf byte layout
(:class:`FrameTransformsEncoder`, ~4 us a message, where filling ``FrameTransform``
objects costs ~13 us), then written (~9 us a message in mcap's writer). Tests check that
the standard protobuf decoder reads what the message objects would hold.
"""

from __future__ import annotations

import functools
import sys
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.descriptor import FileDescriptor
from google.protobuf.descriptor_pb2 import FileDescriptorSet

from musclerun import extensions, readouts
from musclerun.record import LogWriter

# the /tf messages in C (setup.py builds it where a C compiler is found), where it is built
# from its source as it is now (musclerun.extensions); else the numpy encoder
_tfencode, _TFENCODE_WHY, _ = extensions.load("_tfencode")

__all__ = [
    "FrameTransformsEncoder",
    "SceneRecorder",
    "file_descriptor_set",
    "hfield_stride",
    "hfield_triangles",
    "open_scene",
    "scene_every",
    "scene_update",
    "tf_encoder_status",
]

SCENE_TOPIC = "/scene"
TF_TOPIC = "/tf"
PLANE_THICKNESS_M = 0.002  # the floor plane as a cube this thick, its top face at z = 0
INFINITE_PLANE_M = 20.0  # side of the cube standing in for an infinite plane
VISIBLE_GROUPS = 3  # geom groups 0..2 are drawn (MuJoCo's default)
HFIELD_MAX_POINTS = 50_000  # heightfield samples in /scene at most (~2.5 MB of message)

FloatArray = npt.NDArray[np.float64]


def tf_encoder_status() -> str:
    """'' when the compiled /tf encoder (``musclerun/_tfencode.c``) is used, else why not."""
    return _TFENCODE_WHY


def file_descriptor_set(message_class: Any) -> bytes:
    """Serialized ``FileDescriptorSet`` of a protobuf message class and its dependencies.

    This is the MCAP ``protobuf`` schema encoding (as ``mcap-protobuf-support`` builds it):
    every ``.proto`` file the message needs, dependencies first.
    """
    fds = FileDescriptorSet()
    seen: set[str] = set()

    def add(fd: FileDescriptor) -> None:
        for dep in fd.dependencies:
            if dep.name not in seen:
                seen.add(dep.name)
                add(dep)
        fd.CopyToProto(fds.file.add())

    add(message_class.DESCRIPTOR.file)
    return fds.SerializeToString()


# --------------------------------------------------------------------------------------
# /scene: the geometry, once
# --------------------------------------------------------------------------------------


def _pose(pos: Any, quat_wxyz: Any) -> Pose:
    w, x, y, z = (float(v) for v in quat_wxyz)
    px, py, pz = (float(v) for v in pos)
    return Pose(position=Vector3(x=px, y=py, z=pz), orientation=Quaternion(x=x, y=y, z=z, w=w))


def _geom_color(model: mujoco.MjModel, g: int) -> Color:
    """The geom's colour: its rgba, or its material's when it kept the default rgba."""
    rgba = model.geom_rgba[g]
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, (0.5, 0.5, 0.5, 1.0)):
        rgba = model.mat_rgba[mat]
    r, gr, b, a = (float(v) for v in rgba)
    return Color(r=r, g=gr, b=b, a=a)


def _add_geom(entity: SceneEntity, model: mujoco.MjModel, g: int) -> None:
    """Append the primitives of geom ``g`` (in its body's frame) to ``entity``."""
    gt = mujoco.mjtGeom
    kind = int(model.geom_type[g])
    size = model.geom_size[g]
    pos, quat = model.geom_pos[g], model.geom_quat[g]
    color = _geom_color(model, g)
    if kind == int(gt.mjGEOM_BOX):
        entity.cubes.append(CubePrimitive(pose=_pose(pos, quat), size=_vec(2 * size), color=color))
    elif kind == int(gt.mjGEOM_SPHERE):
        d = 2 * float(size[0])
        entity.spheres.append(
            SpherePrimitive(pose=_pose(pos, quat), size=Vector3(x=d, y=d, z=d), color=color)
        )
    elif kind == int(gt.mjGEOM_ELLIPSOID):
        entity.spheres.append(
            SpherePrimitive(pose=_pose(pos, quat), size=_vec(2 * size), color=color)
        )
    elif kind in (int(gt.mjGEOM_CYLINDER), int(gt.mjGEOM_CAPSULE)):
        r, half = float(size[0]), float(size[1])
        entity.cylinders.append(
            CylinderPrimitive(
                pose=_pose(pos, quat),
                size=Vector3(x=2 * r, y=2 * r, z=2 * half),
                bottom_scale=1.0,
                top_scale=1.0,
                color=color,
            )
        )
        if kind == int(gt.mjGEOM_CAPSULE):  # the end caps
            axis = np.zeros(3)
            mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, half]), quat)
            for sign in (1.0, -1.0):
                entity.spheres.append(
                    SpherePrimitive(
                        pose=_pose(pos + sign * axis, quat),
                        size=Vector3(x=2 * r, y=2 * r, z=2 * r),
                        color=color,
                    )
                )
    elif kind == int(gt.mjGEOM_PLANE):
        sx = 2 * float(size[0]) if size[0] > 0 else INFINITE_PLANE_M
        sy = 2 * float(size[1]) if size[1] > 0 else INFINITE_PLANE_M
        drop = PLANE_THICKNESS_M / 2
        below = np.zeros(3)
        mujoco.mju_rotVecQuat(below, np.array([0.0, 0.0, -drop]), quat)
        entity.cubes.append(
            CubePrimitive(
                pose=_pose(pos + below, quat),
                size=Vector3(x=sx, y=sy, z=PLANE_THICKNESS_M),
                color=color,
            )
        )
    elif kind == int(gt.mjGEOM_MESH):
        verts, faces = readouts.mesh_triangles(model, int(model.geom_dataid[g]))
        entity.triangles.append(
            TriangleListPrimitive(
                pose=_pose(pos, quat),
                points=[Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in verts],
                indices=[int(i) for i in faces.ravel()],
                color=color,
            )
        )
    elif kind == int(gt.mjGEOM_HFIELD):
        points, indices = hfield_triangles(model, int(model.geom_dataid[g]))
        entity.triangles.append(
            TriangleListPrimitive(
                pose=_pose(pos, quat),
                points=[Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in points],
                indices=indices.tolist(),
                color=color,
            )
        )
    # SDFs and flexes are not drawn


def hfield_stride(nrow: int, ncol: int, max_points: int = HFIELD_MAX_POINTS) -> int:
    """The smallest ``k >= 1`` for which every ``k``-th row and column of an (nrow, ncol)
    grid (the last ones always kept) hold at most ``max_points`` samples."""
    k = 1
    while (-(-(nrow - 1) // k) + 1) * (-(-(ncol - 1) // k) + 1) > max_points:
        k += 1
    return k


def hfield_triangles(
    model: mujoco.MjModel, hfield: int, max_points: int = HFIELD_MAX_POINTS
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """The surface of heightfield ``hfield`` as an indexed triangle list, in its geom's frame.

    MuJoCo's layout: sample ``(r, c)`` of the (nrow, ncol) grid lies at
    ``x = (2 c / (ncol - 1) - 1) size[0]``, ``y = (2 r / (nrow - 1) - 1) size[1]``,
    ``z = data[r, c] size[2]`` (data in 0..1), and the solid reaches down to ``-size[3]``.
    Grids of more than ``max_points`` samples keep every ``k``-th row and column
    (:func:`hfield_stride`; the last ones always), so a peak between kept samples is cut.
    Two triangles per cell, counter-clockwise seen from above, and four side walls down to
    ``-size[3]``. Returns ``points`` (n, 3) [m] and ``indices`` (3 t,).
    """
    data = readouts.hfield_heights(model, hfield)
    nrow, ncol = data.shape
    sx, sy, sz, base = (float(v) for v in model.hfield_size[hfield])
    k = hfield_stride(nrow, ncol, max_points)
    rows = np.unique(np.r_[np.arange(0, nrow, k), nrow - 1])
    cols = np.unique(np.r_[np.arange(0, ncol, k), ncol - 1])
    nr, nc = len(rows), len(cols)
    x = (2.0 * cols / max(ncol - 1, 1) - 1.0) * sx
    y = (2.0 * rows / max(nrow - 1, 1) - 1.0) * sy
    top = np.empty((nr, nc, 3))
    top[..., 0] = x[None, :]
    top[..., 1] = y[:, None]
    top[..., 2] = data[np.ix_(rows, cols)] * sz
    grid = np.arange(nr * nc).reshape(nr, nc)
    v00, v01 = grid[:-1, :-1].ravel(), grid[:-1, 1:].ravel()
    v10, v11 = grid[1:, :-1].ravel(), grid[1:, 1:].ravel()
    faces = [np.stack([v00, v01, v11], axis=1), np.stack([v00, v11, v10], axis=1)]
    # the side walls: the rim, counter-clockwise seen from above, joined to its base copy
    rim = np.r_[grid[0, :], grid[1:, -1], grid[-1, -2::-1], grid[-2:0:-1, 0]]
    points = top.reshape(-1, 3)
    bottom = points[rim].copy()
    bottom[:, 2] = -base
    low = len(points) + np.arange(len(rim))
    a, b = rim, np.roll(rim, -1)
    la, lb = low, np.roll(low, -1)
    faces += [np.stack([a, la, lb], axis=1), np.stack([a, lb, b], axis=1)]
    return np.concatenate([points, bottom]), np.concatenate(faces).astype(np.int64).ravel()


def _vec(v: Any) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def scene_update(model: mujoco.MjModel) -> SceneUpdate:
    """One entity per body with visible geoms, its primitives in the body frame."""
    update = SceneUpdate()
    for body in range(model.nbody):
        geoms = [
            g
            for g in readouts.body_geoms(model, body)
            if model.geom_group[g] < VISIBLE_GROUPS and model.geom_rgba[g, 3] > 0
        ]
        if not geoms:
            continue
        name = readouts.body_name(model, body)
        entity = SceneEntity(frame_id=name, id=name, frame_locked=True)
        for g in geoms:
            _add_geom(entity, model, g)
        update.entities.append(entity)
    return update


# --------------------------------------------------------------------------------------
# /tf: the body poses, at the scene rate
# --------------------------------------------------------------------------------------


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        byte = n & 0x7F
        n >>= 7
        if n:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def _field(number: int, payload: bytes) -> bytes:
    """A length-delimited protobuf field (wire type 2)."""
    return _varint(number << 3 | 2) + _varint(len(payload)) + payload


@functools.lru_cache(maxsize=4096)
def _stamp_field(tag: bytes, value: int) -> bytes:
    """One field of a Timestamp: ``tag`` and the varint of ``value``; empty for 0."""
    return tag + _varint(value) if value else b""


def _timestamp(t_ns: int) -> bytes:
    """``google.protobuf.Timestamp`` payload (zero fields omitted, as protobuf does).

    The fields are cached: a scene rate repeats the same nanoseconds every second."""
    seconds, nanos = divmod(t_ns, 1_000_000_000)
    return _stamp_field(b"\x08", seconds) + _stamp_field(b"\x10", nanos)


# Vector3 (x=1, y=2, z=3) and Quaternion (x=1, y=2, z=3, w=4) with every double present
# (fixed64, wire type 1) as FrameTransform fields 4 and 5; the numbers are patched in.
_TRANSLATION = _field(4, b"".join(bytes([n << 3 | 1]) + bytes(8) for n in (1, 2, 3)))
_ROTATION = _field(5, b"".join(bytes([n << 3 | 1]) + bytes(8) for n in (1, 2, 3, 4)))
_NUMBER_OFFSETS = [3, 12, 21] + [len(_TRANSLATION) + 3 + 9 * i for i in range(4)]

_Layout = tuple[npt.NDArray[np.uint8], npt.NDArray[np.intp], npt.NDArray[np.intp]]


class FrameTransformsEncoder:
    """Encodes ``foxglove.FrameTransforms`` messages of fixed frames, numbers patched in.

    Each ``FrameTransform`` is written as timestamp, parent_frame_id, child_frame_id,
    translation, rotation, with every double present (0.0 is written where the protobuf
    library would leave the field out; decoders read the same message). The byte layout
    depends only on the length of the timestamp, so one template per length is built once;
    a batch of messages then costs a few numpy calls and one copy per message. Where the
    extension ``musclerun._tfencode`` is built, it writes the same bytes in C.

    Args:
        parents, children: frame names of the transforms, in message order.
        compiled: use the extension where it is built (False: always the numpy encoder).
    """

    def __init__(self, parents: list[str], children: list[str], compiled: bool = True) -> None:
        if len(parents) != len(children):
            raise ValueError("parents and children must have the same length")
        self.n = len(children)
        # the extension reads the little-endian values as native doubles
        self._compiled = _tfencode if compiled and sys.byteorder == "little" else None
        self._frames = tuple(
            _field(2, p.encode()) + _field(3, c.encode())
            for p, c in zip(parents, children, strict=True)
        )
        self._layouts: dict[int, _Layout] = {}

    def _layout(self, ts_len: int) -> _Layout:
        """Template, byte positions of the numbers (n * 56,) and of the stamps (n * ts_len,)."""
        layout = self._layouts.get(ts_len)
        if layout is not None:
            return layout
        buf = bytearray()
        num_pos: list[int] = []
        ts_pos: list[int] = []
        for frame in self._frames:
            body = b"\x0a" + _varint(ts_len) + bytes(ts_len) + frame + _TRANSLATION + _ROTATION
            buf += b"\x0a" + _varint(len(body))
            ts_start = len(buf) + 1 + len(_varint(ts_len))
            ts_pos.extend(range(ts_start, ts_start + ts_len))
            numbers = ts_start + ts_len + len(frame)
            for off in _NUMBER_OFFSETS:
                num_pos.extend(range(numbers + off, numbers + off + 8))
            buf += body
        layout = (
            np.frombuffer(bytes(buf), dtype=np.uint8),
            np.array(num_pos, dtype=np.intp),
            np.array(ts_pos, dtype=np.intp),
        )
        self._layouts[ts_len] = layout
        return layout

    def encode_world(
        self,
        times_ns: list[int],
        xpos: FloatArray,
        xquat: FloatArray,
        xmat: FloatArray,
        parents: npt.NDArray[np.intp],
    ) -> list[bytes]:
        """Messages for ``k`` instants from world poses (``xpos`` (k, nb, 3), ``xquat``
        (k, nb, 4), ``xmat`` (k, nb, 9) as in ``mjData``; ``parents`` (nb - 1,)): the
        transforms of :func:`relative_poses`, with the extension in one call."""
        if self._compiled is None:
            return self.encode(times_ns, *relative_poses(xpos, xquat, xmat, parents))
        k = len(times_ns)
        values = np.empty((k, self.n, 7))
        self._compiled.poses(
            np.ascontiguousarray(xpos[:k], dtype=np.float64),
            np.ascontiguousarray(xquat[:k], dtype=np.float64),
            np.ascontiguousarray(xmat[:k], dtype=np.float64),
            np.ascontiguousarray(parents, dtype=np.intp),
            values,
        )
        return self._encode_values(times_ns, values)

    def encode(
        self, times_ns: list[int], translation: FloatArray, rotation_xyzw: FloatArray
    ) -> list[bytes]:
        """Messages for ``k`` instants: translations (k, n, 3) [m], rotations (k, n, 4) as
        x, y, z, w; ``times_ns`` (k integers) are the transform timestamps [ns]."""
        values = np.empty((len(times_ns), self.n, 7), dtype="<f8")
        values[:, :, :3] = translation
        values[:, :, 3:] = rotation_xyzw
        return self._encode_values(times_ns, values)

    def _encode_values(self, times_ns: list[int], values: FloatArray) -> list[bytes]:
        """The messages of ``values`` (k, n, 7): per transform x, y, z and the rotation
        x, y, z, w; in C where the extension is built, else from the templates."""
        k = len(times_ns)
        if self._compiled is not None:
            messages: list[bytes] = self._compiled.encode(
                self._frames, values, np.asarray(times_ns, dtype=np.uint64)
            )
            return messages
        number_bytes = values.view(np.uint8).reshape(k, -1)
        stamps = [_timestamp(t) for t in times_ns]
        out: list[bytes] = [b""] * k
        for ts_len in sorted({len(s) for s in stamps}):
            rows = [i for i, s in enumerate(stamps) if len(s) == ts_len]
            template, num_pos, ts_pos = self._layout(ts_len)
            block = np.empty((len(rows), len(template)), dtype=np.uint8)
            block[:] = template
            block[:, num_pos] = number_bytes[rows]
            if ts_len:
                ts = np.frombuffer(b"".join(stamps[i] for i in rows), dtype=np.uint8)
                block[:, ts_pos] = np.tile(ts.reshape(len(rows), ts_len), (1, self.n))
            for j, i in enumerate(rows):
                out[i] = block[j].tobytes()
        return out


def relative_poses(
    xpos: FloatArray, xquat: FloatArray, xmat: FloatArray, parents: npt.NDArray[np.intp]
) -> tuple[FloatArray, FloatArray]:
    """Pose of bodies 1..nb-1 in their parent's frame, from world poses.

    ``xpos`` (..., nb, 3), ``xquat`` (..., nb, 4) w x y z, ``xmat`` (..., nb, 9) as in
    ``mjData``; ``parents`` (nb - 1,) the parent of each body 1..nb-1. Returns translations
    ``R_p^T (x_c - x_p)`` (..., nb - 1, 3) [m] and rotations ``conj(q_p) q_c`` (..., nb - 1, 4)
    as x, y, z, w.

    Term by term, left to right, one rounding per operation (no BLAS, whose bits depend on
    the machine's kernels): the operations of the compiled encoder's ``poses``
    (``musclerun/_tfencode.c``), so both give the same bits (of finite poses: where one
    gives NaN so does the other, perhaps with another sign).
    """
    dx = xpos[..., 1:, :] - xpos[..., parents, :]
    r = xmat[..., parents, :]
    d0, d1, d2 = dx[..., 0], dx[..., 1], dx[..., 2]
    translation = np.empty(dx.shape)
    for a in range(3):  # (R^T dx)_a = R_0a dx_0 + R_1a dx_1 + R_2a dx_2
        t = r[..., a] * d0
        t += r[..., 3 + a] * d1
        t += r[..., 6 + a] * d2
        translation[..., a] = t
    p, c = xquat[..., parents, :], xquat[..., 1:, :]
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    cw, cx, cy, cz = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
    # the Hamilton product conj(p) c with conj(p) = (pw, -px, -py, -pz), as x, y, z, w
    x = pw * cx
    x -= px * cw
    x -= py * cz
    x += pz * cy
    y = pw * cy
    y += px * cz
    y -= py * cw
    y -= pz * cx
    z = pw * cz
    z -= px * cy
    z += py * cx
    z -= pz * cw
    w = pw * cw
    w += px * cx
    w += py * cy
    w += pz * cz
    rotation = np.stack((x, y, z, w), axis=-1)
    return translation, rotation


class SceneRecorder:
    """Writes ``/scene`` once and the body poses on ``/tf`` (batched).

    :meth:`record` only copies ``xpos``/``xquat``/``xmat`` (~2 us); on :meth:`flush` (the
    caller's, at the latest when the batch is :attr:`full`), the relative poses of the whole
    batch are computed and written at once, so the numpy overhead is paid once per batch.
    Call :meth:`flush` before the log is closed; a crash loses at most the last ``batch``
    samples of ``/tf``.

    Args:
        model: the compiled model being simulated.
        writer: the open log.
        every: control periods between two ``/tf`` samples (the caller's loop counter
            decides when to call :meth:`record`).
        batch: samples per batch.
    """

    def __init__(
        self, model: mujoco.MjModel, writer: LogWriter, every: int, batch: int = 25
    ) -> None:
        self.every, self.batch = every, batch
        self._writer = writer
        nb = model.nbody
        self._parents = np.asarray(model.body_parentid[1:], dtype=np.intp)
        self.encoder = FrameTransformsEncoder(
            [readouts.body_name(model, int(p)) for p in self._parents],
            [readouts.body_name(model, b) for b in range(1, nb)],
        )
        self._xpos = np.empty((batch, nb, 3))
        self._xquat = np.empty((batch, nb, 4))
        self._xmat = np.empty((batch, nb, 9))
        self._t = np.empty(batch)  # the simulation time of each sample [s]
        self.count = 0  # samples taken since the last flush
        scene_id = writer.add_raw_channel(
            SCENE_TOPIC,
            SceneUpdate.DESCRIPTOR.full_name,
            "protobuf",
            file_descriptor_set(SceneUpdate),
            "protobuf",
        )
        self._tf_id = writer.add_raw_channel(
            TF_TOPIC,
            FrameTransforms.DESCRIPTOR.full_name,
            "protobuf",
            file_descriptor_set(FrameTransforms),
            "protobuf",
        )
        writer.write_raw(scene_id, 0, scene_update(model).SerializeToString())

    def record(self, data: mujoco.MjData) -> None:
        """Samples the body poses at ``data.time`` (after ``mj_step1``: that time's
        kinematics). The caller flushes when the batch is :attr:`full`."""
        k = self.count
        self._xpos[k] = data.xpos
        self._xquat[k] = data.xquat
        self._xmat[k] = data.xmat
        self._t[k] = data.time
        self.count = k + 1

    @property
    def full(self) -> bool:
        """Every sample of the batch is taken: :meth:`flush` before the next."""
        return self.count == self.batch

    def buffers(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The batch's arrays xpos (batch, nbody, 3), xquat, xmat and times, which
        :meth:`record` fills (for the compiled step loop, musclerun.steploop)."""
        return self._xpos, self._xquat, self._xmat, self._t

    def flush(self) -> None:
        """Writes the sampled ``/tf`` messages."""
        k = self.count
        if not k:
            return
        times = [round(t * 1e9) for t in self._t[:k].tolist()]
        messages = self.encoder.encode_world(
            times, self._xpos[:k], self._xquat[:k], self._xmat[:k], self._parents
        )
        self._writer.write_raw_many(self._tf_id, times, messages)
        self.count = 0


def scene_every(rate_hz: float, control_dt_s: float) -> int:
    """Control periods between two ``/tf`` samples at ``rate_hz`` [Hz] (at least 1)."""
    return max(1, int(round(1.0 / (rate_hz * control_dt_s))))


def open_scene(
    model: mujoco.MjModel,
    writer: LogWriter | None,
    rate_hz: float,
    control_dt_s: float,
    flush_every: int = 0,
) -> SceneRecorder | None:
    """A :class:`SceneRecorder` on ``writer``, or None (no log, or ``rate_hz == 0``).

    ``/tf`` is sampled every :func:`scene_every` control periods. Meant for robots with a
    free body (:func:`musclerun.scene_after.add_scene` writes the same channels into a
    finished log). ``flush_every``: the control periods between the caller's flushes; a
    batch then holds the samples between two (at most 256; default 25).
    """
    if writer is None or rate_hz <= 0:
        return None
    every = scene_every(rate_hz, control_dt_s)
    batch = min(256, -(-flush_every // every)) if flush_every > 0 else 25
    return SceneRecorder(model, writer, every, batch)
