"""``--set dotted.key=value``: splitting and parsing an assignment, checking its key against
the schema (coupling groups by name, other lists by index), applying it to an experiment
dict, and looking a key up."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, get_args, get_origin

import yaml
from pydantic import BaseModel

from musclerun.config.fields import unwrap_model
from musclerun.config.schema import Experiment
from musclerun.config.yaml_io import load_yaml_text
from musclerun.errors import ConfigError

# Sections whose keys are dotted experiment keys themselves: ``--set sweep.grid.neuron.w_s=[..]``
# sets the grid entry ``neuron.w_s`` (everything after the section is the swept key).
DOTTED_KEY_SECTIONS = (
    ("sweep", "grid"),
    ("sweep", "zip"),
    ("sweep", "random", "ranges"),
    ("optimize", "parameters"),
    ("optimize", "objective", "constraints"),
)


def split_key(key: str) -> list[str]:
    """A dotted key as its parts; inside a sweep section the swept key stays one part.

    ``neuron.w_s`` -> ``[neuron, w_s]``; ``sweep.grid.neuron.w_s`` -> ``[sweep, grid,
    neuron.w_s]``; ``sweep.random.ranges.neuron.a`` -> ``[sweep, random, ranges, neuron.a]``.
    """
    parts = key.split(".")
    for section in DOTTED_KEY_SECTIONS:
        n = len(section)
        if tuple(parts[:n]) == section and len(parts) > n:
            return [*section, ".".join(parts[n:])]
    return parts


def parse_set(assignment: str) -> tuple[list[str], Any]:
    """Split ``dotted.key=value`` into its path and a YAML-parsed value."""
    key, sep, raw = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(
            f"--set {assignment!r}: expected dotted.key=value, e.g. --set neuron.w_s=0.7"
        )
    if any(not p for p in key.strip().split(".")):
        raise ConfigError(f"--set {assignment!r}: empty part in the key {key.strip()!r}")
    try:
        value = load_yaml_text(raw)
    except yaml.YAMLError:
        value = raw
    return split_key(key.strip()), value


def _is_named(item: Any) -> bool:
    """Whether list entries of this schema type are addressed by their ``name`` field."""
    return isinstance(item, type) and issubclass(item, BaseModel) and "name" in item.model_fields


def _key_kinds(schema: type[BaseModel], parts: list[str], label: str) -> list[str]:
    """How each part of a key addresses the schema: field, key (of a dict), index or name.

    Raises ConfigError for an unknown field, a position where a name is needed (entries with
    a ``name``, such as coupling groups, are addressed by name, so that reordering them cannot
    change what a key means), or a part below a value without sub-keys.
    """
    current: Any = schema
    kinds: list[str] = []
    for i, part in enumerate(parts):
        where = ".".join(parts[: i + 1])
        if isinstance(current, type) and issubclass(current, BaseModel):
            fields = current.model_fields
            if part not in fields:
                valid = ", ".join(fields)
                raise ConfigError(f"{label}: unknown key '{where}'; valid here: {valid}")
            kinds.append("field")
            current = unwrap_model(fields[part].annotation)
        elif get_origin(current) is dict:
            kinds.append("key")
            current = unwrap_model(get_args(current)[1])
        elif get_origin(current) is list:
            item = unwrap_model(get_args(current)[0])
            parent = ".".join(parts[:i])
            if _is_named(item):
                if part.isdigit():
                    rest = ".".join(parts[i + 1 :]) or "beta"
                    raise ConfigError(
                        f"{label}: '{where}': address an entry of {parent} by its name, not "
                        f"its position; valid: {parent}.<name>.{rest}"
                    )
                kinds.append("name")
            elif part.isdigit():
                kinds.append("index")
            else:
                raise ConfigError(
                    f"{label}: '{where}': {parent} is a list; valid: an index 0, 1, ..."
                )
            current = item
        else:
            raise ConfigError(f"{label}: '{'.'.join(parts[:i])}' has no sub-keys")
    return kinds


def check_key_path(schema: type[BaseModel], parts: list[str], label: str) -> None:
    """Raise ConfigError unless ``parts`` names a field of the schema (dict keys are free).

    List entries that have a ``name`` (coupling groups) are addressed by it:
    ``coupling.groups.ipsilateral.beta``; other lists by index (``coupling.circles.0``).
    """
    _key_kinds(schema, parts, label)


def check_sweep_key(key: str, label: str) -> None:
    """Raise ConfigError unless ``key`` is an experiment key a sweep may vary."""
    parts = key.split(".")
    if parts[0] in ("sweep", "optimize"):
        raise ConfigError(f"{label}: a sweep or search cannot change the '{parts[0]}' section")
    check_key_path(Experiment, parts, label)


def _names(node: list[Any]) -> str:
    names = [str(e.get("name")) for e in node if isinstance(e, dict) and "name" in e]
    return ", ".join(names) or "none (the list is empty)"


def apply_set(data: dict[str, Any], parts: list[str], value: Any, label: str | None = None) -> None:
    """Set ``data[parts[0]][parts[1]]... = value`` in place, creating mappings as needed.

    Entries of named lists (coupling groups) are found by their ``name``; other list
    entries by index. Raises ConfigError (starting with ``label``, default the key) when the
    key is not in the schema, a named entry or an index does not exist, or the file holds a
    value that is not a mapping where the key needs one. Inside the sweep sections
    (``sweep.grid`` ...) a null value removes the swept key.
    """
    label = label if label is not None else ".".join(parts)
    kinds = _key_kinds(Experiment, parts, label)
    node: Any = data
    for i, (part, kind) in enumerate(zip(parts, kinds, strict=True)):
        last = i == len(parts) - 1
        where = ".".join(parts[: i + 1])
        parent = ".".join(parts[:i]) or "the file"
        if kind in ("field", "key"):
            if not isinstance(node, dict):
                raise ConfigError(
                    f"{label}: {parent} is {node!r} in the file, not a mapping with '{part}'"
                )
            if last:
                if value is None and tuple(parts[:i]) in DOTTED_KEY_SECTIONS:
                    node.pop(part, None)
                else:
                    node[part] = value
                return
            if node.get(part) is None:
                node[part] = [] if kinds[i + 1] in ("index", "name") else {}
            node = node[part]
        elif not isinstance(node, list):
            raise ConfigError(f"{label}: {parent} is {node!r} in the file, not a list")
        elif kind == "index":
            k = int(part)
            if k >= len(node):
                raise ConfigError(
                    f"{label}: '{where}': {parent} has {len(node)} entries; valid: "
                    + (f"0..{len(node) - 1}" if node else "none (the list is empty)")
                )
            if last:
                node[k] = value
                return
            node = node[k]
        else:  # name
            found = [j for j, e in enumerate(node) if isinstance(e, dict) and e.get("name") == part]
            if not found:
                raise ConfigError(
                    f"{label}: '{where}': no entry named '{part}' in {parent}; valid: "
                    f"{_names(node)}"
                )
            if last:
                node[found[0]] = value
                return
            node = node[found[0]]


def lookup(data: Any, parts: Sequence[str]) -> Any:
    """The value at a key (as :func:`apply_set` addresses it); KeyError if absent."""
    node = data
    for part in parts:
        if isinstance(node, dict):
            if part not in node:
                raise KeyError(part)
            node = node[part]
        elif isinstance(node, list):
            if part.isdigit() and int(part) < len(node):
                node = node[int(part)]
                continue
            named = [e for e in node if isinstance(e, dict) and e.get("name") == part]
            if not named:
                raise KeyError(part)
            node = named[0]
        else:
            raise KeyError(part)
    return node
