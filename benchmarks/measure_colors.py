"""How much colour a rendered run shows: the mean HSV saturation of the fluid's pixels per frame.

The fluid's pixels are those that differ from the same view without fluid (the background and the
translucent container, rendered by the run's own renderer and camera): a pale, slow fluid in the
paper's colouring (Wang 2023, Algorithm 1: S = (|v|/scale)^e) reads near 0, a fully saturated one
near 1. ``python -m pipelines.measure_colors RUN_DIR [--render SCALE]`` prints the per-frame means
and the movie's mean; ``--render`` first re-renders the stored frames with another ``color.scale``
(into RUN_DIR/png, colours recomputed from the stored velocities), to choose a scene's scale.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from warpsph.config import Render
from warpsph.io.export import run_frames
from warpsph.reader import run_scene_file

DIFFERS = 12  # a pixel within this (of 255) of the fluid-less view on every channel is not fluid


def saturation(rgb: np.ndarray) -> np.ndarray:
    """HSV saturation (max − min)/max of uint8 RGB pixels (n, 3), as ``colorsys.rgb_to_hsv``."""
    rgb = rgb.astype(np.float64)
    high, low = rgb.max(axis=1), rgb.min(axis=1)
    return np.where(high > 0, (high - low) / np.maximum(high, 1e-12), 0.0)


def empty_view(run_dir: Path, options: Render) -> np.ndarray:
    """The run's view without fluid: the renderer sets its camera on the first frame, as the run did."""
    from warpsph.render import Renderer, check_backend

    check_backend()
    scene = run_scene_file(run_dir)
    renderer = Renderer(scene, options)
    try:
        renderer.image(run_frames(run_dir)[0]())
        return renderer.image({"position": np.zeros((0, 3), dtype=np.float32)})
    finally:
        renderer.close()


def fluid_saturation(run_dir: Path) -> dict[str, object]:
    """Per-frame mean saturation of the fluid's pixels in ``png/``, their mean over the frames that
    show fluid, and the fraction of those frames at or above 0.3."""
    scene = run_scene_file(run_dir)
    pngs = sorted((run_dir / "png").glob("frame_*.png"))
    background = empty_view(run_dir, scene.output.render or Render()).reshape(-1, 3).astype(np.int16)
    frames = []
    for path in pngs:
        image = iio.imread(path).reshape(-1, 3)
        fluid = np.abs(image.astype(np.int16) - background).max(axis=1) > DIFFERS
        if fluid.any():
            frames.append(
                {"frame": path.stem, "pixels": int(fluid.sum()), "saturation": float(saturation(image[fluid]).mean())}
            )
    values = np.array([f["saturation"] for f in frames])
    return {
        "frames": frames,
        "mean_saturation": float(values.mean()) if len(values) else 0.0,
        "frames_at_least_0.3": float(np.mean(values >= 0.3)) if len(values) else 0.0,
    }


def rerender(run_dir: Path, scale: float) -> None:
    """Render the stored frames again with ``color.scale = scale`` (colours from the velocities)."""
    from warpsph.render import render_frames

    scene = run_scene_file(run_dir)
    scene = scene.model_copy(update={"color": scene.color.model_copy(update={"scale": scale})})

    def recoloured(load):
        return lambda: {k: v for k, v in load().items() if k not in ("color", "surface_color")}

    frames = [(i, recoloured(load)) for i, load in enumerate(run_frames(run_dir))]
    render_frames(run_dir, scene, frames, scene.output.render or Render(), progress=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir")
    parser.add_argument("--render", type=float, metavar="SCALE", help="re-render with this color.scale first")
    args = parser.parse_args()
    run_dir = Path(args.run_dir)
    if args.render:
        rerender(run_dir, args.render)
    result = fluid_saturation(run_dir)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
