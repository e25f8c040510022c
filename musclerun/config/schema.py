"""The experiment schema (pydantic v2): one experiment file, its top-level keys and its log.

The sections live beside it: the controller's (:mod:`~musclerun.config.controller`), the
body's (:mod:`~musclerun.config.body`), the world's (:mod:`~musclerun.config.environment`),
the sweep's and the search's (:mod:`~musclerun.config.studies`). Model-independent checks
live here; checks that need the MuJoCo model (muscle names, convex mixing weights) are done
in :mod:`musclerun.expand` when a run is resolved.
"""

from __future__ import annotations

import math
from pathlib import Path

from pydantic import Field, model_validator

from musclerun.config.body import BodyConfig
from musclerun.config.controller import (
    CouplingConfig,
    InitialStateConfig,
    MuscleConfig,
    NeuronConfig,
)
from musclerun.config.environment import EnvironmentConfig
from musclerun.config.fields import Flag, Integer, Number, Strict
from musclerun.config.studies import OptimizeConfig, SweepConfig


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
