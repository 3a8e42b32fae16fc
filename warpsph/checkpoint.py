"""Checkpoints: the whole solver state of a run at a frame, from which ``warpsph run --resume``
continues it (after a kill, or to extend it with a later ``--end-time``).

``checkpoints/checkpoint_NNNNN.npz`` (NNNNN the frame) holds the active particles' carried fields
(x, v, ρ, ids and the scheme's scalars), the clock, the time step's maxima, the emitters' next layer
times, the scheme's solve counters, the monitor's baselines and the frames written so far; not the
neighbour lists or the cell order, which the next substep rebuilds (every run rebuilds them at
every frame's start, so on the CPU a resumed run repeats the uninterrupted one bit for bit, and a
run with checkpoints the same run without them).
Gates need nothing: their position is a function of the clock. The file is written atomically
(a kill during the write leaves the previous checkpoints as they were); its last 64 bytes are the
SHA-256 of the rest. A truncated or altered file, one written by another checkpoint version or for
another scene (its digest without ``time.end_time``) is refused with one line.
"""

from __future__ import annotations

import hashlib
import io
import json
import re
import zipfile
from pathlib import Path

import numpy as np
import warp as wp

from warpsph.atomic import atomic_write_bytes
from warpsph.config import Scene
from warpsph.errors import ConfigError

VERSION = 2
FOLDER = "checkpoints"
DIGEST = 64  # hex characters of the trailing SHA-256


def scene_key(scene: Scene) -> str:
    """The scene's digest with its end time left out: a run may be extended."""
    data = scene.model_dump(mode="json")
    data["time"].pop("end_time")
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def encode(sim, monitor, run: dict) -> bytes:
    """The checkpoint of frame ``run["frame"]``: an npz of the state and a JSON record, then its SHA-256."""
    st = sim.state
    arrays = {f"state_{k}": a[: st.count].numpy() for k, a in enumerate(st.carried())}
    arrays |= {f"device_{k}": a.numpy() for k, a in enumerate((sim.clock, sim.stats, *sim.device_state))}
    meta = {
        "version": VERSION,
        "scene": scene_key(sim.scene),
        "count": st.count,
        "next_id": sim.next_id,
        "emitted": sim.emitted,
        "steps": sim.steps,
        "emitters": [e.next_time for e in sim.emitters],
        "monitor": monitor.state(),
        "run": run,
    }
    buffer = io.BytesIO()
    np.savez(buffer, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
    data = buffer.getvalue()
    return data + hashlib.sha256(data).hexdigest().encode()


def path_of(run_dir: Path, frame: int) -> Path:
    return run_dir / FOLDER / f"checkpoint_{frame:05d}.npz"


def write_checkpoint(path: Path, data: bytes, keep: int) -> None:
    """Write a checkpoint atomically, then remove all but the newest ``keep``."""
    path.parent.mkdir(exist_ok=True)
    atomic_write_bytes(path, data)
    for old in _files(path.parent.parent)[:-keep]:
        old.unlink()


def load(path: Path, scene: Scene) -> dict:
    """The checkpoint at ``path``, checked: its checksum, its version and its scene."""
    data = path.read_bytes()
    body, digest = data[:-DIGEST], data[-DIGEST:]
    if len(data) <= DIGEST or hashlib.sha256(body).hexdigest().encode() != digest:
        raise ConfigError(f"{path}: checkpoint is truncated or corrupted (checksum mismatch); delete it to resume "
                          "from the one before")  # fmt: skip
    try:
        with np.load(io.BytesIO(body), allow_pickle=False) as npz:
            content = {k: npz[k] for k in npz.files}
        meta = json.loads(content.pop("meta").tobytes())
        if not isinstance(meta, dict):
            raise ValueError("its record is not a mapping")
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise ConfigError(f"{path}: checkpoint is damaged ({exc}); delete it to resume from the one before") from None
    if meta.get("version") != VERSION:
        raise ConfigError(f"{path}: checkpoint version {meta.get('version')} is not this warpsph's ({VERSION}); "
                          "rerun the scene from the start")  # fmt: skip
    if meta.get("scene") != scene_key(scene):
        raise ConfigError(f"{path}: checkpoint of another scene (digest {str(meta.get('scene'))[:12]}…); "
                          "resume it with its own scene.resolved.yaml (only time.end_time may change)")  # fmt: skip
    return {"meta": meta, **content}


def _files(run_dir: Path) -> list[Path]:
    """The run's checkpoint files, oldest first (names of another form are not checkpoints)."""
    return sorted(p for p in (run_dir / FOLDER).glob("checkpoint_*.npz") if re.fullmatch(r"checkpoint_\d{5,}", p.stem))


def newest_frame(run_dir: Path) -> int | None:
    """The frame of the newest checkpoint file in ``run_dir`` (None without one)."""
    files = _files(run_dir)
    return int(files[-1].stem.rpartition("_")[2]) if files else None


def latest(run_dir: Path, scene: Scene) -> dict:
    """The newest checkpoint of ``run_dir``."""
    files = _files(run_dir)
    if not files:
        raise ConfigError(f"{run_dir}: no checkpoint to resume from; set output.checkpoint in the scene and rerun")
    return load(files[-1], scene)


def restore(sim, monitor, checkpoint: dict) -> dict:
    """Put the checkpoint's state into a freshly built ``sim`` and ``monitor``; returns the run's
    own record (frame, frame times, density errors, phases)."""
    meta, st = checkpoint["meta"], sim.state
    st.count = meta["count"]
    for k, array in enumerate(st.carried()):
        values = checkpoint[f"state_{k}"]
        wp.copy(array, wp.array(values, dtype=array.dtype, device=sim.device), count=len(values))
    for k, array in enumerate((sim.clock, sim.stats, *sim.device_state)):
        array.assign(checkpoint[f"device_{k}"])
    sim.next_id, sim.emitted, sim.steps = meta["next_id"], meta["emitted"], meta["steps"]
    for emitter, next_time in zip(sim.emitters, meta["emitters"]):
        emitter.next_time = next_time
    sim.neighbors.invalidate()
    monitor.restore(meta["monitor"])
    return meta["run"]
