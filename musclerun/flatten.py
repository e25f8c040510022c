"""Nested metrics -> one scalar per dotted name: the columns of summary.csv and compare.

``metrics.json`` nests: dicts keyed by name (``duty_factor.L3``,
``gait_class_fraction.tripod``) and lists of event dicts (``pushes``, ``damage``,
``obstacles``, one dict each). Flattened, a dict's entries become ``key.name``, an event
list's entries ``key.<i>.field`` with ``i`` the event's place in its list (from 0, in the
order ``metrics.json`` lists them: time order for pushes and damage, the ``/obstacles``
order for obstacles), and a dict inside an event ``key.<i>.field.name``
(``damage.0.before.forward_speed_m_per_s``). So the first push's recovery time of every run
of a sweep is one column, ``pushes.0.recovery_time_s``. Lists of numbers (``window_s``, an
impulse ``[x, y, z]``, ``plv_matrix``) stay in ``metrics.json``; an empty event list gives
no column.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["flatten_metrics"]


def _is_record_list(value: Any) -> bool:
    return (
        isinstance(value, list | tuple)
        and bool(value)
        and all(isinstance(v, Mapping) for v in value)
    )


def flatten_metrics(
    metrics: Mapping[str, Any], prefix: str = "", skip: frozenset[str] = frozenset()
) -> dict[str, Any]:
    """Scalar metrics by dotted name (module docstring); ``skip``: top-level keys left out.

    ``{"r_tri": 0.98, "duty_factor": {"L1": 0.5}, "pushes": [{"recovered": True}]}`` ->
    ``{"r_tri": 0.98, "duty_factor.L1": 0.5, "pushes.0.recovered": True}``.
    """
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        if not prefix and key in skip:
            continue
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_metrics(value, f"{name}."))
        elif _is_record_list(value):
            for i, item in enumerate(value):
                out.update(flatten_metrics(item, f"{name}.{i}."))
        elif not isinstance(value, list | tuple):
            out[name] = value
    return out
