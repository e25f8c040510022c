"""The experiment schema (pydantic v2) and loading an experiment file.

Every key carries its unit in the name and the paper's symbol in its description, so a
reader of the YAML finds w_s, w_y, a, tau_x, tau_b, y_b, K_s, gamma, alpha and beta.
Model-independent checks live here; checks that need the MuJoCo model (muscle names,
convex mixing weights) are done in :mod:`musclerun.expand` when a run is resolved.
"""

from __future__ import annotations

import math
import types
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from musclerun.errors import ConfigError


class Strict(BaseModel):
    """Base of every schema section: unknown keys are errors, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class NeuronOverride(Strict):
    """Per-muscle overrides of the neuron parameters (any subset)."""

    tau_x_s: float | None = Field(None, gt=0, description="tau_x: membrane time constant [s]")
    tau_b_s: float | None = Field(None, gt=0, description="tau_b: threshold time constant [s]")
    a: float | None = Field(None, gt=0, description="a: sigmoid gain [1]")
    w_s: float | None = Field(None, description="w_s: sensory weight of s_rel [1]")
    w_y: float | None = Field(None, description="w_y: excitatory self-coupling [1]")
    y_b: float | None = Field(None, gt=0, lt=1, description="y_b: target mean activity [1]")


class NeuronConfig(Strict):
    """Neuron parameters (paper eqs. 1-2), the defaults of every muscle's neuron."""

    tau_x_s: float = Field(0.05, gt=0, description="tau_x: membrane time constant [s]")
    tau_b_s: float = Field(0.5, gt=0, description="tau_b: threshold time constant [s]")
    a: float = Field(10.0, gt=0, description="a: sigmoid gain [1]")
    w_s: float = Field(1.0, description="w_s: sensory weight of s_rel [1]")
    w_y: float = Field(0.05, description="w_y: excitatory self-coupling [1]")
    y_b: float = Field(0.5, gt=0, lt=1, description="y_b: target mean activity [1]")
    overrides: dict[str, NeuronOverride] = Field(
        default_factory=dict, description="muscle name -> parameters that differ for it"
    )


class MuscleOverride(Strict):
    """Per-muscle overrides of the muscle parameters (any subset)."""

    K_s_N: float | None = Field(None, gt=0, description="K_s: proportional gain [N]")
    gamma_N_s_per_m: float | Literal["critical"] | None = Field(
        None, description="gamma: damping [N s/m] or 'critical'"
    )
    F_max_N: float | None = Field(None, gt=0, description="largest pulling force [N]")


class MuscleConfig(Strict):
    """Muscle force law (paper eq. 3): F = -gamma ds/dt + K_s (s_t - s)/(s_max - s_min) <= 0."""

    K_s_N: float = Field(100.0, gt=0, description="K_s: proportional gain [N]")
    gamma_N_s_per_m: float | Literal["critical"] = Field(
        "critical",
        description="gamma: damping [N s/m], or 'critical' = 2 sqrt(m_eff K_s/(s_max-s_min))",
    )
    F_max_N: float = Field(50.0, gt=0, description="largest pulling force [N] (forcerange)")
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
    beta: float = Field(..., ge=0, le=1, description="beta: inter-leg weight [1]")
    target: str = Field(..., description="muscle of the target leg, e.g. 'up'")
    source: str = Field(..., description="neuron of the source leg, e.g. 'down'")
    pairs: list[tuple[str, str]] = Field(..., description="(target leg, source leg) pairs")
    both_ways: bool = Field(True, description="also couple each pair in the reverse direction")


class ExtraCoupling(Strict):
    """One explicit coupling: the target muscle's s_t mixes the source neuron's y."""

    target: str = Field(..., description="muscle whose target length is mixed")
    source: str = Field(..., description="neuron whose activity enters it")
    weight: float = Field(..., ge=0, le=1, description="mixing weight [1]")


class CouplingConfig(Strict):
    """Force-mediated coupling (paper eqs. 5-6): mixing of neuron activities into muscle targets.

    ``s_t,i = s_min + span (W y)_i``; W's off-diagonal entries come from the circles (alpha),
    the groups (beta) and the extra couplings, and the self weight is 1 minus their sum.
    """

    alpha: float = Field(0.0, ge=0, le=1, description="alpha: intra-joint/intra-leg weight [1]")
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


RangeOrValue = float | tuple[float, float]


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

    enabled: bool = Field(True, description="write an MCAP log")
    path: Path | None = Field(
        None,
        description="log file; relative paths are relative to the working directory; "
        "default out/<name>.mcap",
    )
    rate_hz: float = Field(100.0, gt=0, description="log rate [Hz]; divides the control rate")
    flush_interval_s: float = Field(
        1.0, gt=0, description="flush to disk every this much simulated time [s]"
    )
    scene_rate_hz: float = Field(
        50.0, ge=0, description="Foxglove 3D scene (/tf transforms) rate [Hz]; 0 turns it off"
    )


class LinearRange(Strict):
    """``num`` evenly spaced values from ``start`` to ``stop`` (both included)."""

    start: float
    stop: float
    num: int = Field(..., ge=1, le=100_000)

    def values(self) -> list[float]:
        if self.num == 1:
            return [self.start]
        step = (self.stop - self.start) / (self.num - 1)
        return [self.start + i * step for i in range(self.num)]


SweepValues = list[Any] | LinearRange


class RandomSweep(Strict):
    """``n`` points drawn uniformly from per-key [low, high] ranges with their own seed."""

    n: int = Field(..., ge=1, le=100_000, description="number of random points")
    seed: int = Field(0, ge=0, description="seed of the draw (independent of the run seeds)")
    ranges: dict[str, tuple[float, float]] = Field(..., description="dotted key -> [low, high]")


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
    seeds: int | list[int] | None = Field(
        None, description="a count (seeds 0..n-1) or a list of seeds; default: the base seed"
    )


class Experiment(Strict):
    """One experiment file: a robot model, controller parameters, a duration, a log."""

    name: str = Field(..., min_length=1, description="experiment name (used for default paths)")
    description: str = Field("", description="free text")
    model: Path = Field(..., description="MJCF model file, relative to the experiment file")
    duration_s: float = Field(..., gt=0, description="simulated time [s]")
    timestep_s: float = Field(0.002, gt=0, le=0.02, description="physics timestep [s]")
    control_period_s: float | None = Field(
        None,
        gt=0,
        description="neuron update period [s], an integer multiple of timestep_s; "
        "default: timestep_s",
    )
    seed: int = Field(0, ge=0, description="seed of the random initial state")
    neuron: NeuronConfig = Field(default_factory=lambda: NeuronConfig())
    muscle: MuscleConfig = Field(default_factory=lambda: MuscleConfig())
    coupling: CouplingConfig = Field(default_factory=lambda: CouplingConfig())
    initial_state: InitialStateConfig = Field(default_factory=lambda: InitialStateConfig())
    log: LogConfig = Field(default_factory=lambda: LogConfig())
    sweep: SweepConfig | None = Field(
        None, description="expansion into many runs (musclerun sweep); see SweepConfig"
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
        return self


# --------------------------------------------------------------------------- loading


def read_yaml(path: Path) -> dict[str, Any]:
    """Read an experiment file into a dict; errors name the file, line and column."""
    if not path.is_file():
        raise ConfigError(f"{path}: experiment file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        raise ConfigError(f"{path}: YAML syntax error at {where}: {err.problem}") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: YAML error: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of experiment keys at the top level")
    return data


def parse_set(assignment: str) -> tuple[list[str], Any]:
    """Split ``dotted.key=value`` into its path and a YAML-parsed value."""
    key, sep, raw = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {assignment!r}: expected dotted.key=value")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        value = raw
    return key.strip().split("."), value


def _unwrap_model(annotation: Any) -> Any:
    """The BaseModel (or dict/list type) inside Optional[...] / Union annotations."""
    origin = get_origin(annotation)
    if origin in (Union, types.UnionType):
        for arg in get_args(annotation):
            if arg is not type(None):
                return _unwrap_model(arg)
    return annotation


def check_key_path(schema: type[BaseModel], parts: list[str], label: str) -> None:
    """Raise ConfigError unless ``parts`` names a field of the schema (dict keys are free)."""
    current: Any = schema
    for i, part in enumerate(parts):
        where = ".".join(parts[: i + 1])
        if isinstance(current, type) and issubclass(current, BaseModel):
            fields = current.model_fields
            if part not in fields:
                valid = ", ".join(fields)
                raise ConfigError(f"{label}: unknown key '{where}'; valid here: {valid}")
            current = _unwrap_model(fields[part].annotation)
        elif get_origin(current) is dict:
            current = _unwrap_model(get_args(current)[1])
        elif get_origin(current) is list:
            if not part.isdigit():
                raise ConfigError(f"{label}: '{where}' must be a list index")
            current = _unwrap_model(get_args(current)[0])
        else:
            raise ConfigError(f"{label}: '{'.'.join(parts[:i])}' has no sub-keys")


def apply_set(data: dict[str, Any], parts: list[str], value: Any) -> None:
    """Set ``data[parts[0]][parts[1]]... = value`` in place, creating mappings as needed."""
    node: Any = data
    for part in parts[:-1]:
        if isinstance(node, list):
            node = node[int(part)]
            continue
        if not isinstance(node.get(part), dict | list):
            node[part] = {}
        node = node[part]
    if isinstance(node, list):
        node[int(parts[-1])] = value
    else:
        node[parts[-1]] = value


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


def format_validation_error(source: str, err: ValidationError) -> str:
    """One line: ``<file>: <field>: <problem> (got <value>)``, and how many more errors."""
    errors = err.errors()
    first = errors[0]
    loc = tuple(p for p in first["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    field = ".".join(str(p) for p in loc)
    if first["type"] == "extra_forbidden":
        valid = _valid_keys_at(loc)
        msg = f"unknown key; valid keys: {valid}" if valid else "unknown key"
    elif first["type"] == "missing":
        msg = "required key is missing"
    else:
        msg = first["msg"].removeprefix("Value error, ")
        if "input" in first and not isinstance(first["input"], dict):
            msg += f" (got {first['input']!r})"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    if not loc:  # a cross-field check: its message names the fields
        return f"{source}: {msg}{more}"
    return f"{source}: {field}: {msg}{more}"


def build_experiment(data: dict[str, Any], source: str, base_dir: Path) -> Experiment:
    """Validate a raw dict into an Experiment; the model path is resolved against base_dir."""
    try:
        exp = Experiment.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(source, err)) from None
    if not exp.model.is_absolute():
        exp.model = (base_dir / exp.model).resolve()
    return exp


def apply_sets(data: dict[str, Any], sets: Sequence[str] | None, label: str) -> dict[str, Any]:
    """Apply ``--set dotted.key=value`` overrides to an experiment dict in place.

    ``label`` (the file name) starts every error line. Returns ``data``.
    """
    for assignment in sets or []:
        parts, value = parse_set(assignment)
        check_key_path(Experiment, parts, f"{label}: --set {'.'.join(parts)}")
        apply_set(data, parts, value)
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
