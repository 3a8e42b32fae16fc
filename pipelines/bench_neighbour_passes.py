"""Benchmark: ways to walk a particle's neighbours, one density (and force) pass each, on the
cube in a box of ``bench_wcsph.py`` after a short run (rows in cell order, lists built).

Against the library's lists (one thread a particle, full lists on a GPU) it times: ``lanes`` threads
a particle (slots shared out, the sums combined with warp shuffles; CUDA only), two neighbours'
loads in flight a thread (``unroll 2``), no lists — Warp's hash-grid query on the sorted rows, and
this file's own cell table over the sorted rows (``ranges``: contiguous rows of cells h/reach wide) —
and lists stored as int16 differences between consecutive rows (an escape and two int16 halves for
a jump past ±32,767). Issue 14's flatness and bytes-per-particle bars; not used by the library.
A GPU measurement: on the CPU the library lists each pair once, so the list-free rows there read
about twice the listed density and the lanes are one.

    python pipelines/bench_neighbour_passes.py --device cuda:0 --sides 46 100 216
"""

import argparse
import time

import numpy as np
import warp as wp

from pipelines.bench_wcsph import cube_scene
from warpsph.core.neighbors import (
    Neighbors,
    fluid_count,
    fluid_neighbor,
    fluid_neighbor_pair,
    separation,
    wall_count,
    wall_neighbor,
)
from warpsph.core.state import gather
from warpsph.forces.pressure import pressure_acceleration
from warpsph.forces.viscosity_mueller2003 import viscosity_acceleration
from warpsph.kernels import spiky, spiky_gradient, viscosity_laplacian
from warpsph.run import build_solver


@wp.func_native(
    """
#if defined(__CUDA_ARCH__)
return __shfl_xor_sync(0xffffffff, x, lane_mask);
#else
return x;
#endif
"""
)
def shfl_xor(x: float, lane_mask: int) -> float: ...


VISCOSITY = wp.constant(1.0e-3)  # Pa s, the benchmark scene's


@wp.func
def pair_acceleration(d: wp.vec3, h: float, m: float, p_i: float, rho_i: float, v_i: wp.vec3, p_j: float,
                      rho_j: float, v_j: wp.vec3):  # fmt: skip
    """The force pass's pair term (m/s²): the library's symmetric pressure and Müller viscosity
    (zero beyond h)."""
    r = wp.length(d)
    if r >= h:
        return wp.vec3(0.0)
    grad_w = spiky_gradient(d, r, h)
    return pressure_acceleration(m, p_i, rho_i, p_j, rho_j, grad_w) + viscosity_acceleration(
        VISCOSITY, m, rho_i, rho_j, v_i, v_j, viscosity_laplacian(r, h)
    )


@wp.func
def wall_density(nbrs: Neighbors, i: int, first: int, stride: int, xi: wp.vec3, wall_x: wp.array(dtype=wp.vec3),
                 psi: wp.array(dtype=float), h: float):  # fmt: skip
    """Σ_b Ψ_b W_ib (kg/m³) over row i's listed wall neighbours first, first + stride, …"""
    rho = float(0.0)
    for s in range(first, wall_count(nbrs, i), stride):
        b = wall_neighbor(nbrs, i, s)
        rho += psi[b] * spiky(wp.length(separation(nbrs, xi, wall_x[b])), h)
    return rho


def density_lanes(lanes: int) -> wp.Kernel:
    """ρ_i = m W(0) + Σ_j m W_ij + Σ_b Ψ_b W_ib (kg/m³) with ``lanes`` threads a particle."""
    levels = lanes.bit_length() - 1

    @wp.kernel(enable_backward=False, module="unique")
    def dens(
        nbrs: Neighbors,
        x: wp.array(dtype=wp.vec3),
        wall_x: wp.array(dtype=wp.vec3),
        psi: wp.array(dtype=float),
        n: int,
        h: float,
        m: float,
        out: wp.array(dtype=float),
    ):
        t = wp.tid()
        i = t // wp.static(lanes)
        lane = t - i * wp.static(lanes)
        rho = float(0.0)
        if i < n:
            xi = x[i]
            for s in range(lane, fluid_count(nbrs, i), wp.static(lanes)):
                j = fluid_neighbor(nbrs, i, s)
                d = separation(nbrs, xi, x[j])
                rho += m * spiky(wp.length(d), h)
            rho += wall_density(nbrs, i, lane, wp.static(lanes), xi, wall_x, psi, h)
        for o in range(wp.static(levels)):
            rho += shfl_xor(rho, wp.static(lanes) >> (o + 1))
        if i < n and lane == 0:
            out[i] = rho + m * spiky(0.0, h)

    return dens


def force_lanes(lanes: int) -> wp.Kernel:
    """The pressure + viscosity acceleration (m/s², ``pair_acceleration``) from fluid neighbours,
    ``lanes`` threads a particle."""
    levels = lanes.bit_length() - 1

    @wp.kernel(enable_backward=False, module="unique")
    def force(
        nbrs: Neighbors,
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        rho: wp.array(dtype=float),
        p: wp.array(dtype=float),
        n: int,
        h: float,
        m: float,
        out: wp.array(dtype=wp.vec3),
    ):
        t = wp.tid()
        i = t // wp.static(lanes)
        lane = t - i * wp.static(lanes)
        a = wp.vec3(0.0)
        if i < n:
            xi = x[i]
            vi = v[i]
            ri = rho[i]
            pi = p[i]
            for s in range(lane, fluid_count(nbrs, i), wp.static(lanes)):
                j = fluid_neighbor(nbrs, i, s)
                a += pair_acceleration(separation(nbrs, xi, x[j]), h, m, pi, ri, vi, p[j], rho[j], v[j])
        ax = a[0]
        ay = a[1]
        az = a[2]
        for o in range(wp.static(levels)):
            ax += shfl_xor(ax, wp.static(lanes) >> (o + 1))
            ay += shfl_xor(ay, wp.static(lanes) >> (o + 1))
            az += shfl_xor(az, wp.static(lanes) >> (o + 1))
        if i < n and lane == 0:
            out[i] = wp.vec3(ax, ay, az)

    return force


@wp.kernel(enable_backward=False)
def density_unroll2(
    nbrs: Neighbors,
    x: wp.array(dtype=wp.vec3),
    wall_x: wp.array(dtype=wp.vec3),
    psi: wp.array(dtype=float),
    h: float,
    m: float,
    out: wp.array(dtype=float),
):
    """ρ_i (kg/m³) from the lists, two neighbours' positions loaded before either is used."""
    i = wp.tid()
    xi = x[i]
    rho = m * spiky(0.0, h)
    c = fluid_count(nbrs, i)
    s = int(0)
    while s + 1 < c:
        j0 = fluid_neighbor(nbrs, i, s)
        j1 = fluid_neighbor(nbrs, i, s + 1)
        x0 = x[j0]
        x1 = x[j1]
        rho += m * (spiky(wp.length(separation(nbrs, xi, x0)), h) + spiky(wp.length(separation(nbrs, xi, x1)), h))
        s += 2
    if s < c:
        rho += m * spiky(wp.length(separation(nbrs, xi, x[fluid_neighbor(nbrs, i, s)])), h)
    out[i] = rho + wall_density(nbrs, i, 0, 1, xi, wall_x, psi, h)


@wp.kernel(enable_backward=False)
def force_unroll2(
    nbrs: Neighbors,
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    p: wp.array(dtype=float),
    h: float,
    m: float,
    out: wp.array(dtype=wp.vec3),
):
    """The acceleration of ``force_lanes`` (m/s²), two neighbours' x, v, ρ and p loaded before either
    is used (the library's ``fluid_neighbor_pair``)."""
    i = wp.tid()
    xi = x[i]
    vi = v[i]
    ri = rho[i]
    pi = p[i]
    a = wp.vec3(0.0)
    c = fluid_count(nbrs, i)
    for s in range(0, c, 2):
        j0, j1, w1 = fluid_neighbor_pair(nbrs, i, s, c)
        x0 = x[j0]
        x1 = x[j1]
        v0 = v[j0]
        v1 = v[j1]
        r0 = rho[j0]
        r1 = rho[j1]
        p0 = p[j0]
        p1 = p[j1]
        a += pair_acceleration(separation(nbrs, xi, x0), h, m, pi, ri, vi, p0, r0, v0)
        if w1 > 0.0:
            a += pair_acceleration(separation(nbrs, xi, x1), h, m, pi, ri, vi, p1, r1, v1)
    out[i] = a


@wp.kernel(enable_backward=False)
def density_query(
    grid: wp.uint64,
    wall_grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    wall_x: wp.array(dtype=wp.vec3),
    psi: wp.array(dtype=float),
    h: float,
    m: float,
    out: wp.array(dtype=float),
):
    """ρ_i (kg/m³) from Warp's hash-grid query over the sorted rows (no lists)."""
    i = wp.tid()
    xi = x[i]
    rho = m * spiky(0.0, h)
    for j in wp.hash_grid_query(grid, xi, h):
        if j != i:
            rho += m * spiky(wp.length(xi - x[j]), h)
    for b in wp.hash_grid_query(wall_grid, xi, h):
        rho += psi[b] * spiky(wp.length(xi - wall_x[b]), h)
    out[i] = rho


@wp.kernel(enable_backward=False)
def force_query(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    p: wp.array(dtype=float),
    h: float,
    m: float,
    out: wp.array(dtype=wp.vec3),
):
    """The pressure + viscosity acceleration of ``force_lanes`` (m/s²) from the hash-grid query."""
    i = wp.tid()
    xi = x[i]
    vi = v[i]
    ri = rho[i]
    pi = p[i]
    a = wp.vec3(0.0)
    for j in wp.hash_grid_query(grid, xi, h):
        if j != i:
            a += pair_acceleration(xi - x[j], h, m, pi, ri, vi, p[j], rho[j], v[j])
    out[i] = a


@wp.func
def cell_of(x: wp.vec3, lo: wp.vec3, inv_w: float, dims: wp.vec3i):
    c = wp.vec3i(
        int(wp.floor((x[0] - lo[0]) * inv_w)),
        int(wp.floor((x[1] - lo[1]) * inv_w)),
        int(wp.floor((x[2] - lo[2]) * inv_w)),
    )
    return wp.vec3i(wp.clamp(c[0], 0, dims[0] - 1), wp.clamp(c[1], 0, dims[1] - 1), wp.clamp(c[2], 0, dims[2] - 1))


@wp.kernel(enable_backward=False)
def make_keys(
    x: wp.array(dtype=wp.vec3),
    lo: wp.vec3,
    inv_w: float,
    dims: wp.vec3i,
    keys: wp.array(dtype=int),
    ids: wp.array(dtype=int),
):
    """Each point's cell key (x fastest) in a table of ``dims`` cells of width 1/inv_w (m), and its row."""
    k = wp.tid()
    c = cell_of(x[k], lo, inv_w, dims)
    keys[k] = (c[2] * dims[1] + c[1]) * dims[0] + c[0]
    ids[k] = k


@wp.kernel(enable_backward=False)
def first_rows(keys: wp.array(dtype=int), n: int, ncells: int, first: wp.array(dtype=int)):
    """first[c] = the first sorted row whose key is >= c (c in 0..ncells)."""
    k = wp.tid()
    prev = int(-1)
    if k > 0:
        prev = keys[k - 1]
    for c in range(prev + 1, keys[k] + 1):
        first[c] = k
    if k == n - 1:
        for c in range(keys[k] + 1, ncells + 1):
            first[c] = n


@wp.kernel(enable_backward=False)
def density_ranges(
    x: wp.array(dtype=wp.vec3),
    keys: wp.array(dtype=int),
    first: wp.array(dtype=int),
    dims: wp.vec3i,
    reach: int,
    h: float,
    m: float,
    out: wp.array(dtype=float),
):
    """ρ_i (kg/m³) over the rows of cells within ``reach`` cells of i's (each x-row one range)."""
    i = wp.tid()
    xi = x[i]
    key = keys[i]
    cx = key % dims[0]
    cy = (key // dims[0]) % dims[1]
    cz = key // (dims[0] * dims[1])
    x0 = wp.max(cx - reach, 0)
    x1 = wp.min(cx + reach, dims[0] - 1)
    rho = m * spiky(0.0, h)
    h2 = h * h
    for z in range(wp.max(cz - reach, 0), wp.min(cz + reach, dims[2] - 1) + 1):
        for y in range(wp.max(cy - reach, 0), wp.min(cy + reach, dims[1] - 1) + 1):
            row = (z * dims[1] + y) * dims[0]
            for j in range(first[row + x0], first[row + x1 + 1]):
                d = xi - x[j]
                r2 = wp.dot(d, d)
                if r2 < h2 and j != i:
                    rho += m * spiky(wp.sqrt(r2), h)
    out[i] = rho


@wp.kernel(enable_backward=False)
def to_int16(
    nbrs: Neighbors,
    cap: int,
    slots16: int,
    idx16: wp.array(dtype=wp.int16),
    count16: wp.array(dtype=int),
    escapes: wp.array(dtype=int),
):
    """The lists as int16 differences from the previous row (the first from k itself)."""
    k = wp.tid()
    prev = k
    c = int(0)
    e = int(0)
    for s in range(fluid_count(nbrs, k)):
        j = fluid_neighbor(nbrs, k, s)
        delta = j - prev
        if delta >= -32767 and delta <= 32767:
            if c < slots16:
                idx16[k + c * cap] = wp.int16(delta)
            c += 1
        else:
            if c + 2 < slots16:
                idx16[k + c * cap] = wp.int16(-32768)
                idx16[k + (c + 1) * cap] = wp.int16((j & 65535) - 32768)
                idx16[k + (c + 2) * cap] = wp.int16(j >> 16)
            c += 3
            e += 1
        prev = j
    count16[k] = c
    escapes[k] = e


@wp.kernel(enable_backward=False)
def density_int16(
    nbrs: Neighbors,
    cap: int,
    idx16: wp.array(dtype=wp.int16),
    count16: wp.array(dtype=int),
    x: wp.array(dtype=wp.vec3),
    wall_x: wp.array(dtype=wp.vec3),
    psi: wp.array(dtype=float),
    h: float,
    m: float,
    out: wp.array(dtype=float),
):
    """ρ_i (kg/m³) from the int16 difference lists (fluid) and the library's wall lists."""
    i = wp.tid()
    xi = x[i]
    rho = m * spiky(0.0, h)
    c = count16[i]
    s = int(0)
    j = i
    while s < c:
        e = int(idx16[i + s * cap])
        if e == -32768:
            lo = int(idx16[i + (s + 1) * cap]) + 32768
            hi = int(idx16[i + (s + 2) * cap])
            j = hi * 65536 + lo
            s += 3
        else:
            j = j + e
            s += 1
        d = separation(nbrs, xi, x[j])
        rho += m * spiky(wp.length(d), h)
    out[i] = rho + wall_density(nbrs, i, 0, 1, xi, wall_x, psi, h)


def seconds(kernel: wp.Kernel, dim: int, inputs: tuple, device, reps: int = 30) -> float:
    """Mean seconds of one launch after a warm-up."""
    wp.launch(kernel, dim, inputs=inputs, device=device)
    wp.synchronize_device(device)
    start = time.perf_counter()
    for _ in range(reps):
        wp.launch(kernel, dim, inputs=inputs, device=device)
    wp.synchronize_device(device)
    return (time.perf_counter() - start) / reps


def relative(a: wp.array, b: wp.array) -> float:
    return float(np.abs(a.numpy() - b.numpy()).max() / (np.abs(b.numpy()).max() + 1e-30))


def bench_side(side: int, lanes_list: list[int], device: str) -> None:
    sim = build_solver(cube_scene(side, True, False, device))
    sim.set_frame_end(1.0e9)
    sim.run_chunk(16)
    dev, st, nb, walls = sim.device, sim.state, sim.neighbors, sim.walls
    n, h, m = st.count, sim.params.support_radius, sim.params.mass
    ref, out = (wp.zeros(n, dtype=float, device=dev) for _ in range(2))
    fref, fout = (wp.zeros(n, dtype=wp.vec3, device=dev) for _ in range(2))
    ns = 1e9 / n
    print(f"== side {side}: {n:,} fluid, {len(walls):,} wall, list slots {nb.slots}, {dev.name}")
    for lanes in lanes_list:
        dim = -(-n * lanes // 32) * 32
        rho, acc = (ref, fref) if lanes == 1 else (out, fout)
        td = seconds(density_lanes(lanes), dim, (nb.view, st.x, walls.x, walls.psi, n, h, m, rho), dev)
        tf = seconds(force_lanes(lanes), dim, (nb.view, st.x, st.v, st.density, st.pressure, n, h, m, acc), dev)
        print(f"  lists, lanes {lanes}: density {td * ns:.3f} ns/particle, force {tf * ns:.3f} "
              f"(differ from lanes 1 by {relative(rho, ref):.1e}, {relative(acc, fref):.1e})")  # fmt: skip
    tu = seconds(density_unroll2, n, (nb.view, st.x, walls.x, walls.psi, h, m, out), dev)
    tf = seconds(force_unroll2, n, (nb.view, st.x, st.v, st.density, st.pressure, h, m, fout), dev)
    print(f"  lists, unroll 2: density {tu * ns:.3f} ns/particle ({relative(out, ref):.1e}), force {tf * ns:.3f} "
          f"({relative(fout, fref):.1e})")  # fmt: skip
    wall_grid = wp.HashGrid(128, 128, 128, device=dev)
    wall_grid.build(walls.x, nb.layout.cell_width)
    for fraction in (1.0, 0.5):  # Warp's hash-grid query over the sorted rows, cells h or h/2 wide
        grid = wp.HashGrid(128, 128, 128, device=dev)
        grid.reserve(n)
        grid.build(st.x[:n], nb.layout.cell_width * fraction)
        tq = seconds(density_query, n, (grid.id, wall_grid.id, st.x, walls.x, walls.psi, h, m, out), dev)
        tf = seconds(force_query, n, (grid.id, st.x, st.v, st.density, st.pressure, h, m, fout), dev)
        print(f"  hash-grid query, cells {fraction}h: density {tq * ns:.3f} ns/particle ({relative(out, ref):.1e}), "
              f"force {tf * ns:.3f} ({relative(fout, fref):.1e})")  # fmt: skip
    bench_ranges(st.x, n, h, m, ref, dev)
    bench_int16(nb, st.x, walls, n, h, m, ref, out, dev)


def bench_ranges(x: wp.array, n: int, h: float, m: float, ref: wp.array, dev) -> None:
    """Own cell table over rows sorted by it (fluid only, so a little under ``ref``, which has walls)."""
    xs = x.numpy()[:n]
    lo = xs.min(0) - 1e-6
    out = wp.zeros(n, dtype=float, device=dev)
    for reach in (1, 2):
        width = h / reach
        dims = np.floor((xs.max(0) - lo) / width).astype(int) + 1
        cells = int(np.prod(dims))
        keys, ids = wp.zeros(2 * n, dtype=int, device=dev), wp.zeros(2 * n, dtype=int, device=dev)
        first, ordered = wp.zeros(cells + 1, dtype=int, device=dev), wp.zeros(n, dtype=wp.vec3, device=dev)
        dimv = wp.vec3i(*dims.tolist())
        wp.launch(make_keys, n, inputs=(x, wp.vec3(*lo.tolist()), 1.0 / width, dimv, keys, ids), device=dev)
        wp.utils.radix_sort_pairs(keys, ids, n)
        wp.launch(gather, n, inputs=(ids, x, ordered), device=dev)
        wp.launch(first_rows, n, inputs=(keys, n, cells, first), device=dev)
        tr = seconds(density_ranges, n, (ordered, keys, first, dimv, reach, h, m, out), dev)
        got = np.empty(n)
        got[ids.numpy()[:n]] = out.numpy()
        print(f"  ranges, cells h/{reach} ({cells:,}): density (fluid only) {tr * 1e9 / n:.3f} ns/particle, "
              f"ρ/ρ_lists {np.mean(got / ref.numpy()):.4f}")  # fmt: skip


def bench_int16(nb, x: wp.array, walls, n: int, h: float, m: float, ref: wp.array, out: wp.array, dev) -> None:
    cap, slots16 = nb.capacity, 3 * nb.slots[0]
    idx16 = wp.zeros(cap * slots16, dtype=wp.int16, device=dev)
    count16, escapes = wp.zeros(n, dtype=int, device=dev), wp.zeros(n, dtype=int, device=dev)
    wp.launch(to_int16, n, inputs=(nb.view, cap, slots16, idx16, count16, escapes), device=dev)
    ti = seconds(density_int16, n, (nb.view, cap, idx16, count16, x, walls.x, walls.psi, h, m, out), dev)
    entries, counts = count16.numpy(), nb.view.count.numpy()[:n]
    print(f"  int16 lists: density {ti * 1e9 / n:.3f} ns/particle ({relative(out, ref):.1e}); entries mean "
          f"{entries.mean():.1f} max {entries.max()} (int32 mean {counts.mean():.1f} max {counts.max()}), escapes "
          f"mean {escapes.numpy().mean():.2f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--sides", type=int, nargs="+", default=[46, 100, 216], help="cube edge in particles")
    parser.add_argument("--lanes", type=int, nargs="+", default=[1, 2, 4, 8], help="threads a particle (CUDA)")
    args = parser.parse_args()
    wp.config.log_level = 30
    lanes = args.lanes if wp.get_device(args.device).is_cuda else [1]  # the shuffles are CUDA's
    for side in args.sides:
        bench_side(side, lanes, args.device)


if __name__ == "__main__":
    main()
