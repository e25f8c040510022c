"""The body map: which parts of a compiled model are the robot's muscles, joints, legs,
feet, torso and obstacles, by name and role.

Model conventions (see ``models/``):

- a *muscle* is an actuator on a tendon (its name is the actuator's);
- a *leg* has hinges ``<leg>_lift`` (positive = foot up) and ``<leg>_swing`` (positive =
  foot forward, protraction) on both sides of the body, and a touch sensor ``<leg>_foot``;
- a robot with a free joint has a *torso*: the body of that joint.

An experiment's ``body:`` section (:class:`~musclerun.config.BodyConfig`) replaces any of
these conventions for a model of another make: muscles as tendon names or glob patterns,
legs by their joints (with a sign), foot (a touch sensor or a geom, whose contacts' normal
forces are summed) and muscles by role, the torso by name. The map holds the MuJoCo ids
and addresses it found (:mod:`musclerun.readouts` looks them up by name and reads them).
"""

from __future__ import annotations

import fnmatch
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from musclerun import model_names as ro
from musclerun.config import BodyConfig
from musclerun.errors import ModelError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int_]
LEG_ORDER = ("L1", "L2", "L3", "R1", "R2", "R3")
OBSTACLE_PREFIX = "musclerun_obstacle_"  # geoms musclerun.world adds


def muscle_tendons(model: mujoco.MjModel, patterns: Sequence[str], label: str) -> list[int]:
    """Tendon ids of ``body.muscles`` (names or glob patterns, in order, no repeats)."""
    names = ro.names(model, "tendon")
    chosen: list[int] = []
    for pattern in patterns:
        hits = [t for t, n in enumerate(names) if fnmatch.fnmatchcase(n, pattern)]
        if not hits:
            raise ModelError(
                f"{label}: body.muscles: no tendon matches '{pattern}'; tendons: "
                f"{', '.join(names) or 'none'}"
            )
        chosen += [t for t in hits if t not in chosen]
    return chosen


class BodyMap:
    """The muscles, joints, legs, feet, torso and obstacles of a compiled ``model``.

    Attributes (arrays of ids and addresses in the order of their names):
        muscle_names, tendon_ids, actuator_ids: the muscles (n_muscles,).
        joint_names, joint_ids, joint_qpos, joint_dof: the hinge and slide joints.
        legs, lift_qpos, swing_qpos, lift_sign, swing_sign: the legs (signs None: all +1).
        foot_names, foot_sensor_adr, foot_geoms: the feet (touch sensor addresses, -1 for
            a foot geom; ``(foot index, geom id)`` of each foot geom).
        torso_id, torso_name, torso_by_frame, root_id, free_qpos: the torso (the free
            joint's body unless ``body.torso`` names another: ``torso_by_frame``).
        obstacle_names, obstacle_geoms, robot_geom: a built world's obstacles, and per geom
            whether it is the robot's.
        mass_kg, body_length_m: the model's mass and its body length.
    """

    tendon_ids: IntArray
    actuator_ids: IntArray
    muscle_names: list[str]
    joint_qpos: IntArray
    joint_dof: IntArray
    legs: list[str]
    lift_qpos: IntArray
    swing_qpos: IntArray
    lift_sign: FloatArray | None
    swing_sign: FloatArray | None
    foot_names: list[str]
    foot_sensor_adr: IntArray
    foot_geoms: list[tuple[int, int]]

    def __init__(self, model: mujoco.MjModel, config: BodyConfig, path: Path) -> None:
        self.model, self.path = model, path
        self._map_muscles(config)
        self._check_antagonists(config)
        m = model
        self.joint_ids = ro.hinge_and_slide_joints(m)
        self.joint_names = [ro.name_of(m, "joint", j) for j in self.joint_ids]
        self.joint_qpos = m.jnt_qposadr[self.joint_ids]
        self.joint_dof = m.jnt_dofadr[self.joint_ids]
        self._map_torso(config)
        self.leg_muscles: dict[str, dict[str, str]] = {}
        if config.legs is not None:
            self._map_legs(config)
        else:
            self._find_legs()
        self.mass_kg = float(np.sum(m.body_mass))
        self.body_length_m = (
            float(config.body_length_m)
            if config.body_length_m is not None
            else ro.custom_number(m, "body_length_m")
        )
        if not np.isfinite(self.body_length_m) and self.torso_id is not None:
            self.body_length_m = self._torso_length_x()
        self._find_obstacles()

    def _map_muscles(self, cfg: BodyConfig) -> None:
        """Muscles from ``body.muscles`` then ``body.auto_muscles``' tendons, else every
        actuated tendon (the auto ones among them)."""
        m, path = self.model, self.path
        if cfg.muscles:
            auto = cfg.auto_muscles
            joints = [ro.name_of(m, "joint", j) for j in ro.hinge_and_slide_joints(m)]
            patterns = [*cfg.muscles, *(auto.tendon_names(joints) if auto else [])]
            tendons = muscle_tendons(m, patterns, str(path))
            actuators = ro.tendon_actuators(m)
            if any(t not in actuators for t in tendons):
                raise ModelError(f"{path}: body.muscles: a muscle tendon has no actuator")
            self.tendon_ids = np.array(tendons, dtype=int)
            self.actuator_ids = np.array([actuators[t] for t in tendons], dtype=int)
            self.muscle_names = [ro.name_of(m, "tendon", t) for t in tendons]
            return
        act_ids = [
            i for i in range(m.nu) if m.actuator_trntype[i] == int(mujoco.mjtTrn.mjTRN_TENDON)
        ]
        if not act_ids:
            raise ModelError(f"{path}: the model has no tendon actuators (muscles)")
        self.actuator_ids = np.array(act_ids)
        self.tendon_ids = np.array([m.actuator_trnid[i, 0] for i in act_ids])
        self.muscle_names = [ro.name_of(m, "actuator", i) for i in act_ids]

    def _check_antagonists(self, cfg: BodyConfig) -> None:
        """Every name of ``body.antagonists`` is a muscle (the analysis pairs them)."""
        for name in (n for pair in cfg.antagonists or [] for n in pair):
            if name not in self.muscle_names:
                raise ModelError(
                    f"{self.path}: body.antagonists: '{name}' is not a muscle; muscles: "
                    f"{', '.join(self.muscle_names)}"
                )

    def _map_torso(self, cfg: BodyConfig) -> None:
        """The free joint's body, or ``body.torso``."""
        m = self.model
        free = ro.free_joints(m)
        self.free_qpos: int | None = int(m.jnt_qposadr[free[0]]) if free else None
        self.root_id: int | None = int(m.jnt_bodyid[free[0]]) if free else None  # free body
        self.torso_id: int | None = self.root_id
        self.torso_by_frame = False  # True: the torso is not the free joint's body
        if cfg.torso is not None:
            tid = ro.find(m, "body", cfg.torso)
            if tid < 0:
                bodies = [ro.name_of(m, "body", b) for b in range(1, m.nbody)]
                raise ModelError(
                    f"{self.path}: body.torso: no body '{cfg.torso}'; bodies: {', '.join(bodies)}"
                )
            self.torso_by_frame = tid != self.torso_id
            self.torso_id = tid
        self.torso_name = (
            ro.name_of(m, "body", self.torso_id) if self.torso_id is not None else None
        )

    def _map_legs(self, cfg: BodyConfig) -> None:
        """Legs, their joints (with signs), feet and muscles from ``body.legs``."""
        m, path = self.model, self.path
        assert cfg.legs is not None
        qpos_of = dict(zip(self.joint_names, self.joint_qpos, strict=True))
        self.legs = list(cfg.legs)
        lift: list[int] = []
        swing: list[int] = []
        lift_sign: list[float] = []
        swing_sign: list[float] = []
        names, adr = [], []
        self.foot_geoms = []
        for leg, spec in cfg.legs.items():
            for role, ref, qs, signs in (
                ("protraction", spec.protraction, swing, swing_sign),
                ("lift", spec.lift, lift, lift_sign),
            ):
                joint, sign = (ref, 1) if isinstance(ref, str) else (ref.joint, ref.sign)
                if joint not in qpos_of:
                    raise ModelError(
                        f"{path}: body.legs.{leg}.{role}: no hinge or slide joint '{joint}'; "
                        f"joints: {', '.join(self.joint_names)}"
                    )
                qs.append(int(qpos_of[joint]))
                signs.append(float(sign))
            if spec.foot is not None:
                touch = ro.touch_sensor(m, spec.foot)
                gid = ro.find(m, "geom", spec.foot)
                if touch is not None:
                    names.append(leg)
                    adr.append(touch)
                elif gid >= 0:
                    self.foot_geoms.append((len(names), gid))
                    names.append(leg)
                    adr.append(-1)
                else:
                    geoms = ro.names(m, "geom")
                    raise ModelError(
                        f"{path}: body.legs.{leg}.foot: no touch sensor or geom '{spec.foot}'; "
                        f"geoms: {', '.join(g for g in geoms if g)}"
                    )
            for role, muscle in spec.muscles.items():
                if muscle not in self.muscle_names:
                    raise ModelError(
                        f"{path}: body.legs.{leg}.muscles.{role}: '{muscle}' is not a muscle; "
                        f"muscles: {', '.join(self.muscle_names)}"
                    )
            self.leg_muscles[leg] = dict(spec.muscles)
        self.lift_qpos = np.array(lift, dtype=int)
        self.swing_qpos = np.array(swing, dtype=int)
        self.lift_sign = None if all(v == 1.0 for v in lift_sign) else np.array(lift_sign)
        self.swing_sign = None if all(v == 1.0 for v in swing_sign) else np.array(swing_sign)
        self.foot_names = names
        self.foot_sensor_adr = np.array(adr, dtype=int)

    def _find_legs(self) -> None:
        """Legs, joints and feet by the conventions (module docstring)."""
        names = set(self.joint_names)
        legs = [n[: -len("_lift")] for n in self.joint_names if n.endswith("_lift")]
        legs = [leg for leg in legs if f"{leg}_swing" in names]
        known = [leg for leg in LEG_ORDER if leg in legs]
        self.legs = known + [leg for leg in legs if leg not in known]
        by_name = dict(zip(self.joint_names, self.joint_qpos, strict=True))
        self.lift_qpos = np.array([by_name[f"{leg}_lift"] for leg in self.legs], dtype=int)
        self.swing_qpos = np.array([by_name[f"{leg}_swing"] for leg in self.legs], dtype=int)
        self.lift_sign = None
        self.swing_sign = None
        feet = [(leg, ro.sensor_address(self.model, f"{leg}_foot")) for leg in self.legs]
        self.foot_names = [leg for leg, adr in feet if adr is not None]
        self.foot_sensor_adr = np.array([adr for _, adr in feet if adr is not None], dtype=int)
        self.foot_geoms = []

    def _find_obstacles(self) -> None:
        """Obstacles of a built world (``musclerun_obstacle_<i>`` geoms, musclerun.world) and
        the robot's geoms (those of the free body's subtree), for the contact readouts."""
        m = self.model
        self.obstacle_names, self.obstacle_geoms = ro.obstacle_geoms(m, OBSTACLE_PREFIX)
        robot = np.zeros(m.nbody, dtype=bool)
        if self.root_id is not None:
            for b in range(m.nbody):
                robot[b] = b > 0 and ro.descends(m, b, self.root_id)
        self.robot_geom = robot[np.asarray(m.geom_bodyid)]

    def _torso_length_x(self) -> float:
        """Extent of the torso's geoms along its x axis [m] (axis-aligned boxes)."""
        m = self.model
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == self.torso_id]
        if not geoms:
            return float("nan")
        lo = min(m.geom_pos[g][0] + m.geom_aabb[g][0] - m.geom_aabb[g][3] for g in geoms)
        hi = max(m.geom_pos[g][0] + m.geom_aabb[g][0] + m.geom_aabb[g][3] for g in geoms)
        return float(hi - lo)

    def muscle_index(self, name: str) -> int:
        """Position of a muscle in muscle order; ModelError lists the valid names."""
        try:
            return self.muscle_names.index(name)
        except ValueError:
            raise ModelError(
                f"{self.path}: no muscle '{name}'; muscles: {', '.join(self.muscle_names)}"
            ) from None

    def leg_muscle(self, leg: str, role: str) -> str:
        """The muscle of ``leg`` with ``role`` (e.g. ``up``): from ``body.legs`` or
        ``<leg>_<role>`` by the conventions."""
        return self.leg_muscles.get(leg, {}).get(role, f"{leg}_{role}")

    def muscle_tendon_ids(self, names: Sequence[str]) -> list[int | None]:
        """The tendon id of each named muscle (None for a name that is not a muscle)."""
        index = {n: i for i, n in enumerate(self.muscle_names)}
        return [None if n not in index else int(self.tendon_ids[index[n]]) for n in names]
