"""The tuning of the gait analysis (:class:`GaitSettings`): every default is written here,
once."""

from __future__ import annotations

import math
from dataclasses import dataclass

GRAVITY_M_PER_S2 = 9.81


@dataclass(frozen=True)
class GaitSettings:
    """Tuning of :func:`analyse_gait` (every default is written here, once).

    Attributes:
        contact_threshold_fraction: default contact threshold as a fraction of the body
            weight per leg: ``threshold_N = fraction * mass_kg * g / legs`` (5 % by default).
        min_phase_s: debouncing [s]: no stance or swing phase shorter than this survives
            (rounded to samples, at least 1 sample; 0.03 s = 3 samples at 100 Hz).
        lift_low_fraction: lift fallback, Schmitt "foot down" level as a fraction of each
            leg's lift range (2nd to 98th percentile): below it the foot is in stance.
        lift_high_fraction: lift fallback, "foot up" level: above it the foot is in swing.
            The foot counts as in stance until it passes this level, so the lift fallback
            overestimates the duty factor (by ~0.06 for a half-sine lift and duty 0.5).
        min_lift_hysteresis_rad: the foot-up level is at least this far above the foot-down
            level [rad], so that a standing robot's sensor noise is not read as steps.
        r_tri_window_s: width of the sliding window of the R_tri time series [s].
        band_rel_halfwidth: analytic phase band-pass: ``f * (1 -+ halfwidth)`` around the
            stride frequency f.
        mirror_templates: also match each template's left-right mirror image (same label).
            Only the tetrapod changes under mirroring; without it a mirrored tetrapod
            (pairs (L2,R1), (L3,R2), (L1,R3)) would be labelled "wave".
        label_separation_fraction: a gait label is given only when the measured phases are
            closer to the nearest template than this fraction of the distance between the
            two nearest templates (:func:`template_separation`, 1.24 rad); farther away the
            label is ``"unclassified"``. 1/2 is the largest radius at which the templates'
            neighbourhoods do not overlap (the distance is a metric), so a labelled pattern
            is always nearer to its own template than to any other.
        swing_advance_fraction: contact stance only: a gap in the contact is a swing when,
            during the gap, the leg moves against its stance direction (forward, for a robot
            walking forward) by at least this fraction of its protraction range (2nd to 98th
            percentile over the record; measured on the bundled tripods and trot: every gap
            scores either at most 0.37 or at least 0.82 of the range in one of the two), ...
        swing_lift_fraction: ... or when the foot rises by at least this fraction of its lift
            range. Any other gap (landing bounces, the chatter of a foot at the end of
            stance) is part of the stance, whatever its duration, so a swing of any length
            is resolved (duty factors up to 1 less a few samples). None for both: symmetric
            debouncing with ``min_phase_s`` only.
        min_phase_locking: a gait label needs every leg phase-locked to the others: the
            median of its phase-locking values with the other legs at least this. 0.8 is a
            circular standard deviation of the relative phase of sqrt(-2 ln 0.8) = 38 deg,
            more than the label radius (29 deg for the hexapod, 22 deg for the quadruped);
            measured: 0.99-1.00 on the bundled tripods and trot, 0.25-0.69 on the hexapod
            without inter-leg coupling (:func:`coordination`).
        max_stride_frequency_deviation: ... and every leg stepping within this relative
            deviation of the legs' median stride frequency (measured: within 0.01 on the
            coordinated gaits; 0.26-3.1 times the median for legs that drag or stumble).
        min_oscillation_amplitude_rad: a protraction angle oscillates only when its
            amplitude (half the 2nd-98th percentile range) exceeds this [rad]; below it its
            frequency is undefined (1 deg).
        min_travel_body_lengths: the cost of transport is defined only when the torso has
            travelled at least this many body lengths forward in the window.
        min_window_strides: stride metrics (R_tri, TCS, phases, duty factors, label) are
            reliable only over a window of at least this many stride periods (a median or a
            circular mean over fewer strides rests on one or two events per leg).
        min_samples_per_stride: and only at a log rate of at least this many samples N per
            stride period. Touchdown times are quantised to one sample (uniform error, std
            dt / sqrt 12); with the event phase interpolated between touchdowns and six
            independent legs this lowers R_tri by about (5/216) (2 pi / N)^2 = 0.91 / N^2,
            so N >= 15 keeps the bias below 0.005 (half the 0.01 to which R_tri is quoted),
            and a swing of 0.2 stride periods still spans 3 samples.
        gravity_m_per_s2: gravitational acceleration [m/s^2].
    """

    contact_threshold_fraction: float = 0.05
    min_phase_s: float = 0.03
    lift_low_fraction: float = 0.15
    lift_high_fraction: float = 0.35
    min_lift_hysteresis_rad: float = 0.02
    r_tri_window_s: float = 2.0
    band_rel_halfwidth: float = 0.5
    mirror_templates: bool = True
    label_separation_fraction: float = 0.5
    swing_advance_fraction: float | None = 0.5
    swing_lift_fraction: float | None = 0.5
    min_phase_locking: float = 0.8
    max_stride_frequency_deviation: float = 0.1
    min_oscillation_amplitude_rad: float = math.radians(1.0)
    min_travel_body_lengths: float = 1.0
    min_window_strides: float = 3.0
    min_samples_per_stride: float = 15.0
    gravity_m_per_s2: float = GRAVITY_M_PER_S2
