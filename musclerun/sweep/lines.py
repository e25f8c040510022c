"""What a sweep figure draws from the base experiment besides the runs: the isolated
neuron's Hopf line w_y = 4/a + tau_x/tau_b, the embodied estimate w_y + w_s = Hopf line,
and the cap a joint's range puts on an amplitude metric [deg]."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from musclerun.config import Experiment
from musclerun.errors import MusclerunError
from musclerun.sweep.axes import Axis

_HOPF_KEYS = {"neuron.a": "a", "neuron.tau_x_s": "tau_x_s", "neuron.tau_b_s": "tau_b_s"}


def hopf_line(base: Experiment, x_key: str, y_key: str) -> Callable[[Any], Any] | None:
    """The Hopf line w_y = 4/a + tau_x/tau_b as y(x) for a map with y = ``neuron.w_y``.

    Constant unless x is ``neuron.a``, ``neuron.tau_x_s`` or ``neuron.tau_b_s``; uses the base
    experiment's default neuron parameters (exact for y_b = 0.5). None for other y keys.
    """
    if y_key != "neuron.w_y":
        return None
    from musclerun.neuron import hopf_line_w_y

    params = {k: getattr(base.neuron, k) for k in ("a", "tau_x_s", "tau_b_s")}
    varying = _HOPF_KEYS.get(x_key)

    def line(x: Any) -> Any:
        p = dict(params)
        if varying is not None:
            p[varying] = np.asarray(x, dtype=float)
        else:
            p["a"] = np.full(np.shape(x), params["a"], dtype=float)
        return hopf_line_w_y(p["a"], p["tau_x_s"], p["tau_b_s"])

    return line


def hopf_w_y(base: Experiment, x_axis: Axis) -> float | None:
    """The isolated neuron's Hopf line w_y = 4/a + tau_x/tau_b of the base experiment when
    a line runs over ``neuron.w_y`` itself, else None."""
    if not (x_axis.whole and x_axis.key == "neuron.w_y"):
        return None
    from musclerun.neuron import hopf_line_w_y

    n = {k: getattr(base.neuron, k) for k in ("a", "tau_x_s", "tau_b_s")}
    return float(hopf_line_w_y(n["a"], n["tau_x_s"], n["tau_b_s"]))


def map_lines(
    base: Experiment | None, x_key: str, y_key: str
) -> tuple[Callable[[Any], Any] | None, tuple[str, Callable[[Any], Any]] | None]:
    """The lines a map over (``x_key``, ``y_key``) shows: the isolated neuron's Hopf line
    (:func:`hopf_line`) and, over ``neuron.w_s``, the embodied estimate w_y + w_s = Hopf
    line, as (y(x) or None, (legend, y(x)) or None)."""
    line = hopf_line(base, x_key, y_key) if base is not None else None
    if line is None or x_key != "neuron.w_s":
        return line, None
    isolated = line
    # the muscle follows its target, so s_rel ~ y and w_s acts like extra self-coupling
    return line, ("embodied estimate: w_y + w_s = Hopf line", lambda x: isolated(x) - x)


# the joint whose range caps an amplitude metric: metric name -> joint name of its member
_CAPPED_BY_JOINT = {
    "joint_amplitude_deg": "{}",
    "lift_amplitude_deg": "{}_lift",
    "swing_amplitude_deg": "{}_swing",
}


def metric_cap(base: Experiment, metric: str) -> tuple[float, str] | None:
    """The largest value a joint amplitude metric can take and what sets it: half the range
    of its limited joint [deg] (the joint stops there), e.g. ``(45.0, "hinge range -45..45
    deg")``; None for other metrics or unlimited joints."""
    name, _, member = metric.partition(".")
    pattern = _CAPPED_BY_JOINT.get(name)
    if pattern is None or not member:
        return None
    try:
        from musclerun.model_file import load_model
        from musclerun.readouts import joint_range_deg

        model = load_model(Path(base.model))[1]
    except (MusclerunError, OSError, ValueError):
        return None
    limits = joint_range_deg(model, pattern.format(member))
    if limits is None:
        return None
    lo, hi = limits
    return (hi - lo) / 2.0, f"{pattern.format(member)} range {lo:g}..{hi:g} deg"
