"""The robot body: MJCF loading, muscle set-up and named readouts.

This module is the only place that knows MuJoCo's indexing. Controllers see muscle
lengths in muscle order, the analysis sees leg angles by leg name.

Model conventions (see ``models/``):

- a *muscle* is a ``general`` actuator on a spatial tendon of the same name; musclerun
  sets its gain, bias and force range from the experiment so that MuJoCo evaluates the
  paper's force law at every physics step:
  ``F = K_s/span * ctrl - K_s/span * s - gamma ds/dt``, clamped to ``[-F_max, 0]``
  (pull-only: a negative tendon force shortens the tendon), with ``ctrl = s_t``;
- a *leg* has hinges ``<leg>_lift`` (positive = foot up) and ``<leg>_swing`` (positive =
  foot forward, protraction) on both sides of the body, and a touch sensor ``<leg>_foot``;
- a robot with a free joint has a *torso*: the body of that joint.

An experiment's ``body:`` section (:class:`~musclerun.config.BodyConfig`) replaces any of
these conventions for a model of another make: muscles as tendon names or glob patterns
(a muscle tendon without an actuator gets one, added with ``mujoco.MjSpec``:
:func:`with_muscle_actuators`), legs by their joints (with a sign), foot (a touch sensor or
a geom, whose contacts' normal forces are summed) and muscles by role, the torso by name.

Muscle length range ``s_min``/``s_max``: every joint that moves a tendon is swept over its
range with ``mj_fwdPosition`` (a grid over the joints the tendon spans, 41 points each)
and the tendon length extremes are taken. This is kinematic only: gravity and contacts
play no part, unlike MuJoCo's simulation-based ``mj_setLengthRange``.
"""

from __future__ import annotations

import copy
import fnmatch
import hashlib
import itertools
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from musclerun.config import BodyConfig
from musclerun.errors import ModelError, one_line

FloatArray = NDArray[np.float64]
LEG_ORDER = ("L1", "L2", "L3", "R1", "R2", "R3")
OBSTACLE_PREFIX = "musclerun_obstacle_"  # geoms musclerun.world adds
SWEEP_POINTS = 41
LENGTH_RANGE_CACHE = 16  # models whose muscle length ranges a process keeps
_LENGTH_RANGES: dict[
    tuple[str, tuple[int, ...]], tuple[NDArray[np.float64], NDArray[np.float64]]
] = {}
MODEL_CACHE = 8  # model files a process keeps compiled (load_model)


@dataclass(frozen=True)
class MuscleSetup:
    """Per-muscle force-law parameters, arrays of shape (n_muscles,)."""

    K_s_N: FloatArray
    gamma_N_s_per_m: FloatArray
    F_max_N: FloatArray


@dataclass(frozen=True)
class ModelSource:
    """The MJCF text a run compiles and logs, with the asset files it references.

    ``assets`` maps each file name as the MJCF writes it (``<mesh file="...">``, textures,
    heightfields, skins) to its bytes; MuJoCo resolves the names from this map, so the
    model compiles without its folder.
    """

    xml: str
    assets: dict[str, bytes]

    def digest(self) -> str:
        """SHA-256 of the text and the assets: equal digests, equal models."""
        h = hashlib.sha256(self.xml.encode())
        for name in sorted(self.assets):
            h.update(name.encode())
            h.update(hashlib.sha256(self.assets[name]).digest())
        return h.hexdigest()

    def compile(self, label: Path | str) -> mujoco.MjModel:
        """Compile the model; ModelError names ``label`` (the file or log it came from)."""
        try:
            return mujoco.MjModel.from_xml_string(self.xml, self.assets or None)
        except ValueError as err:
            msg = one_line(err)
            raise ModelError(f"{label}: MuJoCo could not compile the model: {msg}") from None


def _asset_files(
    spec: mujoco.MjSpec, model_dir: Path, read: dict[Path, bytes] | None = None
) -> dict[str, bytes]:
    """Bytes of every file a model's meshes, textures, heightfields and skins reference
    (``read`` gets each file read, by path; a name with no file is left out of both)."""
    found: dict[str, bytes] = {}
    groups = (
        (spec.meshes, spec.meshdir),
        (spec.hfields, spec.meshdir),
        (spec.skins, spec.meshdir),
        (spec.textures, spec.texturedir),
    )
    for elements, folder in groups:
        for element in elements:
            name = str(getattr(element, "file", "") or "")
            if not name or name in found:
                continue
            for candidate in (model_dir / folder / name, model_dir / name, Path(name)):
                if candidate.is_file():
                    found[name] = candidate.read_bytes()
                    if read is not None:
                        read[candidate] = found[name]
                    break
    return found


def _asset_names(spec: mujoco.MjSpec) -> set[str]:
    """The file names a model's meshes, heightfields, skins and textures reference."""
    elements = (*spec.meshes, *spec.hfields, *spec.skins, *spec.textures)
    return {str(getattr(e, "file", "") or "") for e in elements} - {""}


@dataclass(frozen=True)
class _LoadedModel:
    """A model file as :func:`load_model` read and compiled it (the process's cache)."""

    source: ModelSource
    model: mujoco.MjModel  # never simulated: load_model hands out copies
    files: tuple[tuple[Path, bytes], ...]  # the asset files read, with their bytes


# (resolved path, text) -> the file compiled as written; only for a file whose every
# referenced asset file was found and that names no other files (includes, attached models,
# cube-map faces), so that the text and those files are all the compiled model depends on
# (they are compared on every hit)
_MODELS: dict[tuple[str, str], _LoadedModel] = {}
_OTHER_FILES = re.compile(r"<include\b|<model\b|\bfile\w+\s*=")


def _cached_model(key: tuple[str, str]) -> tuple[ModelSource, mujoco.MjModel] | None:
    """A copy of the model compiled from the same text, if its asset files are unchanged."""
    hit = _MODELS.get(key)
    if hit is None:
        return None
    for path, data in hit.files:
        try:
            if path.read_bytes() != data:
                return None
        except OSError:
            return None
    return ModelSource(hit.source.xml, dict(hit.source.assets)), copy.copy(hit.model)


def length_ranges() -> dict[tuple[str, tuple[int, ...]], tuple[FloatArray, FloatArray]]:
    """The muscle length ranges this process has swept (:meth:`Body.length_range`), for
    :func:`seed_length_ranges` in another process: a sweep's pool workers get the ranges
    its check already swept in the parent (a few hundred bytes; the sweep took about
    15 ms per model in each worker's first run)."""
    return dict(_LENGTH_RANGES)


def seed_length_ranges(
    ranges: Mapping[tuple[str, tuple[int, ...]], tuple[FloatArray, FloatArray]],
) -> None:
    """Adds another process's :func:`length_ranges` to this process's cache. A range is
    keyed by the compiled model's digest and the muscles' tendons, so it is used only for
    the model it was swept on; ranges already here stay."""
    for key, value in ranges.items():
        if key not in _LENGTH_RANGES and len(_LENGTH_RANGES) < LENGTH_RANGE_CACHE:
            _LENGTH_RANGES[key] = value


def model_source(path: Path) -> ModelSource:
    """The model a run simulates and logs: the file as written, or flattened when it includes
    (:func:`load_model` without the compiled model)."""
    return load_model(path)[0]


def load_model(path: Path) -> tuple[ModelSource, mujoco.MjModel]:
    """The model a run simulates and logs, and the model compiled from it.

    The source is the file as written, or flattened when it includes.

    A model that compiles from its own text (with the asset files it names) is used as
    written: no float is rounded. A model that ``<include>``s other files is flattened by
    ``mujoco.MjSpec`` into one document, so the log carries everything needed to rebuild
    it. Raises ModelError naming the file when it is missing, unreadable or does not compile.
    """
    if not path.is_file():
        what = "is a directory, not a model file" if path.is_dir() else "model file not found"
        raise ModelError(f"{path}: {what}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ModelError(f"{path}: cannot read the model as UTF-8 text ({err})") from None
    key = (str(path.resolve()), text)
    cached = _cached_model(key)
    if cached is not None:
        return cached
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as err:
        msg = one_line(err)
        raise ModelError(f"{path}: MuJoCo could not read the model: {msg}") from None
    read: dict[Path, bytes] = {}
    assets = _asset_files(spec, path.resolve().parent, read)
    as_written = ModelSource(text, assets)
    try:
        compiled = as_written.compile(path)
    except ModelError as err:
        first = err
    else:
        if not _OTHER_FILES.search(text) and len(assets) == len(_asset_names(spec)):
            if len(_MODELS) >= MODEL_CACHE:
                _MODELS.pop(next(iter(_MODELS)))
            _MODELS[key] = _LoadedModel(
                ModelSource(text, dict(assets)), copy.copy(compiled), tuple(read.items())
            )
        return as_written, compiled
    try:
        flat = ModelSource(str(spec.to_xml()), assets)
        return flat, flat.compile(path)
    except (ValueError, ModelError):
        raise first from None


def _tendon_actuators(model: mujoco.MjModel) -> dict[int, int]:
    """Tendon id -> the first actuator that drives that tendon."""
    out: dict[int, int] = {}
    for a in range(model.nu):
        if model.actuator_trntype[a] == int(mujoco.mjtTrn.mjTRN_TENDON):
            out.setdefault(int(model.actuator_trnid[a, 0]), a)
    return out


def muscle_tendons(model: mujoco.MjModel, patterns: Sequence[str], label: str) -> list[int]:
    """Tendon ids of ``body.muscles`` (names or glob patterns, in order, no repeats)."""
    names = [_name(model, mujoco.mjtObj.mjOBJ_TENDON, t) for t in range(model.ntendon)]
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


def with_muscle_actuators(
    source: ModelSource, model: mujoco.MjModel, patterns: Sequence[str] | None, label: Path | str
) -> tuple[ModelSource, mujoco.MjModel]:
    """The model with musclerun's pull-only actuator on every muscle tendon that has none.

    ``model`` is ``source`` compiled. The actuators are added with ``mujoco.MjSpec`` (named
    after their tendon; gain, bias and force range are set from the experiment when the run
    starts), and the model is written out again: the result, and its compiled model, is what
    the run simulates and logs. Without missing actuators both are returned as they are.
    """
    if not patterns:
        return source, model
    tendons = muscle_tendons(model, patterns, str(label))
    actuated = _tendon_actuators(model)
    missing = [t for t in tendons if t not in actuated]
    if not missing:
        return source, model
    spec = mujoco.MjSpec.from_string(source.xml, assets=source.assets or None)
    taken = {_name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(model.nu)}
    for t in missing:
        tendon = _name(model, mujoco.mjtObj.mjOBJ_TENDON, t)
        act = spec.add_actuator()
        act.name = tendon if tendon not in taken else f"{tendon}_muscle"
        act.trntype = mujoco.mjtTrn.mjTRN_TENDON
        act.target = tendon
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.ctrllimited = 0
        act.forcelimited = 1
        act.forcerange = [-1.0, 0.0]  # placeholders: configure_muscles sets the force law
    built = ModelSource(str(spec.to_xml()), source.assets)
    return built, built.compile(label)


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, obj, i) or ""


@dataclass(frozen=True)
class Gather:
    """One gather from an ``MjData`` array: ``source[index]``, the concatenation of the
    readouts ``parts`` (quantity name, number of values), in order; a quantity in ``signs``
    is its part multiplied by that sign per element (a leg angle whose joint turns the other
    way). See :meth:`Body.gathers`."""

    source: FloatArray  # a view of the MjData array (valid for the life of the data)
    index: NDArray[np.intp]
    parts: tuple[tuple[str, int], ...]
    signs: dict[str, FloatArray]

    @classmethod
    def of(
        cls,
        source: FloatArray,
        parts: Sequence[tuple[str, ArrayLike]],
        signs: dict[str, FloatArray] | None = None,
    ) -> Gather:
        index = [np.asarray(adr, dtype=np.intp).reshape(-1) for _, adr in parts]
        return cls(
            source,
            np.concatenate(index) if index else np.zeros(0, dtype=np.intp),
            tuple((name, adr.size) for (name, _), adr in zip(parts, index, strict=True)),
            {k: v for k, v in (signs or {}).items() if k in {name for name, _ in parts}},
        )


class Body:
    """A compiled MuJoCo model with its muscles, joints, legs and named readouts."""

    def __init__(
        self, path: Path, source: ModelSource | None = None, config: BodyConfig | None = None
    ) -> None:
        """Compile the model from ``source`` or, without it, from the file ``path``.

        ``source`` is the model a run simulates and logs (``model.xml`` and the assets of
        its log): a rerun compiles exactly what the original run compiled. ``config`` (the
        experiment's ``body:`` section) maps it onto muscles, legs and a torso; without it
        the conventions of the module docstring apply. ``path`` names the model in error
        messages.
        """
        cfg = config if config is not None else BodyConfig()
        self.path = path
        if source is None:
            source, model = with_muscle_actuators(*load_model(path), cfg.muscles, path)
        else:
            model = source.compile(path)
        self.source, self.model = source, model
        self.data = mujoco.MjData(self.model)
        m = self.model
        if cfg.muscles:
            tendons = muscle_tendons(m, cfg.muscles, str(path))
            actuators = _tendon_actuators(m)
            if any(t not in actuators for t in tendons):
                raise ModelError(f"{path}: body.muscles: a muscle tendon has no actuator")
            self.tendon_ids = np.array(tendons, dtype=int)
            self.actuator_ids = np.array([actuators[t] for t in tendons], dtype=int)
            self.muscle_names = [_name(m, mujoco.mjtObj.mjOBJ_TENDON, t) for t in tendons]
        else:
            act_ids = [
                i for i in range(m.nu) if m.actuator_trntype[i] == int(mujoco.mjtTrn.mjTRN_TENDON)
            ]
            if not act_ids:
                raise ModelError(f"{path}: the model has no tendon actuators (muscles)")
            self.actuator_ids = np.array(act_ids)
            self.tendon_ids = np.array([m.actuator_trnid[i, 0] for i in act_ids])
            self.muscle_names = [_name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in act_ids]
        hinge_types = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        self.joint_ids = np.array(
            [j for j in range(m.njnt) if m.jnt_type[j] in hinge_types], dtype=int
        )
        self.joint_names = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in self.joint_ids]
        self.joint_qpos = m.jnt_qposadr[self.joint_ids]
        self.joint_dof = m.jnt_dofadr[self.joint_ids]
        free = [j for j in range(m.njnt) if m.jnt_type[j] == int(mujoco.mjtJoint.mjJNT_FREE)]
        self.free_qpos: int | None = int(m.jnt_qposadr[free[0]]) if free else None
        self.root_id: int | None = int(m.jnt_bodyid[free[0]]) if free else None  # free body
        self.torso_id: int | None = self.root_id
        self._torso_by_frame = False  # True: the torso is not the free joint's body
        if cfg.torso is not None:
            tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, cfg.torso)
            if tid < 0:
                bodies = [_name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, m.nbody)]
                raise ModelError(
                    f"{path}: body.torso: no body '{cfg.torso}'; bodies: {', '.join(bodies)}"
                )
            self._torso_by_frame = tid != self.torso_id
            self.torso_id = tid
        self.torso_name = (
            _name(m, mujoco.mjtObj.mjOBJ_BODY, self.torso_id) if self.torso_id is not None else None
        )
        self.leg_muscles: dict[str, dict[str, str]] = {}
        if cfg.legs is not None:
            self._map_legs(cfg)
        else:
            self.legs = self._find_legs()
            by_name = dict(zip(self.joint_names, self.joint_qpos, strict=True))
            self.lift_qpos = np.array([by_name[f"{leg}_lift"] for leg in self.legs], dtype=int)
            self.swing_qpos = np.array([by_name[f"{leg}_swing"] for leg in self.legs], dtype=int)
            self.lift_sign: FloatArray | None = None
            self.swing_sign: FloatArray | None = None
            self.foot_names, self.foot_sensor_adr = self._find_feet()
            self.foot_geoms: list[tuple[int, int]] = []
        self.mass_kg = float(np.sum(m.body_mass))
        self.body_length_m = (
            float(cfg.body_length_m)
            if cfg.body_length_m is not None
            else self._custom_number("body_length_m")
        )
        if not np.isfinite(self.body_length_m) and self.torso_id is not None:
            self.body_length_m = self._torso_length_x()
        self._find_obstacles()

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
                sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, spec.foot)
                gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, spec.foot)
                if sid >= 0 and m.sensor_type[sid] == int(mujoco.mjtSensor.mjSENS_TOUCH):
                    names.append(leg)
                    adr.append(int(m.sensor_adr[sid]))
                elif gid >= 0:
                    self.foot_geoms.append((len(names), gid))
                    names.append(leg)
                    adr.append(-1)
                else:
                    geoms = [_name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(m.ngeom)]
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

    def _find_obstacles(self) -> None:
        """Obstacles of a built world (``musclerun_obstacle_<i>`` geoms, musclerun.world) and
        the robot's geoms (those of the free body's subtree), for the contact readouts."""
        m = self.model
        self.obstacle_names: list[str] = []
        self.obstacle_geoms: list[int] = []
        for g in range(m.ngeom):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            if name.startswith(OBSTACLE_PREFIX):
                self.obstacle_names.append(name)
                self.obstacle_geoms.append(g)
        robot = np.zeros(m.nbody, dtype=bool)
        if self.root_id is not None:
            for b in range(m.nbody):
                a = b
                while a > 0 and a != self.root_id:
                    a = int(m.body_parentid[a])
                robot[b] = a == self.root_id
        self._robot_geom = robot[np.asarray(m.geom_bodyid)]

    def obstacle_forces(self) -> FloatArray:
        """Normal force of the robot's contacts with each obstacle [N], shape (n_obstacles,)."""
        forces = np.zeros(len(self.obstacle_geoms))
        if not self.obstacle_geoms:
            return forces
        m, d = self.model, self.data
        index = {g: i for i, g in enumerate(self.obstacle_geoms)}
        f6 = np.zeros(6)
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            i = index.get(g1, index.get(g2))
            other = g2 if g1 in index else g1
            if i is None or not self._robot_geom[other]:
                continue
            mujoco.mj_contactForce(m, d, c, f6)
            forces[i] += float(f6[0])
        return forces

    def obstacle_positions(self) -> FloatArray:
        """Centre of each obstacle in the world [m], shape (3 * n_obstacles,): x, y, z of
        the first, then of the second, ..."""
        return np.asarray(self.data.geom_xpos[self.obstacle_geoms]).ravel()

    def leg_muscle(self, leg: str, role: str) -> str:
        """The muscle of ``leg`` with ``role`` (e.g. ``up``): from ``body.legs`` or
        ``<leg>_<role>`` by the conventions."""
        return self.leg_muscles.get(leg, {}).get(role, f"{leg}_{role}")

    def _torso_length_x(self) -> float:
        """Extent of the torso's geoms along its x axis [m] (axis-aligned boxes)."""
        m = self.model
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == self.torso_id]
        if not geoms:
            return float("nan")
        lo = min(m.geom_pos[g][0] + m.geom_aabb[g][0] - m.geom_aabb[g][3] for g in geoms)
        hi = max(m.geom_pos[g][0] + m.geom_aabb[g][0] + m.geom_aabb[g][3] for g in geoms)
        return float(hi - lo)

    def _custom_number(self, name: str) -> float:
        """A ``<custom><numeric name=... data=.../>`` value of the model, NaN when absent."""
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
        if i < 0:
            return float("nan")
        return float(self.model.numeric_data[self.model.numeric_adr[i]])

    # ------------------------------------------------------------------ structure

    def _find_legs(self) -> list[str]:
        names = set(self.joint_names)
        legs = [n[: -len("_lift")] for n in self.joint_names if n.endswith("_lift")]
        legs = [leg for leg in legs if f"{leg}_swing" in names]
        known = [leg for leg in LEG_ORDER if leg in legs]
        return known + [leg for leg in legs if leg not in known]

    def _find_feet(self) -> tuple[list[str], NDArray[np.int_]]:
        m = self.model
        adr: list[int] = []
        names: list[str] = []
        for leg in self.legs:
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{leg}_foot")
            if sid >= 0:
                names.append(leg)
                adr.append(int(m.sensor_adr[sid]))
        return names, np.array(adr, dtype=int)

    def muscle_index(self, name: str) -> int:
        """Position of a muscle in muscle order; ModelError lists the valid names."""
        try:
            return self.muscle_names.index(name)
        except ValueError:
            raise ModelError(
                f"{self.path}: no muscle '{name}'; muscles: {', '.join(self.muscle_names)}"
            ) from None

    # ------------------------------------------------------------------ muscle set-up

    def _tendon_jacobian(self) -> FloatArray:
        """Dense tendon Jacobian ds/dq of the muscles, shape (n_muscles, nv)."""
        m, d = self.model, self.data
        dense = np.zeros((m.ntendon, m.nv))
        if d.ten_J.size == m.ntendon * m.nv and not hasattr(m, "ten_J_rownnz"):
            dense = d.ten_J.reshape(m.ntendon, m.nv).copy()
        else:
            for t in range(m.ntendon):
                adr, nnz = m.ten_J_rowadr[t], m.ten_J_rownnz[t]
                dense[t, m.ten_J_colind[adr : adr + nnz]] = d.ten_J[adr : adr + nnz]
        return np.asarray(dense[self.tendon_ids])

    def length_range(self) -> tuple[FloatArray, FloatArray]:
        """Kinematic muscle length range (s_min, s_max) [m], each of shape (n_muscles,).

        Kept per model and muscle set for the life of the process (a sweep or search worker
        runs many points of one model; the sweep takes about 20 ms for the hexapod).
        """
        key = (self.source.digest(), tuple(int(t) for t in self.tendon_ids))
        cached = _LENGTH_RANGES.get(key)
        if cached is None:
            cached = self._sweep_lengths()
            if len(_LENGTH_RANGES) >= LENGTH_RANGE_CACHE:
                _LENGTH_RANGES.pop(next(iter(_LENGTH_RANGES)))
            _LENGTH_RANGES[key] = cached
        return cached[0].copy(), cached[1].copy()

    def _sweep_lengths(self) -> tuple[FloatArray, FloatArray]:
        """The sweep of :meth:`length_range` (see the module docstring)."""
        m = self.model
        d = mujoco.MjData(m)
        mujoco.mj_fwdPosition(m, d)
        jac = np.zeros((len(self.tendon_ids), m.nv))
        # Which joints move which tendon: probe each joint over its range.
        spans: dict[int, FloatArray] = {}
        for j, qadr in zip(self.joint_ids, self.joint_qpos, strict=True):
            lo, hi = m.jnt_range[j] if m.jnt_limited[j] else (-np.pi, np.pi)
            spans[int(j)] = np.linspace(lo, hi, SWEEP_POINTS)
            base = d.ten_length[self.tendon_ids].copy()
            for end in (lo, hi):
                d.qpos[qadr] = end
                mujoco.mj_fwdPosition(m, d)
                delta = np.abs(d.ten_length[self.tendon_ids] - base)
                jac[:, m.jnt_dofadr[j]] = np.maximum(jac[:, m.jnt_dofadr[j]], delta)
            d.qpos[:] = m.qpos0
            mujoco.mj_fwdPosition(m, d)
        s_min = np.empty(len(self.tendon_ids))
        s_max = np.empty(len(self.tendon_ids))
        for k in range(len(self.tendon_ids)):
            joints = [
                (int(qadr), spans[int(j)])
                for j, qadr in zip(self.joint_ids, self.joint_qpos, strict=True)
                if abs(jac[k, m.jnt_dofadr[j]]) > 1e-9
            ]
            if not joints:
                raise ModelError(
                    f"{self.path}: muscle '{self.muscle_names[k]}' does not change length "
                    "when any joint moves"
                )
            lengths = []
            for values in itertools.product(*(grid for _, grid in joints)):
                d.qpos[:] = m.qpos0
                for (qadr, _), v in zip(joints, values, strict=True):
                    d.qpos[qadr] = v
                mujoco.mj_fwdPosition(m, d)
                lengths.append(d.ten_length[self.tendon_ids[k]])
            s_min[k], s_max[k] = min(lengths), max(lengths)
        return s_min, s_max

    def moment_arms(self) -> FloatArray:
        """ds/dq of each muscle at the reference pose ``qpos0``, shape (n_muscles, nv): which
        degrees of freedom a muscle moves (the state is reset afterwards)."""
        m, d = self.model, self.data
        d.qpos[:] = m.qpos0
        mujoco.mj_fwdPosition(m, d)
        jac = self._tendon_jacobian()
        mujoco.mj_resetData(m, d)
        return jac

    def effective_mass(self) -> FloatArray:
        """Effective mass of each muscle's degree of freedom at qpos0 [kg], shape (n_muscles,).

        m_eff = 1 / (J M^-1 J^T) with J the tendon Jacobian and M the joint-space inertia
        (including armature) at the reference pose ``qpos0``.
        """
        m, d = self.model, self.data
        d.qpos[:] = m.qpos0
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        jac = self._tendon_jacobian()
        minv_jt = np.zeros((m.nv, jac.shape[0]))
        for k in range(jac.shape[0]):
            out = np.zeros(m.nv)
            mujoco.mj_solveM(m, d, out.reshape(1, -1), jac[k].reshape(1, -1).copy())
            minv_jt[:, k] = out
        inv_mass = np.einsum("kv,vk->k", jac, minv_jt)
        mujoco.mj_resetData(m, d)
        return np.asarray(1.0 / inv_mass)

    def configure_muscles(self, setup: MuscleSetup, s_min: FloatArray, s_max: FloatArray) -> None:
        """Write the force law into the actuators: gain, affine bias and pull-only force range."""
        m = self.model
        k = setup.K_s_N / (s_max - s_min)
        for i, a in enumerate(self.actuator_ids):
            m.actuator_gaintype[a] = mujoco.mjtGain.mjGAIN_FIXED
            m.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_AFFINE
            m.actuator_gainprm[a, :] = 0
            m.actuator_gainprm[a, 0] = k[i]
            m.actuator_biasprm[a, :] = 0
            m.actuator_biasprm[a, 1] = -k[i]
            m.actuator_biasprm[a, 2] = -setup.gamma_N_s_per_m[i]
            m.actuator_forcelimited[a] = 1
            m.actuator_forcerange[a] = (-setup.F_max_N[i], 0.0)
            m.actuator_ctrllimited[a] = 0
            m.actuator_dyntype[a] = mujoco.mjtDyn.mjDYN_NONE

    # ------------------------------------------------------------------ readouts

    def muscle_lengths(self) -> FloatArray:
        """Muscle (tendon) lengths s [m], shape (n_muscles,)."""
        return np.asarray(self.data.ten_length[self.tendon_ids])

    def muscle_velocities(self) -> FloatArray:
        """Muscle length rates ds/dt [m/s], shape (n_muscles,)."""
        return np.asarray(self.data.ten_velocity[self.tendon_ids])

    def muscle_forces(self) -> FloatArray:
        """Muscle forces [N], shape (n_muscles,); <= 0 means pulling."""
        return np.asarray(self.data.actuator_force[self.actuator_ids])

    def set_targets(self, target_m: FloatArray) -> None:
        """Set the muscle target lengths s_t [m] (the actuators' controls)."""
        self.data.ctrl[self.actuator_ids] = target_m

    def joint_positions(self) -> FloatArray:
        """Hinge/slide joint positions [rad or m], shape (n_joints,)."""
        return np.asarray(self.data.qpos[self.joint_qpos])

    def joint_velocities(self) -> FloatArray:
        """Hinge/slide joint velocities [rad/s or m/s], shape (n_joints,)."""
        return np.asarray(self.data.qvel[self.joint_dof])

    def torso_position(self) -> FloatArray:
        """Torso position in the world [m], shape (3,)."""
        if self._torso_by_frame:
            return np.asarray(self.data.xpos[self.torso_id])
        assert self.free_qpos is not None
        return np.asarray(self.data.qpos[self.free_qpos : self.free_qpos + 3])

    def torso_quat(self) -> FloatArray:
        """Torso orientation quaternion (w, x, y, z), shape (4,)."""
        if self._torso_by_frame:
            return np.asarray(self.data.xquat[self.torso_id])
        assert self.free_qpos is not None
        return np.asarray(self.data.qpos[self.free_qpos + 3 : self.free_qpos + 7])

    def torso_up_z(self) -> float:
        """z component of the torso's up axis (1 upright, < 0 tipped over)."""
        assert self.torso_id is not None
        return float(self.data.xmat[self.torso_id][8])

    def foot_forces(self) -> FloatArray:
        """Foot normal contact forces [N] (touch sensors, or a foot geom's contacts),
        shape (n_feet,)."""
        if not self.foot_geoms:
            return np.asarray(self.data.sensordata[self.foot_sensor_adr])
        forces = np.zeros(len(self.foot_names))
        touch = self.foot_sensor_adr >= 0
        forces[touch] = self.data.sensordata[self.foot_sensor_adr[touch]]
        for i, geom in self.foot_geoms:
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

    def gathers(self) -> list[Gather]:
        """The readouts that are one gather from an ``MjData`` array (for the logging loop:
        one numpy call per gather instead of one per readout).

        Joint positions, leg protraction and lift and the torso pose come from one gather
        of ``qpos`` (the torso is left out when it is not the free joint's body: its pose is
        then read from the kinematics, :meth:`torso_position`); muscle velocities from
        ``ten_velocity``, joint velocities from ``qvel``, muscle forces from
        ``actuator_force`` and foot forces from ``sensordata`` when every foot is a touch
        sensor. Each part is named by its readout's quantity (``joint_position``,
        ``protraction``, ``lift``, ``torso_position``, ``torso_quat``, ``velocity``,
        ``joint_velocity``, ``force``, ``foot_force``); parts with a :attr:`Gather.signs`
        entry are that readout only once multiplied by the sign.
        """
        d = self.data
        pose = [("joint_position", self.joint_qpos)]
        if self.legs:
            pose += [("protraction", self.swing_qpos), ("lift", self.lift_qpos)]
        if self.free_qpos is not None and not self._torso_by_frame:
            q = self.free_qpos
            pose += [
                ("torso_position", np.arange(q, q + 3)),
                ("torso_quat", np.arange(q + 3, q + 7)),
            ]
        signs = {}
        if self.legs and self.swing_sign is not None:
            signs["protraction"] = self.swing_sign
        if self.legs and self.lift_sign is not None:
            signs["lift"] = self.lift_sign
        out = [
            Gather.of(d.qpos, pose, signs),
            Gather.of(d.ten_velocity, [("velocity", self.tendon_ids)]),
            Gather.of(d.qvel, [("joint_velocity", self.joint_dof)]),
            Gather.of(d.actuator_force, [("force", self.actuator_ids)]),
        ]
        if self.foot_names and not self.foot_geoms:
            out.append(Gather.of(d.sensordata, [("foot_force", self.foot_sensor_adr)]))
        return [g for g in out if g.index.size]

    def protraction(self) -> FloatArray:
        """Leg swing angles [rad], positive = foot forward, shape (n_legs,)."""
        q = np.asarray(self.data.qpos[self.swing_qpos])
        return q if self.swing_sign is None else q * self.swing_sign

    def lift(self) -> FloatArray:
        """Leg lift angles [rad], positive = foot up, shape (n_legs,)."""
        q = np.asarray(self.data.qpos[self.lift_qpos])
        return q if self.lift_sign is None else q * self.lift_sign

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
        d = self.data
        if joint_positions is not None:
            d.qpos[self.joint_qpos] = joint_positions
        if torso_position is None or torso_quat is None or self.free_qpos is None:
            return
        q = self.free_qpos
        if not self._torso_by_frame:
            d.qpos[q : q + 3] = torso_position
            d.qpos[q + 3 : q + 7] = torso_quat
            return
        d.qpos[q : q + 3] = 0.0  # free body at the origin: the torso's frame relative to it
        d.qpos[q + 3 : q + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(self.model, d)
        rel_pos = np.array(d.xpos[self.torso_id])
        rel_inv = np.empty(4)
        mujoco.mju_negQuat(rel_inv, np.array(d.xquat[self.torso_id]))
        root_quat, offset = np.empty(4), np.empty(3)
        mujoco.mju_mulQuat(root_quat, np.asarray(torso_quat, dtype=float), rel_inv)
        mujoco.mju_rotVecQuat(offset, rel_pos, root_quat)
        d.qpos[q : q + 3] = np.asarray(torso_position, dtype=float) - offset
        d.qpos[q + 3 : q + 7] = root_quat

    def muscle_tendon_ids(self, names: Sequence[str]) -> list[int | None]:
        """The tendon id of each named muscle (None for a name that is not a muscle)."""
        index = {n: i for i, n in enumerate(self.muscle_names)}
        return [None if n not in index else int(self.tendon_ids[index[n]]) for n in names]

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
