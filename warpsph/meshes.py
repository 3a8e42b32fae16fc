"""Triangle meshes from files, through meshio (OBJ, STL, PLY, VTK, …), checked before use: the
file's size, then the vertex and triangle counts, the vertices finite and within the scene's
coordinate bound, and every triangle's indices naming a vertex, before anything is built on them."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from warpsph.errors import ConfigError

COORDINATE = 1.0e6  # m, m/s or m/s² per component: the largest coordinate a scene or mesh may give

MAX_MESH_BYTES = 256 << 20
MAX_TRIANGLES = 10_000_000


@functools.cache
def read_mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and triangles (m, 3) of a mesh file; an unreadable or inconsistent one is a
    :class:`ConfigError` naming the file and what is wrong."""
    import meshio

    where = f"{path}: container.path"
    size = Path(path).stat().st_size
    if size > MAX_MESH_BYTES:
        raise ConfigError(f"{where}: {size} bytes, more than a container mesh may have ({MAX_MESH_BYTES}); simplify it")
    try:
        mesh = meshio.read(path)
    except Exception as exc:  # meshio raises many kinds for unreadable files
        raise ConfigError(f"{where}: cannot read the mesh ({type(exc).__name__}: {exc})") from None
    triangles = [np.asarray(block.data) for block in mesh.cells if block.type == "triangle"]
    points = np.asarray(mesh.points)
    if not triangles or points.ndim != 2 or points.shape[1] < 3:
        raise ConfigError(f"{where}: cannot read the mesh (it has no triangles); give a closed triangle mesh")
    faces = np.concatenate(triangles)
    if len(faces) < 4 or len(points) < 4:
        raise ConfigError(f"{where}: {len(faces)} triangles on {len(points)} vertices cannot close a volume")
    if len(faces) > MAX_TRIANGLES:
        raise ConfigError(f"{where}: {len(faces)} triangles, more than {MAX_TRIANGLES}; simplify the mesh")
    if not np.issubdtype(faces.dtype, np.integer):
        raise ConfigError(f"{where}: triangle indices are not integers; export the mesh again")
    bad = np.flatnonzero((faces < 0).any(axis=1) | (faces >= len(points)).any(axis=1))
    if len(bad):
        raise ConfigError(
            f"{where}: triangle {bad[0]} names vertex {faces[bad[0]].tolist()} of {len(points)}; the mesh is damaged"
        )
    xyz = points[:, :3].astype(float)
    wrong = np.flatnonzero(~np.isfinite(xyz).all(axis=1) | (np.abs(xyz) > COORDINATE).any(axis=1))
    if len(wrong):
        raise ConfigError(
            f"{where}: vertex {wrong[0]} is at {xyz[wrong[0]].tolist()}, not a finite point within "
            f"{COORDINATE:g} m; the mesh is damaged"
        )
    return xyz, faces.astype(np.int32)
