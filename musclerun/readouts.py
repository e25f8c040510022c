"""Named readouts: reading ``MjData`` by name, and the registry of the logged quantities.

With :mod:`musclerun.model_names` (the model's names to indices, re-exported here) this is
the one place of MuJoCo index arithmetic. Everything else asks by name: the body map
(:mod:`musclerun.bodymap`) finds its muscles, joints, feet and torso with the look-ups
(``find``, ``tendon_actuators``, ...), the
step loop reads muscle lengths in muscle order and leg angles in leg order
(:class:`Readouts`), and the scene, the video, the events and the world ask for the parts
of a model by name (:func:`leg_parts`, :func:`free_obstacles`, :func:`body_geoms`, ...).

The logged quantities are one registry, :data:`READOUTS`: each entry says how its values
are read (a *gather*: which ``MjData`` array, the first flat index of each element and a
sign per element; or a Python read, for what is not one gather, e.g. a geom's contact
force), its width per element and whether it is read at the state or after ``mj_step2``
(:attr:`Readout.applied`). The log's sampler (:class:`musclerun.streams.Sampler`) and with
it the compiled step loop (:func:`musclerun.steploop.compiled_plan`) read every logged
quantity through this registry; a new logged quantity is one entry here and one topic
entry in :data:`musclerun.streams.TOPICS`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import MethodType
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from musclerun.model_names import (
    body_geoms,
    body_name,
    custom_number,
    descends,
    find,
    follow_root,
    free_joints,
    free_obstacles,
    free_start,
    hfield_heights,
    hfield_shape,
    hinge_and_slide_joints,
    joint_range_deg,
    lost_parts,
    mesh_triangles,
    name_of,
    names,
    obstacle_geoms,
    obstacle_layout,
    place_free_body,
    robot_geoms,
    sensor_address,
    tendon_actuators,
    touch_sensor,
    tracking_camera,
    world_suns,
)

if TYPE_CHECKING:
    from musclerun.bodymap import BodyMap

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

# the look-ups by name (musclerun.model_names), for the modules that read through here
__all__ = [
    "find",
    "name_of",
    "names",
    "body_name",
    "tendon_actuators",
    "hinge_and_slide_joints",
    "free_joints",
    "free_start",
    "touch_sensor",
    "sensor_address",
    "custom_number",
    "joint_range_deg",
    "hfield_shape",
    "hfield_heights",
    "mesh_triangles",
    "body_geoms",
    "robot_geoms",
    "descends",
    "obstacle_geoms",
    "obstacle_layout",
    "free_obstacles",
    "place_free_body",
    "lost_parts",
    "world_suns",
    "follow_root",
    "tracking_camera",
]


def leg_parts(body: BodyMap, leg: str, arms: FloatArray) -> dict[str, list]:
    """What losing ``leg`` touches: its muscles (names, actuator ids: those whose moment
    arm ``arms`` (n_muscles, nv) on the leg's lift or swing joint is not 0), and the bodies
    and geoms of its lower leg (the lift joint's body and its descendants)."""
    m = body.model
    i = body.legs.index(leg)
    lift_qpos = int(body.lift_qpos[i])
    swing_qpos = int(body.swing_qpos[i])
    lift_joint = next(j for j in range(m.njnt) if int(m.jnt_qposadr[j]) == lift_qpos)
    swing_joint = next(j for j in range(m.njnt) if int(m.jnt_qposadr[j]) == swing_qpos)
    dofs = [int(m.jnt_dofadr[lift_joint]), int(m.jnt_dofadr[swing_joint])]
    muscles = [k for k in range(len(body.muscle_names)) if np.any(np.abs(arms[k, dofs]) > 1e-9)]
    top = int(m.jnt_bodyid[lift_joint])
    bodies = [b for b in range(m.nbody) if descends(m, b, top)]
    geoms = [g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in bodies]
    return {
        "muscles": [body.muscle_names[k] for k in muscles],
        "actuators": [int(body.actuator_ids[k]) for k in muscles],
        "bodies": bodies,
        "geoms": geoms,
        "lower_leg": [name_of(m, "body", b) or str(b) for b in bodies],
    }


def other_joints(body: BodyMap) -> list[str]:
    """The bodies with a joint that is neither the torso's free joint nor a hinge or slide
    joint of the body map, each as ``name (kind joint)``, once."""
    m = body.model
    logged = {int(j) for j in body.joint_ids}
    out = []
    for j in range(m.njnt):
        joint = m.joint(j)
        if j in logged or (
            int(joint.bodyid[0]) == body.root_id
            and int(joint.type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
        ):
            continue
        name = m.body(int(joint.bodyid[0])).name or f"body{int(joint.bodyid[0])}"
        kind = mujoco.mjtJoint(int(joint.type[0])).name.removeprefix("mjJNT_").lower()
        out.append(f"{name} ({kind} joint)")
    return list(dict.fromkeys(out))


# ------------------------------------------------------------------ the logged quantities


@dataclass(frozen=True)
class Gather:
    """One gather from an ``MjData`` array: ``source[index]``, the concatenation of the
    quantities ``parts`` (quantity name, number of values), in order; a quantity in ``signs``
    is its part multiplied by that sign per value (a leg angle whose joint turns the other
    way). ``applied``: read after ``mj_step2``."""

    source: FloatArray  # a flat view of the MjData array (valid for the life of the data)
    index: IntArray
    parts: tuple[tuple[str, int], ...]
    signs: dict[str, FloatArray]
    applied: bool = False


@dataclass(frozen=True)
class Readout:
    """How one logged quantity is read (an entry of :data:`READOUTS`).

    Attributes:
        quantity: the sample quantity (:attr:`musclerun.streams.Topic.fields` name it).
        width: values per element of the topic's body part (3 for a position x, y, z).
        applied: read after ``mj_step2`` (a force MuJoCo applied from the state), else at
            the state before the step.
        array: the ``MjData`` array a gather reads ('' for a Python read only).
        start: the body map -> the first flat index in ``array`` of each element's values
            (an element's values are ``start .. start + width - 1``), or None when this
            body's quantity is not that gather (then ``read`` reads it).
        sign: the body map -> a sign per element, or None (no sign).
        read: a Python read, a method of :class:`Readouts` (values of shape
            (n_elements * width,)).
    """

    quantity: str
    width: int = 1
    applied: bool = False
    array: str = ""
    start: Callable[[BodyMap], ArrayLike | None] | None = None
    sign: Callable[[BodyMap], FloatArray | None] | None = None
    read: Callable[[Readouts], FloatArray] | None = None

    def index(self, body: BodyMap) -> IntArray | None:
        """The flat indices into :attr:`array` of the values, in order; None: not a gather."""
        starts = None if self.start is None else self.start(body)
        if starts is None:
            return None
        s = np.asarray(starts, dtype=np.intp).reshape(-1, 1)
        return (s + np.arange(self.width, dtype=np.intp)).reshape(-1)


# ------------------------------------------------------------------ reading MjData


class Readouts:
    """The body map's readouts of one ``MjData``: muscle lengths in muscle order, leg
    angles in leg order, the torso's pose, foot and obstacle forces."""

    def __init__(self, body: BodyMap, data: mujoco.MjData) -> None:
        self.body, self.model, self.data = body, body.model, data
        self._tendons, self._actuators = body.tendon_ids, body.actuator_ids

    def muscle_lengths(self) -> FloatArray:
        """Muscle (tendon) lengths s [m], shape (n_muscles,)."""
        return np.asarray(self.data.ten_length[self._tendons])

    def muscle_velocities(self) -> FloatArray:
        """Muscle length rates ds/dt [m/s], shape (n_muscles,)."""
        return np.asarray(self.data.ten_velocity[self._tendons])

    def muscle_forces(self) -> FloatArray:
        """Muscle forces [N], shape (n_muscles,); <= 0 means pulling."""
        return np.asarray(self.data.actuator_force[self._actuators])

    def set_targets(self, target_m: FloatArray) -> None:
        """Set the muscle target lengths s_t [m] (the actuators' controls)."""
        self.data.ctrl[self._actuators] = target_m

    def joint_positions(self) -> FloatArray:
        """Hinge/slide joint positions [rad or m], shape (n_joints,)."""
        return np.asarray(self.data.qpos[self.body.joint_qpos])

    def joint_velocities(self) -> FloatArray:
        """Hinge/slide joint velocities [rad/s or m/s], shape (n_joints,)."""
        return np.asarray(self.data.qvel[self.body.joint_dof])

    def protraction(self) -> FloatArray:
        """Leg swing angles [rad], positive = foot forward, shape (n_legs,)."""
        q = np.asarray(self.data.qpos[self.body.swing_qpos])
        return q if self.body.swing_sign is None else q * self.body.swing_sign

    def lift(self) -> FloatArray:
        """Leg lift angles [rad], positive = foot up, shape (n_legs,)."""
        q = np.asarray(self.data.qpos[self.body.lift_qpos])
        return q if self.body.lift_sign is None else q * self.body.lift_sign

    def torso_position(self) -> FloatArray:
        """Torso position in the world [m], shape (3,)."""
        b = self.body
        if b.torso_by_frame:
            return np.asarray(self.data.xpos[b.torso_id])
        assert b.free_qpos is not None
        return np.asarray(self.data.qpos[b.free_qpos : b.free_qpos + 3])

    def torso_quat(self) -> FloatArray:
        """Torso orientation quaternion (w, x, y, z), shape (4,)."""
        b = self.body
        if b.torso_by_frame:
            return np.asarray(self.data.xquat[b.torso_id])
        assert b.free_qpos is not None
        return np.asarray(self.data.qpos[b.free_qpos + 3 : b.free_qpos + 7])

    def torso_up_z(self) -> float:
        """z component of the torso's up axis (1 upright, < 0 tipped over)."""
        assert self.body.torso_id is not None
        return float(self.data.xmat[self.body.torso_id][8])

    def push_torso(self, force_N: ArrayLike | None) -> None:
        """Apply the force [N] (3,) at the torso's centre of mass; None: clear the force and
        torque applied there."""
        torso = self.body.torso_id
        if force_N is None:
            self.data.xfrc_applied[torso, :] = 0.0
        else:
            self.data.xfrc_applied[torso, :3] = force_N

    def foot_forces(self) -> FloatArray:
        """Foot normal contact forces [N] (touch sensors, or a foot geom's contacts),
        shape (n_feet,)."""
        b = self.body
        if not b.foot_geoms:
            return np.asarray(self.data.sensordata[b.foot_sensor_adr])
        forces = np.zeros(len(b.foot_names))
        touch = b.foot_sensor_adr >= 0
        forces[touch] = self.data.sensordata[b.foot_sensor_adr[touch]]
        for i, geom in b.foot_geoms:
            forces[i] = self._geom_normal_force(geom)
        return forces

    def _geom_normal_force(self, geom: int) -> float:
        """Sum of the normal forces of the contacts a geom is in [N]."""
        m, d = self.model, self.data
        total, f6 = 0.0, np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 == geom or c.geom2 == geom:
                mujoco.mj_contactForce(m, d, i, f6)
                total += float(f6[0])
        return total

    def obstacle_forces(self) -> FloatArray:
        """Normal force of the robot's contacts with each obstacle [N], shape (n_obstacles,)."""
        b = self.body
        forces = np.zeros(len(b.obstacle_geoms))
        if not b.obstacle_geoms:
            return forces
        m, d = self.model, self.data
        index = {g: i for i, g in enumerate(b.obstacle_geoms)}
        f6 = np.zeros(6)
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            i = index.get(g1, index.get(g2))
            other = g2 if g1 in index else g1
            if i is None or not b.robot_geom[other]:
                continue
            mujoco.mj_contactForce(m, d, c, f6)
            forces[i] += float(f6[0])
        return forces

    def obstacle_positions(self) -> FloatArray:
        """Centre of each obstacle in the world [m], shape (3 * n_obstacles,): x, y, z of
        the first, then of the second, ..."""
        return np.asarray(self.data.geom_xpos[self.body.obstacle_geoms]).ravel()

    def plan(
        self, quantities: Sequence[str]
    ) -> tuple[list[Gather], list[tuple[str, Callable[[], FloatArray], bool]]]:
        """How to read ``quantities`` (names of :data:`READOUTS`) for the logging loop: the
        gathers (one per ``MjData`` array and read time, its quantities in registry order:
        one numpy call per gather instead of one per readout) and the Python reads
        ``(quantity, read, applied)`` of those that are not a gather for this body."""
        wanted = set(quantities)
        groups: dict[tuple[str, bool], list[tuple[Readout, IntArray]]] = {}
        reads: list[tuple[str, Callable[[], FloatArray], bool]] = []
        for r in READOUTS.values():
            if r.quantity not in wanted:
                continue
            index = r.index(self.body)
            if index is None:
                assert r.read is not None, f"readout {r.quantity} has neither gather nor read"
                reads.append((r.quantity, MethodType(r.read, self), r.applied))
            else:
                groups.setdefault((r.array, r.applied), []).append((r, index))
        gathers = []
        for (array, applied), items in groups.items():
            signs = {}
            for r, _ in items:
                sign = None if r.sign is None else r.sign(self.body)
                if sign is not None:
                    signs[r.quantity] = np.repeat(np.asarray(sign, dtype=float), r.width)
            gathers.append(
                Gather(
                    np.asarray(getattr(self.data, array)).reshape(-1),
                    np.concatenate([i for _, i in items]),
                    tuple((r.quantity, i.size) for r, i in items),
                    signs,
                    applied,
                )
            )
        return gathers, reads

    def set_pose(
        self,
        joint_positions: FloatArray | None = None,
        torso_position: FloatArray | None = None,
        torso_quat: FloatArray | None = None,
    ) -> None:
        """Set the positions of the state from logged readouts: the inverse of
        :meth:`joint_positions`, :meth:`torso_position` and :meth:`torso_quat` (either may be
        None: left as they are). A torso that is not the free joint's body is placed by
        moving the free body so that the torso's frame is the given one. Velocities are not
        touched; run ``mj_fwdPosition`` (or ``mj_kinematics``) afterwards.
        """
        b, d = self.body, self.data
        if joint_positions is not None:
            d.qpos[b.joint_qpos] = joint_positions
        if torso_position is None or torso_quat is None or b.free_qpos is None:
            return
        q = b.free_qpos
        if not b.torso_by_frame:
            d.qpos[q : q + 3] = torso_position
            d.qpos[q + 3 : q + 7] = torso_quat
            return
        d.qpos[q : q + 3] = 0.0  # free body at the origin: the torso's frame relative to it
        d.qpos[q + 3 : q + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(self.model, d)
        rel_pos = np.array(d.xpos[b.torso_id])
        rel_inv = np.empty(4)
        mujoco.mju_negQuat(rel_inv, np.array(d.xquat[b.torso_id]))
        root_quat, offset = np.empty(4), np.empty(3)
        mujoco.mju_mulQuat(root_quat, np.asarray(torso_quat, dtype=float), rel_inv)
        mujoco.mju_rotVecQuat(offset, rel_pos, root_quat)
        d.qpos[q : q + 3] = np.asarray(torso_position, dtype=float) - offset
        d.qpos[q + 3 : q + 7] = root_quat

    def warning_count(self) -> int:
        """Total number of MuJoCo warnings raised so far (cheap; for the step loop)."""
        return int(self.data.warning.number.sum())

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far, by name (only those with a non-zero count)."""
        counts = self.data.warning.number
        return {
            name: int(counts[int(w)])
            for name, w in mujoco.mjtWarning.__members__.items()
            if name != "mjNWARNING" and counts[int(w)]
        }


# ------------------------------------------------------------------ the registry


def _torso_qpos(offset: int) -> Callable[[BodyMap], ArrayLike | None]:
    """The torso's qpos address + ``offset``, when the torso is the free joint's body."""

    def start(b: BodyMap) -> ArrayLike | None:
        if b.free_qpos is None or b.torso_by_frame:
            return None
        return [b.free_qpos + offset]

    return start


def _touch_feet(b: BodyMap) -> ArrayLike | None:
    return None if b.foot_geoms else b.foot_sensor_adr


READOUTS: dict[str, Readout] = {
    r.quantity: r
    for r in (
        Readout("velocity", array="ten_velocity", start=lambda b: b.tendon_ids),
        Readout("force", applied=True, array="actuator_force", start=lambda b: b.actuator_ids),
        Readout("joint_position", array="qpos", start=lambda b: b.joint_qpos),
        Readout("joint_velocity", array="qvel", start=lambda b: b.joint_dof),
        Readout(
            "protraction", array="qpos", start=lambda b: b.swing_qpos, sign=lambda b: b.swing_sign
        ),
        Readout("lift", array="qpos", start=lambda b: b.lift_qpos, sign=lambda b: b.lift_sign),
        Readout(
            "torso_position",
            3,
            array="qpos",
            start=_torso_qpos(0),
            read=Readouts.torso_position,
        ),
        Readout("torso_quat", 4, array="qpos", start=_torso_qpos(3), read=Readouts.torso_quat),
        Readout(
            "foot_force",
            applied=True,
            array="sensordata",
            start=_touch_feet,
            read=Readouts.foot_forces,
        ),
        Readout("obstacle_force", applied=True, read=Readouts.obstacle_forces),
        Readout("obstacle_position", 3, read=Readouts.obstacle_positions),
    )
}
