"""Benchmark: warpsph's WCSPH substep against Warp's ``example_sph`` in the same process.

Both advance the same particles (a cube of fluid on a lattice of spacing h/2, h the support
radius) with the same neighbour count; the reference is set up with the formulas of
``warp.examples.core.example_sph.Example.__init__`` for that h, and both use a 128³ hash grid.
Per size it prints device, particles, mean neighbours within h, ms per substep, million
particle-substeps per second and the ratio (ours / reference time), for warpsph without walls
(like for like), inside a box of boundary particles, and with Akinci surface tension switched on.

    python -m benchmarks.bench_wcsph --device cuda:0 --sizes 80 127 159
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import warp as wp
import warp.examples.core.example_sph as reference

from warpsph.core import neighbors as neighbor_search
from warpsph.core.cells import HASH_GRID_DIM
from warpsph.core.driver import MAX_CHUNK
from warpsph.reader import scene_from_dict
from warpsph.run import build_solver

SPACING = 0.01  # m; support radius h = 2 × spacing


def cube_scene(side: int, walls: bool, surface_tension: bool, device: str):
    edge = side * SPACING
    scene = {
        "name": "bench",
        "device": device,
        "particles": {"spacing": SPACING, "support_factor": 2.0},
        "fluid_blocks": [{"min": [0, 0, 0], "max": [edge] * 3}],
        "physics": {"viscosity": 1e-3, "artificial_viscosity": 0.02},
        "time": {"end_time": 1.0, "max_dt": 1e-4},
        "color": None,
        "output": {"fields": ["velocity"]},
    }
    if walls:
        scene["container"] = {"type": "box", "min": [0, 0, 0], "max": [edge, 1.5 * edge, edge]}
    if surface_tension:
        scene["physics"]["surface_tension"] = {"coefficient": 0.05}
    return scene_from_dict(scene)


@wp.kernel
def count_neighbors(grid: wp.uint64, x: wp.array(dtype=wp.vec3), h: float, count: wp.array(dtype=int)):
    i = wp.tid()
    n = int(0)
    for j in wp.hash_grid_query(grid, x[i], h):
        if j != i and wp.length(x[i] - x[j]) < h:
            n += 1
    count[i] = n


def mean_neighbors(x: wp.array, h: float) -> float:
    grid = wp.HashGrid(HASH_GRID_DIM, HASH_GRID_DIM, HASH_GRID_DIM, device=x.device)
    grid.build(x, h)
    count = wp.zeros(len(x), dtype=int, device=x.device)
    wp.launch(count_neighbors, len(x), inputs=(grid.id, x, h, count), device=x.device)
    return float(count.numpy().mean())


def timed(step, calls: int, device, per_call: int = 1, warmup: int = 1) -> float:
    """Seconds per substep after ``warmup`` calls (compilation, graph capture, list cadence)."""
    for _ in range(warmup):
        step()
    wp.synchronize_device(device)
    start = time.perf_counter()
    for _ in range(calls):
        step()
    wp.synchronize_device(device)
    return (time.perf_counter() - start) / (calls * per_call)


def chunk_times(run_chunk, chunks: int, device) -> list[float]:
    """Seconds of each of ``chunks`` calls (a chunk ends in a host read of its flags, so each is
    timed whole: its redo and graph capture, if any, included)."""
    out = []
    for _ in range(chunks):
        wp.synchronize_device(device)
        start = time.perf_counter()
        run_chunk()
        wp.synchronize_device(device)
        out.append(time.perf_counter() - start)
    return out


def shipped_reference(device: str) -> dict:
    """Warp's example_sph exactly as shipped (62,500 particles at spacing h, its own grid): one
    ``step()`` is 40 substeps."""
    with wp.ScopedDevice(device):
        example = reference.Example(stage_path=None)
        seconds = timed(example.step, 3, wp.get_device(device), per_call=example.sim_step_to_frame_ratio)
    return {"particles": example.n, "ms_per_substep": seconds * 1e3, "mps": example.n / seconds / 1e6}


class ReferenceSPH:
    """Warp's example_sph substep for given positions and smoothing length (its __init__ formulas)."""

    def __init__(self, positions: np.ndarray, h: float, device):
        self.h, self.n, self.device = h, len(positions), device
        extent = positions.max(axis=0) + h
        self.width, self.height, self.length = (float(e) for e in extent)
        mass = 0.01 * h**3
        self.dt = 0.01 * h
        self.density_norm = (315.0 * mass) / (64.0 * np.pi * h**9)
        self.pressure_norm = -(45.0 * mass) / (np.pi * h**6)
        self.viscous_norm = (45.0 * 0.025 * mass) / (np.pi * h**6)
        with wp.ScopedDevice(device):
            self.x = wp.array(positions, dtype=wp.vec3)
            self.v = wp.zeros(self.n, dtype=wp.vec3)
            self.rho = wp.zeros(self.n, dtype=float)
            self.a = wp.zeros(self.n, dtype=wp.vec3)
            self.grid = wp.HashGrid(HASH_GRID_DIM, HASH_GRID_DIM, HASH_GRID_DIM)

    def substep(self) -> None:
        n, h = self.n, self.h
        with wp.ScopedDevice(self.device):
            self.grid.build(self.x, h)
            wp.launch(reference.compute_density, n, inputs=[self.grid.id, self.x, self.rho, self.density_norm, h])
            wp.launch(
                reference.get_acceleration,
                n,
                inputs=[self.grid.id, self.x, self.v, self.rho, self.a, 20.0, 1.0, -0.1]
                + [self.pressure_norm, self.viscous_norm, h],
            )
            bounds = [self.x, self.v, -0.95, self.width, self.height, self.length]
            wp.launch(reference.apply_bounds, n, inputs=bounds)
            wp.launch(reference.kick, n, inputs=[self.v, self.a, self.dt])
            wp.launch(reference.drift, n, inputs=[self.x, self.v, self.dt])


def bench_size(side: int, substeps: int, device: str) -> list[dict]:
    rows = []
    ref = None
    for label, walls, tension in (("free", False, False), ("box", True, False), ("box+tension", True, True)):
        solver = build_solver(cube_scene(side, walls, tension, device))
        solver.set_frame_end(1.0e9)  # substeps advance the clock: the cube settles in its box (free: falls)
        if ref is None:
            h = solver.params.support_radius
            ref = ReferenceSPH(solver.field("position"), h, solver.device)
            neighbors = mean_neighbors(solver.state.x, h)
            ref_s = timed(ref.substep, substeps, solver.device)
        chunk = min(MAX_CHUNK, substeps)

        # warm-up: compile, capture, and let the list cadence settle (each chunk's largest move sets it)
        def run(s=solver, k=chunk):
            s.run_chunk(k)

        for _ in range(6 if solver.device.is_cuda else 1):
            run()
        before = (solver.redone_chunks, solver.graph_captures)
        chunk_s = chunk_times(run, max(2, substeps // chunk), solver.device)
        ours_s = sum(chunk_s) / (len(chunk_s) * chunk)
        steady_s = float(np.median(chunk_s)) / chunk
        redone, captures = solver.redone_chunks - before[0], solver.graph_captures - before[1]
        rows.append(
            {
                "device": solver.device.name,
                "warp": wp.__version__,
                "case": label,
                "particles": solver.count,
                "boundary_particles": 0 if solver.walls is None else len(solver.walls),
                "neighbors": round(neighbors, 1),
                "ms_per_substep": ours_s * 1e3,
                "mps": solver.count / ours_s / 1e6,
                # the median chunk's: a chunk redone, or one that captured a graph, is the slow tail
                "steady_mps": solver.count / steady_s / 1e6,
                "ref_ms_per_substep": ref_s * 1e3,
                "ref_mps": solver.count / ref_s / 1e6,
                "ratio": ours_s / ref_s,
                "bytes_per_particle": round(solver.nbytes_per_particle()),
                "substeps_per_list_build": solver.cadence if solver.device.is_cuda else None,
                # in the timed chunks: chunks run again (lists overflowed or stale), graphs captured
                "chunks_redone": redone,
                "graph_captures": captures,
                "substeps": solver.steps,
                "simulated_s": solver.time,
            }
        )
    return rows


def table(rows: list[dict]) -> str:
    head = (
        "| device | case | particles | walls | neighbours | ms/substep | M p-substeps/s | median chunk's M/s "
        "| example_sph ms | example_sph M/s | time ratio | bytes/particle | substeps/build | redone, captured |\n"
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n"
    )
    body = "".join(
        f"| {r['device']} | {r['case']} | {r['particles']:,} | {r['boundary_particles']:,} | {r['neighbors']} "
        f"| {r['ms_per_substep']:.2f} | {r['mps']:.3f} | {r['steady_mps']:.3f} "
        f"| {r['ref_ms_per_substep']:.2f} | {r['ref_mps']:.3f} "
        f"| {r['ratio']:.2f} | {r['bytes_per_particle']} | {r['substeps_per_list_build'] or '–'} "
        f"| {r['chunks_redone']}, {r['graph_captures']} |\n"
        for r in rows
    )
    return head + body


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--sizes", type=int, nargs="+", default=[20, 40], help="cube edge in particles")
    parser.add_argument("--substeps", type=int, default=10)
    parser.add_argument("--out", default="outputs/bench", help="folder for bench_wcsph.json and .md")
    parser.add_argument("--skin", type=float, default=None, help="neighbour-list skin / h (default: the library's)")
    args = parser.parse_args()
    if args.skin is not None:
        neighbor_search.SKIN = args.skin
    wp.config.log_level = 30
    shipped = shipped_reference(args.device)
    print(f"example_sph as shipped: {shipped}", flush=True)
    rows = []
    for side in args.sizes:
        rows += bench_size(side, max(args.substeps, math.ceil(args.substeps * (40 / side) ** 3)), args.device)
        print(table(rows[-3:]), flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_wcsph.json").write_text(json.dumps({"example_sph_as_shipped": shipped, "rows": rows}, indent=2))
    shipped_line = (
        f"\nexample_sph as shipped: {shipped['particles']:,} particles, {shipped['ms_per_substep']:.3f} ms/substep, "
        f"{shipped['mps']:.1f} M particle-substeps/s\n"
    )
    (out / "bench_wcsph.md").write_text(table(rows) + shipped_line)
    print(table(rows) + shipped_line)


if __name__ == "__main__":
    main()
