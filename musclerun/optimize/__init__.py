"""Searches: controller and coupling parameters for a target gait, speed or robustness.

An experiment file with an ``optimize:`` section (:class:`~musclerun.config.OptimizeConfig`)
is a search: its ``parameters`` (dotted keys, as in sweeps and ``--set``, with inclusive
bounds) are varied by CMA-ES, each candidate is simulated on every one of ``seeds`` for
``duration_s`` and analysed, and its ``objective`` (a metric of ``metrics.json`` to
maximize or minimize, with constraints on others, the mean or the worst over the seeds)
ranks it. The package: :mod:`.search` reads and checks the file, :mod:`.score` scores a
candidate, :mod:`.method` is CMA-ES (pycma, ask/tell), :mod:`.run` runs the generations on
the sweep executors (:class:`musclerun.sweep.executors.Batch`: this process, a process
pool, Dask) and writes the folder (its run folders as :mod:`musclerun.runfolder` writes them).

A candidate fails, without stopping the search, when an evaluation's experiment does not
validate or resolve (coupling weights that are no longer a convex combination), when a
neuron is on or above the Hopf line (the paper's premise is that every isolated neuron is
attractoring: the rhythm must come from the body), when it goes unstable, or when a metric
it needs is undefined. Ranking (:mod:`.score`): feasible candidates by their objective,
then infeasible ones by how far they miss the constraints, then failed ones.

:func:`run_search` writes::

    OUT/search.yaml         the search as run (the file after --set, model path absolute)
    OUT/generations.jsonl   one line per finished generation: every candidate's normalised
                            coordinates, values, status, score, loss and per-seed metrics;
                            what --resume replays
    OUT/history.csv         every evaluation: generation, candidate, parameters, seed, the
                            metrics used, run status, the candidate's score, loss and
                            status, and why it failed
    OUT/best.yaml           a runnable experiment with the best parameters (its model
                            path relative to OUT, so OUT can move with the model); its
                            header says how it was found and what it scored on each seed
    OUT/convergence.png     best-so-far and median score per generation
    OUT/search.png          each parameter against the score, coloured by generation
    OUT/evaluations/gNNNN/cNNN.seed=S/   config.yaml, metrics.json, run.json (the log only
                            with keep_logs: a 20 s hexapod log is about 5 MB)

Determinism: the method's random draws come from its own seeded generator, and every
evaluation is a deterministic simulation, so the same file gives the same history.csv on
1 or 2 workers or on Dask, interrupted and resumed or not. ``--resume`` replays the
recorded generations through the method (checking that it asks the recorded candidates)
and continues; evaluations of the unfinished generation that had finished are reused.
"""

from musclerun.optimize.run import (
    BEST_FILE,
    CONVERGENCE_FIGURE,
    GENERATIONS_FILE,
    HISTORY_FILE,
    PARAMETERS_FIGURE,
    SEARCH_FILE,
    Candidate,
    Progress,
    SearchResult,
    best_yaml,
    history_csv,
    resume_command,
    run_search,
)
from musclerun.optimize.score import Evaluation, Score, score_candidate
from musclerun.optimize.search import Search, expand_search

__all__ = [
    "BEST_FILE",
    "CONVERGENCE_FIGURE",
    "GENERATIONS_FILE",
    "HISTORY_FILE",
    "PARAMETERS_FIGURE",
    "SEARCH_FILE",
    "Candidate",
    "Evaluation",
    "Progress",
    "Score",
    "Search",
    "SearchResult",
    "best_yaml",
    "expand_search",
    "history_csv",
    "resume_command",
    "run_search",
    "score_candidate",
]
