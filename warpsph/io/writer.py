"""Frames leave the solver's path: a background thread hands them to every output sink in order."""

from __future__ import annotations

import queue
import threading
import time
from typing import Protocol

import numpy as np

from warpsph.errors import OutputError


class Sink(Protocol):
    def write(self, index: int, time: float, fields: dict[str, np.ndarray]) -> None: ...

    def close(self) -> None: ...


class FrameWriter:
    """Queue of frames (at most ``depth`` waiting) written by one thread; errors surface on the caller."""

    def __init__(self, sinks: list[Sink], depth: int = 2):
        self.sinks = sinks
        self.seconds = 0.0  # wall time spent writing, on the writer thread
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._work, name="warpsph-writer", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while (item := self._queue.get()) is not None:
            if self._error is None:
                start = time.perf_counter()
                try:
                    for sink in self.sinks:
                        sink.write(*item)
                except OSError as exc:
                    self._error = OutputError(f"{exc.filename or 'output'}: cannot write ({exc.strerror or exc})")
                except BaseException as exc:  # surfaced to the caller in _raise
                    self._error = exc
                self.seconds += time.perf_counter() - start
            self._queue.task_done()

    def _raise(self) -> None:
        if self._error is not None:
            raise self._error

    def submit(self, index: int, time_s: float, fields: dict[str, np.ndarray]) -> None:
        """Queue a frame; ``fields`` must not be changed afterwards (pass copies)."""
        self._raise()
        self._queue.put((index, time_s, fields))

    def close(self) -> None:
        """Write what is queued, stop the thread, close the sinks; re-raise a writing error."""
        self._queue.put(None)
        self._thread.join()
        for sink in self.sinks:
            sink.close()
        self._raise()
