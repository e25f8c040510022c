"""Figures (matplotlib lives here and only here), a module per family of figures.

Every function takes plain arrays (or a :class:`musclerun.gait.GaitAnalysis`) and an output
path *stem* (``out/fig_footfall``), writes ``<stem>.png`` (plus ``.svg`` / ``.pdf`` when
listed in ``formats``) and returns the written paths. All figures are ``FIGSIZE_IN = (8,
4.5)`` inches at ``DPI = 120`` (960 x 540 pixels), drawn on an Agg canvas without pyplot
state. Legs are coloured consistently in every figure (``LEG_COLOURS``).

The package, each module importing only :mod:`~musclerun.plots.figure`:

- :mod:`~musclerun.plots.figure`: size, colours, saving, the time span shown, event marks;
- :mod:`~musclerun.plots.run`: the figures of one analysed run (``musclerun analyze``);
- :mod:`~musclerun.plots.sweep`: regime maps and lines of a sweep (``musclerun plot-sweep``);
- :mod:`~musclerun.plots.search`: a search's convergence and parameters
  (``musclerun optimize``).
"""

from musclerun.plots.figure import (
    DEFAULT_SPAN_S,
    DPI,
    FIGSIZE_IN,
    FORMATS,
    LEG_COLOURS,
    EventMark,
    time_span,
)
from musclerun.plots.run import (
    ARROWS,
    TRIPOD_COLOURS,
    activities,
    foot_loop,
    footfall,
    joint_angles,
    leg_angles,
    limit_cycles,
    neuron_portrait,
    r_tri,
    relative_phase,
    time_series,
)
from musclerun.plots.search import search_convergence, search_parameters
from musclerun.plots.sweep import (
    CAP_FRACTION,
    LinePanel,
    Marker,
    plot_regime_map,
    plot_sweep_line,
    plot_sweep_lines,
)

__all__ = [
    "ARROWS",
    "CAP_FRACTION",
    "DEFAULT_SPAN_S",
    "DPI",
    "FIGSIZE_IN",
    "FORMATS",
    "LEG_COLOURS",
    "TRIPOD_COLOURS",
    "EventMark",
    "LinePanel",
    "Marker",
    "activities",
    "foot_loop",
    "footfall",
    "joint_angles",
    "leg_angles",
    "limit_cycles",
    "neuron_portrait",
    "plot_regime_map",
    "plot_sweep_line",
    "plot_sweep_lines",
    "r_tri",
    "relative_phase",
    "search_convergence",
    "search_parameters",
    "time_series",
    "time_span",
]
