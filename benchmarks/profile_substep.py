"""Where a substep's time goes: GPU time per kernel (Warp's CUDA activity timing) or host time per
launch on the CPU, over a chunk of substeps of the benchmark's cube in a box.

    python -m benchmarks.profile_substep --device cuda:0 --side 159
    python -m benchmarks.profile_substep --device cuda:0 --side 100 --probes pressure force   # bench_probes' probes
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import time

import warp as wp

from benchmarks.bench_probes import box_scene
from benchmarks.bench_wcsph import cube_scene
from warpsph.core.probes import KINDS
from warpsph.run import build_solver


@contextlib.contextmanager
def host_timed_launches(totals: dict[str, float]):
    """While open, ``wp.launch`` adds each launch's host milliseconds to ``totals[kernel key]``."""
    launch = wp.launch

    def timed(kernel, *args, **kwargs):
        start = time.perf_counter()
        launch(kernel, *args, **kwargs)
        totals[kernel.key[:60]] += 1e3 * (time.perf_counter() - start)

    wp.launch = timed
    try:
        yield
    finally:
        wp.launch = launch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--side", type=int, default=100, help="cube edge in particles")
    parser.add_argument("--substeps", type=int, default=64)
    parser.add_argument("--tension", action="store_true")
    parser.add_argument(
        "--probes",
        nargs="*",
        choices=KINDS,
        help="bench_probes' box with its probes of these types (20 kHz; none: the box without)",
    )
    args = parser.parse_args()
    wp.config.log_level = 30
    if args.probes is not None:
        solver = build_solver(box_scene(args.side, tuple(args.probes), args.device))
    else:
        solver = build_solver(cube_scene(args.side, True, args.tension, args.device))
    solver.graphs = False  # per-kernel timing needs plain launches
    if solver.probes is not None:
        solver.probes.stream = None  # and the probes' launches in line, not beside the scheme's
    solver.set_frame_end(1.0e9)  # substeps advance the clock
    solver.run_chunk(args.substeps)
    wp.synchronize_device(solver.device)
    totals: dict[str, float] = collections.defaultdict(float)
    if solver.device.is_cuda:
        wp.timing_begin(cuda_filter=wp.TIMING_ALL)
        solver.run_chunk(args.substeps)
        wp.synchronize_device(solver.device)
        for r in wp.timing_end():
            totals[r.name.split("(")[0][:60]] += r.elapsed
    else:  # Warp's timing sees CUDA only; a CPU launch returns when its kernel is done
        start = time.perf_counter()
        with host_timed_launches(totals):
            solver.run_chunk(args.substeps)
        totals["everything else (hash grid build, sort, copies, host)"] = 1e3 * (time.perf_counter() - start) - sum(
            totals.values()
        )
    whole = sum(totals.values())
    print(
        f"{solver.device.name}: {solver.count:,} particles, {args.substeps} substeps, "
        f"{whole / args.substeps:.3f} ms/substep"
    )
    for name, ms in sorted(totals.items(), key=lambda kv: -kv[1]):
        print(f"  {ms / args.substeps:8.3f} ms  {100 * ms / whole:5.1f} %  {name}")


if __name__ == "__main__":
    main()
