"""Read a run's stored frames from whichever format it wrote, and write them in another."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path

import numpy as np

from warpsph.errors import ConfigError
from warpsph.reader import check_frame, run_scene_file


def stored_formats(run_dir: Path) -> list[str]:
    """Formats present in a run directory, cheapest to read first."""
    found = []
    if any((run_dir / "frames").glob("frame_*.npz")):
        found.append("npz")
    if (run_dir / "fluid.pvd").is_file():
        found.append("vtu")
    if (run_dir / "fluid.usdc").is_file() or (run_dir / "fluid.usda").is_file():
        found.append("usd")
    return found


def run_frames(run_dir: Path, exclude: str | None = None) -> list[Callable[[], dict[str, np.ndarray]]]:
    """One loader per stored frame, from the cheapest format the run wrote (not ``exclude``); a
    file that cannot be read, or a frame whose arrays do not fit together, is a :class:`ConfigError`
    naming it (:func:`warpsph.reader.check_frame`)."""
    formats = [f for f in stored_formats(run_dir) if f != exclude]
    if not formats:
        raise ConfigError(f"{run_dir}: no stored frames to read (npz, vtu or usd)")
    try:
        loaders = _loaders(run_dir, formats[0])
    except Exception as exc:  # the libraries raise many kinds for damaged files
        raise ConfigError(
            f"{run_dir}: its {formats[0]} frames cannot be listed ({type(exc).__name__}: {exc}); the run is damaged"
        ) from None
    return [functools.partial(_checked, load, f"{run_dir}: {formats[0]} frame {k}") for k, load in enumerate(loaders)]


def _loaders(run_dir: Path, fmt: str) -> list[Callable[[], dict[str, np.ndarray]]]:
    if fmt == "npz":
        from warpsph.io.frames import npz_frames

        return npz_frames(run_dir)
    if fmt == "vtu":
        from warpsph.io.vtk import vtu_frames

        return vtu_frames(run_dir)
    from warpsph.io.usd import usd_frames

    usd = run_dir / "fluid.usdc"
    return usd_frames(usd if usd.is_file() else run_dir / "fluid.usda")


def _checked(load: Callable[[], dict[str, np.ndarray]], where: str) -> dict[str, np.ndarray]:
    try:
        frame = load()
    except Exception as exc:  # a damaged or missing frame file
        raise ConfigError(f"{where} cannot be read ({type(exc).__name__}: {exc}); the run is damaged") from None
    return check_frame(frame, where)


def checked_run_frames(run_dir: Path, exclude: str | None = None) -> list[Callable[[], dict[str, np.ndarray]]]:
    """:func:`run_frames`, each frame read and checked once first: a command that writes from them
    (export, render) refuses a damaged run before it writes anything."""
    loaders = run_frames(run_dir, exclude)
    for load in loaders:
        load()
    return loaders


def read_run_frames(run_dir: Path, exclude: str | None = None) -> list[dict[str, np.ndarray]]:
    """Every stored frame as {time, position, id, and the stored fields} arrays."""
    return [load() for load in run_frames(run_dir, exclude)]


def export_run(run_dir: Path, to: str | None, surface: bool = False) -> int:
    """Write a finished run's frames as ``to`` (usd or vtu) beside them; returns the frame count.
    With ``surface``, each frame's surface is reconstructed (``output.surface``, else the defaults)
    and written too, as ``to`` or else as every format among usd and vtu that the run stored; the
    particles are then read from the cheapest store (the USD stage itself, if it is the only one:
    each of its frame layers is read before it is replaced)."""
    from warpsph.config import Surface
    from warpsph.io.sinks import make_sinks
    from warpsph.surface import with_surface

    scene = run_scene_file(run_dir)
    formats = (to,) if to else tuple(f for f in ("usd", "vtu") if f in stored_formats(run_dir))
    if not formats:
        raise ConfigError(f"{run_dir}: --surface without --to: the run stored neither usd nor vtu; pass --to")
    update = {"formats": formats, "surface": (scene.output.surface or Surface()) if surface else None}
    scene = scene.model_copy(update={"output": scene.output.model_copy(update=update)})
    frames = checked_run_frames(run_dir, exclude=None if surface else to)
    sinks = make_sinks(scene, run_dir)
    for index, load in enumerate(frames):
        frame = with_surface(scene, load()) if surface else load()
        for sink in sinks:
            sink.write(index, float(frame["time"]), frame)
    for sink in sinks:
        sink.close()
    return len(frames)
