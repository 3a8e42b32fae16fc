"""VTK output for ParaView: ``vtu/frame_NNNNN.vtu`` per frame plus the ``fluid.pvd`` collection.

Frames are written by meshio (binary, zlib-compressed, one vertex cell per particle) to a temporary
name and renamed into place; ``fluid.pvd`` lists every finished frame with its real simulated time
and is itself rewritten atomically after each frame. The container is ``container.vtu`` beside it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from warpsph.config import Scene
from warpsph.geometry import box_mesh
from warpsph.io.atomic import atomic_path, atomic_write_bytes


def _write_vtu(path: Path, points: np.ndarray, cells: list, point_data: dict[str, np.ndarray]) -> None:
    import meshio

    with atomic_path(path) as tmp:
        meshio.write(tmp, meshio.Mesh(points, cells, point_data=point_data), binary=True, compression="zlib")


def pvd_text(entries: list[tuple[float, str]]) -> str:
    """A ParaView collection (PVD) of (simulated time s, relative file) pairs."""
    rows = "".join(f'    <DataSet timestep="{t!r}" part="0" file={quoteattr(f)}/>\n' for t, f in entries)
    return (
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
        f"  <Collection>\n{rows}  </Collection>\n</VTKFile>\n"
    )


class VtuSink:
    """Writes frames into ``vtu/`` and ``fluid.pvd`` under a run directory."""

    def __init__(self, run_dir: Path, scene: Scene):
        self.run_dir = run_dir
        self.scene = scene
        (run_dir / "vtu").mkdir(parents=True, exist_ok=True)
        self.entries: list[tuple[float, str]] = []
        if scene.container is not None:
            box = scene.container
            points, counts, indices = box_mesh(box.min, box.max, box.open_top)
            quads = np.asarray(indices).reshape(len(counts), 4)
            _write_vtu(run_dir / "container.vtu", points, [("quad", quads)], {})

    def write(self, index: int, time: float, fields: dict[str, np.ndarray]) -> None:
        x = fields["position"].astype(np.float32)
        n = len(x)
        data = {"id": fields["id"] if "id" in fields else np.arange(n, dtype=np.int64)}
        for name in self.scene.output.fields:
            data[name] = fields[name].astype(np.float32)
        name = f"vtu/frame_{index:05d}.vtu"
        _write_vtu(self.run_dir / name, x, [("vertex", np.arange(n).reshape(-1, 1))], data)
        self.entries.append((float(time), name))
        atomic_write_bytes(self.run_dir / "fluid.pvd", pvd_text(self.entries).encode())

    def close(self) -> None:
        """Nothing is held open: ``fluid.pvd`` is complete after every frame."""


def vtu_frames(run_dir: Path) -> list[Callable[[], dict[str, np.ndarray]]]:
    """One loader per frame of a run's ``fluid.pvd``; each returns {time, position, fields...}."""
    import xml.etree.ElementTree as ET

    def load(time: float, path: Path) -> dict[str, np.ndarray]:
        import meshio

        mesh = meshio.read(path)
        frame = {"time": np.float64(time), "position": mesh.points}
        frame.update({key: np.asarray(value) for key, value in mesh.point_data.items()})
        return frame

    root = ET.parse(run_dir / "fluid.pvd").getroot()
    return [functools.partial(load, float(d.get("timestep")), run_dir / d.get("file")) for d in root.iter("DataSet")]
