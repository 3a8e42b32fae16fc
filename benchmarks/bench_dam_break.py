"""Simulated seconds per wall second of the dam break, WCSPH and DFSPH in the same process.

The Martin & Moyce column of ``configs/dam_break.yaml`` at a/Δx = ``--resolution``, ``--depth``
spacings deep and periodic across it (about 1 M particles at the defaults; DFSPH from the column's
hydrostatic pressure), run to ``--end-time``
in frames of 1/60 s after a first frame that compiles the kernels and captures the graphs:

    python -m benchmarks.bench_dam_break --device cuda:0 --resolution 100 --depth 50
    python -m benchmarks.bench_dam_break --solvers dfsph --set physics.dfsph.warm_start=1.0
"""

from __future__ import annotations

import argparse
import time

import warp as wp

from warpsph.reader import load_scene
from warpsph.run import build_solver, solve_summary

FPS = 60.0


def scene_overrides(resolution: int, depth: int, solver: str) -> list[str]:
    a = 0.05715
    dx = a / resolution
    z = depth * dx
    return [
        f"particles.spacing={dx}",
        f"fluid_blocks.0.max=[{a}, {2 * a}, {z}]",
        f"container.max=[0.4, 0.17145, {z}]",
        "periodic=[z]",
        f"physics.solver={solver}",
        "output.render=null",
        # DFSPH starts from the column's hydrostatic pressure: its Jacobi iterations would take many
        # steps to build up a 200-particle column's (WCSPH starts at ρ0 as configs/dam_break.yaml)
        f"fluid_blocks.0.hydrostatic={solver == 'dfsph'}",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--resolution", type=int, default=100, help="a/Δx")
    parser.add_argument("--depth", type=int, default=50, help="slab depth in spacings")
    parser.add_argument("--end-time", type=float, default=0.1, help="simulated seconds (s)")
    parser.add_argument("--solvers", nargs="+", default=["wcsph", "dfsph"])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="scene override for every solver's run, e.g. physics.dfsph.warm_start=1.0")  # fmt: skip
    args = parser.parse_args()
    wp.config.log_level = 30
    for solver_name in args.solvers:
        scene = load_scene(
            "configs/dam_break.yaml", [*scene_overrides(args.resolution, args.depth, solver_name), *args.set]
        )
        sim = build_solver(scene, args.device)
        sim.advance_to(1.0 / FPS)  # compiles the kernels and captures the graphs
        wp.synchronize_device(sim.device)
        steps, t0, start = sim.steps, sim.time, time.perf_counter()
        frame = 2
        while frame / FPS <= args.end_time + 1e-9:
            sim.advance_to(frame / FPS)
            frame += 1
        wp.synchronize_device(sim.device)
        wall = time.perf_counter() - start
        simulated = sim.time - t0
        print(
            f"{sim.device.name} {solver_name}: {sim.count:,} particles, {sim.steps - steps} substeps for "
            f"{simulated:.4f} s in {wall:.2f} s wall: {simulated / wall:.4f} simulated s per wall s, "
            f"{(sim.steps - steps) * sim.count / wall:.3g} particle-substeps/s; front x = "
            f"{sim.field('position')[:, 0].max():.4f} m {solve_summary(sim)}",
            flush=True,
        )


if __name__ == "__main__":
    main()
