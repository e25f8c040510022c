"""The ``joints`` part: a body without legs (joint amplitudes, frequencies, sustained)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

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

JOINT_KEYS: tuple[str, ...] = (
    "joints",
    "joint_amplitude_deg",
    "joint_frequency_hz",
    "joint_amplitude_ratio",
    "joint_sustained",
)


def _joint_metrics(run: Run) -> dict[str, Any]:
    """Amplitude, frequency, amplitude ratio and sustained oscillation per joint."""
    joints, window = run.streams["/joints"], run.window
    q = joints.fields["position"]
    tw = run.time_s[window]
    amp, freq, ratio, sustained = {}, {}, {}, {}
    for j, name in enumerate(joints.names):
        amp[name], freq[name], ratio[name], sustained[name] = oscillation_metrics(q[window, j], tw)
    return {
        "joints": list(joints.names),
        "joint_amplitude_deg": amp,
        "joint_frequency_hz": freq,
        "joint_amplitude_ratio": ratio,
        "joint_sustained": sustained,
    }


def _joint_angles(run: Run) -> dict[str, FloatArray]:
    """Joint angle [rad] by joint name."""
    joints = run.streams["/joints"]
    return {n: joints.fields["position"][:, j] for j, n in enumerate(joints.names)}


def _joint_angle_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
    from musclerun import plots

    return plots.joint_angles(
        run.time_s, _joint_angles(run), run.window, to.path, title=to.title, formats=to.formats
    )


def _joint_lines(m: Mapping[str, Any]) -> list[str]:
    rows = [
        [
            f"  {j}",
            fmt(m["joint_amplitude_deg"].get(j), ".2f"),
            fmt(m["joint_frequency_hz"].get(j), ".3f"),
            fmt(m["joint_sustained"].get(j)),
        ]
        for j in m.get("joints") or []
    ]
    return columns(["joint", "amplitude[deg]", "freq[Hz]", "sustained"], rows, left=(0, 3))


JOINTS = Part(
    name="joints",
    required=("/joints",),
    applies=lambda d: "/legs" not in d.topics,
    keys=JOINT_KEYS,
    metrics=_joint_metrics,
    figures=(PartFigure("joint_angle", _joint_angle_figure),),
    table=(TableSection("joints", _joint_lines),),
    angles=_joint_angles,
)


# --------------------------------------------------------------------------------------------
# muscles: antagonist pairs and their neurons
# --------------------------------------------------------------------------------------------
