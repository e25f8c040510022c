"""The ``robustness`` part: survival, pushes, damage and obstacles of a robot with a torso."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun import gait
from musclerun.analysis import series
from musclerun.analysis.environment import (
    ENVIRONMENT_RECORD,
    EVENTS_RECORD,
    OBSTACLE_CONTACT_FRACTION,
    Torso,
    json_record,
    torso,
    torso_up_z,
)
from musclerun.analysis.part import (
    AnalysisError,
    FigureTarget,
    Part,
    PartFigure,
    Run,
    TableSection,
    analyse_walk,
    fmt,
)
from musclerun.analysis.walking import GAIT, TRIPOD, event_marks, order_series
from musclerun.errors import LogFormatError

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

# The reference of an event: at most REFERENCE_STRIDES stride periods before it, inside the
# analysed window and after the previous event; no reference (null metrics) under
# MIN_REFERENCE_STRIDES.
REFERENCE_STRIDES = 4.0
MIN_REFERENCE_STRIDES = 3.0
# Recovery band around the pre-push means: speed within +-SPEED_BAND_FRACTION of the mean
# (at least +-MIN_SPEED_BAND_BODY_LENGTHS_PER_S body lengths/s), coordination within
# +-COORDINATION_BAND, both for RECOVERY_HOLD_STRIDES stride periods without a break.
SPEED_BAND_FRACTION = 0.25
MIN_SPEED_BAND_BODY_LENGTHS_PER_S = 0.05
COORDINATION_BAND = 0.1
RECOVERY_HOLD_STRIDES = 2.0
RESPONSE_STRIDES = 5.0  # the peaks of a push response: over this many strides from the push
DAMAGE_SETTLE_STRIDES = 2.0  # the after-damage window starts this many strides after it
MIN_SEGMENT_STRIDES = 2.0  # before/after windows (damage, obstacles) of at least this length
APPROACH_STRIDES = 2.0  # the approach to an obstacle: this many strides before the contact
OBSTACLE_SETTLE_STRIDES = 1.0  # what followed: from this many strides after the contact
STOP_SPEED_FRACTION = 0.2  # stopped / reversed: below / beyond this fraction of the approach
COORDINATION_R_TRI = "r_tri"  # six legs L1..R3: the tripod order
COORDINATION_PATTERN = "phase_pattern"  # other legs: the order of the pre-event phase pattern


def sliding_mean(x: FloatArray, half: int) -> FloatArray:
    """Mean of the finite values of ``x`` in a centred window of ``2 half + 1`` samples;
    NaN where fewer than half of the window's samples are finite; shape (n,)."""
    ok = np.isfinite(x)
    kernel = np.ones(2 * half + 1)
    total = np.convolve(np.where(ok, x, 0.0), kernel, mode="same")
    count = np.convolve(ok.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count >= kernel.size / 2, total / np.maximum(count, 1.0), np.nan)


def phase_order(phase_rad: FloatArray, offsets_rad: npt.ArrayLike) -> FloatArray:
    """Instantaneous order of a phase pattern, ``|mean_j exp(i (theta_j - o_j))|`` [1]:
    1 when every leg keeps its offset ``o_j`` (up to a common phase); NaN where a phase is
    undefined. With the tripod offsets (0 for L1, R2, L3; pi for R1, L2, R3) it is R_tri's
    instantaneous value. Shapes (n, legs), (legs,) -> (n,)."""
    o = np.asarray(offsets_rad, dtype=float)
    return np.asarray(np.abs(np.mean(np.exp(1j * (phase_rad - o)), axis=1)), dtype=float)


def _pattern_offsets(phase_rad: FloatArray) -> FloatArray:
    """Circular mean of each leg's phase lead over the first leg, over the given samples."""
    diff = phase_rad - phase_rad[:, :1]
    out = np.full(phase_rad.shape[1], np.nan)
    for j in range(phase_rad.shape[1]):
        d = diff[:, j][np.isfinite(diff[:, j])]
        if d.size:
            out[j] = float(np.angle(np.mean(np.exp(1j * d))))
    return out


def _survival(tor: Torso) -> dict[str, Any]:
    """Survival over the whole run (flip or collapse), and how far and fast before failure."""
    t, pos = tor.time_s, tor.position_m
    last = tor.end - 1
    distance = math.nan
    speed = math.nan
    if last >= 1:
        distance = float(np.linalg.norm(pos[last, :2] - pos[0, :2]))
        speed = distance / float(t[last] - t[0])
    return {
        "survived": tor.failure is None,
        "failure_kind": tor.failure_kind,
        "failure_time_s": None if tor.failure is None else float(t[tor.failure]),
        "distance_before_failure_m": distance,
        "speed_before_failure_m_per_s": speed,
        "nominal_height_m": tor.nominal_height_m,
        "min_height_m": float(np.min(tor.height_m)),
        "min_up_z": float(np.min(tor.up_z)),
    }


def _event_bounds(events: Sequence[Mapping[str, Any]]) -> list[tuple[float, float]]:
    """(start, end) [s] of each applied event: a push lasts its duration, damage an instant."""
    bounds = []
    for e in events:
        if e.get("applied") and e.get("applied_at_s") is not None:
            start = float(e["applied_at_s"])
            bounds.append((start, start + float(e.get("duration_s") or 0.0)))
    return bounds


def _previous_end(bounds: Sequence[tuple[float, float]], time_s: float) -> float:
    """The end of the last event that started before ``time_s`` (-inf when none)."""
    return max((e for s, e in bounds if s < time_s - 1e-9), default=-math.inf)


def _next_start(bounds: Sequence[tuple[float, float]], time_s: float) -> float:
    """The start of the first event after ``time_s`` (+inf when none)."""
    return min((s for s, _ in bounds if s > time_s + 1e-9), default=math.inf)


def _mean_heading(tor: Torso, i0: int, i1: int) -> float:
    """Mean unwrapped heading [rad] over samples i0..i1-1."""
    return float(np.mean(tor.heading_rad[i0:i1]))


def _finite_mean(x: FloatArray) -> float:
    """Mean of the finite values (NaN when none)."""
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if x.size else math.nan


def _coordination_name(tripod_offsets_rad: FloatArray | None) -> str:
    return COORDINATION_R_TRI if tripod_offsets_rad is not None else COORDINATION_PATTERN


PUSH_KEYS: tuple[str, ...] = (
    "time_s",
    "applied",
    "applied_at_s",
    "impulse_N_s",
    "duration_s",
    "reference_s",
    "coordination",
    "speed_before_m_per_s",
    "coordination_before",
    "speed_band_m_per_s",
    "coordination_band",
    "peak_lateral_deviation_m",
    "peak_heading_change_deg",
    "peak_tilt_deg",
    "peak_speed_change_fraction",
    "min_coordination",
    "recovered",
    "recovery_time_s",
)


def _push_response(
    tor: Torso,
    phase_rad: FloatArray,
    tripod_offsets_rad: FloatArray | None,
    time_s: float,
    duration_s: float,
    reference_start_s: float,
    until_s: float = math.inf,
) -> dict[str, Any]:
    """The response of the torso and the gait to a push at ``time_s`` (see docs/metrics.md).

    Args:
        tor: the torso over the whole run.
        phase_rad: event phase per leg [rad], shape (n, legs).
        tripod_offsets_rad: the tripod offsets for the six legs L1..R3 (coordination = R_tri),
            None for other legs (coordination = the order of the pre-push phase pattern).
        time_s: the push's start [s]; duration_s: how long it acts [s].
        reference_start_s: the earliest start of the reference window [s].
        until_s: the next event [s]: the response and the recovery stop there.

    Returns:
        The push keys from ``reference_s`` on (``PUSH_KEYS``); null where undefined.
    """
    out: dict[str, Any] = {k: None for k in PUSH_KEYS[5:]}
    out["coordination"] = _coordination_name(tripod_offsets_rad)
    t, half = tor.time_s, tor.half
    if half < 1:
        return out
    ref0 = max(reference_start_s, time_s - tor.strides(REFERENCE_STRIDES), float(t[0]))
    if time_s - ref0 < tor.strides(MIN_REFERENCE_STRIDES) - 1e-9:
        return out
    i_ref0, i_push = tor.index(ref0), tor.index(time_s)
    out["reference_s"] = [ref0, time_s]
    offsets = (
        tripod_offsets_rad
        if tripod_offsets_rad is not None
        else _pattern_offsets(phase_rad[i_ref0 : max(i_ref0 + 1, i_push - 2 * half)])
    )
    coord = sliding_mean(phase_order(phase_rad, offsets), half)
    speed = tor.speed
    # the centres of the one-stride windows inside the reference; for the coordination they
    # end a stride earlier: a phase is interpolated up to the next touchdown, after the push
    v_ref = _finite_mean(speed[i_ref0 + half : i_push - half + 1])
    c_ref = _finite_mean(coord[i_ref0 + half : i_push - 3 * half + 1])
    band = max(SPEED_BAND_FRACTION * v_ref, MIN_SPEED_BAND_BODY_LENGTHS_PER_S * tor.body_length_m)
    out.update(
        {
            "speed_before_m_per_s": v_ref,
            "coordination_before": c_ref,
            "speed_band_m_per_s": band,
            "coordination_band": COORDINATION_BAND,
        }
    )

    # peaks: from the push over RESPONSE_STRIDES strides (or until the next event)
    i_resp = min(tor.index(min(time_s + tor.strides(RESPONSE_STRIDES), until_s)), t.size)
    resp = slice(i_push, max(i_push + 1, i_resp))
    xy = tor.position_m[:, :2]
    velocity = (xy[i_push] - xy[i_ref0]) / (t[i_push] - t[i_ref0])
    heading = _mean_heading(tor, i_ref0, i_push)
    normal = np.array([-math.sin(heading), math.cos(heading)])
    expected = xy[i_push] + np.outer(t[resp] - t[i_push], velocity)
    lateral = (xy[resp] - expected) @ normal
    turn = tor.heading_rad[resp] - heading
    out["peak_lateral_deviation_m"] = float(lateral[np.argmax(np.abs(lateral))])
    out["peak_heading_change_deg"] = math.degrees(float(turn[np.argmax(np.abs(turn))]))
    out["peak_tilt_deg"] = math.degrees(
        float(np.max(np.arccos(np.clip(tor.up_z[resp], -1.0, 1.0))))
    )
    dev = np.abs(speed[resp] - v_ref)
    if v_ref > 0 and np.isfinite(dev).any():
        out["peak_speed_change_fraction"] = float(np.nanmax(dev)) / v_ref
    if np.isfinite(coord[resp]).any():
        out["min_coordination"] = float(np.nanmin(coord[resp]))

    # recovery: from the end of the push, both in the band for RECOVERY_HOLD_STRIDES
    if not (math.isfinite(v_ref) and math.isfinite(c_ref)):
        return out
    ok = (np.abs(speed - v_ref) <= band) & (np.abs(coord - c_ref) <= COORDINATION_BAND)
    ok[min(tor.end, tor.index(until_s)) :] = False
    hold = int(round(tor.strides(RECOVERY_HOLD_STRIDES) / float(np.median(np.diff(t)))))
    start = tor.index(time_s + duration_s)
    ok = ok[start:]
    out["recovered"] = False
    if ok.size > hold:
        runs = np.convolve(ok.astype(int), np.ones(hold + 1, dtype=int), mode="valid")
        full = np.nonzero(runs == hold + 1)[0]
        if full.size:
            out["recovered"] = True
            out["recovery_time_s"] = float(t[start + full[0]]) - time_s
    return out


def _push(
    tor: Torso,
    phase_rad: FloatArray,
    tripod_offsets_rad: FloatArray | None,
    event: Mapping[str, Any],
    bounds: Sequence[tuple[float, float]],
    window_start_s: float,
) -> dict[str, Any]:
    """One push of the ``musclerun.events`` record and its response."""
    out: dict[str, Any] = {
        "time_s": event.get("time_s"),
        "applied": bool(event.get("applied")),
        "applied_at_s": event.get("applied_at_s"),
        "impulse_N_s": event.get("impulse_N_s"),
        "duration_s": event.get("duration_s"),
    }
    if out["applied"] and out["applied_at_s"] is not None:
        at = float(out["applied_at_s"])
        out.update(
            _push_response(
                tor,
                phase_rad,
                tripod_offsets_rad,
                at,
                float(out["duration_s"] or 0.0),
                max(window_start_s, _previous_end(bounds, at)),
                _next_start(bounds, at),
            )
        )
    else:
        out.update({k: None for k in PUSH_KEYS[5:]})
        out["coordination"] = _coordination_name(tripod_offsets_rad)
    return out


SEGMENT_KEYS: tuple[str, ...] = (
    "window_s",
    "forward_speed_m_per_s",
    "heading_drift_deg_per_s",
    "lateral_drift_m",
    "stepping_legs",
    "stride_frequency_hz",
    "duty_factor",
    "plv_mean",
    "r_tri",
    "gait_label",
    "stride_metrics_reliable",
)


def _segment(run: Run, start_s: float, end_s: float) -> dict[str, Any] | None:
    """Gait and motion over [start_s, end_s] (:func:`musclerun.gait.analyse_gait` there);
    None when the span is shorter than ``MIN_SEGMENT_STRIDES`` strides."""
    walk = run.walk
    period = walk.analysis.metrics.get("stride_period_s")
    if period is None or not end_s - start_s >= MIN_SEGMENT_STRIDES * float(period) - 1e-9:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gait.GaitReliabilityWarning)
        try:
            ga = analyse_walk(run, start_s, end_s)
        except AnalysisError:
            return None
    m = ga.metrics
    stepping = [leg for leg in walk.legs if (m["stride_count"].get(leg) or 0) >= 1]
    freqs = [m["stride_frequency_hz"][leg] for leg in stepping]
    duties = [m["duty_factor"][leg] for leg in stepping if m["duty_factor"][leg] is not None]
    plv = np.array(m["plv_matrix"], dtype=float)
    pairs = plv[np.triu_indices(plv.shape[0], k=1)]
    pairs = pairs[np.isfinite(pairs)]
    return {
        "window_s": m["window_s"],
        "forward_speed_m_per_s": m["forward_speed_m_per_s"],
        "heading_drift_deg_per_s": m["heading_drift_deg_per_s"],
        "lateral_drift_m": m["lateral_drift_m"],
        "stepping_legs": stepping,
        "stride_frequency_hz": float(np.median(freqs)) if freqs else None,
        "duty_factor": float(np.mean(duties)) if duties else None,
        "plv_mean": float(np.mean(pairs)) if pairs.size else None,
        "r_tri": m.get("r_tri"),
        "gait_label": m["gait_label"],
        "stride_metrics_reliable": m["stride_metrics_reliable"],
    }


def _difference(after: Mapping[str, Any] | None, before: Mapping[str, Any] | None, key: str) -> Any:
    a = after.get(key) if after else None
    b = before.get(key) if before else None
    return a - b if a is not None and b is not None else None


def _damage(
    run: Run,
    tor: Torso,
    event: Mapping[str, Any],
    bounds: Sequence[tuple[float, float]],
) -> dict[str, Any]:
    """One damage event of the ``musclerun.events`` record, the gait before and after."""
    out: dict[str, Any] = {
        "time_s": event.get("time_s"),
        "kind": event.get("kind"),
        "leg": event.get("leg"),
        "applied": bool(event.get("applied")),
        "applied_at_s": event.get("applied_at_s"),
        "muscles": event.get("muscles"),
        "before": None,
        "after": None,
    }
    if out["applied"] and out["applied_at_s"] is not None:
        at = float(out["applied_at_s"])
        t = tor.time_s
        alive = float(t[tor.end - 1])  # the last sample before the failure
        before0 = max(run.start_s, _previous_end(bounds, at))
        after0 = at + tor.strides(DAMAGE_SETTLE_STRIDES)
        after1 = min(run.end_s, _next_start(bounds, at), alive)
        out["before"] = _segment(run, before0, min(at, run.end_s, alive))
        out["after"] = _segment(run, after0, after1) if math.isfinite(after0) else None
    out["speed_change_m_per_s"] = _difference(out["after"], out["before"], "forward_speed_m_per_s")
    out["heading_drift_change_deg_per_s"] = _difference(
        out["after"], out["before"], "heading_drift_deg_per_s"
    )
    return out


OBSTACLE_KEYS: tuple[str, ...] = (
    "name",
    "kind",
    "near_face_x_m",
    "size_m",
    "mass_kg",
    "contact_threshold_N",
    "first_contact_s",
    "torso_x_at_contact_m",
    "max_contact_force_N",
    "approach_speed_m_per_s",
    "speed_after_m_per_s",
    "heading_change_deg",
    "stopped",
    "reversed",
    "displacement_m",
)


def _obstacle(
    tor: Torso,
    name: str,
    info: Mapping[str, Any],
    force_N: FloatArray,
    position_m: FloatArray,
    threshold_N: float,
) -> dict[str, Any]:
    """The first contact with one obstacle and what followed (see docs/metrics.md)."""
    t, xy = tor.time_s, tor.position_m[:, :2]
    out: dict[str, Any] = {k: None for k in OBSTACLE_KEYS}
    out.update(
        {
            "name": name,
            "kind": info.get("kind"),
            "near_face_x_m": info.get("near_face_x_m"),
            "size_m": info.get("size_m"),
            "mass_kg": info.get("mass_kg"),
            "contact_threshold_N": threshold_N,
            "max_contact_force_N": float(np.max(force_N)),
            "displacement_m": (position_m[-1] - position_m[0]).tolist(),
        }
    )
    touching = np.nonzero(force_N > threshold_N)[0]
    if touching.size == 0:
        return out
    ic = int(touching[0])
    out["first_contact_s"] = float(t[ic])
    out["torso_x_at_contact_m"] = float(tor.position_m[ic, 0])
    if tor.half < 1:
        return out
    approach0 = float(t[ic]) - tor.strides(APPROACH_STRIDES)
    if approach0 < t[0] - 1e-9:
        return out
    ia = tor.index(approach0)
    heading = _mean_heading(tor, ia, ic + 1)
    u = np.array([math.cos(heading), math.sin(heading)])
    approach = float((xy[ic] - xy[ia]) @ u) / float(t[ic] - t[ia])
    out["approach_speed_m_per_s"] = approach
    i0 = tor.index(float(t[ic]) + tor.strides(OBSTACLE_SETTLE_STRIDES))
    i1 = tor.end - 1
    if i1 <= i0 or t[i1] - t[i0] < tor.strides(MIN_SEGMENT_STRIDES) - 1e-9:
        return out
    span = float(t[i1] - t[i0])
    after = float((xy[i1] - xy[i0]) @ u) / span
    out["speed_after_m_per_s"] = after
    last = tor.index(float(t[i1]) - tor.strides(1.0))
    out["heading_change_deg"] = math.degrees(_mean_heading(tor, last, i1 + 1) - heading)
    if approach > 0:
        net = float(np.linalg.norm(xy[i1] - xy[i0])) / span
        out["stopped"] = net < STOP_SPEED_FRACTION * approach
        out["reversed"] = after < -STOP_SPEED_FRACTION * approach
    return out


def _obstacles(run: Run, tor: Torso, world: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Each obstacle of ``/obstacles``, with its world record where the log has one."""
    stream = run.streams.get("/obstacles")
    if stream is None:
        return []
    infos = {str(o.get("name")): o for o in world.get("obstacles") or []}
    threshold = OBSTACLE_CONTACT_FRACTION * run.walk.mass_kg * gait.GRAVITY_M_PER_S2
    force, position = stream.fields["contact_force"], stream.fields["position"]
    return [
        _obstacle(
            tor,
            name,
            infos.get(name, {}),
            force[:, k],
            position[:, 3 * k : 3 * k + 3],
            threshold,
        )
        for k, name in enumerate(stream.names)
    ]


def _robustness_metrics(run: Run) -> dict[str, Any]:
    """Survival over the whole run; each push, damage and obstacle of the log."""
    record = json_record(run.log, ENVIRONMENT_RECORD, {})
    world = (record.get("world") or {}) if isinstance(record, Mapping) else {}
    events = json_record(run.log, EVENTS_RECORD, [])
    if not isinstance(events, list):
        raise LogFormatError(f"{run.log.path}: metadata {EVENTS_RECORD}.json is not a list")
    tor = torso(run, world)
    walk = run.walk
    phase = walk.analysis.phase_rad
    tripod = (
        np.array([0.0 if leg in gait.TRIPOD_A else math.pi for leg in walk.legs])
        if walk.legs == gait.LEGS
        else None
    )
    bounds = _event_bounds(events)
    return {
        **_survival(tor),
        "pushes": [
            _push(tor, phase, tripod, e, bounds, run.start_s)
            for e in events
            if e.get("kind") == "push"
        ],
        "damage": [
            _damage(run, tor, e, bounds)
            for e in events
            if e.get("kind") in ("amputate", "paralyse")
        ],
        "obstacles": _obstacles(run, tor, world),
    }


def _survival_line(m: Mapping[str, Any]) -> str:
    nominal = m.get("nominal_height_m")
    low = m.get("min_height_m")
    ratio = low / nominal if low is not None and nominal else None
    state = (
        "survived"
        if m.get("survived")
        else f"FAILED ({m.get('failure_kind')}) at {fmt(m.get('failure_time_s'), '.2f')} s"
    )
    return (
        f"robustness: {state}; {fmt(m.get('distance_before_failure_m'), '.3f')} m at "
        f"{fmt(m.get('speed_before_failure_m_per_s'), '.4f')} m/s from the start; lowest torso "
        f"{fmt(low, '.3f')} m = {fmt(ratio, '.2f')} of {fmt(nominal, '.3f')} m, min up-z "
        f"{fmt(m.get('min_up_z'), '.2f')}"
    )


def _push_line(p: Mapping[str, Any]) -> str:
    impulse = p.get("impulse_N_s") or []
    vector = ", ".join(fmt(v, "g") for v in impulse)
    head = f"  push at {fmt(p.get('time_s'), '.2f')} s, [{vector}] N s"
    if not p.get("applied"):
        return head + ": not applied (the run ended first)"
    if p.get("reference_s") is None:
        return head + ": no reference before it (too close to the window start or an event)"
    recovery = (
        f"recovered after {fmt(p.get('recovery_time_s'), '.2f')} s"
        if p.get("recovered")
        else "not recovered"
    )
    return (
        f"{head}: lateral {fmt(p.get('peak_lateral_deviation_m'), '+.3f')} m, heading "
        f"{fmt(p.get('peak_heading_change_deg'), '+.1f')} deg, tilt "
        f"{fmt(p.get('peak_tilt_deg'), '.1f')} deg, coordination "
        f"{fmt(p.get('coordination_before'), '.2f')} -> min "
        f"{fmt(p.get('min_coordination'), '.2f')}; {recovery}"
    )


def _damage_line(d: Mapping[str, Any]) -> str:
    head = f"  {d.get('kind')} {d.get('leg')} at {fmt(d.get('time_s'), '.2f')} s"
    if not d.get("applied"):
        return head + ": not applied (the run ended first)"
    b, a = d.get("before") or {}, d.get("after") or {}
    return (
        f"{head}: speed {fmt(b.get('forward_speed_m_per_s'), '.4f')} -> "
        f"{fmt(a.get('forward_speed_m_per_s'), '.4f')} m/s, heading drift "
        f"{fmt(b.get('heading_drift_deg_per_s'), '+.2f')} -> "
        f"{fmt(a.get('heading_drift_deg_per_s'), '+.2f')} deg/s, gait {b.get('gait_label', '-')} "
        f"-> {a.get('gait_label', '-')}"
    )


def _obstacle_line(o: Mapping[str, Any]) -> str:
    head = f"  {o.get('kind')} {o.get('name')} at x {fmt(o.get('near_face_x_m'), '.2f')} m"
    if o.get("first_contact_s") is None:
        return head + ": never touched"
    outcome = (
        "reversed"
        if o.get("reversed")
        else "stopped"
        if o.get("stopped")
        else "went on"
        if o.get("stopped") is False
        else "-"
    )
    moved = o.get("displacement_m") or []
    box = (
        f", moved [{', '.join(fmt(v, '+.3f') for v in moved)}] m" if o.get("kind") == "box" else ""
    )
    return (
        f"{head}: first contact {fmt(o.get('first_contact_s'), '.2f')} s, then {outcome} "
        f"({fmt(o.get('approach_speed_m_per_s'), '.3f')} -> "
        f"{fmt(o.get('speed_after_m_per_s'), '.3f')} m/s), heading "
        f"{fmt(o.get('heading_change_deg'), '+.1f')} deg{box}"
    )


def _robustness_lines(m: Mapping[str, Any]) -> list[str]:
    """Survival, then one line per push, damage and obstacle."""
    lines = [_survival_line(m)]
    lines += [_push_line(p) for p in m.get("pushes") or []]
    lines += [_damage_line(d) for d in m.get("damage") or []]
    lines += [_obstacle_line(o) for o in m.get("obstacles") or []]
    return lines


def _time_series_figure(run: Run, m: Mapping[str, Any], to: FigureTarget) -> list[Path]:
    """Speed, heading, tilt and the gait order over the whole run, causal (each a mean over
    the stride that ends at its time: :mod:`musclerun.analysis.series`), events marked."""
    from musclerun import plots

    walk = run.walk
    t = walk.time_s
    body = run.streams["/body"]
    quat = body.fields["orientation"]
    period = walk.analysis.metrics.get("stride_period_s")
    span_s = float(period) if period is not None else gait.GaitSettings.r_tri_window_s
    samples = max(1, int(round(span_s / float(np.median(np.diff(t))))))
    order, name = order_series(run)
    return plots.time_series(
        t,
        series.trailing_speed(t, body.fields["position"], samples),
        np.degrees(gait.heading_rad(quat)),
        np.degrees(np.arccos(np.clip(torso_up_z(quat), -1.0, 1.0))),
        order,
        to.path,
        order_label="R_tri [1]" if walk.legs == gait.LEGS else "phase-pattern order [1]",
        order_note=(
            f"speed, order: means over the last stride ({span_s:.2f} s); tilt: up axis "
            "from vertical"
        ),
        window_s=m.get("window_s"),
        headline_s=m.get("headline_window_s"),
        events=event_marks(run),
        title=to.title,
        formats=to.formats,
    )


ROBUSTNESS_KEYS: tuple[str, ...] = (
    "survived",
    "failure_kind",
    "failure_time_s",
    "distance_before_failure_m",
    "speed_before_failure_m_per_s",
    "nominal_height_m",
    "min_height_m",
    "min_up_z",
    "pushes",
    "damage",
    "obstacles",
)

ROBUSTNESS = Part(
    name="robustness",
    required=("/body",),
    optional=("/obstacles",),
    # wherever the gait part analyses the log (itself, or for the tripod part)
    applies=lambda d: GAIT.applies(d) or TRIPOD.applies(d),
    keys=ROBUSTNESS_KEYS,
    metrics=_robustness_metrics,
    builds_on=("gait",),
    figures=(PartFigure("time_series", _time_series_figure),),
    table=(TableSection("robustness", _robustness_lines),),
)


# --------------------------------------------------------------------------------------------
# the table of kinds
# --------------------------------------------------------------------------------------------
