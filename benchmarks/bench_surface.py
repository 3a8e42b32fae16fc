"""Benchmark: surface reconstruction per frame (splashsurf, :func:`warpsph.surface.with_surface`)
beside the simulation's time per frame, against particle count.

A cube of fluid (``side``³ particles of spacing 1 cm, jittered by 10 % of it, coloured) in a box
twice as wide: the reconstruction of its surface with the default ``output.surface`` (cell 0.5 Δx,
10 smoothing passes, colours interpolated), and, up to ``--simulate-up-to`` particles, one output
frame (1/30 s) of the WCSPH dam break it starts, timed after a first frame (compilation, lists).
The simulation runs on ``--device`` (a GPU: the share a GPU run's writer spends on surfaces),
the reconstruction always on the CPU (splashsurf). Reported: the devices, particles, vertices and
triangles of the mesh, s per reconstruction, s per simulated frame and the ratio.

    python -m benchmarks.bench_surface --sizes 10000 100000 1000000 --simulate-up-to 100000
    python -m benchmarks.bench_surface --device cuda:0 --sizes 100000 1000000 --simulate-up-to 1000000
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import warp as wp

from benchmarks.report import write_report
from warpsph.reader import scene_from_dict
from warpsph.run import build_solver, frame_fields
from warpsph.surface import with_surface

SPACING = 0.01  # m


def dam_scene(side: int):
    edge = side * SPACING
    return scene_from_dict(
        {
            "name": "bench_surface",
            "device": "cpu",
            "particles": {"spacing": SPACING},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [edge] * 3, "jitter": 0.1}],
            "container": {"type": "box", "min": [0, 0, 0], "max": [2 * edge, 1.5 * edge, edge]},
            "physics": {"viscosity": 1e-3, "artificial_viscosity": 0.02},
            "time": {"end_time": 1.0, "fps": 30},
            "color": {"space": "velocity", "scale": 1.0},
            "output": {"fields": ["velocity", "color"], "surface": {}},
        }
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--simulate-up-to", type=int, default=100_000, help="simulate a frame up to this many")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default="outputs/bench")
    parser.add_argument("--device", default="cpu", help="Warp device of the simulation")
    args = parser.parse_args()
    wp.config.log_level = 30
    wp.config.quiet = True
    cpu = f"{platform.processor() or platform.machine()} CPU, {os.cpu_count()} cores"
    simulator = wp.get_device(args.device)
    device = cpu if simulator.is_cpu else f"{simulator.name} (surfaces: {cpu})"
    rows = []
    for n in args.sizes:
        scene = dam_scene(round(n ** (1 / 3)))
        solver = build_solver(scene, args.device)
        frame = frame_fields(solver, scene)
        with_surface(scene, frame)  # warm-up: the thread pool, page faults
        start = time.perf_counter()
        for _ in range(args.repeats):
            surface = with_surface(scene, frame)
        surface_s = (time.perf_counter() - start) / args.repeats
        row = {
            "device": device,
            "particles": solver.count,
            "vertices": len(surface["surface_points"]),
            "triangles": len(surface["surface_triangles"]),
            "surface_s": surface_s,
            "simulate_frame_s": None,
        }
        if solver.count <= args.simulate_up_to:
            solver.advance_to(1 / 30)
            steps, start = solver.steps, time.perf_counter()
            solver.advance_to(2 / 30)
            wp.synchronize_device(solver.device)
            row["simulate_frame_s"] = time.perf_counter() - start
            row["substeps_per_frame"] = solver.steps - steps
        rows.append(row)
        print(row, flush=True)
    lines = [
        "| device | particles | mesh vertices / triangles | s / surface | s / simulated frame | surface / frame |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        sim = r["simulate_frame_s"]
        lines.append(
            f"| {r['device']} | {r['particles']:,} | {r['vertices']:,} / {r['triangles']:,} | {r['surface_s']:.3f} | "
            + (f"{sim:.2f} ({r['substeps_per_frame']} substeps) | {r['surface_s'] / sim:.1%} |" if sim else "— | — |")
        )
    write_report(args.out, "bench_surface", rows, "\n".join(lines))


if __name__ == "__main__":
    main()
