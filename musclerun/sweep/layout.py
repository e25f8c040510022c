"""The files a sweep writes into its output folder, and shared constants."""

from __future__ import annotations

SWEEP_FILE = "sweep.yaml"
SUMMARY_FILE = "summary.csv"
CONFIG_FILE = "config.yaml"
RUN_FILE = "run.json"
LOG_FILE = "log.mcap"
STATUSES = ("completed", "failed", "unstable", "interrupted", "pending")
# Metrics left out of summary.csv: they repeat other columns or name the output folder.
SUMMARY_SKIP = frozenset({"log", "experiment", "run_status"})
