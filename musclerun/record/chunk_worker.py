"""The thread that compresses and writes a log's chunks while the caller computes."""

from __future__ import annotations

from collections.abc import Callable


class ChunkWorker:
    """A thread that runs a writer's chunk jobs in order, one waiting at most
    (``LogWriter(background=True)``): a chunk can be queued while the one before is still
    being written. lz4, zlib and the file release the GIL, so the chunk is compressed and
    written while the caller computes."""

    def __init__(self) -> None:
        import queue
        import threading

        self._jobs: queue.Queue[Callable[[], None] | None] = queue.Queue(maxsize=1)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._loop, name="musclerun-log", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            job = self._jobs.get()
            try:
                if job is None:
                    return
                if self._error is None:  # after an error the rest is not written
                    job()
            except BaseException as e:  # raised in the caller's thread by _raise()
                self._error = e
            finally:
                self._jobs.task_done()

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def submit(self, job: Callable[[], None]) -> None:
        """Queues a job (waits while one is already waiting); raises an earlier job's error.

        Not waiting for the job being written matters where chunks end close together (a
        chunk full at ``chunk_size`` just before the flush interval ends the next): waiting
        for each chunk made a run that logs every physics step about 9% slower."""
        self._raise()
        self._jobs.put(job)

    def drain(self) -> None:
        """Waits until every queued job has run; raises a job's error."""
        self._jobs.join()
        self._raise()

    def stop(self) -> None:
        """Runs what is queued, then ends the thread (never raises)."""
        if self._thread.is_alive():
            self._jobs.put(None)
            self._thread.join()
