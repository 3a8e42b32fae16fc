"""Benchmark: milliseconds per rendered frame (pyvista off-screen) against particle count.

A cube of particles on a lattice, with a swirling velocity field coloured by the paper's HSV
mapping, is rendered repeatedly by :class:`warpsph.render.Renderer` (sphere sprites; Gaussian
splats above a million particles). Reported: device, OpenGL renderer string, particles, ms to
render a frame and ms to encode it as PNG, after one warm-up frame.

    python -m benchmarks.bench_render --sizes 10000 100000 1000000 --size 1280x720
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import warp as wp

from benchmarks.report import write_report
from warpsph.cli import parse_size
from warpsph.config import Render
from warpsph.reader import scene_from_dict
from warpsph.render import Renderer, check_backend, write_png


def swirl_frame(particles: int) -> tuple[dict, float]:
    side = round(particles ** (1 / 3))
    spacing = 1.0 / side
    g = (np.arange(side) + 0.5) * spacing
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    v = np.stack([-(x[:, 1] - 0.5), x[:, 0] - 0.5, np.zeros(len(x))], 1) * 3.0
    return {"position": x, "velocity": v}, spacing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--size", type=parse_size, default=(1280, 720))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default="outputs/bench")
    args = parser.parse_args()
    wp.config.log_level = 30
    check_backend()
    rows = []
    for n in args.sizes:
        frame, spacing = swirl_frame(n)
        scene = scene_from_dict(
            {
                "name": "bench_render",
                "device": "cpu",
                "particles": {"spacing": spacing},
                "fluid_blocks": [{"min": [0, 0, 0], "max": [1, 1, 1]}],
                "container": {"type": "box", "min": [0, 0, 0], "max": [1, 1, 1]},
                "time": {"end_time": 1.0},
                "color": {"space": "velocity", "scale": 1.5},
            }
        )
        renderer = Renderer(scene, Render(size=args.size))
        renderer.image(frame)
        start = time.perf_counter()
        for _ in range(args.repeats):
            image = renderer.image(frame)
        render_ms = (time.perf_counter() - start) / args.repeats * 1e3
        info = renderer.plotter.render_window.ReportCapabilities().splitlines()
        gl = next((line.split(":", 1)[1].strip() for line in info if "OpenGL renderer string" in line), "?")
        renderer.close()
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            write_png(Path(tmp) / "f.png", image)
            png_ms = (time.perf_counter() - start) * 1e3
        rows.append({"particles": len(frame["position"]), "gl_renderer": gl, "render_ms": render_ms, "png_ms": png_ms})
        print(rows[-1], flush=True)
    width, height = args.size
    lines = [
        f"| OpenGL renderer | particles | ms / frame (render, {width}x{height}) | ms / PNG encode |",
        "| --- | ---: | ---: | ---: |",
    ]
    lines += [f"| {r['gl_renderer']} | {r['particles']:,} | {r['render_ms']:.0f} | {r['png_ms']:.0f} |" for r in rows]
    write_report(args.out, "bench_render", rows, "\n".join(lines))


if __name__ == "__main__":
    main()
