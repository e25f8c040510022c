"""The run folder: what a batch of runs (a sweep, a search) writes and reads back to resume.

A batch writes into one output folder: a settings file naming what the batch is
(``sweep.yaml``, ``search.yaml``), and one folder per run holding ``config.yaml``, the log
``log.mcap`` and the run's record ``run.json``. This module is what they have in common:

- :func:`write_text_atomic` and :func:`write_json_atomic`: a reader sees the old file or the
  new one, never a part (the text goes to a hidden file beside it, then replaces it);
- :func:`config_sha256`: the hash of what determines a run's outputs (the experiment, the
  model file's bytes, whether it is analysed and other task options);
- :func:`new_record`, :func:`failed_record`, :func:`write_record`, :func:`read_record`:
  ``run.json``, written last, saying how the run ended;
- :func:`finished_record`: the record of a run that needs no second run (resume);
- :func:`read_folder`, :func:`settings_differences`: what an output folder holds before a
  batch runs into it, and where its settings file differs from the batch's;
- :func:`read_json_lines`: a file of one JSON object a line, appended as a batch goes on.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from musclerun.errors import MusclerunError, PathError, one_line

CONFIG_FILE = "config.yaml"
RUN_FILE = "run.json"
LOG_FILE = "log.mcap"


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader never sees a part of it.

    The text is written to ``.<name>.<pid>.tmp`` in the same folder, which then replaces
    ``path`` (``os.replace``). A failing or interrupted write leaves ``path`` as it was and
    removes the hidden file.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def jsonable(value: Any) -> Any:
    """Plain JSON: non-finite floats -> None, tuples -> lists, numpy scalars -> Python."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json_atomic(path: Path, data: Any) -> None:
    """Write ``data`` as indented JSON (:func:`jsonable` first, so it is plain JSON) and a
    newline, atomically (:func:`write_text_atomic`)."""
    write_text_atomic(path, json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")


# --------------------------------------------------------------------------------------------
# one run's record
# --------------------------------------------------------------------------------------------


def config_sha256(experiment_json: Mapping[str, Any], analyze: bool, extra: str = "") -> str:
    """Hash (hex SHA-256) of what determines a run's outputs.

    Args:
        experiment_json: the run's experiment (``Experiment.model_dump(mode="json")``); its
            ``model`` names the model file, whose bytes are hashed too (a missing file
            hashes as such).
        analyze: whether the run is analysed.
        extra: other task options that change the outputs (``"keep_log=False,..."``).
    """
    h = hashlib.sha256()
    h.update(extra.encode())
    h.update(json.dumps(experiment_json, sort_keys=True).encode())
    model = Path(str(experiment_json["model"]))
    try:
        h.update(model.read_bytes())
    except OSError:
        h.update(b"<missing model>")
    h.update(b"analyze" if analyze else b"no-analysis")
    return h.hexdigest()


def new_record(task: Mapping[str, Any]) -> dict[str, Any]:
    """The run.json record a run starts from: ``failed`` with no error, no simulation and no
    metrics, until the run says otherwise.

    Args:
        task: holds ``run_id``, ``overrides`` and ``config_sha256``.

    Returns:
        ``run_id``, ``overrides``, ``status``, ``error``, ``wall_time_s`` [s],
        ``simulation``, ``metrics``, ``config_sha256``, ``log`` (the log's file name, or
        None once removed), in that order.
    """
    return {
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


def write_record(run_dir: Path, record: Mapping[str, Any]) -> None:
    """Write ``run_dir/run.json`` (atomically; the run's last file)."""
    write_json_atomic(run_dir / RUN_FILE, record)


def failed_record(task: Mapping[str, Any], err: BaseException) -> dict[str, Any]:
    """The record of a run whose worker died (``worker failed: <type>: <message>``),
    written to the task's ``run_dir/run.json`` by the process that ran the batch."""
    record = new_record(task)
    record["error"] = f"worker failed: {type(err).__name__}: {one_line(err)}"
    run_dir = Path(task["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    write_record(run_dir, record)
    return record


def read_record(run_dir: Path) -> dict[str, Any] | None:
    """``run_dir/run.json`` as written by :func:`write_record`; None when it is missing,
    unreadable or not a JSON object."""
    try:
        record = json.loads((run_dir / RUN_FILE).read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def finished_record(run_dir: Path, sha256: str) -> dict[str, Any] | None:
    """The record of a run that need not run again: completed, for the configuration of
    hash ``sha256`` (:func:`config_sha256`), with a log that reads back complete (or no
    log, removed once analysed). None otherwise."""
    from musclerun.record import log_summary

    record = read_record(run_dir)
    if record is None or record.get("status") != "completed":
        return None
    if record.get("config_sha256") != sha256:
        return None
    if record.get("log", LOG_FILE) is None:  # removed once analysed (keep_log False)
        return record
    try:
        complete = bool(log_summary(run_dir / LOG_FILE)["complete"])
    except (MusclerunError, OSError, ValueError):
        return None
    return record if complete else None


# --------------------------------------------------------------------------------------------
# the output folder
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FolderContents:
    """What an output folder holds before a batch runs into it.

    Attributes:
        path: the folder.
        is_file: the path is a file (no batch can run there).
        empty: the folder does not exist or holds nothing.
        has_settings: it holds the settings file.
        settings: the settings file's text; None without one, or when it does not read.
    """

    path: Path
    is_file: bool
    empty: bool
    has_settings: bool
    settings: str | None


def read_folder(out: Path, settings_file: str) -> FolderContents:
    """What ``out`` holds, and the text of its settings file ``out/settings_file``."""
    if out.exists() and not out.is_dir():
        return FolderContents(out, True, False, False, None)
    if not out.is_dir() or not any(out.iterdir()):
        return FolderContents(out, False, True, False, None)
    marker = out / settings_file
    if not marker.is_file():
        return FolderContents(out, False, False, False, None)
    try:
        text: str | None = marker.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        text = None
    return FolderContents(out, False, False, True, text)


def settings_differences(saved: str | None, settings: str) -> list[str]:
    """Dotted keys whose values differ between two settings files (YAML text), read as
    data (comments, key order and layout do not count); ``["the whole file"]`` when
    ``saved`` is None or is not YAML. Empty when they hold the same settings."""
    from musclerun.config import load_yaml_text

    try:
        earlier = load_yaml_text(saved) if saved is not None else None
    except yaml.YAMLError:
        earlier = None
    now = load_yaml_text(settings)
    return _differences(earlier, now) if earlier != now else []


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested mappings."""
    if isinstance(old, dict) and isinstance(new, dict):
        out: list[str] = []
        for key in list(dict.fromkeys([*old, *new])):
            if old.get(key) != new.get(key):
                out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [prefix.rstrip(".") or "the whole file"]


def read_json_lines(path: Path, item: str = "line") -> list[Any]:
    """The JSON values of a file of one a line (blank lines skipped); [] without the file.

    Raises:
        PathError: a line does not parse (``FILE:N: damaged line; ...``: deleting it and
            the lines after it resumes from the ``item`` before).
    """
    if not path.is_file():
        return []
    rows = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            raise PathError(
                f"{path}:{n}: damaged line; delete the line (and those after it) "
                f"to resume from the {item} before"
            ) from None
    return rows


def append_json_line(path: Path, value: Any) -> None:
    """Append ``value`` as one line of JSON (no NaN or infinity) to ``path``."""
    with path.open("a") as f:
        f.write(json.dumps(value, allow_nan=False) + "\n")
