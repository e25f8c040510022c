"""Executors: run the tasks in this process, on a process pool or on Dask;
:class:`ExecutorChoice` says which one (what ``--workers`` and ``--dask`` ask for) and
opens it; :class:`Batch` runs batches of tasks on it until Ctrl-C, for a sweep and a search
alike."""

from __future__ import annotations

import importlib
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from musclerun.errors import MusclerunError, one_line
from musclerun.interrupt import stop_on_signals
from musclerun.runfolder import failed_record
from musclerun.sweep.task import run_task
from musclerun.threads import limit_blas_threads

# What a worker needs, imported once in the fork server (not per worker or per run):
# musclerun.sweep.worker imports the run's modules and prepares the per-process caches that
# a worker's first run would otherwise fill (its docstring lists them).
WORKER_MODULES = ("musclerun.sweep.worker",)


def _single_threaded() -> bool:
    """Whether this process runs one thread, as Python and as Linux count them (a fork
    copies only the calling thread: another one's locks would stay held in the child)."""
    if threading.active_count() != 1:
        return False
    try:
        return len(os.listdir("/proc/self/task")) == 1
    except OSError:
        return False


def _mp_context() -> multiprocessing.context.BaseContext:
    """How the pool's workers start.

    On Linux, from a process that runs one thread (the ``musclerun`` command): forked from
    this process, which has imported what a run needs (the study's check imported the
    model's modules), so a worker starts in milliseconds and imports only the rest; the
    fork server would first import all of it once more, in a new interpreter (~0.3 s
    before the first run starts). Else forked from a fork server that has imported the
    worker modules: safe whatever threads this process runs, and a pool starts in
    milliseconds once the server is up (unlike spawn, which imports everything anew in
    every worker). A main program without a file (read from stdin) gets plain fork.
    """
    methods = multiprocessing.get_all_start_methods()
    main_file = getattr(sys.modules.get("__main__"), "__file__", None)
    if main_file is not None and not Path(main_file).is_file() and "fork" in methods:
        # a program read from stdin ('<stdin>'): spawned workers could not re-import it
        return multiprocessing.get_context("fork")
    if sys.platform == "linux" and "fork" in methods and _single_threaded():
        return multiprocessing.get_context("fork")
    limit_blas_threads()  # before the fork server (or a spawned worker) imports numpy
    if "forkserver" not in methods:
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(WORKER_MODULES))
    return ctx


def _init_worker(length_ranges: dict[Any, Any] | None = None, pids: Any = None) -> None:
    """Pool worker initializer: Ctrl-C stops only the running simulation (it handles SIGINT),
    SIGTERM ends the worker (not the handler a forked worker inherits from the sweep),
    the modules a run needs are imported before the first run's clock starts, and the
    muscle length ranges the sweep's check swept in the parent (``length_ranges``:
    :func:`musclerun.muscles.length_ranges`) are this worker's too. The worker's pid goes
    to ``pids`` (a queue of the pool's), so that a stop can reach its running run."""
    if pids is not None:
        pids.put(os.getpid())
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    for name in WORKER_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    if length_ranges:
        from musclerun.muscles import seed_length_ranges

        seed_length_ranges(length_ranges)


class Executor:
    """Runs tasks (:func:`~musclerun.sweep.task.run_task` on plain data) and yields their
    records in completion order; stays open between batches (a search runs one batch per
    generation on the same workers) until :meth:`close`.

    Adding an executor (a Slurm or Ray launcher) means one subclass with :meth:`run` (and
    :meth:`close` if it holds resources), its field and branch in :class:`ExecutorChoice`,
    and its option in the CLI.
    """

    name = "serial"

    def run(
        self, tasks: Sequence[dict[str, Any]], stop: threading.Event
    ) -> Iterator[dict[str, Any]]:
        """Run in this process, one task after the other, until ``stop`` is set."""
        for task in tasks:
            if stop.is_set():
                return
            yield run_task(task)

    def close(self) -> None:
        """Release the workers (nothing to release in this process)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class ExecutorChoice:
    """Which executor a sweep or a search runs on: this process, a local process pool or
    Dask; what the ``--workers`` and ``--dask`` options ask for.

    Args:
        workers: parallel processes (None: the number of cores); 1 runs in this process;
            with ``dask="local"`` the number of Dask workers.
        dask: None for this process or a local pool; ``"local"`` for a Dask LocalCluster; or
            the address of a running Dask scheduler (``"tcp://host:8786"``).

    Raises:
        MusclerunError: ``workers`` < 1 (at construction, before anything runs).
    """

    workers: int | None = None
    dask: str | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and int(self.workers) < 1:
            raise MusclerunError(f"workers must be >= 1, got {self.workers}")

    @property
    def worker_count(self) -> int:
        """:attr:`workers`, or the number of cores when None."""
        return (os.cpu_count() or 1) if self.workers is None else int(self.workers)

    def open(self, size: int | None = None) -> Executor:
        """The executor: Dask with :attr:`worker_count` workers, else this process (one
        worker) or a local pool of :attr:`worker_count` workers, at most ``size`` (the most
        tasks a batch will have).

        Raises:
            MusclerunError: the Dask cluster cannot be started or reached.
        """
        n = self.worker_count
        if self.dask is not None:
            return DaskExecutor(self.dask, n)
        if size is not None:
            n = min(n, size)
        if n <= 1:
            return Executor()
        return PoolExecutor(n)

    def describe(self) -> str:
        """The choice in words: ``this process``, ``a process pool of 4 workers``, ``a Dask
        LocalCluster of 4 workers``, ``the Dask scheduler at tcp://host:8786``."""
        if self.dask == "local":
            return f"a Dask LocalCluster of {self.worker_count} workers"
        if self.dask is not None:
            return f"the Dask scheduler at {self.dask}"
        if self.worker_count <= 1:
            return "this process"
        return f"a process pool of {self.worker_count} workers"

    def args(self) -> list[str]:
        """The command-line options that make this choice again (``--workers N``, then
        ``--dask WHERE``; none for the defaults), for the resume lines."""
        args: list[str] = []
        if self.workers is not None:
            args += ["--workers", str(self.workers)]
        if self.dask is not None:
            args += ["--dask", self.dask]
        return args


class PoolExecutor(Executor):
    """A local process pool (forked from a server that has imported the worker modules)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.name = f"process pool ({workers} workers)"
        self._executor: ProcessPoolExecutor | None = None
        self._pids: Any = None  # the workers' pids, as each one started (_init_worker)
        self._worker_pids: set[int] = set()

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            # small: a compiled model (~0.85 MB for the hexapod) would be piped to each
            # worker in turn, which cost more than the worker compiling it (~4 ms)
            from musclerun.muscles import length_ranges

            context = _mp_context()
            self._pids, self._worker_pids = context.SimpleQueue(), set()
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=context,
                initializer=_init_worker,
                initargs=(length_ranges(), self._pids),
            )
        return self._executor

    def _interrupt_workers(self) -> None:
        """SIGINT to every pool worker: a running simulation stops and finishes its log."""
        while self._pids is not None and not self._pids.empty():
            self._worker_pids.add(int(self._pids.get()))
        for pid in sorted(self._worker_pids):
            try:
                os.kill(pid, signal.SIGINT)
            except OSError:  # it has ended
                pass

    def run(
        self, tasks: Sequence[dict[str, Any]], stop: threading.Event
    ) -> Iterator[dict[str, Any]]:
        """Results in completion order. Once ``stop`` is set, runs not yet started are
        cancelled and the running ones are told to stop (they come back ``interrupted``, or
        completed if they were being analysed); the pool is then closed."""
        executor = self._pool()
        futures: dict[Future[dict[str, Any]], dict[str, Any]] = {}
        for k, task in enumerate(tasks):
            try:
                futures[executor.submit(run_task, task)] = task
            except BrokenProcessPool as err:  # a worker died: the pool takes no more runs
                for rest in tasks[k:]:
                    yield failed_record(rest, err)
                self.close()
                break
        pending = set(futures)
        stopping = False
        try:
            while pending:
                if stop.is_set() and not stopping:
                    stopping = True
                    for fut in pending:
                        fut.cancel()
                    self._interrupt_workers()
                    pending = {f for f in pending if not f.cancelled()}
                    continue
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: futures[f]["run_id"]):
                    if fut.cancelled():
                        continue
                    try:
                        yield fut.result()
                    except Exception as err:  # noqa: BLE001 - a dead worker fails its run only
                        yield failed_record(futures[fut], err)
                        if isinstance(err, BrokenProcessPool):
                            self._executor = None  # the next batch gets a fresh pool
        finally:
            if pending or stopping:  # left early: do not leave runs behind
                for fut in pending:
                    fut.cancel()
                self.close()

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None


class DaskExecutor(Executor):
    """A Dask cluster: ``"local"`` starts a LocalCluster, else the address of a scheduler."""

    def __init__(self, address: str, workers: int) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise MusclerunError(
                "--dask needs the dask.distributed package: pip install 'dask[distributed]'"
            ) from None
        self.name = f"dask {address}"
        self.cluster = None
        try:
            if address == "local":
                limit_blas_threads()  # the cluster's worker processes inherit it
                self.cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    preload=list(WORKER_MODULES),  # each worker starts prepared, as a pool's
                )
                self.client = Client(self.cluster)
            else:
                self.client = Client(address, timeout="20s")
        except (OSError, TimeoutError, ValueError) as err:
            if self.cluster is not None:
                self.cluster.close()
            raise MusclerunError(
                f"--dask {address}: cannot start or reach the cluster: {one_line(err)}"
            ) from None

    def run(
        self, tasks: Sequence[dict[str, Any]], stop: threading.Event
    ) -> Iterator[dict[str, Any]]:
        """Results in completion order; once ``stop`` is set, unfinished runs are cancelled."""
        from dask.distributed import wait as dask_wait

        futures = {self.client.submit(run_task, task, pure=False): task for task in tasks}
        try:
            remaining = list(futures)
            while remaining and not stop.is_set():
                try:  # woken by the first run that ends (the stop request within 0.2 s)
                    dask_wait(remaining, timeout=0.2, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    continue
                done = [f for f in remaining if f.done()]
                remaining = [f for f in remaining if not f.done()]
                for fut in sorted(done, key=lambda f: futures[f]["run_id"]):
                    try:
                        yield fut.result()
                    except Exception as err:  # noqa: BLE001 - a killed worker fails its run
                        yield failed_record(futures[fut], err)
        finally:
            self.client.cancel(list(futures))

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


class Batch:
    """Runs batches of tasks on one executor until SIGINT/SIGTERM (Ctrl-C) stops them.

    The block of ``with Batch(...) as batch`` is what a sweep or a search does while it
    runs: in it SIGINT and SIGTERM set :attr:`stop`, and a second signal raises
    KeyboardInterrupt, which the end of the block swallows (stop at once). Either way
    :attr:`interrupted` is True afterwards. The executor opens at :meth:`open` or the first
    :meth:`run`, stays open for the next batches (a search runs one per generation), and is
    closed at the end of the block.

    Args:
        choice: the executor (default: a local pool of as many workers as cores).
    """

    def __init__(self, choice: ExecutorChoice | None = None) -> None:
        self.choice = ExecutorChoice() if choice is None else choice
        self.stop = threading.Event()
        self.interrupted = False
        self.executor_name = ""  # the executor's name once opened
        self._executor: Executor | None = None
        self._signals = ExitStack()

    def __enter__(self) -> Batch:
        self.stop = self._signals.enter_context(stop_on_signals(second_raises=True))
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> bool:
        second = exc_type is not None and issubclass(exc_type, KeyboardInterrupt)
        try:
            if self._executor is not None:
                self._executor.close()
        except KeyboardInterrupt:  # a second signal while the workers were released
            second = True
        finally:
            self._executor = None
            self._signals.close()
        self.interrupted = second or self.stop.is_set()
        return second

    def open(self, size: int) -> Executor:
        """The executor, opened unless it is open (:meth:`ExecutorChoice.open`: a local
        pool of at most ``size`` workers, the most tasks a batch will have).

        Raises:
            MusclerunError: the Dask cluster cannot be started or reached.
        """
        if self._executor is None:
            self._executor = self.choice.open(size)
            self.executor_name = self._executor.name
        return self._executor

    def run(self, tasks: Sequence[dict[str, Any]]) -> Iterator[dict[str, Any]]:
        """Run ``tasks`` (opening the executor for ``len(tasks)`` if it is not open) and
        yield their records in completion order.

        Once :attr:`stop` is set, no more runs start and the running ones stop (they come
        back ``interrupted``); a run that comes back ``interrupted`` sets :attr:`stop`.
        """
        stream = self.open(len(tasks)).run(tasks, self.stop)
        try:
            for record in stream:
                yield record
                if record["status"] == "interrupted":
                    self.stop.set()  # a run stopped by a signal stops the batch
        finally:
            close = getattr(stream, "close", None)
            if close is not None:
                close()
