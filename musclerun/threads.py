"""One BLAS thread per process for the commands that run many simulations.

musclerun's arrays are small (tens of muscles, a few thousand samples per signal): numpy's
OpenBLAS threads do not make them faster. After a call large enough to be threaded (the
analysis's complex matrix-vector product of a run's phasors is one) those threads spin for
about a tenth of a second of CPU, on the cores of the other workers' simulations, of a
run's chunk writer, or of the next run. The variables are read when numpy is first
imported: :func:`limit_blas_threads` goes before that, in this process and in every worker
process started afterwards (the fork server's, Dask's local ones), which inherit them.
"""

from __future__ import annotations

import os

THREAD_LIMITS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def limit_blas_threads() -> None:
    """One BLAS thread from now on, unless these variables are set already (the user's
    choice stands)."""
    for name, value in THREAD_LIMITS.items():
        os.environ.setdefault(name, value)
