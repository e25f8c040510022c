"""The ``body`` section: how a model maps onto muscles, legs and a torso, the muscles built
on joints, and what becomes of the model's own actuators."""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Sequence
from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    SerializerFunctionWrapHandler,
    field_validator,
    model_serializer,
    model_validator,
)

from musclerun.config.fields import Integer, Number, Strict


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
    antagonists: (
        list[
            Annotated[list[Annotated[str, Field(min_length=1)]], Field(min_length=2, max_length=2)]
        ]
        | None
    ) = Field(
        None,
        min_length=1,
        description="antagonistic muscle pairs [[a, b], ...] for the analysis (lag of b "
        "against a), in this order, instead of the pairs found in the muscle names; each "
        "name a muscle of the run, two different muscles per pair, no pair twice",
    )

    @field_validator("antagonists")
    @classmethod
    def _distinct_pairs(cls, pairs: list[list[str]] | None) -> list[list[str]] | None:
        """Two different muscles per pair, and no pair (in either order) given twice."""
        seen: set[frozenset[str]] = set()
        for a, b in pairs or []:
            if a == b:
                raise ValueError(f"muscle '{a}' is paired with itself; a pair is two muscles")
            if frozenset((a, b)) in seen:
                raise ValueError(f"the pair [{a}, {b}] is given twice")
            seen.add(frozenset((a, b)))
        return pairs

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
BODY_KEYS_OMITTED_AT_DEFAULT = ("actuators", "auto_muscles", "antagonists")
