"""Per-frame particle data as ``frames/frame_NNNNN.npz``, each file written atomically.

A frame is written to a temporary file in the same folder and renamed into place, so a reader
(or an interrupted run) only ever sees complete frames. Export to USD and VTU reads these.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: Path, data: dict) -> None:
    atomic_write_bytes(path, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())


def frame_path(run_dir: Path, index: int) -> Path:
    return run_dir / "frames" / f"frame_{index:05d}.npz"


def write_frame(run_dir: Path, index: int, time: float, fields: dict[str, np.ndarray]) -> Path:
    """Store one output frame: simulated time (s) and per-particle arrays (SI units)."""
    path = frame_path(run_dir, index)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    np.savez(buffer, time=np.float64(time), **fields)
    atomic_write_bytes(path, buffer.getvalue())
    return path


def read_frame(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


def list_frames(run_dir: Path) -> list[Path]:
    return sorted((run_dir / "frames").glob("frame_*.npz"))
