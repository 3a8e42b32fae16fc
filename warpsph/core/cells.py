"""Cells: points bucketed in cells at least one support radius h wide (a CPU's a quarter of that
along x: ``CPU_X_SPLIT``), as a table of the
contiguous range of cell-sorted rows each bucket holds (the hash grid of Green 2008, "Particle
Simulation using CUDA", NVIDIA, which ``wp.HashGrid`` builds too, here with its table open to the
kernels).

A point's cell is (⌊x/w_x⌋, ⌊y/w⌋, ⌊z/w⌋), w_x = w or narrower (``GridLayout.x_split``), wrapped
modulo the table's dimensions (a hash: far cells may share a bucket, and a query tests distances
anyway), and its key is the bucket's linear index, x fastest. A build counts each key's points,
sorts the points' indices by key (a radix sort over only the key's bits) and takes each key's first
row from the counts' prefix sums, so buckets that follow each other along x hold rows that follow
each other. A query walks the box of its radius (3 or 4 cells of h an axis, each bucket once) a line
along x at a time, each line one range of rows (two where it wraps). Rows are in key order, so a
pass that lists each pair once, in its first row, takes only the rows after its own from each range:
half the candidates, with no test a cell.

It replaces ``wp.HashGrid``'s query (27–64 buckets a point, each point through its index), which
it beats on the CPU and on GPUs (docs/benchmarks.md).

Periodic axes: the cell width w is chosen so that the period L of each periodic axis is a whole
number of cells and the table has exactly that many cells along it, so the wrap is the period's:
a query near one face finds the points near the other, and pair vectors take the minimum image
(L ≥ 2h, so it is unique).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from warpsph.errors import ConfigError

HASH_GRID_DIM = 128  # buckets along a non-periodic axis
# cells this many times narrower along x on the CPU (GridLayout.for_scene): the walk's box along x
# narrows from 3–4 cells of h to 2.2 h + h/4, fewer candidates a build; GPUs keep cells of h
CPU_X_SPLIT = 4
CELL_POINT_BYTES = 16  # device bytes a point: keys and indices, each a radix sort's double buffer


@dataclass(frozen=True)
class GridLayout:
    """Cell width (m), table dimensions (buckets) and periods (m, 0 = not periodic) of a scene; the
    cells along x are ``x_split`` times narrower (:attr:`widths`)."""

    cell_width: float
    dims: tuple[int, int, int]
    period: tuple[float, float, float]
    x_split: int = 1

    @property
    def widths(self) -> tuple[float, float, float]:
        """Cell widths along x, y, z (m)."""
        return (self.cell_width / self.x_split, self.cell_width, self.cell_width)

    @classmethod
    def for_scene(
        cls, support_radius: float, periods: dict[int, float], extent: np.ndarray | None = None, x_split: int = 1
    ) -> GridLayout:
        """The layout with the smallest cell ≥ h that tiles every period exactly, and along the other
        axes as many buckets as cells span ``extent`` (m, e.g. the container's size), at most
        ``HASH_GRID_DIM`` (along x ``x_split`` times as many, the cells being that much narrower):
        a small scene then clears and scans a small table every build.

        Cells ``x_split`` times narrower along x cost a walk nothing (a line of them is still one
        range of rows) and narrow its box along x from 3–4 cells of h to 2.2 h + h/x_split.

        Raises :class:`ConfigError` if a period is shorter than 2h or the periods share no such cell.
        """
        h = support_radius
        for axis, length in periods.items():
            if length < 2.0 * h * (1.0 - 1e-6):
                raise ConfigError(
                    f"periodic: axis {'xyz'[axis]} is {length:g} m long, shorter than twice the support radius "
                    f"{2 * h:g} m; make the container at least that long along it"
                )

        split = (x_split, 1, 1)

        def buckets(width: float, axis: int) -> int:
            if extent is None:
                return HASH_GRID_DIM
            return int(min(HASH_GRID_DIM * split[axis], math.ceil(extent[axis] * split[axis] / width) + 3))

        if not periods:
            return cls(h, tuple(buckets(h, a) for a in range(3)), (0.0, 0.0, 0.0), x_split)
        first_axis, first = next(iter(periods.items()))
        for cells in range(max(1, math.floor(first / h * (1 + 1e-9))), 0, -1):
            width = first / cells
            counts = {a: length / width for a, length in periods.items()}
            if all(abs(c - round(c)) < 1e-6 * c for c in counts.values()):
                dims = tuple(round(counts[a]) * split[a] if a in counts else buckets(width, a) for a in range(3))
                period = tuple(periods.get(a, 0.0) for a in range(3))
                return cls(width, dims, period, x_split)
        raise ConfigError(
            f"periodic: the periods {sorted(periods.values())} m share no cell width ≥ h = {h:g} m; "
            f"make their lengths whole multiples of one length ≥ h (axis {'xyz'[first_axis]} first)"
        )


@wp.struct
class Cells:
    """Device view of a cell table: bucket b holds the sorted rows start[b] ≤ k < start[b + 1], so
    consecutive buckets b0 … b1 hold the rows start[b0] ≤ k < start[b1 + 1]; sorted row k is point
    ``ids[k]``."""

    start: wp.array(dtype=int)
    ids: wp.array(dtype=int)
    dims: wp.vec3i
    inv_width: wp.vec3  # 1/m, along each axis


@wp.func
def cell_coordinate(u: float):
    """⌊u⌋ of a coordinate in cell widths; 0 for NaN or beyond ±1e9 (a diverged particle must not
    index out of the table)."""
    if u > -1.0e9 and u < 1.0e9:
        return int(wp.floor(u))
    return 0


@wp.func
def modulo(c: int, d: int):
    """c mod d in [0, d) for any sign of c (Warp's % truncates, as C's)."""
    return (c % d + d) % d


@wp.func
def bucket(cells: Cells, cx: int, cy: int, cz: int):
    """The key of cell (cx, cy, cz): its coordinates wrapped modulo the dimensions, linearised."""
    d = cells.dims
    return (modulo(cz, d[2]) * d[1] + modulo(cy, d[1])) * d[0] + modulo(cx, d[0])


@wp.func
def key_of(cells: Cells, p: wp.vec3):
    """The key of the cell holding p (m)."""
    u = wp.cw_mul(p, cells.inv_width)
    return bucket(cells, cell_coordinate(u[0]), cell_coordinate(u[1]), cell_coordinate(u[2]))


@wp.func
def span(cells: Cells, p: wp.vec3, radius: float):
    """The first cell that the box p ± radius (m) overlaps, its coordinates wrapped into the table,
    and how many cells it overlaps along each axis, at most the dimension (each bucket once): a
    walk adds 1 a cell and wraps by one subtraction, with no division a cell."""
    lo = wp.vec3i(0)
    count = wp.vec3i(0)
    for a in range(3):
        d = cells.dims[a]
        first = cell_coordinate((p[a] - radius) * cells.inv_width[a])
        last = cell_coordinate((p[a] + radius) * cells.inv_width[a])
        lo[a] = modulo(first, d)
        count[a] = wp.min(last - first + 1, d)
    return lo, count


@wp.func
def wrapped(c: int, d: int):
    """c − d if c ≥ d (a walk's coordinate, c < 2d)."""
    if c >= d:
        return c - d
    return c


@wp.kernel(enable_backward=False)
def cell_keys(
    x: wp.array(dtype=wp.vec3), cells: Cells, keys: wp.array(dtype=int), ids: wp.array(dtype=int),
    counts: wp.array(dtype=int),
):  # fmt: skip
    """keys[i] = the key of point i's cell, ids[i] = i (the radix sort's input), and each bucket's
    count of points (``counts`` zeroed before)."""
    i = wp.tid()
    key = key_of(cells, x[i])
    keys[i] = key
    ids[i] = i
    wp.atomic_add(counts, key, 1)


@wp.func
def line_rows(cells: Cells, line: int, lo: int, count: int, piece: int):
    """The sorted rows of ``count`` cells along x from cell ``lo`` of the line of buckets that
    starts at bucket ``line``: piece 0 up to the table's edge, piece 1 what wraps past it (empty
    if nothing does), as (first row, one past the last)."""
    d = cells.dims[0]
    first, last = lo, wp.min(lo + count, d)
    if piece == 1:
        first, last = 0, lo + count - d
    if last <= first:
        return 0, 0
    return cells.start[line + first], cells.start[line + last]


class CellGrid:
    """Up to ``capacity`` points bucketed in the cells of ``layout`` (``view`` for kernels; after
    :meth:`build`, ``order[k]`` is the point in sorted row k)."""

    def __init__(self, layout: GridLayout, capacity: int, device):
        self.device = device
        buckets = math.prod(layout.dims)
        self.bits = max(1, (buckets - 1).bit_length())  # the radix sort's passes cover only the key
        with wp.ScopedDevice(device):
            self.keys = wp.zeros(2 * max(capacity, 1), dtype=int)
            self.view = Cells()
            self.view.ids = wp.zeros(2 * max(capacity, 1), dtype=int)
            self.view.start = wp.zeros(buckets + 1, dtype=int)
            self.counts = wp.zeros(buckets + 1, dtype=int)  # the last stays 0, so start[buckets] = n
            scan_bytes = wp.utils.array_scan_temp_storage_size(buckets + 1, int, device=device)  # 0 on a CPU
            self.scan_storage = wp.empty(scan_bytes, dtype=wp.uint8) if scan_bytes else None
            self.view.dims = wp.vec3i(*layout.dims)
            self.view.inv_width = wp.vec3(*(1.0 / w for w in layout.widths))

    @property
    def order(self) -> wp.array:
        return self.view.ids

    def build(self, x: wp.array, n: int) -> None:
        """Bucket x[:n] (no host synchronisation)."""
        v = self.view
        with wp.ScopedDevice(self.device):
            self.counts.zero_()
            wp.launch(cell_keys, n, inputs=(x, v), outputs=(self.keys, v.ids, self.counts))
            wp.utils.radix_sort_pairs(self.keys, v.ids, n, end_bit=self.bits)
            # start = the counts' exclusive prefix sums (a buffer of its own, so a graph can hold it)
            wp.utils.array_scan(self.counts, v.start, inclusive=False, temp_storage=self.scan_storage)
