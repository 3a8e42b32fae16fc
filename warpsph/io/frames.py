"""Per-frame particle data as ``frames/frame_NNNNN.npz`` (output format ``npz``).

The lightest format: no export library needed (e.g. on a GPU machine with only Warp and numpy).
Each frame holds the simulated time and the per-particle arrays, and is written atomically.
"""

from __future__ import annotations

import functools
import io
from collections.abc import Callable
from pathlib import Path

import numpy as np

from warpsph.atomic import atomic_write_bytes


class NpzSink:
    """Writes frames into ``frames/`` under a run directory."""

    def __init__(self, run_dir: Path):
        self.folder = run_dir / "frames"
        self.folder.mkdir(parents=True, exist_ok=True)

    def write(self, index: int, time: float, fields: dict[str, np.ndarray]) -> None:
        buffer = io.BytesIO()
        np.savez(buffer, time=np.float64(time), **fields)
        atomic_write_bytes(self.folder / f"frame_{index:05d}.npz", buffer.getvalue())

    def resume(self, done: list[tuple[int, float]]) -> None:
        """Nothing to carry: each frame is its own file."""

    def flush(self) -> None:
        """Nothing is pending: a frame is on disk when ``write`` returns."""

    def close(self) -> None:
        """Nothing is held open."""


def npz_frames(run_dir: Path) -> list[Callable[[], dict[str, np.ndarray]]]:
    """One loader per stored frame, in order; each returns {time, position, id, fields...}."""

    def load(path: Path) -> dict[str, np.ndarray]:
        with np.load(path) as data:
            return {key: data[key] for key in data.files}

    return [functools.partial(load, p) for p in sorted((run_dir / "frames").glob("frame_*.npz"))]
