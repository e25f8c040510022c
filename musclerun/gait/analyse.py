"""All gait metrics of one run (:func:`analyse_gait`), computed in named stages.

The stages, in order: the stride period from the protraction rhythm
(:func:`_stride_rhythm`), the stance of each leg (:func:`_leg_stance`), the events, strides
and phases of each leg (:func:`_leg_phases`), the relative phases between the legs
(:func:`_between_legs`), the gait label and the legs' coordination
(:func:`_label_and_coordination`), the hexapod's tripod metrics (:func:`_tripod_metrics`),
whether the window supports stride metrics (:func:`_stride_reliability`), and the whole
body's motion and work (:func:`_body_metrics`). Definitions: ``docs/metrics.md``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.gait.classify import Coordination, coordination, gait_label, nearest_template_name
from musclerun.gait.jsonable import to_jsonable
from musclerun.gait.legs import LEGS, TEMPLATE_SETS
from musclerun.gait.motion import body_motion, cost_of_transport, muscle_positive_work
from musclerun.gait.phases import (
    analytic_phase,
    event_phase,
    events,
    relative_phase_matrix_of_phasors,
)
from musclerun.gait.settings import GaitSettings
from musclerun.gait.signals import (
    BoolArray,
    ComplexArray,
    FloatArray,
    IntArray,
    check_shape,
    check_time,
    deg_0_360,
    sample_period,
)
from musclerun.gait.stance import (
    debounce,
    lift_thresholds,
    motion_stance,
    stance_from_contacts,
    stance_from_lift,
)
from musclerun.gait.strides import (
    LegStrides,
    leg_strides,
    median_frequency,
    protraction_frequency,
    protraction_oscillations,
)
from musclerun.gait.tripod import (
    gait_class_fractions,
    r_tri_series_of_phasors,
    tripod_coordination_strength,
    tripod_order,
    tripod_order_of_phasors,
)


class GaitReliabilityWarning(UserWarning):
    """Stride metrics computed from too short a window or too low a sampling rate."""


@dataclass
class GaitAnalysis:
    """Metrics plus the intermediate arrays a plot needs.

    Attributes:
        time_s: sample times [s], shape (n,).
        window: True inside the analysed window, shape (n,).
        stance: stance (True) per leg, shape (n, legs).
        phase_rad: unwrapped event phase per leg [rad], NaN outside first/last touchdown,
            shape (n, legs).
        analytic_phase_rad: unwrapped Hilbert phase of the protraction per leg [rad], NaN at
            the trimmed ends (or everywhere if the stride frequency is unknown), shape
            (n, legs).
        r_tri_series: R_tri in a sliding window (over the whole run, NaN where no phase is
            defined; all NaN unless the legs are the hexapod's ``LEGS``), shape (n,).
        touchdown_idx: per leg, the touchdown sample indices.
        liftoff_idx: per leg, the lift-off sample indices.
        metrics: the JSON-serialisable metrics dict (see :func:`analyse_gait`).
        legs: the leg names, in the order of the per-leg columns.
    """

    time_s: FloatArray
    window: BoolArray
    stance: BoolArray
    phase_rad: FloatArray
    analytic_phase_rad: FloatArray
    r_tri_series: FloatArray
    touchdown_idx: list[IntArray]
    liftoff_idx: list[IntArray]
    metrics: dict[str, Any] = field(default_factory=dict)
    legs: tuple[str, ...] = LEGS


def _window_bounds(t: FloatArray, start_s: float | None, end_s: float | None) -> tuple[int, int]:
    """Index range [i0, i1) of the analysed window; default: the last two thirds of the run."""
    start = t[0] + (t[-1] - t[0]) / 3.0 if start_s is None else float(start_s)
    end = t[-1] if end_s is None else float(end_s)
    if not end > start:
        raise ValueError(f"the window needs end_s > start_s, got start_s={start}, end_s={end}")
    i0 = int(np.searchsorted(t, start, side="left"))
    i1 = int(np.searchsorted(t, end, side="right"))
    if i1 - i0 < 2:
        raise ValueError(
            f"the window [{start}, {end}] s holds {i1 - i0} samples of the run "
            f"[{t[0]}, {t[-1]}] s; it needs at least 2"
        )
    return i0, i1


def _per_leg(legs: Sequence[str], values: Sequence[float] | FloatArray) -> dict[str, float]:
    return {leg: float(v) for leg, v in zip(legs, values, strict=True)}


@dataclass(frozen=True)
class _Reliability:
    window_strides: float
    samples_per_stride: float
    reliable: bool | None
    notes: list[str]


def _stride_reliability(
    window_s: float, dt_s: float, stride_period_s: float, cfg: GaitSettings, coord: Coordination
) -> _Reliability:
    """Whether the window, the sampling rate and the legs' coordination support stride
    metrics (see GaitSettings)."""
    if not (math.isfinite(stride_period_s) and stride_period_s > 0):
        return _Reliability(math.nan, math.nan, None, ["no leg oscillates: no stride period"])
    strides = window_s / stride_period_s
    per_stride = stride_period_s / dt_s
    notes = []
    if strides < cfg.min_window_strides:
        notes.append(
            f"the window ({window_s:.2f} s) spans {strides:.1f} stride periods "
            f"(< {cfg.min_window_strides:g}): stride metrics (R_tri, TCS, phases, duty "
            "factors, gait label) are unreliable"
        )
    if per_stride < cfg.min_samples_per_stride:
        notes.append(
            f"the log rate ({1.0 / dt_s:.3g} Hz) gives {per_stride:.1f} samples per stride "
            f"(< {cfg.min_samples_per_stride:g}; at least "
            f"{cfg.min_samples_per_stride / stride_period_s:.3g} Hz for this gait): event "
            "times are quantised to one sample, stride metrics are unreliable"
        )
    if not coord.coordinated:
        notes.append(
            "the legs do not step together (" + "; ".join(coord.reasons) + "): the stride "
            "metrics describe no common gait"
        )
    return _Reliability(strides, per_stride, not notes, notes)


TRIPOD_METRIC_KEYS: tuple[str, ...] = (
    "r_tri",
    "r_a",
    "r_b",
    "tripod_phase_deg",
    "r_tri_analytic",
    "tcs_mean",
    "tcs_steps",
    "tcs_qualifying_steps",
    "gait_class_fraction",
)  # only for the hexapod's six legs (legs == LEGS)


# --------------------------------------------------------------------------------------------
# the stages of analyse_gait
# --------------------------------------------------------------------------------------------


def _leg_names(legs: Sequence[str]) -> tuple[str, ...]:
    """The leg names as a tuple of strings; one or more, all distinct (else ValueError)."""
    names = tuple(str(leg) for leg in legs)
    if len(names) == 0 or len(set(names)) != len(names):
        raise ValueError(f"legs must be one or more distinct names, got {list(names)}")
    return names


@dataclass(frozen=True)
class _Rhythm:
    """The protraction rhythm (:func:`_stride_rhythm`).

    Attributes:
        protraction_frequency_hz: median protraction frequency of the legs in the window [Hz]
            (NaN when no leg oscillates there).
        stride_period_s: the stride period the reliability checks use [s] (NaN when no leg
            oscillates).
    """

    protraction_frequency_hz: float
    stride_period_s: float


def _stride_rhythm(t: FloatArray, prot: FloatArray, i0: int, i1: int, cfg: GaitSettings) -> _Rhythm:
    """The stride period from the protraction rhythm in the window [i0, i1), else (legs that
    move in a window too short to time them) over the whole record.

    Args:
        t: sample times [s], shape (n,). prot: protraction angle per leg [rad], (n, legs).
    """
    window_oscillations = protraction_oscillations(
        t[i0:i1], prot[i0:i1], cfg.min_oscillation_amplitude_rad
    )
    f_prot = median_frequency(window_oscillations)
    f_rhythm = f_prot
    moving = any(o.amplitude > cfg.min_oscillation_amplitude_rad for o in window_oscillations)
    if not math.isfinite(f_rhythm) and moving:
        f_rhythm = protraction_frequency(t, prot, cfg.min_oscillation_amplitude_rad)
    stride_period = 1.0 / f_rhythm if math.isfinite(f_rhythm) else math.nan
    return _Rhythm(f_prot, stride_period)


@dataclass(frozen=True)
class _Stance:
    """The stance of each leg (:func:`_leg_stance`).

    Attributes:
        stance: True while the foot carries load, shape (n, legs).
        source: ``"contacts"`` or ``"lift"``.
        threshold_N: the contact force threshold [N] (None for the lift).
    """

    stance: BoolArray
    source: str
    threshold_N: float | None


def _leg_stance(
    prot: FloatArray,
    lift: FloatArray,
    contact_force_N: npt.ArrayLike | None,
    contact_threshold_N: float | None,
    mass_kg: float,
    min_samples: int,
    cfg: GaitSettings,
) -> _Stance:
    """Stance per leg: from the contact force and the leg's motion (:func:`motion_stance`;
    symmetric debouncing when both swing criteria are off), or without contact data from
    the lift angle (Schmitt trigger, then debounced).

    Args:
        prot, lift: protraction and lift angle per leg [rad], shape (n, legs).
        contact_force_N: foot normal contact force [N], (n, legs), or None.
        contact_threshold_N: contact threshold [N]; None: the settings' fraction of the body
            weight per leg.
        mass_kg: body mass [kg]. min_samples: shortest stance (lift: also swing) [samples].
    """
    n, n_legs = prot.shape
    if contact_force_N is None:
        low, high = lift_thresholds(
            lift, cfg.lift_low_fraction, cfg.lift_high_fraction, cfg.min_lift_hysteresis_rad
        )
        raw = stance_from_lift(lift, low, high)
        stance = np.stack([debounce(raw[:, j], min_samples) for j in range(n_legs)], axis=1)
        return _Stance(stance, "lift", None)
    contacts = check_shape("contact_force_N", contact_force_N, n, n_legs)
    threshold = (
        float(contact_threshold_N)
        if contact_threshold_N is not None
        else cfg.contact_threshold_fraction * mass_kg * cfg.gravity_m_per_s2 / n_legs
    )
    if cfg.swing_advance_fraction is None and cfg.swing_lift_fraction is None:
        stance = stance_from_contacts(contacts, threshold, min_samples)
    else:
        stance = motion_stance(
            np.nan_to_num(contacts, nan=-np.inf) > threshold,
            prot,
            lift,
            min_samples,
            cfg.swing_advance_fraction,
            cfg.swing_lift_fraction,
            cfg.min_oscillation_amplitude_rad,
        )
    return _Stance(stance, "contacts", threshold)


@dataclass(frozen=True)
class _LegPhases:
    """Events, strides and phases of each leg (:func:`_leg_phases`).

    Attributes:
        touchdown_idx, liftoff_idx: per leg, the event sample indices.
        phase_rad: unwrapped event phase per leg [rad], shape (n, legs).
        strides: per leg, the strides in the window.
        stride_frequency_hz: per leg [Hz] (NaN without a complete stride), shape (legs,).
        analytic_phase_rad: Hilbert phase of the protraction per leg [rad], (n, legs).
    """

    touchdown_idx: list[IntArray]
    liftoff_idx: list[IntArray]
    phase_rad: FloatArray
    strides: list[LegStrides]
    stride_frequency_hz: FloatArray
    analytic_phase_rad: FloatArray


def _leg_phases(t: FloatArray, prot: FloatArray, stance: BoolArray, i0: int, i1: int) -> _LegPhases:
    """Touchdowns and lift-offs, the event phase, the strides in the window [i0, i1) and the
    analytic phase at the legs' median stride frequency."""
    td_idx, lo_idx = events(stance)
    phase = event_phase(t, [t[i] for i in td_idx])
    strides = [leg_strides(t, stance[:, j], i0, i1) for j in range(stance.shape[1])]
    freqs = np.array([s.frequency_hz for s in strides])
    f_stride = float(np.median(freqs[np.isfinite(freqs)])) if np.any(np.isfinite(freqs)) else 0.0
    a_phase = analytic_phase(t, prot, f_stride if f_stride > 0 else math.nan)
    return _LegPhases(td_idx, lo_idx, phase, strides, freqs, a_phase)


@dataclass(frozen=True)
class _BetweenLegs:
    """The phase relations between the legs in the window (:func:`_between_legs`).

    Attributes:
        defined: window samples with every event phase defined, shape (window,).
        defined_fraction: the fraction of such samples.
        phasors: unit phasors exp(i theta) of the event phase (NaN where undefined), over
            the run for the hexapod (its R_tri series), else over the window, (n or window,
            legs).
        window_phasors: those of the window, shape (window, legs).
        mean_rel_rad: circular mean relative phase, row i column j = lead of j over i [rad],
            shape (legs, legs).
        plv: phase-locking values, shape (legs, legs).
    """

    defined: BoolArray
    defined_fraction: float
    phasors: ComplexArray
    window_phasors: ComplexArray
    mean_rel_rad: FloatArray
    plv: FloatArray


def _between_legs(phase_rad: FloatArray, i0: int, i1: int, hexapod: bool) -> _BetweenLegs:
    """Relative phases and phase locking of the event phases in the window [i0, i1); the unit
    phasors are made once for all the phase metrics."""
    w_phase = phase_rad[i0:i1]
    defined = np.all(np.isfinite(w_phase), axis=1)
    defined_fraction = float(np.count_nonzero(defined) / defined.size) if defined.size else 0.0
    phasors = np.exp(1j * (phase_rad if hexapod else w_phase))
    w_phasors = phasors[i0:i1] if hexapod else phasors
    mean_rel, plv = relative_phase_matrix_of_phasors(w_phasors)
    return _BetweenLegs(defined, defined_fraction, phasors, w_phasors, mean_rel, plv)


@dataclass(frozen=True)
class _Label:
    """The gait label and the coordination behind it (:func:`_label_and_coordination`).

    Attributes:
        coordination: whether the legs step together.
        label: the gait label; distance_rad: to the nearest template [rad];
        distances_rad: {template: distance [rad]}; max_distance_rad: the label radius [rad];
        reason: why no template label (None when labelled).
    """

    coordination: Coordination
    label: str
    distance_rad: float
    distances_rad: dict[str, float]
    max_distance_rad: float
    reason: str | None


def _label_and_coordination(
    legs: tuple[str, ...], between: _BetweenLegs, freqs: FloatArray, cfg: GaitSettings
) -> _Label:
    """The legs' coordination (:func:`coordination`) and the gait label of their phases
    leading the first leg (:func:`gait_label`, the template set of the leg count)."""
    coord = coordination(
        legs, between.plv, freqs, cfg.min_phase_locking, cfg.max_stride_frequency_deviation
    )
    label, distance, distances, max_distance, reason = gait_label(
        between.mean_rel_rad[0], coord, cfg, TEMPLATE_SETS.get(len(legs)), len(legs)
    )
    return _Label(coord, label, distance, distances, max_distance, reason)


def _tripod_metrics(
    t: FloatArray,
    stance: BoolArray,
    analytic_phase_rad: FloatArray,
    between: _BetweenLegs,
    i0: int,
    i1: int,
) -> dict[str, Any]:
    """The hexapod's ``TRIPOD_METRIC_KEYS`` over the window [i0, i1): R_tri, R_A, R_B and the
    tripod phase of the event phase, R_tri of the analytic phase, TCS and the gait classes."""
    order = tripod_order_of_phasors(
        between.window_phasors[between.defined], between.defined_fraction
    )
    order_analytic = tripod_order(analytic_phase_rad[i0:i1])
    tcs = tripod_coordination_strength(t, stance, float(t[i0]), float(t[i1 - 1]))
    return {
        "r_tri": order.r_tri,
        "r_a": order.r_a,
        "r_b": order.r_b,
        "tripod_phase_deg": deg_0_360(order.tripod_phase_rad),
        "r_tri_analytic": (order_analytic.r_tri if order_analytic.defined_fraction > 0 else None),
        "tcs_mean": tcs.mean,
        "tcs_steps": tcs.steps,
        "tcs_qualifying_steps": tcs.qualifying_steps,
        "gait_class_fraction": gait_class_fractions(stance[i0:i1]),
    }


def _stride_metrics(
    legs: tuple[str, ...],
    window_s: list[float],
    stance: _Stance,
    min_samples: int,
    cfg: GaitSettings,
    rhythm: _Rhythm,
    rel: _Reliability,
    phases: _LegPhases,
    between: _BetweenLegs,
    lab: _Label,
    tripod: dict[str, Any],
) -> dict[str, Any]:
    """The metrics of the legs, in the documented order (tripod keys only when ``tripod``
    holds them)."""
    hexapod = bool(tripod)
    strides, mean_rel, plv = phases.strides, between.mean_rel_rad, between.plv
    contacts = stance.threshold_N is not None
    return {
        "legs": list(legs),
        "window_s": window_s,
        "stance_source": stance.source,
        "contact_threshold_N": stance.threshold_N,
        "min_phase_samples": min_samples,
        "swing_advance_fraction": cfg.swing_advance_fraction if contacts else None,
        "swing_lift_fraction": cfg.swing_lift_fraction if contacts else None,
        "protraction_frequency_hz": rhythm.protraction_frequency_hz,
        "stride_period_s": rhythm.stride_period_s,
        "window_strides": rel.window_strides,
        "samples_per_stride": rel.samples_per_stride,
        "stride_metrics_reliable": rel.reliable,
        "stride_metrics_notes": rel.notes,
        "phase_defined_fraction": between.defined_fraction,
        **{k: tripod[k] for k in TRIPOD_METRIC_KEYS[:8] if hexapod},
        "gait_label": lab.label,
        "gait_label_reason": lab.reason,
        "nearest_template": nearest_template_name(lab.distances_rad),
        "template_distance_rad": lab.distance_rad,
        "template_label_max_distance_rad": lab.max_distance_rad,
        "template_distances_rad": lab.distances_rad,
        **({"gait_class_fraction": tripod["gait_class_fraction"]} if hexapod else {}),
        "stride_frequency_hz": _per_leg(legs, phases.stride_frequency_hz),
        "stride_count": {leg: int(s.periods_s.size) for leg, s in zip(legs, strides, strict=True)},
        "duty_factor": _per_leg(legs, [s.duty_factor_median for s in strides]),
        "duty_factor_mean": _per_leg(legs, [s.duty_factor_mean for s in strides]),
        "relative_phase_deg": _per_leg(legs, [deg_0_360(x) for x in mean_rel[0]]),
        "plv": _per_leg(legs, plv[0]),
        "phase_locking": _per_leg(legs, lab.coordination.phase_locking),
        "relative_phase_matrix_deg": [[deg_0_360(x) for x in row] for row in mean_rel],
        "plv_matrix": plv,
    }


def _body_metrics(
    t: FloatArray,
    i0: int,
    i1: int,
    body_position_m: npt.ArrayLike | None,
    body_quat_wxyz: npt.ArrayLike | None,
    force_N: npt.ArrayLike | None,
    velocity_m_per_s: npt.ArrayLike | None,
    mass_kg: float,
    body_length_m: float,
    cfg: GaitSettings,
) -> dict[str, Any]:
    """The whole body in the window [i0, i1): torso motion (:func:`body_motion`), positive
    muscle work and the cost of transport (NaN where the inputs are None)."""
    n = t.size
    motion: dict[str, float] = {}
    if body_position_m is not None and body_quat_wxyz is not None:
        pos = check_shape("body_position_m", body_position_m, n, 3)
        quat = check_shape("body_quat_wxyz", body_quat_wxyz, n, 4)
        motion = body_motion(t[i0:i1], pos[i0:i1], quat[i0:i1])
    work = math.nan
    if force_N is not None and velocity_m_per_s is not None:
        f = check_shape("force_N", force_N, n, None)
        v = check_shape("velocity_m_per_s", velocity_m_per_s, n, f.shape[1])
        work = muscle_positive_work(t[i0:i1], f[i0:i1], v[i0:i1])
    speed = motion.get("forward_speed_m_per_s", math.nan)
    distance_m = motion.get("forward_distance_m", math.nan)
    return {
        "forward_distance_m": distance_m,
        "forward_speed_m_per_s": speed,
        "forward_speed_body_lengths_per_s": speed / body_length_m,
        "heading_drift_deg_per_s": motion.get("heading_drift_deg_per_s", math.nan),
        "heading_change_deg": motion.get("heading_change_deg", math.nan),
        "lateral_drift_m": motion.get("lateral_drift_m", math.nan),
        "muscle_work_J": work,
        "min_travel_m": cfg.min_travel_body_lengths * body_length_m,
        "cost_of_transport": cost_of_transport(
            work,
            mass_kg,
            distance_m,
            cfg.gravity_m_per_s2,
            min_distance_m=cfg.min_travel_body_lengths * body_length_m,
        ),
    }


def analyse_gait(
    time_s: npt.ArrayLike,
    protraction_rad: npt.ArrayLike,
    lift_rad: npt.ArrayLike,
    contact_force_N: npt.ArrayLike | None,
    body_position_m: npt.ArrayLike | None,
    body_quat_wxyz: npt.ArrayLike | None,
    force_N: npt.ArrayLike | None,
    velocity_m_per_s: npt.ArrayLike | None,
    mass_kg: float,
    body_length_m: float,
    start_s: float | None = None,
    end_s: float | None = None,
    contact_threshold_N: float | None = None,
    settings: GaitSettings | None = None,
    legs: Sequence[str] = LEGS,
) -> GaitAnalysis:
    """All gait metrics of one run of a robot with any legs, plus the arrays behind them
    (the metrics dict is ``result.metrics``; every key is defined in ``docs/metrics.md``).

    Per-leg arrays have the shape (n, len(legs)), in the order of ``legs`` (the leg names,
    at least one; default the hexapod's ``LEGS``). Relative phases are taken
    against the first leg. The tripod metrics (``TRIPOD_METRIC_KEYS``) are computed only
    when ``legs`` is the hexapod's ``LEGS``; otherwise those keys are absent. The gait label
    uses the template set of the leg count (``TEMPLATE_SETS``, legs in its role order);
    without one it is ``"unclassified"`` when every phase is defined (``"none"``
    otherwise), with no template distances.

    Args:
        time_s: sample times [s], shape (n,), uniformly sampled (typically 100 Hz).
        protraction_rad: protraction angle per leg [rad], positive = foot forward, (n, len(legs)).
        lift_rad: lift angle per leg [rad], positive = foot raised, (n, len(legs)).
        contact_force_N: foot normal contact force [N], (n, len(legs)); None = stance from the lift
            angle (Schmitt trigger, see :class:`GaitSettings`).
        body_position_m: torso position [m], (n, 3), z up; None = no body metrics.
        body_quat_wxyz: torso orientation (w, x, y, z), (n, 4); forward is local +x.
        force_N: muscle forces [N], negative = pulling, (n, m); None = no work metrics.
        velocity_m_per_s: muscle length rates ds/dt [m/s], (n, m).
        mass_kg: body mass [kg]. body_length_m: body length [m].
        start_s, end_s: analysed window [s]; default: the last two thirds of the run.
        contact_threshold_N: stance threshold [N]; default ``settings.contact_threshold_fraction
            * mass_kg * g / 6`` (5 % of the body weight per leg; :func:`analyse_gait`
            divides by its number of legs).
        settings: tuning (:class:`GaitSettings`).
        legs: the leg names, in the order of the per-leg columns.

    Returns:
        A dict (NaN -> None; legs in ``legs`` order; ``{leg: ...}`` dicts keyed by leg name):

        - ``legs``: the leg order; ``window_s``: [first, last] sample time of the window [s];
          ``stance_source``: 'contacts' or 'lift'; ``contact_threshold_N`` (None for lift);
          ``min_phase_samples``: shortest stance (lift: also swing) [samples];
          ``swing_advance_fraction``, ``swing_lift_fraction``: a contact gap is a swing
          when the leg moves forward (against its stance direction) or its foot rises by at
          least this fraction of its range (:func:`swing_gaps`; None for lift or when
          unused); ``protraction_frequency_hz``: median protraction frequency in the window
          [Hz]; ``stride_period_s``: the stride period these use [s];
          ``window_strides``, ``samples_per_stride``, ``stride_metrics_reliable``,
          ``stride_metrics_notes``: whether window and log rate support stride metrics
          (a :class:`GaitReliabilityWarning` is emitted when not);
          ``phase_defined_fraction``: window fraction with all six event phases defined.
        - ``r_tri``, ``r_a``, ``r_b``: order parameters [0, 1] from the event phase (0 if the
          phase is never defined); ``tripod_phase_deg``: mean arg Z_A - arg Z_B in
          [0, 360), ideal 180; ``r_tri_analytic``: R_tri from the Hilbert phase (check).
        - ``tcs_mean`` [0, 1], ``tcs_steps``, ``tcs_qualifying_steps`` (t2 > 0): see
          :func:`tripod_coordination_strength`.
        - ``gait_label``: 'tripod', 'tetrapod', 'wave', 'unclassified' (farther than
          ``template_label_max_distance_rad`` from every template) or 'none' (a phase
          undefined); ``nearest_template``; ``template_distance_rad``: RMS circular distance
          to it; ``template_distances_rad``: {template: distance} (see
          :func:`template_distance`).
        - ``gait_class_fraction``: {tripod, tetrapod, grounded, airborne, other} fractions.
        - ``stride_frequency_hz``, ``stride_count``, ``duty_factor`` (median per stride),
          ``duty_factor_mean``: {leg: ...}.
        - ``relative_phase_deg``: {leg: circular mean phase lead over L1 in [0, 360)};
          ``plv``: {leg: PLV vs L1}; ``relative_phase_matrix_deg``: 6x6, row i column j =
          lead of j over i; ``plv_matrix``: 6x6.
        - ``forward_distance_m``, ``forward_speed_m_per_s``,
          ``forward_speed_body_lengths_per_s``, ``lateral_drift_m`` (positive = left),
          ``heading_drift_deg_per_s`` (positive = turning left), ``heading_change_deg``: see
          :func:`body_motion`.
        - ``muscle_work_J``: positive muscle work in the window (:func:`muscle_positive_work`);
          ``min_travel_m``: shortest forward distance with a cost of transport [m];
          ``cost_of_transport``: work / (mass g |forward distance|), None below it.
    """
    cfg = GaitSettings() if settings is None else settings
    legs = _leg_names(legs)
    hexapod = legs == LEGS
    t = check_time(time_s)
    prot = check_shape("protraction_rad", protraction_rad, t.size, len(legs))
    lift = check_shape("lift_rad", lift_rad, t.size, len(legs))
    if mass_kg <= 0 or body_length_m <= 0:
        raise ValueError(
            f"mass_kg and body_length_m must be > 0, got {mass_kg} kg and {body_length_m} m"
        )
    i0, i1 = _window_bounds(t, start_s, end_s)
    dt = sample_period(t)
    min_samples = max(1, int(round(cfg.min_phase_s / dt)))

    rhythm = _stride_rhythm(t, prot, i0, i1, cfg)
    stance = _leg_stance(
        prot, lift, contact_force_N, contact_threshold_N, mass_kg, min_samples, cfg
    )
    phases = _leg_phases(t, prot, stance.stance, i0, i1)
    between = _between_legs(phases.phase_rad, i0, i1, hexapod)
    lab = _label_and_coordination(legs, between, phases.stride_frequency_hz, cfg)
    tripod = (
        _tripod_metrics(t, stance.stance, phases.analytic_phase_rad, between, i0, i1)
        if hexapod
        else {}
    )
    window_length_s = float(t[i1 - 1] - t[i0])
    rel = _stride_reliability(window_length_s, dt, rhythm.stride_period_s, cfg, lab.coordination)
    for note in rel.notes if rel.reliable is False else []:
        warnings.warn(note, GaitReliabilityWarning, stacklevel=2)
    metrics = _stride_metrics(
        legs,
        [float(t[i0]), float(t[i1 - 1])],
        stance,
        min_samples,
        cfg,
        rhythm,
        rel,
        phases,
        between,
        lab,
        tripod,
    )
    metrics.update(
        _body_metrics(
            t,
            i0,
            i1,
            body_position_m,
            body_quat_wxyz,
            force_N,
            velocity_m_per_s,
            mass_kg,
            body_length_m,
            cfg,
        )
    )

    window = np.zeros(t.size, dtype=bool)
    window[i0:i1] = True
    r_tri = (
        r_tri_series_of_phasors(t, between.phasors, cfg.r_tri_window_s)
        if hexapod
        else np.full(t.size, np.nan)
    )
    return GaitAnalysis(
        time_s=t,
        window=window,
        stance=stance.stance,
        phase_rad=phases.phase_rad,
        analytic_phase_rad=phases.analytic_phase_rad,
        r_tri_series=r_tri,
        touchdown_idx=phases.touchdown_idx,
        liftoff_idx=phases.liftoff_idx,
        metrics=to_jsonable(metrics),
        legs=legs,
    )
