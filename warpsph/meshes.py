"""Triangle meshes from files, through meshio (OBJ, STL, PLY, VTK, …)."""

from __future__ import annotations

import functools

import numpy as np

from warpsph.errors import ConfigError


@functools.cache
def read_mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and triangles (m, 3) of a mesh file; an unreadable one is a ConfigError."""
    import meshio

    try:
        mesh = meshio.read(path)
    except Exception as exc:  # meshio raises many kinds for unreadable files
        raise ConfigError(f"{path}: container.path: cannot read the mesh ({type(exc).__name__}: {exc})") from None
    triangles = [block.data for block in mesh.cells if block.type == "triangle"]
    if not triangles:
        raise ConfigError(f"{path}: container.path: cannot read the mesh (it has no triangles)")
    return np.asarray(mesh.points[:, :3], dtype=float), np.concatenate(triangles).astype(np.int32)
