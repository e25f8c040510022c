"""Running a study: resume, the executors, summary.csv, the folder check, interruption."""

from __future__ import annotations

import copy
import csv
import io
import json
import shlex
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from musclerun.errors import PathError, one_line
from musclerun.flatten import flatten_metrics
from musclerun.runfolder import (
    config_sha256,
    finished_record,
    read_folder,
    settings_differences,
    write_text_atomic,
)
from musclerun.runid import format_value
from musclerun.sweep.executors import Batch, ExecutorChoice
from musclerun.sweep.layout import (
    STATUSES,
    SUMMARY_FILE,
    SUMMARY_SKIP,
    SWEEP_FILE,
)
from musclerun.sweep.study import RunSpec, Study, run_label

ProgressFn = Callable[["RunOutcome", int, int], None]


# --------------------------------------------------------------------------------------------
# the sweep
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunOutcome:
    """One run's result as run_sweep reports it (the content of its run.json)."""

    run_id: str
    overrides: dict[str, Any]
    status: str
    error: str
    wall_time_s: float
    metrics: dict[str, Any]
    run_dir: Path
    skipped: bool = False

    @classmethod
    def from_record(cls, record: Mapping[str, Any], run_dir: Path, skipped: bool) -> RunOutcome:
        return cls(
            run_id=str(record["run_id"]),
            overrides=dict(record.get("overrides", {})),
            status=str(record.get("status", "failed")),
            error=str(record.get("error", "")),
            wall_time_s=float(record.get("wall_time_s", 0.0)),
            metrics=dict(record.get("metrics") or {}),
            run_dir=run_dir,
            skipped=skipped,
        )


@dataclass
class SweepResult:
    """What run_sweep did.

    Attributes:
        out_dir: the output folder; summary_csv: its summary.csv.
        runs: one outcome per run, in study order (skipped runs carry their earlier result).
        skipped: how many runs were skipped because they had completed before (resume).
        wall_time_s: wall-clock time of the whole call [s].
        interrupted: the sweep was stopped by SIGINT/SIGTERM before every run finished.
    """

    out_dir: Path
    summary_csv: Path
    runs: list[RunOutcome]
    skipped: int
    wall_time_s: float
    executor: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    interrupted: bool = False

    @property
    def ok(self) -> bool:
        """True when every run completed."""
        return all(r.status == "completed" for r in self.runs)


def sweep_task(study: Study, spec: RunSpec, out_dir: Path, analyze: bool) -> dict[str, Any]:
    """The task of one run of a study (the plain data :func:`~musclerun.sweep.task.run_task`
    takes), its folder ``out_dir/<run_id>``; ``analyze``: analyse the run once it completes."""
    exp_json = spec.experiment.model_dump(mode="json", exclude={"sweep"})
    return {
        "run_id": spec.run_id,
        "overrides": copy.deepcopy(spec.overrides),
        "experiment": exp_json,
        "source": run_label(study.path, spec.run_id),
        "study": str(study.path),
        "run_dir": str((out_dir / spec.run_id).resolve()),  # absolute: a Dask worker runs elsewhere
        "analyze": analyze,
        "config_sha256": config_sha256(exp_json, analyze),
    }


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int | str):
        return str(value)
    return json.dumps(value, separators=(",", ":"), sort_keys=True)


def summary_rows(study: Study, outcomes: Mapping[str, RunOutcome]) -> list[dict[str, str]]:
    """summary.csv as rows (column -> cell text), one per run in study order."""
    fixed = ["run_id", *study.keys, "status", "error"]
    flat: dict[str, dict[str, Any]] = {}
    metric_names: dict[str, None] = {}
    for spec in study.runs:
        outcome = outcomes.get(spec.run_id)
        flat[spec.run_id] = (
            flatten_metrics(outcome.metrics, skip=SUMMARY_SKIP) if outcome is not None else {}
        )
        for name in flat[spec.run_id]:
            metric_names.setdefault(name, None)
    column_of = {m: (f"metrics.{m}" if m in fixed else m) for m in metric_names}
    rows = []
    for spec in study.runs:
        outcome = outcomes.get(spec.run_id)
        row = {"run_id": spec.run_id}
        row.update({k: format_value(spec.overrides[k]) for k in study.keys})
        row["status"] = outcome.status if outcome is not None else "pending"
        row["error"] = one_line(outcome.error) if outcome is not None else ""
        for m, col in column_of.items():
            row[col] = _cell(flat[spec.run_id].get(m))
        rows.append(row)
    return rows


def write_summary(study: Study, outcomes: Mapping[str, RunOutcome], path: Path) -> Path:
    """Write summary.csv (atomically) and return its path."""
    rows = summary_rows(study, outcomes)
    buf = io.StringIO()
    columns = list(rows[0]) if rows else ["run_id", "status", "error"]
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(path, buf.getvalue())
    return path


def _sweep_yaml(study: Study) -> str:
    sets = " ".join(f"--set {s}" for s in study.sets)
    header = f"# study {study.name}: {study.path}{' ' + sets if sets else ''}; {len(study)} runs\n"
    return header + yaml.safe_dump(study.definition, sort_keys=False)


def check_sweep_folder(out_dir: Path | str, study: Study, *, force: bool = False) -> None:
    """Refuse to run a study into a folder that holds other things than this study's runs.

    Refused (PathError) unless ``force``: a folder whose ``sweep.yaml`` holds another study
    definition (other values, keys, model or sweep section: the runs would be mixed or
    overwritten), and a non-empty folder without ``sweep.yaml`` (not a sweep's folder). A
    path that exists as a file is always refused.
    """
    folder = read_folder(Path(out_dir), SWEEP_FILE)
    out = folder.path
    if folder.is_file:
        raise PathError(f"{out}: is a file; valid: a folder for the sweep's runs")
    if force or folder.empty:
        return
    advice = "use a new folder (-o) or --force to run this sweep there"
    if not folder.has_settings:
        raise PathError(
            f"{out}: the folder is not empty and holds no {SWEEP_FILE} (it is not a "
            f"sweep's folder); {advice}"
        )
    keys = settings_differences(folder.settings, yaml.safe_dump(study.definition, sort_keys=False))
    if keys:
        shown = ", ".join(keys[:4]) + (f" and {len(keys) - 4} more" if len(keys) > 4 else "")
        raise PathError(
            f"{out}: holds a sweep made with other settings (they differ in {shown}); "
            f"{advice} (runs whose settings are equal are kept, the others run again)"
        )


def resume_command(
    study: Study,
    out_dir: Path | str,
    *,
    executor: ExecutorChoice = ExecutorChoice(),
    quiet: bool = False,
) -> str:
    """The command line that runs the rest of an interrupted study (shell-quoted): the
    file, the folder, every ``--set`` and the options it was started with (``executor``'s
    :meth:`~ExecutorChoice.args`; not ``--no-resume`` or ``--force``: the folder now holds
    this study)."""
    args = ["musclerun", "sweep", str(study.path), "-o", str(out_dir)]
    for assignment in study.sets:
        args += ["--set", assignment]
    args += executor.args()
    if quiet:
        args.append("-q")
    return shlex.join(args)


def interruption_line(
    result: SweepResult,
    study: Study,
    *,
    executor: ExecutorChoice = ExecutorChoice(),
    quiet: bool = False,
) -> str:
    """``interrupted: 7 of 25 runs finished; resume with: musclerun sweep FILE -o OUT``
    (the options as in :func:`resume_command`)."""
    finished = sum(r.status in ("completed", "failed", "unstable") for r in result.runs)
    command = resume_command(study, result.out_dir, executor=executor, quiet=quiet)
    return f"interrupted: {finished} of {len(result.runs)} runs finished; resume with: {command}"


def run_sweep(
    study: Study,
    out_dir: Path | str,
    *,
    executor: ExecutorChoice = ExecutorChoice(),
    resume: bool = True,
    progress: ProgressFn | None = None,
    analyze: bool = True,
    force: bool = False,
) -> SweepResult:
    """Run every run of a study, each into ``out_dir/<run_id>/``, and write summary.csv.

    Args:
        study: from :func:`expand_study`.
        out_dir: output folder (created); layout in the module docstring.
        executor: where the runs go (default: a local pool of as many workers as cores;
            ``ExecutorChoice(workers=1)`` runs them in this process, ``dask=`` on Dask).
        resume: skip runs that completed before with the same configuration.
        progress: called as ``progress(outcome, done, total)`` after each run (and for each
            skipped run, with ``outcome.skipped``).
        analyze: analyse each completed run (metrics in run.json and summary.csv).
        force: run into a folder that holds another study or other files (see
            :func:`check_sweep_folder`); runs whose settings are equal are still skipped.

    Returns:
        A :class:`SweepResult`. A failing run does not raise: its status and error are in
        the result, its run.json and summary.csv. SIGINT/SIGTERM (Ctrl-C), or a run
        interrupted by one, stops the sweep: runs not started are cancelled (``pending``),
        running simulations stop and finish their logs (``interrupted``), ``result.interrupted``
        is True; summary.csv is written in every case. A second signal stops at once.

    Raises:
        MusclerunError: the Dask cluster cannot be started or reached.
        PathError: ``out_dir`` is a file, or holds something else than this study (unless
            ``force``).
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    batch = Batch(executor)
    check_sweep_folder(out, study, force=force)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / SWEEP_FILE, _sweep_yaml(study))
    total = len(study)
    outcomes: dict[str, RunOutcome] = {}
    summary = out / SUMMARY_FILE
    with batch:
        try:
            tasks = _tasks_to_run(study, out, analyze, resume, batch, outcomes, progress)
            if tasks and not batch.stop.is_set():
                for record in batch.run(tasks):
                    outcome = RunOutcome.from_record(record, out / record["run_id"], skipped=False)
                    outcomes[outcome.run_id] = outcome
                    if progress is not None:
                        progress(outcome, len(outcomes), total)
        finally:
            write_summary(study, outcomes, summary)
    runs = [
        outcomes.get(s.run_id)
        or RunOutcome(s.run_id, dict(s.overrides), "pending", "", 0.0, {}, out / s.run_id)
        for s in study.runs
    ]
    counts = {status: sum(r.status == status for r in runs) for status in STATUSES}
    return SweepResult(
        out_dir=out,
        summary_csv=summary,
        runs=runs,
        skipped=sum(r.skipped for r in runs),
        wall_time_s=time.perf_counter() - t0,
        executor=batch.executor_name or "none (all skipped)",
        counts={k: v for k, v in counts.items() if v},
        interrupted=batch.interrupted or counts["interrupted"] > 0,
    )


def _tasks_to_run(
    study: Study,
    out: Path,
    analyze: bool,
    resume: bool,
    batch: Batch,
    outcomes: dict[str, RunOutcome],
    progress: ProgressFn | None,
) -> list[dict[str, Any]]:
    """The tasks of the runs that have not completed before (all of them without
    ``resume``); the others' outcomes are added to ``outcomes`` (and reported), skipped.
    Stops early, with the tasks found so far, once ``batch.stop`` is set."""
    tasks: list[dict[str, Any]] = []
    for spec in study.runs:
        if batch.stop.is_set():
            break
        task = sweep_task(study, spec, out, analyze)
        run_dir = Path(task["run_dir"])
        record = finished_record(run_dir, task["config_sha256"]) if resume else None
        if record is None:
            tasks.append(task)
            continue
        outcome = RunOutcome.from_record(record, run_dir, skipped=True)
        outcomes[spec.run_id] = outcome
        if progress is not None:
            progress(outcome, len(outcomes), len(study))
    return tasks
