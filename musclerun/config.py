"""The experiment schema (pydantic v2) and loading an experiment file.

Every key carries its unit in the name and the paper's symbol in its description, so a
reader of the YAML finds w_s, w_y, a, tau_x, tau_b, y_b, K_s, gamma, alpha and beta.
Model-independent checks live here; checks that need the MuJoCo model (muscle names,
convex mixing weights) are done in :mod:`musclerun.expand` when a run is resolved.
"""

from __future__ import annotations

import fnmatch
import json
import math
import re
import types
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import pydantic
import yaml
from pydantic import (
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    ValidationError,
    field_validator,
    model_serializer,
    model_validator,
)

from musclerun.errors import ConfigError, one_line
from musclerun.neuron_parameters import PARAMETERS


def _no_bool(value: Any) -> Any:
    """Refuse YAML booleans where a number is expected (pydantic would read true as 1)."""
    if isinstance(value, bool):
        raise ValueError(
            "expected a number, got a boolean (YAML reads yes/no/on/off/true/false as booleans)"
        )
    return value


# Numbers of the schema: an int is accepted for a float; a boolean, a string, inf or nan is not.
Number = Annotated[float, BeforeValidator(_no_bool), pydantic.Strict(), AllowInfNan(False)]
Integer = Annotated[int, BeforeValidator(_no_bool), pydantic.Strict()]
Flag = Annotated[bool, pydantic.Strict()]
# A coupling group's name: it addresses the group in --set and sweep keys.
GROUP_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")


class Strict(BaseModel):
    """Base of every schema section: unknown keys are errors, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


def _neuron_fields(default: bool) -> dict[str, Any]:
    """One schema field per neuron parameter of the declaration
    (:data:`musclerun.neuron_parameters.PARAMETERS`): its default, bounds and description;
    with ``default=False`` optional (None: the section's value)."""
    fields: dict[str, Any] = {}
    for p in PARAMETERS:
        value = p.default if default else None
        field = Field(value, description=p.description, gt=p.gt, lt=p.lt)
        fields[p.key] = (Number if default else Number | None, field)
    return fields


# the parameters' fields, from the declaration (musclerun.neuron_parameters)
_NeuronOverrideFields = pydantic.create_model(
    "NeuronOverride", __base__=Strict, __module__=__name__, **_neuron_fields(default=False)
)
_NeuronFields = pydantic.create_model(
    "NeuronConfig", __base__=Strict, __module__=__name__, **_neuron_fields(default=True)
)


class NeuronOverride(_NeuronOverrideFields):
    """Per-muscle overrides of the neuron parameters (any subset)."""


class NeuronConfig(_NeuronFields):
    """Neuron parameters (paper eqs. 1-2), the defaults of every muscle's neuron."""

    overrides: dict[str, NeuronOverride] = Field(
        default_factory=dict, description="muscle name -> parameters that differ for it"
    )


class MuscleOverride(Strict):
    """Per-muscle overrides of the muscle parameters (any subset)."""

    K_s_N: Number | None = Field(None, gt=0, description="K_s: proportional gain [N]")
    gamma_N_s_per_m: Number | Literal["critical"] | None = Field(
        None, description="gamma: damping [N s/m] or 'critical'"
    )
    F_max_N: Number | None = Field(None, gt=0, description="largest pulling force [N]")


class MuscleConfig(Strict):
    """Muscle force law (paper eq. 3): F = -gamma ds/dt + K_s (s_t - s)/(s_max - s_min) <= 0."""

    K_s_N: Number = Field(100.0, gt=0, description="K_s: proportional gain [N]")
    gamma_N_s_per_m: Number | Literal["critical"] = Field(
        "critical",
        description="gamma: damping [N s/m], or 'critical' = 2 sqrt(m_eff K_s/(s_max-s_min))",
    )
    F_max_N: Number = Field(50.0, gt=0, description="largest pulling force [N] (forcerange)")
    overrides: dict[str, MuscleOverride] = Field(
        default_factory=dict, description="muscle name -> parameters that differ for it"
    )

    @model_validator(mode="after")
    def _gamma_non_negative(self) -> MuscleConfig:
        values = [self.gamma_N_s_per_m] + [o.gamma_N_s_per_m for o in self.overrides.values()]
        for g in values:
            if isinstance(g, float) and g < 0:
                raise ValueError("gamma_N_s_per_m must be >= 0 or 'critical'")
        return self


class CouplingGroup(Strict):
    """Inter-leg coupling: target muscle of leg i mixes the source neuron of leg j (weight beta)."""

    name: str = Field(..., description="label of the group, e.g. 'contralateral'")
    beta: Number = Field(..., ge=0, le=1, description="beta: inter-leg weight [1]")
    target: str = Field(..., description="muscle of the target leg, e.g. 'up'")
    source: str = Field(..., description="neuron of the source leg, e.g. 'down'")
    pairs: list[tuple[str, str]] = Field(..., description="(target leg, source leg) pairs")
    both_ways: Flag = Field(True, description="also couple each pair in the reverse direction")


class ExtraCoupling(Strict):
    """One explicit coupling: the target muscle's s_t mixes the source neuron's y."""

    target: str = Field(..., description="muscle whose target length is mixed")
    source: str = Field(..., description="neuron whose activity enters it")
    weight: Number = Field(..., ge=0, le=1, description="mixing weight [1]")


class CouplingConfig(Strict):
    """Force-mediated coupling (paper eqs. 5-6): mixing of neuron activities into muscle targets.

    ``s_t,i = s_min + span (W y)_i``; W's off-diagonal entries come from the circles (alpha),
    the groups (beta) and the extra couplings, and the self weight is 1 minus their sum.
    """

    alpha: Number = Field(0.0, ge=0, le=1, description="alpha: intra-joint/intra-leg weight [1]")
    circles: list[list[str]] = Field(
        default_factory=list,
        description="circular orders of muscle names; each muscle mixes the next one's y",
    )
    legs: list[str] = Field(default_factory=list, description="leg names, e.g. L1 ... R3")
    leg_circle: list[str] = Field(
        default_factory=list,
        description="circular order of a leg's muscles, expanded to '<leg>_<muscle>' per leg",
    )
    groups: list[CouplingGroup] = Field(default_factory=list, description="inter-leg groups")
    extra: list[ExtraCoupling] = Field(default_factory=list, description="explicit couplings")

    @model_validator(mode="after")
    def _group_names_unique(self) -> CouplingConfig:
        seen: set[str] = set()
        for i, g in enumerate(self.groups):
            if not GROUP_NAME.match(g.name):
                raise ValueError(
                    f"groups.{i}.name {g.name!r}: a group name addresses the group in --set and "
                    "sweep keys (coupling.groups.<name>.beta); valid: a letter or _, then "
                    "letters, digits, _ or -"
                )
            if g.name in seen:
                raise ValueError(
                    f"groups: the name {g.name!r} is used twice; every group needs its own "
                    "name (it addresses the group: coupling.groups.<name>.beta)"
                )
            seen.add(g.name)
        return self

    @model_validator(mode="after")
    def _legs_and_circle_together(self) -> CouplingConfig:
        if bool(self.legs) != bool(self.leg_circle):
            raise ValueError("'legs' and 'leg_circle' must be given together")
        if self.groups and not self.legs:
            raise ValueError("'groups' need 'legs' (and 'leg_circle') to name leg muscles")
        for g in self.groups:
            for pair in g.pairs:
                for leg in pair:
                    if leg not in self.legs:
                        raise ValueError(
                            f"group '{g.name}': unknown leg '{leg}'; valid: {', '.join(self.legs)}"
                        )
        return self


RangeOrValue = Number | tuple[Number, Number]


class InitialStateConfig(Strict):
    """Initial neuron states: a number fixes it; a [low, high] pair draws from the seed."""

    x: RangeOrValue = Field((0.0, 1.0), description="membrane potential x(0), or [low, high]")
    b: RangeOrValue = Field((0.0, 1.0), description="threshold b(0), or [low, high]")

    @model_validator(mode="after")
    def _ordered_ranges(self) -> InitialStateConfig:
        for name in ("x", "b"):
            v = getattr(self, name)
            if isinstance(v, tuple) and v[0] > v[1]:
                raise ValueError(f"{name}: range [low, high] needs low <= high")
        return self


class LogConfig(Strict):
    """Where and how often the MCAP log is written."""

    enabled: Flag = Field(True, description="write an MCAP log")
    path: Path | None = Field(
        None,
        description="log file; relative paths are relative to the working directory; "
        "default out/<name>.mcap",
    )
    rate_hz: Number = Field(100.0, gt=0, description="log rate [Hz]; divides the control rate")
    flush_interval_s: Number = Field(
        1.0, gt=0, description="flush to disk every this much simulated time [s]"
    )
    scene_rate_hz: Number = Field(
        50.0,
        ge=0,
        description="Foxglove 3D scene (/tf transforms) rate [Hz]; 0 turns it off. The runs "
        "of sweeps and searches use 0 unless the file or --set sets it; 'musclerun scene "
        "LOG' adds the scene to a log afterwards",
    )


class LinearRange(Strict):
    """``num`` evenly spaced values from ``start`` to ``stop`` (both included)."""

    start: Number
    stop: Number
    num: Integer = Field(..., ge=1, le=100_000)

    def values(self) -> list[float]:
        if self.num == 1:
            return [self.start]
        step = (self.stop - self.start) / (self.num - 1)
        return [self.start + i * step for i in range(self.num)]


SweepValues = list[Any] | LinearRange


class RandomSweep(Strict):
    """``n`` points drawn uniformly from per-key [low, high] ranges with their own seed."""

    n: Integer = Field(..., ge=1, le=100_000, description="number of random points")
    seed: Integer = Field(0, ge=0, description="seed of the draw (independent of the run seeds)")
    ranges: dict[str, tuple[Number, Number]] = Field(..., description="dotted key -> [low, high]")


class SweepConfig(Strict):
    """How one experiment file expands into many runs (eagerly, before any run starts).

    The runs are the Cartesian product of: the ``grid`` (product over its keys), the ``zip``
    rows (parallel lists of equal length), the ``random`` points, and the ``seeds``.
    """

    grid: dict[str, SweepValues] = Field(
        default_factory=dict, description="dotted key -> list of values or {start, stop, num}"
    )
    zip: dict[str, SweepValues] = Field(
        default_factory=dict, description="dotted keys whose value lists advance together"
    )
    random: RandomSweep | None = Field(None, description="random points from ranges")
    seeds: Integer | list[Integer] | None = Field(
        None, description="a count (seeds 0..n-1) or a list of seeds; default: the base seed"
    )


class TerrainConfig(Strict):
    """The ground: flat, rough (smoothed noise), a slope, or raised steps.

    Rough and steps terrain is a heightfield patch of ``TERRAIN_PATCH_M`` (x from -1 m to
    4 m, y from -1.5 m to 1.5 m around the start); outside it the floor lies at the
    lowest level of the patch. A slope tilts the floor about the y axis through the start.
    """

    kind: Literal["flat", "rough", "slope", "steps"] = Field(
        "flat", description="flat | rough | slope | steps"
    )
    amplitude_m: Number = Field(
        0.005, ge=0, le=0.05, description="rough: heights within +-amplitude_m of the ground level"
    )
    wavelength_m: Number = Field(
        0.05, gt=0, le=1.0, description="rough: typical bump spacing (smoothed noise) [m]"
    )
    slope_deg: Number = Field(
        10.0, ge=-30, le=30, description="slope: incline along +x, positive = uphill [deg]"
    )
    step_height_m: Number = Field(
        0.02, ge=0, le=0.1, description="steps: height of the raised blocks [m]"
    )
    step_length_m: Number = Field(
        0.06, gt=0, le=1.0, description="steps: side of a block (along x for stripes) [m]"
    )
    pattern: Literal["checkerboard", "stripes"] = Field(
        "checkerboard", description="steps: checkerboard, or stripes across the path"
    )
    seed: Integer | None = Field(
        None, ge=0, description="rough: terrain seed; default: the experiment seed"
    )


class PushConfig(Strict):
    """An impulse on the torso: a constant force ``impulse_N_s / duration_s`` for
    ``duration_s`` from ``time_s`` on, applied at the torso's centre of mass."""

    time_s: Number = Field(..., ge=0, description="start of the push [s]")
    impulse_N_s: tuple[Number, Number, Number] = Field(
        ..., description="impulse [N s] in world x (forward), y (left), z (up)"
    )
    duration_s: Number = Field(0.1, gt=0, le=5.0, description="how long the force acts [s]")


class DamageConfig(Strict):
    """From ``time_s`` on, one leg is lost: ``amputate`` (the lower leg and foot are gone:
    no contact, no mass, its muscles off) or ``paralyse`` (its muscles off, the leg passive)."""

    leg: str = Field(..., min_length=1, description="leg name, e.g. R2")
    time_s: Number = Field(..., ge=0, description="when the damage happens [s]")
    kind: Literal["amputate", "paralyse"] = Field("amputate", description="amputate | paralyse")


class ObstacleConfig(Strict):
    """A wall (fixed, across the path) or a box (free to move), ahead of the start."""

    kind: Literal["wall", "box"] = Field(..., description="wall | box")
    distance_m: Number = Field(
        ...,
        gt=0,
        le=20,
        description="from the torso's start to the obstacle's near face, along +x [m]",
    )
    size_m: tuple[Number, Number, Number] | None = Field(
        None,
        description="full size x, y, z [m]; default: wall 0.05 x 3 x 0.2, box 0.05 x 0.3 x 0.03",
    )
    mass_kg: Number = Field(0.2, gt=0, le=100, description="box: its mass [kg]")

    @model_validator(mode="after")
    def _positive_size(self) -> ObstacleConfig:
        if self.size_m is not None and min(self.size_m) <= 0:
            raise ValueError(f"size_m {list(self.size_m)}: every side must be > 0")
        return self


class EnvironmentConfig(Strict):
    """The world around the robot (musclerun.world builds it with ``mujoco.MjSpec``).

    Every key can be swept; the defaults are the model's own world, unchanged.
    """

    terrain: TerrainConfig = Field(default_factory=lambda: TerrainConfig())
    friction: Number | None = Field(
        None, gt=0, le=5, description="sliding friction of the ground; default: the model's"
    )
    payload_kg: Number = Field(0.0, ge=0, le=50, description="extra mass fixed to the torso [kg]")
    payload_offset_m: tuple[Number, Number, Number] = Field(
        (0.0, 0.0, 0.0), description="where the payload sits, from the torso's centre [m]"
    )
    pushes: list[PushConfig] = Field(default_factory=list, description="impulses on the torso")
    damage: list[DamageConfig] = Field(default_factory=list, description="legs lost during the run")
    obstacles: list[ObstacleConfig] = Field(
        default_factory=list, description="walls and boxes ahead of the start"
    )

    @property
    def is_default(self) -> bool:
        """True when the world is the model's own (nothing to build, nothing scheduled)."""
        return self == EnvironmentConfig()


# A constraint on a metric: ``">= 0.9"`` (operators >=, <=, >, <).
CONSTRAINT = re.compile(
    r"^\s*(>=|<=|>|<)\s*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)\s*$"
)


def parse_constraint(text: str) -> tuple[str, float]:
    """``">= 0.9"`` -> ``(">=", 0.9)``; ValueError for anything else."""
    m = CONSTRAINT.match(text) if isinstance(text, str) else None
    if m is None:
        raise ValueError(f"constraint {text!r}: expected an operator (>=, <=, >, <) and a number")
    return m.group(1), float(m.group(2))


class ObjectiveConfig(Strict):
    """What a search optimizes: one metric of metrics.json, constraints on others."""

    maximize: str | None = Field(None, min_length=1, description="metric key to maximize")
    minimize: str | None = Field(None, min_length=1, description="metric key to minimize")
    constraints: dict[str, str] = Field(
        default_factory=dict,
        description='metric key -> ">= x", "<= x", "> x" or "< x"; must hold on every seed',
    )
    over_seeds: Literal["mean", "min"] = Field(
        "mean", description="mean over the seeds, or min: the worst seed (a robust objective)"
    )

    @model_validator(mode="after")
    def _one_direction(self) -> ObjectiveConfig:
        if (self.maximize is None) == (self.minimize is None):
            raise ValueError("give exactly one of maximize: METRIC or minimize: METRIC")
        for key, text in self.constraints.items():
            try:
                parse_constraint(text)
            except ValueError as err:
                raise ValueError(f"constraints.{key}: {err}") from None
        return self

    @property
    def metric(self) -> str:
        """The optimized metric key."""
        return str(self.maximize if self.maximize is not None else self.minimize)

    @property
    def sign(self) -> float:
        """+1 when larger is better, -1 when smaller is."""
        return 1.0 if self.maximize is not None else -1.0


class MethodConfig(Strict):
    """The search method: CMA-ES (pycma's ask/tell) in coordinates normalised to [0, 1]."""

    name: Literal["cmaes"] = Field("cmaes", description="cmaes (the only method so far)")
    population: Integer | None = Field(
        None, ge=2, le=10_000, description="candidates per generation; default 4 + 3 ln(d)"
    )
    sigma0: Number = Field(
        0.25, gt=0, le=1, description="initial step size, in units of each parameter's range"
    )
    seed: Integer = Field(0, ge=0, description="seed of the method's random draws")


class BudgetConfig(Strict):
    """When a search stops: after so many simulations, or generations (give one)."""

    evaluations: Integer | None = Field(
        None, ge=1, description="simulations: one candidate on one seed is one evaluation"
    )
    generations: Integer | None = Field(None, ge=1, description="generations")

    @model_validator(mode="after")
    def _one_limit(self) -> BudgetConfig:
        if (self.evaluations is None) == (self.generations is None):
            raise ValueError("give exactly one of evaluations: N or generations: N")
        return self


class OptimizeConfig(Strict):
    """A search for parameters (``musclerun optimize``); see musclerun.optimize."""

    parameters: dict[str, tuple[Number, Number]] = Field(
        ..., min_length=1, description="dotted key -> [low, high] (inclusive), as in sweeps"
    )
    objective: ObjectiveConfig
    seeds: list[Integer] | None = Field(
        None, min_length=1, description="every candidate is scored on these; default: [seed]"
    )
    duration_s: Number | None = Field(
        None, gt=0, description="simulated time per evaluation [s]; default: the experiment's"
    )
    method: MethodConfig = Field(default_factory=lambda: MethodConfig())
    budget: BudgetConfig

    @model_validator(mode="after")
    def _bounds_and_seeds(self) -> OptimizeConfig:
        for key, (low, high) in self.parameters.items():
            if not low < high:
                raise ValueError(
                    f"parameters.{key}: bounds [{low}, {high}]: low must be below high"
                )
        if self.seeds is not None:
            if any(seed < 0 for seed in self.seeds):
                raise ValueError(f"seeds {self.seeds}: seeds are integers >= 0")
            if len(set(self.seeds)) != len(self.seeds):
                raise ValueError(f"seeds {self.seeds}: each seed once")
        return self


class JointRef(Strict):
    """A joint and the sign that makes its angle read as the leg quantity (+1 or -1)."""

    joint: str = Field(..., min_length=1, description="joint name in the model")
    sign: Integer = Field(1, description="+1, or -1 when positive joint angles mean backward/down")

    @model_validator(mode="after")
    def _unit_sign(self) -> JointRef:
        if self.sign not in (1, -1):
            raise ValueError(f"sign must be 1 or -1, got {self.sign}")
        return self


class LegConfig(Strict):
    """One leg of a body: its two joints, its foot and its muscles by role."""

    protraction: str | JointRef = Field(
        ..., description="fore-aft joint (positive = foot forward), or {joint, sign}"
    )
    lift: str | JointRef = Field(
        ..., description="up-down joint (positive = foot up), or {joint, sign}"
    )
    foot: str | None = Field(
        None, description="a touch sensor, or a geom whose contact normal force is the load"
    )
    muscles: dict[str, str] = Field(
        default_factory=dict,
        description="role -> muscle tendon, e.g. {up: lf_up}; couplings name muscles by role",
    )


AUTO_MUSCLE_ROLES = ("flex", "ext")  # <joint>_flex: coefficient -r; <joint>_ext: +r


class AutoMuscles(Strict):
    """An antagonistic pair of pull-only muscles on each matched hinge or slide joint
    (built by :mod:`musclerun.auto_muscles`): fixed tendons ``<joint>_flex`` (coefficient
    -r: it shortens as the joint angle grows, so pulling it turns the joint towards positive
    angles) and ``<joint>_ext`` (+r: towards negative angles)."""

    joints: list[Annotated[str, Field(min_length=1)]] = Field(
        ...,
        min_length=1,
        description="hinge and slide joints: names or glob patterns (fnmatch); each must "
        "match at least one joint",
    )
    moment_arm_m: float | Literal["auto"] = Field(
        "auto",
        description="r: the tendon coefficient [m per rad on a hinge; m per m on a slide]; "
        "auto: a tenth of the reach of the joint's child bodies on a hinge, 1 on a slide",
    )

    @field_validator("moment_arm_m", mode="before")
    @classmethod
    def _positive_or_auto(cls, value: Any) -> Any:
        """One message for every bad value (the union would give one per member)."""
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if value == "auto" or (number and math.isfinite(value) and value > 0):
            return float(value) if number else value
        raise ValueError("valid: a number > 0 or 'auto'")

    def tendon_names(self, joint_names: Sequence[str]) -> list[str]:
        """The muscle tendons of the matched joints among ``joint_names`` (in their order):
        ``<joint>_flex``, ``<joint>_ext`` for each."""
        return [f"{j}_{role}" for j in self.matched(joint_names) for role in AUTO_MUSCLE_ROLES]

    def matched(self, joint_names: Sequence[str]) -> list[str]:
        """The names of ``joint_names`` that one of the globs matches, in their order
        (unnamed joints never match)."""
        return [j for j in joint_names if j and any(fnmatch.fnmatchcase(j, g) for g in self.joints)]


class BodyConfig(Strict):
    """How a model maps onto muscles, legs and a torso (every key optional).

    Without a key the model's conventions apply: muscles are the tendons that have an
    actuator, legs are found by their ``<leg>_lift``/``<leg>_swing`` joints and
    ``<leg>_foot`` touch sensors, the torso is the body of the free joint.
    """

    torso: str | None = Field(None, description="torso body; default: the free joint's body")
    muscles: list[str] | None = Field(
        None,
        description="muscle tendons: names or glob patterns (in muscle order); a tendon without "
        "an actuator gets musclerun's pull-only actuator; default: every actuated tendon",
    )
    legs: dict[str, LegConfig] | None = Field(
        None, description="leg name -> its joints, foot and muscles; default: by the conventions"
    )
    body_length_m: Number | None = Field(
        None,
        gt=0,
        description="for speeds in body lengths/s; default: the model's numeric "
        "body_length_m, else the torso's extent along x [m]",
    )
    auto_muscles: AutoMuscles | None = Field(
        None,
        description="an antagonistic pair of pull-only muscles on each matched hinge or "
        "slide joint (<joint>_flex, <joint>_ext), after body.muscles in joint order; "
        "without body.muscles: these and every actuated tendon of the model",
    )

    actuators: Literal["keep", "replace"] = Field(
        "keep",
        description="the model's own actuators. keep: each muscle's actuator is rewritten to "
        "the pull-only force law, which needs no activation state (dyntype none), no "
        "plugin, no control delay, no actuator damping and gear 1 (any gain and bias "
        "type is rewritten); another actuator stays with ctrl 0 and must exert no force "
        "there (a motor is fine; a position or velocity servo, a bias force or a ctrl "
        "range without 0 is an error). replace: every actuator of the model (and every "
        "sensor of a removed one) is removed and each muscle tendon gets musclerun's "
        "pull-only actuator; the muscles are body.muscles, else the tendons that had an "
        "actuator",
    )

    @model_serializer(mode="wrap")
    def _leave_out_defaults(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """The dump without the keys of :data:`BODY_KEYS_OMITTED_AT_DEFAULT` at their
        default: an experiment that does not use them dumps (and logs) as before."""
        data: dict[str, Any] = handler(self)
        for key in BODY_KEYS_OMITTED_AT_DEFAULT:
            if key in data and data[key] == BodyConfig.model_fields[key].default:
                del data[key]
        return data


# body: keys a dump leaves out at their default value, so that the logs (and resume hashes)
# of experiments that do not use them stay byte for byte what they were before the keys
BODY_KEYS_OMITTED_AT_DEFAULT = ("actuators", "auto_muscles")


class Experiment(Strict):
    """One experiment file: a robot model, controller parameters, a duration, a log."""

    name: str = Field(..., min_length=1, description="experiment name (used for default paths)")
    description: str = Field("", description="free text")
    model: Path = Field(..., description="MJCF model file, relative to the experiment file")
    duration_s: Number = Field(..., gt=0, description="simulated time [s]")
    timestep_s: Number = Field(0.002, gt=0, le=0.02, description="physics timestep [s]")
    control_period_s: Number | None = Field(
        None,
        gt=0,
        description="neuron update period [s], an integer multiple of timestep_s; "
        "default: timestep_s",
    )
    seed: Integer = Field(0, ge=0, description="seed of the random initial state")
    body: BodyConfig = Field(
        default_factory=lambda: BodyConfig(), description="muscles, legs and torso of the model"
    )
    neuron: NeuronConfig = Field(default_factory=lambda: NeuronConfig())
    muscle: MuscleConfig = Field(default_factory=lambda: MuscleConfig())
    coupling: CouplingConfig = Field(default_factory=lambda: CouplingConfig())
    initial_state: InitialStateConfig = Field(default_factory=lambda: InitialStateConfig())
    log: LogConfig = Field(default_factory=lambda: LogConfig())
    environment: EnvironmentConfig = Field(
        default_factory=lambda: EnvironmentConfig(),
        description="terrain, friction, payload, pushes, damage, obstacles",
    )
    sweep: SweepConfig | None = Field(
        None, description="expansion into many runs (musclerun sweep); see SweepConfig"
    )
    optimize: OptimizeConfig | None = Field(
        None, description="a parameter search (musclerun optimize); see OptimizeConfig"
    )

    @property
    def control_dt_s(self) -> float:
        """The neuron update period [s]."""
        return self.control_period_s if self.control_period_s is not None else self.timestep_s

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return int(round(self.control_dt_s / self.timestep_s))

    @property
    def log_every(self) -> int:
        """Control periods per logged sample."""
        return max(1, int(round(1.0 / (self.log.rate_hz * self.control_dt_s))))

    @model_validator(mode="after")
    def _periods_are_multiples(self) -> Experiment:
        ratio = self.control_dt_s / self.timestep_s
        if ratio < 1 - 1e-9 or not math.isclose(ratio, round(ratio), rel_tol=1e-9):
            raise ValueError(
                f"control_period_s ({self.control_dt_s}) must be an integer multiple of "
                f"timestep_s ({self.timestep_s})"
            )
        per_log = 1.0 / (self.log.rate_hz * self.control_dt_s)
        if per_log < 1 - 1e-9 or not math.isclose(per_log, round(per_log), rel_tol=1e-6):
            raise ValueError(
                f"log.rate_hz ({self.log.rate_hz}) must divide the control rate "
                f"({1.0 / self.control_dt_s:g} Hz) into an integer number of control periods"
            )
        env = self.environment
        for i, push in enumerate(env.pushes):
            if push.time_s >= self.duration_s:
                raise ValueError(
                    f"environment.pushes.{i}.time_s ({push.time_s:g} s) is not before the end of "
                    f"the run (duration_s {self.duration_s:g} s); valid: 0 <= time_s < duration_s"
                )
        for i, damage in enumerate(env.damage):
            if damage.time_s >= self.duration_s:
                raise ValueError(
                    f"environment.damage.{i}.time_s ({damage.time_s:g} s) is not before the end "
                    f"of the run (duration_s {self.duration_s:g} s); valid: 0 <= time_s < "
                    "duration_s"
                )
        legs = [d.leg for d in env.damage]
        if len(set(legs)) != len(legs):
            raise ValueError(f"environment.damage: each leg once, got {legs}")
        return self


# --------------------------------------------------------------------------- loading


class _DuplicateKey(yaml.MarkedYAMLError):
    """A key given twice in one YAML mapping."""


class StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing duplicate keys and reading ``1e13`` as a float.

    PyYAML (YAML 1.1) keeps the last of two equal keys and reads a number with an exponent
    but no dot as a string; YAML 1.2, and every reader of these files, expects otherwise.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        first: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                line = first.setdefault(key, key_node.start_mark.line)
            except TypeError:  # an unhashable key: the base class says what is wrong
                continue
            if line != key_node.start_mark.line:
                raise _DuplicateKey(
                    problem=f"duplicate key {key!r} (first given at line {line + 1}); "
                    "give each key once",
                    problem_mark=key_node.start_mark,
                )
        return super().construct_mapping(node, deep=deep)


StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def load_yaml_text(text: str) -> Any:
    """Parse YAML text with :class:`StrictLoader` (raises ``yaml.YAMLError``)."""
    return yaml.load(text, Loader=StrictLoader)  # noqa: S506 - a SafeLoader subclass


YAML_SECTION_CACHE = 512  # top-level sections whose YAML text dump_yaml keeps
_YAML_SECTIONS: dict[tuple[bool | None, str], str] = {}
_PLAIN_SCALARS = (str, int, float, bool, type(None))


def _plain_tree(value: Any, seen: set[int]) -> bool:
    """Whether ``value`` is made of dicts with str keys, lists and str, int, float, bool and
    None (exact types), with no dict or list in it twice (``yaml.safe_dump`` would write an
    anchor and an alias)."""
    kind = type(value)
    if kind is dict:
        if id(value) in seen:
            return False
        seen.add(id(value))
        return all(type(k) is str and _plain_tree(v, seen) for k, v in value.items())
    if kind is list:
        if id(value) in seen:
            return False
        seen.add(id(value))
        return all(_plain_tree(v, seen) for v in value)
    return kind in _PLAIN_SCALARS


def dump_yaml(data: Any, *, allow_unicode: bool = False) -> str:
    """``yaml.safe_dump(data, sort_keys=False, allow_unicode=allow_unicode)``, the same text,
    faster when the sections of ``data`` repeat from call to call (the runs of a study).

    In block style a mapping's document is the concatenation of the documents of its
    top-level entries, each dumped alone; each entry's text is kept (per process, keyed by
    its exact JSON text), so only the sections that differ from earlier calls are emitted.
    Data of other kinds (tuples, other types, shared lists or dicts) is dumped as a whole.
    """
    if type(data) is not dict or not data or not _plain_tree(data, set()):
        return yaml.safe_dump(data, sort_keys=False, allow_unicode=allow_unicode)
    parts = []
    for name, value in data.items():
        section = {name: value}
        text = json.dumps(section, ensure_ascii=False)
        # ASCII-only text is dumped alike with and without allow_unicode
        key = (None if text.isascii() else allow_unicode, text)
        dumped = _YAML_SECTIONS.get(key)
        if dumped is None:
            dumped = yaml.safe_dump(section, sort_keys=False, allow_unicode=allow_unicode)
            if len(_YAML_SECTIONS) >= YAML_SECTION_CACHE:
                _YAML_SECTIONS.pop(next(iter(_YAML_SECTIONS)))
            _YAML_SECTIONS[key] = dumped
        parts.append(dumped)
    return "".join(parts)


def read_yaml(path: Path) -> dict[str, Any]:
    """Read an experiment file into a dict; errors name the file, line and column."""
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder; valid: an experiment YAML file")
    if not path.is_file():
        raise ConfigError(f"{path}: experiment file not found")
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read: {err.strerror or err}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not a text file (byte {err.start} is not UTF-8); valid: an experiment "
            "YAML file in UTF-8"
        ) from None
    try:
        data = load_yaml_text(text)
    except _DuplicateKey as err:
        line = f"line {err.problem_mark.line + 1}: " if err.problem_mark else ""
        raise ConfigError(f"{path}: {line}{err.problem}") from None
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        raise ConfigError(f"{path}: YAML syntax error at {where}: {err.problem}") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: YAML error: {one_line(err)}") from None
    if not isinstance(data, dict):
        kinds = {list: "a list", str: "a string", bool: "a boolean", int: "a number"}
        got = "an empty file" if data is None else kinds.get(type(data), "a number")
        raise ConfigError(
            f"{path}: expected a mapping of experiment keys at the top level, got {got}; "
            "valid: name: ..., model: ..., duration_s: ..."
        )
    return data


# Sections whose keys are dotted experiment keys themselves: ``--set sweep.grid.neuron.w_s=[..]``
# sets the grid entry ``neuron.w_s`` (everything after the section is the swept key).
DOTTED_KEY_SECTIONS = (
    ("sweep", "grid"),
    ("sweep", "zip"),
    ("sweep", "random", "ranges"),
    ("optimize", "parameters"),
    ("optimize", "objective", "constraints"),
)


def split_key(key: str) -> list[str]:
    """A dotted key as its parts; inside a sweep section the swept key stays one part.

    ``neuron.w_s`` -> ``[neuron, w_s]``; ``sweep.grid.neuron.w_s`` -> ``[sweep, grid,
    neuron.w_s]``; ``sweep.random.ranges.neuron.a`` -> ``[sweep, random, ranges, neuron.a]``.
    """
    parts = key.split(".")
    for section in DOTTED_KEY_SECTIONS:
        n = len(section)
        if tuple(parts[:n]) == section and len(parts) > n:
            return [*section, ".".join(parts[n:])]
    return parts


def parse_set(assignment: str) -> tuple[list[str], Any]:
    """Split ``dotted.key=value`` into its path and a YAML-parsed value."""
    key, sep, raw = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(
            f"--set {assignment!r}: expected dotted.key=value, e.g. --set neuron.w_s=0.7"
        )
    if any(not p for p in key.strip().split(".")):
        raise ConfigError(f"--set {assignment!r}: empty part in the key {key.strip()!r}")
    try:
        value = load_yaml_text(raw)
    except yaml.YAMLError:
        value = raw
    return split_key(key.strip()), value


def _unwrap_model(annotation: Any) -> Any:
    """The BaseModel (or dict/list type) inside Optional[...] / Union annotations."""
    origin = get_origin(annotation)
    if origin in (Union, types.UnionType):
        for arg in get_args(annotation):
            if arg is not type(None):
                return _unwrap_model(arg)
    return annotation


def _is_named(item: Any) -> bool:
    """Whether list entries of this schema type are addressed by their ``name`` field."""
    return isinstance(item, type) and issubclass(item, BaseModel) and "name" in item.model_fields


def _key_kinds(schema: type[BaseModel], parts: list[str], label: str) -> list[str]:
    """How each part of a key addresses the schema: field, key (of a dict), index or name.

    Raises ConfigError for an unknown field, a position where a name is needed (entries with
    a ``name``, such as coupling groups, are addressed by name, so that reordering them cannot
    change what a key means), or a part below a value without sub-keys.
    """
    current: Any = schema
    kinds: list[str] = []
    for i, part in enumerate(parts):
        where = ".".join(parts[: i + 1])
        if isinstance(current, type) and issubclass(current, BaseModel):
            fields = current.model_fields
            if part not in fields:
                valid = ", ".join(fields)
                raise ConfigError(f"{label}: unknown key '{where}'; valid here: {valid}")
            kinds.append("field")
            current = _unwrap_model(fields[part].annotation)
        elif get_origin(current) is dict:
            kinds.append("key")
            current = _unwrap_model(get_args(current)[1])
        elif get_origin(current) is list:
            item = _unwrap_model(get_args(current)[0])
            parent = ".".join(parts[:i])
            if _is_named(item):
                if part.isdigit():
                    rest = ".".join(parts[i + 1 :]) or "beta"
                    raise ConfigError(
                        f"{label}: '{where}': address an entry of {parent} by its name, not "
                        f"its position; valid: {parent}.<name>.{rest}"
                    )
                kinds.append("name")
            elif part.isdigit():
                kinds.append("index")
            else:
                raise ConfigError(
                    f"{label}: '{where}': {parent} is a list; valid: an index 0, 1, ..."
                )
            current = item
        else:
            raise ConfigError(f"{label}: '{'.'.join(parts[:i])}' has no sub-keys")
    return kinds


def check_key_path(schema: type[BaseModel], parts: list[str], label: str) -> None:
    """Raise ConfigError unless ``parts`` names a field of the schema (dict keys are free).

    List entries that have a ``name`` (coupling groups) are addressed by it:
    ``coupling.groups.ipsilateral.beta``; other lists by index (``coupling.circles.0``).
    """
    _key_kinds(schema, parts, label)


def check_sweep_key(key: str, label: str) -> None:
    """Raise ConfigError unless ``key`` is an experiment key a sweep may vary."""
    parts = key.split(".")
    if parts[0] in ("sweep", "optimize"):
        raise ConfigError(f"{label}: a sweep or search cannot change the '{parts[0]}' section")
    check_key_path(Experiment, parts, label)


def _names(node: list[Any]) -> str:
    names = [str(e.get("name")) for e in node if isinstance(e, dict) and "name" in e]
    return ", ".join(names) or "none (the list is empty)"


def apply_set(data: dict[str, Any], parts: list[str], value: Any, label: str | None = None) -> None:
    """Set ``data[parts[0]][parts[1]]... = value`` in place, creating mappings as needed.

    Entries of named lists (coupling groups) are found by their ``name``; other list
    entries by index. Raises ConfigError (starting with ``label``, default the key) when the
    key is not in the schema, a named entry or an index does not exist, or the file holds a
    value that is not a mapping where the key needs one. Inside the sweep sections
    (``sweep.grid`` ...) a null value removes the swept key.
    """
    label = label if label is not None else ".".join(parts)
    kinds = _key_kinds(Experiment, parts, label)
    node: Any = data
    for i, (part, kind) in enumerate(zip(parts, kinds, strict=True)):
        last = i == len(parts) - 1
        where = ".".join(parts[: i + 1])
        parent = ".".join(parts[:i]) or "the file"
        if kind in ("field", "key"):
            if not isinstance(node, dict):
                raise ConfigError(
                    f"{label}: {parent} is {node!r} in the file, not a mapping with '{part}'"
                )
            if last:
                if value is None and tuple(parts[:i]) in DOTTED_KEY_SECTIONS:
                    node.pop(part, None)
                else:
                    node[part] = value
                return
            if node.get(part) is None:
                node[part] = [] if kinds[i + 1] in ("index", "name") else {}
            node = node[part]
        elif not isinstance(node, list):
            raise ConfigError(f"{label}: {parent} is {node!r} in the file, not a list")
        elif kind == "index":
            k = int(part)
            if k >= len(node):
                raise ConfigError(
                    f"{label}: '{where}': {parent} has {len(node)} entries; valid: "
                    + (f"0..{len(node) - 1}" if node else "none (the list is empty)")
                )
            if last:
                node[k] = value
                return
            node = node[k]
        else:  # name
            found = [j for j, e in enumerate(node) if isinstance(e, dict) and e.get("name") == part]
            if not found:
                raise ConfigError(
                    f"{label}: '{where}': no entry named '{part}' in {parent}; valid: "
                    f"{_names(node)}"
                )
            if last:
                node[found[0]] = value
                return
            node = node[found[0]]


def lookup(data: Any, parts: Sequence[str]) -> Any:
    """The value at a key (as :func:`apply_set` addresses it); KeyError if absent."""
    node = data
    for part in parts:
        if isinstance(node, dict):
            if part not in node:
                raise KeyError(part)
            node = node[part]
        elif isinstance(node, list):
            if part.isdigit() and int(part) < len(node):
                node = node[int(part)]
                continue
            named = [e for e in node if isinstance(e, dict) and e.get("name") == part]
            if not named:
                raise KeyError(part)
            node = named[0]
        else:
            raise KeyError(part)
    return node


def _valid_keys_at(loc: tuple[Any, ...]) -> str:
    """Field names of the schema section at a pydantic error location (for unknown keys)."""
    current: Any = Experiment
    for part in loc[:-1]:
        current = _unwrap_model(current)
        if isinstance(current, type) and issubclass(current, BaseModel):
            if part not in current.model_fields:
                return ""
            current = current.model_fields[part].annotation
        elif get_origin(current) in (dict, list):
            current = get_args(current)[-1]
        else:
            return ""
    current = _unwrap_model(current)
    if isinstance(current, type) and issubclass(current, BaseModel):
        return ", ".join(current.model_fields)
    return ""


def _named_loc(loc: tuple[Any, ...], data: Any) -> str:
    """An error location as a dotted key; entries of named lists by their name."""
    out: list[str] = []
    node = data
    for part in loc:
        name = None
        if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            entry = node[part]
            if isinstance(entry, dict) and isinstance(entry.get("name"), str):
                if GROUP_NAME.match(entry["name"]):
                    name = entry["name"]
        out.append(name if name is not None else str(part))
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        else:
            node = None
    return ".".join(out)


def _schema_loc_part(part: Any) -> bool:
    """Whether a pydantic location part is a key of the data (not a union branch's name)."""
    if isinstance(part, int):
        return True
    return not (part.startswith(("function-", "tuple[", "list[", "dict[")) or "[" in part)


def format_validation_error(source: str, err: ValidationError, data: Any = None) -> str:
    """One line: ``<file>: <field>: <problem> (got <value>)``, and how many more errors.

    With ``data`` (the validated dict), coupling groups are named by their name in the field.
    """
    errors = err.errors()
    locs = [tuple(p for p in e["loc"] if _schema_loc_part(p)) for e in errors]
    loc = locs[0]
    # the branches of a union (a number or 'critical'; a number or [low, high]) fail together:
    # report the branch that got deepest, or all of them
    branches = [(e, lc) for e, lc in zip(errors, locs, strict=True) if lc[: len(loc)] == loc]
    deepest = max(len(lc) for _, lc in branches)
    branches = [(e, lc) for e, lc in branches if len(lc) == deepest]
    first, loc = branches[0]
    field = _named_loc(loc, data)
    if first["type"] == "extra_forbidden":
        valid = _valid_keys_at(loc)
        msg = f"unknown key; valid keys: {valid}" if valid else "unknown key"
    elif first["type"] == "missing":
        msg = "required key is missing"
    else:
        texts = dict.fromkeys(e["msg"].removeprefix("Value error, ") for e, _ in branches)
        msg = ", or ".join(texts)
        if "input" in first and not isinstance(first["input"], dict):
            msg += f" (got {first['input']!r})"
    n_more = len({lc[: len(locs[0])] for lc in locs}) - 1
    more = f" (and {n_more} more)" if n_more > 0 else ""
    if not loc:  # a cross-field check: its message names the fields
        return f"{source}: {msg}{more}"
    return f"{source}: {field}: {msg}{more}"


def build_experiment(data: dict[str, Any], source: str, base_dir: Path) -> Experiment:
    """Validate a raw dict into an Experiment; the model path is resolved against base_dir."""
    try:
        exp = Experiment.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(source, err, data)) from None
    if not exp.model.is_absolute():
        exp.model = (base_dir / exp.model).resolve()
    return exp


def apply_sets(data: dict[str, Any], sets: Sequence[str] | None, label: str) -> dict[str, Any]:
    """Apply ``--set dotted.key=value`` overrides to an experiment dict in place.

    ``label`` (the file name) starts every error line. Returns ``data``. Coupling groups are
    addressed by name (``coupling.groups.ipsilateral.beta=0.3``); in the sweep sections
    everything after ``sweep.grid.``, ``sweep.zip.`` or ``sweep.random.ranges.`` is the swept
    key (``sweep.grid.neuron.w_s=[0.1, 0.2]``; the value null removes it).
    """
    for assignment in sets or []:
        parts, value = parse_set(assignment)
        where = f"{label}: --set {'.'.join(parts)}"
        if len(parts) == 3 and tuple(parts[:2]) in DOTTED_KEY_SECTIONS[:2] + (
            DOTTED_KEY_SECTIONS[3],
        ):
            check_sweep_key(parts[2], where)
        elif len(parts) == 4 and tuple(parts[:3]) == DOTTED_KEY_SECTIONS[2]:
            check_sweep_key(parts[3], where)
        apply_set(data, parts, value, where)
    return data


def read_with_sets(path: Path, sets: Sequence[str] | None) -> dict[str, Any]:
    """The experiment file as a dict with ``--set dotted.key=value`` overrides applied."""
    return apply_sets(read_yaml(path), sets, str(path))


def load_experiment(
    path: Path | str,
    sets: list[str] | None = None,
    *,
    seed: int | None = None,
    duration_s: float | None = None,
) -> Experiment:
    """Load and validate an experiment file, applying ``--set`` style overrides.

    Raises ConfigError with one line naming the file, the field and what is valid.
    """
    path = Path(path)
    data = read_with_sets(path, sets)
    if seed is not None:
        data["seed"] = seed
    if duration_s is not None:
        data["duration_s"] = duration_s
    return build_experiment(data, str(path), path.resolve().parent)
