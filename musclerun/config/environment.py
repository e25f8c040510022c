"""The ``environment`` section: the world around the robot (terrain, friction, payload,
pushes, damage, obstacles)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from musclerun.config.fields import Integer, Number, Strict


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
