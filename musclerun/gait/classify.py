"""The gait label: distances between measured phases and the gait templates, the nearest
template, whether the legs step together (coordination), and the label they give."""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from musclerun.gait.legs import HEXAPOD_TEMPLATE_SET, TemplateSet
from musclerun.gait.settings import GaitSettings
from musclerun.gait.signals import TWO_PI, FloatArray, wrap

UNCLASSIFIED = "unclassified"  # gait label when no template is near enough


def mirror_offsets(
    offsets_cycles: Sequence[float], templates: TemplateSet | None = None
) -> tuple[float, ...]:
    """Left-right mirror image of template offsets [cycles], re-referenced to the first leg,
    in [0, 1); ``templates`` gives the mirror permutation (default the hexapod's)."""
    tset = HEXAPOD_TEMPLATE_SET if templates is None else templates
    o = np.asarray(offsets_cycles, dtype=float)
    swapped = o[list(tset.mirror)]
    return tuple(float(x) for x in np.mod(swapped - swapped[0], 1.0))


def template_distance(rel_phase_rad: npt.ArrayLike, offsets_cycles: Sequence[float]) -> float:
    """RMS circular difference [rad] between measured phases and a template, after the best
    common phase shift.

    ``d = min_c sqrt(mean_j wrap(phi_j - 2 pi o_j - c)^2)`` over all legs: a gait pattern
    is defined up to a common phase, so no leg (the reference leg included) weighs more
    than another. The minimising shift is found exactly: it is the arithmetic mean of the
    residuals unwrapped at one of the gaps between them. 0 = identical.

    Args:
        rel_phase_rad: measured mean phase of each leg relative to the first [rad], shape
            (legs,).
        offsets_cycles: template offsets relative to the first leg [cycles], shape (legs,).

    Returns:
        The distance [rad]; NaN if any measured phase is NaN.
    """
    phi = np.asarray(rel_phase_rad, dtype=float)
    o = np.asarray(offsets_cycles, dtype=float)
    if phi.ndim != 1 or phi.size == 0 or o.shape != phi.shape:
        raise ValueError(
            f"template_distance needs two 1-D arrays of one shape, got {phi.shape}, {o.shape}"
        )
    if not np.isfinite(phi).all():
        return math.nan
    residual = wrap(phi - TWO_PI * o)
    n = phi.size
    ordered = np.sort(residual)
    # row k: the residuals unwrapped at the k-th gap, ordered[k:] then ordered[:k] + 2 pi;
    # each row is summed as np.mean sums a 1-D array (contiguous rows, pairwise), so each
    # shift and distance is the one of the gap on its own
    lifted = np.concatenate([ordered, ordered + TWO_PI])
    unwrapped = lifted[np.arange(n)[:, None] + np.arange(n)]
    shifts = np.add.reduce(unwrapped, axis=1) / n
    distances = np.sqrt(np.add.reduce(wrap(residual - shifts[:, None]) ** 2, axis=1) / n)
    return min(math.inf, *distances.tolist())


def _template_variants(name: str, mirror: bool, tset: TemplateSet) -> list[tuple[float, ...]]:
    offsets = tset.templates[name]
    return [offsets, mirror_offsets(offsets, tset)] if mirror else [offsets]


def template_separation(
    mirror: bool = GaitSettings.mirror_templates, templates: TemplateSet | None = None
) -> float:
    """Distance [rad] between the two nearest different templates (:func:`template_distance`).

    Hexapod (the default ``templates``): with mirror images (each template stands for itself
    and its mirror image) this is the distance between the tripod and the tetrapod, and
    between the tetrapod and the wave: 1.003 rad; without mirroring the same. Quadruped:
    the walk and the trot (and the walk and the pace) are pi/4 = 0.785 rad apart.
    """
    tset = HEXAPOD_TEMPLATE_SET if templates is None else templates
    templates_key = tuple((name, tuple(offsets)) for name, offsets in tset.templates.items())
    return _template_separation(bool(mirror), tuple(tset.roles), templates_key, tuple(tset.mirror))


@functools.lru_cache(maxsize=64)
def _template_separation(
    mirror: bool,
    roles: tuple[str, ...],
    templates: tuple[tuple[str, tuple[float, ...]], ...],
    mirror_roles: tuple[int, ...],
) -> float:
    """:func:`template_separation` of a template set given by value (a constant of the set,
    computed once: each analysis asks for it)."""
    tset = TemplateSet(roles, dict(templates), mirror_roles)
    best = math.inf
    for a, b in itertools.combinations(tset.templates, 2):
        for va in _template_variants(a, mirror, tset):
            for vb in _template_variants(b, mirror, tset):
                best = min(best, template_distance(TWO_PI * np.asarray(va), vb))
    return best


def label_max_distance(
    settings: GaitSettings | None = None, templates: TemplateSet | None = None
) -> float:
    """Largest template distance [rad] that still gives a gait label:
    ``settings.label_separation_fraction * template_separation(settings.mirror_templates)``
    (hexapod 0.50 rad, quadruped 0.39 rad with the defaults)."""
    cfg = GaitSettings() if settings is None else settings
    return cfg.label_separation_fraction * template_separation(cfg.mirror_templates, templates)


def nearest_template(
    rel_phase_rad: npt.ArrayLike,
    mirror: bool = GaitSettings.mirror_templates,
    max_distance_rad: float | None = None,
    templates: TemplateSet | None = None,
) -> tuple[str, float, dict[str, float]]:
    """Gait label from the nearest template to the measured phases vs the first leg.

    Args:
        rel_phase_rad: measured mean phase of each leg relative to the first [rad], shape
            (legs,), legs in the role order of ``templates``.
        mirror: a template's distance is the smaller of the template and its mirror image.
        max_distance_rad: farther than this from the nearest template, the label is
            ``"unclassified"``; None: :func:`label_max_distance` of the default settings
            (half the distance between the two nearest templates, 0.50 rad).
        templates: the template set (default the hexapod's).

    Returns:
        (label, distance_rad, {template: distance_rad}) with the distance to the nearest
        template (also when unclassified); label 'none' and NaN distances if any measured
        phase is undefined. Use :func:`nearest_template_name` for the nearest template's name.
    """
    tset = HEXAPOD_TEMPLATE_SET if templates is None else templates
    distances: dict[str, float] = {}
    for name in tset.templates:
        variants = _template_variants(name, mirror, tset)
        distances[name] = min(template_distance(rel_phase_rad, v) for v in variants)
    if not all(math.isfinite(d) for d in distances.values()):
        return "none", math.nan, {name: math.nan for name in tset.templates}
    nearest = min(distances, key=lambda name: distances[name])
    limit = (
        label_max_distance(GaitSettings(mirror_templates=mirror), tset)
        if max_distance_rad is None
        else max_distance_rad
    )
    label = nearest if distances[nearest] <= limit else UNCLASSIFIED
    return label, distances[nearest], distances


def nearest_template_name(distances: Mapping[str, float]) -> str | None:
    """The template with the smallest distance, or None if any distance is undefined."""
    if not distances or not all(math.isfinite(d) for d in distances.values()):
        return None
    return min(distances, key=lambda name: distances[name])


@dataclass(frozen=True)
class Coordination:
    """Whether legs step together, as a gait label needs (see :func:`coordination`).

    Attributes:
        phase_locking: per leg, the median of its phase-locking values with the other legs
            (NaN where undefined), shape (legs,).
        frequency_ratio: per leg, its stride frequency over the common one (NaN for a leg
            without a complete stride), shape (legs,).
        coordinated: every leg steps, at the common frequency and locked to the others.
        reasons: one phrase per leg that is not (empty when coordinated).
    """

    phase_locking: FloatArray
    frequency_ratio: FloatArray
    coordinated: bool
    reasons: list[str]


def _legs_phrase(names: Sequence[str], singular: str = "does", plural: str = "do") -> str:
    """'leg L1 does' or 'legs L1, R2 do' (the verb after the names)."""
    if len(names) == 1:
        return f"leg {names[0]} {singular}"
    return f"legs {', '.join(names)} {plural}"


def _common_frequency(freq_hz: FloatArray, max_deviation: float) -> float:
    """The legs' common stride frequency [Hz] (see :func:`coordination`); NaN for none."""
    best: tuple[int, float, float] | None = None
    for f in freq_hz.tolist():
        group = freq_hz[np.abs(freq_hz / f - 1.0) <= max_deviation]
        key = (group.size, f, float(np.median(group)))
        if best is None or key[:2] > best[:2]:
            best = key
    return math.nan if best is None else best[2]


def coordination(
    legs: Sequence[str],
    plv_matrix: npt.ArrayLike,
    stride_frequency_hz: npt.ArrayLike,
    min_phase_locking: float | None = None,
    max_frequency_deviation: float | None = None,
) -> Coordination:
    """Which legs step at the common stride frequency and phase-locked to the others.

    A leg is locked when the median of its PLVs with the other legs is at least
    ``min_phase_locking``, and at the common frequency when its stride frequency is within
    ``max_frequency_deviation`` (relative) of it: the median frequency of the largest group
    of legs that step within that deviation of one of them (the faster group on a tie, so
    that legs which drag are the ones named). A single leg is coordinated with itself when
    it steps.

    Args:
        legs: the leg names, in the order of the matrix rows.
        plv_matrix: phase-locking values between the legs, shape (legs, legs) (NaN where a
            phase is undefined).
        stride_frequency_hz: per leg [Hz], shape (legs,) (NaN: no complete stride).
        min_phase_locking, max_frequency_deviation: default :class:`GaitSettings`'.
    """
    if min_phase_locking is None:
        min_phase_locking = GaitSettings.min_phase_locking
    if max_frequency_deviation is None:
        max_frequency_deviation = GaitSettings.max_stride_frequency_deviation
    plv = np.asarray(plv_matrix, dtype=float)
    freq = np.asarray(stride_frequency_hz, dtype=float)
    n = len(legs)
    locking = np.full(n, np.nan)
    for i in range(n):
        others = np.delete(plv[i], i)
        others = others[np.isfinite(others)]
        if others.size:
            locking[i] = float(np.median(others))
    stepping = np.isfinite(freq) & (freq > 0)
    common = _common_frequency(freq[stepping], max_frequency_deviation)
    ratio = freq / common if math.isfinite(common) else np.full(n, np.nan)
    reasons: list[str] = []
    if not stepping.any():
        reasons.append("no leg steps")
    else:
        still = [legs[i] for i in range(n) if not stepping[i]]
        off = [i for i in range(n) if stepping[i] and abs(ratio[i] - 1.0) > max_frequency_deviation]
        loose = [
            i
            for i in range(n)
            if stepping[i] and i not in off and n > 1 and not locking[i] >= min_phase_locking
        ]
        if still:
            reasons.append(f"{_legs_phrase(still)} not step")
        if off:
            hz = ", ".join(f"{freq[i]:.2f}" for i in off)
            reasons.append(
                f"{_legs_phrase([legs[i] for i in off], 'strides', 'stride')} at "
                f"{hz} Hz against {common:.2f} Hz"
            )
        if loose:
            plvs = ", ".join(f"{locking[i]:.2f}" for i in loose)
            reasons.append(
                f"{_legs_phrase([legs[i] for i in loose], 'is', 'are')} not "
                f"phase-locked (PLV {plvs})"
            )
    return Coordination(locking, ratio, not reasons, reasons)


def gait_label(
    rel_phase_rad: FloatArray,
    coord: Coordination,
    cfg: GaitSettings,
    tset: TemplateSet | None,
    n_legs: int,
) -> tuple[str, float, dict[str, float], float, str | None]:
    """(label, distance to the nearest template [rad], {template: distance}, the label
    radius [rad], why no template label) of measured phases leading the first leg.

    A template label needs the legs coordinated (:func:`coordination`) and the phases within
    the label radius of the template; otherwise ``"unclassified"`` (``"none"`` when a
    leg's phase is undefined), with the reason."""
    if tset is None:
        label = UNCLASSIFIED if np.all(np.isfinite(rel_phase_rad)) else "none"
        reasons = [f"no gait templates for {n_legs} legs", *coord.reasons]
        return label, math.nan, {}, math.nan, "; ".join(reasons)
    max_distance = label_max_distance(cfg, tset)
    label, distance, distances = nearest_template(
        rel_phase_rad, cfg.mirror_templates, max_distance, tset
    )
    reasons = list(coord.reasons)
    if label == "none":
        reasons = reasons or ["a leg's phase is undefined in the window"]
    elif label == UNCLASSIFIED:
        nearest = nearest_template_name(distances)
        reasons.insert(
            0,
            f"{distance:.2f} rad from the nearest template ({nearest}), farther than "
            f"{max_distance:.2f} rad",
        )
    elif reasons:
        label = UNCLASSIFIED
    return label, distance, distances, max_distance, "; ".join(reasons) or None
