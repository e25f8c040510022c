"""The controller's sections of an experiment: the neuron (paper eqs. 1-2), the muscle
force law (eq. 3), the coupling that mixes neuron activities into muscle targets (eqs. 5-6)
and the initial neuron states.

Every key carries its unit in the name and the paper's symbol in its description, so a
reader of the YAML finds w_s, w_y, a, tau_x, tau_b, y_b, K_s, gamma, alpha and beta.
"""

from __future__ import annotations

from typing import Any, Literal

import pydantic
from pydantic import Field, model_validator

from musclerun.config.fields import GROUP_NAME, Flag, Number, Strict
from musclerun.neuron_parameters import PARAMETERS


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
