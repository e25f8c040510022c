"""A pydantic ValidationError of an experiment as one line: the file, the field (coupling
groups by name), the problem and the value, and how many more errors there are."""

from __future__ import annotations

from typing import Any, get_args, get_origin

from pydantic import BaseModel, ValidationError

from musclerun.config.fields import GROUP_NAME, unwrap_model
from musclerun.config.schema import Experiment


def _valid_keys_at(loc: tuple[Any, ...]) -> str:
    """Field names of the schema section at a pydantic error location (for unknown keys)."""
    current: Any = Experiment
    for part in loc[:-1]:
        current = unwrap_model(current)
        if isinstance(current, type) and issubclass(current, BaseModel):
            if part not in current.model_fields:
                return ""
            current = current.model_fields[part].annotation
        elif get_origin(current) in (dict, list):
            current = get_args(current)[-1]
        else:
            return ""
    current = unwrap_model(current)
    if isinstance(current, type) and issubclass(current, BaseModel):
        return ", ".join(current.model_fields)
    return ""


def _named_loc(loc: tuple[Any, ...], data: Any) -> str:
    """An error location as a dotted key; entries of named lists by their name."""
    out: list[str] = []
    node = data
    for part in loc:
        name = None
        if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            entry = node[part]
            if isinstance(entry, dict) and isinstance(entry.get("name"), str):
                if GROUP_NAME.match(entry["name"]):
                    name = entry["name"]
        out.append(name if name is not None else str(part))
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        else:
            node = None
    return ".".join(out)


def _schema_loc_part(part: Any) -> bool:
    """Whether a pydantic location part is a key of the data (not a union branch's name)."""
    if isinstance(part, int):
        return True
    return not (part.startswith(("function-", "tuple[", "list[", "dict[")) or "[" in part)


def format_validation_error(source: str, err: ValidationError, data: Any = None) -> str:
    """One line: ``<file>: <field>: <problem> (got <value>)``, and how many more errors.

    With ``data`` (the validated dict), coupling groups are named by their name in the field.
    """
    errors = err.errors()
    locs = [tuple(p for p in e["loc"] if _schema_loc_part(p)) for e in errors]
    loc = locs[0]
    # the branches of a union (a number or 'critical'; a number or [low, high]) fail together:
    # report the branch that got deepest, or all of them
    branches = [(e, lc) for e, lc in zip(errors, locs, strict=True) if lc[: len(loc)] == loc]
    deepest = max(len(lc) for _, lc in branches)
    branches = [(e, lc) for e, lc in branches if len(lc) == deepest]
    first, loc = branches[0]
    field = _named_loc(loc, data)
    if first["type"] == "extra_forbidden":
        valid = _valid_keys_at(loc)
        msg = f"unknown key; valid keys: {valid}" if valid else "unknown key"
    elif first["type"] == "missing":
        msg = "required key is missing"
    else:
        texts = dict.fromkeys(e["msg"].removeprefix("Value error, ") for e, _ in branches)
        msg = ", or ".join(texts)
        if "input" in first and not isinstance(first["input"], dict):
            msg += f" (got {first['input']!r})"
    n_more = len({lc[: len(locs[0])] for lc in locs}) - 1
    more = f" (and {n_more} more)" if n_more > 0 else ""
    if not loc:  # a cross-field check: its message names the fields
        return f"{source}: {msg}{more}"
    return f"{source}: {field}: {msg}{more}"
