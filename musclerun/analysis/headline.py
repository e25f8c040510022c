"""The headline window of a walking run: the events of its log, the event-free part of the
analysed window that the headline metrics (gait, tripod, speed) come from, and the legs
lost before its end, whose remaining legs get a gait analysis of their own.

Events (:func:`log_events`): each applied event of the ``musclerun.events`` record (a push
lasts its ``duration_s``; damage, ``amputate`` or ``paralyse``, is an instant; any other
kind the record holds, such as a schedule change, counts the same way), each obstacle's
contact (from the first to the last sample with the robot's force on it above
``OBSTACLE_CONTACT_FRACTION`` of its weight, as the robustness part detects it) and a
failure (a flip or a collapse, from its first sample to the end of the log).

Rule (:func:`headline`): an event makes the samples from ``EVENT_LEAD_STRIDES`` stride
periods before its start (an event phase is interpolated up to the next touchdown, which
may follow the event) to ``EVENT_SETTLE_STRIDES`` after its end (the body settles)
unfit for the headline. With no such span reaching into the analysed window the headline
window is the analysed window. Otherwise it is the longest stretch of the analysed window
outside every span, when that stretch holds at least ``GaitSettings.min_window_strides``
stride periods; else it is the whole window, and the stride metrics are flagged
unreliable. Either way a :class:`WindowEventWarning` names the events and their times.

A leg is lost from an ``amputate`` before the headline window's end, or a ``paralyse``
after which it makes no complete stride in the headline window. The headline analysis is
:func:`musclerun.gait.analyse_gait` over the headline window of the legs not lost (with the
contact threshold of the whole-window analysis, so that the stance is the same).
"""

from __future__ import annotations

import math
import warnings
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from musclerun import gait
from musclerun.analysis.environment import (
    ENVIRONMENT_RECORD,
    EVENTS_RECORD,
    OBSTACLE_CONTACT_FRACTION,
    json_record,
    torso,
)
from musclerun.analysis.part import Run, analyse_walk, gait_settings
from musclerun.errors import LogFormatError

EVENT_LEAD_STRIDES = 1.0  # the headline ends this many strides before an event starts
EVENT_SETTLE_STRIDES = 2.0  # and starts this many strides after it ends
DAMAGE_KINDS: tuple[str, ...] = ("amputate", "paralyse")  # events that take a leg
OBSTACLE_CONTACT = "obstacle_contact"
NO_EVENT = "no event in the window"
LONGEST_STRETCH = "the longest event-free stretch of the window"
WINDOW_EVENT_KEYS: tuple[str, ...] = ("kind", "time_s", "end_s", "leg", "obstacle")
LOST_LEG_KEYS: tuple[str, ...] = ("leg", "kind", "time_s")


class WindowEventWarning(UserWarning):
    """An event inside the analysed window: the headline metrics avoid it or are flagged."""


@dataclass(frozen=True)
class LogEvent:
    """One event of a log.

    Attributes:
        kind: ``push``, ``amputate``, ``paralyse`` (or another kind of the events record),
            ``obstacle_contact``, ``flip`` or ``collapse``.
        time_s, end_s: its start and end [s] (equal for an instant).
        leg: the leg it takes (damage), else None.
        obstacle: the obstacle touched (a contact), else None.
    """

    kind: str
    time_s: float
    end_s: float
    leg: str | None = None
    obstacle: str | None = None

    @property
    def label(self) -> str:
        """``push``, ``amputate R2``, ``obstacle contact musclerun_obstacle_0``, ``flip``."""
        what = "obstacle contact" if self.kind == OBSTACLE_CONTACT else self.kind
        who = self.leg or self.obstacle
        return f"{what} {who}" if who else what

    @property
    def text(self) -> str:
        """The label and its time: ``amputate R2 at 12.00 s``."""
        return f"{self.label} at {self.time_s:.2f} s"

    def record(self) -> dict[str, Any]:
        """Its entry of ``window_events`` (``WINDOW_EVENT_KEYS``)."""
        return {
            "kind": self.kind,
            "time_s": self.time_s,
            "end_s": self.end_s,
            "leg": self.leg,
            "obstacle": self.obstacle,
        }


def log_events(run: Run) -> list[LogEvent]:
    """The events of a log in time order (see the module docstring)."""
    records = json_record(run.log, EVENTS_RECORD, [])
    if not isinstance(records, list):
        raise LogFormatError(f"{run.log.path}: metadata {EVENTS_RECORD}.json is not a list")
    out: list[LogEvent] = []
    for e in records:
        if not (isinstance(e, Mapping) and e.get("applied") and e.get("applied_at_s") is not None):
            continue
        start = float(e["applied_at_s"])
        leg = e.get("leg")
        out.append(
            LogEvent(
                str(e.get("kind")),
                start,
                start + float(e.get("duration_s") or 0.0),
                leg=str(leg) if leg is not None else None,
            )
        )
    t = run.time_s
    stream = run.streams.get("/obstacles")
    if stream is not None:
        threshold = OBSTACLE_CONTACT_FRACTION * run.walk.mass_kg * gait.GRAVITY_M_PER_S2
        force = stream.fields["contact_force"]
        for k, name in enumerate(stream.names):
            touching = np.flatnonzero(force[:, k] > threshold)
            if touching.size:
                first, last = float(t[touching[0]]), float(t[touching[-1]])
                out.append(LogEvent(OBSTACLE_CONTACT, first, last, obstacle=str(name)))
    record = json_record(run.log, ENVIRONMENT_RECORD, {})
    world = (record.get("world") or {}) if isinstance(record, Mapping) else {}
    tor = torso(run, world)
    if tor.failure is not None and tor.failure_kind is not None:
        out.append(LogEvent(tor.failure_kind, float(t[tor.failure]), float(t[-1])))
    return sorted(out, key=lambda e: (e.time_s, e.kind))


@dataclass
class Headline:
    """Where the headline metrics come from.

    Attributes:
        start_s, end_s: the headline window [s] (the analysed window's bounds when it is
            the whole window).
        reason: why that window (``headline_window_reason``).
        events: the events whose unfit span reaches into the analysed window.
        lost: the legs lost before the headline window's end, with the event of each.
        flagged: the headline spans an event (no event-free stretch long enough).
        warning: the one-line warning (None without events in the window).
        analysis: the gait analysis of the legs not lost over the headline window.
        legs: every leg of the run, in the analysed order.
        all_events: every event of the log (:func:`log_events`), for the figures.
    """

    start_s: float
    end_s: float
    reason: str
    events: list[LogEvent]
    lost: dict[str, LogEvent]
    flagged: bool
    warning: str | None
    analysis: gait.GaitAnalysis
    legs: tuple[str, ...]
    all_events: list[LogEvent]

    @property
    def analysed_legs(self) -> tuple[str, ...]:
        """The legs of the headline analysis: those not lost, in the analysed order."""
        return tuple(leg for leg in self.legs if leg not in self.lost)

    @property
    def mask(self) -> np.ndarray:
        """The samples of the headline window, shape (n,)."""
        return self.analysis.window

    def lost_reason(self) -> str | None:
        """``lost_legs_reason``: which metrics the lost legs leave undefined (None when no
        leg is lost)."""
        if not self.lost:
            return None
        what = ", ".join(
            f"leg {leg} lost at {e.time_s:.2f} s ({e.kind})" for leg, e in self.lost.items()
        )
        names = ", ".join(self.lost)
        needs = (
            f"R_tri, R_A, R_B, the tripod phase, TCS and the gait classes need all six legs and "
            f"are null, as are {names}'s per-leg values"
            if self.legs == gait.LEGS
            else f"{names}'s per-leg values are null"
        )
        return (
            f"{what}: {needs}; the other {len(self.analysed_legs)} legs are analysed on their own"
        )

    def gait_metrics(self) -> dict[str, Any]:
        """The gait metrics of the headline analysis for every leg of the run (null for a
        lost leg), ``window_s`` aside; flagged when the headline spans an event."""
        analysed = self.analysed_legs
        m = {
            k: _per_leg(v, self.legs, analysed) if self.lost else v
            for k, v in self.analysis.metrics.items()
            if k != "window_s"
        }
        m["legs"] = list(self.legs)
        if self.flagged:
            m["stride_metrics_reliable"] = False
            m["stride_metrics_notes"] = [*(m.get("stride_metrics_notes") or []), self.warning]
        return m

    def window_metrics(self) -> dict[str, Any]:
        """The headline window's own keys (the gait part's ``HEADLINE_KEYS``)."""
        return {
            "headline_window_s": self.analysis.metrics["window_s"],
            "headline_window_reason": self.reason,
            "window_events": [e.record() for e in self.events],
            "lost_legs": [
                {"leg": leg, "kind": e.kind, "time_s": e.time_s} for leg, e in self.lost.items()
            ],
            "lost_legs_reason": self.lost_reason(),
        }


def _spans(events: Sequence[LogEvent], period_s: float) -> list[tuple[float, float]]:
    """The unfit span [s] of each event."""
    return [
        (e.time_s - EVENT_LEAD_STRIDES * period_s, e.end_s + EVENT_SETTLE_STRIDES * period_s)
        for e in events
    ]


def _free_stretches(
    start_s: float, end_s: float, spans: Sequence[tuple[float, float]]
) -> list[tuple[float, float]]:
    """[start_s, end_s] without the union of ``spans``: the free stretches, in time order."""
    out, at = [], start_s
    for a, b in sorted(spans):
        if a > at:
            out.append((at, min(a, end_s)))
        at = max(at, b)
        if at >= end_s:
            break
    if at < end_s:
        out.append((at, end_s))
    return [(a, b) for a, b in out if b > a]


def _strides_in(run: Run, leg: str, start_s: float, end_s: float) -> int:
    """Complete strides of ``leg`` with both touchdowns in [start_s, end_s]."""
    walk = run.walk
    td = walk.analysis.touchdown_idx[walk.legs.index(leg)]
    times = walk.time_s[np.asarray(td, dtype=np.intp)]
    inside = np.count_nonzero((times >= start_s - 1e-9) & (times <= end_s + 1e-9))
    return max(0, int(inside) - 1)


def _lost_legs(
    run: Run, events: Sequence[LogEvent], start_s: float, end_s: float
) -> dict[str, LogEvent]:
    """The legs lost before ``end_s`` (see the module docstring), in the analysed order."""
    lost: dict[str, LogEvent] = {}
    for e in events:
        if e.kind not in DAMAGE_KINDS or e.leg not in run.walk.legs or e.time_s > end_s:
            continue
        if e.kind == "amputate" or _strides_in(run, e.leg, max(start_s, e.time_s), end_s) < 1:
            lost.setdefault(e.leg, e)
    return {leg: lost[leg] for leg in run.walk.legs if leg in lost}


def _pass_on(caught: Sequence[warnings.WarningMessage], reliability: bool) -> None:
    """Warn again what the whole window's analysis caught (its reliability warnings only
    when ``reliability``: when they are the headline's)."""
    for w in caught:
        if reliability or not issubclass(w.category, gait.GaitReliabilityWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


_HEADLINES: weakref.WeakKeyDictionary[Run, Headline] = weakref.WeakKeyDictionary()


def headline(run: Run) -> Headline:
    """The headline window of a run, its events, lost legs and gait analysis (made on first
    use, then kept with the run)."""
    if run not in _HEADLINES:
        _HEADLINES[run] = _headline(run)
    return _HEADLINES[run]


def _headline(run: Run) -> Headline:
    """The headline of a run, made (:func:`headline`)."""
    walk = run.walk
    t = walk.time_s
    tw = t[run.window]
    w0, w1 = float(tw[0]), float(tw[-1])
    events = log_events(run)
    period = walk.analysis.metrics.get("stride_period_s")
    period_s = float(period) if period is not None else math.nan
    if math.isfinite(period_s):
        spans = _spans(events, period_s)
    else:
        spans = [(e.time_s, e.end_s) for e in events]
    inside = [e for e, (a, b) in zip(events, spans, strict=True) if a <= w1 and b >= w0]
    start, end, flagged = run.start_s, run.end_s, False
    min_strides = gait_settings().min_window_strides
    if not inside:
        reason = NO_EVENT
    elif not math.isfinite(period_s):
        reason, flagged = "no stride period to place the events: the whole window (flagged)", True
    else:
        free = _free_stretches(
            w0, w1, [s for e, s in zip(events, spans, strict=True) if e in inside]
        )
        best = max(free, key=lambda s: s[1] - s[0], default=None)
        if best is not None and best[1] - best[0] >= min_strides * period_s - 1e-9:
            (start, end), reason = best, LONGEST_STRETCH
        else:
            reason = (
                f"no event-free stretch of {min_strides:g} stride periods: the whole window "
                "(flagged)"
            )
            flagged = True
    lost = _lost_legs(run, events, start, end)
    if len(lost) == len(walk.legs):
        lost = {}  # nothing left to analyse on its own: every leg, flagged by the events
    legs = tuple(leg for leg in walk.legs if leg not in lost)
    whole = not lost and (start, end) == (run.start_s, run.end_s)
    _pass_on(walk.caught, reliability=whole)
    analysis = walk.analysis if whole else analyse_walk(run, start, end, legs)
    warning = None
    if inside:
        names = ", ".join(e.text for e in inside)
        where = f"{names} inside the analysed window {w0:.2f}-{w1:.2f} s"
        if flagged:
            warning = (
                f"{where}, and no event-free stretch of {min_strides:g} stride periods: the "
                "headline metrics span the event and are unreliable"
            )
        else:
            h0, h1 = analysis.metrics["window_s"]
            warning = (
                f"{where}: headline metrics over its longest event-free stretch, "
                f"{h0:.2f}-{h1:.2f} s"
            )
        warnings.warn(warning, WindowEventWarning, stacklevel=2)
    return Headline(start, end, reason, inside, lost, flagged, warning, analysis, walk.legs, events)


def _per_leg(value: Any, legs: Sequence[str], analysed: Sequence[str]) -> Any:
    """A per-leg dict or legs x legs matrix of the analysed legs, for all ``legs`` (null
    for the others); anything else unchanged."""
    if isinstance(value, Mapping) and value and set(value) == set(analysed):
        return {leg: value.get(leg) for leg in legs}
    n = len(analysed)
    if (
        isinstance(value, list)
        and len(value) == n
        and n
        and all(isinstance(row, list) and len(row) == n for row in value)
    ):
        index = {leg: i for i, leg in enumerate(analysed)}
        return [
            [value[index[a]][index[b]] if a in index and b in index else None for b in legs]
            for a in legs
        ]
    return value
