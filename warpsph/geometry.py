"""Fluid blocks and containers, sampled as particles on the cubic lattice of the scene's spacing."""

from __future__ import annotations

import math

import numpy as np

from warpsph.config import BoxContainer, FluidBlock


def _axis_count(length: float, spacing: float) -> int:
    return max(0, math.floor(length / spacing + 1e-6))


def sample_fluid_block(block: FluidBlock, spacing: float, rng: np.random.Generator) -> np.ndarray:
    """Lattice points at min + (k + ½)Δx filling the block, shape (n, 3), metres."""
    lo = np.asarray(block.min)
    counts = [_axis_count(hi - lo_a, spacing) for lo_a, hi in zip(block.min, block.max)]
    if 0 in counts:
        return np.zeros((0, 3))
    axes = [lo[a] + (np.arange(counts[a]) + 0.5) * spacing for a in range(3)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if block.jitter > 0.0:
        points += rng.uniform(-block.jitter, block.jitter, points.shape) * spacing
    return points


def sample_box_walls(box: BoxContainer, spacing: float, support_radius: float, up_axis: int = 1) -> np.ndarray:
    """Boundary particles filling a shell ⌈h/Δx⌉ layers thick around the box, shape (n, 3).

    Each wall's first layer lies Δx/2 outside its face, as the fluid lattice would continue, so
    fluid filling the box from its faces sits on the walls without a gap (Akinci 2012 sampling
    with a full-support shell instead of one layer).
    """
    layers = math.ceil(support_radius / spacing)
    offsets = (np.arange(layers) + 0.5) * spacing
    inside: list[np.ndarray] = []
    outside: list[np.ndarray] = []
    for a in range(3):
        lo, hi = box.min[a], box.max[a]
        n = _axis_count(hi - lo, spacing)
        inside.append(lo + (np.arange(n) + 0.5) * spacing)
        above = hi + offsets if not (box.open_top and a == up_axis) else np.zeros(0)
        outside.append(np.concatenate([lo - offsets[::-1], above]))
    points = []
    for mask in np.ndindex(2, 2, 2):
        if mask == (0, 0, 0):
            continue
        axes = [outside[a] if mask[a] else inside[a] for a in range(3)]
        points.append(np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3))
    return np.concatenate(points)


def inside_box(points: np.ndarray, box: BoxContainer) -> np.ndarray:
    """Boolean mask of points within the box (faces included)."""
    return np.all((points >= np.asarray(box.min)) & (points <= np.asarray(box.max)), axis=1)


def box_mesh(lo, hi, open_top: bool, up_axis: int = 1) -> tuple[np.ndarray, list[int], list[int]]:
    """Corners, face vertex counts and indices of an axis-aligned box, faces wound outwards."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    points = np.array(
        [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]]
    )
    faces = {
        "-z": [0, 3, 2, 1],
        "+z": [4, 5, 6, 7],
        "-y": [0, 1, 5, 4],
        "+y": [3, 7, 6, 2],
        "-x": [0, 4, 7, 3],
        "+x": [1, 2, 6, 5],
    }
    if open_top:
        del faces["+" + "xyz"[up_axis]]
    indices = [i for face in faces.values() for i in face]
    return points, [4] * len(faces), indices
