"""Analysis of one musclerun log: metrics (``metrics.json``), a summary table and figures.

This is the library behind ``musclerun analyze``; this package's face re-exports its
public names. Modules: ``part`` (the framework: :class:`Part`, the run it reads and the
gait analysis several parts share), one module per part (``walking``: gait and tripod;
``robustness``, ``limb``, ``joints``, ``muscles``) and ``analyze`` (the kinds,
:func:`analyze_log`, :func:`format_table`). The log is read through
:func:`musclerun.record.read_log` only (or handed over as a run kept it in memory,
:func:`analyze`); the metrics come from :mod:`musclerun.gait`; the
figures from :mod:`musclerun.plots` (imported only when figures are asked for, so the
metrics path does not pay for matplotlib).

Parts. The analysis is made of parts (:class:`Part`), one concept each, and ``PARTS`` lists
them. A part names the topics it needs and those it reads when logged, says from the log's
description (:class:`LogDescription`: its topics and leg names) whether it applies, and
writes its metrics, its figures and its sections of the table:

- ``gait``: legs with a torso (``/legs`` and ``/body``): stance from ``/contacts``, strides,
  duty factors, phases, gait label, speed, drift, cost of transport (the mass and length
  from the ``musclerun.body`` metadata); leg-angle, footfall, phase and limit-cycle figures.
  Needs ``/legs``, ``/body``, ``/contacts``, ``/muscles``.
- ``tripod``: the six legs L1..R3: R_tri, TCS, gait classes (``gait.TRIPOD_METRIC_KEYS``,
  computed by the same :func:`musclerun.gait.analyse_gait` as the gait part's, which it
  builds on); the R_tri figure. Needs ``/legs``.
- ``robustness``: wherever the gait part analyses a log: survival over the whole run (a flip
  or a collapse of the torso), each push (peak deviation, recovery time), each damage (the
  gait before and after) and each obstacle (first contact, what followed), from the
  ``musclerun.environment`` and ``musclerun.events`` metadata and ``/obstacles``; table
  lines. Needs ``/body`` (and the gait part's topics); reads ``/obstacles`` when logged.
- ``limb``: legs without a torso (a leg on a stand): lift and swing amplitudes,
  frequencies, their lag and the direction of the foot loop; the foot-loop figure.
  Needs ``/legs``.
- ``joints``: a body without legs: joint amplitudes, frequencies, whether they are
  sustained; the joint-angle figure. Needs ``/joints``.
- ``muscles``: antagonist pairs (lag, PLV, anti-phase error of the neuron activities; the
  logged experiment's ``body.antagonists``, else pairs found in the names), the pull-only
  force check; the neuron portrait and the activities figure (with the angles
  of the other parts). Needs ``/neurons`` and ``/muscles``.

Kinds. ``KIND_PARTS`` is the one table from a log to its analysis: a robot kind is a
combination of parts, and a log is of the first kind (most specific first) whose parts all
apply to it, a part that applies bringing those it builds on (the six legs L1..R3 are a
hexapod even when ``/body`` is missing, which is then reported missing):

- ``hexapod``: gait + tripod + robustness; ``walker``: gait + robustness (a free-standing
  robot with any other legs, e.g. a quadruped LF, RF, LH, RH, named as in ``/legs``; its
  push recovery measures the order of its own pre-push phase pattern where the hexapod's
  measures R_tri); ``leg``: limb + muscles;
  ``joint``: joints + muscles.

The kind is written to ``metrics.json``; ``KINDS``, ``REQUIRED_TOPICS`` and ``METRIC_KEYS``
are read off the table, and :func:`detect_kind` applies it to a log.

A missing required topic is a :class:`~musclerun.errors.LogFormatError` naming the file and
the topics; an unfinished log is analysed up to its last complete message (``read_log``
emits a :class:`~musclerun.record.LogRecoveryWarning`, and ``complete`` is ``false``).

Window: metrics use the samples with ``start_s <= t <= end_s``; default the last two thirds
of the run (the first third is the initial transient), as :mod:`musclerun.gait` does.

Headline window (``headline``): a push, a lost leg, an obstacle contact or a failure inside
the window moves the gait and tripod metrics of a walking robot to the longest event-free
stretch of the window, or flags them (a :class:`WindowEventWarning` either way); legs lost
before its end get a gait analysis of the others. The figures over time (``series``) are
causal: an event changes nothing drawn before it.

``metrics.json``: every key, per kind, with its definition, formula, unit and thresholds is
in ``docs/metrics.md``; its numbers have ``METRIC_DIGITS`` (10) significant digits
(``METRIC_KEYS`` lists the keys written per kind, the parts' keys
after the common ones; a test keeps the two in step). The keys come in the order the parts
write them (the gait part in :func:`musclerun.gait.analyse_gait`'s order, the tripod keys
among them). Undefined values are ``null``.
"""

from __future__ import annotations

from musclerun.analysis.analyze import (
    KIND_PARTS,
    KINDS,
    METRIC_DIGITS,
    METRIC_KEYS,
    PARTS,
    REQUIRED_TOPICS,
    analyze,
    analyze_log,
    detect_kind,
    format_table,
)
from musclerun.analysis.environment import (
    COLLAPSE_HEIGHT_FRACTION,
    ground_level,
    sliding_speed,
    torso_up_z,
)
from musclerun.analysis.headline import (
    EVENT_LEAD_STRIDES,
    EVENT_SETTLE_STRIDES,
    LOST_LEG_KEYS,
    WINDOW_EVENT_KEYS,
    WindowEventWarning,
)
from musclerun.analysis.limb import loop_direction
from musclerun.analysis.muscles import antagonist_pairs
from musclerun.analysis.part import (
    AnalysisError,
    AnalysisResult,
    LogDescription,
    Part,
    default_out_dir,
    leg_order,
)
from musclerun.analysis.robustness import (
    OBSTACLE_KEYS,
    PUSH_KEYS,
    ROBUSTNESS_KEYS,
    SEGMENT_KEYS,
    phase_order,
    sliding_mean,
)

__all__ = [
    "AnalysisError",
    "AnalysisResult",
    "COLLAPSE_HEIGHT_FRACTION",
    "EVENT_LEAD_STRIDES",
    "EVENT_SETTLE_STRIDES",
    "KIND_PARTS",
    "KINDS",
    "LOST_LEG_KEYS",
    "LogDescription",
    "METRIC_DIGITS",
    "METRIC_KEYS",
    "OBSTACLE_KEYS",
    "PARTS",
    "PUSH_KEYS",
    "Part",
    "REQUIRED_TOPICS",
    "ROBUSTNESS_KEYS",
    "SEGMENT_KEYS",
    "WINDOW_EVENT_KEYS",
    "WindowEventWarning",
    "analyze",
    "analyze_log",
    "antagonist_pairs",
    "default_out_dir",
    "detect_kind",
    "format_table",
    "ground_level",
    "leg_order",
    "loop_direction",
    "phase_order",
    "sliding_mean",
    "sliding_speed",
    "torso_up_z",
]
