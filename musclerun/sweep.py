"""Sweeps: one experiment file -> many runs, run in parallel, summarised in one table.

Expansion is eager (as Hydra's basic sweeper does): :func:`expand_study` reads the file,
applies ``--set`` overrides, and expands its ``sweep:`` section into the Cartesian product

    grid (product over its keys) x zip rows x random points x seeds

in that order (the last key of the grid varies fastest). Every point is built into its own
:class:`~musclerun.config.Experiment` (without the ``sweep`` key) and resolved against the
model once, so that a bad value (a negative time constant, coupling weights that are no longer
a convex combination, an unknown muscle) is a :class:`~musclerun.errors.ConfigError` naming
the file, the run id and the field *before any run starts*.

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
disk and not listed in summary.csv.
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
import signal
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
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
    check_key_path,
    read_with_sets,
    read_yaml,
)
from musclerun.errors import ConfigError, ModelError, MusclerunError, SimulationUnstable

__all__ = [
    "RunOutcome",
    "RunSpec",
    "Study",
    "SweepResult",
    "expand_study",
    "format_run_id",
    "plot_sweep",
    "read_summary",
    "regime_table",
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
SIGNIFICANT_DIGITS = 12
MAX_RUN_ID_CHARS = 200
# Metrics left out of summary.csv: they repeat other columns or name the output folder.
SUMMARY_SKIP = frozenset({"log", "experiment", "run_status"})
# Fields of an experiment that cannot make expand.resolve fail (used to resolve each distinct
# model-dependent configuration once, not once per seed).
_RESOLVE_IRRELEVANT = ("name", "description", "duration_s", "seed", "initial_state", "log")
_UNSAFE_ID_CHARS = re.compile(r"[^A-Za-z0-9._=,+\-]")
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


def format_value(value: Any) -> str:
    """A value as written in run ids and summary.csv override columns (compact, stable)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.{SIGNIFICANT_DIGITS}g}"
    if isinstance(value, int | str):
        return str(value)
    return json.dumps(value, separators=(",", ":"), sort_keys=True)


def format_run_id(overrides: Mapping[str, Any]) -> str:
    """The run id of a point: ``key=value`` pairs in the given key order, filesystem-safe.

    ``{"coupling.alpha": 0.2, "seed": 3}`` -> ``coupling.alpha=0.2,seed=3``; no overrides ->
    ``base``. Ids longer than 200 characters are cut and end in a hash of the full text.
    """
    if not overrides:
        return "base"
    text = ",".join(f"{k}={format_value(v)}" for k, v in overrides.items())
    safe = _UNSAFE_ID_CHARS.sub("_", text)
    if len(safe) > MAX_RUN_ID_CHARS:
        digest = hashlib.sha1(text.encode()).hexdigest()[:10]
        safe = f"{safe[: MAX_RUN_ID_CHARS - 11]}-{digest}"
    return safe


def _check_sweep_key(source: str, section: str, key: str) -> None:
    parts = key.split(".")
    label = f"{source}: sweep.{section}.{key}"
    if parts[0] == "sweep":
        raise ConfigError(f"{label}: a sweep cannot change the 'sweep' section itself")
    check_key_path(Experiment, parts, label)


def _axes(sweep: SweepConfig, source: str) -> tuple[list[str], list[list[dict[str, Any]]]]:
    """The override keys and the factors of the product (each a list of partial points)."""
    keys: list[str] = []
    axes: list[list[dict[str, Any]]] = []
    for key, spec in sweep.grid.items():
        _check_sweep_key(source, "grid", key)
        values = _values(spec)
        if not values:
            raise ConfigError(f"{source}: sweep.grid.{key}: needs at least one value")
        keys.append(key)
        axes.append([{key: v} for v in values])
    if sweep.zip:
        columns = {}
        for key, spec in sweep.zip.items():
            _check_sweep_key(source, "zip", key)
            columns[key] = _values(spec)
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
            _check_sweep_key(source, "random.ranges", key)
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
        try:
            apply_set(data, key.split("."), copy.deepcopy(value))
        except (IndexError, KeyError, TypeError, ValueError) as err:
            raise ConfigError(f"{source}: {key}: cannot set {value!r} here ({err})") from None
    return build_experiment(data, source, base_dir)


def _canonical(exp: Experiment, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The overrides as the validated experiment holds them (YAML's '1.0e13' -> 1e13)."""
    dump: Any = exp.model_dump(mode="json")
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        node = dump
        try:
            for part in key.split("."):
                node = node[int(part)] if isinstance(node, list) else node[part]
        except (KeyError, IndexError, ValueError, TypeError):
            node = value
        out[key] = node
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
    keys, axes = _axes(sweep, source)

    base_data = {k: v for k, v in data.items() if k != "sweep"}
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
    """

    out_dir: Path
    summary_csv: Path
    runs: list[RunOutcome]
    skipped: int
    wall_time_s: float
    executor: str = ""
    counts: dict[str, int] = field(default_factory=dict)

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


def _serial(tasks: Sequence[dict[str, Any]]) -> Iterator[dict[str, Any]]:
    for task in tasks:
        yield run_task(task)


def _pool(tasks: Sequence[dict[str, Any]], workers: int) -> Iterator[dict[str, Any]]:
    """Runs on a local process pool; results in completion order."""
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
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: futures[f]["run_id"]):
                try:
                    yield fut.result()
                except Exception as err:  # noqa: BLE001 - a dead worker fails its run only
                    yield _failed_record(futures[fut], err)
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def _dask(tasks: Sequence[dict[str, Any]], address: str, workers: int) -> Iterator[dict[str, Any]]:
    """Runs on a Dask cluster: ``"local"`` starts a LocalCluster, else an address to join."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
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
            f"--dask {address}: cannot start or reach the cluster: {err}"
        ) from None
    try:
        futures = {client.submit(run_task, task, pure=False): task for task in tasks}
        try:
            for fut in as_completed(list(futures)):
                try:
                    yield fut.result()
                except Exception as err:  # noqa: BLE001 - a killed worker fails its run only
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


def run_sweep(
    study: Study,
    out_dir: Path | str,
    *,
    workers: int | None = None,
    dask: str | None = None,
    resume: bool = True,
    progress: ProgressFn | None = None,
    analyze: bool = True,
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

    Returns:
        A :class:`SweepResult`. A failing run does not raise: its status and error are in
        the result, its run.json and summary.csv. A run interrupted by SIGINT/SIGTERM stops
        the sweep (runs not started are ``pending``); summary.csv is written in every case.

    Raises:
        MusclerunError: ``workers`` < 1, or the Dask cluster cannot be started or reached.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if n_workers < 1:
        raise MusclerunError(f"workers must be >= 1, got {workers}")
    out.mkdir(parents=True, exist_ok=True)
    _write_text_atomic(out / SWEEP_FILE, _sweep_yaml(study))
    total = len(study)
    outcomes: dict[str, RunOutcome] = {}
    tasks: list[dict[str, Any]] = []
    for spec in study.runs:
        task = _task(study, spec, out, analyze)
        record = _finished_record(Path(task["run_dir"]), task["config_sha256"]) if resume else None
        if record is None:
            tasks.append(task)
            continue
        outcome = RunOutcome.from_record(record, Path(task["run_dir"]), skipped=True)
        outcomes[spec.run_id] = outcome
        if progress is not None:
            progress(outcome, len(outcomes), total)
    skipped = len(outcomes)

    if dask is not None:
        executor, stream = f"dask {dask}", _dask(tasks, dask, n_workers)
    elif n_workers == 1 or len(tasks) <= 1:
        executor, stream = "serial", _serial(tasks)
    else:
        n = min(n_workers, len(tasks))
        executor, stream = f"process pool ({n} workers)", _pool(tasks, n)
    summary = out / SUMMARY_FILE
    try:
        if tasks:
            for record in stream:
                outcome = RunOutcome.from_record(record, out / record["run_id"], skipped=False)
                outcomes[outcome.run_id] = outcome
                if progress is not None:
                    progress(outcome, len(outcomes), total)
                if outcome.status == "interrupted":
                    break
    finally:
        close = getattr(stream, "close", None)
        if close is not None:
            close()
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
        skipped=skipped,
        wall_time_s=time.perf_counter() - t0,
        executor=executor if tasks else "none (all skipped)",
        counts={k: v for k, v in counts.items() if v},
    )


# --------------------------------------------------------------------------------------------
# regime maps
# --------------------------------------------------------------------------------------------


def read_summary(path: Path | str) -> list[dict[str, str]]:
    """The rows of a summary.csv (column -> cell text)."""
    path = Path(path)
    if path.is_dir():
        path = path / SUMMARY_FILE
    try:
        with path.open(newline="") as f:
            return list(csv.DictReader(f))
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the sweep summary: {err.strerror}") from None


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
    path = Path(summary_csv)
    if path.is_dir():
        path = path / SUMMARY_FILE
    rows = read_summary(path)
    columns = list(rows[0]) if rows else []
    for what, col in (("x", x_key), ("y", y_key), ("metric", metric)):
        if col not in columns:
            raise ConfigError(
                f"{path}: no column '{col}' for {what}; columns: {', '.join(columns) or 'none'}"
            )
    x = np.array([_number(r[x_key], path, x_key) for r in rows])
    y = np.array([_number(r[y_key], path, y_key) for r in rows])
    xs, ys = np.unique(x[np.isfinite(x)]), np.unique(y[np.isfinite(y)])
    sums = np.zeros((ys.size, xs.size))
    counts = np.zeros((ys.size, xs.size))
    for row, xv, yv in zip(rows, x, y, strict=True):
        if row.get("status") != "completed" or not (np.isfinite(xv) and np.isfinite(yv)):
            continue
        value = _number(row[metric], path, metric)
        if math.isfinite(value):
            i, j = int(np.searchsorted(ys, yv)), int(np.searchsorted(xs, xv))
            sums[i, j] += value
            counts[i, j] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        grid = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return xs.astype(float), ys.astype(float), grid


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


def _safe_name(text: str) -> str:
    return _UNSAFE_ID_CHARS.sub("_", text)


def plot_sweep(
    out_dir: Path | str,
    x_key: str,
    y_key: str,
    metric: str,
    *,
    path: Path | str | None = None,
    formats: Sequence[str] = ("png",),
    hopf: bool = True,
) -> list[Path]:
    """Draw the regime map of a finished sweep folder (``musclerun plot-sweep``).

    Args:
        out_dir: the folder run_sweep wrote (summary.csv, sweep.yaml).
        x_key, y_key, metric: columns of summary.csv (see :func:`regime_table`).
        path: figure path without suffix; default ``out_dir/regime_<metric>__<x>__<y>``.
        formats: figure formats (one file each).
        hopf: draw the Hopf line when y is ``neuron.w_y`` (see :func:`hopf_line`).

    Returns:
        The written figure files.
    """
    out = Path(out_dir)
    xs, ys, grid = regime_table(out / SUMMARY_FILE, x_key, y_key, metric)
    line = None
    if hopf and (out / SWEEP_FILE).is_file():
        line = hopf_line(expand_base(out / SWEEP_FILE), x_key, y_key)
    target = (
        Path(path)
        if path is not None
        else out / f"regime_{_safe_name(metric)}__{_safe_name(x_key)}__{_safe_name(y_key)}"
    )
    # matplotlib lives in musclerun.plots only; imported here, when a figure is asked for
    from musclerun.plots import plot_regime_map

    extra = None
    if line is not None and x_key == "neuron.w_s":
        isolated = line
        # the muscle follows its target, so s_rel ~ y and w_s acts like extra self-coupling
        extra = ("embodied estimate: w_y + w_s = Hopf line", lambda x: isolated(x) - x)
    return plot_regime_map(
        xs,
        ys,
        grid,
        x_key,
        y_key,
        metric,
        target,
        hopf_line=line,
        extra_line=extra,
        formats=tuple(formats),
    )


def expand_base(path: Path | str) -> Experiment:
    """The base experiment of a study file (validated, sweep not expanded)."""
    path = Path(path)
    return build_experiment(read_yaml(path), str(path), path.resolve().parent)
