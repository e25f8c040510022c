"""The bundled example models and experiments, copied into a folder of the user's.

An installed package carries them as package data, ``musclerun/_bundled/models`` and
``musclerun/_bundled/experiments`` (the build copies them there from the repository's
``models/`` and ``experiments/``); a source checkout or an editable install reads the
repository's two folders. The experiments name their model relative to the experiment
file (``model: ../models/hexapod.xml``), so a copy keeps the two folders side by side:
``DIR/models`` and ``DIR/experiments``.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

from musclerun.errors import MusclerunError, PathError
from musclerun.paths import check_output_dir

# folder -> the files of the repository's folder that are bundled (setup.py's BUNDLED)
SOURCE_PATTERNS: dict[str, tuple[str, ...]] = {
    "models": ("*.xml", "generate.py"),
    "experiments": ("*.yaml",),
}


@dataclass(frozen=True)
class ExampleFile:
    """One bundled file: its path below the copy's folder and where it is read from."""

    relative: str  # e.g. "models/hexapod.xml" (always "/"-separated)
    source: Traversable


def _installed() -> list[ExampleFile]:
    """The package data of an installed wheel (empty in a source checkout)."""
    root = files("musclerun") / "_bundled"
    found = []
    for folder in SOURCE_PATTERNS:
        base = root / folder
        if base.is_dir():
            found += [
                ExampleFile(f"{folder}/{item.name}", item)
                for item in base.iterdir()
                if item.is_file()
            ]
    return found


def _repository() -> list[ExampleFile]:
    """The repository's models/ and experiments/ beside the package (a source checkout)."""
    root = Path(__file__).resolve().parents[1]
    found = []
    for folder, patterns in SOURCE_PATTERNS.items():
        paths = {p for pattern in patterns for p in (root / folder).glob(pattern) if p.is_file()}
        found += [ExampleFile(f"{folder}/{p.name}", p) for p in paths]
    return found


def bundled_files() -> list[ExampleFile]:
    """Every bundled model and experiment, sorted by path: the installed package data, else
    the repository's folders. A MusclerunError if neither has them (a broken install)."""
    for found in (_installed(), _repository()):
        if {f.relative.split("/")[0] for f in found} == set(SOURCE_PATTERNS):
            return sorted(found, key=lambda f: f.relative)
    raise MusclerunError(
        "the bundled examples are missing: neither musclerun/_bundled nor models/ and "
        "experiments/ beside the package; valid: reinstall musclerun (pip install musclerun)"
    )


def copy_examples(output: Path | str, *, force: bool = False) -> list[Path]:
    """Copy the bundled files into ``output``/models and ``output``/experiments.

    Nothing is written when a file would be overwritten and ``force`` is false (a
    :class:`~musclerun.errors.PathError` naming the first such file). Returns the paths
    written, sorted.
    """
    out = check_output_dir(output, "-o")
    examples = bundled_files()
    for folder in SOURCE_PATTERNS:
        if (out / folder).exists() and not (out / folder).is_dir():
            raise PathError(f"-o {out}: {out / folder} is a file; valid: a folder without it")
    existing = [out / f.relative for f in examples if (out / f.relative).exists()]
    for path in existing:
        if path.is_dir():
            raise PathError(f"-o {out}: {path} is a folder; valid: a folder without it")
    if existing and not force:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise PathError(
            f"-o {out}: {existing[0]} exists{more}; valid: a folder without the examples, "
            "or --force to overwrite them"
        )
    written = []
    for example in examples:
        target = out / example.relative
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(example.source.read_bytes())
        written.append(target)
    return written


__all__ = ["SOURCE_PATTERNS", "ExampleFile", "bundled_files", "copy_examples"]
