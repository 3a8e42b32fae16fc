"""Frames leave the solver's path. By default the sinks run in a writer process of their own
(a fresh interpreter, ``python -c``, in its own session, fed through a pipe; it never imports the
caller's main module, so scripts need no ``__main__`` guard, and daemonic workers such as dask's
may start it): the simulation thread launches thousands of Warp kernels per frame and each launch
needs the GIL, which base64 encoding, XML and USD's Python bindings would otherwise hold. Inside
that process each frame's surface is reconstructed once (``output.surface``) and handed to every
sink with the particles, and each sink writes on its own thread, in frame order. Memory stays bounded: frames wait
for the writer process up to a byte budget (``BUFFER_BYTES``, enough to cover the process's start
and a slow frame) and every queue inside it is bounded, so a writer that falls behind for longer
makes the simulation wait.

If the simulating process is killed, the writer process reads the end of its pipe, writes the
frames it already has, closes its sinks and exits; every file it writes appears atomically.
"""

from __future__ import annotations

import contextlib
import os
import queue
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from warpsph.checkpoint import write_checkpoint
from warpsph.config import Scene
from warpsph.errors import ConfigError, OutputError
from warpsph.io.sinks import Sink, make_sinks, preload, wants_sinks
from warpsph.reader import scene_from_dict
from warpsph.surface import wants_surface, with_surface


class Barrier:
    """A file written once every sink has written every frame queued before it: a checkpoint,
    which then never names a frame that a kill could have left unwritten."""

    def __init__(self, path: Path, data: bytes, keep: int, parties: int):
        self.path, self.data, self.keep, self.left = path, data, keep, parties
        self.lock = threading.Lock()

    def arrive(self) -> None:
        with self.lock:
            self.left -= 1
            if self.left == 0:
                write_checkpoint(self.path, self.data, self.keep)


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
        except BaseException as exc:  # surfaced to the caller by SinkThreads
            self.error = exc
        self.seconds += time.perf_counter() - start

    def _work(self) -> None:
        while (item := self.queue.get()) is not None:
            if isinstance(item, Barrier):  # every frame before it is on disk: say so
                if self.error is None:
                    self._guarded(self.sink.flush)
                self._guarded(item.arrive)
            elif self.error is None:
                self._guarded(self.sink.write, *item)

    def stop(self) -> None:
        self.queue.put(None)
        self.thread.join()
        if self.error is None:
            self._guarded(self.sink.close)


class SinkThreads:
    """Hands every frame to every sink; sinks write concurrently, each keeps frame order."""

    def __init__(self, sinks: list[Sink], depth: int = 2):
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

    def checkpoint(self, path: Path, data: bytes, keep: int) -> None:
        """Write ``data`` to ``path`` once every sink has written the frames queued so far."""
        self._raise()
        barrier = Barrier(path, data, keep, len(self._threads))
        for t in self._threads:
            t.queue.put(barrier)

    def close(self) -> None:
        """Write what is queued, stop the threads, close the sinks; re-raise a writing error."""
        for t in self._threads:
            t.stop()
        self._raise()


ERRORS = {"OutputError": OutputError, "ConfigError": ConfigError}
BUFFER_BYTES = 512 * 2**20  # frames waiting for the writer process (a frame larger than this still goes)


def _describe(exc: BaseException) -> tuple[str, str]:
    """(class name the parent re-raises, message) of an error in the writer process."""
    if isinstance(exc, OSError):
        return "OutputError", f"{exc.filename or 'output'}: cannot write ({exc.strerror or exc})"
    if isinstance(exc, ConfigError):
        return type(exc).__name__, str(exc)
    return "Error", f"{type(exc).__name__}: {exc}"


def serve(frames_fd: int, status_fd: int) -> None:
    """The writer process: the scene (then it imports its sinks' libraries), the run directory (or
    the end of the pipe if the run was rejected), then frames from ``frames_fd`` until "close" or the
    end of the pipe; errors and the sinks' busy times go back on ``status_fd``."""
    frames, status = Connection(frames_fd, writable=False), Connection(status_fd, readable=False)
    threads = None
    try:
        scene = scene_from_dict(frames.recv(), "scene")
        preload(scene)
        try:
            out_dir, done = frames.recv()
        except EOFError:  # abandoned before anything was written
            return
        threads = SinkThreads(make_sinks(scene, Path(out_dir), done))
        surface_s = 0.0  # wall time of the surface reconstructions, before the sinks' threads
        while True:
            try:
                message = frames.recv()
            except EOFError:  # the simulating process is gone: keep what was sent
                break
            if message[0] == "close":
                break
            if message[0] == "checkpoint":
                threads.checkpoint(Path(message[1]), frames.recv_bytes(), message[2])
                continue
            _, index, time_s, layout = message
            fields = {
                name: np.frombuffer(frames.recv_bytes(), dtype=dtype).reshape(shape) for name, dtype, shape in layout
            }
            if wants_surface(scene):
                start = time.perf_counter()
                fields = with_surface(scene, fields)
                surface_s += time.perf_counter() - start
            threads.submit(index, time_s, fields)
        threads.close()
        seconds = {**threads.seconds, **({"surface": surface_s} if wants_surface(scene) else {})}
        with contextlib.suppress(OSError):  # the simulating process may be gone (Ctrl-C): no one to tell
            status.send(("closed", seconds))
    except BaseException as exc:
        with contextlib.suppress(OSError):
            status.send(("error", *_describe(exc)))
        if threads is not None:
            with contextlib.suppress(BaseException):  # the first error is the one reported
                threads.close()


class WriterProcess:
    """The sinks of ``scene`` in a child process, started at once so that it has imported its
    libraries by the time the solver is built; ``open`` names the run directory, ``submit`` returns
    as soon as the frame is queued."""

    def __init__(self, scene: Scene, buffer_bytes: int = BUFFER_BYTES, holds: tuple[int, ...] = ()):
        """``holds``: descriptors the child keeps open for its life, e.g. the run folder's lock,
        which then outlives a killed simulating process while its writer still writes."""
        frames_in, frames_out = os.pipe()
        status_in, status_out = os.pipe()
        code = f"from warpsph.io.writer import serve; serve({frames_in}, {status_out})"
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}  # finds warpsph as we do
        self._process = subprocess.Popen(
            [sys.executable, "-c", code],
            pass_fds=(frames_in, status_out, *holds),
            env=env,
            start_new_session=True,  # a terminal's Ctrl-C is the simulating process's to handle
        )
        os.close(frames_in)
        os.close(status_out)
        self._frames = Connection(frames_out, readable=False)
        self._status = Connection(status_in, writable=False)
        self._frames.send(scene.model_dump(mode="json"))
        self.seconds: dict[str, float] = {}
        self._error: BaseException | None = None
        self._queue: queue.Queue = queue.Queue()
        self._buffer_bytes = buffer_bytes
        self._queued_bytes = 0  # of the frames not yet sent
        self._space = threading.Condition()
        self._sender = threading.Thread(target=self._send, name="warpsph-writer-pipe", daemon=True)

    def open(self, out_dir: Path, done: list[tuple[int, float]] = ()) -> None:
        """Start writing into ``out_dir`` (it exists and is writable), after the frames ``done``
        (index, time s) of a resumed run."""
        self._frames.send((str(out_dir), list(done)))
        self._sender.start()

    def abandon(self) -> None:
        """The run was rejected before its output directory: the writer process exits, writing nothing."""
        self._frames.close()
        self._status.close()
        self._process.wait()

    def _send(self) -> None:
        item = None
        try:
            while (item := self._queue.get()) is not None:
                if item[0] == "checkpoint":
                    _, path, data, keep, size = item
                    self._frames.send(("checkpoint", str(path), keep))
                    self._frames.send_bytes(data)
                    self._sent(size)
                    continue
                _, index, time_s, fields, size = item
                arrays = {name: np.ascontiguousarray(a) for name, a in fields.items()}
                layout = [(name, a.dtype.str, a.shape) for name, a in arrays.items()]
                self._frames.send(("frame", index, time_s, layout))
                for a in arrays.values():  # raw bytes, no pickling; an empty frame (no particles yet) too
                    self._frames.send_bytes(memoryview(a.reshape(-1).view(np.uint8)))
                self._sent(size)
            self._frames.send(("close",))
        except OSError:  # the writer process has stopped; its status says why
            pass
        except BaseException as exc:
            self._error = exc
        if item is not None:  # never leave the simulation blocked on a full buffer: take frames until close
            self._sent(item[-1])
            while (item := self._queue.get()) is not None:
                self._sent(item[-1])

    def _sent(self, size: int) -> None:
        with self._space:
            self._queued_bytes -= size
            self._space.notify_all()

    def _poll(self, wait: bool) -> None:
        while self._error is None and (wait or self._status.poll()):
            try:
                message = self._status.recv()
            except EOFError:
                self._error = OutputError(f"writer process exited with code {self._process.wait()}")
                return
            if message[0] == "closed":
                self.seconds = message[1]
                return
            self._error = ERRORS.get(message[1], RuntimeError)(message[2])

    def submit(self, index: int, time_s: float, fields: dict[str, np.ndarray]) -> None:
        """Queue a frame (``fields`` must not be changed afterwards); raises the writer's first error."""
        self._poll(wait=False)
        if self._error is not None:
            raise self._error
        size = sum(a.nbytes for a in fields.values())
        with self._space:
            self._space.wait_for(lambda: self._queued_bytes == 0 or self._queued_bytes + size <= self._buffer_bytes)
            self._queued_bytes += size
        self._queue.put(("frame", index, time_s, fields, size))

    def checkpoint(self, path: Path, data: bytes, keep: int) -> None:
        """Write a checkpoint once the frames submitted before it are on disk (in the writer process)."""
        self._poll(wait=False)
        if self._error is not None:
            raise self._error
        with self._space:
            self._queued_bytes += len(data)
        self._queue.put(("checkpoint", path, data, keep, len(data)))

    def close(self) -> None:
        """Write what is queued, stop the writer process; re-raise its first error."""
        self._queue.put(None)
        self._sender.join()
        self._frames.close()  # after "close", or instead of it if sending failed: the writer stops either way
        self._poll(wait=True)
        self._status.close()
        self._process.wait()  # it holds the run folder's lock until it exits
        if self._error is not None:
            raise self._error


class NoWriter:
    """A scene that writes nothing per frame."""

    seconds: dict[str, float] = {}

    def open(self, out_dir: Path, done: list[tuple[int, float]] = ()) -> None:
        pass

    def abandon(self) -> None:
        pass

    def submit(self, index: int, time_s: float, fields: dict[str, np.ndarray]) -> None:
        pass

    def checkpoint(self, path: Path, data: bytes, keep: int) -> None:
        write_checkpoint(path, data, keep)

    def close(self) -> None:
        pass


def open_writer(scene: Scene, holds: tuple[int, ...] = ()) -> WriterProcess | NoWriter:
    """The writer of a run, not yet open: a writer process (keeping ``holds`` open), unless the
    scene writes nothing."""
    return WriterProcess(scene, holds=holds) if wants_sinks(scene) else NoWriter()
