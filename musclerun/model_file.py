"""The model a run compiles and logs: the MJCF file loaded (as written, or flattened when it
includes), its asset files, a process cache of compiled files, and musclerun's pull-only
actuators added with ``mujoco.MjSpec`` to muscle tendons that have none.

A muscle tendon without an actuator (``body.muscles`` of the experiment) gets one
(:func:`add_muscle_actuators`); its gain, bias and force range are set from the experiment
when the run starts (:func:`musclerun.muscles.configure_muscles`). With ``body.actuators:
replace`` every actuator the model brings is removed first and every muscle tendon gets one
(:func:`actuator_replacement`, :func:`replace_actuators`).
"""

from __future__ import annotations

import copy
import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco

from musclerun import readouts as ro
from musclerun.bodymap import muscle_tendons
from musclerun.errors import ModelError, one_line

MODEL_CACHE = 8  # model files a process keeps compiled (load_model)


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


def missing_muscle_actuators(
    model: mujoco.MjModel, patterns: Sequence[str] | None, label: str
) -> list[int]:
    """Tendon ids of the ``body.muscles`` of the compiled ``model`` that no actuator drives
    (none without ``body.muscles``); ModelError for a pattern no tendon matches."""
    if not patterns:
        return []
    actuated = ro.tendon_actuators(model)
    return [t for t in muscle_tendons(model, patterns, label) if t not in actuated]


def add_muscle_actuators(
    spec: mujoco.MjSpec,
    model: mujoco.MjModel,
    tendons: Sequence[int],
    names: Sequence[str] | None = None,
) -> None:
    """Add musclerun's pull-only actuator to ``spec`` for each tendon id of ``model`` (the
    spec compiled) in ``tendons``: named ``names[k]``, else after its tendon
    (:func:`add_pull_only_actuator`)."""
    taken = set(ro.names(model, "actuator"))
    for k, t in enumerate(tendons):
        name = names[k] if names is not None else None
        add_pull_only_actuator(spec, ro.name_of(model, "tendon", t), taken, name)


def add_pull_only_actuator(
    spec: mujoco.MjSpec, tendon: str, taken: set[str], name: str | None = None
) -> str:
    """Add musclerun's pull-only actuator on the tendon named ``tendon`` to ``spec`` and
    return its name: ``name`` if given, else the tendon's (``<tendon>_muscle`` when
    ``taken``, the actuator names in use, has it); the name is added to ``taken``. Gain,
    bias and force range are set from the experiment when the run starts
    (:func:`musclerun.muscles.configure_muscles`)."""
    act = spec.add_actuator()
    if name is not None:
        act.name = name
    else:
        act.name = tendon if tendon not in taken else f"{tendon}_muscle"
    taken.add(act.name)
    act.trntype = mujoco.mjtTrn.mjTRN_TENDON
    act.target = tendon
    act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.ctrllimited = 0
    act.forcelimited = 1
    act.forcerange = [-1.0, 0.0]  # placeholders: configure_muscles sets the force law
    return str(act.name)


@dataclass(frozen=True)
class ActuatorReplacement:
    """What ``body.actuators: replace`` does to a compiled model (:func:`replace_actuators`).

    ``removed``: every actuator the model brings (motors, muscles, tendon actuators; on
    joints, tendons or sites), ``tendons``: the muscle tendon ids in muscle order, each
    given musclerun's pull-only actuator named ``names[k]`` (the name of the actuator it
    had, else the tendon's), ``sensors``: the ids of the sensors that read a removed
    actuator no new one takes the name of (removed with it).
    """

    removed: int
    tendons: tuple[int, ...]
    names: tuple[str, ...]
    sensors: tuple[int, ...]


def actuator_replacement(
    model: mujoco.MjModel, patterns: Sequence[str] | None, label: str, auto_muscles: bool = False
) -> ActuatorReplacement:
    """The replacement of ``model``'s actuators: the muscles are the tendons of
    ``body.muscles`` (``patterns``), else the tendons that have an actuator (in actuator
    order). ModelError naming ``label`` for a pattern no tendon matches, or when no muscle
    is left (no actuator drives a tendon, ``body.muscles`` is not given and there are no
    ``auto_muscles``, the pairs ``body.auto_muscles`` adds after the replacement)."""
    first = ro.tendon_actuators(model)
    if patterns:
        tendons = muscle_tendons(model, patterns, label)
    else:
        tendons = sorted(first, key=first.__getitem__)
    if not tendons and not auto_muscles:
        raise ModelError(
            f"{label}: body.actuators: replace: no actuator of the model drives a tendon, so "
            "no tendon is a muscle; name the muscle tendons in body.muscles, or add muscles "
            "on the joints with body.auto_muscles"
        )
    names: list[str] = []
    for t in tendons:
        name = ro.name_of(model, "actuator", first[t]) if t in first else ""
        name = name or ro.name_of(model, "tendon", t)
        names.append(name if name not in names else f"{name}_muscle")
    actuator = int(mujoco.mjtObj.mjOBJ_ACTUATOR)
    sensors = tuple(
        s
        for s in range(model.nsensor)
        if model.sensor_objtype[s] == actuator
        and ro.name_of(model, "actuator", model.sensor_objid[s]) not in names
    )
    return ActuatorReplacement(int(model.nu), tuple(tendons), tuple(names), sensors)


def replace_actuators(
    spec: mujoco.MjSpec, model: mujoco.MjModel, replacement: ActuatorReplacement
) -> None:
    """Remove every actuator of ``spec`` (``model`` compiled) and the sensors of
    ``replacement``, clear the keyframes' controls and activations (their sizes change),
    and give each muscle tendon musclerun's pull-only actuator (:func:`add_muscle_actuators`)."""
    dropped = set(replacement.sensors)  # the spec lists its sensors in id order
    for sensor in [s for i, s in enumerate(spec.sensors) if i in dropped]:
        spec.delete(sensor)
    for act in list(spec.actuators):
        spec.delete(act)
    for key in spec.keys:
        key.ctrl = []
        key.act = []
    add_muscle_actuators(spec, model, replacement.tendons, replacement.names)


def with_muscle_actuators(
    source: ModelSource,
    model: mujoco.MjModel,
    patterns: Sequence[str] | None,
    label: Path | str,
    *,
    replace: bool = False,
) -> tuple[ModelSource, mujoco.MjModel]:
    """The model with musclerun's pull-only actuator on every muscle tendon that has none
    (``replace``: every actuator of the model replaced, ``body.actuators: replace``).

    ``model`` is ``source`` compiled. The actuators are added with ``mujoco.MjSpec``
    (:func:`add_muscle_actuators`, :func:`replace_actuators`) and the model is written out
    again: the result, and its compiled model, is what the run simulates and logs. Without
    missing actuators (and nothing to replace) both are returned as they are.
    (:func:`musclerun.assemble.run_model` does the same within the one spec that also
    builds a run's world.)
    """
    if replace and model.nu:
        spec = mujoco.MjSpec.from_string(source.xml, assets=source.assets or None)
        replace_actuators(spec, model, actuator_replacement(model, patterns, str(label)))
        built = ModelSource(str(spec.to_xml()), dict(source.assets))
        return built, built.compile(label)
    missing = missing_muscle_actuators(model, patterns, str(label))
    if not missing:
        return source, model
    spec = mujoco.MjSpec.from_string(source.xml, assets=source.assets or None)
    add_muscle_actuators(spec, model, missing)
    built = ModelSource(str(spec.to_xml()), dict(source.assets))
    return built, built.compile(label)
