"""The robot body: a compiled model, its body map, its readouts and its muscle set-up.

:class:`Body` joins the parts a run uses, each in its own module:

- :mod:`musclerun.model_file`: the model file loaded (as written, or flattened), cached,
  with musclerun's pull-only actuator on every muscle tendon that has none;
- :mod:`musclerun.bodymap`: which parts are muscles, joints, legs, feet, torso and
  obstacles (the model conventions and the experiment's ``body:`` section);
- :mod:`musclerun.readouts`: the one module that turns names into MuJoCo indices and reads
  ``MjData`` (muscle lengths in muscle order, leg angles by leg, the logged quantities);
- :mod:`musclerun.muscles`: length ranges, effective masses and the force law.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from musclerun import muscles
from musclerun.bodymap import BodyMap
from musclerun.config import BodyConfig
from musclerun.model_file import ModelSource, load_model, with_muscle_actuators
from musclerun.muscles import MuscleSetup
from musclerun.readouts import Readouts

FloatArray = NDArray[np.float64]


class Body(BodyMap):
    """A compiled MuJoCo model with its body map (the attributes of
    :class:`~musclerun.bodymap.BodyMap`), its ``MjData`` and the readouts of it (the methods
    of :class:`~musclerun.readouts.Readouts`, also as :attr:`readouts`)."""

    def __init__(
        self,
        path: Path,
        source: ModelSource | None = None,
        config: BodyConfig | None = None,
        *,
        compiled: mujoco.MjModel | None = None,
    ) -> None:
        """Compile the model from ``source`` or, without it, from the file ``path``.

        ``source`` is the model a run simulates and logs (``model.xml`` and the assets of
        its log): a rerun compiles exactly what the original run compiled. ``compiled`` is
        ``source`` compiled, when the caller has it (:func:`musclerun.assemble.run_model`):
        it is used, not compiled again, and the body owns it from then on. ``config`` (the
        experiment's ``body:`` section) maps it onto muscles, legs and a torso; without it
        the conventions of the module docstring apply. ``path`` names the model in error
        messages.
        """
        cfg = config if config is not None else BodyConfig()
        if source is None:
            source, model = with_muscle_actuators(*load_model(path), cfg.muscles, path)
        elif compiled is None:
            model = source.compile(path)
        else:
            model = compiled
        self.source = source
        self.data = mujoco.MjData(model)
        super().__init__(model, cfg, path)
        r = self.readouts = Readouts(self, self.data)
        self.muscle_lengths, self.muscle_velocities = r.muscle_lengths, r.muscle_velocities
        self.muscle_forces, self.set_targets = r.muscle_forces, r.set_targets
        self.joint_positions, self.joint_velocities = r.joint_positions, r.joint_velocities
        self.protraction, self.lift = r.protraction, r.lift
        self.torso_position, self.torso_quat = r.torso_position, r.torso_quat
        self.torso_up_z, self.set_pose = r.torso_up_z, r.set_pose
        self.foot_forces = r.foot_forces
        self.obstacle_forces, self.obstacle_positions = r.obstacle_forces, r.obstacle_positions
        self.warning_count, self.warnings = r.warning_count, r.warnings

    def length_range(self) -> tuple[FloatArray, FloatArray]:
        """Kinematic muscle length range (s_min, s_max) [m], each of shape (n_muscles,)
        (:func:`musclerun.muscles.length_range`, kept per model for the process)."""
        return muscles.length_range(self, self.source.digest())

    def moment_arms(self) -> FloatArray:
        """ds/dq of each muscle at ``qpos0``, shape (n_muscles, nv) (the state is reset)."""
        return muscles.moment_arms(self, self.data)

    def effective_mass(self) -> FloatArray:
        """Effective mass of each muscle's degree of freedom at qpos0 [kg], (n_muscles,)."""
        return muscles.effective_mass(self, self.data)

    def configure_muscles(self, setup: MuscleSetup, s_min: FloatArray, s_max: FloatArray) -> None:
        """Write the force law into the actuators (:func:`musclerun.muscles.configure_muscles`)."""
        muscles.configure_muscles(self, setup, s_min, s_max)
