"""The README's search results, from fresh searches: ``make searches``.

Runs the worked examples of ``musclerun optimize`` and writes the README block
``<!-- results:search -->`` (the mechanism of studies/results.py), the figures under
``figures/search_tripod/`` and ``figures/search_fast_tripod/``, the fastest tripod found
as a runnable experiment ``experiments/hexapod_fast_tripod.yaml``, and the numbers to
``figures/searches.json``:

1. experiments/search_tripod.yaml (both inter-leg couplings start at 0: no tripod) with
   the method seeds ``TRIPOD_METHOD_SEEDS``: the evaluations until the worst of the two
   seeds reaches R_tri >= 0.95 and >= 0.98, and the best found. As a baseline in the same
   box, ``RANDOM_POINTS`` uniformly random points on the same seeds: the fraction that
   reaches each level, and so the expected evaluations of a random search to its first
   hit (2 seeds per point / fraction).
2. experiments/search_fast_tripod.yaml: the fastest tripod with R_tri >= 0.95 on each of
   the seeds 0-2; its parameters and per-seed scores, and the found experiment rerun
   (30 s) on seeds it never saw (``FAST_CHECK_SEEDS``).

Searches resume from ``out/searches/`` (a second run replays them in seconds).
tests/test_optimize.py reruns the winning candidates and checks the block's numbers.

Run: ``.venv/bin/python studies/searches.py [--workers N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import tempfile
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "studies"))
from results import replace_block  # noqa: E402 - the README block mechanism

EXPERIMENTS = ROOT / "experiments"
OUT = ROOT / "out" / "searches"
TRIPOD = "search_tripod.yaml"
FAST = "search_fast_tripod.yaml"
FOUND = "hexapod_fast_tripod.yaml"
TRIPOD_METHOD_SEEDS = (0, 1, 2)
LEVELS = (0.95, 0.98)
RANDOM_POINTS = 40
RANDOM_SEED = 7
FAST_CHECK_SEEDS = (3, 4, 5)
BASELINE = "hexapod_tripod.yaml"


def run(file: str, sets: Sequence[str], out: Path, workers: int | None) -> Any:
    from musclerun.optimize import expand_search, run_search
    from musclerun.sweep import ExecutorChoice

    return run_search(
        expand_search(EXPERIMENTS / file, list(sets)),
        out,
        executor=ExecutorChoice(workers=workers),
        resume=True,
    )


def first_hit(result: Any, level: float) -> int | None:
    """Evaluations (whole generations) until a feasible candidate scores >= ``level``."""
    done = 0
    for generation in result.generations:
        done += sum(len(c.evaluations) for c in generation)
        if any(c.score.status == "ok" and c.score.score >= level for c in generation):
            return done
    return None


def random_baseline(workers: int | None) -> list[tuple[dict[str, float], float]]:
    """min over the search's seeds of R_tri at RANDOM_POINTS uniform points of its box
    (a point whose couplings are not a convex combination scores 0, as it fails the
    search)."""
    import yaml

    from musclerun.config import read_yaml
    from musclerun.errors import ConfigError
    from musclerun.optimize import expand_search
    from musclerun.sweep import ExecutorChoice, expand_study, run_sweep

    search = expand_search(EXPERIMENTS / TRIPOD)
    rng = np.random.default_rng(RANDOM_SEED)
    points = [search.values(rng.uniform(size=len(search.keys))) for _ in range(RANDOM_POINTS)]
    from musclerun.expand import resolve

    valid = []
    for values in points:
        try:
            resolve(search.experiment(values, search.seeds[0], "random point"))
            valid.append(values)
        except ConfigError:  # not a convex combination: it would fail the search
            pass
    data = read_yaml(EXPERIMENTS / TRIPOD)
    data.pop("optimize")
    data["duration_s"] = search.duration_s
    data["model"] = str((EXPERIMENTS / data["model"]).resolve())
    data["sweep"] = {
        "zip": {k: [v[k] for v in valid] for k in search.keys},
        "seeds": list(search.seeds),
    }
    OUT.mkdir(parents=True, exist_ok=True)
    study_file = OUT / "random_baseline.yaml"
    study_file.write_text(yaml.safe_dump(data, sort_keys=False))
    result = run_sweep(
        expand_study(study_file), OUT / "random_baseline", executor=ExecutorChoice(workers=workers)
    )
    by_point: dict[tuple[Any, ...], list[float]] = {}
    for r in result.runs:
        point = tuple(r.overrides[k] for k in search.keys)
        value = r.metrics.get("r_tri") if r.status == "completed" else None
        by_point.setdefault(point, []).append(float(value) if value is not None else 0.0)
    scores = {tuple(v[k] for k in search.keys): v for v in valid}
    return [(scores[p], min(v)) for p, v in by_point.items()] + [
        (v, 0.0) for v in points if v not in valid
    ]


def simulate_found(seed: int) -> dict[str, Any]:
    from musclerun.analysis import analyze_log
    from musclerun.provenance import load_run
    from musclerun.simulate import simulate

    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "log.mcap"
        simulate(load_run(EXPERIMENTS / FOUND, seed=seed), log)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return dict(analyze_log(log, write=False).metrics)


def _n(value: float | None, spec: str = ".3f") -> str:
    return "-" if value is None else format(value, spec)


def tripod_table(
    results: Mapping[int, Any], points: Sequence[tuple[dict[str, float], float]]
) -> tuple[str, dict]:
    baseline = [score for _, score in points]
    lines = [
        "| method seed | evaluations to R_tri >= 0.95 | to >= 0.98 | best R_tri (worse seed) "
        "| its betas (ipsilateral, contralateral) |",
        "|---|---|---|---|---|",
    ]
    record: dict[str, Any] = {
        "searches": {},
        "random_points": [{"values": v, "min_r_tri": score} for v, score in points],
    }
    for seed, res in results.items():
        best = res.best
        hits = [first_hit(res, level) for level in LEVELS]
        betas = [best.values[f"coupling.groups.{g}.beta"] for g in ("ipsilateral", "contralateral")]
        lines.append(
            f"| {seed} | {hits[0] or 'not reached'} | {hits[1] or 'not reached'} | "
            f"{best.score.score:.3f} | {betas[0]:.3f}, {betas[1]:.3f} |"
        )
        record["searches"][str(seed)] = {
            "hits": dict(zip(map(str, LEVELS), hits, strict=True)),
            "best_score": best.score.score,
            "best_values": best.values,
            "evaluations": res.evaluations,
        }
    rows = []
    for level in LEVELS:
        k = sum(v >= level for v in baseline)
        expected = f"{2 * len(baseline) / k:.0f}" if k else f"more than {2 * len(baseline)}"
        rows.append(
            f"{k} of {len(baseline)} reach {level:g} (expected evaluations to a first "
            f"hit: {expected})"
        )
        record[f"random_{level:g}"] = k
    lines.append("")
    lines.append(
        f"Random points in the same box (the same two seeds, {RANDOM_POINTS} points): "
        + "; ".join(rows)
        + "."
    )
    return "\n".join(lines) + "\n", record


def fast_table(res: Any, checks: Mapping[int, Mapping[str, Any]], base: Any) -> tuple[str, dict]:
    from musclerun.config import lookup

    best = res.best
    dump = base.model_dump(mode="json")
    lines = ["| parameter | hexapod_tripod.yaml | found |", "|---|---|---|"]
    for key, value in best.values.items():
        lines.append(f"| `{key}` | {lookup(dump, key.split('.')):g} | {value:.3g} |")
    lines += ["", "| seed | run | speed [BL/s] | R_tri |", "|---|---|---|---|"]
    for e in best.evaluations:
        row, seed = best.score.per_evaluation[e.label], e.seed
        lines.append(
            f"| {seed} | searched (20 s) | {_n(row.get('forward_speed_body_lengths_per_s'))} | "
            f"{_n(row.get('r_tri'))} |"
        )
    for seed, m in checks.items():
        lines.append(
            f"| {seed} | unseen ({FOUND}, {m.get('duration_s', 0):.0f} s): "
            f"{m.get('gait_label')} | {_n(m.get('forward_speed_body_lengths_per_s'))} | "
            f"{_n(m.get('r_tri'))} |"
        )
    status = "met on every seed" if best.score.status == "ok" else best.score.status
    lines += [
        "",
        f"{res.evaluations} evaluations; best mean speed {best.score.score:.3f} BL/s "
        f"(R_tri >= 0.95: {status}), generation {best.generation}.",
    ]
    record = {
        "evaluations": res.evaluations,
        "best_score": best.score.score,
        "best_values": best.values,
        "unseen": {
            str(s): {
                k: m.get(k) for k in ("forward_speed_body_lengths_per_s", "r_tri", "gait_label")
            }
            for s, m in checks.items()
        },
    }
    return "\n".join(lines) + "\n", record


def write_found(res: Any) -> None:
    """best.yaml of the fast search as experiments/hexapod_fast_tripod.yaml."""
    text = (res.out_dir / "best.yaml").read_text()
    header = "".join(line + "\n" for line in text.splitlines() if line.startswith("#"))
    body = "".join(line + "\n" for line in text.splitlines() if not line.startswith("#"))
    body = body.replace("name: search_fast_tripod\n", "name: hexapod_fast_tripod\n", 1)
    # best.yaml names its model relative to its own folder: here relative to experiments/
    named = re.search(r"^model: (.+)$", body, re.MULTILINE)
    assert named is not None, "best.yaml names no model"
    model = (res.out_dir / named.group(1)).resolve()
    relative = os.path.relpath(model, EXPERIMENTS.resolve())
    body = body[: named.start(1)] + relative + body[named.end(1) :]
    intro = (
        "# The fastest tripod 'make searches' found (studies/searches.py writes this file\n"
        "# from out/searches/search_fast_tripod/best.yaml; see the README).\n"
    )
    (EXPERIMENTS / FOUND).write_text(intro + header + body)


def copy_figures(res: Any, name: str) -> None:
    target = ROOT / "figures" / name
    target.mkdir(parents=True, exist_ok=True)
    for figure in ("convergence.png", "search.png"):
        shutil.copyfile(res.out_dir / figure, target / figure)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    args = parser.parse_args(argv)
    from musclerun.config import load_experiment

    tripod = {
        k: run(TRIPOD, [f"optimize.method.seed={k}"], OUT / f"search_tripod_m{k}", args.workers)
        for k in TRIPOD_METHOD_SEEDS
    }
    baseline = random_baseline(args.workers)
    fast = run(FAST, [], OUT / "search_fast_tripod", args.workers)
    write_found(fast)
    checks = {s: simulate_found(s) for s in FAST_CHECK_SEEDS}
    copy_figures(tripod[TRIPOD_METHOD_SEEDS[0]], "search_tripod")
    copy_figures(fast, "search_fast_tripod")
    t_text, t_record = tripod_table(tripod, baseline)
    f_text, f_record = fast_table(fast, checks, load_experiment(EXPERIMENTS / BASELINE))
    text = args.readme.read_text()
    text = replace_block(text, "search-tripod", t_text)
    text = replace_block(text, "search-fast-tripod", f_text)
    args.readme.write_text(text)
    out = ROOT / "figures" / "searches.json"
    out.write_text(
        json.dumps({"tripod": t_record, "fast": f_record}, indent=1, sort_keys=True, default=float)
        + "\n"
    )
    print(f"{args.readme}: search blocks written; {out}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
