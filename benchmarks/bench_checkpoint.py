"""Checkpoint cost: bytes per particle and seconds per checkpoint (encode on the simulating side,
write in the writer's place), beside the time of the substeps between two checkpoints at the
default interval (``output.checkpoint.every_frames`` = 10 frames of 1/30 s), for the benchmark's
cube in a box:

    python -m benchmarks.bench_checkpoint --device cuda:0 --sides 46 100
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import warp as wp

from benchmarks.bench_wcsph import cube_scene
from warpsph import checkpoint
from warpsph.config import Checkpoint
from warpsph.monitor import HealthMonitor
from warpsph.run import build_solver

REPEATS = 3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--sides", type=int, nargs="+", default=[46, 100], help="cube edges in particles")
    parser.add_argument("--substeps", type=int, default=64, help="substeps timed to scale the interval's cost")
    args = parser.parse_args()
    wp.config.log_level = 30
    every = Checkpoint().every_frames
    for side in args.sides:
        sim = build_solver(cube_scene(side, True, False, args.device))
        monitor = HealthMonitor(sim)
        sim.set_frame_end(1.0e9)  # no frame end within the timed substeps
        sim.run_chunk(args.substeps)  # compiles, captures
        wp.synchronize_device(sim.device)
        start = time.perf_counter()
        sim.run_chunk(args.substeps)
        wp.synchronize_device(sim.device)
        per_substep = (time.perf_counter() - start) / args.substeps
        interval_steps = every / 30.0 / float(sim.clock.numpy()[3])  # substeps between checkpoints
        with tempfile.TemporaryDirectory() as tmp:
            encode = write = 0.0
            for k in range(REPEATS):
                t0 = time.perf_counter()
                data = checkpoint.encode(sim, monitor, {"frame": k, "errors": [], "times": [], "simulate_s": 0.0})
                t1 = time.perf_counter()
                checkpoint.write_checkpoint(checkpoint.path_of(Path(tmp), k), data, 2)
                encode += t1 - t0
                write += time.perf_counter() - t1
        encode, write = encode / REPEATS, write / REPEATS
        interval = interval_steps * per_substep
        print(
            f"{sim.device.name}: {sim.count:,} particles, checkpoint {len(data) / sim.count:.1f} B/particle, "
            f"encode {encode * 1e3:.1f} ms + write {write * 1e3:.1f} ms; {interval_steps:.0f} substeps of "
            f"{per_substep * 1e3:.3f} ms between checkpoints (10 frames at 30 fps): encode {encode / interval:.2%} "
            f"of the run on the simulating side, write {write / interval:.2%} in the writer process",
            flush=True,
        )


if __name__ == "__main__":
    main()
