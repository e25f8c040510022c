"""One run of a sweep: the worker function every executor calls with plain data."""

from __future__ import annotations

import os
import threading
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from musclerun.config import (
    Experiment,
    dump_yaml,
)
from musclerun.errors import (
    ConfigError,
    MusclerunError,
    SimulationUnstable,
    one_line,
)
from musclerun.runfolder import (
    CONFIG_FILE,
    LOG_FILE,
    RUN_FILE,
    jsonable,
    new_record,
    write_record,
    write_text_atomic,
)

if TYPE_CHECKING:
    from musclerun.record import Log

# --------------------------------------------------------------------------------------------
# one run (the worker function)
# --------------------------------------------------------------------------------------------


def config_yaml(exp: Experiment, header: str = "") -> str:
    """An experiment as a complete YAML file (every default explicit, no sweep, no search)."""
    data = exp.model_dump(mode="json", exclude={"sweep", "optimize"})
    return header + dump_yaml(data)


def analyze_run(log: Log | Path, run_dir: Path) -> dict[str, Any]:
    """A run's metrics (musclerun.analysis, no figures, warnings silenced); also writes its
    ``run_dir/metrics.json``.

    Args:
        log: the run's log file, or the finished log in memory
            (:meth:`~musclerun.record.LogWriter.kept_log`: the logged values bit for bit,
            so the same metrics without reading the file back).
        run_dir: the run's folder.
    """
    from musclerun.analysis import analyze, analyze_log

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if isinstance(log, Path):
            return dict(analyze_log(log, run_dir, figures=False).metrics)
        return dict(analyze(log, run_dir, figures=False).metrics)


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one point of a sweep: simulate, analyse, write config.yaml and run.json.

    The worker function of every executor (top level and picklable; plain data in and out).

    Args:
        task: ``run_id``, ``overrides`` (dict), ``experiment`` (``Experiment.model_dump(
            mode="json")``), ``source`` (how errors name the run), ``study`` (the study
            file, for config.yaml's header), ``run_dir`` (str),
            ``analyze`` (bool), ``config_sha256``; optional ``keep_log`` (default True:
            False removes the log once it is analysed, and run.json's ``log`` is null) and
            ``attractoring`` (default False: True fails a run, before it simulates, when a
            neuron is on or above the Hopf line).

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
    record = new_record(task)
    t0 = time.perf_counter()
    syncing: _Sync | None = None
    log: Log | None = None  # the finished log in memory, for the analysis
    try:
        exp = Experiment.model_validate(task["experiment"])
        header = f"# run {task['run_id']} of the study {task['study']}\n"
        write_text_atomic(run_dir / CONFIG_FILE, config_yaml(exp, header))
        run = resolve(exp, task["source"])
        if task.get("attractoring"):
            _require_attractoring(run)
        run.run_id = task["run_id"]
        run.overrides = dict(task["overrides"])
        drop_log = not task.get("keep_log", True) and task["analyze"]  # once analysed
        try:
            # the log is synced below (in a thread, overlapping the analysis), or removed;
            # a log to be removed is not compressed (that would only cost time twice); the
            # analysis reads the log's streams as kept in memory, not the file
            result = simulate(
                run,
                log_path,
                log_enabled=True,
                sync_log=False,
                log_compression="none" if drop_log else None,
                keep_log=bool(task["analyze"]),
            )
            log = result.log
            record["status"], record["error"] = result.status, result.message
            record["simulation"] = {
                "steps": result.steps,
                "sim_time_s": result.sim_time_s,
                "wall_time_s": result.wall_time_s,
                "log_bytes": result.log_bytes,
            }
        except SimulationUnstable as err:
            record["status"], record["error"] = "unstable", str(err)
        if not (drop_log and record["status"] == "completed"):
            syncing = _Sync(log_path)  # the log stays: its disk wait overlaps the analysis
        if record["status"] == "completed" and task["analyze"]:
            try:
                record["metrics"] = analyze_run(log if log is not None else log_path, run_dir)
            except Exception as err:  # noqa: BLE001 - any analysis failure fails this run only
                record["status"] = "failed"
                record["error"] = f"analysis failed: {one_line(err)}"
            if record["status"] == "completed" and drop_log:
                log_path.unlink(missing_ok=True)
                record["log"] = None
    except MusclerunError as err:
        record["status"], record["error"] = "failed", one_line(err)
    except Exception as err:  # noqa: BLE001 - one failing run must not stop the sweep
        record["status"], record["error"] = "failed", f"{type(err).__name__}: {one_line(err)}"
    if record["log"] is not None:  # on disk before run.json says how the run ended
        sync_error = (syncing or _Sync(log_path)).wait()
        if sync_error is not None:
            record["status"], record["error"] = "failed", f"cannot sync {log_path}: {sync_error}"
    record["wall_time_s"] = time.perf_counter() - t0
    record = jsonable(record)
    write_record(run_dir, record)
    return record


class _Sync:
    """fsync of a finished file in a thread: the disk wait overlaps the caller's work.

    A missing file (the run failed before its log was opened) needs no sync."""

    def __init__(self, path: Path) -> None:
        self._path = path
        self._error: str | None = None
        self._thread = threading.Thread(target=self._sync, name="musclerun-sync", daemon=True)
        self._thread.start()

    def _sync(self) -> None:
        try:
            fd = os.open(self._path, os.O_RDONLY)
        except FileNotFoundError:
            return
        except OSError as err:
            self._error = one_line(err)
            return
        try:
            os.fsync(fd)
        except OSError as err:
            self._error = one_line(err)
        finally:
            os.close(fd)

    def wait(self) -> str | None:
        """Waits for the sync; the error text, or None when the file is on disk."""
        self._thread.join()
        return self._error


def _require_attractoring(run: Any) -> None:
    """ConfigError naming the first neuron on or above the Hopf line (a self-oscillator)."""
    from musclerun.neuron import hopf_line_w_y, hopf_margin

    margin = hopf_margin(run.neuron)
    bad = np.flatnonzero(margin <= 0)
    if bad.size:
        i = int(bad[0])
        p = run.neuron
        line = hopf_line_w_y(float(p.a[i]), float(p.tau_x_s[i]), float(p.tau_b_s[i]))
        raise ConfigError(
            f"{run.source}: neuron {run.body.muscle_names[i]} is not attractoring: w_y = "
            f"{float(p.w_y[i]):.6g} is on or above its Hopf line 4/a + tau_x/tau_b = "
            f"{line:.6g} ({bad.size} of {margin.size} neurons)"
        )
