"""YAML in and out: the strict loader (duplicate keys are errors, ``1e13`` is a float),
reading an experiment file into a dict (errors name the file, line and column), and
``dump_yaml`` (``yaml.safe_dump``'s text, with the sections of repeated dumps kept)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import yaml

from musclerun.errors import ConfigError, one_line


class _DuplicateKey(yaml.MarkedYAMLError):
    """A key given twice in one YAML mapping."""


class StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing duplicate keys and reading ``1e13`` as a float.

    PyYAML (YAML 1.1) keeps the last of two equal keys and reads a number with an exponent
    but no dot as a string; YAML 1.2, and every reader of these files, expects otherwise.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        first: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                line = first.setdefault(key, key_node.start_mark.line)
            except TypeError:  # an unhashable key: the base class says what is wrong
                continue
            if line != key_node.start_mark.line:
                raise _DuplicateKey(
                    problem=f"duplicate key {key!r} (first given at line {line + 1}); "
                    "give each key once",
                    problem_mark=key_node.start_mark,
                )
        return super().construct_mapping(node, deep=deep)


StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def load_yaml_text(text: str) -> Any:
    """Parse YAML text with :class:`StrictLoader` (raises ``yaml.YAMLError``)."""
    return yaml.load(text, Loader=StrictLoader)  # noqa: S506 - a SafeLoader subclass


YAML_SECTION_CACHE = 512  # top-level sections whose YAML text dump_yaml keeps
_YAML_SECTIONS: dict[tuple[bool | None, str], str] = {}
_PLAIN_SCALARS = (str, int, float, bool, type(None))


def _plain_tree(value: Any, seen: set[int]) -> bool:
    """Whether ``value`` is made of dicts with str keys, lists and str, int, float, bool and
    None (exact types), with no dict or list in it twice (``yaml.safe_dump`` would write an
    anchor and an alias)."""
    kind = type(value)
    if kind is dict:
        if id(value) in seen:
            return False
        seen.add(id(value))
        return all(type(k) is str and _plain_tree(v, seen) for k, v in value.items())
    if kind is list:
        if id(value) in seen:
            return False
        seen.add(id(value))
        return all(_plain_tree(v, seen) for v in value)
    return kind in _PLAIN_SCALARS


def dump_yaml(data: Any, *, allow_unicode: bool = False) -> str:
    """``yaml.safe_dump(data, sort_keys=False, allow_unicode=allow_unicode)``, the same text,
    faster when the sections of ``data`` repeat from call to call (the runs of a study).

    In block style a mapping's document is the concatenation of the documents of its
    top-level entries, each dumped alone; each entry's text is kept (per process, keyed by
    its exact JSON text), so only the sections that differ from earlier calls are emitted.
    Data of other kinds (tuples, other types, shared lists or dicts) is dumped as a whole.
    """
    if type(data) is not dict or not data or not _plain_tree(data, set()):
        return yaml.safe_dump(data, sort_keys=False, allow_unicode=allow_unicode)
    parts = []
    for name, value in data.items():
        section = {name: value}
        text = json.dumps(section, ensure_ascii=False)
        # ASCII-only text is dumped alike with and without allow_unicode
        key = (None if text.isascii() else allow_unicode, text)
        dumped = _YAML_SECTIONS.get(key)
        if dumped is None:
            dumped = yaml.safe_dump(section, sort_keys=False, allow_unicode=allow_unicode)
            if len(_YAML_SECTIONS) >= YAML_SECTION_CACHE:
                _YAML_SECTIONS.pop(next(iter(_YAML_SECTIONS)))
            _YAML_SECTIONS[key] = dumped
        parts.append(dumped)
    return "".join(parts)


def read_yaml(path: Path) -> dict[str, Any]:
    """Read an experiment file into a dict; errors name the file, line and column."""
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder; valid: an experiment YAML file")
    if not path.is_file():
        raise ConfigError(f"{path}: experiment file not found")
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read: {err.strerror or err}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not a text file (byte {err.start} is not UTF-8); valid: an experiment "
            "YAML file in UTF-8"
        ) from None
    try:
        data = load_yaml_text(text)
    except _DuplicateKey as err:
        line = f"line {err.problem_mark.line + 1}: " if err.problem_mark else ""
        raise ConfigError(f"{path}: {line}{err.problem}") from None
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        raise ConfigError(f"{path}: YAML syntax error at {where}: {err.problem}") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: YAML error: {one_line(err)}") from None
    if not isinstance(data, dict):
        kinds = {list: "a list", str: "a string", bool: "a boolean", int: "a number"}
        got = "an empty file" if data is None else kinds.get(type(data), "a number")
        raise ConfigError(
            f"{path}: expected a mapping of experiment keys at the top level, got {got}; "
            "valid: name: ..., model: ..., duration_s: ..."
        )
    return data
