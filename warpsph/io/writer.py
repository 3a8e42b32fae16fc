"""Frames leave the solver's path: each output sink writes on its own background thread, in order."""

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


class _SinkThread:
    """One sink fed through a bounded queue by one thread; the first error is kept for the caller."""

    def __init__(self, sink: Sink, depth: int):
        self.sink = sink
        self.seconds = 0.0  # wall time this sink spent writing
        self.error: BaseException | None = None
        self.queue: queue.Queue = queue.Queue(maxsize=depth)
        self.thread = threading.Thread(target=self._work, name=f"warpsph-{type(sink).__name__}", daemon=True)
        self.thread.start()

    def _guarded(self, call, *args) -> None:
        start = time.perf_counter()
        try:
            call(*args)
        except OSError as exc:
            self.error = OutputError(f"{exc.filename or 'output'}: cannot write ({exc.strerror or exc})")
        except BaseException as exc:  # surfaced to the caller by FrameWriter
            self.error = exc
        self.seconds += time.perf_counter() - start

    def _work(self) -> None:
        while (item := self.queue.get()) is not None:
            if self.error is None:
                self._guarded(self.sink.write, *item)

    def stop(self) -> None:
        self.queue.put(None)
        self.thread.join()
        if self.error is None:
            self._guarded(self.sink.close)


class FrameWriter:
    """Hands every frame to every sink; sinks write concurrently, each keeps frame order."""

    def __init__(self, sinks: list[Sink], depth: int = 2):
        self.sinks = sinks
        self._threads = [_SinkThread(sink, depth) for sink in sinks]

    @property
    def seconds(self) -> dict[str, float]:
        """Busy wall time of each sink's thread (s)."""
        return {type(t.sink).__name__: t.seconds for t in self._threads}

    def _raise(self) -> None:
        for t in self._threads:
            if t.error is not None:
                raise t.error

    def submit(self, index: int, time_s: float, fields: dict[str, np.ndarray]) -> None:
        """Queue a frame for every sink; ``fields`` must not be changed afterwards (pass copies)."""
        self._raise()
        for t in self._threads:
            t.queue.put((index, time_s, fields))

    def close(self) -> None:
        """Write what is queued, stop the threads, close the sinks; re-raise a writing error."""
        for t in self._threads:
            t.stop()
        self._raise()
