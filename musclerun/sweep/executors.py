"""Executors: run the tasks in this process, on a process pool or on Dask."""

from __future__ import annotations

import importlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from musclerun.errors import (
    MusclerunError,
)
from musclerun.sweep.task import _failed_record, _one_line, run_task

# Modules a worker needs, imported once in the fork server (not per worker or per run).
WORKER_MODULES = (
    "musclerun.sweep.task",
    "musclerun.simulate",
    "musclerun.expand",
    "musclerun.analysis",
)


def _mp_context() -> multiprocessing.context.BaseContext:
    """Workers are forked from a fork server that has imported the worker modules.

    Safe whatever threads this process runs (unlike a plain fork), and a pool starts
    in milliseconds once the server is up (unlike spawn, which imports everything anew
    in every worker). A main program without a file (read from stdin) gets plain fork.
    """
    methods = multiprocessing.get_all_start_methods()
    main_file = getattr(sys.modules.get("__main__"), "__file__", None)
    if main_file is not None and not Path(main_file).is_file() and "fork" in methods:
        # a program read from stdin ('<stdin>'): spawned workers could not re-import it
        return multiprocessing.get_context("fork")
    if "forkserver" not in methods:
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(WORKER_MODULES))
    return ctx


def _init_worker() -> None:
    """Pool worker initializer: Ctrl-C stops only the running simulation (it handles SIGINT),
    and the modules a run needs are imported before the first run's clock starts."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in WORKER_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            pass


def _serial(tasks: Sequence[dict[str, Any]], stop: threading.Event) -> Iterator[dict[str, Any]]:
    for task in tasks:
        if stop.is_set():
            return
        yield run_task(task)


def _interrupt_workers(executor: ProcessPoolExecutor) -> None:
    """SIGINT to every pool worker: a running simulation stops and finishes its log."""
    processes = getattr(executor, "_processes", None) or {}
    for process in list(processes.values()):
        try:
            if process.pid is not None:
                os.kill(process.pid, signal.SIGINT)
        except (OSError, ValueError):
            pass


def _pool(
    tasks: Sequence[dict[str, Any]], workers: int, stop: threading.Event
) -> Iterator[dict[str, Any]]:
    """Runs on a local process pool; results in completion order.

    Once ``stop`` is set, runs not yet started are cancelled and the running ones are told
    to stop (they come back ``interrupted``, or completed if they were being analysed).
    """
    executor = ProcessPoolExecutor(
        max_workers=workers, mp_context=_mp_context(), initializer=_init_worker
    )
    futures: dict[Future[dict[str, Any]], dict[str, Any]] = {}
    try:
        for k, task in enumerate(tasks):
            try:
                futures[executor.submit(run_task, task)] = task
            except BrokenProcessPool as err:  # a worker died: the pool takes no more runs
                for rest in tasks[k:]:
                    yield _failed_record(rest, err)
                break
        pending = set(futures)
        stopping = False
        while pending:
            if stop.is_set() and not stopping:
                stopping = True
                for fut in pending:
                    fut.cancel()
                _interrupt_workers(executor)
                pending = {f for f in pending if not f.cancelled()}
                continue
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: futures[f]["run_id"]):
                if fut.cancelled():
                    continue
                try:
                    yield fut.result()
                except Exception as err:  # noqa: BLE001 - a dead worker fails its run only
                    yield _failed_record(futures[fut], err)
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def _dask(
    tasks: Sequence[dict[str, Any]], address: str, workers: int, stop: threading.Event
) -> Iterator[dict[str, Any]]:
    """Runs on a Dask cluster: ``"local"`` starts a LocalCluster, else an address to join.

    Once ``stop`` is set, the runs not yet finished are cancelled.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise MusclerunError(
            "--dask needs the dask.distributed package: pip install 'dask[distributed]'"
        ) from None
    cluster = None
    try:
        if address == "local":
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
        else:
            client = Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError) as err:
        if cluster is not None:
            cluster.close()
        raise MusclerunError(
            f"--dask {address}: cannot start or reach the cluster: {_one_line(err)}"
        ) from None
    try:
        futures = {client.submit(run_task, task, pure=False): task for task in tasks}
        try:
            remaining = list(futures)
            while remaining and not stop.is_set():
                done = [f for f in remaining if f.done()]
                if not done:
                    time.sleep(0.05)
                    continue
                remaining = [f for f in remaining if not f.done()]
                for fut in sorted(done, key=lambda f: futures[f]["run_id"]):
                    try:
                        yield fut.result()
                    except Exception as err:  # noqa: BLE001 - a killed worker fails its run
                        yield _failed_record(futures[fut], err)
        finally:
            client.cancel(list(futures))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
