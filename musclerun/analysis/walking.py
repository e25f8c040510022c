"""The ``gait`` and ``tripod`` parts: strides, phases, gait label, speed and cost of
transport of legs with a torso; R_tri, TCS and gait classes of the six legs L1..R3."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun import gait
from musclerun.analysis.part import Part, _f, _Figure, _Run, _Section, _Target

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

# the keys of gait.analyse_gait, window_s and the tripod's (gait.TRIPOD_METRIC_KEYS) aside
GAIT_KEYS: tuple[str, ...] = (
    "legs",
    "stance_source",
    "contact_threshold_N",
    "min_phase_samples",
    "min_swing_s",
    "protraction_frequency_hz",
    "stride_period_s",
    "window_strides",
    "samples_per_stride",
    "stride_metrics_reliable",
    "stride_metrics_notes",
    "phase_defined_fraction",
    "gait_label",
    "nearest_template",
    "template_distance_rad",
    "template_label_max_distance_rad",
    "template_distances_rad",
    "stride_frequency_hz",
    "stride_count",
    "duty_factor",
    "duty_factor_mean",
    "relative_phase_deg",
    "plv",
    "relative_phase_matrix_deg",
    "plv_matrix",
    "forward_distance_m",
    "forward_speed_m_per_s",
    "forward_speed_body_lengths_per_s",
    "heading_drift_deg_per_s",
    "heading_change_deg",
    "lateral_drift_m",
    "muscle_work_J",
    "min_travel_m",
    "cost_of_transport",
)
BODY_KEYS: tuple[str, ...] = ("mass_kg", "body_length_m")


def _gait_metrics(run: _Run) -> dict[str, Any]:
    """The metrics of :func:`musclerun.gait.analyse_gait` in its order (with the tripod
    part's for the six legs L1..R3), window_s aside, then the body's mass and length."""
    walk = run.walk
    metrics = {k: v for k, v in walk.analysis.metrics.items() if k != "window_s"}
    metrics.update({"mass_kg": walk.mass_kg, "body_length_m": walk.body_length_m})
    return metrics


def _leg_angles_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    walk = run.walk
    return plots.leg_angles(
        walk.time_s,
        walk.protraction_rad,
        walk.legs,
        to.path,
        window=run.window,
        title=to.title,
        formats=to.formats,
    )


def _footfall_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    return plots.footfall(run.walk.analysis, to.path, title=to.title, formats=to.formats)


def _relative_phase_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    return plots.relative_phase(run.walk.analysis, to.path, title=to.title, formats=to.formats)


def _limit_cycles_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    walk = run.walk
    return plots.limit_cycles(
        walk.protraction_rad,
        walk.lift_rad,
        walk.legs,
        run.window,
        to.path,
        title=to.title,
        formats=to.formats,
    )


def _gait_line(m: Mapping[str, Any]) -> str:
    label = m.get("gait_label")
    distance = _f(m.get("template_distance_rad"), ".2f")
    if label == gait.UNCLASSIFIED and m.get("nearest_template") is None:
        detail = f"no gait templates for {len(m.get('legs') or [])} legs"
    elif label == gait.UNCLASSIFIED:
        detail = (
            f"nearest {m.get('nearest_template')} at {distance} rad > "
            f"{_f(m.get('template_label_max_distance_rad'), '.2f')} rad"
        )
    else:
        detail = f"template distance {distance} rad"
    unreliable = " [UNRELIABLE]" if m.get("stride_metrics_reliable") is False else ""
    return (
        f"gait: {label}{unreliable} ({detail}), forward distance "
        f"{_f(m.get('forward_distance_m'), '.3f')} m"
    )


def _gait_headline(m: Mapping[str, Any]) -> list[str]:
    """The reliability warnings and the gait line."""
    unreliable = m.get("stride_metrics_reliable") is False
    notes = m.get("stride_metrics_notes") or []
    lines = [f"WARNING: {note}" for note in notes] if unreliable else []
    return [*lines, _gait_line(m)]


def _stride_lines(m: Mapping[str, Any]) -> list[str]:
    """Per leg stride frequency, duty factor and phase; speed, drift, work, stance."""
    legs = m.get("legs") or gait.LEGS
    lines = [f"leg   stride[Hz]  duty   phase vs {legs[0]}[deg]   PLV"]
    for leg in legs:
        lines.append(
            f"{leg:4s}  {_f(m['stride_frequency_hz'].get(leg), '10.3f')}  "
            f"{_f(m['duty_factor'].get(leg), '4.2f')}   "
            f"{_f(m['relative_phase_deg'].get(leg), '16.1f')}   "
            f"{_f(m['plv'].get(leg), '4.2f')}"
        )
    lines += [
        f"speed {_f(m.get('forward_speed_m_per_s'), '.4f')} m/s = "
        f"{_f(m.get('forward_speed_body_lengths_per_s'), '.3f')} BL/s",
        f"heading drift {_f(m.get('heading_drift_deg_per_s'), '+.2f')} deg/s, "
        f"lateral drift {_f(m.get('lateral_drift_m'), '+.4f')} m",
        f"muscle work {_f(m.get('muscle_work_J'), '.2f')} J, "
        f"cost of transport {_f(m.get('cost_of_transport'), '.2f')}"
        + (
            f" (travel below {_f(m.get('min_travel_m'), '.3f')} m)"
            if m.get("cost_of_transport") is None
            else ""
        ),
        f"stance from {m.get('stance_source')}, threshold "
        f"{_f(m.get('contact_threshold_N'), '.3f')} N, contact gaps under "
        f"{_f(m.get('min_swing_s'), '.3f')} s inside a stance; stride period "
        f"{_f(m.get('stride_period_s'), '.3f')} s, window {_f(m.get('window_strides'), '.1f')} "
        f"strides, {_f(m.get('samples_per_stride'), '.0f')} samples per stride",
    ]
    return lines


GAIT = Part(
    name="gait",
    required=("/legs", "/body", "/contacts", "/muscles"),
    optional=("/neurons",),
    applies=lambda d: "/legs" in d.topics and "/body" in d.topics,
    keys=GAIT_KEYS + BODY_KEYS,
    metrics=_gait_metrics,
    figures=(
        _Figure("leg_angles", _leg_angles_figure),
        _Figure("footfall", _footfall_figure),
        _Figure("relative_phase", _relative_phase_figure),
        _Figure("limit_cycles", _limit_cycles_figure),
    ),
    table=(_Section("gait", _gait_headline), _Section("strides", _stride_lines)),
)


# --------------------------------------------------------------------------------------------
# tripod: the six legs L1..R3
# --------------------------------------------------------------------------------------------


def _tripod_metrics(run: _Run) -> dict[str, Any]:
    """The tripod metrics of the shared gait analysis (``gait.TRIPOD_METRIC_KEYS``)."""
    metrics = run.walk.analysis.metrics
    return {k: metrics[k] for k in gait.TRIPOD_METRIC_KEYS}


def _r_tri_figure(run: _Run, m: Mapping[str, Any], to: _Target) -> list[Path]:
    from musclerun import plots

    return plots.r_tri(
        run.walk.analysis,
        to.path,
        r_tri_mean=m.get("r_tri"),
        title=to.title,
        formats=to.formats,
    )


def _tripod_lines(m: Mapping[str, Any]) -> list[str]:
    """R_tri, TCS and the gait classes, where the metrics hold them."""
    lines = []
    if "r_tri" in m:
        unreliable = m.get("stride_metrics_reliable") is False
        lines += [
            f"R_tri {_f(m.get('r_tri'))}   R_A {_f(m.get('r_a'))}   R_B {_f(m.get('r_b'))}"
            f"   tripod phase {_f(m.get('tripod_phase_deg'), '.1f')} deg (ideal 180)"
            + (" [UNRELIABLE]" if unreliable else ""),
            f"TCS mean {_f(m.get('tcs_mean'))} over {_f(m.get('tcs_steps'), 'd')} steps, "
            f"{_f(m.get('tcs_qualifying_steps'), 'd')} qualifying (t2 > 0)",
        ]
    if "gait_class_fraction" in m:
        classes = m.get("gait_class_fraction") or {}
        lines.append(
            "gait classes: " + "  ".join(f"{k} {_f(v, '.2f')}" for k, v in classes.items())
        )
    return lines


TRIPOD = Part(
    name="tripod",
    required=("/legs",),
    applies=lambda d: sorted(d.legs) == sorted(gait.LEGS),
    keys=gait.TRIPOD_METRIC_KEYS,
    metrics=_tripod_metrics,
    builds_on=("gait",),
    figures=(_Figure("r_tri", _r_tri_figure),),
    table=(_Section("tripod", _tripod_lines),),
)


# --------------------------------------------------------------------------------------------
# limb: legs without a torso
# --------------------------------------------------------------------------------------------
