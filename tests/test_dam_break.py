"""Dam break (configs/dam_break.yaml, coarsened): stays finite, inside its container, mass conserved."""

from pathlib import Path

import numpy as np
import pytest

from warpsph.io.export import read_run_frames
from warpsph.reader import load_scene
from warpsph.run import run_scene

CONFIG = Path(__file__).parents[1] / "configs" / "dam_break.yaml"
A = 0.05715  # column width a (m)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    overrides = ["device=cpu", "particles.spacing=0.0057150", "time.end_time=0.12", "time.fps=50"]
    overrides += ["fluid_blocks.0.max=[0.05715, 0.1143, 0.028575]", "container.max=[0.4, 0.17145, 0.028575]"]
    scene = load_scene(CONFIG, overrides)
    out = tmp_path_factory.mktemp("dam_break")
    manifest = run_scene(scene, out, progress=False)
    return scene, manifest, read_run_frames(out)


def test_completes_without_nan(run):
    _, manifest, frames = run
    assert manifest["status"] == "completed" and len(frames) == 7
    for frame in frames:
        for key in ("position", "velocity", "density", "pressure", "color"):
            assert np.isfinite(frame[key]).all()


def test_no_particle_leaves_the_container(run):
    scene, _, frames = run
    lo, hi = np.array(scene.container.min), np.array(scene.container.max)
    for frame in frames:
        x = frame["position"]
        assert (x >= lo - 1e-6).all() and (x <= hi + 1e-6).all()


def test_mass_is_conserved_and_the_column_collapses(run):
    scene, manifest, frames = run
    n = manifest["particles"]
    # every particle in every frame, each once: none lost, none duplicated by a reordering
    assert all(np.array_equal(np.sort(f["id"]), np.arange(n)) for f in frames)
    # and the fluid's volume Σ m/ρ stays that of the column (particles neither compress nor leave gaps)
    block = scene.fluid_blocks[0]
    column = np.prod(np.subtract(block.max, block.min))
    mass = scene.physics.rest_density * column / n
    assert all(abs((mass / f["density"]).sum() / column - 1) < 0.03 for f in frames)
    # density stays near ρ0: no particle lost to compression or gaps
    assert all(abs(f["density"].mean() / scene.physics.rest_density - 1) < 0.02 for f in frames)
    front = [f["position"][:, 0].max() / A for f in frames]
    assert front[0] < 1.05 and front[-1] > 2.0  # the surge front has run out along the floor
    assert frames[-1]["time"] == pytest.approx(0.12)
