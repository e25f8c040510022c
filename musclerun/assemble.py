"""The model a run compiles: its file, its muscle actuators and its world in one MjSpec.

:func:`run_model` loads the model file (:func:`~musclerun.model_file.load_model`: as written, or
flattened when it includes; compiled and kept for the process), and when the run changes
it, parses it once into a ``mujoco.MjSpec``, adds the muscle actuators the ``body:``
section needs (:func:`~musclerun.model_file.add_muscle_actuators`), the muscle pairs of
``body.auto_muscles`` (:func:`~musclerun.auto_muscles.add_auto_muscles`), builds the
``environment:`` into the same spec (:func:`~musclerun.world.edit_world`), writes it out once with
``spec.to_xml()`` and compiles that text once. The text is the log's ``model.xml``: a rerun
compiles the same text, so it simulates the same model bit for bit. A run that changes
nothing simulates the file as written (``to_xml`` rounds floats to 6 digits).
"""

from __future__ import annotations

import mujoco

from musclerun.auto_muscles import add_auto_muscles
from musclerun.config import Experiment
from musclerun.model_file import (
    ModelSource,
    add_muscle_actuators,
    load_model,
    missing_muscle_actuators,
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
    missing = missing_muscle_actuators(model, exp.body.muscles, str(exp.model))
    builds = not keeps_the_models_world(model, exp.environment)  # added actuators touch no geom
    if not missing and not builds and exp.body.auto_muscles is None:
        return source, model
    spec = mujoco.MjSpec.from_string(source.xml, assets=source.assets or None)
    add_muscle_actuators(spec, model, missing)
    add_auto_muscles(spec, model, exp.body.auto_muscles, str(exp.model))
    if builds:
        edit_world(spec, exp.environment, exp.seed, label, exp.body.torso)
        return compile_world(spec, source.assets, label)
    built = ModelSource(str(spec.to_xml()), dict(source.assets))
    return built, built.compile(exp.model)
