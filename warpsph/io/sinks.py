"""The output sinks a scene asks for; each format's library is imported only when it is used."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Protocol

import numpy as np

from warpsph.config import Scene


class Sink(Protocol):
    def write(self, index: int, time: float, fields: dict[str, np.ndarray]) -> None: ...

    def resume(self, done: list[tuple[int, float]]) -> None: ...

    def flush(self) -> None: ...

    def close(self) -> None: ...


def wants_sinks(scene: Scene) -> bool:
    """Whether the scene writes anything per frame."""
    return bool(scene.output.formats) or scene.output.render is not None


MODULES = {"usd": "warpsph.io.usd", "vtu": "warpsph.io.vtk", "npz": "warpsph.io.frames", "render": "warpsph.render"}


def preload(scene: Scene) -> None:
    """Import the libraries the scene's sinks will need (pxr, meshio, pyvista take seconds)."""
    for name in (*scene.output.formats, *(["render"] if scene.output.render is not None else [])):
        importlib.import_module(MODULES[name])
    if scene.output.surface is not None:
        importlib.import_module("pysplashsurf")


def make_sinks(scene: Scene, out_dir: Path, done: list[tuple[int, float]] = ()) -> list[Sink]:
    """The writers of ``output.formats``, plus the renderer of ``output.render``; a resumed run's
    sinks go on from its frames ``done`` (index, time s)."""
    sinks: list[Sink] = []
    for fmt in scene.output.formats:
        if fmt == "usd":
            from warpsph.io.usd import UsdSink

            usd = scene.output.usd
            sinks.append(UsdSink(out_dir, scene, points=usd.geometry == "points", ascii=usd.ascii))
        elif fmt == "vtu":
            from warpsph.io.vtk import SurfaceVtuSink, VtuSink

            sinks.append(VtuSink(out_dir, scene))
            if scene.output.surface is not None:
                sinks.append(SurfaceVtuSink(out_dir, scene))
        else:
            from warpsph.io.frames import NpzSink

            sinks.append(NpzSink(out_dir))
    if scene.output.render is not None:
        from warpsph.render import RenderSink

        sinks.append(RenderSink(out_dir, scene))
    if done:
        for sink in sinks:
            sink.resume(list(done))
    return sinks
