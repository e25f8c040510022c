"""A pool worker's preparation: importing this module does, once, what every run's process
otherwise does in its first run.

The process pool's fork server imports it (:data:`musclerun.sweep.executors.WORKER_MODULES`),
so every worker forked from the server starts with it done; a worker forked from the
sweep's own process (which has imported most of it) or a spawned one imports it in its
initializer. What it prepares is per process and the same for any model:

- the modules a run loads on first use: the log writer's MCAP and compression modules,
  ``numpy.random`` (the initial state's draw), ``numpy.fft`` and ``numpy.ma`` (the
  analysis), ``importlib.metadata`` (the log's library name);
- the log's library name (:func:`musclerun.record.library_identifier`);
- the compiled step loop's check (:func:`musclerun.steploop.compiled_status`: the MuJoCo
  library loaded, numpy's inner loops compared with the ufunc calls).

The muscle length ranges a sweep's check swept in the parent reach the workers through the
pool's initializer (:func:`musclerun.muscles.seed_length_ranges`); what is left to a worker's
first run is compiling its model (a few ms) and the first touch of its memory.
"""

from __future__ import annotations

import importlib

import musclerun.analysis  # noqa: F401
import musclerun.assemble  # noqa: F401 - resolve's model pipeline, imported on first use
import musclerun.expand  # noqa: F401
import musclerun.simulate  # noqa: F401
import musclerun.sweep.task  # noqa: F401
from musclerun import record, steploop

OPTIONAL_MODULES = ("numpy.fft", "numpy.ma", "numpy.random", "mcap.writer", "lz4.frame")


def prepare() -> None:
    """Imports the modules and fills the per-process caches (see the module docstring).

    A failure here is left to the run that needs the part: that run then reports it."""
    for name in OPTIONAL_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    try:
        record.library_identifier()
        steploop.compiled_status()
    except Exception:  # noqa: BLE001, S110 - only a cache warm-up; the run redoes and reports
        pass


prepare()
