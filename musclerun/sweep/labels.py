"""The text of a sweep figure: metric and axis labels a reader understands without the
schema at hand (the paper's symbols, units, what a key is), and the caption that says
what a cell or point averages."""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from musclerun.config import Experiment
from musclerun.sweep.axes import Axis, parse_axis
from musclerun.sweep.layout import SUMMARY_FILE
from musclerun.sweep.sweep_table import read_summary, swept_keys

# Figure text of a sweep: names a reader understands without the schema at hand.
_METRIC_NAMES = {
    "r_tri": "R_tri, tripod order (1 = ideal tripod)",
    "r_a": "R_A, order of tripod A",
    "r_b": "R_B, order of tripod B",
    "tcs_mean": "TCS, tripod coordination strength",
    "survived": "survived (no flip or collapse over the whole run)",
}


# the event lists of metrics.json, as summary.csv numbers their entries: pushes.0.<field>
_EVENT_NAMES = {"pushes": "push", "damage": "damage", "obstacles": "obstacle"}


_EVENT_COLUMN = re.compile(r"^(?P<group>[a-z_]+)\.(?P<index>\d+)\.(?P<rest>.+)$")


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


def metric_label(metric: str) -> str:
    """A metric column as a reader names it: ``joint_amplitude_deg.hinge`` ->
    ``joint amplitude [deg] of hinge (joint_amplitude_deg.hinge)``, ``r_tri`` -> ``R_tri,
    tripod order (1 = ideal tripod)``, ``pushes.0.recovery_time_s`` -> ``recovery time [s]
    of push 0 (pushes.0.recovery_time_s)``."""
    event = _EVENT_COLUMN.match(metric)
    if event is not None and event["group"] in _EVENT_NAMES:
        *within, field = event["rest"].split(".")
        text = metric_label(field).split(" (", 1)[0]
        where = " ".join([*(within or ["of"]), _EVENT_NAMES[event["group"]], event["index"]])
        return f"{text} {where} ({metric})"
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
    if (name in _METRIC_NAMES and not member) or text == metric:
        return text
    return f"{text} ({metric})"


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


def axis_text_label(axis: Axis, base: Experiment | None = None) -> str:
    """:func:`axis_label` of an axis with its component or norm: ``environment.pushes.0.
    impulse_N_s[0] (impulse [N s] in world x (forward), ...)``."""
    label = axis_label(axis.key, base)
    if axis.whole:
        return label
    shown = f"{axis.key}[{axis.index}]" if axis.index is not None else f"|{axis.key}|"
    if label.startswith(axis.key):
        return shown + label[len(axis.key) :]
    what = f"component {axis.index}" if axis.index is not None else "magnitude"
    return f"{label}, {what} ({shown})"


def _span_text(values: Sequence[float]) -> str:
    """Integers as ``0-4`` when consecutive, else listed (at most 6)."""
    v = sorted({int(x) for x in values})
    if len(v) > 2 and v == list(range(v[0], v[-1] + 1)):
        return f"{v[0]}-{v[-1]}"
    return ", ".join(str(x) for x in v[:6]) + (", ..." if len(v) > 6 else "")


def sweep_caption(
    out_dir: Path,
    base: Experiment | None,
    axes: Sequence[str],
    fixed: Mapping[str, str] | None = None,
    rows: Sequence[Mapping[str, str]] | None = None,
) -> str:
    """What a cell (or point) of a sweep figure averages: seeds, run length, metric window.

    ``axes``: the keys plotted (x, and y for a map); ``fixed``: the ``--at`` keys and values
    (the slice drawn); ``rows``: the runs drawn (default every run of the summary).
    """
    all_rows = read_summary(out_dir / SUMMARY_FILE)
    keys = swept_keys(all_rows)
    rows = all_rows if rows is None else rows
    fixed = dict(fixed or {})
    fixed_keys = {parse_axis(k, "--at").key for k in fixed}
    parts = []
    if fixed:
        parts.append("at " + ", ".join(f"{k} = {v}" for k, v in fixed.items()))
    if "seed" in keys and "seed" not in axes and "seed" not in fixed_keys:
        seeds = sorted({float(r["seed"]) for r in rows if r["seed"]})
        plural = "s" if len(seeds) != 1 else ""
        parts.append(f"mean over {len(seeds)} seed{plural} ({_span_text(seeds)})")
    elif "seed" not in axes and "seed" not in fixed_keys and base is not None:
        parts.append(f"one run (seed {base.seed})")
    others = [
        k
        for k in keys
        if k not in axes and k != "seed" and k not in fixed_keys and len({r[k] for r in rows}) > 1
    ]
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
