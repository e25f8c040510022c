"""Running a search: generations of candidates on the sweep executors, the files, resume."""

from __future__ import annotations

import csv
import io
import os
import shlex
import textwrap
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from musclerun.errors import ConfigError, PathError, one_line
from musclerun.optimize.method import CMAES, replay
from musclerun.optimize.score import (
    Evaluation,
    MetricMissing,
    Score,
    score_candidate,
    used_metrics,
)
from musclerun.optimize.search import Search
from musclerun.runfolder import (
    append_json_line,
    config_sha256,
    finished_record,
    read_folder,
    read_json_lines,
    write_text_atomic,
)
from musclerun.sweep.executors import Batch, ExecutorChoice
from musclerun.sweep.study import scene_off_unless_asked
from musclerun.sweep.task import config_yaml

SEARCH_FILE = "search.yaml"
GENERATIONS_FILE = "generations.jsonl"
HISTORY_FILE = "history.csv"
BEST_FILE = "best.yaml"
CONVERGENCE_FIGURE = "convergence"
PARAMETERS_FIGURE = "search"
EVALUATIONS_DIR = "evaluations"


@dataclass(frozen=True)
class Candidate:
    """One scored candidate of a generation."""

    generation: int
    index: int
    u: list[float]  # normalised coordinates, as the method asked them
    values: dict[str, float]
    score: Score
    evaluations: list[Evaluation]


@dataclass
class Progress:
    """What a search reports after each generation."""

    generation: int  # 1-based: generations finished
    generations: int
    evaluations: int  # finished so far, all generations
    best: Candidate | None
    per_minute: float  # evaluations per minute of this invocation
    resumed: int = 0  # generations replayed from the folder


@dataclass
class SearchResult:
    """What :func:`run_search` did."""

    out_dir: Path
    generations: list[list[Candidate]] = field(default_factory=list)
    best: Candidate | None = None
    interrupted: bool = False
    resumed: int = 0
    executor: str = ""
    wall_time_s: float = 0.0
    files: list[Path] = field(default_factory=list)

    @property
    def evaluations(self) -> int:
        return sum(len(c.evaluations) for g in self.generations for c in g)


ProgressFn = Callable[[Progress], None]


# --------------------------------------------------------------------------------------------
# the folder
# --------------------------------------------------------------------------------------------


def _search_yaml(search: Search) -> str:
    return yaml.safe_dump(search.definition, sort_keys=False)


def check_search_folder(out: Path, search: Search, resume: bool) -> None:
    """PathError unless ``out`` is new, empty, or (with ``resume``) holds this search."""
    folder = read_folder(out, SEARCH_FILE)
    if folder.is_file:
        raise PathError(f"{out}: is a file; give a folder for the search (-o)")
    if folder.empty:
        return
    if not folder.has_settings:
        raise PathError(
            f"{out}: the folder holds other files and no {SEARCH_FILE}; give a new or empty folder"
        )
    if folder.settings != _search_yaml(search):  # the text: the parameters' order counts
        raise PathError(
            f"{out}: holds another search ({SEARCH_FILE} differs from {search.path} after "
            "--set); give another folder, or delete this one"
        )
    if not resume and (out / GENERATIONS_FILE).is_file():
        raise PathError(
            f"{out}: already holds generations of this search; continue it with --resume, or "
            "give another folder"
        )


def _candidate_record(c: Candidate) -> dict[str, Any]:
    s = c.score
    return {
        "index": c.index,
        "u": c.u,
        "values": c.values,
        "status": s.status,
        "score": s.score,
        "loss": s.loss,
        "violation": s.violation,
        "reason": s.reason,
        "evaluations": [
            {
                "seed": e.seed,
                **({"scenario": e.scenario} if e.scenario else {}),
                "status": e.status,
                "error": e.error,
                "metrics": s.per_evaluation.get(e.label, {}),
            }
            for e in c.evaluations
        ],
    }


def _candidate_of(generation: int, rec: Mapping[str, Any]) -> Candidate:
    evals = [
        Evaluation(
            int(e["seed"]),
            str(e["status"]),
            str(e["error"]),
            dict(e["metrics"]),
            str(e.get("scenario", "")),
        )
        for e in rec["evaluations"]
    ]
    score = Score(
        str(rec["status"]),
        rec["score"],
        float(rec["loss"]),
        float(rec["violation"]),
        str(rec["reason"]),
        {e.label: dict(e.metrics) for e in evals},
    )
    return Candidate(
        generation, int(rec["index"]), list(rec["u"]), dict(rec["values"]), score, evals
    )


# --------------------------------------------------------------------------------------------
# one generation
# --------------------------------------------------------------------------------------------


def _run_id(generation: int, index: int, scenario: int, seed: int, scenarios: int) -> str:
    """``g0003.c007.seed=1``; with scenarios ``g0003.c007.s02.seed=1``."""
    where = f".s{scenario:02d}" if scenarios > 1 or scenario else ""
    return f"g{generation:04d}.c{index:03d}{where}.seed={seed}"


def _slots(search: Search) -> list[tuple[int, dict[str, Any], str, int]]:
    """(scenario index, overrides, id, seed) of each evaluation of one candidate."""
    return [
        (k, scenario, sid, seed)
        for k, (scenario, sid) in enumerate(zip(search.scenarios, search.scenario_ids, strict=True))
        for seed in search.seeds
    ]


def _tasks(
    search: Search, generation: int, values: list[dict[str, float]], out: Path, keep_logs: bool
) -> tuple[list[dict[str, Any]], dict[str, dict[str, Any]]]:
    """The generation's tasks, and the records of evaluations that need no run (their
    experiment does not validate, or they finished before an interruption)."""
    tasks: list[dict[str, Any]] = []
    done: dict[str, dict[str, Any]] = {}
    extra = f"keep_log={keep_logs},attractoring=True"
    n = len(search.scenarios)
    for index, vals in enumerate(values):
        for k, scenario, sid, seed in _slots(search):
            rid = _run_id(generation, index, k, seed, n)
            where = f", {sid}" if sid else ""
            label = (
                f"{search.path} [generation {generation}, candidate {index}{where}, seed {seed}]"
            )
            run_dir = out / EVALUATIONS_DIR / f"g{generation:04d}" / rid.split(".", 1)[1]
            try:
                exp = scene_off_unless_asked(search.experiment(vals, seed, label, scenario))
            except ConfigError as err:
                done[rid] = {"run_id": rid, "status": "failed", "error": str(err), "metrics": {}}
                continue
            exp_json = exp.model_dump(mode="json", exclude={"sweep", "optimize"})
            sha = config_sha256(exp_json, True, extra)
            record = finished_record(run_dir, sha)
            if record is not None:
                done[rid] = record
                continue
            tasks.append(
                {
                    "run_id": rid,
                    "overrides": {**scenario, **vals, "seed": seed},
                    "experiment": exp_json,
                    "source": label,
                    "study": str(search.path),
                    "run_dir": str(run_dir.resolve()),  # absolute: a Dask worker runs elsewhere
                    "analyze": True,
                    "config_sha256": sha,
                    "keep_log": keep_logs,
                    "attractoring": True,
                }
            )
    return tasks, done


def _score(
    search: Search,
    generation: int,
    u: np.ndarray,
    values: list[dict[str, float]],
    records: Mapping[str, Mapping[str, Any]],
) -> list[Candidate]:
    out = []
    for index, vals in enumerate(values):
        evals = []
        for k, _, sid, seed in _slots(search):
            r = records[_run_id(generation, index, k, seed, len(search.scenarios))]
            evals.append(
                Evaluation(
                    seed,
                    str(r["status"]),
                    str(r.get("error") or ""),
                    dict(r.get("metrics") or {}),
                    sid,
                )
            )
        score = score_candidate(search.config.objective, evals)
        out.append(Candidate(generation, index, [float(x) for x in u[index]], vals, score, evals))
    return out


def best_of(generations: list[list[Candidate]]) -> Candidate | None:
    """The candidate with the smallest loss (the earliest of equals)."""
    best: Candidate | None = None
    for gen in generations:
        for c in gen:
            if best is None or c.score.loss < best.score.loss:
                best = c
    return best


# --------------------------------------------------------------------------------------------
# the files
# --------------------------------------------------------------------------------------------


def history_csv(search: Search, generations: list[list[Candidate]]) -> str:
    """Every evaluation: generation, candidate, parameters, (scenario,) seed, the metrics
    used, the candidate's score, loss and status (and the evaluation's), and the reason of a
    failure."""
    metrics = used_metrics(search.config.objective)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "generation",
            "candidate",
            *search.keys,
            *(["scenario"] if len(search.scenarios) > 1 or search.scenario_ids[0] else []),
            "seed",
            *metrics,
            "run_status",
            "score",
            "loss",
            "status",
            "reason",
        ]
    )
    scenarios = len(search.scenarios) > 1 or bool(search.scenario_ids[0])
    for gen in generations:
        for c in gen:
            for e in c.evaluations:
                row = c.score.per_evaluation.get(e.label, {})
                w.writerow(
                    [
                        c.generation,
                        c.index,
                        *(_fmt(c.values[k]) for k in search.keys),
                        *([e.scenario] if scenarios else []),
                        e.seed,
                        *(_fmt(row.get(m)) for m in metrics),
                        e.status,
                        _fmt(c.score.score),
                        repr(c.score.loss),
                        c.score.status,
                        one_line(e.error if e.status != "completed" else c.score.reason),
                    ]
                )
    return buf.getvalue()


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.12g}"
    return str(v)


def best_yaml(
    search: Search, best: Candidate, evaluations: int, directory: Path | str | None = None
) -> str:
    """A runnable experiment with the best candidate's values, and how it was found.

    ``directory`` is the folder the file is written to: the model is named relative to it
    (so the folder can move with its model, as an experiment file names its model); without
    it, or where no relative path exists, the model path is absolute.
    """
    import cma

    obj = search.config.objective
    direction = "maximize" if obj.maximize is not None else "minimize"
    s = best.score
    state = {
        "ok": "every constraint met on every seed",
        "infeasible": f"INFEASIBLE: the constraints miss by {s.violation:.4g} in all",
        "failed": f"FAILED: {s.reason}",
    }[s.status]
    lines = [
        f"Found by 'musclerun optimize {search.path.name}' (CMA-ES, pycma {cma.__version__}):",
        f"generation {best.generation}, candidate {best.index}: the best of {evaluations} "
        f"evaluations ({search.population} candidates x {len(search.seeds)} seeds"
        + (f" x {len(search.scenarios)} scenarios" if len(search.scenarios) > 1 else "")
        + f" per generation, {search.duration_s:g} s each).",
        f"Objective: {direction} {obj.metric} ({obj.over_seeds} over seeds "
        f"{list(search.seeds)}) = {_fmt(s.score) or 'undefined'}; "
        + (
            f"constraints {', '.join(f'{k} {v}' for k, v in obj.constraints.items())}: {state}."
            if obj.constraints
            else ("no constraints." if s.status != "failed" else f"{state}.")
        ),
    ]
    for label, row in s.per_evaluation.items():
        values = ", ".join(f"{k} = {_fmt(v) or 'null'}" for k, v in row.items()) or "no metrics"
        lines.append(f"{label}: {values}")
    for k in search.keys:
        lo, hi = search.config.parameters[k]
        lines.append(f"{k} = {_fmt(best.values[k])} (bounds [{lo:g}, {hi:g}])")
    exp = search.experiment(best.values, search.base.seed, str(search.path))
    exp = exp.model_copy(update={"duration_s": search.base.duration_s})
    wrapped = [w for line in lines for w in textwrap.wrap(line, 88, subsequent_indent="  ")]
    header = "".join(f"# {line}\n" for line in wrapped)
    if directory is not None:
        try:
            exp.model = Path(os.path.relpath(exp.model, Path(directory).resolve()))
        except ValueError:  # another drive: no relative path
            pass
    return config_yaml(exp, header)


def _write_files(search: Search, out: Path, result: SearchResult) -> list[Path]:
    gens = result.generations
    written = []
    path = out / HISTORY_FILE
    write_text_atomic(path, history_csv(search, gens))
    written.append(path)
    if result.best is not None:
        path = out / BEST_FILE
        write_text_atomic(path, best_yaml(search, result.best, result.evaluations, out))
        written.append(path)
    if gens:
        from musclerun import plots

        obj = search.config.objective
        label = f"{obj.metric} ({obj.over_seeds} over {len(search.seeds)} seeds)"
        scores = [[c.score.score if c.score.status == "ok" else None for c in g] for g in gens]
        written += plots.search_convergence(
            scores, obj.sign, label, out / CONVERGENCE_FIGURE, title=search.name
        )
        points = [(c.values, c.score.score, c.score.status, c.generation) for g in gens for c in g]
        best = None
        if result.best is not None and result.best.score.status == "ok":
            best = (result.best.values, result.best.score.score)
        written += plots.search_parameters(
            points,
            search.keys,
            {k: search.config.parameters[k] for k in search.keys},
            best,
            label,
            out / PARAMETERS_FIGURE,
            title=search.name,
        )
    return written


def resume_command(
    search: Search,
    out_dir: Path | str,
    *,
    executor: ExecutorChoice = ExecutorChoice(),
    keep_logs: bool = False,
    quiet: bool = False,
) -> str:
    """The command line that continues an interrupted search (shell-quoted): the file, the
    folder, every ``--set`` and the options it was started with, and ``--resume``."""
    args = ["musclerun", "optimize", str(search.path), "-o", str(out_dir)]
    for assignment in search.sets:
        args += ["--set", assignment]
    args += executor.args()
    if keep_logs:
        args.append("--keep-logs")
    if quiet:
        args.append("-q")
    return shlex.join([*args, "--resume"])


# --------------------------------------------------------------------------------------------
# the search
# --------------------------------------------------------------------------------------------


def run_search(
    search: Search,
    out_dir: Path | str,
    *,
    executor: ExecutorChoice = ExecutorChoice(),
    resume: bool = False,
    keep_logs: bool = False,
    progress: ProgressFn | None = None,
) -> SearchResult:
    """Run a search into ``out_dir`` (the layout in :mod:`musclerun.optimize`).

    Each generation's evaluations run on one executor (this process, a process pool or
    Dask) that stays open for the whole search. A generation is recorded (a line of
    generations.jsonl; history.csv, best.yaml and the figures rewritten) once all its
    evaluations are back; Ctrl-C stops the running ones (their logs are finished) and
    leaves the unfinished generation unrecorded: ``resume`` replays the recorded ones and
    reuses the evaluations of the unfinished one that had finished.

    Raises:
        PathError: the folder holds something else, or this search without ``resume``, or
            a history that does not replay.
        ConfigError: the objective or a constraint names a metric this robot's analysis
            does not write (found at the first evaluation that completes).
        MusclerunError: Dask cannot be started or reached.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    batch = Batch(executor)
    check_search_folder(out, search, resume)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / SEARCH_FILE, _search_yaml(search))
    cfg = search.config
    method = CMAES(search.x0, cfg.method.sigma0, search.population, cfg.method.seed)
    result = SearchResult(out)
    result.generations = _replay(search, out, method) if resume else []
    result.resumed = len(result.generations)
    result.best = best_of(result.generations)
    evaluations_before = result.evaluations
    with batch:
        if result.resumed < search.generations:
            batch.open(search.evaluations_per_generation)
            for g in range(result.resumed, search.generations):
                if batch.stop.is_set():
                    break
                u = method.ask()
                values = [search.values(x) for x in u]
                tasks, records = _tasks(search, g, values, out, keep_logs)
                for record in batch.run(tasks):
                    records[record["run_id"]] = record
                if batch.stop.is_set() or len(records) < len(values) * len(_slots(search)):
                    break
                try:
                    generation = _score(search, g, u, values, records)
                except MetricMissing as err:
                    raise ConfigError(f"{search.path}: optimize.objective: {err}") from None
                method.tell(u, [c.score.loss for c in generation])
                result.generations.append(generation)
                result.best = best_of(result.generations)
                _record_generation(search, out, g, method.sigma, result)
                if progress is not None:
                    minutes = (time.perf_counter() - t0) / 60.0
                    done = result.evaluations
                    progress(
                        Progress(
                            g + 1,
                            search.generations,
                            done,
                            result.best,
                            (done - evaluations_before) / max(minutes, 1e-9),
                            result.resumed,
                        )
                    )
    result.executor = batch.executor_name
    result.interrupted = batch.interrupted
    result.files = _write_files(search, out, result)
    result.wall_time_s = time.perf_counter() - t0
    return result


def _replay(search: Search, out: Path, method: CMAES) -> list[list[Candidate]]:
    """The generations recorded in ``out`` (at most the search's), replayed through
    ``method`` so that it asks next what it would have asked had it run them.

    Raises:
        PathError: a damaged line, or a recorded generation the method does not ask.
    """
    recorded = read_json_lines(out / GENERATIONS_FILE, "generation")[: search.generations]
    steps = [
        (np.array([c["u"] for c in g["candidates"]]), [c["loss"] for c in g["candidates"]])
        for g in recorded
    ]
    matched = replay(method, steps)
    if matched < len(recorded):
        raise PathError(
            f"{out}: generation {matched} of {GENERATIONS_FILE} is not what this search asks "
            "(another version of the method?); give another folder"
        )
    return [[_candidate_of(g["generation"], c) for c in g["candidates"]] for g in recorded]


def _record_generation(
    search: Search, out: Path, generation: int, sigma: float, result: SearchResult
) -> None:
    """A finished generation (the last of ``result``) as a line of generations.jsonl, and
    history.csv rewritten."""
    line = {
        "generation": generation,
        "sigma": sigma,
        "candidates": [_candidate_record(c) for c in result.generations[-1]],
    }
    append_json_line(out / GENERATIONS_FILE, line)
    write_text_atomic(out / HISTORY_FILE, history_csv(search, result.generations))
