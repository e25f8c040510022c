"""The files a sweep writes into its output folder, and shared constants.

A run's own files (``config.yaml``, ``log.mcap``, ``run.json``) are named by
:mod:`musclerun.runfolder`, which every batch shares; they are repeated here for the sweep.
"""

from __future__ import annotations

from musclerun.runfolder import CONFIG_FILE, LOG_FILE, RUN_FILE

SWEEP_FILE = "sweep.yaml"
SUMMARY_FILE = "summary.csv"
STATUSES = ("completed", "failed", "unstable", "interrupted", "pending")
# Metrics left out of summary.csv: they repeat other columns or name the output folder.
SUMMARY_SKIP = frozenset({"log", "experiment", "run_status"})

__all__ = [
    "CONFIG_FILE",
    "LOG_FILE",
    "RUN_FILE",
    "STATUSES",
    "SUMMARY_FILE",
    "SUMMARY_SKIP",
    "SWEEP_FILE",
]
