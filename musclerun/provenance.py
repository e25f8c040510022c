"""What a log carries to rebuild its run, and rebuilding a run from it (``musclerun rerun``).

Every log holds:

- the metadata record ``musclerun.experiment``: ``json`` (the effective experiment: every
  override applied, every default explicit), ``source`` (the file or sweep point it came
  from), ``run_id``, ``overrides`` (JSON: dotted key -> value, ``--set``, ``--seed``,
  ``--duration`` and sweep axes alike), ``seed`` and ``model_source`` (the model file the
  run read);
- the attachment ``model.xml``: the MJCF text the run compiled, byte for byte (the run
  compiles its model from this text, never from anything else, so a rebuild simulates
  exactly what the original run simulated);
- an attachment ``assets/<file>`` for every file the model references (meshes, textures,
  heightfields, skins), under the name ``model.xml`` uses for it;
- the attachment ``experiment.yaml``: the effective experiment as a YAML file whose
  ``model:`` is ``model.xml``; saved beside the extracted ``model.xml`` it is a runnable
  experiment file;
- the attachment ``source.yaml``: the experiment file as written, when the run came from one.

:func:`rebuild` reads these back and resolves the same run (optionally with new overrides),
in any working directory, whether or not the original files still exist.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from musclerun.body import Body
from musclerun.config import (
    BodyConfig,
    Experiment,
    apply_sets,
    build_experiment,
    dump_yaml,
    parse_set,
)
from musclerun.errors import ConfigError, LogFormatError
from musclerun.expand import ResolvedRun, resolve
from musclerun.model_file import ModelSource
from musclerun.runid import format_run_id

EXPERIMENT_RECORD = "musclerun.experiment"
MODEL_ATTACHMENT = "model.xml"
EXPERIMENT_ATTACHMENT = "experiment.yaml"
SOURCE_ATTACHMENT = "source.yaml"
ASSET_PREFIX = "assets/"  # + the file name as model.xml writes it (meshes, textures, ...)


def overrides_of(
    sets: Sequence[str] | None, *, seed: int | None = None, duration_s: float | None = None
) -> dict[str, Any]:
    """The overrides of a command line as dotted key -> value (YAML-parsed, in order)."""
    out: dict[str, Any] = {}
    for assignment in sets or []:
        parts, value = parse_set(assignment)
        out[".".join(parts)] = value
    if seed is not None:
        out["seed"] = seed
    if duration_s is not None:
        out["duration_s"] = duration_s
    return out


def load_run(
    path: Path | str,
    sets: Sequence[str] | None = None,
    *,
    seed: int | None = None,
    duration_s: float | None = None,
) -> ResolvedRun:
    """Resolve one experiment file with command-line overrides, recorded for its log.

    ``run.overrides`` holds the ``--set`` keys, ``seed`` and ``duration_s`` that were given;
    ``run.run_id`` is built from them as a sweep's run ids are (``base`` without any).
    A file with a ``sweep:`` section is refused: it expands into many runs.
    """
    from musclerun.config import load_experiment

    path = Path(path)
    exp = load_experiment(path, list(sets or []), seed=seed, duration_s=duration_s)
    if exp.sweep is not None:
        raise ConfigError(
            f"{path}: sweep: this file expands into many runs; run it with "
            f"'musclerun sweep {path}', or remove the sweep section"
        )
    if exp.optimize is not None:
        raise ConfigError(
            f"{path}: optimize: this file defines a search; run it with "
            f"'musclerun optimize {path}', or remove the optimize section"
        )
    run = resolve(exp, path)
    run.overrides = overrides_of(sets, seed=seed, duration_s=duration_s)
    run.run_id = format_run_id(run.overrides)
    return run


def effective_yaml(exp: Experiment, header: str = "") -> str:
    """The experiment as a complete YAML file beside its ``model.xml`` (no sweep section)."""
    data: dict[str, Any] = exp.model_dump(mode="json", exclude={"sweep"})
    data["model"] = MODEL_ATTACHMENT
    return header + dump_yaml(data, allow_unicode=True)


def experiment_record(run: ResolvedRun) -> dict[str, str]:
    """The ``musclerun.experiment`` metadata record of a run (string values)."""
    exp = run.experiment
    return {
        "json": exp.model_dump_json(),
        "source": run.source,
        "run_id": run.run_id,
        "overrides": json.dumps(run.overrides),
        "seed": str(exp.seed),
        "model_source": str(exp.model),
    }


def attachments(run: ResolvedRun) -> list[tuple[str, bytes, str]]:
    """(name, data, media type) of every attachment that lets the run be rebuilt."""
    overrides = ", ".join(f"{k}={v}" for k, v in run.overrides.items()) or "none"
    header = (
        f"# effective experiment of run '{run.run_id}' (from {run.source}; overrides: "
        f"{overrides})\n# model: the model.xml attached to the same log\n"
    )
    out = [
        (MODEL_ATTACHMENT, run.model.xml.encode("utf-8"), "application/xml"),
        (
            EXPERIMENT_ATTACHMENT,
            effective_yaml(run.experiment, header).encode(),
            "application/yaml",
        ),
    ]
    out += [
        (f"{ASSET_PREFIX}{name}", data, "application/octet-stream")
        for name, data in sorted(run.model.assets.items())
    ]
    src = Path(run.source)
    if src.suffix.lower() in (".yaml", ".yml") and src.is_file():
        out.append((SOURCE_ATTACHMENT, src.read_bytes(), "application/yaml"))
    return out


@dataclass(frozen=True)
class Recipe:
    """What a log says about the run that wrote it."""

    log_path: Path
    experiment: dict[str, Any]  # the effective experiment (JSON form)
    model: ModelSource
    overrides: dict[str, Any]
    run_id: str
    source: str


def assets_of(attached: Mapping[str, bytes]) -> dict[str, bytes]:
    """The model's asset files among a log's attachments (file name -> bytes)."""
    return {
        name.removeprefix(ASSET_PREFIX): data
        for name, data in attached.items()
        if name.startswith(ASSET_PREFIX)
    }


def model_of(attached: Mapping[str, bytes], label: Path | str) -> ModelSource:
    """The model a log carries (``model.xml`` and its assets); LogFormatError without it."""
    xml = attached.get(MODEL_ATTACHMENT)
    if xml is None:
        raise LogFormatError(f"{label}: no '{MODEL_ATTACHMENT}' attachment: not a musclerun log")
    try:
        return ModelSource(xml.decode("utf-8"), assets_of(attached))
    except UnicodeDecodeError as err:
        raise LogFormatError(f"{label}: '{MODEL_ATTACHMENT}' is not UTF-8 text ({err})") from None


def body_of(
    log_path: Path | str, metadata: Mapping[str, Mapping[str, str]], attached: Mapping[str, bytes]
) -> Body:
    """The body a log's run simulated: its ``model.xml`` (and assets) mapped by the logged
    experiment's ``body:`` section (the model's conventions for a log without one)."""
    label = Path(f"{log_path}: {MODEL_ATTACHMENT}")
    source = model_of(attached, log_path)
    section: Any = None
    record = metadata.get(EXPERIMENT_RECORD) or {}
    if "json" in record:
        try:
            section = json.loads(record["json"]).get("body")
        except json.JSONDecodeError as err:
            raise LogFormatError(
                f"{log_path}: damaged '{EXPERIMENT_RECORD}' record ({err})"
            ) from None
    config = BodyConfig.model_validate(section) if section else None
    return Body(label, source, config)


def read_recipe(log_path: Path | str) -> Recipe:
    """The recipe of a log; LogFormatError names the log and what it lacks."""
    import warnings

    from musclerun.record import read_log

    path = Path(log_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an unfinished log still carries its recipe
        log = read_log(path, topics=[])
    record = log.metadata.get(EXPERIMENT_RECORD)
    if not record or "json" not in record:
        raise LogFormatError(f"{path}: no '{EXPERIMENT_RECORD}' record: not a musclerun log")
    model = model_of(log.attachments, path)
    try:
        experiment = json.loads(record["json"])
        overrides = json.loads(record.get("overrides", "{}") or "{}")
    except json.JSONDecodeError as err:
        raise LogFormatError(f"{path}: damaged '{EXPERIMENT_RECORD}' record ({err})") from None
    return Recipe(
        log_path=path,
        experiment=experiment,
        model=model,
        overrides=dict(overrides),
        run_id=record.get("run_id", "base"),
        source=record.get("source", str(path)),
    )


def rebuild(
    recipe: Recipe,
    sets: Sequence[str] | None = None,
    *,
    seed: int | None = None,
    duration_s: float | None = None,
) -> ResolvedRun:
    """Resolve the run a log describes, with optional new overrides on top of its own.

    The model is compiled from the log's ``model.xml``; the model file the run once read is
    not opened. Errors name the log and the field (``--set`` keys are checked like
    ``simulate``'s).
    """
    label = str(recipe.log_path)
    data = copy.deepcopy(recipe.experiment)
    data.pop("sweep", None)
    apply_sets(data, sets, label)
    new = overrides_of(sets, seed=seed, duration_s=duration_s)
    if seed is not None:
        data["seed"] = seed
    if duration_s is not None:
        data["duration_s"] = duration_s
    exp = build_experiment(data, label, Path.cwd())
    run = resolve(exp, label, model=recipe.model)
    run.overrides = {**recipe.overrides, **new}
    run.run_id = format_run_id(run.overrides)
    return run


def default_rerun_path(log_path: Path) -> Path:
    """``<log>.rerun.mcap`` beside the original log."""
    return log_path.with_name(f"{log_path.stem}.rerun.mcap")


def check_rerun_output(log_path: Path, output: Path) -> None:
    """Refuse to write the rerun over the log it is rebuilt from."""
    if output.exists() and output.resolve() == log_path.resolve():
        raise ConfigError(
            f"{output}: -o names the log being rerun; choose another file (default "
            f"{default_rerun_path(log_path).name})"
        )
