"""The experiment schema (pydantic v2) and loading an experiment file.

Every key carries its unit in the name and the paper's symbol in its description, so a
reader of the YAML finds w_s, w_y, a, tau_x, tau_b, y_b, K_s, gamma, alpha and beta.
Model-independent checks live here; checks that need the MuJoCo model (muscle names,
convex mixing weights) are done in :mod:`musclerun.expand` when a run is resolved.

The package's modules, each importing only those above it:

* :mod:`~musclerun.config.fields`: the value types (:data:`Number`, :data:`Integer`,
  :data:`Flag`), the strict base :class:`Strict`, :data:`GROUP_NAME`;
* :mod:`~musclerun.config.controller`: ``neuron``, ``muscle``, ``coupling``,
  ``initial_state``;
* :mod:`~musclerun.config.environment`: ``environment`` (terrain, pushes, damage, obstacles);
* :mod:`~musclerun.config.body`: ``body`` (legs, auto muscles, actuators);
* :mod:`~musclerun.config.studies`: ``sweep`` and ``optimize``;
* :mod:`~musclerun.config.schema`: :class:`Experiment` (the file) and ``log``;
* :mod:`~musclerun.config.yaml_io`: :class:`StrictLoader`, :func:`read_yaml`,
  :func:`dump_yaml`;
* :mod:`~musclerun.config.overrides`: ``--set`` (:func:`parse_set`, :func:`apply_set`,
  :func:`check_key_path`, :func:`lookup`);
* :mod:`~musclerun.config.messages`: :func:`format_validation_error`;
* :mod:`~musclerun.config.loading`: :func:`build_experiment`, :func:`load_experiment`.
"""

from musclerun.config.body import (
    AUTO_MUSCLE_ROLES,
    BODY_KEYS_OMITTED_AT_DEFAULT,
    AutoMuscles,
    BodyConfig,
    JointRef,
    LegConfig,
)
from musclerun.config.controller import (
    CouplingConfig,
    CouplingGroup,
    ExtraCoupling,
    InitialStateConfig,
    MuscleConfig,
    MuscleOverride,
    NeuronConfig,
    NeuronOverride,
    RangeOrValue,
)
from musclerun.config.environment import (
    DamageConfig,
    EnvironmentConfig,
    ObstacleConfig,
    PushConfig,
    TerrainConfig,
)
from musclerun.config.fields import GROUP_NAME, Flag, Integer, Number, Strict
from musclerun.config.loading import apply_sets, build_experiment, load_experiment, read_with_sets
from musclerun.config.messages import format_validation_error
from musclerun.config.overrides import (
    DOTTED_KEY_SECTIONS,
    apply_set,
    check_key_path,
    check_sweep_key,
    lookup,
    parse_set,
    split_key,
)
from musclerun.config.schema import Experiment, LogConfig
from musclerun.config.studies import (
    CONSTRAINT,
    BudgetConfig,
    LinearRange,
    MethodConfig,
    ObjectiveConfig,
    OptimizeConfig,
    RandomSweep,
    SweepConfig,
    SweepValues,
    parse_constraint,
)
from musclerun.config.yaml_io import (
    YAML_SECTION_CACHE,
    StrictLoader,
    dump_yaml,
    load_yaml_text,
    read_yaml,
)

__all__ = [
    "AUTO_MUSCLE_ROLES",
    "BODY_KEYS_OMITTED_AT_DEFAULT",
    "CONSTRAINT",
    "DOTTED_KEY_SECTIONS",
    "GROUP_NAME",
    "YAML_SECTION_CACHE",
    "AutoMuscles",
    "BodyConfig",
    "BudgetConfig",
    "CouplingConfig",
    "CouplingGroup",
    "DamageConfig",
    "EnvironmentConfig",
    "Experiment",
    "ExtraCoupling",
    "Flag",
    "InitialStateConfig",
    "Integer",
    "JointRef",
    "LegConfig",
    "LinearRange",
    "LogConfig",
    "MethodConfig",
    "MuscleConfig",
    "MuscleOverride",
    "NeuronConfig",
    "NeuronOverride",
    "Number",
    "ObjectiveConfig",
    "ObstacleConfig",
    "OptimizeConfig",
    "PushConfig",
    "RandomSweep",
    "RangeOrValue",
    "Strict",
    "StrictLoader",
    "SweepConfig",
    "SweepValues",
    "TerrainConfig",
    "apply_set",
    "apply_sets",
    "build_experiment",
    "check_key_path",
    "check_sweep_key",
    "dump_yaml",
    "format_validation_error",
    "load_experiment",
    "load_yaml_text",
    "lookup",
    "parse_constraint",
    "parse_set",
    "read_with_sets",
    "read_yaml",
    "split_key",
]
