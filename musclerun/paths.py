"""Checks of what the commands are given, done before any work starts.

Output paths (``-o``), input files, figure formats and time windows: each problem is a
:class:`~musclerun.errors.MusclerunError` whose message names the path or option, the
problem and what is valid, so that the CLI prints it as one line.
"""

from __future__ import annotations

import errno
import math
import tempfile
from collections.abc import Sequence
from pathlib import Path

from musclerun.errors import ConfigError, LogFormatError, PathError

FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")


def _file_above(path: Path) -> Path | None:
    """The first ancestor of ``path`` that exists and is not a folder (None if there is none)."""
    for parent in path.absolute().parents:
        if parent.exists():
            return None if parent.is_dir() else parent
    return None


def _ensure_writable_dir(folder: Path, label: str, *, create: bool) -> None:
    """``folder`` exists (made when ``create``) and a file can be created in it."""
    if create:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise PathError(
                f"{label}: cannot create the folder {folder}: {err.strerror or err}"
            ) from None
    probe = folder if folder.is_dir() else next(p for p in folder.absolute().parents if p.exists())
    try:
        with tempfile.NamedTemporaryFile(dir=probe, prefix=".musclerun-write-test-"):
            pass
    except OSError as err:
        raise PathError(
            f"{label}: cannot write in {probe}: {err.strerror or err}; valid: a writable location"
        ) from None


def check_output_file(
    path: Path | str,
    option: str = "-o",
    *,
    suffixes: Sequence[str] = (),
    what: str = "file",
    require_suffix: bool = False,
) -> Path:
    """Check that ``path`` can be written as a file; create its folder. Returns the path.

    Refused: an existing folder, a path below an existing file, a folder in which no file
    can be created, and with ``require_suffix`` a suffix other than ``suffixes``
    (``suffixes[0]`` is used in the examples of the messages).
    """
    path = Path(path)
    label = f"{option} {path}"
    if path.is_dir():
        example = path / ("out" + (suffixes[0] if suffixes else ""))
        raise PathError(f"{label}: is a folder; valid: a file path for the {what}, e.g. {example}")
    above = _file_above(path)
    if above is not None:
        raise PathError(f"{label}: {above} is a file, not a folder; valid: a path in a folder")
    if require_suffix and suffixes and path.suffix.lower() not in suffixes:
        raise PathError(
            f"{label}: the {what} must end in {' or '.join(suffixes)}; valid: e.g. "
            f"{path.with_suffix(suffixes[0])}"
        )
    _ensure_writable_dir(path.parent, label, create=True)
    return path


def check_output_dir(path: Path | str, option: str = "-o") -> Path:
    """Check that ``path`` is, or can be made, a writable folder; create it. Returns the path."""
    path = Path(path)
    label = f"{option} {path}"
    if path.exists() and not path.is_dir():
        raise PathError(f"{label}: is a file; valid: a folder (new or existing)")
    above = _file_above(path)
    if above is not None:
        raise PathError(f"{label}: {above} is a file, not a folder; valid: a path in a folder")
    _ensure_writable_dir(path, label, create=True)
    return path


def check_figure_stem(path: Path | str, formats: Sequence[str], option: str = "-o") -> Path:
    """Check a figure path given without suffix (``<stem>.<format>`` is written per format)."""
    path = Path(path)
    label = f"{option} {path}"
    if path.suffix.lower().lstrip(".") in FIGURE_FORMATS:
        raise PathError(
            f"{label}: give the figure path without suffix (--format adds it); valid: e.g. "
            f"{path.with_suffix('')}"
        )
    if path.is_dir():
        raise PathError(
            f"{label}: is a folder; valid: a figure path without suffix, e.g. {path / 'regime'}"
        )
    for fmt in formats:
        target = path.with_name(f"{path.name}.{fmt}")
        if target.is_dir():
            raise PathError(f"{label}: {target} is a folder; valid: a figure path without suffix")
    above = _file_above(path)
    if above is not None:
        raise PathError(f"{label}: {above} is a file, not a folder; valid: a path in a folder")
    _ensure_writable_dir(path.parent, label, create=True)
    return path


def check_input_file(path: Path | str, what: str = "MCAP log") -> Path:
    """Check that ``path`` is an existing, readable, non-empty file. Returns the path."""
    path = Path(path)
    if path.is_dir():
        raise LogFormatError(f"{path}: is a folder; valid: an {what} file")
    if not path.exists():
        raise LogFormatError(f"{path}: no such file; valid: an {what} file")
    try:
        with path.open("rb") as f:
            empty = not f.read(1)
    except OSError as err:
        raise LogFormatError(f"{path}: cannot read: {err.strerror or err}") from None
    if empty:
        raise LogFormatError(f"{path}: empty file; valid: an {what} file")
    return path


def parse_formats(text: str, option: str = "--format") -> tuple[str, ...]:
    """``"png,svg"`` -> ``("png", "svg")``; an empty or unknown format is a ConfigError."""
    formats = tuple(dict.fromkeys(f.strip().lower().lstrip(".") for f in text.split(",")))
    valid = ", ".join(FIGURE_FORMATS)
    if not any(formats):
        raise ConfigError(f"{option} {text!r}: no format given; valid: {valid} (comma separated)")
    for fmt in formats:
        if fmt not in FIGURE_FORMATS:
            raise ConfigError(
                f"{option} {text!r}: unknown format {fmt!r}; valid: {valid} (comma separated)"
            )
    return formats


def check_window(
    source: Path | str,
    from_s: float | None,
    to_s: float | None,
    span: tuple[float | None, float | None] | None = None,
) -> None:
    """Check ``--from``/``--to`` [s]: finite, in order, and within the log's time ``span``."""
    for option, value in (("--from", from_s), ("--to", to_s)):
        if value is not None and not math.isfinite(value):
            raise ConfigError(f"{source}: {option} {value}: valid: a finite time in seconds")
    if from_s is not None and to_s is not None and from_s >= to_s:
        raise ConfigError(
            f"{source}: --from {from_s:g} s is not before --to {to_s:g} s; valid: --from < --to"
        )
    start, end = span if span is not None else (None, None)
    if start is None or end is None:
        return
    where = f"the log spans {start:g} .. {end:g} s"
    if from_s is not None and from_s > end:
        raise ConfigError(f"{source}: --from {from_s:g} s is after the end of the log; {where}")
    if to_s is not None and to_s < start:
        raise ConfigError(f"{source}: --to {to_s:g} s is before the start of the log; {where}")


def os_error_line(err: OSError) -> str:
    """An OSError as ``<path>: <problem>`` (for the CLI's last line of defence)."""
    name = err.filename if err.filename is not None else ""
    problem = err.strerror or errno.errorcode.get(err.errno or 0, "") or str(err)
    return f"{name}: {problem}" if name else problem


__all__ = [
    "FIGURE_FORMATS",
    "check_figure_stem",
    "check_input_file",
    "check_output_dir",
    "check_output_file",
    "check_window",
    "os_error_line",
    "parse_formats",
]
