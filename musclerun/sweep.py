"""Sweeps: one experiment file -> many runs, run in parallel, summarised in one table.

Expansion is eager (as Hydra's basic sweeper does): :func:`expand_study` reads the file,
applies ``--set`` overrides, and expands its ``sweep:`` section into the Cartesian product

    grid (product over its keys) x zip rows x random points x seeds

in that order (the last key of the grid varies fastest). Every point is built into its own
:class:`~musclerun.config.Experiment` (without the ``sweep`` key) and resolved against the
model once, so that a bad value (a negative time constant, coupling weights that are no longer
a convex combination, an unknown muscle) is a :class:`~musclerun.errors.ConfigError` naming
the file, the run id and the field *before any run starts*.

Keys are dotted experiment keys; coupling groups are addressed by their name
(``coupling.groups.ipsilateral.beta``; a position such as ``coupling.groups.0.beta`` is
refused), so reordering the groups in the file cannot change what is swept. ``--set`` edits
the sweep section too: everything after ``sweep.grid.``, ``sweep.zip.`` or
``sweep.random.ranges.`` is the swept key (``--set 'sweep.grid.neuron.w_s=[0.1, 0.2]'``; the
value ``null`` removes it).

Run ids are the overrides in a fixed key order (grid keys as written, then zip, random and
``seed``): ``neuron.w_s=0.25,neuron.w_y=0.3,seed=2``. Floats are written with 12 significant
digits (``{:.12g}``), values of ``{start, stop, num}`` ranges and random draws are rounded to
12 significant digits as well, so the id reproduces the value; characters other than
``A-Z a-z 0-9 . _ = , + -`` become ``_``. A point without overrides is ``base``.

:func:`run_sweep` writes::

    OUT/sweep.yaml            the study as run: the file after --set, model path absolute;
                              expand_study(OUT/sweep.yaml) gives the same runs
    OUT/summary.csv           one row per run in study order (see below)
    OUT/<run_id>/config.yaml  the point's experiment, every default explicit;
                              ``musclerun simulate OUT/<run_id>/config.yaml`` repeats the run
    OUT/<run_id>/log.mcap     the MCAP log
    OUT/<run_id>/metrics.json the analysis (musclerun.analysis.analyze_log, figures=False)
    OUT/<run_id>/run.json     run_id, overrides, status, error, wall_time_s, simulation
                              (steps, sim_time_s, wall_time_s, log_bytes), metrics,
                              config_sha256; written last and atomically

``summary.csv`` columns: ``run_id``, one column per override key, ``status`` (completed,
failed, unstable, interrupted, or pending for a run an interrupted sweep never started),
``error`` (one line), then the analysis metrics flattened to dotted names
(``joint_amplitude_deg.hinge``, ``r_tri``, ``gait_class_fraction.tripod``; lists and matrices
are left to run.json/metrics.json; ``log``, ``experiment`` and ``run_status`` are left out
because they repeat other columns or depend on the output folder). Wall times are in
run.json only, so the same sweep run twice, in any folder, on any number of workers or on
Dask, gives a byte-identical summary.csv.

Execution: ``workers=1`` runs in this process, one run after the other; more workers use a
``concurrent.futures.ProcessPoolExecutor`` (spawned processes, no server); ``dask="local"``
starts a ``dask.distributed.LocalCluster`` and ``dask="tcp://host:port"`` connects to a running
scheduler. All three call the same top-level function :func:`run_task` with plain data (the
experiment as JSON-compatible dict and paths), so a Dask worker needs musclerun installed and
must see the model files and the output folder at the same paths (a shared filesystem).

Resume: a run whose ``run.json`` says completed, was written for the same experiment (its
``config_sha256`` covers the point's experiment, the model file's bytes and whether the run
was analysed) and whose log reads back as a complete MCAP file is skipped; anything else is
run again. Runs of an earlier sweep definition that are no longer in the study are left on
disk and not listed in summary.csv. A folder whose ``sweep.yaml`` holds another definition
(other values, keys or sweep section), or a non-empty folder without ``sweep.yaml``, is
refused unless ``force`` (``--force``): then the runs whose settings are equal are still
skipped and the others run.

Interruption: SIGINT or SIGTERM (Ctrl-C) stops the sweep on every executor. Runs not
started are cancelled (``pending``), running simulations stop and finish their logs
(``interrupted``), summary.csv is written, and :func:`interruption_line` says how many runs
finished and which command resumes the rest.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import importlib
import io
import itertools
import json
import math
import multiprocessing
import os
import re
import shlex
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from musclerun.config import (
    Experiment,
    LinearRange,
    SweepConfig,
    SweepValues,
    apply_set,
    build_experiment,
    check_sweep_key,
    load_yaml_text,
    lookup,
    read_with_sets,
    read_yaml,
)
from musclerun.errors import (
    ConfigError,
    ModelError,
    MusclerunError,
    PathError,
    SimulationUnstable,
)
from musclerun.runid import (
    SIGNIFICANT_DIGITS,
    UNSAFE_ID_CHARS,
    format_run_id,
    format_value,
)

__all__ = [
    "RunOutcome",
    "RunSpec",
    "Study",
    "SweepResult",
    "check_sweep_folder",
    "expand_study",
    "format_run_id",
    "interruption_line",
    "plot_sweep",
    "read_summary",
    "regime_table",
    "line_table",
    "run_sweep",
    "run_task",
]

FloatArray = NDArray[np.float64]
ProgressFn = Callable[["RunOutcome", int, int], None]

SWEEP_FILE = "sweep.yaml"
SUMMARY_FILE = "summary.csv"
CONFIG_FILE = "config.yaml"
RUN_FILE = "run.json"
LOG_FILE = "log.mcap"
STATUSES = ("completed", "failed", "unstable", "interrupted", "pending")
# Metrics left out of summary.csv: they repeat other columns or name the output folder.
SUMMARY_SKIP = frozenset({"log", "experiment", "run_status"})
# Fields of an experiment that cannot make expand.resolve fail (used to resolve each distinct
# model-dependent configuration once, not once per seed).
_RESOLVE_IRRELEVANT = ("name", "description", "duration_s", "seed", "initial_state", "log")
_HOPF_KEYS = {"neuron.a": "a", "neuron.tau_x_s": "tau_x_s", "neuron.tau_b_s": "tau_b_s"}


# --------------------------------------------------------------------------------------------
# expansion
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """One point of a study: its id, the overrides that define it, its validated experiment."""

    run_id: str
    overrides: dict[str, Any]
    experiment: Experiment


@dataclass(frozen=True)
class Study:
    """An experiment file expanded into its runs (all validated and resolved once).

    Attributes:
        path: the experiment file.
        base: the experiment without the sweep's overrides (``base.sweep`` is the sweep).
        keys: the override keys in run-id order (grid, zip, random, then ``seed``).
        runs: the points, in expansion order.
        definition: the file's content after ``--set``, model path absolute (-> sweep.yaml).
        sets: the ``--set`` assignments that were applied.
    """

    path: Path
    base: Experiment
    keys: tuple[str, ...]
    runs: tuple[RunSpec, ...]
    definition: dict[str, Any]
    sets: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.base.name

    def __len__(self) -> int:
        return len(self.runs)


def _tidy(value: float) -> float:
    """``value`` rounded to 12 significant digits (0.30000000000000004 -> 0.3)."""
    return float(f"{value:.{SIGNIFICANT_DIGITS}g}")


def _values(spec: SweepValues) -> list[Any]:
    if isinstance(spec, LinearRange):
        return [_tidy(v) for v in spec.values()]
    return list(spec)


def _check_sweep_key(
    source: str, section: str, key: str, base_data: dict[str, Any], value: Any
) -> None:
    """The key is in the schema, and its named entries (coupling groups) are in the file."""
    label = f"{source}: sweep.{section}.{key}"
    check_sweep_key(key, label)
    apply_set(copy.deepcopy(base_data), key.split("."), copy.deepcopy(value), label)


def _axes(
    sweep: SweepConfig, source: str, base_data: dict[str, Any]
) -> tuple[list[str], list[list[dict[str, Any]]]]:
    """The override keys and the factors of the product (each a list of partial points)."""
    keys: list[str] = []
    axes: list[list[dict[str, Any]]] = []
    for key, spec in sweep.grid.items():
        values = _values(spec)
        if not values:
            raise ConfigError(f"{source}: sweep.grid.{key}: needs at least one value")
        _check_sweep_key(source, "grid", key, base_data, values[0])
        keys.append(key)
        axes.append([{key: v} for v in values])
    if sweep.zip:
        columns = {}
        for key, spec in sweep.zip.items():
            columns[key] = _values(spec)
            if columns[key]:
                _check_sweep_key(source, "zip", key, base_data, columns[key][0])
        lengths = {len(v) for v in columns.values()}
        if len(lengths) != 1:
            got = ", ".join(f"{k}: {len(v)}" for k, v in columns.items())
            raise ConfigError(f"{source}: sweep.zip: the lists must have equal lengths; got {got}")
        n = lengths.pop()
        if n == 0:
            raise ConfigError(f"{source}: sweep.zip: the lists need at least one value")
        keys += list(columns)
        axes.append([{k: v[i] for k, v in columns.items()} for i in range(n)])
    if sweep.random is not None:
        r = sweep.random
        for key, (low, high) in r.ranges.items():
            _check_sweep_key(source, "random.ranges", key, base_data, low)
            if low > high:
                raise ConfigError(
                    f"{source}: sweep.random.ranges.{key}: needs low <= high, got [{low}, {high}]"
                )
        names = list(r.ranges)
        lows = np.array([r.ranges[k][0] for k in names], dtype=float)
        highs = np.array([r.ranges[k][1] for k in names], dtype=float)
        draws = np.random.default_rng(r.seed).uniform(lows, highs, size=(r.n, len(names)))
        keys += names
        axes.append([{k: _tidy(float(row[j])) for j, k in enumerate(names)} for row in draws])
    if sweep.seeds is not None:
        seeds = list(range(sweep.seeds)) if isinstance(sweep.seeds, int) else list(sweep.seeds)
        if not seeds:
            raise ConfigError(f"{source}: sweep.seeds: needs a count >= 1 or a non-empty list")
        if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
            raise ConfigError(f"{source}: sweep.seeds: seeds must be distinct and >= 0")
        keys.append("seed")
        axes.append([{"seed": s} for s in seeds])
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise ConfigError(
            f"{source}: sweep: key(s) {', '.join(repeated)} appear in more than one place "
            "(grid, zip, random, seeds); give each key once"
        )
    return keys, axes


def _point_experiment(
    base_data: dict[str, Any], overrides: Mapping[str, Any], source: str, base_dir: Path
) -> Experiment:
    data = copy.deepcopy(base_data)
    for key, value in overrides.items():
        apply_set(data, key.split("."), copy.deepcopy(value), f"{source}: {key}")
    return build_experiment(data, source, base_dir)


def _canonical(exp: Experiment, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The overrides as the validated experiment holds them (YAML's '1.0e13' -> 1e13)."""
    dump: Any = exp.model_dump(mode="json")
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        try:
            out[key] = lookup(dump, key.split("."))
        except KeyError:
            out[key] = value
    return out


def _resolve_key(exp: Experiment) -> str:
    return exp.model_dump_json(exclude=set(_RESOLVE_IRRELEVANT))


def _check_resolves(exp: Experiment, source: str) -> None:
    from musclerun.expand import resolve  # compiles the model: mujoco only when needed

    try:
        resolve(exp, source)
    except ModelError as err:
        raise ConfigError(f"{source}: model: {err}") from None


def run_label(path: Path, run_id: str) -> str:
    """How errors name one run of a study file: ``<file> [run <id>]``."""
    return f"{path} [run {run_id}]"


def expand_study(path: Path | str, sets: Sequence[str] | None = None) -> Study:
    """Read an experiment file and expand its sweep into validated, resolved runs.

    Args:
        path: the experiment YAML; without a ``sweep:`` section it is a study of one run.
        sets: ``dotted.key=value`` overrides applied to the file before expansion (they may
            change the base experiment and the sweep itself).

    Raises:
        ConfigError: naming the file (and for a bad point the run id and the field): an
            invalid file or ``--set``, an unknown sweep key, zip lists of unequal length,
            duplicate run ids, or a point whose experiment does not validate or resolve.
    """
    path = Path(path)
    source = str(path)
    data = read_with_sets(path, sets)
    base_dir = path.resolve().parent
    base = build_experiment(data, source, base_dir)
    sweep = base.sweep if base.sweep is not None else SweepConfig()
    base_data = {k: v for k, v in data.items() if k != "sweep"}
    keys, axes = _axes(sweep, source, base_data)

    runs: list[RunSpec] = []
    seen: dict[str, dict[str, Any]] = {}
    resolved: set[str] = set()
    for combo in itertools.product(*axes):
        merged = {k: v for part in combo for k, v in part.items()}
        raw = {k: merged[k] for k in keys}
        exp = _point_experiment(base_data, raw, run_label(path, format_run_id(raw)), base_dir)
        overrides = _canonical(exp, raw)
        rid = format_run_id(overrides)
        if rid in seen:
            raise ConfigError(
                f"{source}: sweep: two points get the same run id '{rid}' "
                f"({seen[rid]} and {overrides}); make the values distinct"
            )
        seen[rid] = overrides
        key = _resolve_key(exp)
        if key not in resolved:
            _check_resolves(exp, run_label(path, rid))
            resolved.add(key)
        runs.append(RunSpec(rid, overrides, exp))

    definition = copy.deepcopy(data)
    definition["model"] = str(base.model)
    return Study(path, base, tuple(keys), tuple(runs), definition, tuple(sets or ()))


# --------------------------------------------------------------------------------------------
# one run (the worker function)
# --------------------------------------------------------------------------------------------


def _config_sha256(experiment_json: Mapping[str, Any], analyze: bool) -> str:
    """Hash of what determines a run's outputs: the experiment, the model file, analysis."""
    h = hashlib.sha256()
    h.update(json.dumps(experiment_json, sort_keys=True).encode())
    model = Path(str(experiment_json["model"]))
    try:
        h.update(model.read_bytes())
    except OSError:
        h.update(b"<missing model>")
    h.update(b"analyze" if analyze else b"no-analysis")
    return h.hexdigest()


def _write_text_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def config_yaml(exp: Experiment, header: str = "") -> str:
    """An experiment as a complete YAML file (every default explicit, no sweep)."""
    body = yaml.safe_dump(exp.model_dump(mode="json", exclude={"sweep"}), sort_keys=False)
    return header + body


def _analyze(log_path: Path, run_dir: Path) -> dict[str, Any]:
    """The run's metrics (musclerun.analysis, no figures); also writes its metrics.json."""
    from musclerun.analysis import analyze_log

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return dict(analyze_log(log_path, run_dir, figures=False).metrics)


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one point of a sweep: simulate, analyse, write config.yaml and run.json.

    The worker function of every executor (top level and picklable; plain data in and out).

    Args:
        task: ``run_id``, ``overrides`` (dict), ``experiment`` (``Experiment.model_dump(
            mode="json")``), ``source`` (how errors name the run), ``study`` (the study
            file, for config.yaml's header), ``run_dir`` (str),
            ``analyze`` (bool), ``config_sha256``.

    Returns:
        The run.json record. Never raises for a failing run: its status is ``failed``,
        ``unstable`` or ``interrupted`` and ``error`` says why.
    """
    from musclerun.expand import resolve
    from musclerun.simulate import simulate

    run_dir = Path(task["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / RUN_FILE).unlink(missing_ok=True)
    log_path = run_dir / LOG_FILE
    record: dict[str, Any] = {
        "run_id": task["run_id"],
        "overrides": task["overrides"],
        "status": "failed",
        "error": "",
        "wall_time_s": 0.0,
        "simulation": None,
        "metrics": {},
        "config_sha256": task["config_sha256"],
        "log": LOG_FILE,
    }
    t0 = time.perf_counter()
    try:
        exp = Experiment.model_validate(task["experiment"])
        header = f"# run {task['run_id']} of the study {task['study']}\n"
        _write_text_atomic(run_dir / CONFIG_FILE, config_yaml(exp, header))
        run = resolve(exp, task["source"])
        run.run_id = task["run_id"]
        run.overrides = dict(task["overrides"])
        try:
            result = simulate(run, log_path, log_enabled=True)
            record["status"], record["error"] = result.status, result.message
            record["simulation"] = {
                "steps": result.steps,
                "sim_time_s": result.sim_time_s,
                "wall_time_s": result.wall_time_s,
                "log_bytes": result.log_bytes,
            }
        except SimulationUnstable as err:
            record["status"], record["error"] = "unstable", str(err)
        if record["status"] == "completed" and task["analyze"]:
            try:
                record["metrics"] = _analyze(log_path, run_dir)
            except Exception as err:  # noqa: BLE001 - any analysis failure fails this run only
                record["status"] = "failed"
                record["error"] = f"analysis failed: {_one_line(err)}"
    except MusclerunError as err:
        record["status"], record["error"] = "failed", _one_line(err)
    except Exception as err:  # noqa: BLE001 - one failing run must not stop the sweep
        record["status"], record["error"] = "failed", f"{type(err).__name__}: {_one_line(err)}"
    record["wall_time_s"] = time.perf_counter() - t0
    record = _jsonable(record)
    _write_text_atomic(run_dir / RUN_FILE, json.dumps(record, indent=2, allow_nan=False) + "\n")
    return record


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split())


def _jsonable(value: Any) -> Any:
    """Plain JSON: non-finite floats -> None, tuples -> lists, numpy scalars -> Python."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# Modules a worker needs, imported once in the fork server (not per worker or per run).
WORKER_MODULES = ("musclerun.sweep", "musclerun.simulate", "musclerun.expand", "musclerun.analysis")


def _mp_context() -> multiprocessing.context.BaseContext:
    """Workers are forked from a fork server that has imported the worker modules.

    Safe whatever threads this process runs (unlike a plain fork), and a pool starts
    in milliseconds once the server is up (unlike spawn, which imports everything anew
    in every worker). A main program without a file (read from stdin) gets plain fork.
    """
    methods = multiprocessing.get_all_start_methods()
    main_file = getattr(sys.modules.get("__main__"), "__file__", None)
    if main_file is not None and not Path(main_file).is_file() and "fork" in methods:
        # a program read from stdin ('<stdin>'): spawned workers could not re-import it
        return multiprocessing.get_context("fork")
    if "forkserver" not in methods:
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(WORKER_MODULES))
    return ctx


def _init_worker() -> None:
    """Pool worker initializer: Ctrl-C stops only the running simulation (it handles SIGINT),
    and the modules a run needs are imported before the first run's clock starts."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in WORKER_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            pass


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


def _task(study: Study, spec: RunSpec, out_dir: Path, analyze: bool) -> dict[str, Any]:
    exp_json = spec.experiment.model_dump(mode="json", exclude={"sweep"})
    return {
        "run_id": spec.run_id,
        "overrides": copy.deepcopy(spec.overrides),
        "experiment": exp_json,
        "source": run_label(study.path, spec.run_id),
        "study": str(study.path),
        "run_dir": str(out_dir / spec.run_id),
        "analyze": analyze,
        "config_sha256": _config_sha256(exp_json, analyze),
    }


def _finished_record(run_dir: Path, sha256: str) -> dict[str, Any] | None:
    """The run.json record of a completed run of this configuration with a readable log."""
    from musclerun.record import log_summary

    try:
        record = json.loads((run_dir / RUN_FILE).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("status") != "completed":
        return None
    if record.get("config_sha256") != sha256:
        return None
    try:
        complete = bool(log_summary(run_dir / LOG_FILE)["complete"])
    except (MusclerunError, OSError, ValueError):
        return None
    return record if complete else None


def _failed_record(task: Mapping[str, Any], err: BaseException) -> dict[str, Any]:
    """Record of a run whose worker died; written to run.json by the parent."""
    record = {
        "run_id": task["run_id"],
        "overrides": task["overrides"],
        "status": "failed",
        "error": f"worker failed: {type(err).__name__}: {_one_line(err)}",
        "wall_time_s": 0.0,
        "simulation": None,
        "metrics": {},
        "config_sha256": task["config_sha256"],
        "log": LOG_FILE,
    }
    run_dir = Path(task["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    _write_text_atomic(run_dir / RUN_FILE, json.dumps(record, indent=2) + "\n")
    return record


@contextmanager
def _stop_on_signals() -> Iterator[threading.Event]:
    """An event set by SIGINT/SIGTERM while the sweep runs (a second signal raises
    KeyboardInterrupt). Outside the main thread, where no handler can be installed, an
    event that only an interrupted run sets."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: Any) -> None:
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _serial(tasks: Sequence[dict[str, Any]], stop: threading.Event) -> Iterator[dict[str, Any]]:
    for task in tasks:
        if stop.is_set():
            return
        yield run_task(task)


def _interrupt_workers(executor: ProcessPoolExecutor) -> None:
    """SIGINT to every pool worker: a running simulation stops and finishes its log."""
    processes = getattr(executor, "_processes", None) or {}
    for process in list(processes.values()):
        try:
            if process.pid is not None:
                os.kill(process.pid, signal.SIGINT)
        except (OSError, ValueError):
            pass


def _pool(
    tasks: Sequence[dict[str, Any]], workers: int, stop: threading.Event
) -> Iterator[dict[str, Any]]:
    """Runs on a local process pool; results in completion order.

    Once ``stop`` is set, runs not yet started are cancelled and the running ones are told
    to stop (they come back ``interrupted``, or completed if they were being analysed).
    """
    executor = ProcessPoolExecutor(
        max_workers=workers, mp_context=_mp_context(), initializer=_init_worker
    )
    futures: dict[Future[dict[str, Any]], dict[str, Any]] = {}
    try:
        for k, task in enumerate(tasks):
            try:
                futures[executor.submit(run_task, task)] = task
            except BrokenProcessPool as err:  # a worker died: the pool takes no more runs
                for rest in tasks[k:]:
                    yield _failed_record(rest, err)
                break
        pending = set(futures)
        stopping = False
        while pending:
            if stop.is_set() and not stopping:
                stopping = True
                for fut in pending:
                    fut.cancel()
                _interrupt_workers(executor)
                pending = {f for f in pending if not f.cancelled()}
                continue
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: futures[f]["run_id"]):
                if fut.cancelled():
                    continue
                try:
                    yield fut.result()
                except Exception as err:  # noqa: BLE001 - a dead worker fails its run only
                    yield _failed_record(futures[fut], err)
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def _dask(
    tasks: Sequence[dict[str, Any]], address: str, workers: int, stop: threading.Event
) -> Iterator[dict[str, Any]]:
    """Runs on a Dask cluster: ``"local"`` starts a LocalCluster, else an address to join.

    Once ``stop`` is set, the runs not yet finished are cancelled.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise MusclerunError(
            "--dask needs the dask.distributed package: pip install 'dask[distributed]'"
        ) from None
    cluster = None
    try:
        if address == "local":
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
        else:
            client = Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError) as err:
        if cluster is not None:
            cluster.close()
        raise MusclerunError(
            f"--dask {address}: cannot start or reach the cluster: {_one_line(err)}"
        ) from None
    try:
        futures = {client.submit(run_task, task, pure=False): task for task in tasks}
        try:
            remaining = list(futures)
            while remaining and not stop.is_set():
                done = [f for f in remaining if f.done()]
                if not done:
                    time.sleep(0.05)
                    continue
                remaining = [f for f in remaining if not f.done()]
                for fut in sorted(done, key=lambda f: futures[f]["run_id"]):
                    try:
                        yield fut.result()
                    except Exception as err:  # noqa: BLE001 - a killed worker fails its run
                        yield _failed_record(futures[fut], err)
        finally:
            client.cancel(list(futures))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _flatten(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Scalar metrics by dotted name; lists and matrices are left out."""
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        if not prefix and key in SUMMARY_SKIP:
            continue
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{name}."))
        elif not isinstance(value, list | tuple):
            out[name] = value
    return out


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
        flat[spec.run_id] = _flatten(outcome.metrics) if outcome is not None else {}
        for name in flat[spec.run_id]:
            metric_names.setdefault(name, None)
    column_of = {m: (f"metrics.{m}" if m in fixed else m) for m in metric_names}
    rows = []
    for spec in study.runs:
        outcome = outcomes.get(spec.run_id)
        row = {"run_id": spec.run_id}
        row.update({k: format_value(spec.overrides[k]) for k in study.keys})
        row["status"] = outcome.status if outcome is not None else "pending"
        row["error"] = " ".join(outcome.error.split()) if outcome is not None else ""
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
    _write_text_atomic(path, buf.getvalue())
    return path


def _sweep_yaml(study: Study) -> str:
    sets = " ".join(f"--set {s}" for s in study.sets)
    header = f"# study {study.name}: {study.path}{' ' + sets if sets else ''}; {len(study)} runs\n"
    return header + yaml.safe_dump(study.definition, sort_keys=False)


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested mappings."""
    if isinstance(old, dict) and isinstance(new, dict):
        out: list[str] = []
        for key in list(dict.fromkeys([*old, *new])):
            if old.get(key) != new.get(key):
                out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [prefix.rstrip(".") or "the whole file"]


def check_sweep_folder(out_dir: Path | str, study: Study, *, force: bool = False) -> None:
    """Refuse to run a study into a folder that holds other things than this study's runs.

    Refused (PathError) unless ``force``: a folder whose ``sweep.yaml`` holds another study
    definition (other values, keys, model or sweep section: the runs would be mixed or
    overwritten), and a non-empty folder without ``sweep.yaml`` (not a sweep's folder). A
    path that exists as a file is always refused.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise PathError(f"{out}: is a file; valid: a folder for the sweep's runs")
    if force or not out.is_dir():
        return
    advice = "use a new folder (-o) or --force to run this sweep there"
    marker = out / SWEEP_FILE
    if not marker.is_file():
        if any(out.iterdir()):
            raise PathError(
                f"{out}: the folder is not empty and holds no {SWEEP_FILE} (it is not a "
                f"sweep's folder); {advice}"
            )
        return
    try:
        earlier = load_yaml_text(marker.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        earlier = None
    now = load_yaml_text(yaml.safe_dump(study.definition, sort_keys=False))
    if earlier != now:
        keys = _differences(earlier, now)
        shown = ", ".join(keys[:4]) + (f" and {len(keys) - 4} more" if len(keys) > 4 else "")
        raise PathError(
            f"{out}: holds a sweep made with other settings (they differ in {shown}); "
            f"{advice} (runs whose settings are equal are kept, the others run again)"
        )


def resume_command(study: Study, out_dir: Path | str) -> str:
    """The command line that runs the rest of an interrupted study (shell-quoted)."""
    args = ["musclerun", "sweep", str(study.path), "-o", str(out_dir)]
    for assignment in study.sets:
        args += ["--set", assignment]
    return shlex.join(args)


def interruption_line(result: SweepResult, study: Study) -> str:
    """``interrupted: 7 of 25 runs finished; resume with: musclerun sweep FILE -o OUT``."""
    finished = sum(r.status in ("completed", "failed", "unstable") for r in result.runs)
    return (
        f"interrupted: {finished} of {len(result.runs)} runs finished; resume with: "
        f"{resume_command(study, result.out_dir)}"
    )


def run_sweep(
    study: Study,
    out_dir: Path | str,
    *,
    workers: int | None = None,
    dask: str | None = None,
    resume: bool = True,
    progress: ProgressFn | None = None,
    analyze: bool = True,
    force: bool = False,
) -> SweepResult:
    """Run every run of a study, each into ``out_dir/<run_id>/``, and write summary.csv.

    Args:
        study: from :func:`expand_study`.
        out_dir: output folder (created); layout in the module docstring.
        workers: parallel processes (default ``os.cpu_count()``); 1 runs in this process.
            With ``dask="local"`` the number of Dask workers.
        dask: None for the local pool; ``"local"`` for a Dask LocalCluster; or the address of
            a running Dask scheduler (``"tcp://host:8786"``).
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
        MusclerunError: ``workers`` < 1, or the Dask cluster cannot be started or reached.
        PathError: ``out_dir`` is a file, or holds something else than this study (unless
            ``force``).
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if n_workers < 1:
        raise MusclerunError(f"workers must be >= 1, got {workers}")
    check_sweep_folder(out, study, force=force)
    out.mkdir(parents=True, exist_ok=True)
    _write_text_atomic(out / SWEEP_FILE, _sweep_yaml(study))
    total = len(study)
    outcomes: dict[str, RunOutcome] = {}
    tasks: list[dict[str, Any]] = []
    summary = out / SUMMARY_FILE
    executor = "none (all skipped)"
    with _stop_on_signals() as stop:
        try:
            for spec in study.runs:
                if stop.is_set():
                    break
                task = _task(study, spec, out, analyze)
                run_dir = Path(task["run_dir"])
                record = _finished_record(run_dir, task["config_sha256"]) if resume else None
                if record is None:
                    tasks.append(task)
                    continue
                outcome = RunOutcome.from_record(record, run_dir, skipped=True)
                outcomes[spec.run_id] = outcome
                if progress is not None:
                    progress(outcome, len(outcomes), total)
            if tasks and not stop.is_set():
                executor = _run_tasks(tasks, dask, n_workers, stop, out, outcomes, progress, total)
        except KeyboardInterrupt:  # a second signal: stop now
            stop.set()
        finally:
            write_summary(study, outcomes, summary)
        interrupted = stop.is_set()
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
        executor=executor,
        counts={k: v for k, v in counts.items() if v},
        interrupted=interrupted or counts["interrupted"] > 0,
    )


def _run_tasks(
    tasks: list[dict[str, Any]],
    dask: str | None,
    n_workers: int,
    stop: threading.Event,
    out: Path,
    outcomes: dict[str, RunOutcome],
    progress: ProgressFn | None,
    total: int,
) -> str:
    """Run the tasks on the chosen executor, adding to ``outcomes``; returns its name."""
    stream: Iterator[dict[str, Any]]
    if dask is not None:
        executor, stream = f"dask {dask}", _dask(tasks, dask, n_workers, stop)
    elif n_workers == 1 or len(tasks) <= 1:
        executor, stream = "serial", _serial(tasks, stop)
    else:
        n = min(n_workers, len(tasks))
        executor, stream = f"process pool ({n} workers)", _pool(tasks, n, stop)
    try:
        for record in stream:
            outcome = RunOutcome.from_record(record, out / record["run_id"], skipped=False)
            outcomes[outcome.run_id] = outcome
            if progress is not None:
                progress(outcome, len(outcomes), total)
            if outcome.status == "interrupted":
                stop.set()  # a run stopped by a signal stops the sweep
    finally:
        close = getattr(stream, "close", None)
        if close is not None:
            close()
    return executor


# --------------------------------------------------------------------------------------------
# regime maps
# --------------------------------------------------------------------------------------------


def read_summary(path: Path | str) -> list[dict[str, str]]:
    """The rows of a summary.csv (column -> cell text)."""
    path = Path(path)
    if path.is_dir():
        path = path / SUMMARY_FILE
    if not path.is_file():
        what = "no such file" if not path.exists() else "not a file"
        raise PathError(
            f"{path}: {what}; valid: the {SUMMARY_FILE} of a folder written by musclerun sweep"
        )
    try:
        with path.open(newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the sweep summary: {err.strerror}") from None
    except (UnicodeDecodeError, csv.Error) as err:
        raise ConfigError(
            f"{path}: not a sweep summary ({_one_line(err)}); valid: the {SUMMARY_FILE} "
            "written by musclerun sweep"
        ) from None


def _number(text: str, path: Path, column: str) -> float:
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    try:
        return float(text) if text else math.nan
    except ValueError:
        raise ConfigError(
            f"{path}: column '{column}' is not numeric (value {text!r}); "
            "choose a numeric metric or key"
        ) from None


def regime_table(
    summary_csv: Path | str, x_key: str, y_key: str, metric: str
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A metric on the (x, y) grid of a sweep: the mean over seeds (and any other keys).

    Only completed runs with a finite value count; a cell without any is NaN. Boolean
    metrics (``true``/``false``) count as 1/0, so their mean is a fraction.

    Args:
        summary_csv: a summary.csv, or the sweep's output folder.
        x_key, y_key: override columns (``neuron.w_s``); metric: a metric column.

    Returns:
        ``(xs, ys, grid)``: sorted distinct x values (nx,), y values (ny,), and the
        (ny, nx) array of means.

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    coords, values = _metric_points(summary_csv, {"x": x_key, "y": y_key}, metric)
    x, y = coords[:, 0], coords[:, 1]
    xs, ys = np.unique(x[np.isfinite(x)]), np.unique(y[np.isfinite(y)])
    sums = np.zeros((ys.size, xs.size))
    counts = np.zeros((ys.size, xs.size))
    for xv, yv, value in zip(x, y, values, strict=True):
        if np.isfinite(xv) and np.isfinite(yv) and math.isfinite(value):
            i, j = int(np.searchsorted(ys, yv)), int(np.searchsorted(xs, xv))
            sums[i, j] += value
            counts[i, j] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        grid = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return xs.astype(float), ys.astype(float), grid


def _metric_points(
    summary_csv: Path | str, keys: Mapping[str, str], metric: str
) -> tuple[FloatArray, FloatArray]:
    """Each row's values of the columns ``keys`` ({role: column}), shape (rows, len(keys)),
    and its metric, shape (rows,): NaN unless the run completed with a finite value.

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    path = Path(summary_csv)
    if path.is_dir():
        path = path / SUMMARY_FILE
    rows = read_summary(path)
    columns = list(rows[0]) if rows else []
    for what, col in (*keys.items(), ("metric", metric)):
        if col not in columns:
            raise ConfigError(
                f"{path}: no column '{col}' for {what}; columns: {', '.join(columns) or 'none'}"
            )
    coords = np.array(
        [[_number(r[col], path, col) for col in keys.values()] for r in rows], dtype=float
    ).reshape(len(rows), len(keys))
    values = np.array(
        [
            _number(r[metric], path, metric) if r.get("status") == "completed" else math.nan
            for r in rows
        ],
        dtype=float,
    )
    return coords, values


def line_table(
    summary_csv: Path | str, x_key: str, metric: str
) -> tuple[FloatArray, list[FloatArray]]:
    """A metric along one swept key: every completed run's value at each x (the spread
    over seeds and any other keys).

    Returns:
        ``(xs, values)``: sorted distinct x values (nx,), and for each the finite metric
        values of its completed runs (an empty array where none completed).

    Raises:
        ConfigError: a column is missing (the message lists the columns) or not numeric.
    """
    coords, values = _metric_points(summary_csv, {"x": x_key}, metric)
    x = coords[:, 0]
    xs = np.unique(x[np.isfinite(x)]).astype(float)
    per_x = [values[(x == xv) & np.isfinite(values)] for xv in xs]
    return xs, per_x


def hopf_line(base: Experiment, x_key: str, y_key: str) -> Callable[[Any], Any] | None:
    """The Hopf line w_y = 4/a + tau_x/tau_b as y(x) for a map with y = ``neuron.w_y``.

    Constant unless x is ``neuron.a``, ``neuron.tau_x_s`` or ``neuron.tau_b_s``; uses the base
    experiment's default neuron parameters (exact for y_b = 0.5). None for other y keys.
    """
    if y_key != "neuron.w_y":
        return None
    from musclerun.neuron import hopf_line_w_y

    params = {k: getattr(base.neuron, k) for k in ("a", "tau_x_s", "tau_b_s")}
    varying = _HOPF_KEYS.get(x_key)

    def line(x: Any) -> Any:
        p = dict(params)
        if varying is not None:
            p[varying] = np.asarray(x, dtype=float)
        else:
            p["a"] = np.full(np.shape(x), params["a"], dtype=float)
        return hopf_line_w_y(p["a"], p["tau_x_s"], p["tau_b_s"])

    return line


# Figure text of a sweep: names a reader understands without the schema at hand.
_METRIC_NAMES = {
    "r_tri": "R_tri, tripod order (1 = ideal tripod)",
    "r_a": "R_A, order of tripod A",
    "r_b": "R_B, order of tripod B",
    "tcs_mean": "TCS, tripod coordination strength",
}
_UNIT_SUFFIXES = (
    ("_body_lengths_per_s", "body lengths/s"),
    ("_deg_per_s", "deg/s"),
    ("_m_per_s", "m/s"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_hz", "Hz"),
    ("_kg", "kg"),
    ("_m", "m"),
    ("_s", "s"),
    ("_N", "N"),
    ("_J", "J"),
)
# the joint whose range caps an amplitude metric: metric name -> joint name of its member
_CAPPED_BY_JOINT = {
    "joint_amplitude_deg": "{}",
    "lift_amplitude_deg": "{}_lift",
    "swing_amplitude_deg": "{}_swing",
}


def metric_label(metric: str) -> str:
    """A metric column as a reader names it: ``joint_amplitude_deg.hinge`` ->
    ``joint amplitude [deg] of hinge (joint_amplitude_deg.hinge)``, ``r_tri`` -> ``R_tri,
    tripod order (1 = ideal tripod)``."""
    name, _, member = metric.partition(".")
    if name in _METRIC_NAMES:
        text = _METRIC_NAMES[name]
    else:
        for suffix, unit in _UNIT_SUFFIXES:
            if name.endswith(suffix):
                text = f"{name[: -len(suffix)].replace('_', ' ')} [{unit}]"
                break
        else:
            text = name.replace("_", " ")
    if member:
        text += f" of {member}"
    return text if name in _METRIC_NAMES and not member else f"{text} ({metric})"


def _field_description(parts: Sequence[str]) -> str | None:
    """The schema description of the experiment field a dotted key names, or None."""
    import types
    import typing

    from pydantic import BaseModel

    def models_in(annotation: Any) -> list[type[BaseModel]]:
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            return [annotation]
        found: list[type[BaseModel]] = []
        if typing.get_origin(annotation) is not None or isinstance(annotation, types.UnionType):
            for arg in typing.get_args(annotation):
                found += models_in(arg)
        return found

    current: list[type[BaseModel]] = [Experiment]
    description = None
    for part in parts:
        field_info = next((m.model_fields[part] for m in current if part in m.model_fields), None)
        if field_info is None:  # a list index or entry name, or a dict key
            if not current:
                return None
            continue
        description = field_info.description
        current = models_in(field_info.annotation)
    return description


def axis_label(key: str, base: Experiment | None = None) -> str:
    """A swept key as an axis label: the paper's symbol and what it is, from the schema.

    ``neuron.w_s`` -> ``w_s (sensory weight of s_rel)``; ``neuron.tau_b_s`` -> ``tau_b [s]
    (threshold time constant)``; a coupling group's field names the group (by name, also
    when the key gives its index): ``coupling.groups.0.beta`` -> ``beta ipsilateral
    (coupling.groups.0.beta)``. Keys without a description are returned as they are.
    """
    parts = key.split(".")
    if len(parts) == 4 and parts[:2] == ["coupling", "groups"]:
        group = parts[2]
        if group.isdigit() and base is not None and int(group) < len(base.coupling.groups):
            group = base.coupling.groups[int(group)].name
        description = _field_description(parts)
        symbol = description.split(":", 1)[0].strip() if description else parts[3]
        return f"{symbol} {group} ({key})"
    description = _field_description(parts)
    if not description or ":" not in description:
        return key if not description else f"{key} ({description})"
    symbol, text = (v.strip() for v in description.split(":", 1))
    unit = ""
    match = re.search(r"\s*\[([^\]]*)\]\s*$", text)
    if match:
        text = text[: match.start()].strip()
        unit = "" if match.group(1) == "1" else f" [{match.group(1)}]"
    return f"{symbol}{unit} ({text})"


def base_value(base: Experiment, key: str) -> float | None:
    """The base experiment's value of a swept key (a number), or None."""
    if key == "seed":
        return float(base.seed)
    try:
        value = lookup(base.model_dump(mode="json"), key.split("."))
    except (KeyError, TypeError):
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def metric_cap(base: Experiment, metric: str) -> tuple[float, str] | None:
    """The largest value a joint amplitude metric can take and what sets it: half the range
    of its limited joint [deg] (the joint stops there), e.g. ``(45.0, "hinge range -45..45
    deg")``; None for other metrics or unlimited joints."""
    name, _, member = metric.partition(".")
    pattern = _CAPPED_BY_JOINT.get(name)
    if pattern is None or not member:
        return None
    try:
        import mujoco

        from musclerun.body import model_source

        model = model_source(Path(base.model)).compile(base.model)
    except (MusclerunError, OSError, ValueError):
        return None
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, pattern.format(member))
    if j < 0 or not model.jnt_limited[j]:
        return None
    lo, hi = (math.degrees(float(v)) for v in model.jnt_range[j])
    return (hi - lo) / 2.0, f"{pattern.format(member)} range {lo:g}..{hi:g} deg"


def _span_text(values: Sequence[float]) -> str:
    """Integers as ``0-4`` when consecutive, else listed (at most 6)."""
    v = sorted({int(x) for x in values})
    if len(v) > 2 and v == list(range(v[0], v[-1] + 1)):
        return f"{v[0]}-{v[-1]}"
    return ", ".join(str(x) for x in v[:6]) + (", ..." if len(v) > 6 else "")


def sweep_caption(out_dir: Path, base: Experiment | None, axes: Sequence[str]) -> str:
    """What a cell (or point) of a sweep figure averages: seeds, run length, metric window.

    ``axes``: the keys plotted (x, and y for a map).
    """
    rows = read_summary(out_dir / SUMMARY_FILE)
    columns = list(rows[0]) if rows else []
    keys = columns[1 : columns.index("status")] if "status" in columns else []
    parts = []
    if "seed" in keys and "seed" not in axes:
        seeds = sorted({float(r["seed"]) for r in rows if r["seed"]})
        plural = "s" if len(seeds) != 1 else ""
        parts.append(f"mean over {len(seeds)} seed{plural} ({_span_text(seeds)})")
    elif "seed" not in axes and base is not None:
        parts.append(f"one run (seed {base.seed})")
    others = [k for k in keys if k not in axes and k != "seed"]
    if others:
        parts.append(f"also averaged over {', '.join(others)}")
    if base is not None and "duration_s" not in keys:
        parts.append(f"runs of {base.duration_s:g} s")
    done = next((r for r in rows if r.get("status") == "completed"), None)
    if done is not None:
        try:
            metrics = json.loads((out_dir / done["run_id"] / "metrics.json").read_text())
            w0, w1 = metrics["window_s"]
            parts.append(f"metric over {float(w0):g}-{float(w1):g} s of each run")
        except (OSError, ValueError, KeyError, TypeError):
            pass
    return "; ".join(parts)


def _safe_name(text: str) -> str:
    return UNSAFE_ID_CHARS.sub("_", text)


def plot_sweep(
    out_dir: Path | str,
    x_key: str,
    y_key: str | None,
    metric: str,
    *,
    path: Path | str | None = None,
    formats: Sequence[str] = ("png",),
    hopf: bool = True,
) -> list[Path]:
    """Draw the regime map of a finished sweep folder (``musclerun plot-sweep``).

    With ``y_key`` a map: one cell per (x, y), coloured by the metric's mean over seeds, the
    value written in each cell. Without ``y_key`` (a sweep of one key besides the seeds) a
    line: the mean over seeds at each x, the min-max band and every run. Axes are named by
    the paper's symbols (:func:`axis_label`, :func:`metric_label`); the base experiment's
    point (sweep.yaml) is marked where it lies in the plotted range; the caption gives the
    seeds, the run length and the metric window. A joint amplitude is capped by the joint's
    range (:func:`metric_cap`): cells at ``plots.CAP_FRACTION`` of the cap or above are
    hatched, and the colour scale covers the cells below it.

    Args:
        out_dir: the folder run_sweep wrote (summary.csv, sweep.yaml).
        x_key, y_key, metric: columns of summary.csv (see :func:`regime_table`); ``y_key``
            None for a line plot.
        path: figure path without suffix; default ``out_dir/regime_<metric>__<x>__<y>``
            (``__<x>`` alone for a line).
        formats: figure formats (one file each).
        hopf: draw the Hopf line where an axis is ``neuron.w_y`` (see :func:`hopf_line`).

    Returns:
        The written figure files.

    Raises:
        PathError: ``out_dir`` is not a sweep's folder, or ``path`` cannot be written.
        ConfigError: an unknown format, a missing or non-numeric column.
    """
    from musclerun.paths import check_figure_stem, parse_formats

    formats = parse_formats(",".join(formats))
    out = Path(out_dir)
    if not out.is_dir():
        what = "no such folder" if not out.exists() else "not a folder"
        raise PathError(f"{out}: {what}; valid: a folder written by musclerun sweep")
    if path is not None:
        check_figure_stem(path, formats)
    base = expand_base(out / SWEEP_FILE) if (out / SWEEP_FILE).is_file() else None
    suffix = "" if y_key is None else f"__{_safe_name(y_key)}"
    target = (
        Path(path)
        if path is not None
        else out / f"regime_{_safe_name(metric)}__{_safe_name(x_key)}{suffix}"
    )
    cap = metric_cap(base, metric) if base is not None else None
    caption = sweep_caption(out, base, [x_key] if y_key is None else [x_key, y_key])
    # matplotlib lives in musclerun.plots only; imported here, when a figure is asked for
    from musclerun.plots import plot_regime_map, plot_sweep_line

    if y_key is None:
        _check_one_key(out, x_key)
        xs, per_x = line_table(out / SUMMARY_FILE, x_key, metric)
        bx = base_value(base, x_key) if base is not None else None
        hopf_x = None
        if hopf and base is not None and x_key == "neuron.w_y":
            from musclerun.neuron import hopf_line_w_y

            n = base.neuron
            hopf_x = float(hopf_line_w_y(n.a, n.tau_x_s, n.tau_b_s))
        return plot_sweep_line(
            xs,
            per_x,
            axis_label(x_key, base),
            metric_label(metric),
            target,
            marker=_marker(bx, None, xs, None),
            cap=cap,
            caption=caption,
            vline=None if hopf_x is None else (hopf_x, "Hopf line (isolated neuron)"),
            formats=tuple(formats),
        )
    xs, ys, grid = regime_table(out / SUMMARY_FILE, x_key, y_key, metric)
    line = hopf_line(base, x_key, y_key) if hopf and base is not None else None
    extra = None
    if line is not None and x_key == "neuron.w_s":
        isolated = line
        # the muscle follows its target, so s_rel ~ y and w_s acts like extra self-coupling
        extra = ("embodied estimate: w_y + w_s = Hopf line", lambda x: isolated(x) - x)
    marker = None
    if base is not None:
        marker = _marker(base_value(base, x_key), base_value(base, y_key), xs, ys)
    return plot_regime_map(
        xs,
        ys,
        grid,
        axis_label(x_key, base),
        axis_label(y_key, base),
        metric_label(metric),
        target,
        hopf_line=line,
        extra_line=extra,
        formats=tuple(formats),
        cap=cap,
        marker=marker,
        caption=caption,
    )


def _marker(x: float | None, y: float | None, xs: FloatArray, ys: FloatArray | None) -> Any:
    """The base experiment's point as a ``plots.Marker``, if it lies in the plotted range
    (``ys`` None: a line plot); else None."""
    from musclerun.plots import Marker

    def inside(v: float | None, values: FloatArray) -> bool:
        return v is not None and values.size > 0 and values[0] <= v <= values[-1]

    if not inside(x, xs) or (ys is not None and not inside(y, ys)):
        return None
    assert x is not None
    where = f"{x:g}" if ys is None or y is None else f"{x:g}, {y:g}"
    return Marker(x, y, f"base experiment ({where})")


def _check_one_key(out: Path, x_key: str) -> None:
    """A line plot needs a sweep of ``x_key`` alone (besides seeds); else name the others."""
    rows = read_summary(out / SUMMARY_FILE)
    columns = list(rows[0]) if rows else []
    keys = columns[1 : columns.index("status")] if "status" in columns else []
    others = [k for k in keys if k not in (x_key, "seed")]
    if others:
        raise ConfigError(
            f"{out}: the sweep also varies {', '.join(others)}; give --y (one of them) for a "
            "regime map, or plot a sweep of one key"
        )


def expand_base(path: Path | str) -> Experiment:
    """The base experiment of a study file (validated, sweep not expanded)."""
    path = Path(path)
    return build_experiment(read_yaml(path), str(path), path.resolve().parent)
