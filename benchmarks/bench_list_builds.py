"""Benchmark: what a neighbour-list build costs a substep, from chunks run at fixed cadences.

The benchmark's cube in a box (``bench_wcsph.cube_scene``) runs a few chunks to settle its lists'
sizes and cadence; then, from the same saved state each time, chunks of 64 substeps are timed with
the lists rebuilt every c substeps, c = 1, 2, 4, … 64: on a GPU as the driver's captured graphs
(one graph a build), on the CPU substep by substep. A build's cost is the slope, (t₁ − t₆₄) /
(1 − 1/64) for t_c the time a substep at cadence c. Only timing: a long cadence may use stale
lists here, which a run would redo.

    python -m benchmarks.bench_list_builds --device cuda:0 --side 100
"""

from __future__ import annotations

import argparse
import time

import warp as wp

from benchmarks.bench_wcsph import cube_scene
from benchmarks.report import write_report
from warpsph.core.driver import MAX_CHUNK
from warpsph.run import build_solver

CADENCES = (1, 2, 4, 8, 16, 32, 64)


def run_at_cadence(solver, cadence: int) -> None:
    """One chunk of ``MAX_CHUNK`` substeps, building the lists every ``cadence`` of them."""
    solver.cadence = cadence
    with wp.ScopedDevice(solver.device):
        if solver.device.is_cuda:
            for _ in range(MAX_CHUNK // cadence):
                wp.capture_launch(solver._graph(cadence))
        else:
            for k in range(MAX_CHUNK):
                solver._substep(rebuild=k % cadence == 0)


def bench(side: int, device: str, repeats: int) -> list[dict]:
    solver = build_solver(cube_scene(side, True, False, device))
    solver.set_frame_end(1.0e9)  # substeps advance the clock
    for _ in range(4):
        solver.run_chunk(MAX_CHUNK)
    solver.state.save()
    rows = []
    for cadence in CADENCES:
        run_at_cadence(solver, cadence)  # captures its graph on a GPU
        wp.synchronize_device(solver.device)
        start = time.perf_counter()
        for _ in range(repeats):
            run_at_cadence(solver, cadence)
        wp.synchronize_device(solver.device)
        ms = 1e3 * (time.perf_counter() - start) / (repeats * MAX_CHUNK)
        rows.append({"device": solver.device.name, "particles": solver.count, "cadence": cadence, "ms_per_substep": ms})
        solver.state.restore()
        solver.neighbors.invalidate()
    build = (rows[0]["ms_per_substep"] - rows[-1]["ms_per_substep"]) / (1.0 - 1.0 / CADENCES[-1])
    for row in rows:
        row["ms_per_build"] = build
    return rows


def table(rows: list[dict]) -> str:
    first = rows[0]
    head = f"{first['device']}, {first['particles']:,} particles in a box: "
    head += f"a build costs {first['ms_per_build']:.3f} ms\n\n"
    head += "| substeps a build | ms / substep |\n| ---: | ---: |\n"
    return head + "".join(f"| {r['cadence']} | {r['ms_per_substep']:.4f} |\n" for r in rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--side", type=int, default=40, help="cube edge in particles")
    parser.add_argument("--repeats", type=int, default=3, help="timed chunks a cadence")
    parser.add_argument("--out", default="outputs/bench")
    args = parser.parse_args()
    wp.config.log_level = 30
    rows = bench(args.side, args.device, args.repeats)
    write_report(args.out, "bench_list_builds", rows, table(rows))


if __name__ == "__main__":
    main()
