"""The model a run compiles: its file, its muscle actuators and its world in one MjSpec.

:func:`run_model` loads the model file (:func:`~musclerun.model_file.load_model`: as written, or
flattened when it includes; compiled and kept for the process), and when the run changes
it, parses it once into a ``mujoco.MjSpec``, adds the muscle actuators the ``body:``
section needs (:func:`~musclerun.model_file.add_muscle_actuators`; with ``body.actuators:
replace`` the model's own actuators are replaced first, :func:`replaces_actuators`), the
muscle pairs of ``body.auto_muscles`` (:func:`~musclerun.auto_muscles.add_auto_muscles`),
builds the ``environment:`` into the same spec (:func:`~musclerun.world.edit_world`),
writes it out once with ``spec.to_xml()`` and compiles that text once. The text is the
log's ``model.xml``: a rerun compiles the same text, so it simulates the same model bit for
bit. A run that changes nothing simulates the file as written (``to_xml`` rounds floats to
6 digits).
"""

from __future__ import annotations

import mujoco

from musclerun.auto_muscles import add_auto_muscles
from musclerun.config import Experiment
from musclerun.model_file import (
    ActuatorReplacement,
    ModelSource,
    actuator_replacement,
    add_muscle_actuators,
    load_model,
    missing_muscle_actuators,
    replace_actuators,
)
from musclerun.world import compile_world, edit_world, keeps_the_models_world


def run_model(exp: Experiment, label: str) -> tuple[ModelSource, mujoco.MjModel]:
    """The model ``exp`` simulates and logs, and that model compiled (the caller owns it).

    ``label`` names the experiment in the environment's errors (``<file>``). Raises
    ModelError naming the model file (it is missing, does not compile, ``body.muscles``
    names no tendon, or ``body.auto_muscles`` matches no joint or a ball or free joint) and
    ConfigError naming ``label`` (the environment needs a floor or a torso the model lacks,
    or the built world does not compile).
    """
    source, model = load_model(exp.model)
    replacement = replaces_actuators(exp, model)  # body.actuators: replace
    muscles = exp.body.muscles
    missing = [] if replacement else missing_muscle_actuators(model, muscles, str(exp.model))
    builds = not keeps_the_models_world(model, exp.environment)  # added actuators touch no geom
    if not missing and not replacement and not builds and exp.body.auto_muscles is None:
        return source, model
    spec = mujoco.MjSpec.from_string(source.xml, assets=source.assets or None)
    if replacement:
        replace_actuators(spec, model, replacement)
    add_muscle_actuators(spec, model, missing)
    add_auto_muscles(spec, model, exp.body.auto_muscles, str(exp.model))
    if builds:
        edit_world(spec, exp.environment, exp.seed, label, exp.body.torso)
        return compile_world(spec, source.assets, label)
    built = ModelSource(str(spec.to_xml()), dict(source.assets))
    return built, built.compile(exp.model)


def replaces_actuators(exp: Experiment, model: mujoco.MjModel) -> ActuatorReplacement | None:
    """The replacement of the model's own actuators (``body.actuators: replace``) for the
    compiled model file ``model``; None when the experiment keeps them or the model has none
    (its muscles then get actuators as with ``keep``). ModelError naming the model file when
    no muscle is left (:func:`~musclerun.model_file.actuator_replacement`)."""
    if exp.body.actuators != "replace" or model.nu == 0:
        return None
    auto = exp.body.auto_muscles is not None
    return actuator_replacement(model, exp.body.muscles, str(exp.model), auto)


def replaced_actuators(exp: Experiment) -> ActuatorReplacement | None:
    """What ``body.actuators: replace`` does to the model file of ``exp`` (the report of
    ``musclerun validate``); None when it keeps the model's actuators or there are none."""
    return replaces_actuators(exp, load_model(exp.model)[1])
