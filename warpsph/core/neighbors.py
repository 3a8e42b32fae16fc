"""Neighbour search, built once and shared by every pass of the substeps that follow.

A cell table (:mod:`warpsph.core.cells`) buckets the fluid particles in cells at least one
support radius h wide; the state is then gathered in cell order (neighbours sit close in memory),
and every particle's neighbours, fluid and wall, are filtered once, in one walk of the cells
around it, into lists of a fixed number of slots per particle (sized from the fullest row
measured; a build that overflows them makes the driver redo its chunk with more). Each pass
loops over its list instead of walking cells whose candidates are mostly beyond h.

The lists hold the pairs within h + s, s = ``SKIN`` h (Verlet lists; Verlet 1967): while no particle
has moved more than s/2 since the build, every pair within h is in them, so they are rebuilt
only when the distance the fastest particle (plus the fastest gate) has travelled passes s/2 —
summed on the device from each substep's largest |v| Δt, after the move, so a pressure that a
scheme solved for is in it — and a substep reads a device flag to decide. In WCSPH, whose step
is bound by the sound speed, a build then serves about ten substeps. Passes test r < h themselves.

Periodic axes: the cell table wraps each periodic axis at its period, and pair vectors take the
minimum image (:mod:`warpsph.core.cells`).
"""

from __future__ import annotations

import functools
import math

import warp as wp

from warpsph.core.cells import CELL_POINT_BYTES, CellGrid, Cells, GridLayout, line_rows, span, wrapped
from warpsph.timestep import MAX_SPEED2

LIST_HEADROOM = 1.25  # list slots over the fullest row measured
# wall slots over the fullest wall row of the first build: settling fluid moves closer to the walls
# than its lattice, so wall rows fill up after the start
WALL_HEADROOM = 1.5
SKIN = 0.1  # list radius h (1 + SKIN)
# a GPU pass over at most this many rows an SM runs ``SMALL_COUNT_LANES`` threads a row (NeighborSearch.lanes)
SMALL_COUNT_ROWS_PER_SM = 400
SMALL_COUNT_LANES = 4
# above that, up to this many rows an SM, the density and normals passes run two threads a row
DENSITY_ROWS_PER_SM = 2000
DENSITY_LANES = 2
TRAVEL, HALF_SKIN, WALL_SPEED, LARGEST_MOVE = 0, 1, 2, 3  # slots of NeighborSearch.motion
# slots of NeighborSearch.totals: the fullest fluid and wall rows of the last build, a build overflowed
# its slots, the fullest fluid and wall rows since the driver cleared them, stale lists were used
FLUID_MOST, WALL_MOST, OVERFLOWED, FLUID_MOST_SINCE, WALL_MOST_SINCE, USED_STALE = 0, 1, 2, 3, 4, 5
CADENCE_MARGIN = 0.9  # the travel a cadence is predicted to reach, at the largest move measured, over s/2
CADENCES = (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64)  # few, so that few graphs are captured


@wp.func
def minimum_image(d: wp.vec3, period: wp.vec3, inverse_period: wp.vec3):
    """d (m) wrapped into [−L/2, L/2] along each axis of period L > 0 (1/L given, m⁻¹); axes with
    L = 0 unchanged."""
    out = d
    for a in range(3):
        if period[a] > 0.0:
            out[a] = d[a] - period[a] * wp.round(d[a] * inverse_period[a])
    return out


@wp.struct
class Neighbors:
    """Device view of the lists for kernels: row i's s-th fluid neighbour (s < min(count[i], slots))
    is ``index[i·row_stride + s·slot_stride]``; its wall neighbours likewise in ``wall_*``. Rows are
    contiguous on the CPU (row_stride = slots) and slots on a GPU (slot_stride = capacity, so the
    threads of a warp read one line). On the CPU, whose Warp back end runs a kernel's threads one
    after the other in order, fluid pairs are listed once (``half``): a pass computes each pair
    once and adds its opposite share to the later row, which has not run yet."""

    count: wp.array(dtype=int)
    index: wp.array(dtype=int)
    slots: int
    row_stride: int
    slot_stride: int
    wall_count: wp.array(dtype=int)
    wall_index: wp.array(dtype=int)
    wall_slots: int
    wall_row_stride: int
    wall_slot_stride: int
    period: wp.vec3  # m; 0 on axes that are not periodic
    inv_period: wp.vec3  # 1/m; 0 on axes that are not periodic
    half: int  # 1: each fluid pair is listed once, in the row of its first particle (CPU)


@wp.func
def separation(nbrs: Neighbors, xi: wp.vec3, xj: wp.vec3):
    """x_i − x_j (m), its minimum image across periodic axes."""
    return minimum_image(xi - xj, nbrs.period, nbrs.inv_period)


@wp.func
def fluid_count(nbrs: Neighbors, i: int):
    """Row i's listed fluid neighbours (an overflowing build is redone by the driver, but must not
    read out of bounds meanwhile)."""
    return wp.min(nbrs.count[i], nbrs.slots)


@wp.func
def fluid_neighbor(nbrs: Neighbors, i: int, s: int):
    return nbrs.index[i * nbrs.row_stride + s * nbrs.slot_stride]


@wp.func
def fluid_neighbor_pair(nbrs: Neighbors, i: int, s: int, count: int):
    """Row i's fluid neighbours s and s + 1 of its ``count``, and the second's weight: 1, or 0 past
    the row's end, where the second is the first again. A pass that reads both neighbours' fields
    before using either keeps two neighbours' loads in flight a thread (docs/benchmarks.md)."""
    return fluid_neighbor(nbrs, i, s), fluid_neighbor(nbrs, i, wp.min(s + 1, count - 1)), float(s + 1 < count)


def neighbours_a_turn(half: bool) -> int:
    """Fluid neighbours a pass reads a turn before using any (:func:`fluid_neighbor_quad`): four on
    a GPU, where each thread's chain of loads is what a pass waits for; two with half lists on the
    CPU, whose one thread pays for the turn's wasted neighbours past a row's end (docs/benchmarks.md)."""
    return 2 if half else 4


@wp.func
def fluid_neighbor_quad(nbrs: Neighbors, i: int, s: int, count: int):
    """Row i's fluid neighbours s … s + 3 of its ``count`` and the weights of the last three: 1, or
    0 past the row's end, where they repeat the row's last (a pass of two a turn leaves the last
    two unread)."""
    last = count - 1
    return (
        fluid_neighbor(nbrs, i, s),
        fluid_neighbor(nbrs, i, wp.min(s + 1, last)),
        fluid_neighbor(nbrs, i, wp.min(s + 2, last)),
        fluid_neighbor(nbrs, i, wp.min(s + 3, last)),
        float(s + 1 < count),
        float(s + 2 < count),
        float(s + 3 < count),
    )


@wp.func
def row_of_thread(t: int, lanes: int):
    """The row (particle) of thread t of a pass run with ``lanes`` threads a row, and t's lane in
    it: a row's lanes sit side by side in one warp. Lane l takes the row's turns l, l + lanes, …
    and the lanes' parts are summed (:func:`lane_group_sum`)."""
    i = t // lanes
    return i, t - i * lanes


# lanes of a warp that share a row: each adds its part, then every lane of the group has the total
_LANE_GROUP_SUM = """
#if defined(__CUDA_ARCH__)
    const unsigned lane = threadIdx.x & 31u;
    const unsigned group = ((1u << lanes) - 1u) << (lane & ~(unsigned)(lanes - 1));
    for (int offset = 1; offset < lanes; offset <<= 1)
        x += __shfl_xor_sync(group, x, offset);
#endif
    return x;
"""


@wp.func_native(_LANE_GROUP_SUM)
def lane_group_sum(x: float, lanes: int) -> float:
    """Σ x over the ``lanes`` adjacent threads of a warp that share a row (a power of two up to 16;
    their rows' threads are launched side by side, ``lanes`` a row); x itself on the CPU."""
    ...


@wp.func
def lane_group_sum_vec3(v: wp.vec3, lanes: int):
    """:func:`lane_group_sum` of each component of a vector."""
    return wp.vec3(lane_group_sum(v[0], lanes), lane_group_sum(v[1], lanes), lane_group_sum(v[2], lanes))


@wp.func
def wall_count(nbrs: Neighbors, i: int):
    return wp.min(nbrs.wall_count[i], nbrs.wall_slots)


@wp.func
def wall_neighbor(nbrs: Neighbors, i: int, s: int):
    return nbrs.wall_index[i * nbrs.wall_row_stride + s * nbrs.wall_slot_stride]


@wp.func
def wall_neighbor_pair(nbrs: Neighbors, i: int, s: int, count: int):
    """Row i's wall neighbours s and s + 1 of its ``count``, and the second's weight (as
    :func:`fluid_neighbor_pair`)."""
    return wall_neighbor(nbrs, i, s), wall_neighbor(nbrs, i, wp.min(s + 1, count - 1)), float(s + 1 < count)


@wp.func
def wall_pair_state(
    nbrs: Neighbors, i: int, s: int, count: int, wall_x: wp.array(dtype=wp.vec3), wall_psi: wp.array(dtype=float)
):
    """Row i's wall neighbours s and s + 1 (:func:`wall_neighbor_pair`, with the second's weight) and
    their positions (m) and Ψ (kg), all read before either is used."""
    b0, b1, w1 = wall_neighbor_pair(nbrs, i, s, count)
    return b0, b1, w1, wall_x[b0], wall_x[b1], wall_psi[b0], wall_psi[b1]


@wp.func
def record_count(totals: wp.array(dtype=int), slot: int, value: int):
    """totals[slot] = max(totals[slot], value), skipping the atomic when it cannot raise it."""
    if value > totals[slot]:
        wp.atomic_max(totals, slot, value)


@functools.cache
def fill_kernel(half: bool) -> wp.Kernel:
    """The list build for lists of each pair once (``half``, the CPU) or both ways (a GPU). The CPU
    stores every candidate and counts those within reach, without a branch on the distance that it
    would mispredict; a GPU stores only those (its stores are memory traffic)."""

    @wp.func
    def list_within(
        cells: Cells,
        points: wp.array(dtype=wp.vec3),
        sorted_points: int,
        xi: wp.vec3,
        k: int,
        later: int,
        radius: float,
        nbrs: Neighbors,
        index: wp.array(dtype=int),
        base: int,
        stride: int,
        slots: int,
    ):
        """Write the points within ``radius`` (m) of xi, row k's, to ``index[base + c·stride]`` for the
        first ``slots`` of them, and return how many there are. The cells around xi are walked a line
        of buckets along x at a time, each line's rows one range. ``sorted_points``: ``points`` are in
        the cells' sorted order, so a candidate is its row (the fluid; row k itself is skipped), else
        ``cells.ids`` names it (the walls). With ``later``, only rows after k (a sorted row after k
        is in a bucket after k's, or in k's after it)."""
        lo, count = span(cells, xi, radius)
        lowest = int(0)
        if later != 0:
            lowest = k + 1
        r2 = radius * radius
        dims = cells.dims
        c = int(0)
        for dz in range(count[2]):
            cz = wrapped(lo[2] + dz, dims[2])
            for dy in range(count[1]):
                line = (cz * dims[1] + wrapped(lo[1] + dy, dims[1])) * dims[0]
                for piece in range(2):
                    first, last = line_rows(cells, line, lo[0], count[0], piece)
                    for row in range(wp.max(first, lowest), last):
                        j = row
                        if sorted_points == 0:
                            j = cells.ids[row]
                        d = minimum_image(xi - points[j], nbrs.period, nbrs.inv_period)
                        near = wp.dot(d, d) < r2 and (sorted_points == 0 or row != k)
                        if wp.static(half):  # the CPU: a store every candidate, and no branch on it to mispredict
                            index[base + wp.min(c, slots - 1) * stride] = j
                            c += int(near)
                        elif near:
                            if c < slots:
                                index[base + c * stride] = j
                            c += 1
        return c

    @wp.kernel(enable_backward=False, module="unique")
    def fill_lists(
        cells: Cells,
        x: wp.array(dtype=wp.vec3),
        wall_cells: Cells,
        wall_x: wp.array(dtype=wp.vec3),
        walls: int,
        radius: float,
        nbrs: Neighbors,
        totals: wp.array(dtype=int),
        motion: wp.array(dtype=float),
        stale: wp.array(dtype=int),
    ):
        """Row k's fluid neighbours (itself excluded; with ``half``, only those of a later row) and, with
        ``walls``, its wall particles within the list radius (m), from x in cell order. totals = (most
        fluid neighbours of a row, most wall neighbours) of this build, then an overflow flag and the
        same maxima since the driver cleared them: a row with more neighbours than slots keeps the
        first ones, and the driver redoes the chunk with more slots. Resets the distance travelled
        since the build."""
        k = wp.tid()
        xi = x[k]
        c = list_within(
            cells, x, 1, xi, k, nbrs.half, radius, nbrs, nbrs.index, k * nbrs.row_stride, nbrs.slot_stride, nbrs.slots
        )
        nbrs.count[k] = c
        m = int(0)
        if walls != 0:
            m = list_within(
                wall_cells, wall_x, 0, xi, k, 0, radius, nbrs, nbrs.wall_index, k * nbrs.wall_row_stride,
                nbrs.wall_slot_stride, nbrs.wall_slots,
            )  # fmt: skip
        nbrs.wall_count[k] = m
        record_count(totals, FLUID_MOST, c)
        record_count(totals, WALL_MOST, m)
        record_count(totals, FLUID_MOST_SINCE, c)
        record_count(totals, WALL_MOST_SINCE, m)
        if c > nbrs.slots or m > nbrs.wall_slots:
            totals[OVERFLOWED] = 1  # sticky until the driver clears it
        if k == 0:
            motion[TRAVEL] = 0.0
            stale[0] = 0

    return fill_lists


@wp.func
def account_move(
    stats: wp.array(dtype=float),
    clock: wp.array(dtype=wp.float64),
    check: int,
    motion: wp.array(dtype=float),
    stale: wp.array(dtype=int),
    totals: wp.array(dtype=int),
):
    """Add the last substep's farthest move, (|v|max + the fastest gate's speed) Δt (m; |v|max of
    the velocities the integrator moved the particles with, so a solved pressure's push is in it),
    to the distance since the build, keep the largest such move since the driver cleared it, and
    flag the lists stale once the distance passes s/2; with ``check``, record that stale lists are
    being used (a graph's fixed cadence, which the driver then shortens)."""
    move = (wp.sqrt(stats[MAX_SPEED2]) + motion[WALL_SPEED]) * float(clock[1])
    travel = motion[TRAVEL] + move
    motion[TRAVEL] = travel
    motion[LARGEST_MOVE] = wp.max(motion[LARGEST_MOVE], move)
    if travel > motion[HALF_SKIN]:
        stale[0] = 1
    if check != 0 and stale[0] != 0:
        totals[USED_STALE] = 1


@wp.kernel(enable_backward=False)
def account_travel(
    stats: wp.array(dtype=float),
    clock: wp.array(dtype=wp.float64),
    motion: wp.array(dtype=float),
    stale: wp.array(dtype=int),
    totals: wp.array(dtype=int),
):
    """At the start of a substep: :func:`account_move`, without recording a use of stale lists."""
    account_move(stats, clock, 0, motion, stale, totals)


class NeighborSearch:
    """The fluid's cell table (whose ``order`` gathers the state in cell order) and the Verlet
    lists (``slots`` per row), with the distance travelled since they were built (``motion`` =
    travel, s/2, fastest gate speed, the largest move of a substep since :meth:`clear_overflow`;
    m, m, m/s, m) and the flag that asks for a rebuild (``stale``, set at the start)."""

    # On the CPU, whose Warp back end runs a kernel's threads in order, each fluid pair is listed
    # once; the schemes' kernels read this to compute a pair once (``half``). False lists every
    # pair both ways there too, as on a GPU: the tests run a GPU's passes on the CPU so.
    HALF_ON_CPU = True

    def __init__(
        self,
        layout: GridLayout,
        support_radius: float,
        capacity: int,
        device,
        wall_speed: float = 0.0,
        spacing: float | None = None,
    ):
        self.layout, self.h, self.device, self.capacity = layout, support_radius, device, capacity
        self.is_cuda = wp.get_device(device).is_cuda
        self.sm_count = wp.get_device(device).sm_count if self.is_cuda else 0
        self.half = self.HALF_ON_CPU and not self.is_cuda
        self.radius = support_radius * (1.0 + SKIN)
        # a row's neighbours once the fluid leaves its lattice (sizes the fluid lists from the start)
        self.settled = settled_neighbours(spacing or 0.5 * support_radius, self.radius)
        with wp.ScopedDevice(device):
            self.cells = CellGrid(layout, capacity, device)
            self.totals = wp.zeros(USED_STALE + 1, dtype=int)  # FLUID_MOST … USED_STALE
            self.motion = wp.array([0.0, 0.5 * SKIN * support_radius, wall_speed, 0.0], dtype=float)
            self.stale = wp.ones(1, dtype=int)
            self.view = Neighbors()
            self.view.count = wp.zeros(capacity, dtype=int)
            self.view.wall_count = wp.zeros(capacity, dtype=int)
            self.view.period = wp.vec3(*layout.period)
            self.view.inv_period = wp.vec3(*(1.0 / p if p > 0.0 else 0.0 for p in layout.period))
            self.view.half = int(self.half)
        self._allocate(slots_for(self.settled), slots_for(self.settled))

    def _allocate(self, slots: int, wall_slots: int) -> None:
        v, n = self.view, max(self.capacity, 1)
        for prefix, count in (("", slots), ("wall_", wall_slots)):
            setattr(v, prefix + "index", wp.zeros(n * count, dtype=int, device=self.device))
            setattr(v, prefix + "slots", count)
            rows_contiguous = not wp.get_device(self.device).is_cuda
            setattr(v, prefix + "row_stride", count if rows_contiguous else 1)
            setattr(v, prefix + "slot_stride", 1 if rows_contiguous else n)

    @property
    def slots(self) -> tuple[int, int]:
        return self.view.slots, self.view.wall_slots

    @property
    def order(self) -> wp.array:
        """order[k]: the row of the state, before the gather, that sorted row k holds."""
        return self.cells.order

    def sort(self, x: wp.array, n: int) -> None:
        """Bucket x[:n] and sort its rows by cell (``order``; no host synchronisation); the caller
        gathers the state in that order, then calls :meth:`fill`."""
        self.cells.build(x, n)

    def fill(self, x: wp.array, n: int, walls: CellGrid | None, wall_x: wp.array | None) -> None:
        """The lists of the rows of x[:n], gathered in cell order since :meth:`sort`, with the wall
        particles ``wall_x`` of the cell table ``walls`` (or none)."""
        wall_cells, wall_x = (walls.view, wall_x) if walls is not None else (self.cells.view, x)
        with wp.ScopedDevice(self.device):
            self.totals[: WALL_MOST + 1].zero_()
            wp.launch(
                fill_kernel(bool(self.view.half)),
                n,
                inputs=(self.cells.view, x, wall_cells, wall_x, int(walls is not None), self.radius, self.view),
                outputs=(self.totals, self.motion, self.stale),
            )  # fmt: skip

    def lanes(self, count: int, density: bool = False) -> int:
        """Threads a row for the passes over ``count`` rows (``density``: the density and normals
        passes, whose few terms a pair leave each thread's chain of loads more exposed). At one
        thread a row, each a chain of dependent loads, a pass over a few rows an SM leaves the GPU
        waiting, so small counts take four threads a row for every pass, middling counts two for
        the density and normals passes (the thresholds and their measurements: docs/benchmarks.md).
        The CPU runs one thread a row (its lanes could not share their sums)."""
        if not self.is_cuda:
            return 1
        if count <= SMALL_COUNT_ROWS_PER_SM * self.sm_count:
            return SMALL_COUNT_LANES
        if density and count <= DENSITY_ROWS_PER_SM * self.sm_count:
            return DENSITY_LANES
        return 1

    def invalidate(self) -> None:
        """Ask for a rebuild at the next substep (particles were added, or the lists were resized)."""
        self.stale.fill_(1)

    def most(self) -> tuple[int, int]:
        """(fluid, wall) neighbours of the fullest row of the last build (synchronises)."""
        fluid, wall = (int(t) for t in self.totals.numpy()[[FLUID_MOST, WALL_MOST]])
        return fluid, wall

    def flags(self) -> tuple[bool, bool]:
        """(a build overflowed, a substep used stale lists) since :meth:`clear_overflow`."""
        totals = self.totals.numpy()
        return bool(totals[OVERFLOWED]), bool(totals[USED_STALE])

    def account(self, stats: wp.array, clock: wp.array) -> None:
        """Add the last substep's move to the travel since the build, before a build or the device
        flag's choice of one (:func:`account_move`; a substep that reuses its lists on a cadence
        accounts with its time step, ``account_travel_and_choose_time_step``)."""
        wp.launch(
            account_travel, 1, inputs=(stats, clock), outputs=(self.motion, self.stale, self.totals), device=self.device
        )

    def clear_overflow(self) -> None:
        self.totals[OVERFLOWED:].zero_()
        self.motion[LARGEST_MOVE:].zero_()

    def cadence_for(self, longest: int) -> int:
        """Substeps a build can serve in a captured graph, from the largest move measured since
        :meth:`clear_overflow`: the most of ``CADENCES``, up to ``longest``, whose travel at that
        move stays within ``CADENCE_MARGIN`` of s/2 (the lists of a cadence c are checked after
        c − 1 moves; synchronises). A flow that speeds up past it within a chunk is caught by the
        stale check, and the chunk redone."""
        move, half_skin = (float(m) for m in self.motion.numpy()[[LARGEST_MOVE, HALF_SKIN]])
        fits = (c for c in CADENCES if c <= longest and (c - 1) * move <= CADENCE_MARGIN * half_skin)
        return max(fits)

    def fit(self, most: tuple[int, int]) -> bool:
        """Slots for rows of ``most`` (fluid, wall) neighbours with headroom (a first build measured
        them): the fluid's at least for a settled fluid's count, the walls' with ``WALL_HEADROOM``.
        True if the lists were reallocated (and must be built again; a captured graph that refers
        to them is stale)."""
        fluid, wall = most
        return self._resize((slots_for(max(fluid, self.settled)), slots_for(wall, WALL_HEADROOM)))

    def grow_to_fit(self) -> None:
        """After an overflowing chunk: more slots, with each list's headroom, for the list (fluid or
        wall) whose fullest row of any build since :meth:`clear_overflow` did not fit; the other
        keeps its slots."""
        most = (int(t) for t in self.totals.numpy()[[FLUID_MOST_SINCE, WALL_MOST_SINCE]])
        headroom = (LIST_HEADROOM, WALL_HEADROOM)
        self._resize(tuple(slots_for(m, k) if m > s else s for m, s, k in zip(most, self.slots, headroom)))

    def _resize(self, slots: tuple[int, int]) -> bool:
        if slots == self.slots:
            return False
        self._allocate(*slots)
        self.invalidate()
        return True

    def nbytes_per_particle(self) -> float:
        """Device bytes per particle: the lists' slots, their two int32 counts and the cell table's
        point arrays (``CELL_POINT_BYTES``)."""
        return 4.0 * (sum(self.slots) + 2) + CELL_POINT_BYTES


def slots_for(neighbours: int, headroom: float = LIST_HEADROOM) -> int:
    """List slots for rows of up to ``neighbours`` neighbours: ``headroom`` times more, at least 4."""
    return max(4, math.ceil(headroom * neighbours))


def settled_neighbours(spacing: float, radius: float) -> int:
    """Neighbours within ``radius`` of a particle of fluid at the density of a lattice of ``spacing``,
    in no particular arrangement: (4/3)π (radius/spacing)³ − 1. A cubic lattice has fewer (32 against
    44 at 2.2 spacings: its shell at √5 spacings lies just outside), so lists sized from the lattice
    overflowed as soon as the fluid moved, and the chunk was redone with more slots."""
    return math.ceil(4.0 / 3.0 * math.pi * (radius / spacing) ** 3) - 1
