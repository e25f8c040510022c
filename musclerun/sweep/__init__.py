"""Sweeps: one experiment file -> many runs, run in parallel, summarised in one table.

The package: :mod:`.study` expands a file into its runs, :mod:`.task` is one run (the
worker function), :mod:`.executors` run tasks serially, on a process pool or on Dask
(:class:`~musclerun.sweep.executors.Batch`: batches until Ctrl-C, shared with searches),
:mod:`.run` joins them into a sweep (resume, summary.csv, folder checks, interruption),
:mod:`.regime` draws regime maps and line plots from a finished folder (reading its
summary.csv in :mod:`.sweep_table`, the axes and ``--at`` slices in :mod:`.axes` and
:mod:`.slices`, the grid and line tables in :mod:`.tables`, the Hopf and embodied lines in
:mod:`.lines`, the figure text in :mod:`.labels`), :mod:`.layout` names its files.
What a run's folder holds and how it is written (atomic files, the config hash, run.json)
is :mod:`musclerun.runfolder`, shared with searches.

Expansion is eager (as Hydra's basic sweeper does): :func:`expand_study` reads the file,
applies ``--set`` overrides, and expands its ``sweep:`` section into the Cartesian product

    grid (product over its keys) x zip rows x random points x seeds

in that order (the last key of the grid varies fastest). Every point is built into its own
:class:`~musclerun.config.Experiment` (without the ``sweep`` key) and resolved against the
model once, so that a bad value (a negative time constant, coupling weights that are no longer
a convex combination, an unknown muscle) is a :class:`~musclerun.errors.ConfigError` naming
the file, the run id and the field *before any run starts*.

Keys are dotted experiment keys; coupling groups are addressed by their name
(``coupling.groups.ipsilateral.beta``; a position such as ``coupling.groups.0.beta`` is
refused), so reordering the groups in the file cannot change what is swept. ``--set`` edits
the sweep section too: everything after ``sweep.grid.``, ``sweep.zip.`` or
``sweep.random.ranges.`` is the swept key (``--set 'sweep.grid.neuron.w_s=[0.1, 0.2]'``; the
value ``null`` removes it).

Run ids are the overrides in a fixed key order (grid keys as written, then zip, random and
``seed``): ``neuron.w_s=0.25,neuron.w_y=0.3,seed=2``. Floats are written with 12 significant
digits (``{:.12g}``), values of ``{start, stop, num}`` ranges and random draws are rounded to
12 significant digits as well, so the id reproduces the value; characters other than
``A-Z a-z 0-9 . _ = , + -`` become ``_``. A point without overrides is ``base``.

:func:`run_sweep` writes::

    OUT/sweep.yaml            the study as run: the file after --set, model path absolute;
                              expand_study(OUT/sweep.yaml) gives the same runs
    OUT/summary.csv           one row per run in study order (see below)
    OUT/<run_id>/config.yaml  the point's experiment, every default explicit;
                              ``musclerun simulate OUT/<run_id>/config.yaml`` repeats the run
    OUT/<run_id>/log.mcap     the MCAP log
    OUT/<run_id>/metrics.json the analysis (musclerun.analysis.analyze_log, figures=False)
    OUT/<run_id>/run.json     run_id, overrides, status, error, wall_time_s, simulation
                              (steps, sim_time_s, wall_time_s, log_bytes), metrics,
                              config_sha256; written last and atomically

``summary.csv`` columns: ``run_id``, one column per override key, ``status`` (completed,
failed, unstable, interrupted, or pending for a run an interrupted sweep never started),
``error`` (one line), then the analysis metrics flattened to dotted names by
:func:`musclerun.flatten.flatten_metrics` (``joint_amplitude_deg.hinge``, ``r_tri``,
``gait_class_fraction.tripod``, and per event ``survived``, ``failure_time_s``,
``pushes.0.recovery_time_s``, ``damage.0.after.forward_speed_m_per_s``,
``obstacles.0.stopped``; lists of numbers and matrices are left to run.json/metrics.json;
``log``, ``experiment`` and ``run_status`` are left out because they repeat other columns or
depend on the output folder). Wall times are in
run.json only, so the same sweep run twice, in any folder, on any number of workers or on
Dask, gives a byte-identical summary.csv.

Execution: an :class:`ExecutorChoice` says where the runs go (the ``--workers`` and
``--dask`` options): ``ExecutorChoice(workers=1)`` runs them in this process, one after the
other; more workers use a ``concurrent.futures.ProcessPoolExecutor``; ``dask="local"`` starts
a ``dask.distributed.LocalCluster`` and ``dask="tcp://host:port"`` connects to a running
scheduler. All three call the same top-level function :func:`run_task` with plain data (the
experiment as JSON-compatible dict and paths), so a Dask worker needs musclerun installed and
must see the model files and the output folder at the same paths (a shared filesystem).

Resume: a run whose ``run.json`` says completed, was written for the same experiment (its
``config_sha256`` covers the point's experiment, the model file's bytes and whether the run
was analysed) and whose log reads back as a complete MCAP file is skipped; anything else is
run again. Runs of an earlier sweep definition that are no longer in the study are left on
disk and not listed in summary.csv. A folder whose ``sweep.yaml`` holds another definition
(other values, keys or sweep section), or a non-empty folder without ``sweep.yaml``, is
refused unless ``force`` (``--force``): then the runs whose settings are equal are still
skipped and the others run.

Interruption: SIGINT or SIGTERM (Ctrl-C) stops the sweep on every executor. Runs not
started are cancelled (``pending``), running simulations stop and finish their logs
(``interrupted``), summary.csv is written, and :func:`interruption_line` says how many runs
finished and which command resumes the rest.
"""

from musclerun.runid import format_run_id, format_value
from musclerun.sweep.executors import ExecutorChoice
from musclerun.sweep.layout import (
    CONFIG_FILE,
    LOG_FILE,
    RUN_FILE,
    STATUSES,
    SUMMARY_FILE,
    SWEEP_FILE,
)
from musclerun.sweep.regime import (
    axis_label,
    base_value,
    hopf_line,
    line_table,
    metric_cap,
    metric_label,
    plot_sweep,
    read_summary,
    regime_table,
    sweep_caption,
)
from musclerun.sweep.run import (
    RunOutcome,
    SweepResult,
    check_sweep_folder,
    interruption_line,
    resume_command,
    run_sweep,
    summary_rows,
    sweep_task,
    write_summary,
)
from musclerun.sweep.study import RunSpec, Study, expand_base, expand_study, run_label
from musclerun.sweep.task import analyze_run, config_yaml, run_task

__all__ = [
    "CONFIG_FILE",
    "LOG_FILE",
    "RUN_FILE",
    "STATUSES",
    "SUMMARY_FILE",
    "SWEEP_FILE",
    "ExecutorChoice",
    "RunOutcome",
    "RunSpec",
    "Study",
    "SweepResult",
    "analyze_run",
    "axis_label",
    "base_value",
    "check_sweep_folder",
    "config_yaml",
    "expand_base",
    "expand_study",
    "format_run_id",
    "format_value",
    "hopf_line",
    "interruption_line",
    "line_table",
    "metric_cap",
    "metric_label",
    "plot_sweep",
    "read_summary",
    "regime_table",
    "resume_command",
    "run_label",
    "run_sweep",
    "run_task",
    "summary_rows",
    "sweep_caption",
    "sweep_task",
    "write_summary",
]
