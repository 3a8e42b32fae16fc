"""Off-screen rendering: PNGs of the right size whose hues follow the flow, an MP4, a clean failure."""

import colorsys
import os
import subprocess
import sys
from pathlib import Path

import imageio.v2 as iio2
import imageio.v3 as iio
import numpy as np
import pytest

from warpsph.cli import main
from warpsph.reader import scene_from_dict
from warpsph.run import run_scene

ROOT = Path(__file__).parents[1]
# Three blocks thrown along +x, −x and +y at 2 m/s (saturation 1): hues (atan2(v_y, v_x) + π)/2π.
HUES = {"+x": 0.5, "-x": 0.0, "+y": 0.75}


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    blocks = [
        {"min": [0.0, 0.0, 0.0], "max": [0.06, 0.06, 0.06], "velocity": [2.0, 0.0, 0.0]},
        {"min": [0.1, 0.0, 0.0], "max": [0.16, 0.06, 0.06], "velocity": [-2.0, 0.0, 0.0]},
        {"min": [0.05, 0.1, 0.0], "max": [0.11, 0.16, 0.06], "velocity": [0.0, 2.0, 0.0]},
    ]
    scene = scene_from_dict(
        {
            "name": "hues",
            "device": "cpu",
            "particles": {"spacing": 0.01},
            "fluid_blocks": blocks,
            "physics": {"gravity": [0, 0, 0]},
            "time": {"end_time": 0.01, "fps": 300},
            "color": {"space": "velocity", "scale": 1.0},
            "output": {
                "formats": ["vtu"],
                "fields": ["velocity", "color"],
                "render": {
                    "size": [320, 240],
                    "camera": {"position": [0.08, 0.08, 0.6], "focal_point": [0.08, 0.08, 0.03]},
                },
            },
        }
    )
    out = tmp_path_factory.mktemp("render")
    run_scene(scene, out, progress=False)
    return out


def hue_histogram(image: np.ndarray) -> np.ndarray:
    pixels = image.reshape(-1, 3).astype(float) / 255
    hsv = np.array([colorsys.rgb_to_hsv(*p) for p in pixels])
    lit = hsv[(hsv[:, 1] > 0.5) & (hsv[:, 2] > 0.25)]  # coloured particle pixels, not background
    return lit[:, 0]


def test_pngs_have_the_requested_size_and_are_not_blank(rendered):
    pngs = sorted((rendered / "png").glob("frame_*.png"))
    assert [p.name for p in pngs] == [f"frame_0000{i}.png" for i in range(4)]
    image = iio.imread(pngs[-1])
    assert image.shape == (240, 320, 3)
    assert image.reshape(-1, 3).std(axis=0).max() > 20


def test_hues_match_the_velocity_directions(rendered):
    hues = hue_histogram(iio.imread(rendered / "png" / "frame_00003.png"))
    assert len(hues) > 2000
    distance = {k: np.minimum(np.abs(hues - h), 1 - np.abs(hues - h)) for k, h in HUES.items()}
    nearest = np.min(np.stack(list(distance.values())), axis=0)
    assert np.mean(nearest < 0.04) > 0.9  # nearly every coloured pixel has one of the three hues
    for name, d in distance.items():
        assert np.mean(d < 0.04) > 0.15, name  # and each block shows up


def test_mp4_reads_back_with_frames_size_and_fps(rendered):
    movie = rendered / "movie.mp4"
    reader = iio2.get_reader(movie, format="FFMPEG")
    meta = reader.get_meta_data()
    frames = [f for f in reader]
    assert len(frames) == 4 and frames[0].shape == (240, 320, 3)
    assert meta["fps"] == pytest.approx(300) and meta["codec"] == "h264"


def test_render_command_with_size_frames_and_scalar_colour(rendered, tmp_path):
    """A part of the run goes to a folder of its own; the run's own pictures stay as they were."""
    movie = (rendered / "movie.mp4").read_bytes()
    part = ["render", str(rendered), "--size", "200x120", "--frames", "1:3", "--color", "speed", "--quiet"]
    assert main(part) == 2  # not into the run's png/ and movie.mp4
    assert main([*part, "--out", str(tmp_path / "part")]) == 0
    pngs = sorted((tmp_path / "part" / "png").glob("frame_*.png"))
    assert [p.name for p in pngs] == ["frame_00001.png", "frame_00002.png"]
    assert iio.imread(pngs[0]).shape == (120, 200, 3)
    assert iio.imread(rendered / "png" / "frame_00001.png").shape == (240, 320, 3)
    reader = iio2.get_reader(tmp_path / "part" / "movie.mp4", format="FFMPEG")
    assert sum(1 for _ in reader) == 2
    assert (rendered / "movie.mp4").read_bytes() == movie
    assert main([*part, "--out", str(tmp_path / "part")]) == 2  # an earlier render there, without --overwrite
    assert main([*part, "--out", str(tmp_path / "part"), "--overwrite", "--frames", "0:1"]) == 0
    assert [p.name for p in sorted((tmp_path / "part" / "png").glob("*.png"))] == ["frame_00000.png"]
    assert main(["render", str(rendered), "--frames", "7:9", "--out", str(tmp_path / "none")]) == 2  # empty


def test_missing_opengl_backend_is_one_line_and_exit_2(rendered):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "VTK_DEFAULT_OPENGL_WINDOW": "vtkNoSuchRenderWindow"}
    result = subprocess.run(
        [sys.executable, "-m", "warpsph.cli", "render", str(rendered), "--quiet"],
        env=env,
        capture_output=True,
        text=True,
    )
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert "libegl1 libegl-mesa0 libgl1-mesa-dri" in lines[0] and "Traceback" not in result.stderr


def test_a_run_that_renders_without_opengl_stops_before_writing(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "VTK_DEFAULT_OPENGL_WINDOW": "vtkNoSuchRenderWindow"}
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "warpsph.cli", "run", str(ROOT / "configs" / "candy_ocean.yaml"), "--out", str(out)]
    result = subprocess.run([*cmd, "--quiet", "--end-time", "0.05"], env=env, capture_output=True, text=True)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "libegl1" in lines[0], result.stderr
    assert not out.exists()
