"""The ``gait`` and ``tripod`` parts: strides, phases, gait label, speed and cost of
transport of legs with a torso; R_tri, TCS and gait classes of the six legs L1..R3."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from musclerun import gait
from musclerun.analysis import series
from musclerun.analysis.columns import columns
from musclerun.analysis.headline import DAMAGE_KINDS, headline
from musclerun.analysis.part import FigureTarget, Part, PartFigure, Run, TableSection, fmt

if TYPE_CHECKING:
    from musclerun import plots


FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

# the headline window (musclerun.analysis.headline): where the headline metrics come from
HEADLINE_KEYS: tuple[str, ...] = (
    "headline_window_s",
    "headline_window_reason",
    "window_events",
    "lost_legs",
    "lost_legs_reason",
)
# the keys of gait.analyse_gait, window_s and the tripod's (gait.TRIPOD_METRIC_KEYS) aside
GAIT_KEYS: tuple[str, ...] = (
    "legs",
    "stance_source",
    "contact_threshold_N",
    "min_phase_samples",
    "swing_advance_fraction",
    "swing_lift_fraction",
    "protraction_frequency_hz",
    "stride_period_s",
    "window_strides",
    "samples_per_stride",
    "stride_metrics_reliable",
    "stride_metrics_notes",
    "phase_defined_fraction",
    "gait_label",
    "gait_label_reason",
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
    "phase_locking",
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


def _gait_metrics(run: Run) -> dict[str, Any]:
    """The headline window's keys, then the metrics of :func:`musclerun.gait.analyse_gait`
    over it in its order (with the tripod part's for the six legs L1..R3; null for a lost
    leg), window_s aside, then the body's mass and length."""
    walk, head = run.walk, headline(run)
    metrics = head.window_metrics()
    metrics.update(head.gait_metrics())
    metrics.update({"mass_kg": walk.mass_kg, "body_length_m": walk.body_length_m})
    return metrics


def event_marks(run: Run) -> list[plots.EventMark]:
    """The marks of the run's events for the figures over time."""
    from musclerun import plots

    return [plots.EventMark(e.time_s, e.end_s, e.label) for e in headline(run).all_events]


def order_series(run: Run) -> tuple[FloatArray, str]:
    """The gait order parameter over the whole run, causal, and its name.

    The instantaneous order of the legs' :func:`~musclerun.analysis.series.causal_phase`
    (:func:`~musclerun.analysis.series.active_order`), averaged over the stride period
    that ends at each sample (:func:`~musclerun.analysis.series.trailing_mean`). Hexapod:
    R_tri(t), the tripod offsets (0 for L1, R2, L3; pi for R1, L2, R3); other legs: the
    order of their phase pattern in the headline window (each leg's circular mean lead over
    the first leg that steps there; a leg that does not step there: its lead over the
    whole window before its loss). A leg leaves the average when it is lost (amputated or
    paralysed). Shape (n,).
    """
    walk, head = run.walk, headline(run)
    t = walk.time_s
    phase = series.causal_phase(t, walk.analysis.touchdown_idx)
    active = np.ones(phase.shape, dtype=bool)
    damaged = {e.leg: e.time_s for e in reversed(head.all_events) if e.kind in DAMAGE_KINDS}
    for leg, at in damaged.items():
        if leg in walk.legs:
            active[t >= at - 1e-9, walk.legs.index(leg)] = False
    if walk.legs == gait.LEGS:
        offsets = np.array([0.0 if leg in gait.TRIPOD_A else np.pi for leg in walk.legs])
        name = "R_tri"
    else:
        event_phase = walk.analysis.phase_rad
        stepping = [
            j
            for j in range(len(walk.legs))
            if np.isfinite(event_phase[head.mask & active[:, j], j]).any()
        ]
        ref = stepping[0] if stepping else 0
        offsets = np.zeros(len(walk.legs))
        for j in range(len(walk.legs)):
            # the pattern of the headline window; a leg that does not step there: its
            # pattern in the whole window while it had not been lost
            use = head.mask & active[:, j] if j in stepping else run.window & active[:, j]
            d = (event_phase[:, j] - event_phase[:, ref])[use]
            d = d[np.isfinite(d)]
            offsets[j] = float(np.angle(np.mean(np.exp(1j * d)))) if d.size else 0.0
        name = "order of the phase pattern"
    period = walk.analysis.metrics.get("stride_period_s")
    span_s = float(period) if period is not None else gait.GaitSettings.r_tri_window_s
    samples = max(1, int(round(span_s / float(np.median(np.diff(t))))))
    order = series.trailing_mean(series.active_order(phase, offsets, active), samples)
    return order, name


def _leg_angles_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
    from musclerun import plots

    walk = run.walk
    return plots.leg_angles(
        walk.time_s,
        walk.protraction_rad,
        walk.legs,
        to.path,
        window=run.window,
        events=event_marks(run),
        title=to.title,
        formats=to.formats,
    )


def _footfall_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
    from musclerun import plots

    return plots.footfall(
        run.walk.analysis, to.path, events=event_marks(run), title=to.title, formats=to.formats
    )


def _relative_phase_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
    """The phases of the headline analysis: over the headline window, the legs not lost."""
    from musclerun import plots

    return plots.relative_phase(headline(run).analysis, to.path, title=to.title, formats=to.formats)


def _limit_cycles_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
    """The loops of the legs not lost, over the headline window."""
    from musclerun import plots

    walk, head = run.walk, headline(run)
    cols = [walk.legs.index(leg) for leg in head.analysed_legs]
    return plots.limit_cycles(
        walk.protraction_rad[:, cols],
        walk.lift_rad[:, cols],
        head.analysed_legs,
        head.mask,
        to.path,
        title=to.title,
        formats=to.formats,
    )


def _gait_line(m: Mapping[str, Any]) -> str:
    label = m.get("gait_label")
    reason = m.get("gait_label_reason")
    detail = reason or f"template distance {fmt(m.get('template_distance_rad'), '.2f')} rad"
    unreliable = " [UNRELIABLE]" if m.get("stride_metrics_reliable") is False else ""
    return (
        f"gait: {label}{unreliable} ({detail}), forward distance "
        f"{fmt(m.get('forward_distance_m'), '.3f')} m"
    )


def _event_text(e: Mapping[str, Any]) -> str:
    """An entry of ``window_events`` as ``amputate R2 at 12.00 s``."""
    who = e.get("leg") or e.get("obstacle")
    what = f"{e.get('kind')} {who}" if who else str(e.get("kind"))
    return f"{what} at {fmt(e.get('time_s'), '.2f')} s"


def _headline_lines(m: Mapping[str, Any]) -> list[str]:
    """The events in the window and the legs lost, where the run has them."""
    lines = []
    events = m.get("window_events") or []
    if events:
        names = ", ".join(_event_text(e) for e in events)
        h = m.get("headline_window_s") or [None, None]
        lines.append(
            f"events in the window: {names}; headline metrics over {fmt(h[0], '.2f')} .. "
            f"{fmt(h[1], '.2f')} s ({m.get('headline_window_reason')})"
        )
    if m.get("lost_legs_reason"):
        lines.append(f"lost: {m.get('lost_legs_reason')}")
    return lines


def _gait_headline(m: Mapping[str, Any]) -> list[str]:
    """The reliability warnings, the events in the window, the lost legs and the gait line."""
    unreliable = m.get("stride_metrics_reliable") is False
    notes = m.get("stride_metrics_notes") or []
    lines = [f"WARNING: {note}" for note in notes] if unreliable else []
    return [*lines, *_headline_lines(m), _gait_line(m)]


def _stride_lines(m: Mapping[str, Any]) -> list[str]:
    """Per leg stride frequency, duty factor and phase; speed, drift, work, stance."""
    legs = m.get("legs") or gait.LEGS
    rows = [
        [
            leg,
            fmt(m["stride_frequency_hz"].get(leg), ".3f"),
            fmt(m["duty_factor"].get(leg), ".2f"),
            fmt(m["relative_phase_deg"].get(leg), ".1f"),
            fmt(m["plv"].get(leg), ".2f"),
        ]
        for leg in legs
    ]
    lost = {str(x.get("leg")) for x in m.get("lost_legs") or []}
    ref = next((leg for leg in legs if leg not in lost), legs[0])  # of the relative phases
    header = ["leg", "stride[Hz]", "duty", f"phase vs {ref}[deg]", "PLV"]
    lines = columns(header, rows)
    lines += [
        f"speed {fmt(m.get('forward_speed_m_per_s'), '.4f')} m/s = "
        f"{fmt(m.get('forward_speed_body_lengths_per_s'), '.3f')} BL/s",
        f"heading drift {fmt(m.get('heading_drift_deg_per_s'), '+.2f')} deg/s, "
        f"lateral drift {fmt(m.get('lateral_drift_m'), '+.4f')} m",
        f"muscle work {fmt(m.get('muscle_work_J'), '.2f')} J, "
        f"cost of transport {fmt(m.get('cost_of_transport'), '.2f')}"
        + (
            f" (travel below {fmt(m.get('min_travel_m'), '.3f')} m)"
            if m.get("cost_of_transport") is None
            else ""
        ),
        f"stance from {m.get('stance_source')}, threshold "
        f"{fmt(m.get('contact_threshold_N'), '.3f')} N, a contact gap is a swing when the leg "
        f"swings {fmt(m.get('swing_advance_fraction'), '.2f')} or lifts "
        f"{fmt(m.get('swing_lift_fraction'), '.2f')} of its range; stride period "
        f"{fmt(m.get('stride_period_s'), '.3f')} s, window {fmt(m.get('window_strides'), '.1f')} "
        f"strides, {fmt(m.get('samples_per_stride'), '.0f')} samples per stride",
    ]
    return lines


GAIT = Part(
    name="gait",
    required=("/legs", "/body", "/contacts", "/muscles"),
    optional=("/neurons",),
    applies=lambda d: "/legs" in d.topics and "/body" in d.topics,
    keys=HEADLINE_KEYS + GAIT_KEYS + BODY_KEYS,
    metrics=_gait_metrics,
    figures=(
        PartFigure("leg_angles", _leg_angles_figure),
        PartFigure("footfall", _footfall_figure),
        PartFigure("relative_phase", _relative_phase_figure),
        PartFigure("limit_cycles", _limit_cycles_figure),
    ),
    table=(TableSection("gait", _gait_headline), TableSection("strides", _stride_lines)),
)


# --------------------------------------------------------------------------------------------
# tripod: the six legs L1..R3
# --------------------------------------------------------------------------------------------


def _tripod_metrics(run: Run) -> dict[str, Any]:
    """The tripod metrics of the headline analysis (``gait.TRIPOD_METRIC_KEYS``), all null
    when a leg is lost (``lost_legs_reason`` says why)."""
    metrics = headline(run).analysis.metrics
    return {k: None if headline(run).lost else metrics[k] for k in gait.TRIPOD_METRIC_KEYS}


def _r_tri_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
    from musclerun import plots

    order, _ = order_series(run)
    lost = (
        " (after a loss: the other legs)"
        if any(e.kind in DAMAGE_KINDS for e in headline(run).all_events)
        else ""
    )
    return plots.r_tri(
        run.walk.analysis,
        to.path,
        r_tri_mean=m.get("r_tri"),
        series=order,
        series_label=f"R_tri, mean over the last stride{lost}",
        headline_s=m.get("headline_window_s"),
        events=event_marks(run),
        title=to.title,
        formats=to.formats,
    )


def _tripod_lines(m: Mapping[str, Any]) -> list[str]:
    """R_tri, TCS and the gait classes, where the metrics hold them."""
    lines = []
    if "r_tri" in m and m.get("lost_legs") and m.get("r_tri") is None:
        lost = ", ".join(str(leg.get("leg")) for leg in m.get("lost_legs") or [])
        lines.append(f"R_tri, TCS, gait classes: undefined ({lost} lost)")
        return lines
    if "r_tri" in m:
        unreliable = m.get("stride_metrics_reliable") is False
        lines += [
            f"R_tri {fmt(m.get('r_tri'))}   R_A {fmt(m.get('r_a'))}   R_B {fmt(m.get('r_b'))}"
            f"   tripod phase {fmt(m.get('tripod_phase_deg'), '.1f')} deg (ideal 180)"
            + (" [UNRELIABLE]" if unreliable else ""),
            f"TCS mean {fmt(m.get('tcs_mean'))} over {fmt(m.get('tcs_steps'), 'd')} steps, "
            f"{fmt(m.get('tcs_qualifying_steps'), 'd')} qualifying (t2 > 0)",
        ]
    if "gait_class_fraction" in m:
        classes = m.get("gait_class_fraction") or {}
        lines.append(
            "gait classes: " + "  ".join(f"{k} {fmt(v, '.2f')}" for k, v in classes.items())
        )
    return lines


TRIPOD = Part(
    name="tripod",
    required=("/legs",),
    applies=lambda d: sorted(d.legs) == sorted(gait.LEGS),
    keys=gait.TRIPOD_METRIC_KEYS,
    metrics=_tripod_metrics,
    builds_on=("gait",),
    figures=(PartFigure("r_tri", _r_tri_figure),),
    table=(TableSection("tripod", _tripod_lines),),
)


# --------------------------------------------------------------------------------------------
# limb: legs without a torso
# --------------------------------------------------------------------------------------------
