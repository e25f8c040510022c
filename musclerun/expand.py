"""Experiment -> fully resolved run: per-muscle parameter arrays, mixing matrix, model checks.

Resolution needs the model (muscle names, length ranges, effective masses), so the
checks that name muscles live here; they raise ConfigError naming the experiment file
and the field.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from musclerun.body import Body
from musclerun.config import Experiment, RangeOrValue
from musclerun.errors import ConfigError, ModelError, one_line
from musclerun.model_file import ModelSource
from musclerun.muscles import MuscleSetup, check_actuators
from musclerun.neuron import NeuronParams
from musclerun.neuron_parameters import KEYS
from musclerun.world import WorldInfo

FloatArray = NDArray[np.float64]
NEURON_KEYS = KEYS  # the neuron parameters (musclerun.neuron_parameters)
WEIGHT_TOL = 1e-9


@dataclass
class ResolvedRun:
    """Everything a simulation needs, in muscle order (arrays of shape (n_muscles,))."""

    experiment: Experiment
    source: str
    body: Body
    neuron: NeuronParams
    muscle: MuscleSetup
    mixing: FloatArray  # (n, n): s_t = s_min + span * mixing @ y
    s_min_m: FloatArray
    s_max_m: FloatArray
    effective_mass_kg: FloatArray
    x0: FloatArray
    b0: FloatArray
    run_id: str = "run"
    overrides: dict[str, Any] = field(default_factory=dict)
    world: WorldInfo | None = None  # what the environment built (musclerun.world)

    @property
    def muscle_names(self) -> list[str]:
        return self.body.muscle_names

    @property
    def model(self) -> ModelSource:
        """The model this run compiles, simulates and logs (``model.xml`` and its assets)."""
        return self.body.source

    def summary(self) -> dict[str, Any]:
        """JSON-serialisable resolved values (logged and shown by ``validate``)."""
        return {
            "muscles": self.muscle_names,
            "s_min_m": self.s_min_m.tolist(),
            "s_max_m": self.s_max_m.tolist(),
            "effective_mass_kg": self.effective_mass_kg.tolist(),
            "gamma_N_s_per_m": self.muscle.gamma_N_s_per_m.tolist(),
            "K_s_N": self.muscle.K_s_N.tolist(),
            "F_max_N": self.muscle.F_max_N.tolist(),
            "neuron": {k: getattr(self.neuron, k).tolist() for k in NEURON_KEYS},
            "mixing": self.mixing.tolist(),
            "x0": self.x0.tolist(),
            "b0": self.b0.tolist(),
        }


def _check_names(source: str, field_name: str, names: list[str], valid: list[str]) -> None:
    for name in names:
        if name not in valid:
            raise ConfigError(
                f"{source}: {field_name}: unknown muscle '{name}'; valid: {', '.join(valid)}"
            )


def neuron_params(exp: Experiment, names: list[str], source: str) -> NeuronParams:
    """Per-muscle neuron parameters: the defaults with the per-muscle overrides applied."""
    _check_names(source, "neuron.overrides", list(exp.neuron.overrides), names)
    values = {k: np.full(len(names), float(getattr(exp.neuron, k))) for k in NEURON_KEYS}
    for muscle, override in exp.neuron.overrides.items():
        i = names.index(muscle)
        for k in NEURON_KEYS:
            v = getattr(override, k)
            if v is not None:
                values[k][i] = v
    return NeuronParams(**values)


def muscle_setup(
    exp: Experiment, body: Body, span_m: FloatArray, source: str
) -> tuple[MuscleSetup, FloatArray]:
    """Per-muscle force-law parameters with ``gamma: critical`` resolved; and m_eff [kg]."""
    names = body.muscle_names
    _check_names(source, "muscle.overrides", list(exp.muscle.overrides), names)
    n = len(names)
    K = np.full(n, exp.muscle.K_s_N)
    F = np.full(n, exp.muscle.F_max_N)
    gammas: list[float | str] = [exp.muscle.gamma_N_s_per_m] * n
    for muscle, o in exp.muscle.overrides.items():
        i = names.index(muscle)
        if o.K_s_N is not None:
            K[i] = o.K_s_N
        if o.F_max_N is not None:
            F[i] = o.F_max_N
        if o.gamma_N_s_per_m is not None:
            gammas[i] = o.gamma_N_s_per_m
    m_eff = body.effective_mass()
    critical = 2.0 * np.sqrt(m_eff * K / span_m)
    gamma = np.array([critical[i] if g == "critical" else float(g) for i, g in enumerate(gammas)])
    return MuscleSetup(K_s_N=K, gamma_N_s_per_m=gamma, F_max_N=F), m_eff


def mixing_matrix(
    exp: Experiment, names: list[str], source: str, leg_muscle: Callable[[str, str], str]
) -> FloatArray:
    """The force-mediated coupling matrix W (n, n); every row a convex combination.

    Off-diagonal weights: alpha from each muscle to the next one in its circle, beta from
    each group's (target leg, target muscle) to (source leg, source neuron), and the extra
    couplings. The self weight W_ii = 1 - sum of the others must be >= 0. ``leg_muscle(leg,
    role)`` names a leg's muscle by its role (:meth:`musclerun.bodymap.BodyMap.leg_muscle`).
    """
    c = exp.coupling
    n = len(names)
    off = np.zeros((n, n))

    def idx(name: str, where: str) -> int:
        _check_names(source, where, [name], names)
        return names.index(name)

    circles = [list(circle) for circle in c.circles]
    circles += [[leg_muscle(leg, m) for m in c.leg_circle] for leg in c.legs]
    for k, circle in enumerate(circles):
        for i, muscle in enumerate(circle):
            nxt = circle[(i + 1) % len(circle)]
            off[idx(muscle, f"coupling.circles[{k}]"), idx(nxt, f"coupling.circles[{k}]")] += (
                c.alpha
            )
    for g in c.groups:
        pairs = list(g.pairs) + ([(b, a) for a, b in g.pairs] if g.both_ways else [])
        for tgt_leg, src_leg in pairs:
            where = f"coupling.groups[{g.name}]"
            target = idx(leg_muscle(tgt_leg, g.target), where)
            off[target, idx(leg_muscle(src_leg, g.source), where)] += g.beta
    for k, e in enumerate(c.extra):
        where = f"coupling.extra[{k}]"
        off[idx(e.target, where), idx(e.source, where)] += e.weight
    np.fill_diagonal(off, 0.0)
    self_weight = 1.0 - off.sum(axis=1)
    bad = np.flatnonzero(self_weight < -WEIGHT_TOL)
    if bad.size:
        i = int(bad[0])
        raise ConfigError(
            f"{source}: coupling: the weights of muscle '{names[i]}' sum to "
            f"{off[i].sum():.3f} > 1; its self weight 1 - (alpha + betas) must be >= 0"
        )
    return off + np.diag(np.clip(self_weight, 0.0, None))


def _draw(spec: RangeOrValue, n: int, rng: np.random.Generator) -> FloatArray:
    if isinstance(spec, tuple):
        return rng.uniform(spec[0], spec[1], size=n)
    return np.full(n, float(spec))


def resolve(
    exp: Experiment, source: str | Path = "experiment", *, model: ModelSource | None = None
) -> ResolvedRun:
    """Compile the model and resolve every per-muscle quantity of an experiment.

    ``model`` is the model to compile instead of the file ``exp.model`` (a rerun passes the
    ``model.xml`` and assets its log carries); ``run.model`` is what the run compiled.
    """
    from musclerun.assemble import run_model
    from musclerun.events import Schedule
    from musclerun.world import world_info

    source = str(source)
    try:
        try:
            compiled = None
            if model is None:  # the file, its muscle actuators and its world, compiled once
                model, compiled = run_model(exp, source)
            body = Body(exp.model, model, exp.body, compiled=compiled)
        except ModelError as err:
            raise ConfigError(f"{source}: model: {err}") from None
        check_actuators(body, source)  # body.actuators: keep needs actuators it can drive
        world = world_info(body.model, exp.environment, exp.seed)
        Schedule.of(exp.environment, body, exp.control_dt_s, source)  # checks legs and torso
        names = body.muscle_names
        neuron = neuron_params(exp, names, source)
        s_min, s_max = body.length_range()
        setup, m_eff = muscle_setup(exp, body, s_max - s_min, source)
    except mujoco.FatalError as err:  # e.g. its memory ran out in the muscles' length sweep
        raise ConfigError(
            f"{source}: model: {exp.model}: MuJoCo stopped while the run was prepared: "
            f"{one_line(err)}"
        ) from None
    mixing = mixing_matrix(exp, names, source, body.leg_muscle)
    rng = np.random.default_rng(exp.seed)
    x0 = _draw(exp.initial_state.x, len(names), rng)
    b0 = _draw(exp.initial_state.b, len(names), rng)
    body.model.opt.timestep = exp.timestep_s
    body.configure_muscles(setup, s_min, s_max)
    return ResolvedRun(
        experiment=exp,
        source=source,
        body=body,
        neuron=neuron,
        muscle=setup,
        mixing=mixing,
        s_min_m=s_min,
        s_max_m=s_max,
        effective_mass_kg=m_eff,
        x0=x0,
        b0=b0,
        world=world,
    )
