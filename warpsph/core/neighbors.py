"""Neighbour search, built once and shared by every pass of the substeps that follow.

A ``wp.HashGrid`` buckets the fluid particles in cells at least one support radius h wide; the
state is then gathered in cell order (neighbours sit close in memory), and every particle's
neighbours, fluid and wall, are filtered once into compressed lists (CSR: a count and a last index
per particle, the indices one after the other). Each pass loops over its list instead of
re-querying 27 cells whose candidates are mostly beyond h.

The lists hold the pairs within h + s, s = ``SKIN`` h (Verlet lists; Verlet 1967): while no particle
has moved more than s/2 since the build, every pair within h is in them, so they are rebuilt
only when the distance the fastest particle (plus the fastest gate) can have travelled passes
s/2 — tracked on the device from the time step's speed and acceleration bounds — and a substep
reads a device flag to decide. In WCSPH, whose step is bound by the sound speed, a build then
serves about ten substeps. Passes test r < h themselves.

Periodic axes: the grid's cell width w is chosen so that the period L of each periodic axis is a
whole number of cells and the grid has exactly that many cells along it; ``wp.HashGrid`` wraps
cell coordinates modulo its dimensions, so a query near one face finds the particles near the
other, and pair vectors take the minimum image (L ≥ 2h, so it is unique).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from warpsph.errors import ConfigError

HASH_GRID_DIM = 128  # buckets along a non-periodic axis
LIST_HEADROOM = 1.5  # list capacity over the pairs of the last build
LIST_GROW_AT = 0.9  # grow the lists before a chunk when the last build filled this much of them
SKIN = 0.25  # list radius h (1 + SKIN)
TRAVEL, HALF_SKIN, WALL_SPEED = 0, 1, 2  # slots of NeighborSearch.motion


@wp.func
def minimum_image(d: wp.vec3, period: wp.vec3):
    """d (m) wrapped into [−L/2, L/2] along each axis of period L > 0; axes with L = 0 unchanged."""
    out = d
    for a in range(3):
        if period[a] > 0.0:
            out[a] = d[a] - period[a] * wp.round(d[a] / period[a])
    return out


@dataclass(frozen=True)
class GridLayout:
    """Cell width (m), hash-grid dimensions and periods (m, 0 = not periodic) of a scene."""

    cell_width: float
    dims: tuple[int, int, int]
    period: tuple[float, float, float]

    @property
    def periodic(self) -> bool:
        return any(p > 0.0 for p in self.period)

    @classmethod
    def for_scene(
        cls, support_radius: float, periods: dict[int, float], extent: np.ndarray | None = None
    ) -> GridLayout:
        """The layout with the smallest cell ≥ h that tiles every period exactly, and along the other
        axes as many buckets as cells span ``extent`` (m, e.g. the container's size), at most
        ``HASH_GRID_DIM``: a small scene then clears and scans a small table every build.

        Raises :class:`ConfigError` if a period is shorter than 2h or the periods share no such cell.
        """
        h = support_radius
        for axis, length in periods.items():
            if length < 2.0 * h * (1.0 - 1e-6):
                raise ConfigError(
                    f"periodic: axis {'xyz'[axis]} is {length:g} m long, shorter than twice the support radius "
                    f"{2 * h:g} m; make the container at least that long along it"
                )

        def buckets(width: float, axis: int) -> int:
            if extent is None:
                return HASH_GRID_DIM
            return int(min(HASH_GRID_DIM, math.ceil(extent[axis] / width) + 3))

        if not periods:
            return cls(h, tuple(buckets(h, a) for a in range(3)), (0.0, 0.0, 0.0))
        first_axis, first = next(iter(periods.items()))
        for cells in range(max(1, math.floor(first / h * (1 + 1e-9))), 0, -1):
            width = first / cells
            counts = {a: length / width for a, length in periods.items()}
            if all(abs(c - round(c)) < 1e-6 * c for c in counts.values()):
                dims = tuple(round(counts[a]) if a in counts else buckets(width, a) for a in range(3))
                period = tuple(periods.get(a, 0.0) for a in range(3))
                return cls(width, dims, period)
        raise ConfigError(
            f"periodic: the periods {sorted(periods.values())} m share no cell width ≥ h = {h:g} m; "
            f"make their lengths whole multiples of one length ≥ h (axis {'xyz'[first_axis]} first)"
        )

    def make_grid(self, device) -> wp.HashGrid:
        return wp.HashGrid(*self.dims, device=device)


@wp.kernel(enable_backward=False)
def gather_by_cell_and_count(
    grid: wp.uint64,
    wall_grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    wall_x: wp.array(dtype=wp.vec3),
    h: float,
    period: wp.vec3,
    order: wp.array(dtype=int),
    new_index: wp.array(dtype=int),
    counts: wp.array(dtype=int),
    wall_counts: wp.array(dtype=int),
):
    """Row k of the sorted state is particle order[k] = the grid's k-th point; new_index inverts it.
    counts[k] / wall_counts[k]: its fluid neighbours (itself excluded) and wall particles within h."""
    k = wp.tid()
    i = wp.hash_grid_point_id(grid, k)
    order[k] = i
    new_index[i] = k
    xi = x[i]
    n = int(0)
    for j in wp.hash_grid_query(grid, xi, h):
        if j != i:
            d = minimum_image(xi - x[j], period)
            if wp.dot(d, d) < h * h:
                n += 1
    counts[k] = n
    m = int(0)
    if wall_grid != wp.uint64(0):
        for b in wp.hash_grid_query(wall_grid, xi, h):
            d = minimum_image(xi - wall_x[b], period)
            if wp.dot(d, d) < h * h:
                m += 1
    wall_counts[k] = m


@wp.kernel(enable_backward=False)
def fill_lists(
    grid: wp.uint64,
    wall_grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    wall_x: wp.array(dtype=wp.vec3),
    h: float,
    period: wp.vec3,
    order: wp.array(dtype=int),
    new_index: wp.array(dtype=int),
    first: wp.array(dtype=int),
    counts: wp.array(dtype=int),
    wall_first: wp.array(dtype=int),
    wall_counts: wp.array(dtype=int),
    neighbors: wp.array(dtype=int),
    wall_neighbors: wp.array(dtype=int),
    count: int,
    totals: wp.array(dtype=int),
    motion: wp.array(dtype=float),
    stale: wp.array(dtype=int),
):
    """The lists themselves, in sorted-row indices; totals = (fluid pairs, wall pairs) of the build,
    then an overflow flag and the most fluid and wall pairs of any build since the driver cleared them.
    A list that would run past its capacity is cut there and totals[2] set (the driver then redoes
    the chunk with larger lists). Resets the distance travelled since the build."""
    k = wp.tid()
    i = order[k]
    xi = x[i]
    s = first[k] - counts[k]  # first is the inclusive scan
    capacity = neighbors.shape[0]
    for j in wp.hash_grid_query(grid, xi, h):
        if j != i:
            d = minimum_image(xi - x[j], period)
            if wp.dot(d, d) < h * h:
                if s < capacity:
                    neighbors[s] = new_index[j]
                s += 1
    if wall_grid != wp.uint64(0):
        s = wall_first[k] - wall_counts[k]
        capacity = wall_neighbors.shape[0]
        for b in wp.hash_grid_query(wall_grid, xi, h):
            d = minimum_image(xi - wall_x[b], period)
            if wp.dot(d, d) < h * h:
                if s < capacity:
                    wall_neighbors[s] = b
                s += 1
    if k == 0:
        motion[TRAVEL] = 0.0
        stale[0] = 0
    if k == count - 1:
        totals[0] = first[k]
        totals[1] = wall_first[k]
        if first[k] > neighbors.shape[0] or wall_first[k] > wall_neighbors.shape[0]:
            totals[2] = 1  # sticky until the driver clears it: some build of the chunk was cut
        totals[3] = wp.max(totals[3], first[k])  # the most pairs of any build since then
        totals[4] = wp.max(totals[4], wall_first[k])


@wp.func
def record_travel(motion: wp.array(dtype=float), stale: wp.array(dtype=int), speed: float, accel: float, dt: float):
    """Add the farthest two particles can close in on each other this substep, (|v|max + |a|max Δt
    + the fastest gate's speed) Δt (m), to the distance since the build; flag the lists stale once
    it passes s/2."""
    travel = motion[TRAVEL] + (speed + accel * dt + motion[WALL_SPEED]) * dt
    motion[TRAVEL] = travel
    if travel > motion[HALF_SKIN]:
        stale[0] = 1


@wp.struct
class Neighbors:
    """Device view of the lists for kernels: row k's fluid neighbours are
    ``index[first[k] − count[k] : first[k]]``, its wall neighbours likewise in ``wall_*``."""

    first: wp.array(dtype=int)
    count: wp.array(dtype=int)
    index: wp.array(dtype=int)
    wall_first: wp.array(dtype=int)
    wall_count: wp.array(dtype=int)
    wall_index: wp.array(dtype=int)
    period: wp.vec3  # m; 0 on axes that are not periodic


@wp.func
def fluid_end(nbrs: Neighbors, i: int):
    """One past row i's last fluid neighbour, within the list's capacity (an overflowing build is
    redone by the driver, but must not read out of bounds meanwhile); the first is first − count."""
    return wp.min(nbrs.first[i], nbrs.index.shape[0])


@wp.func
def wall_end(nbrs: Neighbors, i: int):
    """One past row i's last wall neighbour, within the list's capacity."""
    return wp.min(nbrs.wall_first[i], nbrs.wall_index.shape[0])


class NeighborSearch:
    """The fluid's hash grid, the cell-order permutation and the Verlet lists, with the distance
    travelled since they were built (``motion`` = travel, s/2, fastest gate speed; m, m, m/s) and
    the flag that asks for a rebuild (``stale``, set at the start)."""

    def __init__(
        self,
        layout: GridLayout,
        support_radius: float,
        capacity: int,
        device,
        wall_speed: float = 0.0,
        every_substep: bool = False,
    ):
        self.layout, self.h, self.device = layout, support_radius, device
        self.every_substep = every_substep  # rebuilt every substep: no skin needed
        self.radius = support_radius * (1.0 if every_substep else 1.0 + SKIN)
        with wp.ScopedDevice(device):
            self.grid = layout.make_grid(device)
            self.grid.reserve(max(capacity, 1))
            self.order = wp.zeros(capacity, dtype=int)
            self.new_index = wp.zeros(capacity, dtype=int)
            self.counts = wp.zeros(capacity, dtype=int)
            self.wall_counts = wp.zeros(capacity, dtype=int)
            self.first = wp.zeros(capacity, dtype=int)
            self.wall_first = wp.zeros(capacity, dtype=int)
            self.totals = wp.zeros(5, dtype=int)  # last build's fluid, wall pairs; overflowed; most of each
            self.motion = wp.array([0.0, 0.5 * SKIN * support_radius, wall_speed], dtype=float)
            self.stale = wp.ones(1, dtype=int)
            self.scan_storage = wp.empty(
                max(wp.utils.array_scan_temp_storage_size(capacity, int, device), 1), dtype=wp.uint8
            )
            self.index = wp.zeros(1, dtype=int)
            self.wall_index = wp.zeros(1, dtype=int)
        self.view = Neighbors()
        self.view.period = wp.vec3(*layout.period)
        self._set_view()

    def _set_view(self) -> None:
        v = self.view
        v.first, v.count, v.index = self.first, self.counts, self.index
        v.wall_first, v.wall_count, v.wall_index = self.wall_first, self.wall_counts, self.wall_index

    def build(self, x: wp.array, n: int, wall_grid: int, wall_x: wp.array | None) -> None:
        """Bucket x[:n], write the cell order to ``order`` and the lists in that order's rows
        (no host synchronisation); the caller gathers the state in ``order``."""
        with wp.ScopedDevice(self.device):
            self.grid.build(x[:n], self.layout.cell_width)
            period = self.view.period
            wall_x = wall_x if wall_x is not None else x
            wp.launch(
                gather_by_cell_and_count,
                n,
                inputs=(self.grid.id, wall_grid, x, wall_x, self.radius, period),
                outputs=(self.order, self.new_index, self.counts, self.wall_counts),
            )
            for counts, first in ((self.counts, self.first), (self.wall_counts, self.wall_first)):
                wp.utils.array_scan(counts[:n], first[:n], inclusive=True, temp_storage=self.scan_storage)
            wp.launch(
                fill_lists,
                n,
                inputs=(self.grid.id, wall_grid, x, wall_x, self.radius, period, self.order, self.new_index,
                        self.first, self.counts, self.wall_first, self.wall_counts),
                outputs=(self.index, self.wall_index, n, self.totals, self.motion, self.stale),
            )  # fmt: skip

    def invalidate(self) -> None:
        """Ask for a rebuild at the next substep (particles were added)."""
        self.stale.fill_(1)

    def pairs(self) -> tuple[int, int]:
        """(fluid, wall) pairs of the last build; reading them synchronises with the device."""
        fluid, wall = (int(t) for t in self.totals.numpy()[:2])
        return fluid, wall

    def overflowed(self) -> bool:
        """Whether a build since :meth:`clear_overflow` cut a list."""
        return bool(self.totals.numpy()[2])

    def clear_overflow(self) -> None:
        wp.copy(self.totals, wp.zeros(3, dtype=int, device=self.device), dest_offset=2, count=3)

    def grow_to_fit(self) -> None:
        """After an overflowing build: lists with room for the most pairs of any build since
        :meth:`clear_overflow`, with headroom."""
        fluid, wall = (int(t) for t in self.totals.numpy()[3:])
        for name, pairs in zip(("index", "wall_index"), (fluid, wall)):
            if pairs > len(getattr(self, name)):
                setattr(self, name, wp.zeros(math.ceil(LIST_HEADROOM * pairs), dtype=int, device=self.device))
        self._set_view()
        self.invalidate()

    def ensure_capacity(self, expected: tuple[int, int]) -> bool:
        """Grow the lists so that ``expected`` pairs fill at most ``LIST_GROW_AT`` of them; True if
        they were reallocated (a captured graph that refers to them is then stale)."""
        grown = False
        for name, pairs in zip(("index", "wall_index"), expected):
            if pairs > LIST_GROW_AT * len(getattr(self, name)):
                setattr(self, name, wp.zeros(max(math.ceil(LIST_HEADROOM * pairs), 1), dtype=int, device=self.device))
                grown = True
        if grown:
            self._set_view()
        return grown

    def nbytes_per_particle(self, count: int) -> float:
        """Device bytes per active particle: six int32 rows and the two lists."""
        return 6 * 4 + 4.0 * (len(self.index) + len(self.wall_index)) / max(count, 1)
