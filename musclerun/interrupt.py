"""Stopping cleanly on Ctrl-C and SIGTERM: a flag the step loop and the sweep poll."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


@contextmanager
def stop_on_signals(second_raises: bool = False) -> Iterator[threading.Event]:
    """An event set by SIGINT/SIGTERM while the block runs.

    With ``second_raises`` a second signal raises KeyboardInterrupt (stop at once). Outside
    the main thread, where no handler can be installed, the event is only set by the code
    that holds it.
    """
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        if second_raises and stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in old.items():
            signal.signal(s, h)
