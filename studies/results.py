"""The README's measured results, from fresh runs: ``make results``.

Runs every experiment of the results tables (fresh simulations, default analysis window:
the last two thirds of each run), renders the tables and the headline sentence as
Markdown, and writes them into the README between ``<!-- results:NAME -->`` and
``<!-- /results:NAME -->`` markers, and all measured values into ``figures/results.json``.
``tests/test_readme_claims.py`` measures the same runs again and fails when the README
disagrees with what the code now computes.

Run: ``.venv/bin/python studies/results.py [--workers N] [--readme README.md]
[--json figures/results.json] [--check]`` (``--check``: compare, write nothing, exit 1 on a
difference).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import re
import sys
import tempfile
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
IDEAL_TRIPOD_DEG = {"L1": 0.0, "L2": 180.0, "L3": 0.0, "R1": 180.0, "R2": 0.0, "R3": 180.0}


@dataclass(frozen=True)
class Row:
    """One table row: an experiment file, the seeds it runs, extra ``--set`` overrides."""

    label: str
    experiment: str
    seeds: tuple[int, ...]
    sets: tuple[str, ...] = ()


ROBUSTNESS = (
    Row("`hexapod_tripod.yaml`", "hexapod_tripod.yaml", tuple(range(10))),
    Row("`hexapod_no_interleg.yaml` (betas 0)", "hexapod_no_interleg.yaml", (0, 1, 2)),
    Row("`hexapod_no_feedback.yaml` (w_s = 0)", "hexapod_no_feedback.yaml", (0,)),
)

# One parameter of hexapod_tripod.yaml at -10% and +10% of its value there.
SENSITIVITY_KEYS = {
    "alpha": "coupling.alpha",
    "beta ipsilateral": "coupling.groups.ipsilateral.beta",
    "beta contralateral": "coupling.groups.contralateral.beta",
    "K_s": "muscle.K_s_N",
    "w_s": "neuron.w_s",
    "tau_b": "neuron.tau_b_s",
}
SENSITIVITY_SEEDS = (0, 1, 2)


def base_value(key: str, experiment: str = "hexapod_tripod.yaml") -> float:
    """The value of a dotted key in an experiment file (as validated)."""
    from musclerun.config import load_experiment

    node: Any = load_experiment(EXPERIMENTS / experiment).model_dump(mode="json")
    for part in key.split("."):
        if isinstance(node, list):
            node = node[int(part)] if part.isdigit() else next(g for g in node if g["name"] == part)
        else:
            node = node[part]
    return float(node)


def sensitivity_rows() -> tuple[Row, ...]:
    rows = []
    for name, key in SENSITIVITY_KEYS.items():
        value = base_value(key)
        for factor, sign in ((0.9, "-10%"), (1.1, "+10%")):
            changed = round(value * factor, 10)
            rows.append(
                Row(
                    f"{name} {sign} ({_num(changed)})",
                    "hexapod_tripod.yaml",
                    SENSITIVITY_SEEDS,
                    (f"{key}={changed!r}",),
                )
            )
    return tuple(rows)


def _num(x: float) -> str:
    return f"{x:.4g}"


# --------------------------------------------------------------------------- measuring


def measure_one(task: tuple[str, int, tuple[str, ...]]) -> dict[str, Any]:
    """Simulate one (experiment, seed, overrides) and analyse it (no figures)."""
    from musclerun.analysis import analyze_log
    from musclerun.provenance import load_run
    from musclerun.simulate import simulate

    experiment, seed, sets = task
    with tempfile.TemporaryDirectory() as tmp:
        real = [s for s in sets if not s.startswith(VARIANT)]
        for s in sets:
            if s.startswith(VARIANT):  # a model variant this script builds (not a --set)
                model = Path(tmp) / "model.xml"
                model.write_text(quadruped_sole_variant(float(s[len(VARIANT) :])))
                real.append(f"model={model}")
        run = load_run(EXPERIMENTS / experiment, real, seed=seed)
        log = Path(tmp) / "log.mcap"
        simulate(run, log)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            metrics = dict(analyze_log(log, Path(tmp) / "analysis", figures=False).metrics)
    metrics.pop("log", None)
    return metrics


def measure(
    rows: Sequence[Row], workers: int | None = None
) -> dict[tuple[str, int, tuple[str, ...]], dict[str, Any]]:
    """Metrics of every (experiment, seed, overrides) the rows need, on a process pool."""
    tasks = sorted({(r.experiment, s, r.sets) for r in rows for s in r.seeds})
    n = workers or os.cpu_count() or 1
    if n == 1:
        results = [measure_one(t) for t in tasks]
    else:
        with multiprocessing.get_context("spawn").Pool(n) as pool:
            results = pool.map(measure_one, tasks, chunksize=1)
    return dict(zip(tasks, results, strict=True))


# --------------------------------------------------------------------------- rendering


def _wrap_deg(x: float) -> float:
    return (x + 180.0) % 360.0 - 180.0


def worst_leg_error_deg(metrics: Mapping[str, Any]) -> float | None:
    """Largest |relative phase - ideal tripod| over the legs [deg], None when undefined."""
    phases = metrics.get("relative_phase_deg") or {}
    errors = []
    for leg, ideal in IDEAL_TRIPOD_DEG.items():
        v = phases.get(leg)
        if v is None:
            return None
        errors.append(abs(_wrap_deg(float(v) - ideal)))
    return max(errors)


def _values(ms: Iterable[Mapping[str, Any]], key: str) -> list[float | None]:
    out: list[float | None] = []
    for m in ms:
        v = m.get(key)
        out.append(None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v))
    return out


def _cell(values: Sequence[float | None], spec: str, per_seed: bool) -> str:
    """Per-seed values joined by ', ' (few seeds), else 'min to max'; '-' for undefined."""
    if all(v is None for v in values):
        return "-"
    text = [("-" if v is None else format(v, spec)) for v in values]
    if per_seed or len(values) == 1:
        return ", ".join(text)
    defined = [v for v in values if v is not None]
    lo, hi = format(min(defined), spec), format(max(defined), spec)
    undefined = len(values) - len(defined)
    span = lo if lo == hi else f"{lo} to {hi}"
    return span + (f" ({undefined} undefined)" if undefined else "")


def _labels(ms: Sequence[Mapping[str, Any]], per_seed: bool) -> str:
    labels = [str(m.get("gait_label")) for m in ms]
    if per_seed or len(labels) == 1:
        return ", ".join(labels)
    counts = {lab: labels.count(lab) for lab in dict.fromkeys(labels)}
    return ", ".join(f"{lab} x{n}" for lab, n in counts.items())


def _seeds(seeds: Sequence[int]) -> str:
    if len(seeds) > 2 and list(seeds) == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(str(s) for s in seeds)


def robustness_table(measured: Mapping[Any, Mapping[str, Any]]) -> str:
    head = (
        "| experiment | seeds | gait label | R_tri | worst leg vs ideal tripod [deg] "
        "| speed [body lengths/s] | heading change [deg] | cost of transport |\n"
        "|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for row in ROBUSTNESS:
        ms = [measured[(row.experiment, s, row.sets)] for s in row.seeds]
        per_seed = len(row.seeds) <= 3
        worst = [worst_leg_error_deg(m) for m in ms]
        lines.append(
            f"| {row.label} | {_seeds(row.seeds)} | {_labels(ms, per_seed)} "
            f"| {_cell(_values(ms, 'r_tri'), '.3f', per_seed)} "
            f"| {_cell(worst, '.0f', per_seed)} "
            f"| {_cell(_values(ms, 'forward_speed_body_lengths_per_s'), '.3f', per_seed)} "
            f"| {_cell(_values(ms, 'heading_change_deg'), '.0f', per_seed)} "
            f"| {_cell(_values(ms, 'cost_of_transport'), '.1f', per_seed)} |"
        )
    return head + "\n".join(lines) + "\n"


def sensitivity_table(measured: Mapping[Any, Mapping[str, Any]]) -> str:
    head = (
        "| hexapod_tripod.yaml with | seeds | gait label | R_tri | worst leg vs ideal "
        "tripod [deg] | speed [body lengths/s] |\n|---|---|---|---|---|---|\n"
    )
    lines = []
    for row in sensitivity_rows():
        ms = [measured[(row.experiment, s, row.sets)] for s in row.seeds]
        worst = [worst_leg_error_deg(m) for m in ms]
        lines.append(
            f"| {row.label} | {_seeds(row.seeds)} | {_labels(ms, False)} "
            f"| {_cell(_values(ms, 'r_tri'), '.3f', False)} | {_cell(worst, '.0f', False)} "
            f"| {_cell(_values(ms, 'forward_speed_body_lengths_per_s'), '.3f', False)} |"
        )
    return head + "\n".join(lines) + "\n"


def headline(measured: Mapping[Any, Mapping[str, Any]]) -> str:
    m = measured[("hexapod_tripod.yaml", 0, ())]
    tcs = m.get("tcs_mean")
    return (
        f"seed 0 gives R_tri {m['r_tri']:.3f}, TCS {'-' if tcs is None else format(tcs, '.2f')}, "
        f"label {m['gait_label']}, {m['forward_speed_body_lengths_per_s']:.2f} body lengths/s.\n"
    )


# --------------------------------------------------------------------------- the studies

HEXAPOD_STUDY = "study_hexapod_coupling.yaml"
SINGLE_JOINT_STUDY = "study_single_joint_regime.yaml"
OSCILLATES_DEG = 5.0  # a single joint "oscillates" when its amplitude exceeds this [deg]


def run_study(
    name: str, workers: int | None = None
) -> tuple[tuple[str, ...], list[dict[str, str]]]:
    """Run a study file of experiments/ into a temporary folder: (swept keys, summary rows)."""
    from musclerun.sweep import ExecutorChoice, expand_study, read_summary, run_sweep

    study = expand_study(EXPERIMENTS / name)
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_sweep(
            study,
            Path(tmp),
            executor=ExecutorChoice(workers=workers or os.cpu_count()),
            resume=False,
        )
        rows = read_summary(result.summary_csv)
    return tuple(k for k in study.keys if k != "seed"), rows


def _grid(
    keys: Sequence[str], rows: Sequence[Mapping[str, str]], metric: str
) -> dict[tuple[float, float], list[float]]:
    x_key, y_key = keys
    out: dict[tuple[float, float], list[float]] = {}
    for r in rows:
        value = r.get(metric, "")
        out.setdefault((float(r[x_key]), float(r[y_key])), []).append(
            float(value) if value not in ("", "nan") else math.nan
        )
    return out


def coupling_table(keys: Sequence[str], rows: Sequence[Mapping[str, str]]) -> str:
    """R_tri and gait label over the two inter-leg betas (rows: ipsilateral)."""
    r_tri = _grid(keys, rows, "r_tri")
    labels: dict[tuple[float, float], str] = {}
    for r in rows:
        labels[(float(r[keys[0]]), float(r[keys[1]]))] = r.get("gait_label", "") or "-"
    xs = sorted({x for x, _ in r_tri})
    ys = sorted({y for _, y in r_tri})
    head = "| beta ipsilateral \\ contralateral | " + " | ".join(_num(y) for y in ys) + " |\n"
    head += "|---" * (len(ys) + 1) + "|\n"
    lines = []
    for x in xs:
        cells = []
        for y in ys:
            v = sum(r_tri[(x, y)]) / len(r_tri[(x, y)])
            cells.append(f"{v:.2f} {labels[(x, y)]}")
        lines.append(f"| {_num(x)} | " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"


def onset_table(keys: Sequence[str], rows: Sequence[Mapping[str, str]]) -> str:
    """Per w_s: the smallest w_y of the grid at which the single joint oscillates."""
    from musclerun.neuron import hopf_line_w_y

    amplitude = _grid(keys, rows, "joint_amplitude_deg.hinge")
    base = _study_base(SINGLE_JOINT_STUDY)
    hopf = hopf_line_w_y(base.neuron.a, base.neuron.tau_x_s, base.neuron.tau_b_s)
    xs = sorted({x for x, _ in amplitude})
    ys = sorted({y for _, y in amplitude})
    head = (
        f"| w_s | smallest w_y that oscillates (> {OSCILLATES_DEG:g} deg) "
        f"| embodied estimate Hopf - w_s | isolated Hopf line |\n|---|---|---|---|\n"
    )
    lines = []
    for x in xs:
        onset = next((y for y in ys if min(amplitude[(x, y)]) > OSCILLATES_DEG), None)
        lines.append(
            f"| {_num(x)} | {'-' if onset is None else _num(onset)} "
            f"| {_num(max(0.0, hopf - x))} | {_num(hopf)} |"
        )
    return head + "\n".join(lines) + "\n"


def _study_base(name: str) -> Any:
    from musclerun.sweep import expand_base

    return expand_base(EXPERIMENTS / name)


# --------------------------------------------------------------------------- the quadruped

QUADRUPED_SEEDS = tuple(range(5))
QUADRUPED = (
    Row("`quadruped_trot.yaml`", "quadruped_trot.yaml", QUADRUPED_SEEDS),
    Row("`quadruped_no_interleg.yaml` (betas 0)", "quadruped_no_interleg.yaml", QUADRUPED_SEEDS),
    Row("`quadruped_no_feedback.yaml` (w_s = 0)", "quadruped_no_feedback.yaml", QUADRUPED_SEEDS),
)
QUADRUPED_MODEL = ROOT / "models" / "quadruped.xml"
# An override of a model variant that measure_one builds from models/quadruped.xml (not a
# key of the experiment schema): the feet with another sole half-length [m], 0 = a sphere.
VARIANT = "variant:sole_half_length_m="
SOLE_HALF_LENGTHS_MM = (0, 15, 20, 25, 30, 35, 40)
MODEL_SOLE_HALF_LENGTH_MM = 35
_SOLE = re.compile(r'type="capsule" fromto="-0\.035 (-?0\.05) -0\.07 0\.035 \1 -0\.07"')


def quadruped_sole_variant(half_length_m: float) -> str:
    """models/quadruped.xml with every foot's sole (geom and touch site) of another half
    length along x; 0 gives the hexapod's feet (a 10 mm sphere, a 12.5 mm touch site)."""
    text = QUADRUPED_MODEL.read_text()
    if len(_SOLE.findall(text)) != 8:  # four foot geoms, four touch sites
        raise ValueError(f"{QUADRUPED_MODEL}: the four feet are not the 35 mm soles expected")
    if half_length_m == 0.0:
        return _SOLE.sub(lambda m: f'type="sphere" pos="0 {m.group(1)} -0.07"', text)
    h = f"{half_length_m:.4g}"
    return _SOLE.sub(
        lambda m: f'type="capsule" fromto="-{h} {m.group(1)} -0.07 {h} {m.group(1)} -0.07"', text
    )


def sole_rows() -> tuple[Row, ...]:
    """quadruped_trot.yaml on each sole half-length (the model's own without a variant)."""
    return tuple(
        Row(
            f"{mm}"
            + (" (sphere, the hexapod's foot)" if mm == 0 else "")
            + (" (models/quadruped.xml)" if mm == MODEL_SOLE_HALF_LENGTH_MM else ""),
            "quadruped_trot.yaml",
            QUADRUPED_SEEDS,
            () if mm == MODEL_SOLE_HALF_LENGTH_MM else (f"{VARIANT}{mm / 1000!r}",),
        )
        for mm in SOLE_HALF_LENGTHS_MM
    )


def _fmt(v: float, spec: str) -> str:
    text = format(v, spec)
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text  # no "-0.000"


def _span(values: Sequence[float | None], spec: str) -> str:
    """'min to max' of the defined values (one value when they round alike), with how many
    are undefined; '-' when none is defined."""
    defined = [v for v in values if v is not None]
    if not defined:
        return "-"
    lo, hi = _fmt(min(defined), spec), _fmt(max(defined), spec)
    undefined = len(values) - len(defined)
    span = lo if lo == hi else f"{lo} to {hi}"
    return span + (f" ({undefined} of {len(values)} undefined)" if undefined else "")


def _per_seed(values: Sequence[float | None], spec: str) -> str:
    """One value per seed in seed order ('-' undefined), or one value when all are alike."""
    text = ["-" if v is None else _fmt(v, spec) for v in values]
    return text[0] if len(set(text)) == 1 else ", ".join(text)


def _leg_values(
    ms: Sequence[Mapping[str, Any]], key: str, legs: Sequence[str] | None = None
) -> list[float | None]:
    """A per-leg metric over every seed and leg (all legs of the run unless named)."""
    out: list[float | None] = []
    for m in ms:
        per_leg = m.get(key) or {}
        for leg in legs if legs is not None else m.get("legs", []):
            v = per_leg.get(leg)
            out.append(None if v is None or math.isnan(float(v)) else float(v))
    return out


def _plv_legs(ms: Sequence[Mapping[str, Any]]) -> list[str]:
    """The legs whose PLV is measured against the reference leg (the first, PLV 1 itself)."""
    return list(ms[0].get("legs", []))[1:]


def quadruped_table(measured: Mapping[Any, Mapping[str, Any]]) -> str:
    head = (
        "| experiment | seeds | gait label | template distance [rad] | duty factor "
        "| PLV vs LF | stride frequency [Hz] | speed [body lengths/s] | heading change [deg] "
        "| cost of transport |\n|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for n, row in enumerate(QUADRUPED):
        ms = [measured[(row.experiment, s, row.sets)] for s in row.seeds]
        if n == 0:  # the trot: ranges over the seeds
            labels, scalar = _labels(ms, False), _span
        else:  # the controls: seed by seed
            labels = _labels(ms, len({str(m.get("gait_label")) for m in ms}) > 1)
            scalar = _per_seed
        lines.append(
            f"| {row.label} | {_seeds(row.seeds)} | {labels} "
            f"| {scalar(_values(ms, 'template_distance_rad'), '.3f')} "
            f"| {_span(_leg_values(ms, 'duty_factor'), '.2f')} "
            f"| {_span(_leg_values(ms, 'plv', _plv_legs(ms)), '.2f')} "
            f"| {_span(_leg_values(ms, 'stride_frequency_hz'), '.2f')} "
            f"| {scalar(_values(ms, 'forward_speed_body_lengths_per_s'), '.3f')} "
            f"| {scalar(_values(ms, 'heading_change_deg'), '.0f')} "
            f"| {scalar(_values(ms, 'cost_of_transport'), '.1f')} |"
        )
    return head + "\n".join(lines) + "\n"


def sole_table(measured: Mapping[Any, Mapping[str, Any]]) -> str:
    head = (
        "| half sole length [mm] | seeds | gait label | duty factor fore (LF, RF) "
        "| duty factor hind (LH, RH) | PLV vs LF: RF | PLV vs LF: LH, RH "
        "| speed [body lengths/s] |\n|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for row in sole_rows():
        ms = [measured[(row.experiment, s, row.sets)] for s in row.seeds]
        lines.append(
            f"| {row.label} | {_seeds(row.seeds)} | {_labels(ms, False)} "
            f"| {_span(_leg_values(ms, 'duty_factor', ('LF', 'RF')), '.2f')} "
            f"| {_span(_leg_values(ms, 'duty_factor', ('LH', 'RH')), '.2f')} "
            f"| {_span(_leg_values(ms, 'plv', ('RF',)), '.2f')} "
            f"| {_span(_leg_values(ms, 'plv', ('LH', 'RH')), '.2f')} "
            f"| {_span(_values(ms, 'forward_speed_body_lengths_per_s'), '.3f')} |"
        )
    return head + "\n".join(lines) + "\n"


def quadruped_rows() -> tuple[Row, ...]:
    return QUADRUPED + sole_rows()


# --------------------------------------------------------------------------- a session

SESSION = (
    ("simulate", "experiments/hexapod_tripod.yaml", "-o", "out/hexapod_tripod.mcap", "-q"),
    ("analyze", "out/hexapod_tripod.mcap", "--no-figures"),
)
WALL_TIME = re.compile(r"in [0-9.]+ s wall \(real-time factor [0-9.]+\)")


def session() -> str:
    """The README's example session: the commands run for real, their output verbatim."""
    import subprocess

    out = ["```text"]
    with tempfile.TemporaryDirectory() as tmp:
        for args in SESSION:
            real = [a.replace("out/", f"{tmp}/") for a in args]
            proc = subprocess.run(
                [sys.executable, "-m", "musclerun.cli", *real],
                cwd=ROOT,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                check=True,
            )
            out.append("$ musclerun " + " ".join(args))
            out.extend(line.replace(f"{tmp}/", "out/") for line in proc.stdout.splitlines())
    return "\n".join(out) + "\n```\n"


def without_wall_times(text: str) -> str:
    """The session text with its machine-dependent wall times masked (for comparing)."""
    return WALL_TIME.sub("in <wall> s wall (real-time factor <rtf>)", text)


def all_rows() -> tuple[Row, ...]:
    return ROBUSTNESS + sensitivity_rows() + quadruped_rows()


BLOCKS = (
    "robustness",
    "sensitivity",
    "headline",
    "coupling-map",
    "single-joint-onset",
    "session",
    "quadruped",
    "quadruped-sole",
)


def blocks(measured: Mapping[Any, Mapping[str, Any]], studies: Mapping[str, Any]) -> dict[str, str]:
    """README block name -> its Markdown text."""
    return {
        "robustness": robustness_table(measured),
        "sensitivity": sensitivity_table(measured),
        "headline": headline(measured),
        "coupling-map": coupling_table(*studies[HEXAPOD_STUDY]),
        "single-joint-onset": onset_table(*studies[SINGLE_JOINT_STUDY]),
        "session": session(),
        "quadruped": quadruped_table(measured),
        "quadruped-sole": sole_table(measured),
    }


def measure_all(workers: int | None = None) -> tuple[dict[Any, dict[str, Any]], dict[str, Any]]:
    """Every run and study the README's blocks need."""
    measured = measure(all_rows(), workers)
    studies = {name: run_study(name, workers) for name in (HEXAPOD_STUDY, SINGLE_JOINT_STUDY)}
    return measured, studies


# --------------------------------------------------------------------------- README blocks


def _pattern(name: str) -> re.Pattern[str]:
    return re.compile(
        rf"(<!-- results:{re.escape(name)} -->\n)(.*?)(<!-- /results:{re.escape(name)} -->)",
        re.DOTALL,
    )


def read_block(text: str, name: str) -> str:
    """The text between the markers of block ``name``; KeyError when they are missing."""
    match = _pattern(name).search(text)
    if match is None:
        raise KeyError(f"no <!-- results:{name} --> block")
    return match.group(2)


def replace_block(text: str, name: str, content: str) -> str:
    pattern = _pattern(name)
    if pattern.search(text) is None:
        raise KeyError(f"no <!-- results:{name} --> block")
    return pattern.sub(lambda m: m.group(1) + content + m.group(3), text, count=1)


def _jsonable(measured: Mapping[Any, Mapping[str, Any]]) -> list[dict[str, Any]]:
    return [
        {"experiment": e, "seed": s, "overrides": list(sets), "metrics": m}
        for (e, s, sets), m in sorted(measured.items())
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    parser.add_argument("--json", type=Path, default=ROOT / "figures" / "results.json")
    parser.add_argument("--check", action="store_true", help="compare only; exit 1 on a difference")
    args = parser.parse_args(argv)
    measured, studies = measure_all(args.workers)
    text = args.readme.read_text()
    new = text
    for name, content in blocks(measured, studies).items():
        new = replace_block(new, name, content)
    if args.check:
        if new != text:
            print(f"{args.readme}: the results blocks differ from fresh runs", file=sys.stderr)
            return 1
        print(f"{args.readme}: results blocks agree with fresh runs")
        return 0
    args.readme.write_text(new)
    args.json.write_text(json.dumps(_jsonable(measured), indent=1, sort_keys=True) + "\n")
    print(f"{args.readme}: results blocks written; {args.json}: {len(measured)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
