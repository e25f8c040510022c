"""Mutation testing of the science core: ``make mutation``.

Each mutation below breaks one piece of the science on purpose (a sign, a factor, a term,
an ignored setting, a swapped field, a delay). For every mutation the repository is copied
to a temporary folder, the one change is applied there, and the whole test suite runs
against the copy (``PYTHONPATH`` points at it, so subprocess tests use it too) until the
first failure. A mutation that no test catches is a *survivor*: either a gap in the tests or
an equivalent change, to be explained. Nothing in the working tree is changed.

Run: ``.venv/bin/python studies/mutation.py [--workers N] [--only ID ...] [--json PATH]``.
``--only`` takes ids separated by spaces or commas (``--only a,b``); ``--tests`` the pytest
paths each mutant runs (default: all of ``tests``); ``--list`` shows the ids.
A mutation whose text no longer occurs exactly once in its file is reported as ``stale``
(the code moved on: update the list).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    """Replace ``find`` (exactly one occurrence in ``path``) by ``replace``."""

    id: str
    path: str
    find: str
    replace: str
    what: str


M = Mutation
MUTATIONS: tuple[Mutation, ...] = (
    # ------------------------------------------------------------ neuron (paper eqs. 1-2, 7)
    M(
        "hopf-2-over-a",
        "musclerun/neuron.py",
        "np.asarray(4.0 / params.a + params.tau_x_s",
        "np.asarray(2.0 / params.a + params.tau_x_s",
        "hopf_margin uses 2/a instead of 4/a",
    ),
    M(
        "hopf-line-2-over-a",
        "musclerun/neuron.py",
        "return 4.0 / a + tau_x_s / tau_b_s",
        "return 2.0 / a + tau_x_s / tau_b_s",
        "hopf_line_w_y uses 2/a instead of 4/a",
    ),
    M(
        "y_b-ignored",
        "musclerun/neuron.py",
        "np.subtract(y, p.y_b, out=tmp)",
        "np.subtract(y, 0.5, out=tmp)",
        "y_b ignored (fixed at 1/2)",
    ),
    M(
        "w_y-sign",
        "musclerun/neuron.py",
        "np.multiply(p.w_y, y, out=tmp)\n        u += tmp",
        "np.multiply(p.w_y, y, out=tmp)\n        u -= tmp",
        "the sign of the w_y term flipped",
    ),
    M(
        "explicit-euler-x",
        "musclerun/neuron.py",
        "self.decay = np.exp(-self.dt / params.tau_x_s)",
        "self.decay = 1.0 - self.dt / params.tau_x_s",
        "x integrated with explicit Euler instead of its exact linear solution",
    ),
    M(
        "sigmoid-sign",
        "musclerun/neuron.py",
        "np.subtract(self.x, self.b, out=tmp)",
        "np.subtract(self.b, self.x, out=tmp)",
        "y = 1/(1 + exp(a (x - b))): activity falls with x",
    ),
    M(
        "no-mixing",
        "musclerun/neuron.py",
        "sparse_rows(self.span[:, None] * self.mixing)",
        "sparse_rows(np.diag(self.span))",
        "targets ignore the mixing matrix (no force-mediated coupling)",
    ),
    M(
        "s_rel-not-normalised",
        "musclerun/neuron.py",
        "s_rel *= self.inv_span\n",
        "\n",
        "s_rel = s - s_min (not divided by the span)",
    ),
    M(
        "tau_b-is-tau_x",
        "musclerun/neuron.py",
        "self.db_gain = self.dt / params.tau_b_s",
        "self.db_gain = self.dt / params.tau_x_s",
        "the threshold b evolves with tau_x",
    ),
    M(
        "coupling-transposed",
        "musclerun/neuron.py",
        "values[: len(cols), i] = matrix[i, cols]",
        "values[: len(cols), i] = matrix[cols, i]",
        "the coupling's sparse rows read W's columns (W transposed)",
    ),
    M(
        "numpy-tanh",
        "musclerun/neuron.py",
        "values[:] = list(map(math.tanh, values.tolist()))",
        "np.tanh(values, out=values)",
        "the Python loop's tanh is numpy's (its own rounding, CPU-dependent)",
    ),
    # ------------------------------------------------------------ the compiled step loop
    M(
        "c-w_y-is-w_s",
        "musclerun/_steploop.c",
        "tmp[i] = c->w_y[i] * y[i];",
        "tmp[i] = c->w_s[i] * y[i];",
        "the compiled loop reads w_s where it needs w_y",
    ),
    M(
        "c-coupling-first-entry-only",
        "musclerun/_steploop.c",
        "acc += y[c->mix_column[j * n + i]] * c->mix_value[j * n + i];",
        "acc += 0.0;",
        "the compiled loop's coupling keeps only each row's first entry",
    ),
    M(
        "c-gather-source-unchecked",
        "musclerun/_steploop.c",
        "if (a < lo || a + v->len > hi) {",
        "if (0) {",
        "a gather that reads a copy of MuJoCo's array is not refused",
    ),
    M(
        "auto-muscles-same-side",
        "musclerun/auto_muscles.py",
        "zip(cfg.tendon_names([joint]), (-r, r), strict=True)",
        "zip(cfg.tendon_names([joint]), (-r, -r), strict=True)",
        "both auto muscles of a joint pull the same way (no antagonist pair)",
    ),
    # ------------------------------------------------------------ resolution and coupling
    M(
        "neuron-overrides-ignored",
        "musclerun/expand.py",
        "                values[k][i] = v",
        "                pass",
        "per-muscle neuron.overrides ignored",
    ),
    M(
        "muscle-overrides-ignored",
        "musclerun/expand.py",
        "for muscle, o in exp.muscle.overrides.items():",
        "for muscle, o in {}.items():  # type: ignore[var-annotated]",
        "per-muscle muscle.overrides ignored",
    ),
    M(
        "critical-damping-factor",
        "musclerun/expand.py",
        "critical = 2.0 * np.sqrt(m_eff * K / span_m)",
        "critical = np.sqrt(m_eff * K / span_m)",
        "critical damping without the factor 2",
    ),
    M(
        "circles-ignored",
        "musclerun/expand.py",
        "circles = [list(circle) for circle in c.circles]",
        "circles: list[list[str]] = []",
        "coupling.circles ignored",
    ),
    M(
        "circle-reversed",
        "musclerun/expand.py",
        "nxt = circle[(i + 1) % len(circle)]",
        "nxt = circle[(i - 1) % len(circle)]",
        "each muscle mixes the previous one of its circle, not the next",
    ),
    M(
        "both-ways-always",
        "musclerun/expand.py",
        "([(b, a) for a, b in g.pairs] if g.both_ways else [])",
        "[(b, a) for a, b in g.pairs]",
        "both_ways: false ignored",
    ),
    M(
        "extra-ignored",
        "musclerun/expand.py",
        "for k, e in enumerate(c.extra):",
        "for k, e in enumerate([]):  # type: ignore[var-annotated]",
        "coupling.extra ignored",
    ),
    M(
        "self-weight-one",
        "musclerun/expand.py",
        "return off + np.diag(np.clip(self_weight, 0.0, None))",
        "return off + np.eye(n)",
        "self weight 1 instead of 1 - (alpha + betas)",
    ),
    M(
        "initial-range-ignored",
        "musclerun/expand.py",
        "return rng.uniform(spec[0], spec[1], size=n)",
        "return np.full(n, float(spec[0]))",
        "initial-state ranges ignored (the low end is used)",
    ),
    # ------------------------------------------------------------ body: force law, readouts
    M(
        "muscles-push",
        "musclerun/muscles.py",
        "m.actuator_forcerange[a] = (-setup.F_max_N[i], 0.0)",
        "m.actuator_forcerange[a] = (-setup.F_max_N[i], setup.F_max_N[i])",
        "muscles may push (no pull-only cut)",
    ),
    M(
        "no-damping",
        "musclerun/muscles.py",
        "m.actuator_biasprm[a, 2] = -setup.gamma_N_s_per_m[i]",
        "m.actuator_biasprm[a, 2] = 0.0",
        "the damping term -gamma ds/dt dropped from the force law",
    ),
    M(
        "span-too-large",
        "musclerun/muscles.py",
        "s_min[k], s_max[k] = min(lengths), max(lengths)",
        "s_min[k], s_max[k] = min(lengths), max(lengths) + 0.1 * (max(lengths) - min(lengths))",
        "the length range overstates s_max by 10% of the span",
    ),
    M(
        "protraction-reads-lift",
        "musclerun/readouts.py",
        "q = np.asarray(self.data.qpos[self.body.swing_qpos])",
        "q = np.asarray(self.data.qpos[self.body.lift_qpos])",
        "the protraction readout returns the lift angle",
    ),
    M(
        "logged-protraction-reads-lift",
        "musclerun/readouts.py",
        '"protraction", array="qpos", start=lambda b: b.swing_qpos,',
        '"protraction", array="qpos", start=lambda b: b.lift_qpos,',
        "the registry's protraction gathers the lift joints (the logged /legs protraction)",
    ),
    M(
        "muscle-force-read-at-the-state",
        "musclerun/readouts.py",
        'Readout("force", applied=True, array="actuator_force"',
        'Readout("force", applied=False, array="actuator_force"',
        "the logged muscle force is read before mj_step2 (the previous period's force)",
    ),
    M(
        "obstacle-position-width-one",
        "musclerun/readouts.py",
        'Readout("obstacle_position", 3, read=',
        'Readout("obstacle_position", 1, read=',
        "an obstacle's logged position holds one value instead of x, y, z",
    ),
    # ------------------------------------------------------------ the step loop and the log
    M(
        "neurons-x-b-swapped",
        "musclerun/streams.py",
        'CONTROLLER_QUANTITIES: tuple[str, ...] = ("x", "b", "y", "length_rel", "target")',
        'CONTROLLER_QUANTITIES: tuple[str, ...] = ("b", "x", "y", "length_rel", "target")',
        "x and b swapped in /neurons",
    ),
    M(
        "legs-swapped",
        "musclerun/streams.py",
        '(("protraction", "protraction", "rad"), ("lift", "lift", "rad")),',
        '(("protraction", "lift", "rad"), ("lift", "protraction", "rad")),',
        "protraction and lift swapped in /legs",
    ),
    M(
        "feedback-delayed",
        "musclerun/steploop.py",
        "                target = ctrl.step(length)\n",
        "                target = ctrl.step(previous if k > k0 else length)\n"
        "                previous = length.copy()\n",
        "the sensory feedback delayed by one control period",
    ),
    M(
        "periodic-flush-off",
        "musclerun/simulate.py",
        "                if writer is not None and k % flush_every == 0:\n",
        "                if False:\n",
        "the periodic flush turned off",
    ),
    M(
        "instability-unchecked",
        "musclerun/simulate.py",
        "                if bad:\n",
        "                if False:\n",
        "NaN and MuJoCo warnings never stop a run",
    ),
    # ------------------------------------------------------------ gait metrics
    M(
        "r_tri-sum-not-difference",
        "musclerun/gait/tripod.py",
        "r_tri = float(np.mean(np.abs(0.5 * (za - zb))))",
        "r_tri = float(np.mean(np.abs(0.5 * (za + zb))))",
        "R_tri adds the tripods instead of taking them in anti-phase",
    ),
    M(
        "tcs-stance-overlap",
        "musclerun/gait/tripod.py",
        "t2 = max(0.0, min(ends) - max(starts))",
        "t2 = max(0.0, max(ends) - max(starts))",
        "TCS: t2 measures the wrong interval (not the time all three swing together)",
    ),
    M(
        "tetrapod-template-wrong",
        "musclerun/gait/legs.py",
        '"tetrapod": (0.0, 1 / 3, 2 / 3, 2 / 3, 0.0, 1 / 3),',
        '"tetrapod": (0.0, 2 / 3, 1 / 3, 1 / 3, 0.0, 2 / 3),',
        "the tetrapod template runs backwards",
    ),
    M(
        "duty-factor-per-sample-off",
        "musclerun/gait/strides.py",
        "duty = (cum[td[1:]] - cum[td[:-1]]) / np.diff(td)",
        "duty = (cum[td[1:]] - cum[td[:-1]]) / (np.diff(td) + 1)",
        "the duty factor divides by one sample too many",
    ),
    M(
        "cost-of-transport-no-g",
        "musclerun/gait/motion.py",
        "return work_J / (mass_kg * gravity_m_per_s2 * abs(distance_m))",
        "return work_J / (mass_kg * abs(distance_m))",
        "cost of transport without g",
    ),
    M(
        "no-file-flush-after-chunk",
        "musclerun/record/writer.py",
        "                uncompressed_size=pos,\n            )\n        )\n        f.flush()\n",
        "                uncompressed_size=pos,\n            )\n        )\n",
        "a finished chunk is not handed to the OS (no file flush)",
    ),
    # ------------------------------------------------------------ the world (musclerun/world.py)
    M(
        "friction-no-priority",
        "musclerun/world.py",
        "            g.priority = 1",
        "            g.priority = 0",
        "the ground friction without priority: MuJoCo takes the larger of floor and feet",
    ),
    M(
        "payload-offset-ignored",
        "musclerun/world.py",
        "        load.pos = list(env.payload_offset_m)",
        "        load.pos = [0.0, 0.0, 0.0]",
        "payload_offset_m ignored (the payload sits at the torso's origin)",
    ),
    M(
        "obstacle-ignores-slope",
        "musclerun/world.py",
        "floor_z = ground + math.tan(math.radians(slope_deg)) * (cx - start[0])",
        "floor_z = ground",
        "an obstacle on a slope stands on the flat floor level, not on the slope",
    ),
    # ------------------------------------------------------------ events (musclerun/events.py)
    M(
        "push-one-period-long",
        "musclerun/events.py",
        'and k >= e.start_k + e.detail["periods"]',
        'and k > e.start_k + e.detail["periods"]',
        "a push acts one control period longer than its n periods (impulse too large)",
    ),
    M(
        "amputated-leg-keeps-mass",
        "musclerun/events.py",
        "                    m.body_mass[b] = AMPUTATED_MASS_KG\n",
        "\n",
        "an amputated lower leg keeps its mass",
    ),
    M(
        "leg-muscles-lift-only",
        "musclerun/readouts.py",
        "dofs = [int(m.jnt_dofadr[lift_joint]), int(m.jnt_dofadr[swing_joint])]",
        "dofs = [int(m.jnt_dofadr[lift_joint])]",
        "a lost leg's muscles: only those of its lift joint (the swing muscles keep pulling)",
    ),
    # ------------------------------------------------------------ robustness metrics
    M(
        "up-z-wrong-axis",
        "musclerun/analysis/environment.py",
        "_, x, y, _ = (q / np.linalg.norm(q, axis=1, keepdims=True)).T",
        "_, x, _, y = (q / np.linalg.norm(q, axis=1, keepdims=True)).T",
        "torso up_z from (x, z) of the quaternion: yaw counts as tilt, pitch does not",
    ),
    M(
        "recovery-ignores-coordination",
        "musclerun/analysis/robustness.py",
        "ok = (np.abs(speed - v_ref) <= band) & (np.abs(coord - c_ref) <= COORDINATION_BAND)",
        "ok = np.abs(speed - v_ref) <= band",
        "push recovery judged by the speed band alone (coordination band ignored)",
    ),
    M(
        "damage-before-ignores-previous-event",
        "musclerun/analysis/robustness.py",
        "before0 = max(run.start_s, _previous_end(bounds, at))",
        "before0 = run.start_s",
        "the before-damage window reaches back over an earlier event",
    ),
    M(
        "obstacle-threshold-no-g",
        "musclerun/analysis/robustness.py",
        "threshold = OBSTACLE_CONTACT_FRACTION * run.walk.mass_kg * gait.GRAVITY_M_PER_S2",
        "threshold = OBSTACLE_CONTACT_FRACTION * run.walk.mass_kg",
        "the obstacle contact threshold in kg, not N (5% of the mass, not of the weight)",
    ),
    M(
        "speed-band-wider",
        "musclerun/analysis/robustness.py",
        "SPEED_BAND_FRACTION = 0.25",
        "SPEED_BAND_FRACTION = 0.3",
        "the push-recovery speed band +-30 % instead of +-25 %",
    ),
    M(
        "recovery-on-a-wider-band",
        "musclerun/analysis/robustness.py",
        "ok = (np.abs(speed - v_ref) <= band) &",
        "ok = (np.abs(speed - v_ref) <= 1.2 * band) &",
        "push recovery judged on a speed band 20 % wider than the one reported",
    ),
    M(
        "speed-band-floor-higher",
        "musclerun/analysis/robustness.py",
        "MIN_SPEED_BAND_BODY_LENGTHS_PER_S = 0.05",
        "MIN_SPEED_BAND_BODY_LENGTHS_PER_S = 0.06",
        "the speed band's floor 0.06 instead of 0.05 body lengths/s",
    ),
    # ------------------------------------------------------------ the world's own world
    M(
        "slope-0-built",
        "musclerun/world.py",
        '    if terrain.kind == "slope" and terrain.slope_deg == 0:\n        return "flat"\n',
        "",
        "a slope of 0 deg is built (to_xml's rounding changes the run) instead of flat",
    ),
    M(
        "the-floors-friction-built",
        "musclerun/world.py",
        "    return _friction_only(env) and friction_is_the_models(model, env.friction)\n",
        "    return False\n",
        "a friction the floor already has is built (to_xml's rounding changes the run)",
    ),
    # ------------------------------------------------------------ body length
    M(
        "body-length-numeric-ignored",
        "musclerun/bodymap.py",
        'else ro.custom_number(m, "body_length_m")',
        'else float("nan")',
        "the model's numeric body_length_m ignored (the torso's extent used)",
    ),
    M(
        "body-length-torso-first",
        "musclerun/bodymap.py",
        "if not np.isfinite(self.body_length_m) and self.torso_id is not None:",
        "if config.body_length_m is None and self.torso_id is not None:",
        "the torso's extent wins over the model's numeric body_length_m",
    ),
    # ------------------------------------------------------------ optimize
    M(
        "budget-ignores-scenarios",
        "musclerun/optimize/search.py",
        "per_generation = population * len(seeds) * len(scenarios)",
        "per_generation = population * len(seeds)",
        "an evaluation budget counts a candidate once per seed, not per seed and scenario",
    ),
    M(
        "budget-ignores-seeds",
        "musclerun/optimize/search.py",
        "per_generation = population * len(seeds) * len(scenarios)",
        "per_generation = population * len(scenarios)",
        "an evaluation budget counts a candidate once per scenario, not per seed and scenario",
    ),
    M(
        "over-seeds-min-is-best",
        "musclerun/optimize/score.py",
        "score = min(values) if sign > 0 else max(values)",
        "score = max(values) if sign > 0 else min(values)",
        "over_seeds: min takes the best seed instead of the worst",
    ),
    M(
        "failed-before-infeasible",
        "musclerun/optimize/score.py",
        "FAILED_LOSS = 1e15",
        "FAILED_LOSS = 1e11",
        "failed candidates rank before infeasible ones",
    ),
    M(
        "constraint-le-is-ge",
        "musclerun/optimize/score.py",
        '"<=": operator.le,',
        '"<=": operator.ge,',
        "a '<=' constraint checks '>='",
    ),
    M(
        "method-seed-ignored",
        "musclerun/optimize/method.py",
        "rng = np.random.default_rng(seed)",
        "rng = np.random.default_rng(0)",
        "method.seed ignored (every search draws the same candidates)",
    ),
    M(
        "search-values-ignore-low",
        "musclerun/optimize/search.py",
        "vals = self.low + u * (self.high - self.low)",
        "vals = self.low + u * self.high",
        "normalised coordinates mapped as low + u high (not low + u (high - low))",
    ),
    # ------------------------------------------------------------ pose readouts, quadruped
    M(
        "pose-protraction-sign-dropped",
        "musclerun/readouts.py",
        "start=lambda b: b.swing_qpos, sign=lambda b: b.swing_sign",
        "start=lambda b: b.swing_qpos, sign=lambda b: None",
        "the logged protraction ignores body.legs' joint sign",
    ),
    M(
        "quadruped-hind-sole-across",
        "models/quadruped.xml",
        'name="LH_foot_geom" type="capsule" fromto="-0.035 0.05 -0.07 0.035 0.05 -0.07"',
        'name="LH_foot_geom" type="capsule" fromto="0 0.015 -0.07 0 0.085 -0.07"',
        "the left hind sole runs across the body instead of fore-aft",
    ),
    # ------------------------------------------------------------ swings and coordination
    M(
        "swing-lift-rule-halved",
        "musclerun/gait/stance.py",
        "swing |= rise >= lift_fraction * l_range",
        "swing |= rise >= 0.5 * lift_fraction * l_range",
        "a foot that rises a quarter of its lift range (chatter) counts as a swing",
    ),
    M(
        "swing-advance-backwards",
        "musclerun/gait/stance.py",
        "d = -math.copysign(1.0, net) * p  # grows while the leg swings",
        "d = math.copysign(1.0, net) * p  # grows while the leg swings",
        "a swing is measured in the stance direction: the leg's retraction counts as a swing",
    ),
    M(
        "coordination-no-locking",
        "musclerun/gait/classify.py",
        "and not locking[i] >= min_phase_locking",
        "and locking[i] < 0.0",
        "a leg that drifts through the others' phases still gets a template label",
    ),
    M(
        "coordination-frequency-tenfold",
        "musclerun/gait/classify.py",
        "abs(ratio[i] - 1.0) > max_frequency_deviation",
        "abs(ratio[i] - 1.0) > 10 * max_frequency_deviation",
        "legs that step at a quarter of the others' rate still count as coordinated",
    ),
    # ------------------------------------------------------------ the stages of analyse_gait
    M(
        "stance-threshold-six-legs",
        "musclerun/gait/analyse.py",
        "else cfg.contact_threshold_fraction * mass_kg * cfg.gravity_m_per_s2 / n_legs",
        "else cfg.contact_threshold_fraction * mass_kg * cfg.gravity_m_per_s2 / 6",
        "the default contact threshold shares the body weight among six legs whatever the robot",
    ),
    M(
        "stride-rhythm-no-fallback",
        "musclerun/gait/analyse.py",
        "if not math.isfinite(f_rhythm) and moving:",
        "if False and moving:",
        "legs that move in a window too short to time them give no stride period",
    ),
)


# --------------------------------------------------------------------------- running


def _copy_tree(dest: Path) -> None:
    """The files git tracks plus the untracked ones it does not ignore, into ``dest``."""
    names = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    for name in names:
        src = ROOT / name
        if src.is_file():
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


def _with_builds(copy: Path, mutation: Mutation) -> str:
    """The copy gets the tree's compiled extensions (built from the same sources); one
    whose sources the mutation edits is rebuilt there. '' or why the build failed."""
    for built in (ROOT / "musclerun").glob("_*.so"):
        shutil.copy2(built, copy / "musclerun" / built.name)
    if (ROOT / "build" / "generated").is_dir():
        shutil.copytree(ROOT / "build" / "generated", copy / "build" / "generated")
    if not mutation.path.endswith(".c"):
        return ""
    proc = subprocess.run(
        [sys.executable, "setup.py", "-q", "build_ext", "--inplace", "--force"],
        cwd=copy,
        capture_output=True,
        text=True,
        check=False,
    )
    return "" if proc.returncode == 0 else f"build failed: {proc.stderr.strip()[-300:]}"


def check(mutation: Mutation) -> str | None:
    """Why the mutation cannot be applied to the current code, or None."""
    path = ROOT / mutation.path
    if not path.is_file():
        return f"{mutation.path}: no such file"
    n = path.read_text().count(mutation.find)
    return None if n == 1 else f"{mutation.path}: the text occurs {n} times (expected once)"


FAILED = re.compile(r"^(FAILED|ERROR) (\S+)", re.MULTILINE)


def run_one(
    mutation: Mutation | None, timeout_s: float, tests: Sequence[str] = ("tests",)
) -> dict[str, object]:
    """Apply one mutation (None: none, the baseline) in a private copy and run the tests
    until the first failure."""
    if mutation is None:
        mutation = Mutation("baseline", "README.md", "", "", "the code as it is")
    problem = check(mutation) if mutation.find else None
    if problem:
        return {"id": mutation.id, "status": "stale", "detail": problem}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"mutant-{mutation.id}-") as tmp:
        copy = Path(tmp)
        _copy_tree(copy)
        if mutation.find:
            target = copy / mutation.path
            target.write_text(target.read_text().replace(mutation.find, mutation.replace, 1))
        built = _with_builds(copy, mutation)
        if built:
            return {"id": mutation.id, "status": "error", "detail": built}
        env = {**os.environ, "PYTHONPATH": str(copy), "MUSCLERUN_MUTANT": mutation.id}
        try:
            proc = subprocess.run(
                [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests],
                cwd=copy,
                env=env,
                capture_output=True,
                text=True,
                timeout=timeout_s,
            )
        except subprocess.TimeoutExpired:
            return {"id": mutation.id, "status": "timeout", "detail": f"> {timeout_s:.0f} s"}
    wall = time.perf_counter() - t0
    if proc.returncode == 0:
        return {"id": mutation.id, "status": "survived", "detail": "", "wall_s": wall}
    match = FAILED.search(proc.stdout)
    by = match.group(2) if match else proc.stdout.strip().splitlines()[-1:]
    return {"id": mutation.id, "status": "killed", "detail": str(by), "wall_s": wall}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2) // 2))
    parser.add_argument(
        "--only", nargs="*", default=None, help="mutation ids to run (ID ID ... or ID,ID,...)"
    )
    parser.add_argument("--timeout", type=float, default=900.0, help="per mutant [s]")
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--tests", nargs="*", default=["tests"], help="pytest paths")
    args = parser.parse_args(argv)
    if args.only is not None:
        args.only = [i for part in args.only for i in part.split(",") if i]
    chosen = [m for m in MUTATIONS if args.only is None or m.id in args.only]
    if args.list:
        for m in chosen:
            print(f"{m.id:28s} {m.path:24s} {m.what}")
        return 0
    unknown = set(args.only or []) - {m.id for m in MUTATIONS}
    if unknown:
        print(f"error: unknown mutation id(s): {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    baseline = run_one(None, args.timeout, args.tests)
    if baseline["status"] != "survived":
        print(f"error: the unmutated suite does not pass: {baseline['detail']}", file=sys.stderr)
        return 2
    print(f"baseline: the unmutated suite passes in {baseline['wall_s']:.0f} s", flush=True)
    with ThreadPoolExecutor(args.workers) as pool:
        results = list(pool.map(lambda m: run_one(m, args.timeout, args.tests), chosen))
    what = {m.id: m.what for m in MUTATIONS}
    print(f"{'mutation':28s} {'status':9s} caught by / detail")
    for r in results:
        print(f"{r['id']!s:28s} {r['status']!s:9s} {r['detail']}   ({what[str(r['id'])]})")
    counts = {s: sum(r["status"] == s for r in results) for s in ("killed", "survived", "stale")}
    print(
        f"{len(results)} mutants: {counts['killed']} killed, {counts['survived']} survived, "
        f"{counts['stale']} stale"
    )
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0 if counts["survived"] == 0 and counts["stale"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
