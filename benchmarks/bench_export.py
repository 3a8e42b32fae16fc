"""Benchmark: what writing USD + VTU costs a run, with the writer process overlapping the solver.

The same scene (a water column of N particles collapsing in a box, colour + velocity written)
runs twice in this process: once writing nothing, once writing ``usd`` and ``vtu``. A fixed time
step gives exactly K substeps per output frame (K = 300 is 21 fps at Δt = 1.6e-4 s, typical of
WCSPH). Reported per size: wall times, the main thread's per-frame cost (device→host copy,
colour, hand-off), the writer's busy time per sink, the wait for the last frames at the end (a
fixed cost of a run, whatever its length), and the export share (wall_with − wall_without) / wall_with.

    python -m benchmarks.bench_export --device cuda:0 --sizes 100000 1000000 --frames 30 --vtu-compression zlib none
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import warp as wp

from benchmarks.report import write_report
from warpsph.reader import scene_from_dict
from warpsph.run import run_scene


def column_scene(particles: int, device: str, formats: list[str], frames: int, substeps: int, compression: str):
    spacing = 0.01
    side = round((particles / 2) ** (1 / 3))  # a column side × 2 side × side particles
    edge = side * spacing
    dt = 0.4 * spacing / 25.0
    return scene_from_dict(
        {
            "name": "bench_export",
            "device": device,
            "particles": {"spacing": spacing},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [edge, 2 * edge, edge]}],
            "container": {"type": "box", "min": [0, 0, 0], "max": [3 * edge, 2.5 * edge, edge]},
            "physics": {"eos": {"type": "tait", "speed_of_sound": 25.0}, "artificial_viscosity": 0.02},
            "time": {"end_time": frames * substeps * dt, "fps": 1.0 / (substeps * dt), "dt": dt},
            "output": {"formats": formats, "fields": ["velocity", "color"], "vtu": {"compression": compression}},
        }
    )


def timed_run(scene) -> tuple[dict, int]:
    """(manifest, bytes written) of ``scene``, after a two-step run of it that compiles the kernels."""
    warm = scene.model_copy(update={"time": scene.time.model_copy(update={"end_time": 2 * scene.time.dt})})
    with tempfile.TemporaryDirectory() as out:
        run_scene(warm, Path(out), progress=False)
    with tempfile.TemporaryDirectory() as out:
        manifest = run_scene(scene, Path(out), progress=False)
        return manifest, sum(f.stat().st_size for f in Path(out).rglob("*") if f.is_file())


def bench(particles: int, device: str, frames: int, substeps: int, compressions: list[str]) -> list[dict]:
    """One row per VTU compression: the run writing USD + VTU against the same run writing nothing."""
    bare, _ = timed_run(column_scene(particles, device, [], frames, substeps, "zlib"))
    rows = []
    for compression in compressions:
        manifest, size = timed_run(column_scene(particles, device, ["usd", "vtu"], frames, substeps, compression))
        phases, count = manifest["phase_wall_time_s"], frames + 1
        rows.append(
            {
                "device": manifest["device"],
                "particles": manifest["particles"],
                "substeps_per_frame": substeps,
                "frames": count,
                "vtu_compression": compression,
                "wall_s_none": bare["wall_time_s"],
                "wall_s_usd+vtu": manifest["wall_time_s"],
                "main_output_s_per_frame": phases["output"] / count,
                "writer_s_per_frame": {k: v / count for k, v in phases["writer_threads"].items()},
                "drain_s": phases.get("writer_drain", 0.0),
                "bytes": size,
                "export_share": 1.0 - bare["wall_time_s"] / manifest["wall_time_s"],
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000])
    parser.add_argument("--frames", type=int, default=4)
    parser.add_argument("--substeps", type=int, default=300, help="substeps per output frame")
    parser.add_argument("--vtu-compression", nargs="+", default=["zlib"], choices=("zlib", "none"))
    parser.add_argument("--out", default="outputs/bench")
    args = parser.parse_args()
    wp.config.log_level = 30
    rows = [r for n in args.sizes for r in bench(n, args.device, args.frames, args.substeps, args.vtu_compression)]
    lines = [
        "| device | particles | substeps/frame | frames | VTU compression | wall, no output (s) | wall, USD+VTU (s) "
        "| main thread / frame (s) | writer threads / frame (s) | wait for the last frames (s) | MB written "
        "| export share |",
        "| --- | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['device']} | {r['particles']:,} | {r['substeps_per_frame']} | {r['frames']} "
            f"| {r['vtu_compression']} "
            f"| {r['wall_s_none']:.2f} | {r['wall_s_usd+vtu']:.2f} | {r['main_output_s_per_frame']:.3f} "
            f"| {', '.join(f'{k} {v:.3f}' for k, v in r['writer_s_per_frame'].items())} "
            f"| {r['drain_s']:.2f} | {r['bytes'] / 1e6:.1f} | {100 * r['export_share']:.1f} % |"
        )
    write_report(args.out, "bench_export", rows, "\n".join(lines))


if __name__ == "__main__":
    main()
