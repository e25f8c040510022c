"""The ``limb`` part: a leg without a torso (lift and swing amplitudes, frequencies, their
lag and the foot loop's direction)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun import gait
from musclerun.analysis.columns import columns
from musclerun.analysis.part import (
    FigureTarget,
    Part,
    PartFigure,
    Run,
    TableSection,
    fmt,
    oscillation_metrics,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

LOOP_FORWARD = "up-forward-down-back"
LOOP_BACKWARD = "up-back-down-forward"


LIMB_KEYS: tuple[str, ...] = (
    "legs",
    "lift_amplitude_deg",
    "lift_frequency_hz",
    "lift_sustained",
    "swing_amplitude_deg",
    "swing_frequency_hz",
    "swing_sustained",
    "lift_swing_lag_deg",
    "lift_swing_plv",
    "loop_direction",
)


def loop_direction(lift_swing_lag_deg: float) -> str | None:
    """``LOOP_FORWARD`` when the swing lags the lift by (0, 180) deg, else ``LOOP_BACKWARD``."""
    if not math.isfinite(lift_swing_lag_deg):
        return None
    return LOOP_FORWARD if 0.0 < lift_swing_lag_deg < 180.0 else LOOP_BACKWARD


def _limb_metrics(run: Run) -> dict[str, Any]:
    """Lift and swing oscillations per leg, their lag and PLV, the foot-loop direction."""
    legs, window = run.streams["/legs"], run.window
    tw = run.time_s[window]
    out: dict[str, Any] = {"legs": list(legs.names)}
    keys = ("amplitude_deg", "frequency_hz", "sustained")
    per: dict[str, dict[str, Any]] = {f"{sig}_{k}": {} for sig in ("lift", "swing") for k in keys}
    lag: dict[str, float] = {}
    plv: dict[str, float] = {}
    loop: dict[str, str | None] = {}
    for j, leg in enumerate(legs.names):
        lift = legs.fields["lift"][window, j]
        swing = legs.fields["protraction"][window, j]
        for sig, x in (("lift", lift), ("swing", swing)):
            a, f, _, s = oscillation_metrics(x, tw)
            per[f"{sig}_amplitude_deg"][leg] = a
            per[f"{sig}_frequency_hz"][leg] = f
            per[f"{sig}_sustained"][leg] = s
        f_lift = per["lift_frequency_hz"][leg]
        rel = gait.relative_phase(lift, swing, tw, f_lift if math.isfinite(f_lift) else None)
        lag[leg], plv[leg] = rel.lag_deg, rel.plv
        loop[leg] = loop_direction(rel.lag_deg)
    out.update(per)
    out.update({"lift_swing_lag_deg": lag, "lift_swing_plv": plv, "loop_direction": loop})
    return out


def _limb_angles(run: Run) -> dict[str, FloatArray]:
    """Lift and swing angle [rad] of each leg, labelled ``<leg> lift``, ``<leg> swing``."""
    legs = run.streams["/legs"]
    angles: dict[str, FloatArray] = {}
    for j, leg in enumerate(legs.names):
        angles[f"{leg} lift"] = legs.fields["lift"][:, j]
        angles[f"{leg} swing"] = legs.fields["protraction"][:, j]
    return angles


def _foot_loop_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
    from musclerun import plots

    legs = run.streams["/legs"]
    return plots.foot_loop(
        legs.fields["protraction"],
        legs.fields["lift"],
        legs.names,
        run.window,
        to.path,
        loop=m.get("loop_direction"),
        title=to.title,
        formats=to.formats,
    )


def _limb_lines(m: Mapping[str, Any]) -> list[str]:
    rows = [
        [
            f"  {leg}",
            fmt(m["lift_amplitude_deg"].get(leg), ".2f"),
            fmt(m["swing_amplitude_deg"].get(leg), ".2f"),
            fmt(m["lift_frequency_hz"].get(leg), ".3f"),
            fmt(m["swing_frequency_hz"].get(leg), ".3f"),
            fmt(m["lift_swing_lag_deg"].get(leg), ".1f"),
            fmt(m["lift_swing_plv"].get(leg), ".2f"),
            str(m["loop_direction"].get(leg)),
        ]
        for leg in m.get("legs") or []
    ]
    header = ["leg", "lift[deg]", "swing[deg]", "f_lift[Hz]", "f_swing[Hz]", "lag[deg]", "PLV"]
    lines = columns([*header, "loop"], rows, left=(0, 7))
    lines.append("  (lag: swing behind lift, positive = swing lags)")
    return lines


LIMB = Part(
    name="limb",
    required=("/legs",),
    optional=("/joints",),
    applies=lambda d: "/legs" in d.topics and "/body" not in d.topics,
    keys=LIMB_KEYS,
    metrics=_limb_metrics,
    figures=(PartFigure("foot_loop", _foot_loop_figure),),
    table=(TableSection("limb", _limb_lines),),
    angles=_limb_angles,
)


# --------------------------------------------------------------------------------------------
# joints: a body without legs
# --------------------------------------------------------------------------------------------
